//! `pneu-sim run` with a `replay` controller, as a subprocess: a log of the
//! command replayed through the same plant gives the same plant metrics,
//! and a bad recording exits with status 2, a message naming the file, the
//! channel and the time, and no file written.

use std::path::Path;
use std::process::{Command, Output};

fn pneu_sim(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pneu-sim"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn summary(dir: &Path, name: &str) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join(name)).unwrap()).unwrap()
}

/// The reference-cylinder scenario file with its controller replaced by a
/// replay of `file`.
fn replay_scenario(file: &str) -> String {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/reference-cylinder.toml"),
    )
    .unwrap();
    let mut table: toml::Table = toml::from_str(&text).unwrap();
    table.insert("name".into(), "replayed".into());
    let mut controller = toml::Table::new();
    controller.insert("kind".into(), "replay".into());
    controller.insert("file".into(), file.into());
    table.insert("controller".into(), controller.into());
    toml::to_string(&table).unwrap()
}

#[test]
fn a_replayed_log_gives_the_recorded_runs_plant_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let out = pneu_sim(
        dir.path(),
        &[
            "run",
            "reference-cylinder",
            "--duration",
            "0.3",
            "--out",
            "rec.mcap",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(dir.path().join("replay.toml"), replay_scenario("rec.mcap")).unwrap();
    let out = pneu_sim(dir.path(), &["run", "replay.toml", "--duration", "0.3"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = summary(dir.path(), "reference-cylinder.summary.json");
    let rep = summary(dir.path(), "replayed.summary.json");
    assert_eq!(
        rec["final_state"], rep["final_state"],
        "the plant ends bit for bit where it did"
    );
    for key in ["u_rms", "u_total_variation"] {
        assert_eq!(rec["metrics"][key], rep["metrics"][key], "{key}");
    }
    assert!(dir.path().join("replayed.mcap").is_file());
}

#[test]
fn a_recording_shorter_than_the_run_is_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut csv = String::from("t,command.u\n");
    for k in 0..100 {
        csv.push_str(&format!("{},0.1\n", f64::from(k) * 1e-3));
    }
    std::fs::write(dir.path().join("rig.csv"), csv).unwrap();
    std::fs::write(dir.path().join("replay.toml"), replay_scenario("rig.csv")).unwrap();
    let out = pneu_sim(dir.path(), &["run", "replay.toml", "--duration", "0.5"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("controller.file"), "{err}");
    assert!(
        err.contains("rig.csv, channel `/command`: ends at t = 0.099 s"),
        "{err}"
    );
    let mut files: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files, ["replay.toml", "rig.csv"]);
}
