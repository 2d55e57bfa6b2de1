//! Shared strategies of the reliability tests (`tests/reliability_*.rs`,
//! `tests/soak.rs`): floats over the whole domain, periods, and "mostly
//! plausible, sometimes corrupted" sample streams.
#![allow(dead_code)]

use pneu_core::control::pid::PidPositionConfig;
use pneu_core::num::Real;
use pneu_core::rls::{RlsConfig, SVector};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

/// Cylinder measurement ranges: x, v, p_a, p_b, p_s.
pub const CYL: &[(f64, f64)] = &[
    (0.0, 0.5),
    (-0.5, 0.5),
    (1.0e5, 7.0e5),
    (1.0e5, 7.0e5),
    (5.0e5, 7.0e5),
];
/// Motion reference ranges: pos, vel, acc, jerk, counter p, counter rate,
/// then the valve-command correction of the ARC controllers \[V\].
pub const MREF_CORRECTION: &[(f64, f64)] = &[
    (0.05, 0.45),
    (-0.3, 0.3),
    (-5.0, 5.0),
    (-100.0, 100.0),
    (2.0e5, 4.0e5),
    (-1.0e4, 1.0e4),
    (-3.0, 3.0),
];
/// Motion reference ranges without the correction.
pub const MREF: &[(f64, f64)] = MREF_CORRECTION.split_at(6).0;

/// Special values every float input is tried with.
pub const SPECIALS: [f64; 14] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.0,
    -0.0,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    2.2e-308,
    f64::MAX,
    f64::MIN,
    1e300,
    -1e300,
    1.0,
];

/// Any `f64`: proptest's full domain (normal, subnormal, zero, infinite, NaN)
/// mixed with the special values above.
pub fn any_f64() -> BoxedStrategy<f64> {
    prop_oneof![
        3 => any::<f64>(),
        1 => prop::sample::select(SPECIALS.to_vec()),
    ]
    .boxed()
}

/// Mostly inside `[lo, hi)`, sometimes anything.
pub fn wild(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![
        6 => lo..hi,
        2 => any::<f64>(),
        1 => prop::sample::select(SPECIALS.to_vec()),
    ]
    .boxed()
}

/// A loop period: mostly the nominal 1 ms, otherwise anything including
/// zero, negative, NaN, infinite and subnormal.
pub fn period() -> BoxedStrategy<f64> {
    prop_oneof![
        6 => Just(1e-3),
        2 => 1e-5..1e-2f64,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![0.0, -0.0, -1e-3, f64::NAN, f64::INFINITY, -f64::INFINITY, 5e-324, 1e300]),
    ]
    .boxed()
}

/// A vector of `k` plausible values in the given ranges, where with
/// probability about 1/4 one entry is replaced by an arbitrary float.
pub fn corrupted(ranges: &'static [(f64, f64)]) -> BoxedStrategy<Vec<f64>> {
    let plain: Vec<BoxedStrategy<f64>> = ranges.iter().map(|&(a, b)| (a..b).boxed()).collect();
    (
        plain,
        prop::option::weighted(0.25, (0..ranges.len(), any_f64())),
    )
        .prop_map(|(mut v, bad)| {
            if let Some((i, x)) = bad {
                v[i] = x;
            }
            v
        })
        .boxed()
}

/// Proptest config of reliability file `name`: `cases` cases, failures
/// persisted to `tests/proptest-regressions/<name>.txt` (committed).
pub fn config(name: &str, cases: u32) -> Config {
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(Box::leak(
            format!("tests/proptest-regressions/{name}.txt").into_boxed_str(),
        )))),
        ..Config::default()
    }
}

/// `lo <= x <= hi` and finite.
pub fn inside(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && x >= lo && x <= hi
}

/// The position PID of the reliability and soak tests: valve command
/// 0..10 V around the 5 V neutral, a 0.5 m stroke with 1 cm margins.
pub fn pid_position_config<T: Real>() -> PidPositionConfig<T> {
    PidPositionConfig::mpye_dgpil_25_500(T::of(40.0), T::of(10.0), T::of(2.0), T::of(50.0))
}

/// A two-parameter RLS of the reliability tests: forgetting 0.98, `theta`
/// in [-5, 5] x [0.1, 10] from (0, 1).
pub fn rls_config() -> RlsConfig<f64, 2> {
    RlsConfig {
        lambda: 0.98,
        alpha: 0.5,
        nu: 1.0,
        p0: SVector::from([100.0, 100.0]),
        p_max: 1.0e3,
        q: 1.0e-6,
        theta_min: SVector::from([-5.0, 0.1]),
        theta_max: SVector::from([5.0, 10.0]),
        theta0: SVector::from([0.0, 1.0]),
    }
}
