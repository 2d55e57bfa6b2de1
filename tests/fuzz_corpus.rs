//! Replays the committed fuzz corpus (`fuzz/corpus/<target>/*`) and any
//! saved crash (`fuzz/artifacts/<target>/*`, normally none) through the
//! fuzz harnesses of `tests/rel_common/fuzz_harness.rs`, plus 2000
//! deterministic pseudo-random inputs per target, so the fuzz properties
//! run in every test run even without a nightly toolchain. RELIABILITY.md
//! lists one row per target.

#[path = "rel_common/fuzz_harness.rs"]
mod harness;

use std::path::Path;

/// Every file of `fuzz/<dir>/<target>/`.
fn inputs(dir: &str, target: &str) -> Vec<(String, Vec<u8>)> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(dir)
        .join(target);
    let Ok(entries) = std::fs::read_dir(&d) else {
        return Vec::new();
    };
    let mut out: Vec<_> = entries
        .filter_map(Result::ok)
        .filter(|e| e.path().is_file())
        .map(|e| {
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    out.sort();
    out
}

/// Deterministic bytes (xorshift64), lengths 0..1200, half of them built
/// from plausible floats with occasional raw bit patterns.
fn random_inputs(seed: u64) -> Vec<Vec<u8>> {
    let mut rng = pneu_testkit::XorShift64(seed | 1);
    let mut next = move || rng.next_u64();
    (0..2000)
        .map(|k| {
            let len = (next() % 1200) as usize;
            if k % 2 == 0 {
                (0..len).map(|_| next() as u8).collect()
            } else {
                let mut v = vec![0u8];
                while v.len() < len {
                    let r = next();
                    let x = if r % 7 == 0 {
                        f64::from_bits(next())
                    } else {
                        (r % 1000) as f64 * 1e-3
                    };
                    v.extend_from_slice(&x.to_le_bytes());
                }
                v
            }
        })
        .collect()
}

fn replay(target: &str) {
    let corpus = inputs("corpus", target);
    assert!(!corpus.is_empty(), "no committed corpus for {target}");
    for (name, data) in corpus.iter().chain(inputs("artifacts", target).iter()) {
        let r = std::panic::catch_unwind(|| harness::run(target, data));
        assert!(
            r.is_ok(),
            "{target}: input {name} violates the harness properties"
        );
    }
    for data in random_inputs(target.len() as u64 * 7919) {
        harness::run(target, &data);
    }
}

#[test]
fn fuzz_targets_are_the_listed_ones() {
    let manifest =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/fuzz/Cargo.toml")).unwrap();
    let mut bins: Vec<&str> = manifest
        .lines()
        .filter_map(|l| l.strip_prefix("name = \""))
        .map(|l| l.trim_end_matches('"'))
        .filter(|n| *n != "pneu-fuzz")
        .collect();
    bins.sort();
    let mut listed = harness::TARGETS.to_vec();
    listed.sort();
    assert_eq!(bins, listed);
}

#[test]
fn replay_arc_pressure() {
    replay("arc_pressure");
}

#[test]
fn replay_arc_motion() {
    replay("arc_motion");
}

#[test]
fn replay_sync_pair() {
    replay("sync_pair");
}

#[test]
fn replay_pid() {
    replay("pid");
}

#[test]
fn replay_soft_rotary() {
    replay("soft_rotary");
}

#[test]
fn replay_fsbasmc() {
    replay("fsbasmc");
}

#[test]
fn replay_mpi() {
    replay("mpi");
}
