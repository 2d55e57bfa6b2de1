//! Readers for what a simulator run writes, shared by the simulator's unit
//! and integration tests: the messages and schema fields of an MCAP log,
//! the files of an output folder and the head of a `summary.json`.

use std::collections::BTreeMap;
use std::path::Path;

/// Messages per topic and per topic the schema's field names, sorted, of
/// an MCAP log whose channels carry JSON schemas. Panics on a malformed
/// log (a test failure).
pub fn topic_fields(bytes: &[u8]) -> (BTreeMap<String, u64>, BTreeMap<String, Vec<String>>) {
    let mut counts = BTreeMap::new();
    let mut fields = BTreeMap::new();
    for msg in mcap::MessageStream::new(bytes).expect("an MCAP log") {
        let msg = msg.expect("a readable message");
        let topic = msg.channel.topic.clone();
        *counts.entry(topic.clone()).or_insert(0u64) += 1;
        fields.entry(topic).or_insert_with(|| {
            let schema: serde_json::Value =
                serde_json::from_slice(&msg.channel.schema.as_ref().expect("a schema").data)
                    .expect("a JSON schema");
            let mut f: Vec<String> = schema["properties"]
                .as_object()
                .expect("schema properties")
                .keys()
                .cloned()
                .collect();
            f.sort();
            f
        });
    }
    (counts, fields)
}

/// Asserts that `fields[topic]` holds each of `names`.
pub fn assert_fields(fields: &BTreeMap<String, Vec<String>>, topic: &str, names: &[&str]) {
    for n in names {
        assert!(
            fields[topic].iter().any(|f| f == n),
            "{topic} lacks {n}: {:?}",
            fields[topic]
        );
    }
}

/// The names of the files in `dir`, sorted.
pub fn file_names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("a readable folder")
        .map(|e| {
            e.expect("an entry")
                .file_name()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    v.sort();
    v
}

/// The top-level keys every run summary has.
pub const SUMMARY_KEYS: [&str; 6] = [
    "scenario",
    "duration_s",
    "control_rate_hz",
    "wall_time_s",
    "metrics",
    "faults",
];

/// Asserts that `summary` (a run summary as JSON) has every key of
/// [`SUMMARY_KEYS`] and names `scenario`, `duration_s` [s] and
/// `control_rate_hz` [Hz].
pub fn assert_summary_head(
    summary: &serde_json::Value,
    scenario: &str,
    duration_s: f64,
    control_rate_hz: f64,
) {
    for k in SUMMARY_KEYS {
        assert!(summary.get(k).is_some(), "summary lacks {k}");
    }
    assert_eq!(summary["scenario"], scenario);
    assert_eq!(summary["duration_s"], duration_s);
    assert_eq!(summary["control_rate_hz"], control_rate_hz);
}

/// The topics of a simulator run's log, sorted.
pub const RUN_TOPICS: [&str; 6] = [
    "/command",
    "/diagnostics",
    "/estimates",
    "/measurement",
    "/plant",
    "/reference",
];

/// Asserts that `counts` (messages per topic, from [`topic_fields`]) has
/// exactly the [`RUN_TOPICS`], each with `messages` messages.
pub fn assert_run_topics(counts: &BTreeMap<String, u64>, messages: u64) {
    let topics: Vec<&str> = counts.keys().map(String::as_str).collect();
    assert_eq!(topics, RUN_TOPICS);
    assert!(counts.values().all(|&n| n == messages), "{counts:?}");
}
