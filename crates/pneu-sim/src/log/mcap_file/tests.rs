use super::*;
use mcap::records::{MessageHeader, Metadata};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::io::Cursor;

/// One step of a log, applied to both writers.
#[derive(Debug, Clone)]
enum Op {
    /// A schema (one of four contents: repeats must get the same id)
    /// and a channel on it.
    Channel(u8),
    /// A message of `len` bytes on the channel `pick % channels`, at
    /// `t` ns.
    Message {
        pick: u8,
        t: u64,
        len: u16,
    },
    Metadata(u8),
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        1 => (0u8..4).prop_map(Op::Channel),
        12 => (any::<u8>(), 0u64..5_000_000, 0u16..300)
            .prop_map(|(pick, t, len)| Op::Message { pick, t, len }),
        1 => any::<u8>().prop_map(Op::Metadata),
    ]
}

fn schema_data(kind: u8) -> Vec<u8> {
    format!("{{\"title\": \"schema {kind}\"}}").into_bytes()
}

fn metadata(k: u8) -> BTreeMap<String, String> {
    (0..k % 3)
        .map(|i| (format!("key{i}"), format!("value {k} {i}")))
        .collect()
}

/// Runs `ops` through this module's writer and through `mcap::Writer`
/// with the same settings; returns both files.
fn both(
    ops: &[Op],
    zstd_level: Option<i32>,
    background: bool,
    chunk_size: u64,
) -> (Vec<u8>, Vec<u8>) {
    let options = FileOptions {
        zstd_level,
        background,
        chunk_size,
    };
    let mut ours = McapFile::new(Cursor::new(Vec::new()), "", "lib 1", options).unwrap();
    let mut theirs = mcap::WriteOptions::new()
        .profile("")
        .library("lib 1")
        .compression(zstd_level.map(|_| mcap::Compression::Zstd))
        .compression_level(zstd_level.unwrap_or(0) as u32)
        .compression_threads(0)
        .chunk_size(Some(chunk_size))
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut channels: Vec<(u16, u32)> = Vec::new();
    for (i, op) in ops.iter().enumerate() {
        match *op {
            Op::Channel(kind) => {
                let data = schema_data(kind);
                let name = format!("s{kind}");
                let a = ours.add_schema(&name, "jsonschema", &data).unwrap();
                let b = theirs.add_schema(&name, "jsonschema", &data).unwrap();
                assert_eq!(a, b);
                let topic = format!("/topic{i}");
                let a = ours.add_channel(a, &topic, "json").unwrap();
                let b = theirs
                    .add_channel(b, &topic, "json", &BTreeMap::new())
                    .unwrap();
                assert_eq!(a, b);
                channels.push((a, 0));
            }
            Op::Message { pick, t, len } => {
                if channels.is_empty() {
                    continue;
                }
                let n = channels.len();
                let (id, seq) = &mut channels[usize::from(pick) % n];
                let data: Vec<u8> = (0..len).map(|j| (j as u8).wrapping_mul(pick)).collect();
                ours.write_message(*id, *seq, t, &data).unwrap();
                let header = MessageHeader {
                    channel_id: *id,
                    sequence: *seq,
                    log_time: t,
                    publish_time: t,
                };
                theirs.write_to_known_channel(&header, &data).unwrap();
                *seq += 1;
            }
            Op::Metadata(k) => {
                let name = format!("meta{k}");
                ours.write_metadata(&name, &metadata(k)).unwrap();
                theirs
                    .write_metadata(&Metadata {
                        name,
                        metadata: metadata(k),
                    })
                    .unwrap();
            }
        }
    }
    let ours = ours.finish().unwrap().into_inner();
    theirs.finish().unwrap();
    (ours, theirs.into_inner().into_inner())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Uncompressed, the file is `mcap::Writer`'s byte for byte: every
    /// record, offset, index and CRC.
    #[test]
    fn uncompressed_files_are_mcap_writers_byte_for_byte(
        ops in proptest::collection::vec(op(), 0..400),
        chunk_size in 1u64..20_000,
    ) {
        let (ours, theirs) = both(&ops, None, false, chunk_size);
        prop_assert!(ours == theirs, "{} vs {} bytes", ours.len(), theirs.len());
    }

    /// With zstd, the same messages, schemas, channels, statistics and
    /// chunk boundaries as `mcap::Writer`'s file, and the same bytes
    /// whether chunks are compressed in the background or inline.
    #[test]
    fn zstd_files_hold_mcap_writers_records(
        ops in proptest::collection::vec(op(), 0..400),
        chunk_size in 1u64..20_000,
    ) {
        let (ours, theirs) = both(&ops, Some(2), true, chunk_size);
        let (inline, _) = both(&ops, Some(2), false, chunk_size);
        prop_assert!(ours == inline, "background and inline compression differ");
        let read = |bytes: &[u8]| {
            let messages: Vec<_> = mcap::MessageStream::new(bytes)
                .unwrap()
                .map(|m| {
                    let m = m.unwrap();
                    (m.channel.topic.clone(), m.sequence, m.log_time, m.data.into_owned())
                })
                .collect();
            let summary = mcap::Summary::read(bytes).unwrap().unwrap();
            let chunks: Vec<_> = summary
                .chunk_indexes
                .iter()
                .map(|c| {
                    (c.message_start_time, c.message_end_time, c.uncompressed_size,
                     c.message_index_offsets.keys().copied().collect::<Vec<_>>(),
                     c.compression.clone())
                })
                .collect();
            (messages, summary.stats, chunks, summary.metadata_indexes.len())
        };
        prop_assert_eq!(read(&ours), read(&theirs));
    }
}

#[test]
#[cfg(target_pointer_width = "64")]
fn a_length_past_u32_is_an_error_that_names_the_field() {
    assert_eq!(len_u32(u32::MAX as usize, "a topic").unwrap(), u32::MAX);
    let too_long = u32::MAX as usize + 1;
    let e = len_u32(too_long, "a channel topic").unwrap_err();
    assert!(matches!(
        e,
        LogError::TooLong { what: "a channel topic", bytes } if bytes == too_long
    ));
    assert_eq!(
        e.to_string(),
        "a channel topic of 4294967296 bytes does not fit an MCAP u32 length"
    );
}

#[test]
fn a_message_on_an_unknown_channel_is_an_error() {
    let options = FileOptions {
        zstd_level: None,
        background: false,
        chunk_size: 1024,
    };
    let mut f = McapFile::new(Cursor::new(Vec::new()), "", "lib", options).unwrap();
    for id in [0, 1, 7] {
        assert!(matches!(
            f.write_message(id, 0, 0, b"{}"),
            Err(LogError::Mcap(McapError::UnknownChannel(0, i))) if i == id
        ));
    }
    assert!(matches!(
        f.add_channel(3, "/x", "json"),
        Err(LogError::Mcap(McapError::UnknownSchema(..)))
    ));
}
