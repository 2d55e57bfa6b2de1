//! Helpers of the command's tests: run `pneu-sim`, list a folder, read an
//! MCAP log back, start a run and signal it.
// Each test binary uses some of them.
#![allow(dead_code)]

use mcap::MessageStream;
use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The command, in `dir`.
pub fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_pneu-sim"));
    c.args(args).current_dir(dir);
    c
}

/// Runs the command in `dir` and collects its output.
pub fn pneu_sim(dir: &Path, args: &[&str]) -> Output {
    command(dir, args).output().unwrap()
}

/// The whitespace-separated words of `line`: a command line as arguments.
pub fn words(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Runs the command in `dir` with the words of `line` and asserts that it
/// succeeds (its stderr in the message).
pub fn run_ok(dir: &Path, line: &str) -> Output {
    let out = pneu_sim(dir, &words(line));
    assert!(out.status.success(), "{line}: {}", text(&out.stderr));
    out
}

/// Runs the command in `dir` with `args`, asserts that it exits with
/// status `code` (the start of its stderr in the message) and returns its
/// stderr.
pub fn exits_with(dir: &Path, args: &[&str], code: i32) -> String {
    let out = pneu_sim(dir, args);
    let err = text(&out.stderr);
    let start: String = err.chars().take(2000).collect();
    assert_eq!(out.status.code(), Some(code), "{args:?}: {start}");
    err
}

/// Asserts that `dir` holds no file (`context` in the message).
pub fn assert_no_files(dir: &Path, context: &str) {
    let names = files(dir);
    assert!(names.is_empty(), "{context}: {names:?}");
}

pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The names in `dir`, sorted (hidden temporary files included).
pub use pneu_testkit::logs::file_names as files;

/// Messages per topic of an MCAP file.
pub fn counts(path: &Path) -> BTreeMap<String, u64> {
    let bytes = std::fs::read(path).unwrap();
    let mut c = BTreeMap::new();
    for m in MessageStream::new(&bytes).unwrap() {
        *c.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    // The summary section (written by finish) agrees.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let total: u64 = c.values().sum();
    assert_eq!(summary.stats.unwrap().message_count, total);
    c
}

/// Waits (at most 60 s) until the log `log` is being written in `dir`:
/// its temporary file `.LOG.*` exists.
pub fn wait_for_log(dir: &Path, log: &str) {
    let prefix = format!(".{log}.");
    let t0 = Instant::now();
    while !files(dir).iter().any(|f| f.starts_with(&prefix)) {
        assert!(t0.elapsed().as_secs() < 60, "{log} never started");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Sends `signal` (`"INT"`, `"TERM"`, `"HUP"`, `"KILL"`) to `child`.
#[cfg(unix)]
pub fn signal(child: &Child, signal: &str) {
    let status = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// Starts the command in `dir` with the words of `line`, stdout discarded
/// and stderr to `stderr`.
pub fn start(dir: &Path, line: &str, stderr: Stdio) -> Child {
    command(dir, &words(line))
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap()
}

/// Starts a long run with stdout and stderr piped, waits until its first
/// log `first_log` is being written, sends `signals` one right after the
/// other and returns the finished process.
#[cfg(unix)]
pub fn interrupted(dir: &Path, args: &[&str], first_log: &str, signals: &[&str]) -> Output {
    let child = command(dir, args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_log(dir, first_log);
    std::thread::sleep(Duration::from_millis(200));
    for s in signals {
        signal(&child, s);
    }
    child.wait_with_output().unwrap()
}

/// The summary file at `path`, parsed.
pub fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}
