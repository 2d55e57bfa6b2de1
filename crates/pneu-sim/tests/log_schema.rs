//! Every message of every built-in scenario's log matches its channel's own
//! JSON Schema, checked by a Draft 2020-12 validator (the `jsonschema`
//! crate), and every schema is itself valid Draft 2020-12.
//!
//! The logs: each built-in scenario and each of its cases (all eight
//! soft-rotary cases) with its default settings, and again under each
//! fault of the fault matrix (`tests/common`), the fault added to the
//! case's own faults. 0.7 s simulated: the matrix's faults start at 0.5 s,
//! and a permanent dropout is past the controllers' 50-tick hold by 0.55 s,
//! so the lost-reading diagnostics are logged too.
//!
//! Besides the validator, each schema keeps the promises of
//! `pneu_sim::log::numeric_schema` and `fault_record_schema`: the dialect
//! is Draft 2020-12, every property is required and no other is allowed,
//! every property has a description (what it is, its unit) and one that may
//! be `null` says when.

mod common;

use common::{fault, FAULTS, SCENARIOS};
use mcap::MessageStream;
use pneu_sim::log::{LogOptions, McapLogger, SCHEMA_DIALECT};
use pneu_sim::scenario::builtin::BUILTIN;
use pneu_sim::scenario::{RunOptions, ScenarioConfig, Simulation};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::Cursor;

const DURATION_S: f64 = 0.7;

/// What the logs held, over all runs.
#[derive(Default)]
struct Tally {
    messages: u64,
    /// `null` values seen, per `topic.field`.
    nulls: BTreeMap<String, u64>,
    violations: Vec<String>,
}

/// Checks the promises of a schema beyond the meta-schema (module doc).
fn check_schema_shape(topic: &str, schema: &Value) {
    assert_eq!(schema["$schema"], SCHEMA_DIALECT, "{topic}");
    assert_eq!(schema["type"], "object", "{topic}");
    assert_eq!(schema["additionalProperties"], false, "{topic}");
    let props = schema["properties"].as_object().expect("properties");
    let mut required: Vec<&str> = schema["required"]
        .as_array()
        .expect("required")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let mut names: Vec<&str> = props.keys().map(String::as_str).collect();
    required.sort_unstable();
    names.sort_unstable();
    assert_eq!(required, names, "{topic}: every property required");
    for (name, p) in props {
        // What it is or its unit, for every field of every channel.
        let described = p["description"].as_str().is_some_and(|d| !d.is_empty());
        assert!(described || p.get("enum").is_some(), "{topic}.{name}: {p}");
        if p["type"] == serde_json::json!(["number", "null"]) {
            let d = p["description"].as_str().unwrap_or("");
            assert!(d.contains("null"), "{topic}.{name}: says when null: {d:?}");
        }
    }
}

/// Runs `cfg` with an in-memory log and checks every message (module doc).
fn check_run(tag: &str, cfg: &ScenarioConfig, tally: &mut Tally) {
    let sim = Simulation::new(cfg).unwrap_or_else(|e| panic!("{tag}: {e}"));
    let mut log = McapLogger::from_writer(Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    sim.run(Some(&mut log), RunOptions::default())
        .unwrap_or_else(|e| panic!("{tag}: {e}"));
    let bytes = log.into_inner().unwrap().into_inner();
    let mut validators: BTreeMap<u16, jsonschema::Validator> = BTreeMap::new();
    for m in MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let topic = m.channel.topic.as_str();
        let validator = validators.entry(m.channel.id).or_insert_with(|| {
            let s = m.channel.schema.as_ref().expect("a schema");
            assert_eq!(s.encoding, "jsonschema", "{tag} {topic}");
            let schema: Value = serde_json::from_slice(&s.data).unwrap();
            if let Err(e) = jsonschema::draft202012::meta::validate(&schema) {
                panic!("{tag} {topic}: not a valid Draft 2020-12 schema: {e}");
            }
            check_schema_shape(topic, &schema);
            jsonschema::draft202012::new(&schema).unwrap()
        });
        let msg: Value = serde_json::from_slice(&m.data).unwrap();
        tally.messages += 1;
        for e in validator.iter_errors(&msg) {
            if tally.violations.len() < 20 {
                tally.violations.push(format!(
                    "{tag} {topic} t = {}: {} at {}",
                    msg["t_s"],
                    e,
                    e.instance_path()
                ));
            } else {
                tally.violations.push(String::new());
            }
        }
        for (k, v) in msg.as_object().unwrap() {
            if v.is_null() {
                *tally.nulls.entry(format!("{topic}.{k}")).or_default() += 1;
            }
        }
    }
}

/// Each case of built-in `name` (the scenario itself when it has none),
/// `DURATION_S` long.
fn cases(name: &str) -> Vec<(String, ScenarioConfig)> {
    let base = pneu_sim::scenario::builtin::load_builtin(name, &[]).unwrap();
    base.expand_cases()
        .unwrap()
        .into_iter()
        .map(|(case, mut c)| {
            c.duration_s = DURATION_S;
            (case, c)
        })
        .collect()
}

#[test]
fn every_builtin_log_message_matches_its_channel_schema() {
    let mut names: Vec<&str> = BUILTIN.iter().map(|b| b.name).collect();
    let mut matrix: Vec<&str> = SCENARIOS.iter().map(|s| s.name).collect();
    names.sort_unstable();
    matrix.sort_unstable();
    assert_eq!(names, matrix, "the fault matrix covers every built-in");
    let mut tally = Tally::default();
    let mut runs = 0;
    for s in &SCENARIOS {
        for (case, cfg) in cases(s.name) {
            check_run(&format!("{} {case}", s.name), &cfg, &mut tally);
            runs += 1;
            for f in FAULTS {
                let Some((event, _, _)) = fault(s, f) else {
                    continue;
                };
                let mut c = cfg.clone();
                c.faults.push(event);
                check_run(&format!("{} {case} {f:?}", s.name), &c, &mut tally);
                runs += 1;
            }
        }
    }
    println!(
        "{runs} runs, {} messages validated, {} schema violations",
        tally.messages,
        tally.violations.len()
    );
    for (field, n) in &tally.nulls {
        println!("null {field}: {n} messages");
    }
    assert!(
        tally.violations.is_empty(),
        "{} violations, the first:\n{}",
        tally.violations.len(),
        tally.violations.join("\n")
    );
    // The runs do log nulls (the test sees the nullable fields used): the
    // soft-rotary ToF between its 30 Hz samples, and the position under the
    // dropout and NaN faults.
    assert!(
        tally.nulls.contains_key("/measurement.tof"),
        "{:?}",
        tally.nulls
    );
    assert!(
        tally.nulls.contains_key("/measurement.x"),
        "{:?}",
        tally.nulls
    );
    assert!(tally.messages > 0);
}
