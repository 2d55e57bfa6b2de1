//! The `pneu-sim` command, run as a subprocess: list, show, run, the summary
//! file, the MCAP log (read back with the Rust `mcap` reader), and bad input
//! (exit status 2, a message naming the key and the allowed range, no file
//! left behind).

mod cli_support;
mod common;

use cli_support::{
    assert_no_files, counts, exits_with, interrupted, pneu_sim, run_ok, summary, text, words,
};
use common::adaptation_off;
use pneu_sim::scenario::controller::soft_rotary::TABLE_I_METRICS;
use pneu_testkit::logs::{assert_run_topics, assert_summary_head, file_names};
use std::path::Path;

#[test]
fn list_and_show() {
    let dir = tempfile::tempdir().unwrap();
    let out = pneu_sim(dir.path(), &["list"]);
    assert!(out.status.success());
    assert!(text(&out.stdout).starts_with("reference-cylinder "));
    assert!(text(&out.stdout).contains("\nsync-step "));
    let out = pneu_sim(dir.path(), &["show", "sync-step"]);
    assert!(out.status.success());
    let file = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/sync-step.toml"),
    )
    .unwrap();
    assert_eq!(text(&out.stdout), file);
    let out = pneu_sim(dir.path(), &["show", "reference-cylinder"]);
    assert!(out.status.success());
    let file = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml"),
    )
    .unwrap();
    assert_eq!(text(&out.stdout), file, "the full TOML, comments included");
    let err = exits_with(dir.path(), &["show", "nope"], 2);
    assert!(
        err.contains("no built-in scenario `nope` (built in: reference-cylinder, "),
        "{err}"
    );
    assert!(file_names(dir.path()).is_empty());
}

/// The default scenario is sync-step: the metrics of the
/// issue, the acceptance bounds, one message per channel per tick.
#[test]
fn run_without_arguments_runs_sync_step_here() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_ok(dir.path(), "run");
    let stdout = text(&out.stdout);
    assert!(stdout.contains("sync-step: 4000 ticks"), "{stdout}");
    assert!(stdout.contains("sync.max_abs_error_m"), "{stdout}");
    assert_eq!(
        file_names(dir.path()),
        ["sync-step.mcap", "sync-step.summary.json"]
    );
    let s = summary(&dir.path().join("sync-step.summary.json"));
    assert_summary_head(&s, "sync-step", 4.0, 1000.0);
    let m = &s["metrics"];
    for k in [
        "cyl1.max_abs_error_m",
        "cyl2.max_abs_error_m",
        "cyl1.rms_error_m",
        "cyl2.rms_error_m",
        "sync.max_abs_error_m",
        "cyl1.u_rms",
        "cyl2.u_rms",
    ] {
        assert!(m[k].as_f64().unwrap() > 0.0, "{k}: {m}");
    }
    assert!(m["cyl1.max_abs_error_m"].as_f64().unwrap() <= 3.2e-3, "{m}");
    assert!(m["cyl2.max_abs_error_m"].as_f64().unwrap() <= 3.2e-3, "{m}");
    assert!(m["sync.max_abs_error_m"].as_f64().unwrap() <= 3.3e-3, "{m}");
    let c = counts(&dir.path().join("sync-step.mcap"));
    // One message per channel per tick.
    assert_run_topics(&c, 4000);
}

/// sync-step by name with `--set`: adaptation off makes the errors larger.
#[test]
fn sync_step_summary_and_the_adaptation_ablation() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, sets: &[String]| {
        let mut line = format!("run sync-step --no-log --summary {name}");
        for s in sets {
            line += &format!(" --set {s}");
        }
        run_ok(dir.path(), &line);
        let s = summary(&dir.path().join(name));
        let m = &s["metrics"];
        [
            m["cyl1.max_abs_error_m"].as_f64().unwrap(),
            m["cyl2.max_abs_error_m"].as_f64().unwrap(),
            m["cyl1.rms_error_m"].as_f64().unwrap(),
            m["cyl2.rms_error_m"].as_f64().unwrap(),
        ]
    };
    let on = run("on.json", &[]);
    let off = run("off.json", &adaptation_off());
    for (a, b) in on.iter().zip(&off) {
        assert!(*b > 2.0 * a, "adaptation on {on:?}, off {off:?}");
    }
    assert_eq!(file_names(dir.path()), ["off.json", "on.json"], "no log");
}

#[test]
fn run_with_options_and_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = words("run reference-cylinder --out a.mcap --summary a.json --duration 0.25");
    args.extend([
        "--set",
        "faults=[{ kind = \"dropout\", target = \"x\", start_s = 0.1, end_s = 0.2 }]",
    ]);
    let out = pneu_sim(dir.path(), &args);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert_eq!(file_names(dir.path()), ["a.json", "a.mcap"]);
    let c = counts(&dir.path().join("a.mcap"));
    assert_eq!(c["/fault_events"], 2);
    for (topic, n) in &c {
        if topic != "/fault_events" {
            assert_eq!(*n, 250, "{topic}");
        }
    }
    let s = summary(&dir.path().join("a.json"));
    assert_eq!(s["duration_s"], 0.25);
    assert_eq!(s["faults"].as_array().unwrap().len(), 2);
    assert_eq!(s["faults"][0]["edge"], "start");
    // A scenario file (the built-in one, renamed and shortened), no log.
    let file = dir.path().join("mine.toml");
    let shown = pneu_sim(dir.path(), &["show", "reference-cylinder"]).stdout;
    let toml_text = text(&shown)
        .replace("name = \"reference-cylinder\"", "name = \"mine\"")
        .replace("duration_s = 1.0 ", "duration_s = 0.1 ");
    std::fs::write(&file, toml_text).unwrap();
    let out = run_ok(dir.path(), "run mine.toml --no-log");
    assert!(text(&out.stdout).contains("mine: 100 ticks"));
    assert_eq!(
        file_names(dir.path()),
        ["a.json", "a.mcap", "mine.summary.json", "mine.toml"]
    );
}

#[test]
fn log_compression_option_selects_the_chunk_compression() {
    let dir = tempfile::tempdir().unwrap();
    for bad in ["gzip", "ZSTD", ""] {
        let out = pneu_sim(
            dir.path(),
            &["run", "reference-cylinder", "--log-compression", bad],
        );
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", text(&out.stderr));
        let err = text(&out.stderr);
        assert!(err.contains("--log-compression"), "{err}");
        assert!(err.contains("zstd, lz4, none"), "{err}");
        assert_no_files(dir.path(), bad);
    }
    // Each value, and the default (zstd).
    for (args, chunk) in [
        (&["--log-compression", "zstd"][..], "zstd"),
        (&["--log-compression", "lz4"], "lz4"),
        (&["--log-compression", "none"], ""),
        (&[], "zstd"),
    ] {
        let mut all = words("run reference-cylinder --duration 0.2 --out c.mcap");
        all.extend_from_slice(args);
        let out = pneu_sim(dir.path(), &all);
        assert!(out.status.success(), "{args:?}: {}", text(&out.stderr));
        let path = dir.path().join("c.mcap");
        assert!(counts(&path).values().all(|&n| n == 200), "{args:?}");
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(!summary.chunk_indexes.is_empty());
        assert!(
            summary.chunk_indexes.iter().all(|c| c.compression == chunk),
            "{args:?}"
        );
    }
}

#[test]
fn bad_input_exits_2_names_the_key_and_leaves_no_file() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["--set", "plant.nope=1"],
            "invalid `plant.nope`: is not a known key",
        ),
        (
            &["--set", "plant.mass=nan"],
            "invalid `plant.mass`: must be a finite number, got NaN",
        ),
        (
            &["--set", "plant.mass=-1"],
            "invalid `plant.mass`: must be in (0, 1000], got -1",
        ),
        // Numbers in the shortest form that reads back: huge, tiny,
        // non-finite.
        (
            &["--set", "plant.mass=1e300"],
            "invalid `plant.mass`: must be in (0, 1000], got 1e300",
        ),
        (
            &["--duration", "1e-300"],
            "invalid `duration_s`: must hold at least one control period (1 / 1000 s), got 1e-300",
        ),
        (
            &["--set", "plant.mass=-inf"],
            "invalid `plant.mass`: must be a finite number, got -inf",
        ),
        (
            &["--set", "rk4.substeps=ten"],
            "invalid `rk4.substeps`: invalid type: string \"ten\"",
        ),
        (
            &["--set", "controller.kd=inf"],
            "invalid `controller.kd`: must be a finite number, got inf",
        ),
        (
            &["--set", "sensors.x.noise_std=-1"],
            "invalid `sensors.x.noise_std`: must be 0 or greater",
        ),
        (
            &["--set", "faults[0].end_s=1"],
            "invalid `faults[0]`: index out of range",
        ),
        (
            &["--set", "novalue"],
            "an override must have the form key.path=value",
        ),
        (
            &["--duration", "0"],
            "invalid `duration_s`: must be in (0, 1e6], got 0",
        ),
        (
            &["--duration", "-1"],
            "invalid `duration_s`: must be in (0, 1e6], got -1",
        ),
        (
            &["--duration", "inf"],
            "invalid `duration_s`: must be a finite number, got inf",
        ),
        (
            &["--out", "no/such/dir/run.mcap"],
            "--out no/such/dir/run.mcap: the folder no/such/dir does not exist",
        ),
        (
            &["--out", "same.json", "--summary", "same.json"],
            "--out same.json and --summary same.json are the same file",
        ),
    ];
    for (args, message) in cases {
        let dir = tempfile::tempdir().unwrap();
        let mut all = vec!["run", "reference-cylinder"];
        all.extend_from_slice(args);
        let err = exits_with(dir.path(), &all, 2);
        assert!(err.contains(message), "{args:?}: {err}");
        assert_no_files(dir.path(), &format!("{args:?}"));
    }
    // An unknown scenario, a missing file, a file with a bad key.
    let dir = tempfile::tempdir().unwrap();
    exits_with(dir.path(), &["run", "sync-stepp"], 2);
    let err = exits_with(dir.path(), &["run", "missing.toml"], 2);
    assert!(err.contains("cannot read the scenario file missing.toml"));
    std::fs::write(
        dir.path().join("bad.toml"),
        "name = \"x\"\nduration_s = 1\nbogus = 2\n",
    )
    .unwrap();
    let err = exits_with(dir.path(), &["run", "bad.toml"], 2);
    assert!(err.contains("invalid `bogus`: is not a known key"), "{err}");
    std::fs::write(dir.path().join("broken.toml"), "name = \n").unwrap();
    let err = exits_with(dir.path(), &["run", "broken.toml"], 2);
    assert!(err.contains("not valid TOML"));
    assert_eq!(file_names(dir.path()), ["bad.toml", "broken.toml"]);
    // A usage error (clap) is status 2 too.
    exits_with(dir.path(), &["run", "--duration", "abc"], 2);
    assert_eq!(file_names(dir.path()), ["bad.toml", "broken.toml"]);
}

#[test]
fn a_diverging_run_exits_1_with_a_valid_log() {
    let dir = tempfile::tempdir().unwrap();
    let args = words(
        "run reference-cylinder --set plant.end_stop_stiffness=1e9 \
         --set reference.amplitude=0.2 --set rk4.substeps=1",
    );
    let err = exits_with(dir.path(), &args, 1);
    assert!(
        err.contains("the plant diverged: state `v` became NaN or infinite"),
        "{err}"
    );
    assert!(err.contains("holds the 117 ticks"), "{err}");
    assert_eq!(
        file_names(dir.path()),
        ["reference-cylinder.mcap"],
        "no summary"
    );
    let c = counts(&dir.path().join("reference-cylinder.mcap"));
    assert!(c.values().all(|&n| n == 117), "{c:?}");
}

/// SIGINT, SIGTERM and SIGHUP (ctrlc's `termination` feature) stop the
/// loop: exit status 130, the summary says `interrupted` with the ticks
/// run, and the MCAP file is closed (summary section and footer: `counts`
/// reads the summary's statistics) with one message per channel per tick
/// run. Two or three signals in quick succession (a double Ctrl-C, `kill`
/// of the process and then of its group) end the same way: the later ones
/// never cut the finishing short.
#[cfg(unix)]
#[test]
fn termination_signals_finish_the_log_and_the_summary() {
    let sets: [&[&str]; 5] = [
        &["INT"],
        &["TERM"],
        &["HUP"],
        &["INT", "INT"],
        &["TERM", "INT", "HUP"],
    ];
    for signals in sets {
        let signal = signals.join("+");
        // A long run (1000 simulated seconds, 10^6 ticks: well over a
        // minute in a debug build), interrupted after it started.
        let dir = tempfile::tempdir().unwrap();
        let args = words("run reference-cylinder --duration 1000 --summary s.json --out r.mcap");
        let out = interrupted(dir.path(), &args, "r.mcap", signals);
        assert_eq!(
            out.status.code(),
            Some(130),
            "{signal}: {}",
            text(&out.stderr)
        );
        assert!(text(&out.stderr).contains("interrupted after"), "{signal}");
        let s = summary(&dir.path().join("s.json"));
        assert_eq!(s["interrupted"], true, "{signal}");
        let ticks = s["ticks"].as_u64().unwrap();
        assert!(ticks > 0 && ticks < 1_000_000, "{signal}: {ticks}");
        assert!((s["duration_s"].as_f64().unwrap() - ticks as f64 * 1e-3).abs() < 1e-9);
        let c = counts(&dir.path().join("r.mcap"));
        assert_eq!(c.len(), 5, "{signal}: {c:?}");
        assert!(
            c.values().all(|&n| n == ticks),
            "{signal}: {c:?} vs {ticks}"
        );
        assert_eq!(file_names(dir.path()), ["r.mcap", "s.json"], "{signal}");
    }
}

/// A scenario with cases interrupted in its first case: that case's log is
/// closed with the ticks run, no later case is started, the summary covers
/// what ran.
#[cfg(unix)]
#[test]
fn sigterm_during_a_multi_case_run_closes_the_current_log() {
    let dir = tempfile::tempdir().unwrap();
    let args = words("run soft-rotary --duration 1000 --out sr.mcap");
    let out = interrupted(dir.path(), &args, "sr.a1.fixed.mcap", &["TERM"]);
    assert_eq!(out.status.code(), Some(130), "{}", text(&out.stderr));
    assert_eq!(
        file_names(dir.path()),
        ["soft-rotary.summary.json", "sr.a1.fixed.mcap"]
    );
    let s = summary(&dir.path().join("soft-rotary.summary.json"));
    assert_eq!(s["interrupted"], true);
    let ticks = s["ticks"].as_u64().unwrap();
    assert!(ticks > 0 && ticks < 1_000_000, "{ticks}");
    let c = counts(&dir.path().join("sr.a1.fixed.mcap"));
    assert!(c.values().all(|&n| n == ticks), "{c:?} vs {ticks}");
}

/// A full disk (`/dev/full`) or a path that cannot be created gives a clear
/// message and exit status 1 (2 is for bad input), never a panic; an
/// incomplete log is not left behind (and a device is not removed); a
/// summary that cannot be created fails before the run; a finished log is
/// kept when only writing the summary fails.
#[cfg(target_os = "linux")]
#[test]
fn full_disk_and_unwritable_paths_exit_1_without_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "reference-cylinder"];
        args.extend_from_slice(extra);
        let err = exits_with(dir.path(), &args, 1);
        assert!(!err.contains("panicked"), "{extra:?}: {err}");
        err
    };
    // The log on a full disk: the error of the first flush (64 KiB).
    let err = run(&["--out", "/dev/full", "--summary", "s.json"]);
    assert!(
        err.contains("writing the log file failed: No space left on device"),
        "{err}"
    );
    assert!(
        std::fs::metadata("/dev/full").is_ok(),
        "the device is still there"
    );
    assert_no_files(dir.path(), &err);
    // A log file that cannot be created (no file can be made in /proc).
    let err = run(&["--out", "/proc/pneu-sim-test.mcap", "--summary", "s.json"]);
    assert!(
        err.contains("cannot create the log file /proc/pneu-sim-test.mcap"),
        "{err}"
    );
    assert_no_files(dir.path(), &err);
    // A summary that cannot be created fails before the run: no log either.
    let err = run(&["--out", "r.mcap", "--summary", "/proc/pneu-sim-test.json"]);
    assert!(
        err.contains("cannot create the summary /proc/pneu-sim-test.json"),
        "{err}"
    );
    assert_no_files(dir.path(), &err);
    // A summary on a full disk fails when it is written: the log is
    // complete and kept.
    let err = run(&["--out", "r.mcap", "--summary", "/dev/full"]);
    assert!(err.contains("cannot write the summary /dev/full"), "{err}");
    assert_eq!(file_names(dir.path()), ["r.mcap"]);
    let c = counts(&dir.path().join("r.mcap"));
    assert!(c.values().all(|&n| n == 1000), "{c:?}");
}

/// The soft-rotary scenario's 8 cases: one MCAP log per case (one message
/// per numeric channel per tick, the fault events on their own channel),
/// one summary with the 48 Table I keys; `duration_s` sums the cases.
#[test]
fn soft_rotary_runs_its_eight_cases_into_one_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_ok(dir.path(), "run soft-rotary --duration 0.3");
    // The a2 and b2 faults start after the shortened run: said on stderr.
    let err = text(&out.stderr);
    for (case, start) in [("a2", 2), ("b2", 4)] {
        for model in ["fixed", "variable"] {
            let note = format!(
                "pneu-sim: note: cases.{case}.{model}.faults[0] starts at {start} s, after the last tick of the run (0.299 s): it never acts"
            );
            assert!(err.contains(&note), "{err}");
        }
    }
    assert_eq!(err.matches("note:").count(), 4, "{err}");
    let mut want = Vec::new();
    for case in ["a1", "a2", "b1", "b2"] {
        for model in ["fixed", "variable"] {
            want.push(format!("soft-rotary.{case}.{model}.mcap"));
        }
    }
    let mut expected = want.clone();
    expected.push("soft-rotary.summary.json".into());
    expected.sort();
    assert_eq!(file_names(dir.path()), expected);
    for f in &want {
        let c = counts(&dir.path().join(f));
        for topic in [
            "/reference",
            "/measurement",
            "/plant",
            "/command",
            "/estimates",
            "/diagnostics",
        ] {
            assert_eq!(c.get(topic), Some(&300), "{f} {topic}: {c:?}");
        }
    }
    let s = summary(&dir.path().join("soft-rotary.summary.json"));
    assert_eq!(s["scenario"], "soft-rotary");
    assert!((s["duration_s"].as_f64().unwrap() - 2.4).abs() < 1e-9);
    let m = s["metrics"].as_object().unwrap();
    for case in ["a1", "a2", "b1", "b2"] {
        for model in ["fixed", "variable"] {
            for k in TABLE_I_METRICS {
                let key = format!("{case}.{model}.{k}");
                assert!(m[&key].as_f64().unwrap().is_finite(), "{key}");
            }
        }
    }
}
