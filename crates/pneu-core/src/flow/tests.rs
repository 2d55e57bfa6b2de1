extern crate std;
use super::*;
use pneu_testkit::approx::{rel, worst_rel};
use pneu_testkit::reference::{choked_subsonic_laminar, iso6358_flow_function};
use pneu_testkit::{refusals, widen};
use proptest::prelude::*;
use std::vec::Vec;

const P_S: f64 = 6.0e5;

fn iso(c_lsb: f64, b: f64, m: f64, l: f64) -> Iso6358<f64> {
    Iso6358::new(
        Iso6358Config::with_conductance_l_per_s_bar(c_lsb, b)
            .with_exponent(m)
            .with_laminar_ratio(l),
    )
    .unwrap()
}

/// The textbook ISO 6358 law written directly from SOFT eq. 1a-1b
/// plus the documented laminar line (independent of the implementation's
/// `y (2 - y)` rewriting).
fn iso_ref(c: f64, b: f64, m: f64, l: f64, p_up: f64, p_down: f64, t: f64) -> f64 {
    RHO_REF * c * (T_REF / t).sqrt() * p_up * iso6358_flow_function(p_down / p_up, b, m, l)
}

fn configs() -> Vec<(f64, f64, f64)> {
    // (b, m, laminar_ratio)
    std::vec![
        (0.3, 0.5, 1.0),
        (0.3, 0.5, 0.99),
        (0.45, 0.5, 0.995),
        (0.2, 0.35, 0.98),
        (0.528, 0.7, 0.999),
    ]
}

/// Asserts that `f` is continuous at `x`: its values a relative 1e-13
/// below and above `x` agree to 1e-9. Returns the value below.
fn assert_continuous_at(f: impl Fn(f64) -> f64, x: f64) -> f64 {
    let eps = 1e-13;
    let (lo, hi) = (f(x * (1.0 - eps)), f(x * (1.0 + eps)));
    assert!(rel(lo, hi) < 1e-9, "{x}: {lo} {hi}");
    lo
}

/// Asserts `ordered(previous, next)` for the values of `f` along `points`,
/// the first against `start`. Returns the last value.
fn assert_ordered(
    points: impl Iterator<Item = f64>,
    f: impl Fn(f64) -> f64,
    start: f64,
    ordered: fn(f64, f64) -> bool,
) -> f64 {
    points.fold(start, |last, x| {
        let y = f(x);
        assert!(ordered(last, y), "{x}: {y} after {last}");
        y
    })
}

fn rising(a: f64, b: f64) -> bool {
    a <= b
}

fn falling(a: f64, b: f64) -> bool {
    a >= b
}

/// `n + 1` evenly spaced points `start + span * i / n`.
fn spaced(start: f64, span: f64, n: u32) -> impl Iterator<Item = f64> {
    (0..=n).map(move |i| start + span * i as f64 / n as f64)
}

/// Asserts that the law `bidir(p1, p2)` is antisymmetric in its two
/// pressures and zero when they are equal, at each pair.
fn assert_antisymmetric(bidir: impl Fn(f64, f64) -> f64, pairs: &[(f64, f64)]) {
    for &(p1, p2) in pairs {
        assert_eq!(bidir(p1, p2), -bidir(p2, p1));
        assert_eq!(bidir(p1, p1), 0.0);
    }
}

#[test]
fn iso_reference_values() {
    let c = 2.5;
    for (b, m, l) in configs() {
        let v = iso(c, b, m, l);
        for &(p_up, p_down, t) in &[
            (6.0e5, 1.013e5, 293.15), // choked
            (6.0e5, 3.0e5, 300.0),    // subsonic
            (4.0e5, 3.9e5, 280.0),    // near ratio 1, still subsonic
            (2.0e5, 1.999e5, 293.15), // laminar for every l < 0.9995
            (7.0e5, 6.0e5, 350.0),    // catalogue nominal point
        ] {
            let q = v.mass_flow(p_up, p_down, t);
            let q_ref = iso_ref(c * L_PER_S_BAR, b, m, l, p_up, p_down, t);
            assert!(
                rel(q, q_ref) < 1e-12,
                "{b} {m} {l} {p_up} {p_down}: {q} {q_ref}"
            );
        }
    }
    // A value worked by hand: C = 1e-8, b = 0.3, m = 0.5, 6 bar -> 3 bar:
    // r = 0.5, ((0.5-0.3)/0.7)^2 = 0.081632..., f = sqrt(0.918367...).
    let v = iso(1.0, 0.3, 0.5, 1.0);
    let q = v.mass_flow(6.0e5, 3.0e5, 293.15);
    let hand = 1.185 * 1.0e-8 * 6.0e5 * (1.0f64 - 0.04 / 0.49).sqrt();
    assert!(rel(q, hand) < 1e-12);
}

#[test]
fn iso_continuity_at_b_and_laminar_threshold() {
    for (b, m, l) in configs() {
        let v = iso(2.0, b, m, l);
        assert_eq!(assert_continuous_at(|r| v.flow_function(r), b), 1.0);
        if l < 1.0 {
            assert_continuous_at(|r| v.flow_function(r), l);
            // In pressures, across the threshold at fixed p_up.
            assert_continuous_at(|pd| v.mass_flow(P_S, pd, 293.15), P_S * l);
        }
    }
}

#[test]
fn iso_laminar_branch_has_finite_slope_and_is_linear_in_dp() {
    let v = iso(2.0, 0.3, 0.5, 0.99);
    let s = v.laminar_slope();
    let f_l = (1.0f64 - ((0.99 - 0.3) / 0.7f64).powi(2)).sqrt();
    assert!(rel(s, f_l / 0.01) < 1e-12);
    // Difference quotient at ratio 1 equals the slope (finite).
    for &d in &[1e-3, 1e-6, 1e-9] {
        let q = v.flow_function(1.0 - d) / d;
        assert!(rel(q, s) < 1e-6, "{d}: {q} {s}");
    }
    // Linear in p_up - p_down at fixed temperature: q / dp is constant.
    let k = v.mass_flow(5.0e5, 4.99e5, 293.15) / 1.0e3;
    let k2 = v.mass_flow(5.0e5, 4.999e5, 293.15) / 1.0e2;
    assert!(rel(k, k2) < 1e-9);
    // Without the laminar region the slope near 1 blows up like d^-1/2.
    let pure = iso(2.0, 0.3, 0.5, 1.0);
    assert_eq!(pure.laminar_slope(), 0.0);
    assert!(pure.flow_function(1.0 - 1e-8) / 1e-8 > 1e3);
}

#[test]
fn iso_monotone_in_upstream_pressure_and_ratio() {
    for (b, m, l) in configs() {
        let v = iso(2.0, b, m, l);
        let p_ups = (0..4000).map(|i| 1.0e5 + 250.0 * i as f64);
        let last = assert_ordered(p_ups, |p| v.mass_flow(p, 1.5e5, 293.15), -1.0, rising);
        assert!(last > 0.0);
        let ratio = |r| {
            let f = v.flow_function(r);
            assert!((0.0..=1.0).contains(&f));
            f
        };
        assert_ordered(spaced(-0.1, 1.2, 10_000), ratio, 2.0, falling);
    }
}

#[test]
fn iso_zero_flow_at_equal_pressures_and_antisymmetry() {
    for (b, m, l) in configs() {
        let v = iso(2.0, b, m, l);
        for &p in &[0.0, 1.0, 1.013e5, 6.0e5, 1.0e7] {
            assert_eq!(v.mass_flow_bidir(p, p, 293.15), 0.0);
            assert_eq!(v.mass_flow(p, p, 293.15), 0.0);
        }
        for &(p1, p2) in &[
            (6.0e5, 1.0e5),
            (3.0e5, 2.9e5),
            (2.0e5, 1.9999e5),
            (1.0, 0.5),
        ] {
            let q12 = v.mass_flow_bidir(p1, p2, 300.0);
            let q21 = v.mass_flow_bidir(p2, p1, 300.0);
            assert!(q12 > 0.0);
            assert_eq!(q12, -q21);
            assert_eq!(v.mass_flow(p2, p1, 300.0), 0.0);
            assert_eq!(v.mass_flow(p1, p2, 300.0), q12);
        }
    }
}

#[test]
fn iso_choked_flow_is_independent_of_downstream_pressure() {
    for (b, m, l) in configs() {
        let v = iso(2.0, b, m, l);
        let q0 = v.mass_flow(P_S, 0.0, 293.15);
        let expect = RHO_REF * 2.0 * L_PER_S_BAR * P_S;
        assert!(rel(q0, expect) < 1e-12);
        for i in 0..=100 {
            let pd = P_S * b * i as f64 / 100.0;
            assert_eq!(v.mass_flow(P_S, pd, 293.15), q0);
        }
        assert!(v.mass_flow(P_S, P_S * b * 1.01, 293.15) < q0);
    }
}

#[test]
fn iso_temperature_correction() {
    let v = iso(2.0, 0.3, 0.5, 1.0);
    let q0 = v.mass_flow(P_S, 1.0e5, T_REF);
    let q1 = v.mass_flow(P_S, 1.0e5, 4.0 * T_REF);
    assert!(rel(q1, 0.5 * q0) < 1e-12);
    assert!(rel(v.temperature_factor(T_REF), RHO_REF) < 1e-15);
}

#[test]
fn iso_out_of_range_and_nan() {
    let v = iso(2.0, 0.3, 0.5, 0.99);
    let n = f64::NAN;
    assert!(v.mass_flow(n, 1e5, 293.0).is_nan());
    assert!(v.mass_flow(6e5, n, 293.0).is_nan());
    assert!(v.mass_flow(6e5, 1e5, n).is_nan());
    assert!(v.mass_flow_bidir(n, 1e5, 293.0).is_nan());
    assert!(v.mass_flow_bidir(1e5, n, 293.0).is_nan());
    assert!(v.mass_flow_with_conductance(n, 6e5, 1e5, 293.0).is_nan());
    assert!(v.flow_per_conductance(6e5, 1e5, n).is_nan());
    assert!(v.flow_function(n).is_nan());
    // p_up <= 0: no flow in either direction.
    assert_eq!(v.mass_flow(0.0, -1e5, 293.0), 0.0);
    assert_eq!(v.mass_flow_bidir(-2e5, -1e5, 293.0), 0.0);
    // negative downstream pressure = vacuum = choked.
    assert_eq!(v.mass_flow(6e5, -3e5, 293.0), v.mass_flow(6e5, 0.0, 293.0));
    // temperature floor.
    let q_min = v.mass_flow(6e5, 1e5, T_MIN);
    assert_eq!(v.mass_flow(6e5, 1e5, 0.0), q_min);
    assert_eq!(v.mass_flow(6e5, 1e5, -50.0), q_min);
    assert!(q_min.is_finite());
    assert_eq!(v.mass_flow(6e5, 1e5, f64::INFINITY), 0.0);
    // negative conductance = closed.
    assert_eq!(v.mass_flow_with_conductance(-1e-8, 6e5, 1e5, 293.0), 0.0);
    // flow function saturates outside [0, 1].
    assert_eq!(v.flow_function(-3.0), 1.0);
    assert_eq!(v.flow_function(1.5), 0.0);
    assert_eq!(v.flow_function(f64::INFINITY), 0.0);
    assert_eq!(v.flow_function(f64::NEG_INFINITY), 1.0);
}

#[test]
fn iso_flow_per_conductance_scales_linearly() {
    let v = iso(2.0, 0.3, 0.5, 0.99);
    for &(p1, p2) in &[(6e5, 1e5), (3e5, 5e5), (2e5, 1.999e5)] {
        let g = v.flow_per_conductance(p1, p2, 310.0);
        assert!(rel(v.mass_flow_bidir(p1, p2, 310.0), 2.0 * L_PER_S_BAR * g) < 1e-15);
        let c = 0.7 * L_PER_S_BAR;
        assert!(rel(v.mass_flow_with_conductance(c, p1, p2, 310.0), c * g) < 1e-15);
    }
}

#[test]
fn iso_f32_agrees_with_f64() {
    for (b, m, l) in configs() {
        let v32 = Iso6358::<f32>::new(
            Iso6358Config::with_conductance_l_per_s_bar(2.0f32, b as f32)
                .with_exponent(m as f32)
                .with_laminar_ratio(l as f32),
        )
        .unwrap();
        // Compare with the f64 law at the f32 inputs and f32 parameters.
        let v64b = Iso6358::<f64>::new(Iso6358Config {
            conductance: v32.config().conductance as f64,
            b: b as f32 as f64,
            m: m as f32 as f64,
            laminar_ratio: l as f32 as f64,
            t_ref: T_REF as f32 as f64,
            rho_ref: RHO_REF as f32 as f64,
        })
        .unwrap();
        let mut worst = 0.0f64;
        for i in 0..=60 {
            for j in 0..=200 {
                let p_up = 1.0e5 + 1.0e4 * i as f64;
                let r = j as f64 / 200.0 * 0.99999;
                let (pu, pd, t) = (p_up as f32, (p_up * r) as f32, 250.0f32 + i as f32);
                let q32 = v32.mass_flow(pu, pd, t) as f64;
                let q64 = v64b.mass_flow(pu as f64, pd as f64, t as f64);
                worst = worst.max(rel(q32, q64));
                let g32 = v32.mass_flow_bidir(pd, pu, t) as f64;
                let g64 = v64b.mass_flow_bidir(pd as f64, pu as f64, t as f64);
                worst = worst.max(rel(g32, g64));
            }
        }
        assert!(worst < 1e-5, "{b} {m} {l}: {worst}");
    }
}

#[test]
fn iso_config_validation_names_fields() {
    let ok = Iso6358Config::with_conductance(1e-8f64, 0.3).with_laminar_ratio(0.99);
    assert!(Iso6358::new(ok).is_ok());
    let e = |c: Iso6358Config<f64>| Iso6358::new(c).unwrap_err();
    let nf = |f| ConfigError::new(f, ErrorKind::NotFinite);
    refusals! { ok, |c| (|c, want| assert_eq!(e(c), want));
        c.conductance = 0.0 => ConfigError::new("conductance", ErrorKind::NotPositive);
        c.conductance = f64::NAN => nf("conductance");
        c.b = f64::INFINITY => nf("b");
        c.m = 0.0 => ConfigError::new("m", ErrorKind::NotPositive);
        c.laminar_ratio = f64::NAN => nf("laminar_ratio");
        c.t_ref = -1.0 => ConfigError::new("t_ref", ErrorKind::NotPositive);
        c.rho_ref = 0.0 => ConfigError::new("rho_ref", ErrorKind::NotPositive);
    }
    for b in [0.0, 1.0, -0.1, 1.2] {
        assert_eq!(
            e(Iso6358Config { b, ..ok }),
            ConfigError::new("b", ErrorKind::OutOfRange)
        );
    }
    for l in [0.3, 0.2, 1.0001] {
        assert_eq!(
            e(Iso6358Config {
                laminar_ratio: l,
                ..ok
            }),
            ConfigError::new("laminar_ratio", ErrorKind::OutOfRange)
        );
    }
    assert!(Iso6358::new(Iso6358Config {
        laminar_ratio: 1.0,
        ..ok
    })
    .is_ok());
}

// --- orifice -----------------------------------------------------------

fn orifice(b: f64, lambda: f64) -> Orifice<f64> {
    Orifice::new(OrificeConfig::air(2.0e-6, 0.7, b).with_lambda(lambda)).unwrap()
}

/// SYNC eq. 5-6 written out, with C_t from the continuity condition.
fn orifice_ref(b: f64, lambda: f64, p_up: f64, p_down: f64, t: f64) -> f64 {
    let (g, r_gas) = (1.4f64, 287.0f64);
    let c_sonic = (g / r_gas * (2.0 / (g + 1.0)).powf((g + 1.0) / (g - 1.0))).sqrt();
    let c2 = (2.0 * g / (r_gas * (g - 1.0))).sqrt();
    let c_t = c_sonic / c2;
    let sub = |r: f64| c_t * c2 * (1.0 - ((r - b) / (1.0 - b)).powi(2)).sqrt();
    let c_m = choked_subsonic_laminar(p_down / p_up, b, lambda, c_sonic, sub);
    2.0e-6 * 0.7 * c_m * p_up / t.sqrt()
}

#[test]
fn orifice_reference_values_and_c_t() {
    for &(b, lambda) in &[(0.3, 1.0), (0.3, 0.95), (0.45, 0.99)] {
        let o = orifice(b, lambda);
        // C_t for air is sqrt(0.2 (2/2.4)^6) = 0.258804...
        assert!(rel(o.c_t(), (0.2f64 * (2.0f64 / 2.4).powi(6)).sqrt()) < 1e-14);
        assert!(rel(o.sonic_parameter(), 0.0404184) < 1e-6);
        for &(pu, pd, t) in &[
            (6e5, 1e5, 293.15),
            (6e5, 3.5e5, 300.0),
            (5e5, 4.9e5, 293.15),
            (5e5, 4.99e5, 280.0),
        ] {
            let q = o.mass_flow(pu, pd, t);
            let q_ref = orifice_ref(b, lambda, pu, pd, t);
            assert!(rel(q, q_ref) < 1e-12, "{b} {lambda} {pu} {pd}: {q} {q_ref}");
        }
    }
}

#[test]
fn orifice_continuity_monotonicity_symmetry_choking() {
    for &(b, lambda) in &[(0.3, 1.0), (0.3, 0.95), (0.45, 0.99)] {
        let o = orifice(b, lambda);
        assert_continuous_at(|r| o.flow_parameter(r), b);
        if lambda < 1.0 {
            assert_continuous_at(|r| o.flow_parameter(r), lambda);
        }
        let c = |r| o.flow_parameter(r);
        assert_eq!(
            assert_ordered(spaced(0.0, 1.0, 5000), c, f64::INFINITY, falling),
            0.0
        );
        let p_ups = (0..2000).map(|i| 1.0e5 + 300.0 * i as f64);
        assert_ordered(p_ups, |p| o.mass_flow(p, 1.2e5, 293.15), -1.0, rising);
        let q0 = o.mass_flow(6e5, 0.0, 293.15);
        for i in 0..=50 {
            assert_eq!(o.mass_flow(6e5, 6e5 * b * i as f64 / 50.0, 293.15), q0);
        }
        let bidir = |p1, p2| o.mass_flow_bidir(p1, p2, 293.0);
        assert_antisymmetric(bidir, &[(6e5, 1e5), (2e5, 1.99e5)]);
    }
}

#[test]
fn orifice_equals_iso6358_with_equivalent_conductance() {
    for &(b, lambda) in &[(0.3, 1.0), (0.4, 0.97)] {
        let o = orifice(b, lambda);
        let c = o.equivalent_conductance(RHO_REF, T_REF);
        let v =
            Iso6358::new(Iso6358Config::with_conductance(c, b).with_laminar_ratio(lambda)).unwrap();
        for i in 0..=100 {
            let pd = 6e5 * i as f64 / 100.0;
            let (qo, qi) = (o.mass_flow(6e5, pd, 320.0), v.mass_flow(6e5, pd, 320.0));
            assert!(
                rel(qo, qi) < 1e-12 || (qo == 0.0 && qi == 0.0),
                "{pd}: {qo} {qi}"
            );
        }
    }
}

#[test]
fn orifice_area_variant_nan_and_validation() {
    let o = orifice(0.3, 0.95);
    let q = o.mass_flow_bidir(6e5, 2e5, 293.0);
    assert!(rel(o.mass_flow_with_area(1.0e-6, 6e5, 2e5, 293.0), 0.5 * q) < 1e-15);
    assert_eq!(o.mass_flow_with_area(-1.0, 6e5, 2e5, 293.0), 0.0);
    assert!(o.mass_flow_with_area(f64::NAN, 6e5, 2e5, 293.0).is_nan());
    assert!(o.mass_flow(f64::NAN, 1e5, 293.0).is_nan());
    assert!(o.mass_flow_bidir(6e5, 1e5, f64::NAN).is_nan());
    assert!(o.flow_parameter(f64::NAN).is_nan());
    assert_eq!(o.mass_flow(-1.0, -2.0, 293.0), 0.0);
    assert_eq!(o.mass_flow(6e5, 1e5, -4.0), o.mass_flow(6e5, 1e5, T_MIN));
    let ok = OrificeConfig::air(1e-6f64, 0.8, 0.3).with_lambda(0.9);
    let e = |c: OrificeConfig<f64>| Orifice::new(c).unwrap_err();
    refusals! { ok, |c| (|c, want| assert_eq!(e(c), want));
        c.lambda = 0.3 => ConfigError::new("lambda", ErrorKind::OutOfRange);
        c.gamma = 1.0 => ConfigError::new("gamma", ErrorKind::OutOfRange);
    }
    refusals! { ok, |c| (|c, field| assert_eq!(e(c).field, field));
        c.a_e = -1.0 => "a_e";
        c.c_q = 0.0 => "c_q";
        c.b = 1.0 => "b";
        c.r_gas = f64::NAN => "r_gas";
    }
}

/// f32 pressures `(p_up, p_down)`: p_up from 1 to 6 bar in 0.1 bar steps,
/// p_down from 0 to just below p_up in 200 steps.
fn f32_pressure_grid() -> impl Iterator<Item = (f32, f32)> {
    (0..=50).flat_map(|i| {
        let pu = (1.0e5 + 1.0e4 * i as f64) as f32;
        (0..=200).map(move |j| (pu, (pu as f64 * j as f64 / 200.0 * 0.99999) as f32))
    })
}

#[test]
fn orifice_f32_agrees_with_f64() {
    let o32 = Orifice::<f32>::new(OrificeConfig::air(2.0e-6, 0.7, 0.3).with_lambda(0.99)).unwrap();
    let c = o32.config();
    let o64 =
        Orifice::new(widen!(c => OrificeConfig { a_e, c_q, b, lambda, gamma, r_gas })).unwrap();
    let worst = worst_rel(f32_pressure_grid().map(|(pu, pd)| {
        let q64 = o64.mass_flow(pu as f64, pd as f64, 293.15f32 as f64);
        (o32.mass_flow(pu, pd, 293.15) as f64, q64)
    }));
    assert!(worst < 1e-5, "{worst}");
}

// --- isentropic (VERT) --------------------------------------------

fn vert_paper() -> Isentropic<f64> {
    Isentropic::new(IsentropicConfig::vert_paper(2.0e-3)).unwrap()
}

#[test]
fn isentropic_equals_one_at_c_r_erratum() {
    let s = vert_paper();
    let k = 1.4f64;
    let cr = 0.528f64;
    // The corrected exponent 2/k gives ~1 at C_r with the printed constants;
    // the printed 1/k gives 2.11.
    let fixed = 3.864 * (cr.powf(2.0 / k) - cr.powf((k + 1.0) / k)).sqrt();
    let typo = 3.864 * (cr.powf(1.0 / k) - cr.powf((k + 1.0) / k)).sqrt();
    assert!((fixed - 1.0).abs() < 2e-5, "{fixed}");
    assert!((typo - 2.113).abs() < 1e-3, "{typo}");
    assert!((s.subsonic_raw(1.0 - cr) - fixed).abs() < 1e-12);
    assert_eq!(s.flow_function(cr), 1.0);
    // Exact constants: the branch is 1 at the critical ratio to 1e-12.
    let e = Isentropic::new(IsentropicConfig::vert_paper(2.0e-3).with_exact_constants()).unwrap();
    let c = e.config();
    assert!(rel(c.c_r, 0.528282) < 1e-6 && rel(c.c_k, 3.863925) < 1e-6);
    assert!((e.subsonic_raw(1.0 - c.c_r) - 1.0).abs() < 1e-12);
}

#[test]
fn isentropic_reference_values() {
    let s = vert_paper();
    let k = 1.4f64;
    let c0 = (k / 287.0 * (2.0f64 / 2.4).powf(2.4 / 0.4)).sqrt();
    let f = |r: f64| {
        if r <= 0.528 {
            1.0
        } else if r < 1.0 {
            (3.864 * (r.powf(2.0 / k) - r.powf((k + 1.0) / k)).sqrt()).min(1.0)
        } else {
            0.0
        }
    };
    for &(x, pu, pd, t) in &[
        (1e-4, 6e5, 1e5, 293.0),
        (5e-4, 6e5, 4e5, 293.0),
        (2e-4, 5e5, 4.95e5, 300.0),
        (1e-3, 2e5, 1.05e5, 293.0),
    ] {
        let q = s.mass_flow(x, pu, pd, t);
        let q_ref = 0.8 * c0 * 2.0e-3 * x * pu * f(pd / pu) / t.sqrt();
        assert!(rel(q, q_ref) < 1e-12, "{x} {pu} {pd}: {q} {q_ref}");
    }
}

#[test]
fn isentropic_continuity_monotone_symmetry_choking() {
    for s in [
        vert_paper(),
        Isentropic::new(IsentropicConfig::vert_paper(2.0e-3).with_exact_constants()).unwrap(),
    ] {
        let cr = s.config().c_r;
        assert_continuous_at(|r| s.flow_function(r), cr);
        let ratio = |r| {
            let f = s.flow_function(r);
            assert!((0.0..=1.0).contains(&f));
            f
        };
        assert_ordered(spaced(0.0, 1.0, 20_000), ratio, f64::INFINITY, falling);
        let p_ups = (0..2000).map(|i| 1.0e5 + 300.0 * i as f64);
        assert_ordered(p_ups, |p| s.mass_flow(1e-4, p, 1.2e5, 293.0), -1.0, rising);
        let q0 = s.mass_flow(1e-4, 5e5, 0.0, 293.0);
        for i in 0..=50 {
            assert_eq!(
                s.mass_flow(1e-4, 5e5, 5e5 * cr * i as f64 / 50.0, 293.0),
                q0
            );
        }
        let bidir = |p1, p2| s.mass_flow_bidir(1e-4, p1, p2, 293.0);
        assert_antisymmetric(bidir, &[(6e5, 1e5), (2e5, 1.99e5)]);
    }
}

#[test]
fn isentropic_nan_out_of_range_validation() {
    let s = vert_paper();
    assert!(s.mass_flow(f64::NAN, 6e5, 1e5, 293.0).is_nan());
    assert!(s.mass_flow(1e-4, f64::NAN, 1e5, 293.0).is_nan());
    assert!(s.mass_flow_bidir(1e-4, 6e5, 1e5, f64::NAN).is_nan());
    assert!(s.flow_function(f64::NAN).is_nan());
    assert_eq!(s.mass_flow(-1e-4, 6e5, 1e5, 293.0), 0.0);
    assert_eq!(s.mass_flow(1e-4, -6e5, -7e5, 293.0), 0.0);
    assert_eq!(
        s.mass_flow(1e-4, 6e5, -1.0, 293.0),
        s.mass_flow(1e-4, 6e5, 0.0, 293.0)
    );
    let ok = IsentropicConfig::vert_paper(1e-3f64);
    let e = |c: IsentropicConfig<f64>| Isentropic::new(c).unwrap_err().field;
    assert_eq!(e(IsentropicConfig { c_d: 0.0, ..ok }), "c_d");
    assert_eq!(e(IsentropicConfig { c_0: -1.0, ..ok }), "c_0");
    assert_eq!(e(IsentropicConfig { w: f64::NAN, ..ok }), "w");
    assert_eq!(e(IsentropicConfig { k: 0.9, ..ok }), "k");
    assert_eq!(e(IsentropicConfig { c_r: 1.0, ..ok }), "c_r");
    assert_eq!(e(IsentropicConfig { c_k: 0.0, ..ok }), "c_k");
}

#[test]
fn isentropic_f32_agrees_with_f64() {
    let s32 = Isentropic::<f32>::new(IsentropicConfig::vert_paper(2.0e-3)).unwrap();
    let c = s32.config();
    let s64 = Isentropic::new(widen!(c => IsentropicConfig { c_d, c_0, w, k, c_r, c_k })).unwrap();
    let worst = worst_rel(f32_pressure_grid().map(|(pu, pd)| {
        let q64 = s64.mass_flow(1e-4f32 as f64, pu as f64, pd as f64, 293.15f32 as f64);
        (s32.mass_flow(1e-4, pu, pd, 293.15) as f64, q64)
    }));
    assert!(worst < 1e-5, "{worst}");
}

// --- property tests ----------------------------------------------------

fn p_range() -> impl Strategy<Value = f64> {
    prop_oneof![-1.0e6..1.0e7f64, 0.0..2.0e6f64, Just(0.0), Just(1.0e5)]
}

proptest! {
    #[test]
    fn prop_iso_finite_bounded_antisymmetric(
        p1 in p_range(), p2 in p_range(), t in -100.0..2000.0f64,
        b in 0.05..0.95f64, m in 0.1..2.0f64, lf in 0.0..1.0f64, c in -1e-7..1e-7f64,
    ) {
        let l = if lf < 0.2 { 1.0 } else { b + (1.0 - b) * (0.05 + 0.9 * lf) };
        let v = Iso6358::new(Iso6358Config::with_conductance(1e-8, b)
            .with_exponent(m).with_laminar_ratio(l)).unwrap();
        let q = v.mass_flow_bidir(p1, p2, t);
        prop_assert!(q.is_finite());
        prop_assert_eq!(q, -v.mass_flow_bidir(p2, p1, t));
        prop_assert!(v.mass_flow(p1, p2, t) >= 0.0);
        prop_assert!(v.mass_flow_with_conductance(c, p1, p2, t).is_finite());
        let f = v.flow_function(p2 / p1);
        prop_assert!(f.is_nan() == (p1 == 0.0 && p2 == 0.0));
        if !f.is_nan() { prop_assert!((0.0..=1.0).contains(&f)); }
        // f32 path: finite too.
        let v32 = Iso6358::new(Iso6358Config::with_conductance(1e-8f32, b as f32)
            .with_exponent(m as f32).with_laminar_ratio(l as f32));
        if let Ok(v32) = v32 {
            prop_assert!(v32.mass_flow_bidir(p1 as f32, p2 as f32, t as f32).is_finite());
        }
    }

    #[test]
    fn prop_orifice_and_isentropic_finite(
        p1 in p_range(), p2 in p_range(), t in -100.0..2000.0f64,
        x in -1e-3..1e-3f64, a in -1e-5..1e-5f64,
    ) {
        let o = Orifice::new(OrificeConfig::air(1e-6, 0.8, 0.35).with_lambda(0.98)).unwrap();
        prop_assert!(o.mass_flow_bidir(p1, p2, t).is_finite());
        prop_assert!(o.mass_flow_with_area(a, p1, p2, t).is_finite());
        prop_assert!(o.mass_flow(p1, p2, t) >= 0.0);
        let s = vert_paper();
        let q = s.mass_flow_bidir(x, p1, p2, t);
        prop_assert!(q.is_finite());
        prop_assert_eq!(q, -s.mass_flow_bidir(x, p2, p1, t));
        let s32 = Isentropic::new(IsentropicConfig::vert_paper(2e-3f32)).unwrap();
        prop_assert!(s32.mass_flow_bidir(x as f32, p1 as f32, p2 as f32, t as f32).is_finite());
        let o32 = Orifice::new(OrificeConfig::air(1e-6f32, 0.8, 0.35)).unwrap();
        prop_assert!(o32.mass_flow_bidir(p1 as f32, p2 as f32, t as f32).is_finite());
    }
}
