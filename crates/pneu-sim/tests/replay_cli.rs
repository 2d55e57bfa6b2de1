//! `pneu-sim run` with a `replay` controller, as a subprocess: a log of the
//! command replayed through the same plant gives the same plant metrics,
//! and a bad recording exits with status 2, a message naming the file, the
//! channel and the time, and no file written.

mod cli_support;

use cli_support::{files, pneu_sim, run_ok, summary, text};
use std::path::Path;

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
    run_ok(
        dir.path(),
        "run reference-cylinder --duration 0.3 --out rec.mcap",
    );
    std::fs::write(dir.path().join("replay.toml"), replay_scenario("rec.mcap")).unwrap();
    run_ok(dir.path(), "run replay.toml --duration 0.3");
    let rec = summary(&dir.path().join("reference-cylinder.summary.json"));
    let rep = summary(&dir.path().join("replayed.summary.json"));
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
    let err = text(&out.stderr);
    assert!(err.contains("controller.file"), "{err}");
    assert!(
        err.contains("rig.csv, channel `/command`: ends at t = 0.099 s"),
        "{err}"
    );
    assert_eq!(files(dir.path()), ["replay.toml", "rig.csv"]);
}
