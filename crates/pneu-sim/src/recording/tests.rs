//! Reading recordings: MCAP logs of pneu-sim read back exactly, CSV tables,
//! and the structural refusals.

use super::*;
use crate::log::{McapLogger, SignalSink};

fn write(dir: &Path, name: &str, text: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn an_mcap_channel_reads_back_the_values_written_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("log.mcap");
    let mut log = McapLogger::create(&path).unwrap();
    let mut meta = BTreeMap::new();
    meta.insert(
        "toml".to_owned(),
        "[plant]\nkind = \"cylinder\"\n".to_owned(),
    );
    log.write_metadata("pneu.scenario", &meta).unwrap();
    let a = log.add_channel("/a", &["x", "y"]).unwrap();
    let b = log.add_channel("/b", &["z"]).unwrap();
    let values = [0.1, 1.0 / 3.0, -2.5e-300, f64::NAN];
    for (k, v) in values.iter().enumerate() {
        let t = k as f64 * 1e-3;
        log.write(a, t, &[*v, -*v]).unwrap();
        log.write(b, t, &[7.0]).unwrap();
    }
    log.finish().unwrap();
    let r = RecordedChannel::read(&path, None, "/a", None).unwrap();
    assert_eq!(r.field_names(), ["x", "y"]);
    assert_eq!(r.time_s, [0.0, 1e-3, 2e-3, 3e-3]);
    for (got, want) in r.fields["x"].iter().zip(values) {
        assert_eq!(
            got.to_bits(),
            want.to_bits(),
            "NaN is written as null, read as NaN"
        );
    }
    assert_eq!(r.recorded_plant_kind().as_deref(), Some("cylinder"));
    let by_log_time = RecordedChannel::read(&path, None, "/a", Some(LOG_TIME)).unwrap();
    assert_eq!(by_log_time.time_s[3], 3e-3);
    let e = RecordedChannel::read(&path, None, "/c", None).unwrap_err();
    assert_eq!(e.channel, "/c");
    assert!(e.reason.contains("topics with messages: /a, /b"), "{e}");
    let e = RecordedChannel::read(&path, None, "/a", Some("time")).unwrap_err();
    assert!(e.reason.contains("no time field `time`"), "{e}");
}

#[test]
fn a_csv_table_reads_a_channel_by_its_column_prefix() {
    let dir = tempfile::tempdir().unwrap();
    let text = b"t,command.u,\"command.u_applied\",plant.x\n0,1.5,1.25,0.1\n0.001, nan ,,0.2\n";
    let p = write(dir.path(), "r.csv", text);
    let r = RecordedChannel::read(&p, None, "/command", None).unwrap();
    assert_eq!(r.field_names(), ["u", "u_applied"]);
    assert_eq!(r.time_s, [0.0, 0.001]);
    assert_eq!(r.fields["u"][0], 1.5);
    assert!(r.fields["u"][1].is_nan() && r.fields["u_applied"][1].is_nan());
    let all = RecordedChannel::read(&p, Some(RecordingFormat::Csv), "", None).unwrap();
    assert_eq!(
        all.field_names(),
        ["command.u", "command.u_applied", "plant.x"]
    );
    assert!(all.scenario_toml.is_none());
}

#[test]
fn malformed_csv_tables_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&[u8], &str); 6] = [
        (b"", "is empty"),
        (b"t,u\n", "no rows"),
        (b"time,u\n0,1\n", "no time column `t` (columns: time, u)"),
        (b"t,u\n0,1\n1\n", "line 3 has 1 cells, the header 2"),
        (b"t,u\n0,abc\n", "line 2, column `u`: `abc` is not a number"),
        (b"t,u\n\xff\n", "is not UTF-8"),
    ];
    for (text, want) in cases {
        let p = write(dir.path(), "bad.csv", text);
        let e = RecordedChannel::read(&p, None, "", None).unwrap_err();
        assert!(e.reason.contains(want), "{want}: {e}");
        assert!(e.to_string().contains("bad.csv"), "{e}");
    }
}

#[test]
fn a_file_that_is_not_mcap_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "x.mcap", b"t,u\n0,1\n");
    let e = RecordedChannel::read(&p, None, "/command", None).unwrap_err();
    assert!(e.reason.contains("not a complete MCAP file"), "{e}");
}
