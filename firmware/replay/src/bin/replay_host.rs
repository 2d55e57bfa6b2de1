//! Host reference build of the firmware replay: the same `pneu-fw-replay`
//! code (no_std library, `libm` maths) over the same embedded trace, printed
//! to stdout. `tests/firmware_qemu.rs` compares its output with the
//! firmware's under QEMU.
//!
//! `cargo run --release -p pneu-fw-replay --bin replay-host --target <host triple>`
//! (from `firmware/`; `--sizes` prints the host's `size_of` lines too).

use std::io::Write;

/// The trace the firmware embeds (`firmware/trace.bin`).
static TRACE: &[u8] = include_bytes!("../../../trace.bin");

fn main() {
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut failed = false;
    let result = {
        let mut write = |b: &[u8]| {
            if out.write_all(b).is_err() {
                failed = true;
            }
        };
        if std::env::args().any(|a| a == "--sizes") {
            pneu_fw_replay::write_sizes(&mut write);
        }
        pneu_fw_replay::run(TRACE, &mut write)
    };
    if out.flush().is_err() || failed {
        std::process::exit(2);
    }
    if let Err(e) = result {
        eprintln!("replay-host: {e:?}");
        std::process::exit(1);
    }
}
