//! Fuzz target `fsbasmc`: see `tests/rel_common/fuzz_harness.rs`.
#![no_main]

#[path = "../../tests/rel_common/fuzz_harness.rs"]
mod harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| harness::fsbasmc(data));
