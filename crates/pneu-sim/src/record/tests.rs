use super::*;
use crate::log::{LogOptions, McapLogger};

#[test]
fn columns_share_the_time_and_keep_order() {
    let mut r = Recorder::with_capacity(3);
    let a = r.add_channel("/plant", &["x", "v"]).unwrap();
    let b = r.add_channel("/command", &["u"]).unwrap();
    for k in 0..3 {
        let t = k as f64 * 1e-3;
        r.write(a, t, &[k as f64, -(k as f64)]).unwrap();
        r.write(b, t, &[f64::NAN]).unwrap();
    }
    assert_eq!(r.message_count(a), 3);
    assert_eq!(r.column("t").unwrap(), &[0.0, 1e-3, 2e-3]);
    assert_eq!(r.column("plant.v").unwrap(), &[0.0, -1.0, -2.0]);
    assert!(r.column("command.u").unwrap().iter().all(|x| x.is_nan()));
    assert!(r.column("command.t_s").is_none());
    let cols = r.into_columns();
    let names: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["t", "plant.x", "plant.v", "command.u"]);
}

#[test]
fn a_channel_on_other_times_gets_its_own_time_column() {
    let mut r = Recorder::new();
    let a = r.add_channel("/a", &["x"]).unwrap();
    let b = r.add_channel("/b/c", &["y"]).unwrap();
    r.write(a, 0.0, &[1.0]).unwrap();
    r.write(b, 0.5, &[2.0]).unwrap();
    let cols = r.into_columns();
    let names: Vec<&str> = cols.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["t", "a.x", "b.c.t_s", "b.c.y"]);
    assert_eq!(cols[2].1, [0.5]);
}

#[test]
fn rejects_what_the_mcap_logger_rejects() {
    let mut r = Recorder::new();
    let a = r.add_channel("/a", &["x"]).unwrap();
    assert!(matches!(
        r.add_channel("/a", &["y"]),
        Err(LogError::BadTopic(_))
    ));
    assert!(matches!(
        r.add_channel("/b", &["t_s"]),
        Err(LogError::BadField { .. })
    ));
    assert!(matches!(
        r.write(a, 0.0, &[1.0, 2.0]),
        Err(LogError::FieldCount {
            expected: 1,
            got: 2,
            ..
        })
    ));
    assert!(matches!(
        r.write(a, f64::NAN, &[1.0]),
        Err(LogError::BadTime { .. })
    ));
    let e = r
        .add_json_channel("/e", "s", &serde_json::json!({}))
        .unwrap();
    assert!(matches!(
        r.write(e, 0.0, &[1.0]),
        Err(LogError::WrongChannelKind { .. })
    ));
    r.write_json(e, 0.25, &serde_json::json!({"k": 1})).unwrap();
    assert_eq!(r.events()[0].t_s, 0.25);
    let s = r.finish().unwrap();
    assert_eq!(s.messages["/e"], 1);
    assert_eq!(s.messages["/a"], 0);
    assert!(matches!(r.write(a, 0.0, &[1.0]), Err(LogError::Finished)));
}

#[test]
fn tee_writes_both_sinks_with_the_file_summary() {
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let mut rec = Recorder::new();
    {
        let mut tee = Tee::new(&mut log, &mut rec);
        let a = tee.add_channel("/a", &["x"]).unwrap();
        let e = tee
            .add_json_channel("/e", "pneu.e", &serde_json::json!({"type": "object"}))
            .unwrap();
        tee.write(a, 0.0, &[1.5]).unwrap();
        tee.write(a, 0.001, &[2.5]).unwrap();
        tee.write_json(e, 0.001, &serde_json::json!({"k": 2}))
            .unwrap();
        let s = tee.finish().unwrap();
        assert_eq!(s.messages["/a"], 2);
        assert_eq!(s.messages["/e"], 1);
    }
    assert_eq!(rec.column("a.x").unwrap(), &[1.5, 2.5]);
    assert_eq!(rec.events().len(), 1);
    let bytes = log.into_inner().unwrap().into_inner();
    let stats = mcap::Summary::read(&bytes).unwrap().unwrap().stats.unwrap();
    assert_eq!(stats.message_count, 3);
}
