//! Fault injection matrix: every built-in scenario under
//! every fault kind of [`pneu_sim::fault`], 1.5 s simulated, logged to an
//! in-memory MCAP read back with the Rust `mcap` reader.
//!
//! Every run checks the invariants that hold whatever the fault:
//! - the run ends (no divergence), 1500 ticks, one message per numeric
//!   channel per tick;
//! - each fault transition is on the `/fault_events` channel at its tick
//!   time, with its kind, target, cause and window, and the same records are
//!   in `summary.faults`; the `/faults` count of active faults is 1 on exactly the ticks of the
//!   window;
//! - every command and applied command is finite and inside the valve's
//!   range on every tick; every plant signal is finite and the chamber
//!   pressures stay between the atmosphere and the supply (1 kPa slack).
//!
//! Each row then checks its own expected behaviour (the `Expect` fields,
//! the same numbers as RELIABILITY.md's "Simulator" rows): the largest
//! tracking error during the run, the error in the last 0.3 s (recovery
//! after a window that ended at 1.0 s at the latest), and, for the
//! controllers with pneu-core's fault policy, the flag bits and the command
//! tick by tick (held command, latched safe command from the `latch_after`-th
//! bad tick, a ramp back over `recovery_ticks` ticks).

mod common;

use common::{fault, Scn, F, FAULTS, ONSET_TICK, SCENARIOS};
use mcap::MessageStream;
use pneu_sim::fault::{FaultEventConfig, FaultType};
use pneu_sim::log::{LogOptions, McapLogger};
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, RunSummary, ScenarioConfig, Simulation};
use std::collections::BTreeMap;
use std::io::Cursor;
use F::*;

const DURATION_S: f64 = 1.5;
const TICKS: usize = 1500;

/// pneu-core `FaultFlags` bits (crates/pneu-core/src/control/fault.rs).
const BAD_INPUT: u16 = 1;
const LATCHED: u16 = 1 << 5;
const RECOVERING: u16 = 1 << 6;
const ESTIMATOR_DEGRADED: u16 = 1 << 8;
/// Every scenario's controller that has the policy uses latch_after = 3,
/// recovery_ticks = 20 (the built-in files).
const LATCH_AFTER: usize = 3;
const RECOVERY_TICKS: usize = 20;

fn config(s: &Scn, faults: Vec<FaultEventConfig>) -> ScenarioConfig {
    let base = load_builtin(s.name, &[]).unwrap();
    let mut c = match s.case {
        Some(case) => {
            base.expand_cases()
                .unwrap()
                .into_iter()
                .find(|(n, _)| n == case)
                .unwrap()
                .1
        }
        None => base,
    };
    c.duration_s = DURATION_S;
    c.faults = faults;
    c
}

/// A run's log, read back: per topic, the messages as JSON objects.
struct Log {
    topics: BTreeMap<String, Vec<serde_json::Map<String, serde_json::Value>>>,
}

impl Log {
    fn read(bytes: &[u8]) -> Self {
        let mut topics: BTreeMap<String, Vec<_>> = BTreeMap::new();
        for m in MessageStream::new(bytes).unwrap() {
            let m = m.unwrap();
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let serde_json::Value::Object(o) = v else {
                panic!("not an object")
            };
            // log_time is the tick time in ns.
            let t = o["t_s"].as_f64().unwrap();
            assert_eq!(m.log_time, (t * 1e9).round() as u64);
            topics.entry(m.channel.topic.clone()).or_default().push(o);
        }
        // The file is closed: summary and footer present and consistent.
        let summary = mcap::Summary::read(bytes).unwrap().expect("a summary");
        let total: usize = topics.values().map(Vec::len).sum();
        assert_eq!(summary.stats.unwrap().message_count, total as u64);
        Self { topics }
    }

    /// A numeric field over the ticks (`null` = NaN).
    fn series(&self, topic: &str, field: &str) -> Vec<f64> {
        self.topics[topic]
            .iter()
            .map(|m| {
                let v = m.get(field).unwrap_or_else(|| panic!("{topic}.{field}"));
                v.as_f64().unwrap_or(f64::NAN)
            })
            .collect()
    }
}

fn run(cfg: &ScenarioConfig) -> (RunSummary, Log) {
    let sim = Simulation::new(cfg).unwrap();
    let mut log = McapLogger::from_writer(Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let summary = sim.run(Some(&mut log), RunOptions::default()).unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    (summary, Log::read(&bytes))
}

fn tracking_error(s: &Scn, log: &Log) -> Vec<f64> {
    let x = log.series("/plant", s.tracked.0);
    let r = log.series("/reference", s.tracked.1);
    x.iter().zip(&r).map(|(a, b)| a - b).collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The checks every run passes (module doc).
fn invariants(
    s: &Scn,
    cfg: &FaultEventConfig,
    window: (usize, Option<usize>),
    sum: &RunSummary,
    log: &Log,
) {
    let tag = format!("{} {}", s.name, cfg.cause.as_deref().unwrap_or(""));
    assert_eq!(sum.ticks, TICKS as u64, "{tag}");
    for (topic, msgs) in &log.topics {
        if topic != "/fault_events" {
            assert_eq!(msgs.len(), TICKS, "{tag} {topic}");
        }
    }
    // Fault events: channel == summary, at the tick times of the window.
    let events: Vec<serde_json::Value> = log.topics["/fault_events"]
        .iter()
        .map(|m| serde_json::Value::Object(m.clone()))
        .collect();
    let from_summary: Vec<serde_json::Value> = sum
        .faults
        .iter()
        .map(|r| serde_json::to_value(r).unwrap())
        .collect();
    assert_eq!(events, from_summary, "{tag}");
    let mut want = vec![("start", window.0)];
    if let Some(end) = window.1 {
        want.push(("end", end));
    }
    assert_eq!(events.len(), want.len(), "{tag}: {events:?}");
    for (e, (edge, tick)) in events.iter().zip(&want) {
        assert_eq!(e["edge"], *edge, "{tag}");
        assert_eq!(e["t_s"].as_f64().unwrap(), *tick as f64 * 1e-3, "{tag}");
        assert_eq!(e["kind"], cfg.kind.name(), "{tag}");
        assert_eq!(e["target"], cfg.target.as_str(), "{tag}");
        assert_eq!(e["cause"], cfg.cause.as_deref().unwrap(), "{tag}");
        assert_eq!(e["start_s"].as_f64(), Some(cfg.start_s), "{tag}");
        assert_eq!(e["end_s"].as_f64(), cfg.end_s, "{tag}");
    }
    let flag = log.series("/faults", "active");
    for (k, v) in flag.iter().enumerate() {
        let inside = k >= window.0 && window.1.is_none_or(|e| k < e);
        assert_eq!(*v, if inside { 1.0 } else { 0.0 }, "{tag} flag tick {k}");
    }
    // Commands finite and in range; plant finite, pressures in band.
    let fields: Vec<String> = log.topics["/command"][0]
        .keys()
        .filter(|k| *k != "t_s")
        .cloned()
        .collect();
    for f in &fields {
        for (k, u) in log.series("/command", f).iter().enumerate() {
            assert!(
                u.is_finite() && *u >= s.u_range.0 && *u <= s.u_range.1,
                "{tag} {f} tick {k}: {u}"
            );
        }
    }
    for m in &log.topics["/plant"] {
        for (k, v) in m {
            assert!(
                v.as_f64().is_some_and(f64::is_finite),
                "{tag} plant {k}: {v}"
            );
        }
    }
    for p in s.pressures {
        for (k, v) in log.series("/plant", p).iter().enumerate() {
            assert!(
                *v >= 0.5 * s.band.0 && *v <= 1.05 * s.band.1,
                "{tag} {p} tick {k}: {v}"
            );
        }
    }
}

/// What the controller's fault policy must show (pneu-core
/// `control::fault`), read from the flag bits and the commands.
#[derive(Debug, Clone, Copy)]
enum Policy {
    /// The fault is invisible to the input checks: `BAD_INPUT` never set.
    NoFlag,
    /// One bad tick at the onset: flagged on that tick, command held (equal
    /// to the tick before), no latch, a ramp over the next
    /// `recovery_ticks` ticks.
    HoldOne,
    /// Bad ticks from `first_bad` to the window's end: flagged on each, the
    /// command held for the first `latch_after - 1`, the safe command
    /// (latched) from the `latch_after`-th; after the window a ramp of
    /// `recovery_ticks` ticks whose first step is at most 1/recovery_ticks
    /// of the valve range (bumpless).
    Latch { first_bad: usize },
    /// The benchmark PD: `u = 0` (valve closed) from `from` to the window's
    /// end; it has no flags.
    PdClosed { from: usize },
    /// An auxiliary estimator (the ToF volume estimator) flags
    /// `ESTIMATOR_DEGRADED` inside the window; `BAD_INPUT` never set.
    Degraded,
    /// No flag to check (the benchmark PD under a plausible fault).
    Bounds,
}

/// One row: the largest |tracking error| over the run and over its last
/// 0.3 s (plant units: m, rad), and the policy.
struct Expect {
    fault: F,
    max_error: f64,
    last_error: f64,
    policy: Policy,
}

const fn row(fault: F, max_error: f64, last_error: f64, policy: Policy) -> Expect {
    Expect {
        fault,
        max_error,
        last_error,
        policy,
    }
}

/// Ticks a missing reading is held by the adapters (MAX_HOLD_S at 1 kHz):
/// a permanent dropout becomes a bad input on the 51st missing tick.
const LOST_TICK: usize = ONSET_TICK + 50;

fn check_policy(s: &Scn, e: &Expect, window: (usize, Option<usize>), log: &Log) {
    let tag = format!("{} {:?}", s.name, e.fault);
    let flags: Vec<u16> = match s.flags {
        Some(f) => log
            .series("/diagnostics", f)
            .iter()
            .map(|v| *v as u16)
            .collect(),
        None => vec![0; TICKS],
    };
    let has = |k: usize, bit: u16| flags[k] & bit != 0;
    let u: Vec<Vec<f64>> = s
        .safe
        .iter()
        .map(|(c, _)| log.series("/command", &format!("{c}_applied")))
        .collect();
    let end = window.1.unwrap_or(TICKS);
    match e.policy {
        Policy::NoFlag => {
            assert!(flags.iter().all(|f| f & BAD_INPUT == 0), "{tag}");
        }
        Policy::Degraded => {
            assert!(flags.iter().all(|f| f & BAD_INPUT == 0), "{tag}");
            assert!(
                (window.0..end).any(|k| has(k, ESTIMATOR_DEGRADED)),
                "{tag}: no ESTIMATOR_DEGRADED in the window"
            );
        }
        Policy::HoldOne => {
            let k = window.0;
            assert!(has(k, BAD_INPUT) && !has(k, LATCHED), "{tag}");
            assert!(!has(k - 1, BAD_INPUT) && !has(k + 1, BAD_INPUT), "{tag}");
            for c in &u {
                assert_eq!(c[k], c[k - 1], "{tag}: held command");
            }
            for j in k + 1..=k + RECOVERY_TICKS {
                assert!(has(j, RECOVERING), "{tag} tick {j}");
            }
            assert!(!has(k + RECOVERY_TICKS + 1, RECOVERING), "{tag}");
            assert!(flags.iter().all(|f| f & LATCHED == 0), "{tag}");
        }
        Policy::Latch { first_bad } => {
            assert!(!has(first_bad - 1, BAD_INPUT), "{tag}");
            for k in first_bad..end {
                assert!(has(k, BAD_INPUT), "{tag} tick {k}");
                let latched = k >= first_bad + LATCH_AFTER - 1;
                assert_eq!(has(k, LATCHED), latched, "{tag} tick {k}");
                for (c, (name, safe)) in u.iter().zip(s.safe) {
                    if latched {
                        assert_eq!(c[k], *safe, "{tag} {name} tick {k}: safe command");
                    } else {
                        assert_eq!(c[k], c[first_bad - 1], "{tag} {name} tick {k}: held");
                    }
                }
            }
            if end < TICKS {
                assert!(!has(end, BAD_INPUT) && !has(end, LATCHED), "{tag}");
                for j in end..end + RECOVERY_TICKS {
                    assert!(has(j, RECOVERING), "{tag} tick {j}");
                }
                assert!(!has(end + RECOVERY_TICKS, RECOVERING), "{tag}");
                let step = (s.u_range.1 - s.u_range.0) / RECOVERY_TICKS as f64;
                for (c, (name, _)) in u.iter().zip(s.safe) {
                    let jump = (c[end] - c[end - 1]).abs();
                    assert!(
                        jump <= step + 1e-12,
                        "{tag} {name}: first recovery step {jump}"
                    );
                }
            }
        }
        Policy::PdClosed { from } => {
            for (k, v) in u[0].iter().enumerate().take(end).skip(from) {
                assert_eq!(*v, 0.0, "{tag} tick {k}");
            }
            assert_ne!(u[0][from - 1], 0.0, "{tag}");
        }
        Policy::Bounds => {}
    }
}

/// The fault acts on its signal as its kind says (read from the log).
fn check_effect(s: &Scn, cfg: &FaultEventConfig, window: (usize, Option<usize>), log: &Log) {
    let tag = format!("{} {}", s.name, cfg.cause.as_deref().unwrap_or(""));
    let end = window.1.unwrap_or(TICKS);
    let inside = window.0..end;
    match cfg.kind {
        FaultType::Dropout | FaultType::Nan => {
            let m = log.series("/measurement", &cfg.target);
            assert!(inside.clone().all(|k| m[k].is_nan()), "{tag}");
            assert!(m[window.0 - 1].is_finite(), "{tag}");
        }
        FaultType::StuckSensor => {
            let m = log.series("/measurement", &cfg.target);
            assert!(inside.clone().all(|k| m[k] == m[window.0 - 1]), "{tag}");
            assert!(m[end] != m[window.0 - 1], "{tag}: released");
        }
        FaultType::StuckValve => {
            let c = log.series("/command", &cfg.target);
            let a = log.series("/command", &format!("{}_applied", cfg.target));
            assert!(inside.clone().all(|k| a[k] == c[window.0 - 1]), "{tag}");
            assert!(inside.clone().any(|k| c[k] != a[k]), "{tag}: the law moved");
            assert!(
                (0..window.0).chain(end..TICKS).all(|k| a[k] == c[k]),
                "{tag}"
            );
        }
        FaultType::SupplyDrop => {
            if let Some(sig) = s.supply_signal {
                let p = log.series("/plant", sig);
                let f = cfg.fraction.unwrap();
                let want = s.band.0 + f * (s.band.1 - s.band.0);
                for k in inside.clone().skip(1) {
                    assert!(
                        (p[k] - want).abs() <= 1e-6 * want,
                        "{tag} tick {k}: {}",
                        p[k]
                    );
                }
                assert!(
                    (p[window.0 - 1] - s.band.1).abs() <= 1e-6 * s.band.1,
                    "{tag}"
                );
            }
        }
        FaultType::Disturbance | FaultType::LoadStep => {}
    }
}

fn matrix(s: &Scn, rows: &[Expect]) {
    assert_eq!(
        rows.iter().map(|r| r.fault).collect::<Vec<_>>(),
        FAULTS
            .iter()
            .copied()
            .filter(|f| fault(s, *f).is_some())
            .collect::<Vec<_>>(),
        "one row per applicable fault"
    );
    for e in rows {
        let (cfg, a, b) = fault(s, e.fault).unwrap();
        let (sum, log) = run(&config(s, vec![cfg.clone()]));
        invariants(s, &cfg, (a, b), &sum, &log);
        check_effect(s, &cfg, (a, b), &log);
        check_policy(s, e, (a, b), &log);
        let err = tracking_error(s, &log);
        let (max, last) = (max_abs(&err), max_abs(&err[TICKS - 300..]));
        println!(
            "{} {:?}: max |e| {max:.4e}, last 0.3 s {last:.4e}",
            s.name, e.fault
        );
        if std::env::var_os("PNEU_FAULT_MATRIX_MEASURE").is_some() {
            // Measuring mode (after a retuning): print, check no bound.
            continue;
        }
        assert!(
            max <= e.max_error,
            "{} {:?}: max |e| {max}",
            s.name,
            e.fault
        );
        assert!(
            last <= e.last_error,
            "{} {:?}: last |e| {last}",
            s.name,
            e.fault
        );
    }
}

fn scenario(name: &str) -> &'static Scn {
    SCENARIOS.iter().find(|s| s.name == name).unwrap()
}

// Bounds: each row's `max_error` bounds the largest tracking error |e| of
// the run and its `last_error` the largest in the last 0.3 s (m; rad for
// soft-rotary). Each is 1.4 to 10 times the error the scenario gives
// (reference-cylinder's and the supply-to-atmosphere rows about 1.5
// times), so a small change of tuning does not trip them but a lost fault
// policy does; `PNEU_FAULT_MATRIX_MEASURE=1` prints the errors and checks
// no bound. The fault-free runs (1.5 s, same seeds) give max / last-0.3-s
// |e| of reference-cylinder 8.38 / 8.29 mm, sync-step 1.41 / 0.019 mm,
// vertical-poly 2.28 / 2.09 mm; soft-rotary a1.variable gives 4.7 / 3.2
// mrad with one dropped sample (its DropoutSingle row). Its supply to
// atmosphere leaves 136 mrad in the last 0.3 s (integral gain 6 kPa/(deg s)).

/// The expected behaviour of every row, by scenario (the test function
/// that runs it is `<scenario>_faults`, with `_` for `-`).
fn rows(name: &str) -> Vec<Expect> {
    let pd = |from| Policy::PdClosed { from };
    let latch = |first_bad| Policy::Latch { first_bad };
    match name {
        "reference-cylinder" => vec![
            row(DropoutSingle, 12.6e-3, 12.5e-3, Policy::Bounds),
            row(DropoutBurst, 12.6e-3, 12.5e-3, Policy::Bounds),
            row(DropoutPermanent, 0.13, 0.13, pd(LOST_TICK)),
            row(NanBurst, 32e-3, 12.5e-3, pd(ONSET_TICK)),
            row(StuckSensor, 84e-3, 12.5e-3, Policy::Bounds),
            row(Disturbance, 12.6e-3, 12.5e-3, Policy::Bounds),
            row(Supply50, 26e-3, 12.5e-3, Policy::Bounds),
            row(SupplyAtm, 82e-3, 12.5e-3, Policy::Bounds),
            row(StuckValve, 12.6e-3, 12.5e-3, Policy::Bounds),
        ],
        "sync-step" => vec![
            row(DropoutSingle, 2.2e-3, 0.045e-3, Policy::NoFlag),
            row(DropoutBurst, 16e-3, 0.045e-3, Policy::NoFlag),
            row(DropoutPermanent, 0.19, 0.19, latch(LOST_TICK)),
            row(NanBurst, 10e-3, 0.045e-3, latch(ONSET_TICK)),
            row(StuckSensor, 59e-3, 0.045e-3, Policy::NoFlag),
            row(Disturbance, 2.2e-3, 0.045e-3, Policy::NoFlag),
            row(Supply50, 0.18, 5e-3, Policy::NoFlag),
            row(SupplyAtm, 0.35, 18e-3, Policy::NoFlag),
            row(StuckValve, 4.6e-3, 0.047e-3, Policy::NoFlag),
            row(LoadStep, 2.2e-3, 0.045e-3, Policy::NoFlag),
        ],
        "vertical-poly" => vec![
            row(DropoutSingle, 3.5e-3, 3.2e-3, Policy::HoldOne),
            row(DropoutBurst, 7.8e-3, 3.2e-3, latch(ONSET_TICK)),
            row(DropoutPermanent, 0.24, 0.24, latch(ONSET_TICK)),
            row(NanBurst, 7.8e-3, 3.2e-3, latch(ONSET_TICK)),
            row(StuckSensor, 97e-3, 24e-3, Policy::NoFlag),
            row(Disturbance, 30e-3, 16e-3, Policy::NoFlag),
            row(Supply50, 23e-3, 4.1e-3, Policy::NoFlag),
            row(SupplyAtm, 0.23, 0.17, Policy::NoFlag),
            row(StuckValve, 15e-3, 3.2e-3, Policy::NoFlag),
            row(LoadStep, 3.4e-3, 3.3e-3, Policy::NoFlag),
        ],
        "soft-rotary" => vec![
            row(DropoutSingle, 27e-3, 12.5e-3, Policy::NoFlag),
            row(DropoutBurst, 57e-3, 12.5e-3, Policy::NoFlag),
            row(DropoutPermanent, 0.97, 0.97, latch(LOST_TICK)),
            row(NanBurst, 35e-3, 12.6e-3, latch(ONSET_TICK)),
            row(StuckSensor, 0.18, 10e-3, Policy::NoFlag),
            row(Disturbance, 27e-3, 12.5e-3, Policy::Degraded),
            row(Supply50, 27e-3, 12.5e-3, Policy::NoFlag),
            row(SupplyAtm, 0.54, 0.21, Policy::NoFlag),
            row(StuckValve, 27e-3, 12e-3, Policy::NoFlag),
            row(LoadStep, 27e-3, 8.3e-3, Policy::NoFlag),
        ],
        _ => Vec::new(),
    }
}

#[test]
fn reference_cylinder_faults() {
    matrix(scenario("reference-cylinder"), &rows("reference-cylinder"));
    // The benchmark plant has no load input: a load step is refused with
    // the key and the known names.
    let s = scenario("reference-cylinder");
    let mut cfg = fault(scenario("vertical-poly"), LoadStep).unwrap().0;
    cfg.target = "load".into();
    let e = Simulation::new(&config(s, vec![cfg])).unwrap_err();
    assert_eq!(e.key, "faults[0].target");
    assert_eq!(
        e.reason,
        "unknown load `load` (this scenario has no load targets)"
    );
}

#[test]
fn sync_step_faults() {
    matrix(scenario("sync-step"), &rows("sync-step"));
}

#[test]
fn vertical_poly_faults() {
    matrix(scenario("vertical-poly"), &rows("vertical-poly"));
}

#[test]
fn soft_rotary_faults() {
    matrix(scenario("soft-rotary"), &rows("soft-rotary"));
}

/// A number without trailing zeros (`12.6`, `0.03`, `190`).
fn num(x: f64) -> String {
    let s = format!("{x:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_owned()
}

fn describe_fault(s: &Scn, f: F) -> String {
    let p = s.position;
    match f {
        DropoutSingle => format!("dropout of `{p}`, 1 tick"),
        DropoutBurst => format!("dropout of `{p}`, 50 ticks"),
        DropoutPermanent => format!("dropout of `{p}`, permanent"),
        NanBurst => format!("NaN on `{p}`, 50 ticks"),
        StuckSensor => format!("stuck sensor `{p}`, 100 ticks"),
        Disturbance => format!(
            "disturbance on `{}` (spikes up to {}, p = 0.3), 500 ticks",
            s.disturbed.0,
            num(s.disturbed.1)
        ),
        Supply50 => format!("supply `{}` drop to 50 % gauge, 500 ticks", s.supply),
        SupplyAtm => format!("supply `{}` drop to atmosphere, 500 ticks", s.supply),
        StuckValve => format!("stuck valve `{}` (last command), 100 ticks", s.valve),
        LoadStep => {
            let (t, v) = s.load.unwrap_or(("", 0.0));
            format!("load step `{t}` to {}, permanent", num(v))
        }
    }
}

fn describe_policy(s: &Scn, e: &Expect) -> String {
    let windowed = fault(s, e.fault).is_some_and(|f| f.2.is_some());
    let safe: Vec<String> = s
        .safe
        .iter()
        .map(|(c, v)| format!("{c} = {}", num(*v)))
        .collect();
    match e.policy {
        Policy::NoFlag if matches!(e.fault, DropoutSingle | DropoutBurst) => {
            "the last reading is held (up to 50 ms), no BAD_INPUT".into()
        }
        Policy::NoFlag => "no BAD_INPUT (the readings stay plausible)".into(),
        Policy::Degraded => "ESTIMATOR_DEGRADED raised in the window, no BAD_INPUT".into(),
        Policy::Bounds => "no fault policy (benchmark PD): bounds only".into(),
        Policy::HoldOne => {
            format!("BAD_INPUT on that tick, command held, no latch, {RECOVERY_TICKS}-tick ramp")
        }
        Policy::PdClosed { from } => format!(
            "u = 0 (valve closed) from tick {} after onset, no flag (benchmark PD)",
            from - ONSET_TICK
        ),
        Policy::Latch { first_bad } => {
            let mut t = format!(
                "BAD_INPUT from tick {} after onset, command held {} ticks, safe command ({}) latched from the {}rd bad tick",
                first_bad - ONSET_TICK,
                LATCH_AFTER - 1,
                safe.join(", "),
                LATCH_AFTER
            );
            if windowed {
                t.push_str(&format!(
                    ", {RECOVERY_TICKS}-tick ramp back (first step <= 1/{RECOVERY_TICKS} of the range)"
                ));
            }
            t
        }
    }
}

/// The RELIABILITY.md row of one matrix entry.
fn render(s: &Scn, e: &Expect, test: &str) -> String {
    let (scale, unit) = if s.tracked.0 == "theta" {
        (1e3, "mrad")
    } else {
        (1e3, "mm")
    };
    let case = s.case.map(|c| format!(" {c}")).unwrap_or_default();
    format!(
        "| pneu-sim `{}`{case} | {} | {}; max error <= {} {unit}, in the last 0.3 s <= {} {unit}; commands finite in [{}, {}]; on `/fault_events` and in `summary.faults` | `crates/pneu-sim/tests/fault_matrix.rs::{test}` |",
        s.name,
        describe_fault(s, e.fault),
        describe_policy(s, e),
        num(e.max_error * scale),
        num(e.last_error * scale),
        num(s.u_range.0),
        num(s.u_range.1),
    )
}

/// RELIABILITY.md has the row of every matrix entry, word for word (so the
/// table cannot drift from the bounds and policies tested here). Run with
/// `--nocapture` to print the rows.
#[test]
fn reliability_md_lists_every_fault_row() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../RELIABILITY.md");
    let doc = std::fs::read_to_string(path).unwrap_or_default();
    let mut missing = Vec::new();
    for s in &SCENARIOS {
        let test = format!("{}_faults", s.name.replace('-', "_"));
        for e in rows(s.name) {
            let line = render(s, &e, &test);
            println!("{line}");
            if !doc.lines().any(|l| l.trim() == line) {
                missing.push(line);
            }
        }
    }
    assert!(
        missing.is_empty(),
        "RELIABILITY.md lacks {} rows:\n{}",
        missing.len(),
        missing.join("\n")
    );
}
