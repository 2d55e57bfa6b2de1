//! Fixtures shared by the integration tests: the fault matrix's scenarios
//! and faults (the built-in scenarios with the names a fault needs:
//! sensors, valve, supply, load; the fault kinds and the fault of each kind
//! on each scenario), used by the fault-matrix and the log-schema tests,
//! and the sync-step ablation overrides, used by the library's and the
//! command's sync-step tests.

#![allow(dead_code)]

use pneu_sim::fault::{FaultEventConfig, FaultType};

/// Fault windows start half a tick before tick 500 (t = 0.5 s), so which
/// ticks are inside never depends on rounding.
pub const ONSET_TICK: usize = 500;

/// One built-in scenario and the names the matrix needs.
pub struct Scn {
    pub name: &'static str,
    /// The case of a scenario with cases (soft-rotary).
    pub case: Option<&'static str>,
    /// Plant and reference fields of the tracked signal.
    pub tracked: (&'static str, &'static str),
    /// The position (rotation) sensor.
    pub position: &'static str,
    /// The sensor a `disturbance` targets (the ToF where there is one) and
    /// its spike amplitude (signal unit).
    pub disturbed: (&'static str, f64),
    pub valve: &'static str,
    pub supply: &'static str,
    /// Load target and the stepped value (N or N m); `None`: the plant has
    /// no load input.
    pub load: Option<(&'static str, f64)>,
    /// The `/diagnostics` field holding the fault bits of the controller
    /// that reads `position` (`None`: the benchmark PD, no fault policy).
    pub flags: Option<&'static str>,
    /// Commands and their safe values, as fields of `/command`.
    pub safe: &'static [(&'static str, f64)],
    pub u_range: (f64, f64),
    /// Atmosphere and supply (Pa abs): the chamber-pressure band.
    pub band: (f64, f64),
    /// Plant fields that are chamber pressures.
    pub pressures: &'static [&'static str],
    /// The plant field that shows the supply pressure (`None`: not a
    /// signal of the plant).
    pub supply_signal: Option<&'static str>,
}

pub const SCENARIOS: [Scn; 4] = [
    Scn {
        name: "reference-cylinder",
        case: None,
        tracked: ("x", "x_ref"),
        position: "x",
        disturbed: ("x", 1e-3),
        valve: "u",
        supply: "supply",
        load: None,
        flags: None,
        safe: &[("u", 0.0)],
        u_range: (-1.0, 1.0),
        band: (1.013e5, 6.0e5),
        pressures: &["p_a", "p_b"],
        supply_signal: None,
    },
    Scn {
        name: "sync-step",
        case: None,
        tracked: ("cyl1_x", "x_ref"),
        position: "cyl1_x",
        disturbed: ("cyl1_x", 1e-3),
        valve: "cyl1_valve_a",
        supply: "cyl1_supply",
        load: Some(("cyl1_load", 20.0)),
        flags: Some("cyl1_flags"),
        safe: &[("cyl1_valve_a", 5.0), ("cyl1_valve_b", 5.0)],
        u_range: (0.0, 10.0),
        band: (101_325.0, 601_325.0),
        pressures: &["cyl1_p_a", "cyl1_p_b", "cyl2_p_a", "cyl2_p_b"],
        supply_signal: Some("cyl1_p_s"),
    },
    Scn {
        name: "vertical-poly",
        case: None,
        tracked: ("x", "x_ref"),
        position: "x",
        disturbed: ("x", 1e-3),
        valve: "u",
        supply: "supply",
        load: Some(("load", -10.0)),
        flags: Some("flags"),
        safe: &[("u", 5.0)],
        u_range: (0.0, 10.0),
        band: (101_325.0, 601_325.0),
        pressures: &["p_a", "p_b"],
        supply_signal: Some("p_s"),
    },
    Scn {
        name: "soft-rotary",
        case: Some("a1.variable"),
        tracked: ("theta", "theta_ref"),
        position: "theta",
        disturbed: ("tof", 0.03),
        valve: "u1",
        supply: "regulator",
        load: Some(("torque", 0.5)),
        flags: Some("flags"),
        safe: &[("u1", 0.0), ("u2", 0.0)],
        u_range: (0.0, 1.0),
        band: (101_325.0, 200_000.0),
        pressures: &["pressure"],
        supply_signal: Some("p_reg"),
    },
];

/// The fault kinds of the matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum F {
    DropoutSingle,
    DropoutBurst,
    DropoutPermanent,
    NanBurst,
    StuckSensor,
    Disturbance,
    Supply50,
    SupplyAtm,
    StuckValve,
    LoadStep,
}

pub const FAULTS: [F; 10] = [
    F::DropoutSingle,
    F::DropoutBurst,
    F::DropoutPermanent,
    F::NanBurst,
    F::StuckSensor,
    F::Disturbance,
    F::Supply50,
    F::SupplyAtm,
    F::StuckValve,
    F::LoadStep,
];

/// The fault of kind `f` on scenario `s`: its config and the ticks of its
/// window (`end == None`: to the end of the run).
pub fn fault(s: &Scn, f: F) -> Option<(FaultEventConfig, usize, Option<usize>)> {
    let base = |kind, target: &str, ticks: Option<usize>| FaultEventConfig {
        kind,
        target: target.to_owned(),
        start_s: (ONSET_TICK as f64 - 0.5) * 1e-3,
        end_s: ticks.map(|n| (ONSET_TICK + n) as f64 * 1e-3 - 0.5e-3),
        amplitude: None,
        probability: None,
        value: None,
        fraction: None,
        cause: Some(format!("matrix {f:?}")),
    };
    let (cfg, n) = match f {
        F::DropoutSingle => (base(FaultType::Dropout, s.position, Some(1)), Some(1)),
        F::DropoutBurst => (base(FaultType::Dropout, s.position, Some(50)), Some(50)),
        F::DropoutPermanent => (base(FaultType::Dropout, s.position, None), None),
        F::NanBurst => (base(FaultType::Nan, s.position, Some(50)), Some(50)),
        F::StuckSensor => (
            base(FaultType::StuckSensor, s.position, Some(100)),
            Some(100),
        ),
        F::Disturbance => {
            let mut c = base(FaultType::Disturbance, s.disturbed.0, Some(500));
            c.amplitude = Some(s.disturbed.1);
            c.probability = Some(0.3);
            (c, Some(500))
        }
        F::Supply50 | F::SupplyAtm => {
            let mut c = base(FaultType::SupplyDrop, s.supply, Some(500));
            c.fraction = Some(if f == F::Supply50 { 0.5 } else { 0.0 });
            (c, Some(500))
        }
        F::StuckValve => (base(FaultType::StuckValve, s.valve, Some(100)), Some(100)),
        F::LoadStep => {
            let (target, value) = s.load?;
            let mut c = base(FaultType::LoadStep, target, None);
            c.value = Some(value);
            (c, None)
        }
    };
    Some((cfg, ONSET_TICK, n.map(|n| ONSET_TICK + n)))
}

/// The overrides that switch off every adaptation law of sync-step's four
/// controllers.
pub fn adaptation_off() -> Vec<String> {
    let mut v = Vec::new();
    for c in ["cylinder1", "cylinder2"] {
        for a in [
            "motion.d_f0",
            "motion.d_pa0",
            "motion.c_q",
            "pressure.adaptation",
        ] {
            v.push(format!("controller.pair.{c}.{a}.enabled=false"));
        }
    }
    v
}
