use super::*;
use crate::fault::{fault_record_schema, Edge, FaultRecord};
use mcap::MessageStream;
use proptest::prelude::*;

const GROUPS: [(&str, &[&str]); 7] = [
    ("/reference", &["x_ref", "v_ref"]),
    ("/measurement", &["x", "p_a", "p_b"]),
    ("/plant", &["x", "v", "p_a", "p_b"]),
    ("/estimates", &["theta_0", "theta_1"]),
    ("/command", &["u"]),
    ("/diagnostics", &["s", "alpha"]),
    ("/faults", &["dropout_x_0"]),
];

fn values(k: u64, n: usize) -> Vec<f64> {
    (0..n).map(|i| k as f64 * 1e-3 + i as f64).collect()
}

/// Writes `ticks` ticks on the seven groups at 1 kHz.
fn write_log(path: &Path, ticks: u64, options: LogOptions, finish: bool) {
    let mut log = McapLogger::create_with(path, options).unwrap();
    let ids: Vec<ChannelId> = GROUPS
        .iter()
        .map(|(t, f)| log.add_channel(t, f).unwrap())
        .collect();
    for k in 0..ticks {
        let t = k as f64 * 1e-3;
        for (id, (_, f)) in ids.iter().zip(GROUPS) {
            log.write(*id, t, &values(k, f.len())).unwrap();
        }
    }
    if finish {
        let s = log.finish().unwrap();
        assert!(s.messages.values().all(|&n| n == ticks));
    }
}

/// A logger writing the file `name` in a new temporary folder, with the
/// folder's guard (the folder goes with it) and the file's path.
fn temp_logger(name: &str) -> (tempfile::TempDir, PathBuf, McapLogger) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    let log = McapLogger::create(&path).unwrap();
    (dir, path, log)
}

/// Reads every message back and checks channels, schemas, JSON and counts.
fn check_log(path: &Path, ticks: u64) -> mcap::Summary {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let mut topics: Vec<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    topics.sort();
    let mut expected: Vec<String> = GROUPS.iter().map(|(t, _)| t.to_string()).collect();
    expected.sort();
    assert_eq!(topics, expected);
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, ticks * 7);
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for msg in MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let topic = msg.channel.topic.clone();
        let fields = GROUPS.iter().find(|(t, _)| *t == topic).unwrap().1;
        assert_eq!(msg.channel.message_encoding, "json");
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(schema.name, schema_name(&topic));
        let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        let props = schema["properties"].as_object().unwrap();
        assert_eq!(props.len(), fields.len() + 1);
        // Declared by name: the logger cannot know which may be NaN.
        assert!(fields
            .iter()
            .all(|f| props[*f]["type"] == serde_json::json!(["number", "null"])));
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        let obj = v.as_object().unwrap();
        assert_eq!(obj.len(), fields.len() + 1, "exactly the declared fields");
        let k = *counts.get(&topic).unwrap_or(&0);
        assert_eq!(msg.sequence as u64, k);
        assert_eq!(msg.log_time, k * 1_000_000, "ns of simulated time");
        assert_eq!(msg.publish_time, msg.log_time);
        assert_eq!(obj[TIME_FIELD].as_f64().unwrap(), k as f64 * 1e-3);
        for (f, x) in fields.iter().zip(values(k, fields.len())) {
            assert_eq!(obj[*f].as_f64().unwrap(), x, "{topic}.{f} at tick {k}");
        }
        *counts.entry(topic).or_default() += 1;
    }
    assert_eq!(counts.len(), 7);
    assert!(counts.values().all(|&n| n == ticks), "{counts:?}");
    summary
}

#[test]
fn round_trip_channels_schemas_and_counts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let ticks = 3000;
    // Small chunks: several chunks, each zstd-compressed.
    let opts = LogOptions {
        chunk_size_bytes: 64 << 10,
        compression: LogCompression::Zstd,
    };
    write_log(&path, ticks, opts, true);
    let summary = check_log(&path, ticks);
    assert!(
        summary.chunk_indexes.len() > 3,
        "{}",
        summary.chunk_indexes.len()
    );
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        assert!(c.compressed_size < c.uncompressed_size / 3);
    }
    // lz4 and uncompressed work too.
    for (compression, name) in [(LogCompression::Lz4, "lz4"), (LogCompression::None, "")] {
        let other = dir.path().join(format!("{compression}.mcap"));
        write_log(
            &other,
            ticks,
            LogOptions {
                compression,
                ..opts
            },
            true,
        );
        let s = check_log(&other, ticks);
        assert!(s.chunk_indexes.len() > 3);
        assert!(s.chunk_indexes.iter().all(|c| c.compression == name));
    }
}

#[test]
fn the_default_is_zstd_in_1_mib_chunks() {
    let o = LogOptions::default();
    assert_eq!(o.compression, LogCompression::Zstd);
    assert_eq!(o.chunk_size_bytes, 1 << 20);
}

#[test]
fn compression_names_parse_and_print() {
    for (c, name) in [
        (LogCompression::Zstd, "zstd"),
        (LogCompression::Lz4, "lz4"),
        (LogCompression::None, "none"),
    ] {
        assert_eq!(name.parse::<LogCompression>().unwrap(), c);
        assert_eq!(c.to_string(), name);
        assert!(LogCompression::NAMES.contains(&name));
    }
    let e = "gzip".parse::<LogCompression>().unwrap_err();
    assert_eq!(
        e.to_string(),
        "unknown log compression `gzip`: expected one of zstd, lz4, none"
    );
    assert!("ZSTD".parse::<LogCompression>().is_err());
    assert!("".parse::<LogCompression>().is_err());
}

/// One step of a log.
#[derive(Debug, Clone)]
enum Op {
    /// A numeric channel with `n` fields (its schema repeats one of
    /// another channel with the same fields), or an event channel.
    Channel { n: u8, event: bool },
    /// A message on the channel `pick % channels` at `t` (s), with values
    /// from `seed`; an event message of `len` bytes on an event channel.
    Message {
        pick: u8,
        t: f64,
        seed: u32,
        len: u16,
    },
    /// A metadata record with `k % 3` entries.
    Metadata(u8),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => (0u8..4, any::<bool>()).prop_map(|(n, event)| Op::Channel { n, event }),
        12 => (any::<u8>(), 0.0f64..5.0, any::<u32>(), 0u16..2000)
            .prop_map(|(pick, t, seed, len)| Op::Message { pick, t, seed, len }),
        1 => any::<u8>().prop_map(Op::Metadata),
    ]
}

fn compression() -> impl Strategy<Value = LogCompression> {
    prop_oneof![
        Just(LogCompression::Zstd),
        Just(LogCompression::Lz4),
        Just(LogCompression::None),
    ]
}

/// A message as read back: topic, log time (ns), sequence, JSON text.
type Read = (String, u64, u32, String);

/// Writes `ops` to an in-memory log; returns its bytes and the messages
/// in writing order.
fn write_ops(ops: &[Op], options: LogOptions) -> (Vec<u8>, Vec<Read>) {
    const FIELDS: [&str; 3] = ["a", "b", "c"];
    let mut log = McapLogger::from_writer(io::Cursor::new(Vec::new()), options).unwrap();
    let mut channels: Vec<(ChannelId, String, Option<usize>, u32)> = Vec::new();
    let mut expected = Vec::new();
    for op in ops {
        match *op {
            Op::Channel { n, event } => {
                let topic = format!("/ch{}", channels.len());
                let (id, fields) = if event {
                    let schema = serde_json::json!({"type": "object"});
                    let id = log.add_json_channel(&topic, "pneu.event", &schema).unwrap();
                    (id, None)
                } else {
                    let n = usize::from(n % 4);
                    (log.add_channel(&topic, &FIELDS[..n]).unwrap(), Some(n))
                };
                channels.push((id, topic, fields, 0));
            }
            Op::Message { pick, t, seed, len } if !channels.is_empty() => {
                let n_channels = channels.len();
                let (id, topic, fields, sequence) = &mut channels[usize::from(pick) % n_channels];
                let text = match *fields {
                    Some(n) => {
                        let v: Vec<f64> =
                            (0..n).map(|i| f64::from(seed) * 1e-3 + i as f64).collect();
                        log.write(*id, t, &v).unwrap();
                        let num = |x: f64| serde_json::to_string(&x).unwrap();
                        let mut text = format!("{{\"{TIME_FIELD}\":{}", num(t));
                        for (f, x) in FIELDS.iter().zip(&v) {
                            text.push_str(&format!(",\"{f}\":{}", num(*x)));
                        }
                        text + "}"
                    }
                    None => {
                        let v =
                            serde_json::json!({"seed": seed, "pad": "x".repeat(usize::from(len))});
                        log.write_json(*id, t, &v).unwrap();
                        serde_json::to_string(&v).unwrap()
                    }
                };
                expected.push((topic.clone(), (t * 1e9).round() as u64, *sequence, text));
                *sequence += 1;
            }
            Op::Message { .. } => {}
            Op::Metadata(k) => {
                let entries = (0..k % 3)
                    .map(|i| (format!("key{i}"), format!("value {k} {i}")))
                    .collect();
                log.write_metadata(&format!("meta{k}"), &entries).unwrap();
            }
        }
    }
    log.finish().unwrap();
    (log.into_inner().unwrap().into_inner(), expected)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn any_sequence_reads_back_whole_for_every_compression(
        ops in prop::collection::vec(op(), 0..400),
        compression in compression(),
        chunk_size_bytes in 1u64..20_000,
    ) {
        let options = LogOptions { chunk_size_bytes, compression };
        let (bytes, expected) = write_ops(&ops, options);
        let got: Vec<Read> = MessageStream::new(&bytes)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                prop_assert_eq!(m.publish_time, m.log_time);
                Ok((
                    m.channel.topic.clone(),
                    m.log_time,
                    m.sequence,
                    String::from_utf8(m.data.into_owned()).unwrap(),
                ))
            })
            .collect::<Result<_, _>>()?;
        prop_assert_eq!(&got, &expected);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
        let stats = summary.stats.as_ref().unwrap();
        prop_assert_eq!(stats.message_count, expected.len() as u64);
        let channels = ops.iter().filter(|o| matches!(o, Op::Channel { .. })).count();
        prop_assert_eq!(summary.channels.len(), channels);
        let metadata: Vec<String> = ops
            .iter()
            .filter_map(|o| match o {
                Op::Metadata(k) => Some(format!("meta{k}")),
                _ => None,
            })
            .collect();
        let names: Vec<String> = summary.metadata_indexes.iter().map(|m| m.name.clone()).collect();
        prop_assert_eq!(names, metadata);
        let name = match compression {
            LogCompression::None => "",
            c => c.name(),
        };
        prop_assert!(summary.chunk_indexes.iter().all(|c| c.compression == name));
        let indexed: u64 = summary
            .chunk_indexes
            .iter()
            .filter(|c| !c.message_index_offsets.is_empty())
            .map(|c| {
                let index = summary.read_message_indexes(&bytes, c).unwrap();
                index.values().map(Vec::len).sum::<usize>() as u64
            })
            .sum();
        prop_assert_eq!(indexed, expected.len() as u64, "every message is indexed");
    }
}

#[test]
fn a_length_past_u32_is_an_error_that_names_the_field() {
    // A 4 GiB string cannot be made in a test: the bound, the map's
    // length and the message are checked on lengths.
    assert!(fits_u32(u32::MAX as usize, "a channel topic").is_ok());
    let e = fits_u32(u32::MAX as usize + 1, "a channel topic").unwrap_err();
    assert!(matches!(e, LogError::TooLong { what: "a channel topic", bytes } if bytes == 1 << 32));
    assert_eq!(
        e.to_string(),
        "a channel topic of 4294967296 bytes does not fit an MCAP u32 length"
    );
    let mut map = BTreeMap::new();
    assert_eq!(map_len(&map), 0);
    map.insert("ab".to_owned(), "cde".to_owned());
    map.insert("f".to_owned(), String::new());
    assert_eq!(map_len(&map), (8 + 5) + (8 + 1));
    let mut log =
        McapLogger::from_writer(io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    log.write_metadata("pneu.scenario", &map).unwrap();
    log.finish().unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes[0].name, "pneu.scenario");
    let meta = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap();
    assert_eq!(meta.metadata, map);
}

#[test]
fn a_message_on_an_unknown_channel_is_an_error() {
    let mut log =
        McapLogger::from_writer(io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let id = log.add_channel("/plant", &["x"]).unwrap();
    let ev = log
        .add_json_channel("/fault_events", "pneu.fault_event", &fault_record_schema())
        .unwrap();
    assert!(matches!(
        log.write(ChannelId(7), 0.0, &[1.0]),
        Err(LogError::UnknownChannel(ChannelId(7)))
    ));
    assert!(matches!(
        log.write_json(ChannelId(7), 0.0, &1),
        Err(LogError::UnknownChannel(_))
    ));
    assert!(matches!(
        log.write_pairs(ChannelId(7), 0.0, &[("x", 1.0)]),
        Err(LogError::UnknownChannel(_))
    ));
    // The logger stays usable and the refused messages are not in it.
    log.write(id, 0.0, &[1.0]).unwrap();
    log.write_json(ev, 0.0, &serde_json::json!({"t_s": 0.0}))
        .unwrap();
    log.finish().unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 2);
}

#[test]
fn number_texts_are_serde_json_s() {
    assert_eq!(
        TIME_PREFIX,
        format!("{{\"{TIME_FIELD}\":").as_bytes(),
        "the prefix spells the time field"
    );
    // Edge values, then enough pseudo-random ones (and repeats) that
    // every cache slot is hit, missed and overwritten.
    let mut values = vec![
        0.0,
        -0.0,
        1.0,
        -1.5e-300,
        f64::MIN_POSITIVE,
        5e-324,
        f64::MAX,
        f64::MIN,
        0.1,
        1e16,
        123456789.0,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut rng = pneu_testkit::XorShift64(0x2545_f491_4f6c_dd1d);
    for _ in 0..5000 {
        let x = rng.next_u64();
        values.push(f64::from_bits(x));
        values.push((x % 1000) as f64 * 1e-3);
    }
    let mut cache = NumberCache::new();
    for round in 0..2 {
        for v in &values {
            let mut out = Vec::new();
            cache.push(*v, &mut out);
            let want = serde_json::to_string(v).unwrap();
            assert_eq!(
                std::str::from_utf8(&out).unwrap(),
                want,
                "{v:e}, round {round}"
            );
        }
    }
}

#[test]
fn dropped_without_finish_is_still_complete() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    write_log(&path, 500, LogOptions::default(), false);
    check_log(&path, 500);
}

#[test]
fn an_argument_the_writer_refuses_leaves_the_logger_usable() {
    // A string past 4 GiB cannot be made in a test; the writer's
    // refusals all go through `guarded`, which is what decides.
    let mut log =
        McapLogger::from_writer(io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let id = log.add_channel("/plant", &["x"]).unwrap();
    log.write(id, 0.0, &[0.5]).unwrap();
    let refused = log.guarded(|_| {
        Err::<(), _>(LogError::TooLong {
            what: "a channel topic",
            bytes: 1 << 33,
        })
    });
    assert_eq!(
        refused.unwrap_err().to_string(),
        "a channel topic of 8589934592 bytes does not fit an MCAP u32 length"
    );
    let refused = log.guarded(|_| Err::<(), _>(LogError::Mcap(mcap::McapError::TooManyChannels)));
    assert!(matches!(refused, Err(LogError::Mcap(_))));
    log.write(id, 1e-3, &[0.25]).unwrap();
    let other = log.add_channel("/command", &["u"]).unwrap();
    log.write(other, 1e-3, &[1.0]).unwrap();
    log.finish().unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 3);

    // A write error, by contrast, stops the log.
    let mut log =
        McapLogger::from_writer(io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let id = log.add_channel("/plant", &["x"]).unwrap();
    let failed = log.guarded(|_| Err::<(), _>(LogError::Io(io::Error::other("disk full"))));
    assert!(matches!(failed, Err(LogError::Io(_))));
    assert!(matches!(log.write(id, 0.0, &[0.5]), Err(LogError::Failed)));
}

#[test]
fn dropped_while_unwinding_is_still_complete() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("panic.mcap");
    let p = path.clone();
    let r = std::panic::catch_unwind(move || {
        let mut log = McapLogger::create(&p).unwrap();
        let id = log.add_channel("/plant", &["x"]).unwrap();
        for k in 0..20 {
            log.write(id, k as f64 * 1e-3, &[0.5]).unwrap();
        }
        panic!("plant diverged");
    });
    assert!(r.is_err());
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.stats.unwrap().message_count, 20);
}

#[test]
fn non_finite_values_are_written_as_null() {
    let (_dir, path, mut log) = temp_logger("nan.mcap");
    let id = log
        .add_channel("/measurement", &["a", "b", "c", "d"])
        .unwrap();
    log.write(
        id,
        0.0,
        &[f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.5e-300],
    )
    .unwrap();
    log.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let msg = MessageStream::new(&bytes).unwrap().next().unwrap().unwrap();
    let text = std::str::from_utf8(&msg.data).unwrap();
    assert_eq!(
        text,
        r#"{"t_s":0.0,"a":null,"b":null,"c":null,"d":-1.5e-300}"#
    );
    let schema: serde_json::Value =
        serde_json::from_slice(&msg.channel.schema.as_ref().unwrap().data).unwrap();
    for f in ["a", "b", "c", "d"] {
        assert_eq!(
            schema["properties"][f]["type"],
            serde_json::json!(["number", "null"])
        );
        assert!(schema["properties"][f]["description"]
            .as_str()
            .unwrap()
            .contains("NaN or infinite"));
    }
}

#[test]
fn declared_fields_type_null_only_where_said() {
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let id = log
        .add_fields_channel(
            "/measurement",
            &[
                Field::finite("x"),
                Field::nullable("tof", "null between samples"),
                Field::finite("flag").described("1 while on, else 0"),
            ],
        )
        .unwrap();
    log.write(id, 0.0, &[0.1, f64::NAN, 1.0]).unwrap();
    log.finish().unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    let msg = MessageStream::new(&bytes).unwrap().next().unwrap().unwrap();
    assert_eq!(
        std::str::from_utf8(&msg.data).unwrap(),
        r#"{"t_s":0.0,"x":0.1,"tof":null,"flag":1.0}"#
    );
    let schema: serde_json::Value =
        serde_json::from_slice(&msg.channel.schema.as_ref().unwrap().data).unwrap();
    let p = &schema["properties"];
    assert_eq!(schema["$schema"], SCHEMA_DIALECT);
    assert_eq!(p["x"]["type"], "number");
    assert_eq!(p["x"]["description"], "m (piston position)");
    assert_eq!(p["tof"]["type"], serde_json::json!(["number", "null"]));
    assert_eq!(
        p["tof"]["description"],
        "m (time-of-flight distance); null between samples"
    );
    assert_eq!(p["flag"]["type"], "number");
    assert_eq!(p["flag"]["description"], "1 while on, else 0");
    assert_eq!(
        schema["required"],
        serde_json::json!(["t_s", "x", "tof", "flag"])
    );
}

#[test]
fn units_follow_the_signal_names() {
    assert_eq!(
        unit_of("cyl2_p_a_applied"),
        Some("Pa absolute (chamber pressure)")
    );
    assert_eq!(unit_of("x_ref_ddot"), Some("m/s^2"));
    assert_eq!(unit_of("theta_ref_dot"), Some("rad/s"));
    assert_eq!(unit_of("x_ref_jerk"), None);
    assert_eq!(unit_of("cylx_p_a"), None);
    assert_eq!(unit_of("unknown"), None);
}

#[test]
fn event_channel_and_metadata() {
    let (_dir, path, mut log) = temp_logger("events.mcap");
    let flags = log
        .add_channel("/faults", &[crate::scenario::FAULTS_ACTIVE_FIELD])
        .unwrap();
    log.write(flags, 0.0, &[0.0]).unwrap();
    let ev = log
        .add_json_channel("/fault_events", "pneu.fault_event", &fault_record_schema())
        .unwrap();
    let rec = FaultRecord {
        t_s: 2.0,
        event: 0,
        edge: Edge::Start,
        kind: "dropout",
        target: "tof".into(),
        cause: "hand in the beam".into(),
        start_s: 2.0,
        end_s: None,
    };
    log.write_json(ev, 2.0, &rec).unwrap();
    let mut meta = BTreeMap::new();
    meta.insert("scenario".to_owned(), "sync-step".to_owned());
    log.write_metadata("pneu.scenario", &meta).unwrap();
    assert!(matches!(
        log.write(ev, 0.0, &[]),
        Err(LogError::WrongChannelKind { .. })
    ));
    log.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes.len(), 1);
    assert_eq!(summary.metadata_indexes[0].name, "pneu.scenario");
    let msg = MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/fault_events")
        .unwrap();
    assert_eq!(msg.log_time, 2_000_000_000);
    let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
    assert_eq!(v["edge"], "start");
    assert_eq!(v["cause"], "hand in the beam");
    assert!(v["end_s"].is_null());
}

#[test]
fn misuse_gives_errors_and_keeps_the_log_usable() {
    let (_dir, _, mut log) = temp_logger("misuse.mcap");
    let id = log.add_channel("/plant", &["x", "v"]).unwrap();
    assert!(matches!(
        log.add_channel("/plant", &["y"]),
        Err(LogError::BadTopic(_))
    ));
    assert!(matches!(
        log.add_channel("", &["y"]),
        Err(LogError::BadTopic(_))
    ));
    for bad in [
        &["x", "x"][..],
        &["t_s"],
        &[""],
        &["1x"],
        &["a.b"],
        &["a b"],
    ] {
        assert!(
            matches!(
                log.add_channel("/other", bad),
                Err(LogError::BadField { .. })
            ),
            "{bad:?}"
        );
    }
    let e = log.write(id, 0.0, &[1.0]).unwrap_err();
    assert_eq!(e.to_string(), "channel `/plant` has 2 fields, got 1 values");
    for t in [-1e-3, f64::NAN, f64::INFINITY, 1e12] {
        assert!(
            matches!(log.write(id, t, &[1.0, 2.0]), Err(LogError::BadTime { .. })),
            "{t}"
        );
    }
    assert!(matches!(
        log.write(ChannelId(99), 0.0, &[]),
        Err(LogError::UnknownChannel(_))
    ));
    log.write(id, 0.001, &[1.0, 2.0]).unwrap();
    assert_eq!(log.message_count(id), 1);
    // Pairs must name the declared fields in order.
    log.write_pairs(id, 0.002, &[("x", 1.0), ("v", 2.0)])
        .unwrap();
    assert!(matches!(
        log.write_pairs(id, 0.003, &[("v", 1.0), ("x", 2.0)]),
        Err(LogError::BadField { field, .. }) if field == "v"
    ));
    assert!(matches!(
        log.write_pairs(id, 0.003, &[("x", 1.0)]),
        Err(LogError::FieldCount { .. })
    ));
    let s = log.finish().unwrap();
    assert_eq!(s.messages["/plant"], 2);
    assert_eq!(log.finish().unwrap(), s, "finish is idempotent");
    assert!(matches!(
        log.write(id, 0.002, &[1.0, 2.0]),
        Err(LogError::Finished)
    ));
    assert!(matches!(
        log.add_channel("/late", &["x"]),
        Err(LogError::Finished)
    ));
}

#[test]
fn unwritable_path_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/folder/run.mcap");
    let e = McapLogger::create(&missing).unwrap_err();
    assert!(matches!(e, LogError::Create { .. }));
    assert!(e.to_string().contains("no/such/folder/run.mcap"), "{e}");
    // A folder where the file should be.
    assert!(matches!(
        McapLogger::create(dir.path()),
        Err(LogError::Create { .. })
    ));
}

/// A sink that fails with "no space left" once `room` bytes are used.
struct SmallDisk {
    data: io::Cursor<Vec<u8>>,
    room: u64,
}
impl Write for SmallDisk {
    fn write(&mut self, b: &[u8]) -> io::Result<usize> {
        if self.data.position() + b.len() as u64 > self.room {
            return Err(io::Error::from_raw_os_error(28));
        }
        self.data.write(b)
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[test]
fn full_disk_mid_run_is_an_error_not_a_panic() {
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let disk = SmallDisk {
            data: io::Cursor::new(Vec::new()),
            room: 20_000,
        };
        let opts = LogOptions {
            chunk_size_bytes: 4096,
            compression,
        };
        let mut log = McapLogger::from_writer(disk, opts).unwrap();
        let id = log
            .add_channel("/plant", &["x", "v", "p_a", "p_b"])
            .unwrap();
        let mut written = 0u64;
        let err = loop {
            let x = (written as f64 * 0.37).sin();
            match log.write(id, written as f64 * 1e-3, &[x, 0.2 * x, 3e5 + x, 2e5 - x]) {
                Ok(()) => written += 1,
                Err(e) => break e,
            }
            assert!(
                written < 1_000_000,
                "{compression}: the small disk never filled"
            );
        };
        assert!(
            written > 10,
            "{compression}: some ticks fit before the disk filled"
        );
        assert!(
            matches!(&err, LogError::Io(io) if io.raw_os_error() == Some(28)),
            "{compression}: {err:?}"
        );
        assert!(
            err.to_string().starts_with("writing the log file failed"),
            "{err}"
        );
        assert!(matches!(
            log.write(id, 0.0, &[0.0; 4]),
            Err(LogError::Failed)
        ));
        assert!(matches!(log.finish(), Err(LogError::Failed)));
        drop(log); // no panic in Drop either
    }
}

#[cfg(target_os = "linux")]
#[test]
fn dev_full_is_an_error_not_a_panic() {
    // /dev/full accepts the open and fails every write with ENOSPC:
    // the error shows at the first flush, whichever step that is.
    let run = || -> Result<(), LogError> {
        let mut log = McapLogger::create("/dev/full")?;
        let id = log.add_channel("/plant", &["x"])?;
        for k in 0..100_000u64 {
            log.write(id, k as f64 * 1e-3, &[0.1])?;
        }
        log.finish().map(|_| ())
    };
    let e = run().unwrap_err();
    assert!(
        matches!(&e, LogError::Io(io) if io.raw_os_error() == Some(28)),
        "{e:?}"
    );
}

#[test]
fn in_memory_log_returns_its_bytes() {
    let mut log =
        McapLogger::from_writer(io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let id = log.add_channel("/command", &["u"]).unwrap();
    for k in 0..10 {
        log.write(id, k as f64 * 1e-3, &[0.5]).unwrap();
    }
    assert_eq!(log.path(), None);
    assert_eq!(log.finish().unwrap().path, None);
    let bytes = log.into_inner().unwrap().into_inner();
    let n = MessageStream::new(&bytes).unwrap().count();
    assert_eq!(n, 10);
}

#[test]
fn stop_flag_logic() {
    let flag = StopFlag::new();
    let other = flag.clone();
    assert!(!flag.is_stop_requested());
    std::thread::spawn(move || other.request_stop())
        .join()
        .unwrap();
    assert!(flag.is_stop_requested(), "clones share the flag");
    flag.clear();
    assert!(!flag.is_stop_requested());
    // A loop that polls the flag stops at the tick after the request and
    // still finishes a readable log.
    let (_dir, _, mut log) = temp_logger("stopped.mcap");
    let id = log.add_channel("/plant", &["x"]).unwrap();
    let mut ticks = 0u64;
    while !flag.is_stop_requested() && ticks < 1_000_000 {
        log.write(id, ticks as f64 * 1e-3, &[0.0]).unwrap();
        ticks += 1;
        if ticks == 250 {
            flag.request_stop();
        }
    }
    assert_eq!(ticks, 250);
    assert_eq!(log.finish().unwrap().messages["/plant"], 250);
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_set_the_installed_flag() {
    let flag = install_interrupt_handler().unwrap();
    let again = install_interrupt_handler().unwrap();
    flag.clear();
    for sig in ["-INT", "-TERM"] {
        assert!(!again.is_stop_requested());
        let status = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("kill {sig} {}", std::process::id()))
            .status()
            .unwrap();
        assert!(status.success());
        let t0 = std::time::Instant::now();
        while !flag.is_stop_requested() && t0.elapsed().as_secs() < 10 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        assert!(
            again.is_stop_requested(),
            "{sig}: the same flag is returned"
        );
        flag.clear();
    }
}
