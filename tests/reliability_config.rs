//! Config validation matrix (Rust half; RELIABILITY.md,
//! "Core"): every numeric field of every pneu-core config struct, reached by
//! walking the config's serde tree, is set in turn to NaN, +inf, -inf, 0 and
//! a negative value; and each struct gets its structural cases (min > max,
//! unsorted thresholds, non-invertible weights, forgetting factor outside
//! (0, 1], ...). A non-finite value must give a `ConfigError` of kind
//! `NotFinite` whose section path and field name that field; zero and a
//! negative value must either be accepted (the field allows them) or give an
//! error naming that field (a reversed pair names its lower bound with
//! `BoundsReversed`, as `error::bounds` documents). Each test also checks
//! that its case count equals the count written in its RELIABILITY.md row.

mod rel_common;

use pneu_core::adapt::{Projection, ProjectionConfig};
use pneu_core::chamber::{AdiabaticConfig, CylinderConfig, PolytropicConfig};
use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig};
use pneu_core::control::arc_pressure::{ArcPressure, ArcPressureConfig};
use pneu_core::control::fault::FaultConfig;
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig};
use pneu_core::control::pid::{PidPosition, PidPositionConfig};
use pneu_core::control::soft_rotary::{SoftRotary, SoftRotaryConfig, VolumeMode};
use pneu_core::control::sync::SyncConfig;
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig};
use pneu_core::filter::{
    LowPass1Config, LowPass2Config, RegressorFilterConfig, StateVariableFilterConfig,
};
use pneu_core::flow::{IsentropicConfig, Iso6358Config, OrificeConfig};
use pneu_core::friction::{KarnoppConfig, PistonConfig, StribeckConfig};
use pneu_core::hysteresis::{Deadzone, DeadzoneParams};
use pneu_core::hysteresis::{Mpi, MpiParams};
use pneu_core::hysteresis::{Pi, PiParams};
use pneu_core::rls::Rls;
use pneu_core::rls::SMatrix;
use pneu_core::trajectory::{
    PieceConfig, Piecewise, PiecewiseConfig, Poly5Config, SegmentConfig, SineConfig,
    SmoothStepConfig,
};
use pneu_core::valve::{ProportionalValveConfig, PwmValveConfig};
use pneu_core::volume::VolumeEstimatorConfig;
use pneu_core::{ConfigError, ErrorKind};
use serde::de::DeserializeOwned;
use serde::Serialize;
use toml::Value;

type Check<C> = fn(&C) -> Result<(), ConfigError>;

/// Names of the elements of a tuple of configs (the sections their checks
/// use), and relations: `(field, other)` when a zero or negative `field`
/// legitimately breaks the documented range of `other`, which the error then
/// names (for example `u_max = 0` leaves `u_neutral` outside `[u_min,
/// u_max]`).
///
/// A structural case: description, mutation, expected (path, kind).
type Extra<C> = (&'static str, fn(&mut C), &'static str, ErrorKind);

/// Paths of the numeric leaves of `v` (keys joined by '.', array indices as
/// `[i]`).
fn leaves(v: &Value, path: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Float(_) | Value::Integer(_) => out.push(path.clone()),
        Value::Table(t) => {
            for (k, x) in t {
                path.push(k.clone());
                leaves(x, path, out);
                path.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(format!("[{i}]"));
                leaves(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn leaf_mut<'a>(v: &'a mut Value, path: &[String]) -> &'a mut Value {
    path.iter().fold(v, |v, seg| match seg.strip_prefix('[') {
        Some(i) => {
            &mut v.as_array_mut().unwrap()[i.trim_end_matches(']').parse::<usize>().unwrap()]
        }
        None => v.as_table_mut().unwrap().get_mut(seg).unwrap(),
    })
}

/// The field path a `ConfigError` should name for a serde path: indices and
/// enum variant names (capitalised keys) dropped.
fn field_path(names: &[&str], path: &[String]) -> String {
    let mut path = path.to_vec();
    if let Some(i) = path.first().and_then(|s| s.strip_prefix('[')) {
        if let Some(n) = names.get(i.trim_end_matches(']').parse::<usize>().unwrap()) {
            path[0] = n.to_string();
        }
    }
    path.iter()
        .filter(|s| !s.starts_with('[') && !s.starts_with(|c: char| c.is_ascii_uppercase()))
        .cloned()
        .collect::<Vec<_>>()
        .join(".")
}

fn describe(e: &ConfigError) -> String {
    format!("{e} ({:?})", e.kind)
}

/// Runs the matrix of `base`; panics with every failing case listed, or if
/// the number of cases is not the one RELIABILITY.md gives for `name`.
fn matrix<C: Serialize + DeserializeOwned + Clone, const K: usize>(
    name: &str,
    names: &[&str],
    relations: &[(&str, &str)],
    base: C,
    check: Check<C>,
    extra: [Extra<C>; K],
) {
    assert!(
        check(&base).is_ok(),
        "{name}: the baseline config is invalid: {:?}",
        check(&base)
    );
    let tree = Value::try_from(&base).unwrap();
    let mut paths = Vec::new();
    leaves(&tree, &mut Vec::new(), &mut paths);
    let mut failures = Vec::new();
    let mut cases = 0;
    let mut floats = 0;
    for p in &paths {
        let field = field_path(names, p);
        let is_int = matches!(leaf_mut(&mut tree.clone(), p), Value::Integer(_));
        let base_val = match leaf_mut(&mut tree.clone(), p) {
            Value::Float(x) => *x,
            Value::Integer(i) => *i as f64,
            _ => unreachable!(),
        };
        let mut values: Vec<(Value, bool)> = Vec::new();
        if is_int {
            // Integers (counts) are finite by type: zero is the bad value
            // that applies (negative ones do not deserialise).
            values.push((Value::Integer(0), false));
        } else {
            floats += 1;
            for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                values.push((Value::Float(x), true));
            }
            values.push((Value::Float(0.0), false));
            values.push((Value::Float(-base_val.abs().max(1.0)), false));
        }
        for (val, must_fail) in values {
            cases += 1;
            let mut t = tree.clone();
            *leaf_mut(&mut t, p) = val.clone();
            let cfg: C = match C::deserialize(t) {
                Ok(c) => c,
                Err(e) => {
                    failures.push(format!(
                        "{name}: {field} = {val}: does not deserialise: {e}"
                    ));
                    continue;
                }
            };
            match (check(&cfg), must_fail) {
                (Err(e), true) if e.is_at(&field) && e.kind == ErrorKind::NotFinite => {}
                (Err(e), false) if e.is_at(&field) => {}
                (Err(e), false) if e.kind == ErrorKind::BoundsReversed => {}
                (Err(e), false)
                    if relations
                        .iter()
                        .any(|(f, named)| *f == field && e.is_at(named)) => {}
                (Ok(()), false) => {}
                (r, _) => failures.push(format!(
                    "{name}: {field} = {val}: expected an error naming `{field}`, got {}",
                    r.map_or_else(|e| describe(&e), |()| "Ok".into())
                )),
            }
        }
    }
    for (what, mutate, path, kind) in &extra {
        cases += 1;
        let mut c = base.clone();
        mutate(&mut c);
        match check(&c) {
            Err(e) if e.is_at(path) && e.kind == *kind => {}
            r => failures.push(format!(
                "{name}: {what}: expected `{path}` {kind:?}, got {}",
                r.map_or_else(|e| describe(&e), |()| "Ok".into())
            )),
        }
    }
    println!(
        "{name}: {cases} cases: {floats} float fields x 5, {} counts, {K} structural",
        paths.len() - floats
    );
    assert!(
        failures.is_empty(),
        "{} failing cases:\n{}",
        failures.len(),
        failures.join("\n")
    );
    check_count(name, cases);
}

/// The case count written in the RELIABILITY.md row naming `test`
/// (`| ... | N cases: ... | ... | tests/reliability_config.rs::test |`).
fn documented_cases(test: &str) -> usize {
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/RELIABILITY.md")).unwrap();
    let needle = format!("tests/reliability_config.rs::{test}");
    let row = doc
        .lines()
        .find(|l| {
            l.trim_end()
                .trim_end_matches('|')
                .trim()
                .trim_matches('`')
                .ends_with(&needle)
        })
        .unwrap_or_else(|| panic!("no RELIABILITY.md row for {needle}"));
    let cell = row.split('|').nth(2).unwrap().trim();
    cell.split_whitespace()
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|_| panic!("row of {test} does not start with the case count: {cell}"))
}

/// Asserts that `n`, the case count of `test`, is the one RELIABILITY.md
/// documents.
fn check_count(test: &str, n: usize) {
    assert_eq!(
        n,
        documented_cases(test),
        "RELIABILITY.md case count of {test} is stale"
    );
}

const REV: ErrorKind = ErrorKind::BoundsReversed;

/// The check of a matrix whose config is a tuple of sections:
/// `in_sections!(c; 0: "iso", 1: "orifice")` validates `c.0` as section
/// `iso`, then `c.1` as section `orifice`.
macro_rules! in_sections {
    ($c:ident; $($i:tt: $section:literal),+) => {{
        use pneu_core::InSection;
        $($c.$i.validate().in_section($section)?;)+
        Ok(())
    }};
}

/// A matrix row that sets a pair of bounds the wrong way round
/// (`lo => a, hi => b` with `a > b`), refused as reversed at `path`.
macro_rules! reversed {
    ($name:literal, |$c:ident| $lo:expr => $a:expr, $hi:expr => $b:expr, $path:literal) => {
        (
            $name,
            |$c| {
                $lo = $a;
                $hi = $b;
            },
            $path,
            REV,
        )
    };
}
const OOR: ErrorKind = ErrorKind::OutOfRange;
const UNSORTED: ErrorKind = ErrorKind::NotSorted;
const NPOS: ErrorKind = ErrorKind::NotPositive;

// ---- flow, valve, chamber, friction ----------------------------------------

#[test]
fn flow_configs_matrix() {
    matrix(
        "flow_configs_matrix",
        &["iso", "orifice", "isentropic"],
        &[],
        (
            Iso6358Config::<f64>::with_conductance_l_per_s_bar(2.6, 0.4),
            OrificeConfig::<f64>::air(1.0e-6, 0.8, 0.3),
            IsentropicConfig::<f64>::vert_paper(2.0e-3),
        ),
        |c| in_sections!(c; 0: "iso", 1: "orifice", 2: "isentropic"),
        [("b >= 1", |c| c.0.b = 1.0, "iso.b", OOR)],
    );
}

#[test]
fn valve_configs_matrix() {
    matrix(
        "valve_configs_matrix",
        &["proportional", "pwm"],
        &[("proportional.u_max", "proportional.u_neutral")],
        (
            ProportionalValveConfig::<f64>::mpye_5_1_8_hf(),
            PwmValveConfig::<f64>::soft_paper(),
        ),
        |c| in_sections!(c; 0: "proportional", 1: "pwm"),
        [reversed!("u_min > u_max", |c| c.0.u_min => 10.0, c.0.u_max => 0.0, "proportional.u_min")],
    );
}

#[test]
fn chamber_configs_matrix() {
    matrix(
        "chamber_configs_matrix",
        &["cylinder", "polytropic", "adiabatic"],
        &[],
        (
            CylinderConfig::<f64>::dgpil_25_500(),
            PolytropicConfig::<f64>::richer_hurmuzlu(),
            AdiabaticConfig::<f64>::air(),
        ),
        |c| in_sections!(c; 0: "cylinder", 1: "polytropic", 2: "adiabatic"),
        [],
    );
}

#[test]
fn friction_configs_matrix() {
    matrix(
        "friction_configs_matrix",
        &["stribeck", "karnopp", "piston"],
        &[],
        (
            StribeckConfig::<f64>::reference_cylinder(),
            KarnoppConfig {
                deadband: 1e-4,
                viscous: 20.0,
                static_levels: [(0.0, 30.0), (0.5, 40.0)],
                coulomb_levels: [(0.0, 20.0), (0.5, 25.0)],
            },
            PistonConfig::<f64>::rodless(4.909e-4, 1.0, 0.0),
        ),
        |c| in_sections!(c; 0: "stribeck", 1: "karnopp", 2: "piston"),
        [
            (
                "unsorted static breakpoints",
                |c| c.1.static_levels = [(0.5, 30.0), (0.0, 40.0)],
                "karnopp.static_levels",
                UNSORTED,
            ),
            (
                "unsorted Coulomb breakpoints",
                |c| c.1.coulomb_levels = [(0.5, 20.0), (0.0, 25.0)],
                "karnopp.coulomb_levels",
                UNSORTED,
            ),
        ],
    );
}

// ---- estimators, filters, hysteresis, trajectories -------------------------

fn proj_base() -> ProjectionConfig<f64, 3> {
    ProjectionConfig::diagonal(
        [2.0, 0.5, 10.0],
        [-1.0, 0.0, 2.0],
        [1.0, 5.0, 2.0],
        [0.0, 1.0, 2.0],
    )
}

#[test]
fn projection_config_matrix() {
    matrix(
        "projection_config_matrix",
        &[],
        &[],
        proj_base(),
        |c| Projection::new(*c).map(|_| ()),
        [
            reversed!("min > max", |c| c.min[0] => 2.0, c.max[0] => 1.0, "min"),
            (
                "gamma not symmetric",
                |c| c.gamma[(0, 1)] = 1.0,
                "gamma",
                OOR,
            ),
            (
                "gamma not positive definite",
                |c| {
                    c.gamma = SMatrix::<f64, 3, 3>::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0)
                },
                "gamma",
                ErrorKind::NotPositive,
            ),
            (
                "gamma singular",
                |c| c.gamma[(2, 2)] = 0.0,
                "gamma",
                ErrorKind::NotPositive,
            ),
        ],
    );
}

#[test]
fn rls_config_matrix() {
    matrix(
        "rls_config_matrix",
        &[],
        &[],
        rel_common::rls_config(),
        |c| Rls::new(*c).map(|_| ()),
        [
            ("lambda > 1", |c| c.lambda = 1.0 + 1e-9, "lambda", OOR),
            ("lambda = 2", |c| c.lambda = 2.0, "lambda", OOR),
            ("lambda = 0", |c| c.lambda = 0.0, "lambda", NPOS),
            ("lambda < 0", |c| c.lambda = -0.5, "lambda", NPOS),
            ("p_max below tr P0", |c| c.p_max = 150.0, "p_max", OOR),
            ("q above p_max / 2N", |c| c.q = 300.0, "q", OOR),
            (
                "theta_min > theta_max",
                |c| {
                    c.theta_min[1] = 11.0;
                },
                "theta_min",
                REV,
            ),
        ],
    );
}

#[test]
fn filter_configs_matrix() {
    matrix(
        "filter_configs_matrix",
        &["lp1", "lp2", "svf", "regressor"],
        &[],
        (
            LowPass1Config { cutoff_hz: 20.0 },
            LowPass2Config {
                natural_freq_hz: 20.0,
                damping: 0.7,
            },
            StateVariableFilterConfig { pole_hz: 150.0 },
            RegressorFilterConfig { cutoff_hz: 5.0 },
        ),
        |c| in_sections!(c; 0: "lp1", 1: "lp2", 2: "svf", 3: "regressor"),
        [(
            "damping above MAX_DAMPING",
            |c| c.1.damping = 1.0e3,
            "lp2.damping",
            OOR,
        )],
    );
}

fn mpi_base() -> MpiParams<f64, 10, 10> {
    MpiParams::soft_table2_si()
}

#[test]
fn hysteresis_params_matrix() {
    matrix(
        "hysteresis_params_matrix",
        &["mpi", "pi", "deadzone"],
        &[],
        (
            mpi_base(),
            PiParams::at_rest(mpi_base().r_h, mpi_base().w_h),
            DeadzoneParams {
                d: mpi_base().d,
                w: mpi_base().w_d,
            },
        ),
        |c| {
            use pneu_core::InSection;
            Mpi::new(c.0).map(|_| ()).in_section("mpi")?;
            Pi::new(c.1).map(|_| ()).in_section("pi")?;
            Deadzone::new(c.2).map(|_| ()).in_section("deadzone")
        },
        [
            (
                "unsorted play thresholds",
                |c| c.0.r_h.swap_rows(3, 4),
                "mpi.r_h",
                UNSORTED,
            ),
            (
                "first play threshold not 0",
                |c| c.0.r_h[0] = 1.0,
                "mpi.r_h",
                OOR,
            ),
            (
                "unsorted deadzone thresholds",
                |c| c.0.d.swap_rows(3, 4),
                "mpi.d",
                UNSORTED,
            ),
            (
                "non-invertible play weights (w_h0 = 0)",
                |c| c.0.w_h[0] = 0.0,
                "mpi.w_h",
                NPOS,
            ),
            (
                "non-invertible play weights (cumulative sum <= 0)",
                |c| c.0.w_h[1] = -10.0 * c.0.w_h[0].abs(),
                "mpi.w_h",
                ErrorKind::NotInvertible,
            ),
            (
                "non-invertible deadzone weights",
                |c| c.0.w_d[1] = -10.0 * c.0.w_d[0].abs(),
                "mpi.w_d",
                ErrorKind::NotInvertible,
            ),
            (
                "unsorted PI thresholds",
                |c| c.1.r.swap_rows(1, 2),
                "pi.r",
                UNSORTED,
            ),
            (
                "non-invertible PI weights",
                |c| c.1.w[1] = -10.0 * c.1.w[0].abs(),
                "pi.w",
                ErrorKind::NotInvertible,
            ),
            (
                "unsorted deadzone thresholds (alone)",
                |c| c.2.d.swap_rows(1, 2),
                "deadzone.d",
                UNSORTED,
            ),
        ],
    );
}

#[test]
fn volume_estimator_config_matrix() {
    matrix(
        "volume_estimator_config_matrix",
        &[],
        &[("k_l0", "distance_min"), ("k_l1", "distance_min")],
        VolumeEstimatorConfig::<f64>::soft_paper(),
        |c| c.validate(),
        [
            reversed!("distance_min > distance_max", |c| c.distance_min => 0.2, c.distance_max => 0.1, "distance_min"),
            (
                "initial distance outside the range",
                |c| c.initial_distance = 1.0,
                "initial_distance",
                OOR,
            ),
        ],
    );
}

#[test]
fn trajectory_configs_matrix() {
    matrix(
        "trajectory_configs_matrix",
        &["poly5", "smooth_step", "sine", "piecewise"],
        &[],
        (
            Poly5Config::<f64>::vert_paper(),
            SmoothStepConfig::<f64>::sync_paper(),
            SineConfig {
                amplitude: 0.1,
                frequency_hz: 0.5,
                phase: 0.3,
                offset: 0.2,
            },
            PiecewiseConfig {
                pieces: [
                    PieceConfig {
                        start_time: 0.0,
                        segment: SegmentConfig::Hold(0.1),
                    },
                    PieceConfig {
                        start_time: 1.0,
                        segment: SegmentConfig::Poly5(Poly5Config::vert_paper()),
                    },
                ],
            },
        ),
        |c| {
            use pneu_core::InSection;
            c.0.validate().in_section("poly5")?;
            c.1.validate().in_section("smooth_step")?;
            c.2.validate().in_section("sine")?;
            Piecewise::new(c.3).map(|_| ()).in_section("piecewise")
        },
        [(
            "unsorted piece start times",
            |c| c.3.pieces[1].start_time = 0.0,
            "piecewise.pieces.start_time",
            UNSORTED,
        )],
    );
}

// ---- controllers ------------------------------------------------------------

#[test]
fn arc_pressure_config_matrix() {
    matrix(
        "arc_pressure_config_matrix",
        &[],
        &[("valve.u_max", "valve.u_neutral")],
        ArcPressureConfig::<f64>::sync_paper(),
        |c| ArcPressure::new(*c).map(|_| ()),
        [
            reversed!("c_q_min > c_q_max", |c| c.c_q_min => 1.0, c.c_q_max => 0.5, "c_q_min"),
            reversed!("adaptation min > max", |c| c.adaptation.min => 1.0, c.adaptation.max => -1.0, "adaptation.min"),
            (
                "safe command outside the valve range",
                |c| c.safe_command = 11.0,
                "safe_command",
                OOR,
            ),
            (
                "fault.latch_after = 0",
                |c| {
                    c.fault = FaultConfig {
                        latch_after: 0,
                        recovery_ticks: 0,
                    }
                },
                "fault.latch_after",
                NPOS,
            ),
        ],
    );
}

#[test]
fn arc_motion_config_matrix() {
    matrix(
        "arc_motion_config_matrix",
        &[],
        &[("valve.u_max", "valve.u_neutral")],
        ArcMotionConfig::<f64>::sync_paper(),
        |c| ArcMotion::new(*c).map(|_| ()),
        [
            reversed!("d_f0 min > max", |c| c.d_f0.min => 1.0, c.d_f0.max => -1.0, "d_f0.min"),
            (
                "c_q RLS lambda > 1",
                |c| c.c_q.rls.lambda = 1.5,
                "c_q.rls.lambda",
                OOR,
            ),
            (
                "c_q RLS lambda = 0",
                |c| c.c_q.rls.lambda = 0.0,
                "c_q.rls.lambda",
                NPOS,
            ),
            reversed!("c_q RLS theta_min > theta_max", |c| c.c_q.rls.theta_min[0] => 2.0, c.c_q.rls.theta_max[0] => 1.0, "c_q.rls.theta_min"),
            reversed!("valve u_min > u_max", |c| c.valve.u_min => 10.0, c.valve.u_max => 0.0, "valve.u_min"),
        ],
    );
}

#[test]
fn pid_configs_matrix() {
    matrix(
        "pid_configs_matrix",
        &["sync", "position"],
        &[("position.pid.out_max", "position.offset")],
        (
            SyncPairConfig::<f64>::sync_paper().sync,
            rel_common::pid_position_config(),
        ),
        |c: &(SyncConfig<f64>, PidPositionConfig<f64>)| {
            use pneu_core::InSection;
            c.0.validate().in_section("sync")?;
            PidPosition::new(c.1).map(|_| ()).in_section("position")
        },
        [
            reversed!("out_min > out_max", |c| c.0.pid.out_min => 1.0, c.0.pid.out_max => -1.0, "sync.pid.out_min"),
            reversed!("x_min > x_max", |c| c.1.x_min => 1.0, c.1.x_max => 0.0, "position.x_min"),
        ],
    );
}

#[test]
fn sync_pair_config_matrix() {
    matrix(
        "sync_pair_config_matrix",
        &[],
        &[
            (
                "cylinder1.motion.valve.u_max",
                "cylinder1.motion.valve.u_neutral",
            ),
            (
                "cylinder1.pressure.valve.u_max",
                "cylinder1.pressure.valve.u_neutral",
            ),
            (
                "cylinder2.motion.valve.u_max",
                "cylinder2.motion.valve.u_neutral",
            ),
            (
                "cylinder2.pressure.valve.u_max",
                "cylinder2.pressure.valve.u_neutral",
            ),
        ],
        SyncPairConfig::<f64>::sync_paper(),
        |c| SyncPair::new(*c).map(|_| ()),
        [
            reversed!("cylinder2 c_q_min > c_q_max", |c| c.cylinder2.pressure.c_q_min => 1.0, c.cylinder2.pressure.c_q_max => 0.5, "cylinder2.pressure.c_q_min"),
        ],
    );
}

#[test]
fn soft_rotary_config_matrix() {
    matrix(
        "soft_rotary_config_matrix",
        &[],
        &[
            ("volume.k_l0", "volume.distance_min"),
            ("volume.k_l1", "volume.distance_min"),
        ],
        SoftRotaryConfig::<f64>::soft_paper(),
        |c| SoftRotary::<f64>::new(*c).map(|_| ()),
        [
            (
                "gamma_min > gamma_max",
                |c| c.gamma_min[0] = 2.0 * c.gamma_max[0],
                "gamma_min",
                REV,
            ),
            reversed!("p_d_min > p_d_max", |c| c.p_d_min => 2.0e5, c.p_d_max => 1.5e5, "p_d_min"),
            reversed!("theta_min > theta_max", |c| c.theta_min => 1.0, c.theta_max => 0.0, "theta_min"),
            (
                "unsorted hysteresis thresholds",
                |c| c.hysteresis.r_h.swap_rows(2, 3),
                "hysteresis.r_h",
                UNSORTED,
            ),
            (
                "non-invertible hysteresis weights",
                |c| c.hysteresis.w_h[1] = -10.0 * c.hysteresis.w_h[0].abs(),
                "hysteresis.w_h",
                ErrorKind::NotInvertible,
            ),
        ],
    );
}

#[test]
fn soft_rotary_fixed_volume_matrix() {
    matrix(
        "soft_rotary_fixed_volume_matrix",
        &[],
        &[],
        SoftRotaryConfig::<f64>::soft_paper()
            .with_volume_mode(VolumeMode::Fixed { volume: 2.0e-4 }),
        |c| SoftRotary::<f64>::new(*c).map(|_| ()),
        [],
    );
}

#[test]
fn fsbasmc_config_matrix() {
    matrix(
        "fsbasmc_config_matrix",
        &[],
        &[("u_max", "u_neutral")],
        FsbasmcConfig::<f64>::vert_paper(),
        |c| Fsbasmc::<f64, 5>::new(*c).map(|_| ()),
        [
            reversed!("u_min > u_max", |c| c.u_min => 10.0, c.u_max => 0.0, "u_min"),
            (
                "g_min above g_max (the W_G box is empty)",
                |c| {
                    c.g_min = 3000.0;
                },
                "g_max",
                OOR,
            ),
            reversed!("pos_min > pos_max", |c| c.pos_min => 1.0, c.pos_max => 0.0, "pos_min"),
        ],
    );
}
