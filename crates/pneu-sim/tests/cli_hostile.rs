//! The command under hostile conditions: closed or full standard streams,
//! `timeout` and signals at awkward moments, output paths that name one
//! file twice, out-of-range fault values and controller limits, a plant
//! leaving its physical domain, and huge or control-character names. Each
//! case checks the exit status and that only complete files are left.

mod cli_support;

use cli_support::{
    assert_no_files, command, counts, exits_with, files, pneu_sim, start, summary, text,
    wait_for_log, words,
};
use std::fs::File;
use std::path::Path;
use std::process::Stdio;

/// The status of a run of `args` in `dir` with stdout and stderr as given.
fn status_with(dir: &Path, args: &[&str], stdout: Stdio, stderr: Stdio) -> Option<i32> {
    command(dir, args)
        .stdout(stdout)
        .stderr(stderr)
        .status()
        .unwrap()
        .code()
}

/// A pipe whose reading end is already closed: writing to it fails with
/// EPIPE (the command ignores SIGPIPE, as Rust programs do).
#[cfg(unix)]
fn closed_pipe() -> Stdio {
    let mut child = std::process::Command::new("true")
        .stdin(Stdio::piped())
        .spawn()
        .unwrap();
    let w = child.stdin.take().unwrap();
    child.wait().unwrap();
    Stdio::from(w)
}

fn dev_full() -> Stdio {
    Stdio::from(File::options().write(true).open("/dev/full").unwrap())
}

/// `pneu-sim run sync-step | head -1` and stdout on `/dev/full`: exit 0
/// with the summary and the log complete (the summary is written before
/// the table is printed).
#[cfg(target_os = "linux")]
#[test]
fn a_closed_or_full_stdout_keeps_the_status_and_the_files() {
    for (name, stdout) in [("closed", closed_pipe()), ("full", dev_full())] {
        let dir = tempfile::tempdir().unwrap();
        let out = command(dir.path(), &["run", "sync-step", "--duration", "0.5"])
            .stdout(stdout)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{name}: {}", text(&out.stderr));
        let err = text(&out.stderr);
        assert!(!err.contains("panicked"), "{name}: {err}");
        if name == "full" {
            assert!(err.contains("cannot write to stdout"), "{err}");
        }
        let s = summary(&dir.path().join("sync-step.summary.json"));
        assert_eq!(s["ticks"], 500, "{name}");
        let c = counts(&dir.path().join("sync-step.mcap"));
        assert_eq!(c["/plant"], 500, "{name}: {c:?}");
        assert_eq!(
            files(dir.path()),
            ["sync-step.mcap", "sync-step.summary.json"]
        );
    }
}

/// With stderr on `/dev/full` or a closed pipe every outcome keeps its
/// status: bad input 2, a diverging run 1, a run that prints notes 0, an
/// interrupted run 130 (and so does a closed stdout).
#[cfg(target_os = "linux")]
#[test]
fn an_unwritable_stderr_keeps_every_status() {
    let diverging = [
        "run",
        "reference-cylinder",
        "--set",
        "plant.end_stop_stiffness=1e9",
        "--set",
        "reference.amplitude=0.2",
        "--set",
        "rk4.substeps=1",
    ];
    let cases: [(&[&str], i32); 3] = [
        (&["run", "sync-step", "--set", "bad.key=1"], 2),
        (&diverging, 1),
        (&["run", "soft-rotary", "--duration", "0.01"], 0),
    ];
    for (args, want) in cases {
        for (name, stderr) in [("full", dev_full()), ("closed", closed_pipe())] {
            let dir = tempfile::tempdir().unwrap();
            let code = status_with(dir.path(), args, Stdio::null(), stderr);
            assert_eq!(code, Some(want), "{args:?} with stderr {name}");
        }
    }
    for (name, stderr) in [("full", dev_full()), ("closed", closed_pipe())] {
        let dir = tempfile::tempdir().unwrap();
        let child = command(
            dir.path(),
            &["run", "reference-cylinder", "--duration", "1000"],
        )
        .stdout(closed_pipe())
        .stderr(stderr)
        .spawn()
        .unwrap();
        wait_for_log(dir.path(), "reference-cylinder.mcap");
        cli_support::signal(&child, "INT");
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(130), "stderr {name}");
        let s = summary(&dir.path().join("reference-cylinder.summary.json"));
        assert_eq!(s["interrupted"], true);
        let ticks = s["ticks"].as_u64().unwrap();
        let c = counts(&dir.path().join("reference-cylinder.mcap"));
        assert!(c.values().all(|&n| n == ticks), "{c:?} vs {ticks}");
    }
}

/// `timeout` signals the command and then its process group: two signals
/// in quick succession, at an arbitrary point of the run. Every time the
/// status is 130 (`--preserve-status`) and the log and the summary are
/// complete.
#[cfg(target_os = "linux")]
#[test]
fn timeout_leaves_a_complete_log_and_summary() {
    for round in 0..3 {
        let dir = tempfile::tempdir().unwrap();
        let out = std::process::Command::new("timeout")
            .args(["--preserve-status", "2"])
            .arg(env!("CARGO_BIN_EXE_pneu-sim"))
            .args(["run", "reference-cylinder", "--duration", "1000"])
            .current_dir(dir.path())
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(130),
            "round {round}: {}",
            text(&out.stderr)
        );
        let s = summary(&dir.path().join("reference-cylinder.summary.json"));
        let ticks = s["ticks"].as_u64().unwrap();
        let c = counts(&dir.path().join("reference-cylinder.mcap"));
        assert!(c.values().all(|&n| n == ticks), "{c:?} vs {ticks}");
        assert_eq!(
            files(dir.path()),
            ["reference-cylinder.mcap", "reference-cylinder.summary.json"]
        );
    }
}

/// Signals while the summary is being written: the summary is a named pipe,
/// so the command waits in its write (after the log is complete) until the
/// test reads. Two signals there change nothing but the status: the whole
/// summary arrives, the log is complete, exit 130.
#[cfg(target_os = "linux")]
#[test]
fn signals_during_the_summary_write_do_not_cut_it() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("s.json");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    let child = start(
        dir.path(),
        "run reference-cylinder --duration 0.2 --out r.mcap --summary s.json",
        Stdio::piped(),
    );
    // The log is renamed into place before the summary is opened.
    let t0 = std::time::Instant::now();
    while !dir.path().join("r.mcap").exists() {
        assert!(t0.elapsed().as_secs() < 60);
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    cli_support::signal(&child, "TERM");
    cli_support::signal(&child, "INT");
    let json = std::fs::read_to_string(&fifo).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
    let s: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(s["ticks"], 200);
    assert_eq!(s["interrupted"], false, "the run itself was complete");
    assert!(text(&out.stderr).contains("interrupted after the last tick"));
    let c = counts(&dir.path().join("r.mcap"));
    assert!(c.values().all(|&n| n == 200), "{c:?}");
}

/// A run killed outright (SIGKILL) leaves the previous log and summary as
/// they were: the new ones were being written under temporary names.
#[cfg(unix)]
#[test]
fn a_killed_run_leaves_the_previous_files_whole() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("r.mcap"), b"previous log").unwrap();
    std::fs::write(dir.path().join("s.json"), b"previous summary").unwrap();
    let child = start(
        dir.path(),
        "run reference-cylinder --duration 1000 --out r.mcap --summary s.json",
        Stdio::null(),
    );
    wait_for_log(dir.path(), "r.mcap");
    cli_support::signal(&child, "KILL");
    child.wait_with_output().unwrap();
    assert_eq!(
        std::fs::read(dir.path().join("r.mcap")).unwrap(),
        b"previous log"
    );
    assert_eq!(
        std::fs::read(dir.path().join("s.json")).unwrap(),
        b"previous summary"
    );
}

/// Two output paths, or an output path and the scenario file, that name
/// the same file are bad input (exit 2, nothing written): compared after
/// resolving `.`, `..` and symbolic links, hard links by inode, each case's
/// log name included.
#[cfg(unix)]
#[test]
fn output_paths_naming_one_file_are_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("real.json"), b"keep").unwrap();
    std::os::unix::fs::symlink("real.json", d.join("link.json")).unwrap();
    std::fs::hard_link(d.join("real.json"), d.join("hard.json")).unwrap();
    let scenario = pneu_sim(d, &["show", "reference-cylinder"]).stdout;
    std::fs::write(d.join("my.toml"), &scenario).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["run", "reference-cylinder", "--out", "./x.json", "--summary", "x.json"],
            "--out ./x.json and --summary x.json are the same file",
        ),
        (
            &["run", "reference-cylinder", "--out", "sub/../x.json", "--summary", "x.json"],
            "are the same file",
        ),
        (
            &["run", "reference-cylinder", "--out", "link.json", "--summary", "real.json"],
            "are the same file",
        ),
        (
            &["run", "reference-cylinder", "--out", "hard.json", "--summary", "real.json"],
            "are the same file",
        ),
        (
            &["run", "soft-rotary", "--out", "s.mcap", "--summary", "s.b2.variable.mcap"],
            "the log of case b2.variable s.b2.variable.mcap and --summary s.b2.variable.mcap are the same file",
        ),
        (
            &["run", "my.toml", "--no-log", "--summary", "./my.toml"],
            "--summary ./my.toml and the scenario file my.toml are the same file",
        ),
    ];
    let before = files(d);
    for (args, message) in cases {
        let err = exits_with(d, args, 2);
        assert!(err.contains(message), "{args:?}: {err}");
        assert_eq!(files(d), before, "{args:?}: nothing written");
    }
    assert_eq!(std::fs::read(d.join("real.json")).unwrap(), b"keep");
    assert_eq!(std::fs::read(d.join("my.toml")).unwrap(), scenario);
}

/// A replay scenario whose log path (its default `<name>.mcap`, or
/// `--out`) is the recording it replays would overwrite the recording: bad
/// input (exit 2), nothing written, the recording untouched.
#[test]
fn a_log_path_naming_the_replayed_recording_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let rec = pneu_sim(
        d,
        &[
            "run",
            "reference-cylinder",
            "--duration",
            "0.05",
            "--out",
            "rec.mcap",
            "--summary",
            "rec.json",
        ],
    );
    assert!(rec.status.success(), "{}", text(&rec.stderr));
    let recording = std::fs::read(d.join("rec.mcap")).unwrap();
    let mut table: toml::Table =
        toml::from_str(&text(&pneu_sim(d, &["show", "reference-cylinder"]).stdout)).unwrap();
    table.insert("name".into(), "rec".into());
    let mut controller = toml::Table::new();
    controller.insert("kind".into(), "replay".into());
    controller.insert("file".into(), "./rec.mcap".into());
    table.insert("controller".into(), controller.into());
    std::fs::write(d.join("replay.toml"), toml::to_string(&table).unwrap()).unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    let before = files(d);
    for args in [
        &["run", "replay.toml", "--duration", "0.05"][..],
        &[
            "run",
            "replay.toml",
            "--duration",
            "0.05",
            "--out",
            "sub/../rec.mcap",
        ],
        &[
            "run",
            "replay.toml",
            "--duration",
            "0.05",
            "--no-log",
            "--summary",
            "rec.mcap",
        ],
    ] {
        let out = pneu_sim(d, args);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("and the recording controller.file ./rec.mcap are the same file"),
            "{args:?}: {err}"
        );
        assert_eq!(files(d), before, "{args:?}: nothing written");
        assert_eq!(
            std::fs::read(d.join("rec.mcap")).unwrap(),
            recording,
            "{args:?}"
        );
    }
    // Replayed under another log name it runs.
    let out = pneu_sim(
        d,
        &[
            "run",
            "replay.toml",
            "--duration",
            "0.05",
            "--out",
            "other.mcap",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
}

/// Fault values and times and controller output limits are range-checked
/// against the plant: the message names the key and the range.
#[test]
fn fault_values_and_controller_limits_outside_the_plant_are_bad_input() {
    let cases: [(&[&str], &str); 8] = [
        (
            &["run", "vertical-poly", "--set", r#"faults=[{kind="load_step",target="load",start_s=0.01,value=1e30}]"#],
            "invalid `faults[0].value`: must be in [-100000, 100000] (the range of load `load`), got",
        ),
        (
            &["run", "vertical-poly", "--set", r#"faults=[{kind="stuck_valve",target="u",start_s=0.01,value=1e300}]"#],
            "invalid `faults[0].value`: must be in [0, 10] (the range of valve `u`), got",
        ),
        (
            &["run", "soft-rotary", "--set", r#"faults=[{kind="load_step",target="torque",start_s=0,value=-101}]"#],
            "invalid `cases.a1.fixed.faults[0].value`: must be in [-100, 100] (the range of load `torque`), got -101",
        ),
        (
            &["run", "soft-rotary", "--set", r#"faults=[{kind="disturbance",target="tof",start_s=0,amplitude=1e300,probability=0.5}]"#],
            "invalid `cases.a1.fixed.faults[0].amplitude`: must be in (0, 0.18240062499999998] (the span of sensor `tof`), got 1e300",
        ),
        (
            &["run", "reference-cylinder", "--set", r#"faults=[{kind="disturbance",target="x",start_s=0,amplitude=0.5,probability=0.5}]"#],
            "invalid `faults[0].amplitude`: must be in (0, 0.2] (the span of sensor `x`), got 0.5",
        ),
        (
            &["run", "reference-cylinder", "--set", r#"faults=[{kind="dropout",target="x",start_s=2e6}]"#],
            "invalid `faults[0].start_s`: must be in [0, 1e6], got 2e6",
        ),
        (
            &["run", "reference-cylinder", "--set", "controller.u_min=-1000", "--set", "controller.u_max=1000"],
            "invalid `controller.u_min`: must be in [-1, 1] (the plant's range of command `u`), got -1000",
        ),
        (
            &["run", "vertical-poly", "--set", "controller.law.u_max=12"],
            "invalid `controller.law.u_max`: must be in [0, 10] (the plant's range of command `u`), got 12",
        ),
    ];
    for (args, message) in cases {
        let dir = tempfile::tempdir().unwrap();
        let err = exits_with(dir.path(), args, 2);
        assert!(err.contains(message), "{args:?}: {err}");
        assert_no_files(dir.path(), &format!("{args:?}"));
    }
}

/// A chamber pressure driven below 0 Pa absolute (soft end stops, a large
/// stroke demand) ends the run as diverged: exit 1, the log complete up to
/// that tick, no summary.
#[test]
fn a_negative_absolute_pressure_ends_the_run_as_diverged() {
    let dir = tempfile::tempdir().unwrap();
    let args = words(
        "run reference-cylinder --set plant.end_stop_stiffness=1e2 \
         --set reference.amplitude=0.3",
    );
    let err = exits_with(dir.path(), &args, 1);
    assert!(
        err.contains(
            "the plant diverged: state `p_b` left its physical domain (an absolute pressure above 0 Pa), got -"
        ),
        "{err}"
    );
    assert_eq!(files(dir.path()), ["reference-cylinder.mcap"], "no summary");
    let c = counts(&dir.path().join("reference-cylinder.mcap"));
    assert!(c.values().all(|&n| n == 95), "{c:?}");
}

/// A 100,000-character target name full of control characters and a
/// 200 KB line in a scenario file: the message quotes a bounded excerpt
/// with the control characters escaped.
#[test]
fn huge_and_control_character_names_are_quoted_bounded_and_escaped() {
    let dir = tempfile::tempdir().unwrap();
    // 100,000 characters (an argument stays under Linux's 128 KiB).
    let set = format!(
        "faults=[{{kind=\"dropout\",target=\"\\u001b[31m\\r\\n{}\",start_s=0}}]",
        "y".repeat(99_993)
    );
    let err = exits_with(dir.path(), &["run", "reference-cylinder", "--set", &set], 2);
    assert!(
        err.contains("invalid `faults[0].target`: unknown sensor `\\u{1b}[31m\\r\\n"),
        "{err}"
    );
    assert!(err.contains("(100000 characters)"), "{err}");
    assert!(!err.contains('\u{1b}') && !err.contains('\r'), "{err:?}");
    assert!(err.len() < 4_000, "{} bytes", err.len());
    // A scenario file with a 200 KB line the parser rejects.
    let mut toml = String::from_utf8(pneu_sim(dir.path(), &["show", "sync-step"]).stdout).unwrap();
    toml.push_str(&format!("\nbroken {}\n", "x".repeat(200_000)));
    std::fs::write(dir.path().join("long.toml"), toml).unwrap();
    let err = exits_with(dir.path(), &["run", "long.toml"], 2);
    assert!(
        err.contains("long.toml: the scenario is not valid TOML"),
        "{}",
        &err[..err.len().min(2000)]
    );
    assert!(err.len() < 4_000, "{} bytes", err.len());
}
