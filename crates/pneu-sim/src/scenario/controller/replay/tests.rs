//! Replay: bit-for-bit reproduction of a pneu-sim log, the zero-order hold
//! at other rates, and the refusals (module doc) on hostile recordings.

use crate::config::Override;
use crate::log::McapLogger;
use crate::record::Recorder;
use crate::scenario::builtin::{load_builtin, BUILTIN};
use crate::scenario::{ControllerConfig, RunOptions, ScenarioConfig, Simulation};
use crate::SimConfigError;
use proptest::prelude::*;
use std::fmt::Write as _;
use std::path::Path;

use super::ReplayControllerConfig;

fn replay_config(file: &Path) -> ReplayControllerConfig {
    ReplayControllerConfig {
        file: file.to_string_lossy().into_owned(),
        format: None,
        channel: "/command".into(),
        time: None,
        start_s: 0.0,
        max_gap_s: None,
        fields: Default::default(),
    }
}

/// `scenario` with its controller replaced by a replay of `r`.
fn replaying(scenario: &ScenarioConfig, r: ReplayControllerConfig) -> ScenarioConfig {
    let mut c = scenario.clone();
    c.controller = ControllerConfig::Replay(r);
    c.cases.clear();
    c
}

fn record(c: &ScenarioConfig) -> Recorder {
    let mut rec = Recorder::new();
    Simulation::new(c)
        .unwrap()
        .run(Some(&mut rec), RunOptions::default())
        .unwrap();
    rec
}

fn column<'a>(rec: &'a Recorder, name: &str) -> &'a [f64] {
    rec.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// The reference-cylinder scenario, `ticks` long.
fn reference(ticks: u64) -> ScenarioConfig {
    let d = format!("duration_s={}", ticks as f64 / 1000.0);
    load_builtin("reference-cylinder", &[Override::parse(&d).unwrap()]).unwrap()
}

fn build_error(c: &ScenarioConfig) -> SimConfigError {
    Simulation::new(c).expect_err("the replay should be refused")
}

#[test]
fn a_replayed_pneu_sim_log_reproduces_every_plant_signal_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for builtin in BUILTIN {
        let base =
            load_builtin(builtin.name, &[Override::parse("duration_s=0.4").unwrap()]).unwrap();
        for (case, c) in base.expand_cases().unwrap() {
            let path = dir.path().join(format!("{}{case}.mcap", builtin.name));
            let mut log = McapLogger::create(&path).unwrap();
            let mut rec = Recorder::new();
            let mut tee = crate::record::Tee::new(&mut log, &mut rec);
            Simulation::new(&c)
                .unwrap()
                .run(Some(&mut tee), RunOptions::default())
                .unwrap();
            let replay = record(&replaying(&c, replay_config(&path)));
            for (topic, fields) in rec.channels() {
                if topic != "/plant" {
                    continue;
                }
                for f in fields {
                    let name = format!("plant.{f}");
                    let (a, b) = (column(&rec, &name), column(&replay, &name));
                    assert_eq!(a.len(), b.len());
                    for (k, (x, y)) in a.iter().zip(b).enumerate() {
                        assert_eq!(
                            x.to_bits(),
                            y.to_bits(),
                            "{} {case}: {name} at tick {k}: {x} vs {y}",
                            builtin.name
                        );
                    }
                }
            }
        }
    }
}

/// A CSV recording with a time column `t` and command column
/// `command.u`.
fn csv(times: &[f64], values: &[f64]) -> String {
    let mut s = String::from("t,command.u\n");
    for (t, u) in times.iter().zip(values) {
        let _ = writeln!(s, "{t},{u}");
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_slower_recording_is_held_over_several_ticks_and_a_faster_one_decimated() {
    let dir = tempfile::tempdir().unwrap();
    // 500 Hz for a 1 kHz run: each sample over two ticks.
    let times: Vec<f64> = (0..50).map(|i| f64::from(i) * 0.002).collect();
    let values: Vec<f64> = (0..50).map(|i| (f64::from(i) * 0.3).sin() * 0.5).collect();
    let p = write(dir.path(), "slow.csv", &csv(&times, &values));
    let rec = record(&replaying(&reference(100), replay_config(&p)));
    let u = column(&rec, "command.u");
    for (k, u) in u.iter().enumerate() {
        assert_eq!(*u, values[k / 2], "tick {k}");
    }
    // 4 kHz for a 1 kHz run: every fourth sample.
    let times: Vec<f64> = (0..400).map(|i| f64::from(i) * 0.00025).collect();
    let values: Vec<f64> = (0..400).map(|i| f64::from(i) * 1e-3).collect();
    let p = write(dir.path(), "fast.csv", &csv(&times, &values));
    let rec = record(&replaying(&reference(100), replay_config(&p)));
    for (k, u) in column(&rec, "command.u").iter().enumerate() {
        assert_eq!(*u, values[4 * k], "tick {k}");
    }
    // start_s shifts the recording: the run's t = 0 is the recording's 0.01 s.
    let mut r = replay_config(&p);
    r.start_s = 0.01;
    let rec = record(&replaying(&reference(50), r));
    let u = column(&rec, "command.u");
    assert_eq!(u[0], values[40]);
    assert_eq!(column(&rec, "diagnostics.recording_t_s")[0], times[40]);
}

#[test]
fn refusals_name_the_file_channel_field_and_time() {
    let dir = tempfile::tempdir().unwrap();
    let t: Vec<f64> = (0..100).map(|i| f64::from(i) * 1e-3).collect();
    let ok: Vec<f64> = vec![0.1; 100];
    let case = |name: &str, text: &str, ticks: u64| {
        let p = write(dir.path(), name, text);
        (
            build_error(&replaying(&reference(ticks), replay_config(&p))),
            p,
        )
    };
    // NaN stretch: its first time and length.
    let mut nan = ok.clone();
    nan[30..35].fill(f64::NAN);
    let (e, p) = case("nan.csv", &csv(&t, &nan), 100);
    assert_eq!(e.key, "controller.file");
    assert!(e.reason.contains(&p.display().to_string()), "{e}");
    assert!(e.reason.contains("channel `/command`"), "{e}");
    assert!(e.reason.contains("field `u`"), "{e}");
    assert!(e.reason.contains("t = 0.03 s (sample 30)"), "{e}");
    assert!(e.reason.contains("(5 samples)"), "{e}");
    // Time going backwards.
    let mut back = t.clone();
    back[50] = 0.02;
    let (e, _) = case("back.csv", &csv(&back, &ok), 100);
    assert!(e.reason.contains("does not increase at sample 50"), "{e}");
    // A gap (a lost stretch of samples).
    let gap: Vec<f64> = t
        .iter()
        .map(|&x| if x >= 0.05 { x + 0.01 } else { x })
        .collect();
    let (e, _) = case("gap.csv", &csv(&gap, &ok), 100);
    assert!(e.reason.contains("a gap of"), "{e}");
    assert!(e.reason.contains("from t = 0.049 s"), "{e}");
    // Shorter than the run.
    let (e, _) = case("short.csv", &csv(&t, &ok), 200);
    assert!(e.reason.contains("ends at t = 0.099 s"), "{e}");
    assert!(e.reason.contains("at most 0.1 s"), "{e}");
    // Starting after the run.
    let late: Vec<f64> = t.iter().map(|x| x + 0.5).collect();
    let (e, _) = case("late.csv", &csv(&late, &ok), 100);
    assert!(e.reason.contains("starts at t = 0.5 s"), "{e}");
    // A missing field lists the fields there are.
    let (e, _) = case("field.csv", "t,command.v\n0,1\n", 1);
    assert_eq!(e.key, "controller.fields");
    assert!(e.reason.contains("no field `u_applied` or `u`"), "{e}");
    assert!(e.reason.contains("(fields: v)"), "{e}");
    // A missing file, an unknown extension.
    let mut r = replay_config(&dir.path().join("absent.csv"));
    let e = build_error(&replaying(&reference(10), r.clone()));
    assert!(e.reason.contains("cannot be read"), "{e}");
    r.file = write(dir.path(), "x.txt", "t\n")
        .to_string_lossy()
        .into_owned();
    let e = build_error(&replaying(&reference(10), r));
    assert!(e.reason.contains("unknown format"), "{e}");
    // A configured field that is not a plant command.
    let p = write(dir.path(), "ok.csv", &csv(&t, &ok));
    let mut r = replay_config(&p);
    r.fields.insert("valve".into(), "u".into());
    let e = build_error(&replaying(&reference(10), r));
    assert_eq!(e.key, "controller.fields.valve");
}

#[test]
fn a_log_of_another_plant_kind_or_a_missing_channel_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ref.mcap");
    let c = reference(20);
    let mut log = McapLogger::create(&path).unwrap();
    Simulation::new(&c)
        .unwrap()
        .run(Some(&mut log), RunOptions::default())
        .unwrap();
    let vertical = load_builtin(
        "vertical-poly",
        &[Override::parse("duration_s=0.02").unwrap()],
    )
    .unwrap();
    let e = build_error(&replaying(&vertical, replay_config(&path)));
    assert_eq!(e.key, "controller.file");
    assert!(
        e.reason.contains(
            "plant is of kind `reference_cylinder`, but this scenario's plant is `cylinder`"
        ),
        "{e}"
    );
    let mut r = replay_config(&path);
    r.channel = "/commands".into();
    let e = build_error(&replaying(&c, r));
    assert!(e.reason.contains("channel `/commands`: no messages"), "{e}");
    assert!(
        e.reason.contains("/command,") || e.reason.contains("/command "),
        "{e}"
    );
}

#[test]
fn a_truncated_log_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let c = reference(50);
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), Default::default()).unwrap();
    Simulation::new(&c)
        .unwrap()
        .run(Some(&mut log), RunOptions::default())
        .unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    let full = write_bytes(dir.path(), "full.mcap", &bytes);
    Simulation::new(&replaying(&c, replay_config(&full))).expect("the whole log replays");
    let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(48));
    runner
        .run(&(0..bytes.len()), |cut| {
            let p = write_bytes(dir.path(), "cut.mcap", &bytes[..cut]);
            let e = build_error(&replaying(&c, replay_config(&p)));
            prop_assert_eq!(e.key.as_str(), "controller.file");
            prop_assert!(e.reason.contains("cut.mcap"), "{}", e);
            Ok(())
        })
        .unwrap();
}

fn write_bytes(dir: &Path, name: &str, bytes: &[u8]) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// What the module doc promises for a CSV recording of `times`, `values`
/// replayed over `ticks` ticks of 1 ms: `Some(commands)` (the zero-order
/// hold) when it is accepted, `None` when it must be refused.
fn expected(times: &[f64], values: &[f64], ticks: u64) -> Option<Vec<f64>> {
    let tol = super::TIME_TOLERANCE * 1e-3;
    if times.iter().any(|t| !t.is_finite()) || values.iter().any(|v| !v.is_finite()) {
        return None;
    }
    if times.windows(2).any(|w| w[1] <= w[0]) || times[0] > tol {
        return None;
    }
    let mut d: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    d.sort_by(f64::total_cmp);
    let gap = super::GAP_FACTOR * d.get(d.len() / 2).copied().unwrap_or(1e-3);
    if times.windows(2).any(|w| w[1] - w[0] > gap) {
        return None;
    }
    let last_tick = (ticks - 1) as f64 * 1e-3;
    if last_tick - times[times.len() - 1] > gap + tol {
        return None;
    }
    Some(
        (0..ticks)
            .map(|k| {
                let t = k as f64 * 1e-3;
                let i = times.iter().rposition(|&s| s <= t + tol).unwrap_or(0);
                values[i]
            })
            .collect(),
    )
}

/// A hostile recording: mostly regular times at 0.5 to 2 ms, with NaN,
/// backward and repeated times, NaN values, gaps and truncation mixed in.
fn hostile() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, u64)> {
    (
        1usize..60,
        prop_oneof![Just(1e-3), Just(5e-4), Just(2e-3)],
        proptest::collection::vec((0u8..40, -1.0f64..1.0), 60),
        1u64..80,
    )
        .prop_map(|(n, dt, noise, ticks)| {
            let mut times = Vec::with_capacity(n);
            let mut values = Vec::with_capacity(n);
            for (i, (kind, v)) in noise.into_iter().take(n).enumerate() {
                let mut t = i as f64 * dt;
                let mut u = v;
                match kind {
                    0 => t = f64::NAN,
                    1 => t -= 3.0 * dt,
                    2 => t = times.last().copied().unwrap_or(0.0),
                    3 => u = f64::NAN,
                    4 => u = f64::INFINITY,
                    5 => t += 10.0 * dt,
                    _ => {}
                }
                times.push(t);
                values.push(u);
            }
            (times, values, ticks)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// A hostile CSV recording is replayed exactly as the zero-order hold
    /// says when the module doc accepts it, and refused with an error
    /// naming the file and channel otherwise; never a panic, never a NaN
    /// command.
    #[test]
    fn hostile_recordings_are_held_exactly_or_refused((times, values, ticks) in hostile()) {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "rec.csv", &csv(&times, &values));
        let c = replaying(&reference(ticks), replay_config(&p));
        match (expected(&times, &values, ticks), Simulation::new(&c)) {
            (Some(want), Ok(sim)) => {
                let mut rec = Recorder::new();
                sim.run(Some(&mut rec), RunOptions::default()).unwrap();
                prop_assert_eq!(column(&rec, "command.u"), want.as_slice());
            }
            (None, Err(e)) => {
                prop_assert_eq!(e.key.as_str(), "controller.file");
                prop_assert!(e.reason.contains("rec.csv"), "{}", e);
                prop_assert!(e.reason.contains("channel `/command`"), "{}", e);
            }
            (Some(_), Err(e)) => prop_assert!(false, "refused a valid recording: {}", e),
            (None, Ok(_)) => prop_assert!(false, "accepted {:?} / {:?}", times, values),
        }
    }
}
