//! Firmware-in-the-loop: the `firmware/` example (pneu-core's soft rotary
//! ARC and one cylinder's ARC motion + pressure controllers in f32, for
//! thumbv7em-none-eabihf) runs on an emulated Cortex-M4 (QEMU `mps2-an386`)
//! over the recorded trace `firmware/trace.bin`, and must print exactly the
//! bytes that the host f32 build of the same replay code prints.
//!
//! Also checks the ELF: no double-precision soft-float routine is linked
//! (every f64 operation on this FPU-single target would call one), and the
//! `.text` of the release build of `pneu-firmware` stays within its budget.
//!
//! Needs `qemu-system-arm` (scripts/test.sh installs it) and the
//! thumbv7em-none-eabihf target (scripts/test.sh adds it); fails, with the
//! reason, if either is missing. Builds the firmware workspace in
//! `firmware/target` (its own lock file and profiles).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const QEMU: &str = "qemu-system-arm";
const TICKS: usize = 2000;
/// Bound on `.text` of the release build of `pneu-firmware` [bytes]: 40 KiB
/// with the three controllers' commands-only ticks (BENCHMARKS.md "Embedded
/// footprint" has the measured size).
const TEXT_BUDGET: u64 = 40 * 1024;

fn firmware_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("firmware")
}

/// `cargo` in `firmware/`, without the outer build's environment (its
/// RUSTFLAGS would replace the firmware's linker script flags, its target
/// dir would mix the two workspaces).
fn cargo(args: &[&str]) -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(firmware_dir()).args(args);
    for v in [
        "RUSTFLAGS",
        "CARGO_ENCODED_RUSTFLAGS",
        "CARGO_TARGET_DIR",
        "CARGO_BUILD_TARGET",
        "CARGO_BUILD_TARGET_DIR",
        "RUSTC_WRAPPER",
        "CARGO_MAKEFLAGS",
    ] {
        c.env_remove(v);
    }
    c
}

fn run_ok(mut c: Command, what: &str) -> Vec<u8> {
    let out = c
        .stderr(Stdio::inherit())
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    assert!(out.status.success(), "{what} failed: {}", out.status);
    out.stdout
}

fn host_triple() -> String {
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let out = run_ok(
        {
            let mut c = Command::new(rustc);
            c.arg("-vV");
            c
        },
        "rustc -vV",
    );
    String::from_utf8(out)
        .expect("rustc -vV is text")
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
        .expect("rustc -vV names the host")
}

/// Runs QEMU on `elf`, killing it after `timeout`; (exit success, stdout).
fn qemu(elf: &Path, timeout: Duration) -> (bool, Vec<u8>) {
    qemu_with(&[], elf, timeout)
}

/// [`qemu`] with `extra` options before `-kernel`.
fn qemu_with(extra: &[&str], elf: &Path, timeout: Duration) -> (bool, Vec<u8>) {
    let mut child = Command::new(QEMU)
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-semihosting-config",
            "enable=on,target=native",
            "-nographic",
        ])
        .args(extra)
        .arg("-kernel")
        .arg(elf)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| {
            panic!(
                "cannot start {QEMU} ({e}): install it (Debian: apt-get install -y \
                 qemu-system-arm; ./scripts/test.sh does)"
            )
        });
    let mut stdout = child.stdout.take().expect("piped stdout");
    let reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut buf).map(|_| buf)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for qemu") {
            break s;
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{QEMU} did not finish within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = reader
        .join()
        .expect("reader thread")
        .expect("read qemu stdout");
    (status.success(), out)
}

/// A minimal ELF32 little-endian reader: section sizes and symbol names.
struct Elf32<'a>(&'a [u8]);

impl<'a> Elf32<'a> {
    fn u16(&self, at: usize) -> usize {
        u16::from_le_bytes([self.0[at], self.0[at + 1]]) as usize
    }
    fn u32(&self, at: usize) -> usize {
        u32::from_le_bytes([self.0[at], self.0[at + 1], self.0[at + 2], self.0[at + 3]]) as usize
    }
    fn check(&self) {
        assert!(
            self.0.len() > 52 && self.0[0..4] == *b"\x7fELF",
            "not an ELF"
        );
        assert_eq!(self.0[4], 1, "not ELF32");
        assert_eq!(self.0[5], 1, "not little-endian");
    }
    /// (name, type, offset, size, link) of every section.
    fn sections(&self) -> Vec<(String, usize, usize, usize, usize)> {
        let (shoff, shentsize, shnum, shstrndx) = (
            self.u32(0x20),
            self.u16(0x2e),
            self.u16(0x30),
            self.u16(0x32),
        );
        let hdr = |i: usize| shoff + i * shentsize;
        let strtab = self.u32(hdr(shstrndx) + 16);
        (0..shnum)
            .map(|i| {
                let h = hdr(i);
                let name = self.cstr(strtab + self.u32(h));
                (
                    name,
                    self.u32(h + 4),
                    self.u32(h + 16),
                    self.u32(h + 20),
                    self.u32(h + 24),
                )
            })
            .collect()
    }
    fn cstr(&self, at: usize) -> String {
        let end = self.0[at..].iter().position(|&b| b == 0).unwrap_or(0);
        String::from_utf8_lossy(&self.0[at..at + end]).into_owned()
    }
    fn symbols(&self) -> Vec<String> {
        let secs = self.sections();
        let (_, _, off, size, link) = secs
            .iter()
            .find(|s| s.1 == 2)
            .cloned()
            .expect("the ELF has a symbol table");
        let strtab = secs[link].2;
        (0..size / 16)
            .map(|i| self.cstr(strtab + self.u32(off + 16 * i)))
            .filter(|n| !n.is_empty())
            .collect()
    }
}

/// The routines (compiler-rt / compiler_builtins names, plain or inside a
/// mangled path) that implement double-precision arithmetic, comparison
/// and conversion on a single-precision FPU: any f64 operation beyond a
/// move links one of them.
const F64_SOFT_FLOAT: [&str; 34] = [
    "__aeabi_dadd",
    "__aeabi_dsub",
    "__aeabi_drsub",
    "__aeabi_dmul",
    "__aeabi_ddiv",
    "__aeabi_dcmp",
    "__aeabi_d2f",
    "__aeabi_d2i",
    "__aeabi_d2ui",
    "__aeabi_d2l",
    "__aeabi_d2ul",
    "__aeabi_f2d",
    "__aeabi_i2d",
    "__aeabi_ui2d",
    "__aeabi_l2d",
    "__aeabi_ul2d",
    "adddf3",
    "subdf3",
    "muldf3",
    "divdf3",
    "cmpdf2",
    "eqdf2",
    "nedf2",
    "gedf2",
    "gtdf2",
    "ledf2",
    "ltdf2",
    "unorddf2",
    "extendsfdf2",
    "truncdfsf2",
    "fixdfsi",
    "fixunsdfsi",
    "floatsidf",
    "floatunsidf",
];

/// A legacy-mangled Rust name without its `17h<16 hex digits>E` hash (hex
/// digits could spell `adddf3`).
fn without_hash(name: &str) -> &str {
    match name.rfind("17h") {
        Some(i)
            if name.len() == i + 3 + 16 + 1
                && name.ends_with('E')
                && name[i + 3..i + 19].bytes().all(|b| b.is_ascii_hexdigit()) =>
        {
            &name[..i]
        }
        _ => name,
    }
}

#[test]
fn soft_float_names_are_matched_without_the_mangling_hash() {
    let hit = |s: &str| {
        let n = without_hash(s);
        F64_SOFT_FLOAT.iter().any(|r| n.contains(r))
    };
    assert!(hit("__aeabi_dadd"));
    assert!(hit("__adddf3"));
    assert!(hit(
        "_ZN17compiler_builtins5float3add8__adddf317h0123456789abcdefE"
    ));
    assert!(!hit("_ZN4libm4math4powf4powf17h00000adddf3abcdeE"));
    assert!(!hit("__aeabi_fadd"));
    assert!(!hit("__aeabi_memcpy"));
}

#[test]
fn firmware_on_qemu_matches_the_host_f32_build_bit_for_bit() {
    // The firmware, size-optimised release (firmware/Cargo.toml).
    run_ok(
        cargo(&["build", "--release"]),
        "cargo build --release (firmware)",
    );
    let elf = firmware_dir().join("target/thumbv7em-none-eabihf/release/pneu-firmware");

    // The host build of the same replay code.
    let host = host_triple();
    let reference = run_ok(
        cargo(&[
            "run",
            "--quiet",
            "--release",
            "-p",
            "pneu-fw-replay",
            "--bin",
            "replay-host",
            "--target",
            &host,
        ]),
        "replay-host",
    );
    let reference = String::from_utf8(reference).expect("host output is text");

    let (ok, out) = qemu(&elf, Duration::from_secs(300));
    let out = String::from_utf8(out).expect("firmware output is text");
    assert!(ok, "the firmware exited with a failure status:\n{out}");
    assert!(
        out.starts_with("pneu-firmware: thumbv7em-none-eabihf, f32\n"),
        "unexpected firmware output start:\n{}",
        &out[..out.len().min(400)]
    );
    // Target-dependent size_of lines aside, the outputs are the same bytes.
    let replayed: String = out
        .lines()
        .skip(1)
        .filter(|l| !l.starts_with("size "))
        .map(|l| format!("{l}\n"))
        .collect();
    let sizes = out.lines().filter(|l| l.starts_with("size ")).count();
    assert_eq!(sizes, 8, "size_of lines:\n{out}");

    // The reference itself: one line per tick, then estimates, count, hash.
    let lines: Vec<&str> = reference.lines().collect();
    assert_eq!(lines.len(), TICKS + 3, "host output lines");
    assert_eq!(lines[TICKS + 1], format!("ticks {TICKS}"));
    let mut moved = [false; 4];
    for (i, l) in lines[..TICKS].iter().enumerate() {
        let f: Vec<&str> = l.split(' ').collect();
        assert_eq!(f.len(), 8, "line {i}: {l}");
        assert_eq!(usize::from_str_radix(f[0], 16).unwrap(), i, "line {i}: {l}");
        let u: Vec<f32> = f[1..5]
            .iter()
            .map(|h| f32::from_bits(u32::from_str_radix(h, 16).unwrap()))
            .collect();
        // The controllers' promises: duties in [0, 1], at most one valve
        // open; valve voltages in [0, 10] V; all finite.
        assert!(u.iter().all(|x| x.is_finite()), "line {i}: {l}");
        assert!((0.0..=1.0).contains(&u[0]) && (0.0..=1.0).contains(&u[1]));
        assert!(u[0] == 0.0 || u[1] == 0.0, "both valves open at {i}");
        assert!((0.0..=10.0).contains(&u[2]) && (0.0..=10.0).contains(&u[3]));
        // The trace is not degenerate: every command moves at some point.
        if i > 0 {
            let prev: Vec<&str> = lines[i - 1].split(' ').collect();
            for k in 0..4 {
                moved[k] |= prev[k + 1] != f[k + 1];
            }
        }
    }
    assert_eq!(moved, [true; 4], "a command never changed");

    if replayed != reference {
        let first = replayed
            .lines()
            .zip(reference.lines())
            .position(|(a, b)| a != b);
        panic!(
            "firmware output differs from the host f32 build (first differing line: {first:?}; \
             {} vs {} lines)",
            replayed.lines().count(),
            reference.lines().count()
        );
    }

    // The ELF: no f64 soft-float, .text within budget.
    let bytes = std::fs::read(&elf).expect("read the firmware ELF");
    let elf = Elf32(&bytes);
    elf.check();
    let symbols = elf.symbols();
    assert!(
        symbols.iter().any(|s| s.contains("__aeabi_memcpy")) || symbols.len() > 100,
        "the symbol table looks stripped ({} symbols)",
        symbols.len()
    );
    let f64_routines: Vec<&String> = symbols
        .iter()
        .filter(|s| {
            let name = without_hash(s);
            F64_SOFT_FLOAT.iter().any(|r| name.contains(r))
        })
        .collect();
    assert!(
        f64_routines.is_empty(),
        "double-precision soft-float routines linked in the f32 build: {f64_routines:?}"
    );
    let text = elf
        .sections()
        .into_iter()
        .find(|s| s.0 == ".text")
        .map(|s| s.3 as u64)
        .expect("the ELF has .text");
    assert!(
        text <= TEXT_BUDGET,
        ".text is {text} bytes, over the {TEXT_BUDGET}-byte budget"
    );
}

/// The Cortex-M4 cost measurement (`scripts/m4_cost.py`) runs: the
/// `pneu-cost` firmware under `-icount shift=0` prints, for every
/// controller, a `full` and a `commands` line with all the trace's ticks,
/// a non-zero summed SysTick count and a peak at least the mean; the whole
/// run's count covers the sum of the parts (each count is 40 instructions,
/// see the script).
#[test]
fn m4_cost_measurement_runs_for_every_controller() {
    run_ok(
        cargo(&["build", "--release", "--bin", "pneu-cost"]),
        "cargo build --release --bin pneu-cost (firmware)",
    );
    let elf = firmware_dir().join("target/thumbv7em-none-eabihf/release/pneu-cost");
    let (ok, out) = qemu_with(&["-icount", "shift=0"], &elf, Duration::from_secs(240));
    let text = String::from_utf8(out).expect("text output");
    assert!(ok, "pneu-cost failed on QEMU:\n{text}");
    let value = |line: &str, key: &str| -> u64 {
        line.split_whitespace()
            .find_map(|w| w.strip_prefix(key)?.strip_prefix('='))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("no {key}= in {line:?}"))
    };
    let mut names = Vec::new();
    let mut summed = 0;
    for line in text.lines().filter(|l| l.starts_with("cost ")) {
        let words: Vec<&str> = line.split_whitespace().collect();
        names.push(format!("{} {}", words[1], words[2]));
        let (ticks, sum, peak) = (
            value(line, "ticks"),
            value(line, "sum"),
            value(line, "peak"),
        );
        assert_eq!(ticks, TICKS as u64, "{line}");
        assert!(sum > 0 && peak * ticks >= sum, "{line}");
        summed += sum;
    }
    let expected: Vec<String> = [
        "arc_pressure",
        "arc_motion",
        "sync_pair",
        "soft_rotary",
        "fsbasmc",
        "pid_position",
    ]
    .iter()
    .flat_map(|n| [format!("{n} full"), format!("{n} commands")])
    .collect();
    assert_eq!(names, expected, "{text}");
    let total = text
        .lines()
        .find(|l| l.starts_with("total="))
        .map(|l| value(l, "total"))
        .expect("a total= line");
    assert!(total >= summed, "total {total} < summed {summed}");
}
