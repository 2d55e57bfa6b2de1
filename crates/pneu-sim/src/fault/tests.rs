use super::*;

const TARGETS: FaultTargets<'static> = FaultTargets {
    sensors: &["x", "tof", "p.a"],
    loads: &["load"],
    supplies: &["supply"],
    valves: &["u_a", "u_b"],
    load_ranges: &[[-1e5, 1e5]],
    valve_ranges: &[[0.0, 10.0], [0.0, 10.0]],
    sensor_spans: &[Some(0.5), Some(0.2), None],
};

fn parse(toml_text: &str) -> Vec<FaultEventConfig> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        faults: Vec<FaultEventConfig>,
    }
    toml::from_str::<File>(toml_text).unwrap().faults
}

fn schedule(toml_text: &str) -> FaultSchedule {
    FaultSchedule::new(&parse(toml_text), &TARGETS, 1).unwrap()
}

fn err(toml_text: &str) -> SimConfigError {
    FaultSchedule::new(&parse(toml_text), &TARGETS, 1).unwrap_err()
}

#[test]
fn windows_transitions_and_flags() {
    let mut s = schedule(
        r#"
            [[faults]]
            kind = "dropout"
            target = "x"
            start_s = 0.002
            end_s = 0.004
            [[faults]]
            kind = "load_step"
            target = "load"
            start_s = 0.003
            value = 0.9
            cause = "b1 -> b2"
            "#,
    );
    let mut seen = Vec::new();
    for k in 0..8u32 {
        let t = f64::from(k) * 1e-3;
        for tr in s.update(t) {
            seen.push((k, tr.event, tr.edge));
        }
        let expect: Vec<usize> = [(2..4).contains(&k), k >= 3]
            .iter()
            .enumerate()
            .filter_map(|(i, on)| on.then_some(i))
            .collect();
        assert_eq!(s.active(), expect, "tick {k}");
        assert_eq!(s.any_active(), !expect.is_empty(), "tick {k}");
        assert_eq!(s.load(0, 0.5), if k >= 3 { 0.9 } else { 0.5 });
    }
    assert_eq!(
        seen,
        [(2, 0, Edge::Start), (3, 1, Edge::Start), (4, 0, Edge::End)]
    );
    let rec = s
        .record(&Transition {
            event: 1,
            edge: Edge::Start,
            t_s: 0.003,
        })
        .unwrap();
    assert_eq!(rec.kind, "load_step");
    assert_eq!(rec.cause, "b1 -> b2");
    assert_eq!(rec.end_s, None);
    let json = serde_json::to_value(&rec).unwrap();
    assert_eq!(json["edge"], "start");
    assert_eq!(json["end_s"], serde_json::Value::Null);
    // The record has exactly the fields its schema requires.
    let schema = fault_record_schema();
    let required: Vec<&str> = schema["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let mut keys: Vec<&str> = json
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    keys.sort_unstable();
    let mut req = required.clone();
    req.sort_unstable();
    assert_eq!(keys, req);
    assert_eq!(s.events()[0].cause, "dropout on x", "default cause");
    assert!(s
        .record(&Transition {
            event: 7,
            edge: Edge::End,
            t_s: 0.0
        })
        .is_none());
}

#[test]
fn a_window_between_two_ticks_is_reported_as_start_and_end() {
    let mut s =
        schedule("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 0.0012\nend_s = 0.0015");
    assert!(s.update(0.001).is_empty());
    let tr: Vec<Edge> = s.update(0.002).iter().map(|t| t.edge).collect();
    assert_eq!(tr, [Edge::Start, Edge::End]);
    assert!(!s.is_active(0));
    assert!(s.update(0.003).is_empty());
    // NaN time: nothing changes.
    assert!(s.update(f64::NAN).is_empty());
}

#[test]
fn sensor_faults_transform_readings() {
    let mut s = schedule(
        r#"
            [[faults]]
            kind = "dropout"
            target = "x"
            start_s = 1.0
            end_s = 2.0
            [[faults]]
            kind = "nan"
            target = "x"
            start_s = 3.0
            end_s = 4.0
            [[faults]]
            kind = "stuck_sensor"
            target = "p.a"
            start_s = 1.0
            "#,
    );
    let mut check = |t: f64, sensor: usize, r: Option<f64>| {
        s.update(t);
        s.apply_sensor(sensor, r)
    };
    assert_eq!(check(0.5, 0, Some(0.1)), Some(0.1));
    assert_eq!(check(0.5, 2, Some(3e5)), Some(3e5));
    assert_eq!(check(0.6, 2, None), None);
    assert_eq!(check(1.0, 0, Some(0.2)), None, "dropout");
    assert_eq!(check(1.5, 0, None), None);
    // Stuck at the last reading before onset, keeping the update ticks.
    assert_eq!(check(1.0, 2, Some(3.5e5)), Some(3e5));
    assert_eq!(check(1.1, 2, None), None);
    assert_eq!(check(9.0, 2, Some(4e5)), Some(3e5), "permanent");
    assert_eq!(check(2.0, 0, Some(0.3)), Some(0.3), "end is exclusive");
    assert!(check(3.0, 0, Some(0.3)).unwrap().is_nan());
    assert_eq!(check(3.5, 0, None), None);
    assert_eq!(check(4.0, 0, Some(0.4)), Some(0.4));
    // Sensors without faults and unknown indices pass through.
    assert_eq!(check(4.0, 1, Some(0.05)), Some(0.05));
    assert_eq!(check(4.0, 99, Some(0.05)), Some(0.05));
}

#[test]
fn stuck_sensor_without_a_previous_reading_holds_the_first_one() {
    let mut s = schedule("[[faults]]\nkind = \"stuck_sensor\"\ntarget = \"tof\"\nstart_s = 0.0");
    s.update(0.0);
    assert_eq!(s.apply_sensor(1, None), None);
    assert_eq!(s.apply_sensor(1, Some(0.04)), Some(0.04));
    assert_eq!(s.apply_sensor(1, Some(0.05)), Some(0.04));
}

#[test]
fn disturbance_adds_bounded_spikes_at_the_given_rate_reproducibly() {
    let text = r#"
            [[faults]]
            kind = "disturbance"
            target = "tof"
            start_s = 1.0
            end_s = 3.0
            amplitude = 0.03
            probability = 0.25
        "#;
    let run = |seed| {
        let mut s = FaultSchedule::new(&parse(text), &TARGETS, seed).unwrap();
        let mut out = Vec::new();
        for k in 0..40_000u32 {
            let t = f64::from(k) * 1e-4;
            s.update(t);
            out.push(s.apply_sensor(1, Some(0.05)).unwrap());
        }
        out
    };
    let a = run(5);
    let b = run(5);
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_ne!(a, run(6));
    let inside: Vec<f64> = a[10_000..30_000].iter().map(|v| v - 0.05).collect();
    assert!(a[..10_000].iter().chain(&a[30_000..]).all(|v| *v == 0.05));
    assert!(inside.iter().all(|d| d.abs() <= 0.03));
    let spikes: Vec<f64> = inside.iter().copied().filter(|d| *d != 0.0).collect();
    // 20000 readings at p = 0.25: 5000 expected, standard deviation 61.
    assert!(
        (spikes.len() as f64 - 5000.0).abs() < 4.0 * 61.3,
        "{}",
        spikes.len()
    );
    // Uniform in [-A, A]: mean 0 (sd 0.03/sqrt(3 n)), mean |d| = A/2.
    let n = spikes.len() as f64;
    let mean = spikes.iter().sum::<f64>() / n;
    let mean_abs = spikes.iter().map(|d| d.abs()).sum::<f64>() / n;
    assert!(mean.abs() < 4.0 * 0.03 / (3.0 * n).sqrt(), "{mean}");
    assert!(
        (mean_abs - 0.015).abs() < 4.0 * 0.03 / (12.0 * n).sqrt(),
        "{mean_abs}"
    );
    // reset replays the same spikes.
    let mut s = FaultSchedule::new(&parse(text), &TARGETS, 5).unwrap();
    let first = |s: &mut FaultSchedule| {
        s.update(1.0);
        (0..100)
            .map(|_| s.apply_sensor(1, Some(0.05)).unwrap().to_bits())
            .collect::<Vec<_>>()
    };
    let one = first(&mut s);
    s.reset();
    assert!(!s.any_active());
    assert_eq!(one, first(&mut s));
}

#[test]
fn supply_drop_and_stuck_valve() {
    let mut s = schedule(
        r#"
            [[faults]]
            kind = "supply_drop"
            target = "supply"
            start_s = 1.0
            end_s = 2.0
            fraction = 0.5
            [[faults]]
            kind = "supply_drop"
            target = "supply"
            start_s = 1.5
            end_s = 2.0
            fraction = 0.0
            [[faults]]
            kind = "stuck_valve"
            target = "u_b"
            start_s = 1.0
            end_s = 2.0
            [[faults]]
            kind = "stuck_valve"
            target = "u_a"
            start_s = 3.0
            value = 5.0
            "#,
    );
    let (p0, atm) = (6.0e5 + 1.013e5, 1.013e5);
    s.update(0.5);
    assert_eq!(s.supply_pressure(0, p0, atm), p0);
    assert_eq!(s.apply_command(1, 2.0), 2.0);
    s.update(1.0);
    // Half the gauge pressure, in absolute terms.
    assert_eq!(s.supply_pressure(0, p0, atm), atm + 3.0e5);
    assert_eq!(s.apply_command(1, 7.0), 2.0, "frozen at the last command");
    assert_eq!(s.apply_command(0, 7.0), 7.0, "the other valve is free");
    s.update(1.5);
    assert_eq!(s.supply_pressure(0, p0, atm), atm, "to atmosphere");
    s.update(2.0);
    assert_eq!(s.supply_pressure(0, p0, atm), p0);
    assert_eq!(s.apply_command(1, 8.0), 8.0);
    s.update(3.0);
    assert_eq!(s.apply_command(0, 1.0), 5.0, "frozen at the given value");
    assert!(s.supply_pressure(9, f64::NAN, atm).is_nan());
    assert_eq!(s.apply_command(9, 1.5), 1.5);
    assert_eq!(s.load(9, 0.5), 0.5);
}

#[test]
fn stuck_valve_from_the_start_holds_the_first_command() {
    let mut s = schedule("[[faults]]\nkind = \"stuck_valve\"\ntarget = \"u_a\"\nstart_s = 0.0");
    s.update(0.0);
    assert_eq!(s.apply_command(0, 0.3), 0.3);
    assert_eq!(s.apply_command(0, 0.9), 0.3);
}

/// A `load_step` or `stuck_valve` value is checked against its target's
/// range (the load's nominal range, the valve's command range), both ends
/// included; fault times against [0, 1e6] s.
#[test]
fn values_and_times_are_checked_against_their_ranges() {
    for (kind, target, value, ok) in [
        ("load_step", "load", 1e5, true),
        ("load_step", "load", -1e5, true),
        ("load_step", "load", 1.0001e5, false),
        ("load_step", "load", 1e30, false),
        ("stuck_valve", "u_b", 0.0, true),
        ("stuck_valve", "u_b", 10.0, true),
        ("stuck_valve", "u_b", -0.1, false),
        ("stuck_valve", "u_b", 1e300, false),
    ] {
        let text = format!(
            "[[faults]]\nkind = \"{kind}\"\ntarget = \"{target}\"\nstart_s = 0.0\nvalue = {value:e}"
        );
        let r = FaultSchedule::new(&parse(&text), &TARGETS, 1);
        assert_eq!(r.is_ok(), ok, "{kind} {value}");
        if let Err(e) = r {
            assert_eq!(e.key, "faults[0].value");
            let range = if kind == "load_step" {
                "must be in [-100000, 100000] (the range of load `load`), got"
            } else {
                "must be in [0, 10] (the range of valve `u_b`), got"
            };
            assert!(e.reason.starts_with(range), "{}", e.reason);
        }
    }
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 1e6\nend_s = 1.5e6");
    assert_eq!(e.key, "faults[0].end_s");
    assert_eq!(e.reason, "must be in (0, 1e6], got 1500000");
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 2e6");
    assert_eq!(e.key, "faults[0].start_s");
    // Without a range only finiteness is required.
    let free = FaultTargets {
        load_ranges: &[],
        ..TARGETS
    };
    let one =
        parse("[[faults]]\nkind = \"load_step\"\ntarget = \"load\"\nstart_s = 0.0\nvalue = 1e30");
    assert!(FaultSchedule::new(&one, &free, 1).is_ok());
}

#[test]
fn validation_names_the_key() {
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 2.0\nend_s = 1.0");
    assert_eq!(e.key, "faults[0].end_s");
    assert_eq!(e.reason, "must be greater than start_s (2), got 1");
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = -1.0");
    assert_eq!(e.key, "faults[0].start_s");
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = nan");
    assert_eq!(e.key, "faults[0].start_s");
    let e = err("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 0.0\nend_s = inf");
    assert_eq!(e.key, "faults[0].end_s");
    let two = "[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart_s = 0.0\n[[faults]]\n";
    let e = err(&format!(
        "{two}kind = \"dropout\"\ntarget = \"flow\"\nstart_s = 0.0"
    ));
    assert_eq!(e.key, "faults[1].target");
    assert_eq!(
        e.reason,
        "unknown sensor `flow` (known sensors: x, tof, p.a)"
    );
    let e = err("[[faults]]\nkind = \"dropout\"\ntarget = \"u_a\"\nstart_s = 0.0");
    assert_eq!(
        e.reason,
        "`u_a` is a valve, but `dropout` acts on a sensor (known sensors: x, tof, p.a)"
    );
    let e = err("[[faults]]\nkind = \"dropout\"\ntarget = \"x\"\nstart_s = 0.0\nvalue = 1.0");
    assert_eq!(e.key, "faults[0].value");
    assert_eq!(
        e.reason,
        "is not a parameter of kind `dropout` (it takes no parameters)"
    );
    let e = err("[[faults]]\nkind = \"load_step\"\ntarget = \"load\"\nstart_s = 0.0");
    assert_eq!(
        e.to_string(),
        "invalid `faults[0].value`: is required for kind `load_step`"
    );
    let e = err(
        "[[faults]]\nkind = \"supply_drop\"\ntarget = \"supply\"\nstart_s = 0.0\nfraction = 1.5",
    );
    assert_eq!(e.key, "faults[0].fraction");
    assert_eq!(e.reason, "must be in [0, 1], got 1.5");
    let dist = "[[faults]]\nkind = \"disturbance\"\ntarget = \"tof\"\nstart_s = 0.0\n";
    let e = err(&format!("{dist}amplitude = 0.0\nprobability = 0.5"));
    assert_eq!(e.key, "faults[0].amplitude");
    assert_eq!(
        e.reason,
        "must be in (0, 0.2] (the span of sensor `tof`), got 0"
    );
    let e = err(&format!("{dist}amplitude = 1e300\nprobability = 0.5"));
    assert_eq!(e.key, "faults[0].amplitude");
    assert_eq!(
        e.reason,
        "must be in (0, 0.2] (the span of sensor `tof`), got 1e300"
    );
    // The whole span is accepted; a sensor without a span takes any finite
    // amplitude.
    assert!(FaultSchedule::new(
        &parse(&format!("{dist}amplitude = 0.2\nprobability = 0.5")),
        &TARGETS,
        0
    )
    .is_ok());
    let unbounded = "[[faults]]\nkind = \"disturbance\"\ntarget = \"p.a\"\nstart_s = 0.0\n";
    assert!(FaultSchedule::new(
        &parse(&format!("{unbounded}amplitude = 1e300\nprobability = 0.5")),
        &TARGETS,
        0
    )
    .is_ok());
    let e = err(&format!("{unbounded}amplitude = inf\nprobability = 0.5"));
    assert_eq!(e.key, "faults[0].amplitude");
    let e = err(&format!("{dist}amplitude = 0.1\nprobability = 0.0"));
    assert_eq!(e.key, "faults[0].probability");
    assert_eq!(e.reason, "must be in (0, 1], got 0");
    let e = err(&format!("{dist}amplitude = 0.1"));
    assert_eq!(e.key, "faults[0].probability");
    let e = err(&format!(
        "{dist}amplitude = 0.1\nprobability = 0.5\nfraction = 0.1"
    ));
    assert_eq!(
        e.reason,
        "is not a parameter of kind `disturbance` (its parameters: amplitude, probability)"
    );
    let no_loads = FaultTargets {
        loads: &[],
        ..TARGETS
    };
    let e = FaultSchedule::new(
        &parse("[[faults]]\nkind = \"load_step\"\ntarget = \"load\"\nstart_s = 0.0\nvalue = 1.0"),
        &no_loads,
        0,
    )
    .unwrap_err();
    assert_eq!(
        e.reason,
        "unknown load `load` (this scenario has no load targets)"
    );
}

#[test]
fn toml_rejects_unknown_kinds_and_keys() {
    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct File {
        faults: Vec<FaultEventConfig>,
    }
    let e = toml::from_str::<File>("[[faults]]\nkind = \"leak\"\ntarget = \"x\"\nstart_s = 0.0")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("unknown variant `leak`") && e.contains("stuck_sensor"),
        "{e}"
    );
    let e = toml::from_str::<File>("[[faults]]\nkind = \"nan\"\ntarget = \"x\"\nstart = 0.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown field `start`"), "{e}");
    // Configs serialise back to the same TOML data.
    let cfg =
        parse("[[faults]]\nkind = \"stuck_valve\"\ntarget = \"u_a\"\nstart_s = 1.0\nvalue = 5.0");
    #[derive(Serialize)]
    struct Out<'a> {
        faults: &'a [FaultEventConfig],
    }
    let back = parse(&toml::to_string(&Out { faults: &cfg }).unwrap());
    assert_eq!(back, cfg);
}

#[test]
fn empty_schedule_changes_nothing() {
    let mut s = FaultSchedule::empty();
    assert!(s.update(1.0).is_empty());
    assert_eq!(s.apply_sensor(0, Some(1.0)), Some(1.0));
    assert_eq!(s.apply_command(0, 2.0), 2.0);
    assert_eq!(s.load(0, 3.0), 3.0);
    assert_eq!(s.supply_pressure(0, 4.0, 1.0), 4.0);
    assert!(s.active().is_empty() && !s.any_active());
}

/// The transitions and active sets every window evaluated at every update
/// gives (the schedule's rule, written out): a change of `is_active`, or a
/// window that opened and closed between two updates after the first.
fn expected(
    events: &[FaultEvent],
    was: &mut [bool],
    last: Option<f64>,
    t: f64,
) -> Vec<(usize, Edge)> {
    let mut out = Vec::new();
    for (i, e) in events.iter().enumerate() {
        let now = e.is_active(t);
        if now != was[i] {
            out.push((i, if now { Edge::Start } else { Edge::End }));
            was[i] = now;
        } else if !now && last.is_some_and(|l| l < e.start_s) && e.end_s.is_some_and(|end| end <= t)
        {
            out.push((i, Edge::Start));
            out.push((i, Edge::End));
        }
    }
    out
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
    /// The indexed schedule (onset cursor, end heap, active list) reports
    /// the same transitions, in event order, and the same active events and
    /// loads as evaluating every window at every update: windows on a grid
    /// of 1 ms (so that onsets, ends and ticks coincide), permanent or not,
    /// updates mostly forward, some repeated, some going back.
    #[test]
    fn the_index_agrees_with_evaluating_every_window(
        windows in proptest::collection::vec((0u32..40, proptest::option::of(1u32..15)), 0..24),
        steps in proptest::collection::vec(-3i32..6, 1..60),
    ) {
        let configs: Vec<FaultEventConfig> = windows
            .iter()
            .enumerate()
            .map(|(i, (start, len))| FaultEventConfig {
                kind: if i % 2 == 0 { FaultType::Dropout } else { FaultType::LoadStep },
                target: if i % 2 == 0 { "x".into() } else { "load".into() },
                start_s: f64::from(*start) * 1e-3,
                end_s: len.map(|l| f64::from(start + l) * 1e-3),
                amplitude: None,
                probability: None,
                value: (i % 2 == 1).then_some(i as f64),
                fraction: None,
                cause: None,
            })
            .collect();
        let mut s = FaultSchedule::new(&configs, &TARGETS, 3).unwrap();
        let events = s.events().to_vec();
        let mut was = vec![false; events.len()];
        let mut last: Option<f64> = None;
        let mut k: i32 = 0;
        for step in steps {
            k = (k + step).max(0);
            let t = f64::from(k) * 1e-3;
            let got: Vec<(usize, Edge)> = s.update(t).iter().map(|tr| (tr.event, tr.edge)).collect();
            let want = expected(&events, &mut was, last, t);
            proptest::prop_assert_eq!(&got, &want, "t = {}", t);
            let active: Vec<usize> = (0..events.len()).filter(|&i| was[i]).collect();
            proptest::prop_assert_eq!(s.active(), active.as_slice(), "t = {}", t);
            let load = active
                .iter()
                .rev()
                .find(|&&i| i % 2 == 1)
                .map_or(0.5, |&i| i as f64);
            proptest::prop_assert_eq!(s.load(0, 0.5), load);
            let dropped = active.iter().any(|&i| i % 2 == 0);
            proptest::prop_assert_eq!(s.apply_sensor(0, Some(1.0)).is_none(), dropped);
            last = Some(t);
        }
    }
}
