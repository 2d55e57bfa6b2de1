//! Tests of the scenario format and the run loop.

use super::builtin::{builtin, load_builtin, BUILTIN, DEFAULT_SCENARIO};
use super::*;
use crate::config::Override;
use crate::log::{LogOptions, McapLogger, StopFlag};
use mcap::MessageStream;
use pneu_testkit::logs::{assert_summary_head, topic_fields};

fn with(sets: &[&str]) -> Result<ScenarioConfig, ScenarioError> {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    load_builtin("reference-cylinder", &o)
}

/// The key and reason of the first error of the reference scenario with
/// `sets` applied (reading or building).
/// The run of `c` without a log.
fn unlogged(c: &ScenarioConfig) -> RunSummary {
    Simulation::new(c)
        .unwrap()
        .run_unlogged(RunOptions::default())
        .unwrap()
}

fn error(sets: &[&str]) -> SimConfigError {
    match with(sets) {
        Ok(c) => Simulation::new(&c).expect_err("should be rejected"),
        Err(ScenarioError::Invalid(e)) => e,
        Err(other) => panic!("{other}"),
    }
}

/// Diverges at tick 116: a 1e9 N/m end stop hit with a 1e-3 s step.
const DIVERGING: [&str; 3] = [
    "plant.end_stop_stiffness=1e9",
    "reference.amplitude=0.2",
    "rk4.substeps=1",
];

#[test]
fn builtins_parse_round_trip_and_build() {
    assert!(builtin(DEFAULT_SCENARIO).is_some());
    for b in BUILTIN {
        let c = ScenarioConfig::from_toml(b.toml, &[]).unwrap();
        assert_eq!(c.name, b.name, "the file's name is its built-in name");
        let back = ScenarioConfig::from_toml(&c.to_toml(), &[]).unwrap();
        assert_eq!(back, c);
        Simulation::new(&c).unwrap();
    }
    let c = with(&[]).unwrap();
    assert_eq!(c.ticks(), 1000);
    assert_eq!(
        c.plant,
        PlantConfig::ReferenceCylinder(crate::plant::reference::ReferenceCylinderConfig::design()),
        "the scenario file spells out the benchmark's values"
    );
    assert!(matches!(
        load_builtin("sync-stepp", &[]),
        Err(ScenarioError::Unknown { .. })
    ));
}

#[test]
fn overrides_apply_before_validation() {
    let c = with(&["plant.mass=2.5", "duration_s=0.25", "name=short"]).unwrap();
    let PlantConfig::ReferenceCylinder(p) = &c.plant else {
        panic!()
    };
    assert_eq!(p.mass, 2.5);
    assert_eq!((c.ticks(), c.name.as_str()), (250, "short"));
    // An integer for a float key is accepted.
    let c = with(&["plant.mass=2"]).unwrap();
    let PlantConfig::ReferenceCylinder(p) = &c.plant else {
        panic!()
    };
    assert_eq!(p.mass, 2.0);
    // Adding a fault through --set (a whole inline table).
    let c = with(&["faults=[{ kind = \"dropout\", target = \"x\", start_s = 0.1, end_s = 0.2 }]"])
        .unwrap();
    assert_eq!(c.faults.len(), 1);
    Simulation::new(&c).unwrap();
}

#[test]
fn errors_name_the_key_path_and_the_range() {
    let cases: &[(&[&str], &str, &str)] = &[
        (&["plant.nope=1"], "plant.nope", "is not a known key"),
        (
            &["plant.friction.f_x=1"],
            "plant.friction.f_x",
            "is not a known key",
        ),
        (&["extra=1"], "extra", "is not a known key"),
        (
            &["plant.mass=\"heavy\""],
            "plant.mass",
            "invalid type: string",
        ),
        (
            &["rk4.substeps=\"ten\""],
            "rk4.substeps",
            "invalid type: string",
        ),
        (
            &["rk4.substeps=-1"],
            "rk4.substeps",
            "invalid value: integer `-1`",
        ),
        (
            &["plant.mass=nan"],
            "plant.mass",
            "must be a finite number, got NaN",
        ),
        (
            &["plant.mass=-1"],
            "plant.mass",
            "must be in (0, 1000], got -1",
        ),
        (
            &["plant.b=inf"],
            "plant.b",
            "must be a finite number, got inf",
        ),
        (
            &["plant.initial.p_a=7e5"],
            "plant.initial.p_a",
            "must be in [101300, 600000]",
        ),
        (
            &["plant.kind=\"piston\""],
            "plant.kind",
            "unknown kind `piston` (known kinds: cylinder, reference_cylinder",
        ),
        (
            &["controller.kp=-3"],
            "controller.kp",
            "must be in [0, 1e6], got -3",
        ),
        (
            &["controller.kind=\"arc\""],
            "controller.kind",
            "unknown kind `arc`",
        ),
        (
            &["reference.kind=\"ramp\""],
            "reference.kind",
            "unknown kind `ramp`",
        ),
        (
            &["reference.frequency_hz=-1"],
            "reference.frequency_hz",
            "must be in [0, 10000]",
        ),
        (
            &["reference.output=\"y\""],
            "controller.kind",
            "needs the reference signal `x_ref`",
        ),
        (
            &["rk4.substeps=0"],
            "rk4.substeps",
            "must be in [1, 100000], got 0",
        ),
        (
            &["rk4.control_rate_hz=0"],
            "rk4.control_rate_hz",
            "must be greater than 0",
        ),
        (
            &["duration_s=0"],
            "duration_s",
            "must be in (0, 1e6], got 0",
        ),
        (
            &["duration_s=1e-4"],
            "duration_s",
            "must hold at least one control period",
        ),
        (&["name=\"a b\""], "name", "must be 1 to 64 characters"),
        (
            &["sensors.x.noise_std=-1"],
            "sensors.x.noise_std",
            "must be 0 or greater, got -1",
        ),
        (
            &["sensors.x.update_rate_hz=5000"],
            "sensors.x.update_rate_hz",
            "must be in (0, 1000]",
        ),
        (
            &["sensors.q.noise_std=1"],
            "sensors.q",
            "is not a plant signal (plant signals: x, v, p_a, p_b)",
        ),
        (
            &["faults=[{ kind = \"dropout\", target = \"p_s\", start_s = 0.1 }]"],
            "faults[0].target",
            "unknown sensor `p_s` (known sensors: x, v)",
        ),
        (
            &["faults=[{ kind = \"load_step\", target = \"load\", start_s = 0.1, value = 1.0 }]"],
            "faults[0].target",
            "this scenario has no load targets",
        ),
        (
            &["faults=[{ kind = \"dropout\", target = \"x\", start_s = 0.1, end_s = 0.05 }]"],
            "faults[0].end_s",
            "must be greater than start_s",
        ),
        (
            &["faults[0].start_s=1"],
            "faults[0]",
            "index out of range: `faults` has 0 entries",
        ),
        (&["duration_s.x=1"], "duration_s", "is not a table"),
    ];
    for (sets, key, reason) in cases {
        let e = error(sets);
        assert_eq!(e.key, *key, "{sets:?}: {e}");
        assert!(e.reason.contains(reason), "{sets:?}: {e}");
    }
    // A plant whose commands the controller does not drive.
    let mut c = with(&[]).unwrap();
    c.plant = PlantConfig::Cylinder(crate::plant::cylinder::CylinderPlantConfig::dgpil_25_500());
    let e = Simulation::new(&c).unwrap_err();
    assert_eq!(e.key, "controller.kind");
    assert_eq!(
        e.reason,
        "drives the commands [u], but the plant takes [u_a, u_b]"
    );
    // The plant's own check of the step, with its full key.
    let mut c = with(&[]).unwrap();
    let mut cyl = crate::plant::cylinder::CylinderPlantConfig::dgc_25_500_vertical();
    cyl.valve.tau = 1e-5;
    c.plant = PlantConfig::Cylinder(cyl);
    assert_eq!(Simulation::new(&c).unwrap_err().key, "plant.valve.tau");
    // Not TOML at all.
    assert!(matches!(
        ScenarioConfig::from_toml("name = ", &[]),
        Err(ScenarioError::Parse(_))
    ));
}

fn logged_run(
    c: &ScenarioConfig,
    options: RunOptions<'_>,
) -> (Result<RunSummary, RunError>, Vec<u8>) {
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let r = Simulation::new(c).unwrap().run(Some(&mut log), options);
    let bytes = log
        .into_inner()
        .expect("the run finished the log")
        .into_inner();
    (r, bytes)
}

#[test]
fn log_has_one_message_per_channel_per_tick() {
    let c = with(&["duration_s=0.3"]).unwrap();
    let sim = Simulation::new(&c).unwrap();
    let channels = sim.channels();
    let (r, bytes) = logged_run(&c, RunOptions::default());
    let s = r.unwrap();
    assert_eq!(s.ticks, 300);
    let (counts, fields) = topic_fields(&bytes);
    let topics: Vec<&str> = counts.keys().map(String::as_str).collect();
    assert_eq!(
        topics,
        [
            "/command",
            "/diagnostics",
            "/measurement",
            "/plant",
            "/reference"
        ]
    );
    assert!(counts.values().all(|&n| n == 300), "{counts:?}");
    let want = |list: &[&str]| {
        let mut v: Vec<String> = list.iter().map(|s| (*s).to_owned()).collect();
        v.push("t_s".into());
        v.sort();
        v
    };
    assert_eq!(fields["/plant"], want(&["x", "v", "p_a", "p_b"]));
    assert_eq!(fields["/command"], want(&["u", "u_applied"]));
    assert_eq!(fields["/measurement"], want(&["x", "v"]));
    assert_eq!(
        fields["/reference"],
        want(&["x_ref", "x_ref_dot", "x_ref_ddot"])
    );
    assert_eq!(fields["/diagnostics"], want(&["error", "u_unclamped"]));
    assert_eq!(channels.len(), 5);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes[0].name, "pneu.scenario");
    // The logged plant state at the last tick is the state before the last
    // period; its x matches the measurement (ideal sensors).
    let last = MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .filter(|m| m.channel.topic == "/plant")
        .last()
        .unwrap();
    assert_eq!(last.log_time, 299_000_000);
    // The same run without a log gives the same numbers.
    let plain = unlogged(&c);
    assert_eq!(plain.final_state, s.final_state);
    assert_eq!(plain.metrics, s.metrics);
}

#[test]
fn summary_has_the_issue_keys_and_the_benchmark_metrics() {
    let s = unlogged(&with(&[]).unwrap());
    let json = serde_json::to_value(&s).unwrap();
    assert_summary_head(&json, "reference-cylinder", 1.0, 1000.0);
    assert!(s.wall_time_s > 0.0);
    let m = json["metrics"].as_object().unwrap();
    let keys: Vec<&str> = m.keys().map(String::as_str).collect();
    assert_eq!(
        keys,
        [
            "max_abs_error_m",
            "mean_abs_error_m",
            "rms_error_m",
            "u_mean_abs",
            "u_rms",
            "u_total_variation"
        ]
    );
    let (rms, max, mae) = (
        s.metrics["rms_error_m"],
        s.metrics["max_abs_error_m"],
        s.metrics["mean_abs_error_m"],
    );
    assert!(mae <= rms && rms <= max && max < 0.05, "{mae} {rms} {max}");
    assert!(s.metrics["u_rms"] <= 1.0, "|u| <= 1");
    assert!(json["faults"].as_array().unwrap().is_empty());
}

#[test]
fn faults_act_and_are_recorded() {
    let c = with(&[
        "faults=[{ kind = \"stuck_valve\", target = \"u\", start_s = 0.2, end_s = 0.3 }, \
                 { kind = \"dropout\", target = \"x\", start_s = 0.4, end_s = 0.45 }, \
                 { kind = \"supply_drop\", target = \"supply\", start_s = 0.5, fraction = 0.5 }]",
        "duration_s=0.6",
    ])
    .unwrap();
    let (r, bytes) = logged_run(&c, RunOptions::default());
    let s = r.unwrap();
    let edges: Vec<(usize, f64)> = s.faults.iter().map(|f| (f.event, f.t_s)).collect();
    assert_eq!(edges, [(0, 0.2), (0, 0.3), (1, 0.4), (1, 0.45), (2, 0.5)]);
    let (counts, _) = topic_fields(&bytes);
    assert_eq!(counts["/fault_events"], 5);
    assert_eq!(counts["/faults"], 600);
    let mut stuck = Vec::new();
    let mut nulls = 0;
    for msg in MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        let t = v["t_s"].as_f64().unwrap();
        match msg.channel.topic.as_str() {
            "/command" if (0.2..0.3).contains(&t) => stuck.push(v["u_applied"].as_f64().unwrap()),
            "/measurement" if v["x"].is_null() => {
                nulls += 1;
                assert!((0.4..0.45).contains(&t), "{t}");
            }
            // One fault active in each window, none between them.
            "/faults" => {
                let windows = [(0.2, 0.3), (0.4, 0.45), (0.5, f64::INFINITY)];
                let active = windows.iter().filter(|w| (w.0..w.1).contains(&t)).count();
                assert_eq!(v["active"], active as f64, "{t}");
            }
            _ => {}
        }
    }
    assert_eq!(nulls, 50, "x dropped for 50 ticks");
    assert_eq!(stuck.len(), 100);
    assert!(stuck.iter().all(|u| *u == stuck[0]), "frozen command");
    // The supply drop halves the gauge pressure: the chambers end below the
    // nominal supply.
    assert!(s.final_state["p_a"] < 3.6e5, "{:?}", s.final_state);
}

#[test]
fn divergence_stops_with_a_closed_log() {
    let c = with(&DIVERGING).unwrap();
    let (r, bytes) = logged_run(&c, RunOptions::default());
    let Err(RunError::Diverged {
        t_s,
        component,
        outside: None,
        ticks,
        log,
    }) = r
    else {
        panic!("{r:?}")
    };
    assert_eq!(ticks, 117, "tick 116 failed");
    assert!((0.116..0.117).contains(&t_s), "{t_s}");
    assert_eq!(component, "v");
    assert_eq!(log.unwrap().messages["/plant"], 117);
    let (counts, _) = topic_fields(&bytes);
    assert!(counts.values().all(|&n| n == 117), "{counts:?}");
    let e = RunError::Diverged {
        t_s,
        component,
        outside: None,
        ticks,
        log: None,
    };
    assert!(
        e.to_string().contains("state `v` became NaN or infinite"),
        "{e}"
    );
}

#[test]
fn the_stop_flag_ends_the_run_and_finishes_the_log() {
    let c = with(&[]).unwrap();
    let flag = StopFlag::new();
    let setter = flag.clone();
    let mut calls = Vec::new();
    let mut progress = |done: u64, total: u64| {
        calls.push((done, total));
        if done == 400 {
            setter.request_stop();
        }
    };
    let (r, bytes) = logged_run(
        &c,
        RunOptions {
            stop: Some(flag),
            progress: Some(&mut progress),
            progress_every: 100,
        },
    );
    let s = r.unwrap();
    assert!(s.interrupted);
    assert_eq!(s.ticks, 400);
    assert_eq!(s.duration_s, 0.4);
    let (counts, _) = topic_fields(&bytes);
    assert!(counts.values().all(|&n| n == 400), "{counts:?}");
    assert_eq!(
        calls,
        [
            (100, 1000),
            (200, 1000),
            (300, 1000),
            (400, 1000),
            (400, 1000)
        ]
    );
}

#[test]
fn noisy_sensors_repeat_with_the_seed_and_change_with_it() {
    let run = |seed: &str| {
        let c = with(&["sensors.x.noise_std=1e-4", &format!("seed={seed}")]).unwrap();
        unlogged(&c)
    };
    let (a, b, other) = (run("3"), run("3"), run("4"));
    assert_eq!(a.final_state, b.final_state);
    assert_ne!(a.final_state, other.final_state);
    let ideal = unlogged(&with(&[]).unwrap());
    assert_ne!(a.final_state, ideal.final_state);
}

/// The in-memory recorder, written through a tee next to the MCAP log, holds
/// exactly what the log holds (value for value, NaN where the log has
/// null), one sample per tick, and the run's numbers do not change.
#[test]
fn recorder_columns_equal_the_mcap_messages() {
    use crate::record::{column_name, Recorder, Tee};
    // A sensor dropout gives NaN measurements and fault events.
    let c = with(&[
        "duration_s=0.2",
        "faults=[{ kind = \"dropout\", target = \"x\", start_s = 0.05, end_s = 0.1 }]",
    ])
    .unwrap();
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let mut rec = Recorder::with_capacity(200);
    let s = {
        let mut tee = Tee::new(&mut log, &mut rec);
        Simulation::new(&c)
            .unwrap()
            .run(Some(&mut tee), RunOptions::default())
            .unwrap()
    };
    let bytes = log.into_inner().unwrap().into_inner();
    assert_eq!(s.ticks, 200);
    assert_eq!(rec.column("t").unwrap().len(), 200);
    let mut numeric = 0;
    for msg in MessageStream::new(&bytes).unwrap() {
        let msg = msg.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&msg.data).unwrap();
        if msg.channel.topic == "/fault_events" {
            assert!(rec.events().iter().any(|e| e.value == v));
            continue;
        }
        let k = (msg.sequence) as usize;
        let t = v["t_s"].as_f64().unwrap();
        assert_eq!(rec.column("t").unwrap()[k], t);
        for (field, x) in v.as_object().unwrap() {
            if field == "t_s" {
                continue;
            }
            let col = rec.column(&column_name(&msg.channel.topic, field)).unwrap();
            match x.as_f64() {
                Some(x) => assert_eq!(col[k], x, "{}.{field}", msg.channel.topic),
                None => assert!(col[k].is_nan()),
            }
        }
        numeric += 1;
    }
    let channels = rec.channels().len();
    assert_eq!(numeric, 200 * channels);
    assert_eq!(rec.events().len(), 2, "dropout start and end");
    assert!(rec.column("measurement.x").unwrap()[60].is_nan());
    assert!(rec.column("measurement.x").unwrap()[10].is_finite());
    assert_eq!(rec.metadata()[0].0, "pneu.scenario");
    let plain = unlogged(&c);
    assert_eq!(plain.metrics, s.metrics);
    assert_eq!(plain.faults, s.faults);
}
