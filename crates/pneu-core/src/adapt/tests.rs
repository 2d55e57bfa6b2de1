extern crate std;
use super::*;
use nalgebra::{Matrix3, Vector2, Vector3};
use proptest::prelude::*;
use std::vec::Vec;

type V3 = Vector3<f64>;

fn cfg3(gamma: Matrix3<f64>) -> ProjectionConfig<f64, 3> {
    ProjectionConfig {
        gamma,
        min: V3::new(-1.0, 0.0, 2.0),
        max: V3::new(1.0, 0.5, 5.0),
        initial: V3::new(0.0, 0.25, 3.0),
    }
}

fn spd(l: &[f64; 3], diag: &[f64; 3], scale: f64) -> Matrix3<f64> {
    let lm = Matrix3::new(diag[0], 0.0, 0.0, l[0], diag[1], 0.0, l[1], l[2], diag[2]);
    (lm * lm.transpose()) * scale
}

/// The SOFT eq. 15b left-hand side.
fn lhs_15b(theta_hat: &V3, theta: &V3, gamma: &Matrix3<f64>, tau: &V3, v: &V3) -> f64 {
    let gi = gamma.try_inverse().unwrap();
    (theta_hat - theta).dot(&(gi * v - tau))
}

/// Independent reference for `proj_gamma`: enumerate every active set of
/// the constrained components, keep the primal-feasible candidates and
/// return the one nearest to `xi` in the `Gamma^-1` metric.
fn brute_cone(theta_hat: &V3, xi: &V3, gamma: &Matrix3<f64>, min: &V3, max: &V3) -> V3 {
    let gi = gamma.try_inverse().unwrap();
    let on: Vec<usize> = (0..3)
        .filter(|&j| theta_hat[j] >= max[j] || theta_hat[j] <= min[j])
        .collect();
    let mut best: Option<(f64, V3)> = None;
    for bits in 0u32..(1 << on.len()) {
        let a: Vec<usize> = on
            .iter()
            .enumerate()
            .filter(|(b, _)| bits >> b & 1 == 1)
            .map(|(_, &j)| j)
            .collect();
        let fixed_ok = on
            .iter()
            .all(|&j| !(theta_hat[j] >= max[j] && theta_hat[j] <= min[j]) || a.contains(&j));
        if !fixed_ok {
            continue;
        }
        let mut v = *xi;
        if !a.is_empty() {
            // Masked system: Gamma on A x A, identity elsewhere (nalgebra LU).
            let m = Matrix3::from_fn(|r, c| {
                if a.contains(&r) && a.contains(&c) {
                    gamma[(r, c)]
                } else if r == c {
                    1.0
                } else {
                    0.0
                }
            });
            let xa = V3::from_fn(|r, _| if a.contains(&r) { xi[r] } else { 0.0 });
            let mu = m.lu().solve(&xa).unwrap();
            v -= gamma * mu;
            for &j in &a {
                v[j] = 0.0;
            }
        }
        let tol = 1e-9 * xi.amax().max(1e-300);
        let feasible = on.iter().all(|&j| {
            (theta_hat[j] < max[j] || v[j] <= tol) && (theta_hat[j] > min[j] || v[j] >= -tol)
        });
        if feasible {
            let d = v - xi;
            let obj = d.dot(&(gi * d));
            if best.is_none_or(|(o, _)| obj < o) {
                best = Some((obj, v));
            }
        }
    }
    best.unwrap().1
}

#[test]
fn validation_names_the_field() {
    let good = cfg3(Matrix3::from_diagonal(&V3::new(1.0, 2.0, 3.0)));
    assert!(Projection::new(good).is_ok());
    let e = |c: ProjectionConfig<f64, 3>| Projection::new(c).unwrap_err();

    let mut c = good;
    c.gamma[(0, 1)] = f64::NAN;
    assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotFinite));
    let mut c = good;
    c.gamma[(0, 1)] = 0.1; // asymmetric
    assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::OutOfRange));
    let mut c = good;
    c.gamma = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0); // symmetric, indefinite
    assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
    let mut c = good;
    c.gamma[(2, 2)] = 0.0;
    assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
    let mut c = good;
    c.gamma[(1, 1)] = -1.0;
    assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
    let mut c = good;
    c.min[1] = 0.6;
    assert_eq!(e(c), ConfigError::new("min", ErrorKind::BoundsReversed));
    let mut c = good;
    c.max[2] = f64::INFINITY;
    assert_eq!(e(c), ConfigError::new("max", ErrorKind::NotFinite));
    let mut c = good;
    c.min[0] = f64::NAN;
    assert_eq!(e(c), ConfigError::new("min", ErrorKind::NotFinite));
    let mut c = good;
    c.initial[0] = f64::NEG_INFINITY;
    assert_eq!(e(c), ConfigError::new("initial", ErrorKind::NotFinite));
    assert_eq!(good.validate(), Ok(()));

    // Equal bounds (a frozen component) and ulp-level asymmetry are fine.
    let mut c = good;
    c.min[1] = 0.5;
    c.gamma = Matrix3::new(2.0, 0.5, 0.0, 0.5 + 1e-16, 2.0, 0.0, 0.0, 0.0, 1.0);
    let p = Projection::new(c).unwrap();
    assert_eq!(p.config().gamma[(0, 1)], p.config().gamma[(1, 0)]);
}

#[test]
fn initial_estimate_is_clamped() {
    let mut c = cfg3(Matrix3::identity());
    c.initial = V3::new(7.0, -3.0, 4.0);
    let mut p = Projection::new(c).unwrap();
    assert_eq!(*p.estimate(), V3::new(1.0, 0.0, 4.0));
    p.update(&V3::new(-1.0, 1.0, 1.0), 0.1);
    p.reset();
    assert_eq!(*p.estimate(), V3::new(1.0, 0.0, 4.0));
}

#[test]
fn stops_at_the_bound_pushing_outward_and_leaves_pushing_inward() {
    for gamma in [
        Matrix3::from_diagonal(&V3::new(2.0, 1.0, 1.0)),
        spd(&[0.3, -0.2, 0.4], &[1.4, 1.0, 0.8], 1.0),
    ] {
        let mut p = Projection::new(cfg3(gamma)).unwrap();
        let tau = V3::new(1.0, 0.0, 0.0);
        let dt = 0.01;
        let mut reached = None;
        for k in 0..1000 {
            let s = p.update(&tau, dt);
            assert!(s.updated);
            assert!(s.estimate[0] <= 1.0);
            if s.estimate[0] == 1.0 && reached.is_none() {
                reached = Some(k);
            }
            if let Some(k0) = reached {
                if k > k0 {
                    // Sitting on the bound and pushed outward: the rate of
                    // the component is exactly zero and flagged.
                    assert_eq!(s.rate[0], 0.0);
                    assert!(s.active[0]);
                    assert_eq!(s.estimate[0], 1.0);
                }
            }
        }
        let k0 = reached.expect("the bound is reached");
        assert!(k0 < 100, "{k0}");
        for j in 0..3 {
            assert!(p.estimate()[j] >= p.config().min[j] && p.estimate()[j] <= p.config().max[j]);
        }
        // Reverse the push: the estimate leaves the bound on the next tick
        // with the plain law's rate (Gamma tau has a negative first
        // component for this tau and these Gammas).
        let before = *p.estimate();
        let tau = V3::new(-1.0, 0.0, 0.0);
        let s = p.update(&tau, dt);
        let xi = p.config().gamma * tau;
        assert!(s.estimate[0] < 1.0);
        assert!((s.estimate[0] - (before[0] + dt * xi[0])).abs() < 1e-15);
    }
}

#[test]
fn frozen_component_never_moves() {
    let mut c = cfg3(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0));
    c.min[1] = 0.3;
    c.max[1] = 0.3;
    let mut p = Projection::new(c).unwrap();
    for k in 0..100 {
        let t = k as f64;
        p.update(&V3::new(t.sin(), (0.7 * t).cos() * 5.0, -1.0), 0.05);
        assert_eq!(p.estimate()[1], 0.3);
    }
}

#[test]
fn invalid_input_leaves_the_estimate_unchanged() {
    let mut p = Projection::new(cfg3(Matrix3::from_diagonal(&V3::new(1e10, 1.0, 1.0)))).unwrap();
    p.update(&V3::new(0.1, 0.1, 0.1), 0.1);
    let before = *p.estimate();
    let ok = V3::new(1.0, -1.0, 0.5);
    let bad_taus = [
        V3::new(f64::NAN, 0.0, 0.0),
        V3::new(0.0, f64::INFINITY, 0.0),
        V3::new(0.0, 0.0, f64::NEG_INFINITY),
        V3::new(1e300, 0.0, 0.0), // Gamma tau overflows
    ];
    for tau in bad_taus {
        let s = p.update(&tau, 0.01);
        assert!(!s.updated);
        assert_eq!(s.estimate, before);
        assert_eq!(s.rate, V3::zeros());
        assert_eq!(s.active, [false; 3]);
    }
    for dt in [0.0, -0.01, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let s = p.update(&ok, dt);
        assert!(!s.updated);
        assert_eq!(*p.estimate(), before);
    }
    // Full Gamma: same behaviour.
    let mut p = Projection::new(cfg3(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0))).unwrap();
    let before = *p.estimate();
    assert!(!p.update(&V3::new(f64::NAN, 0.0, 0.0), 0.01).updated);
    assert!(!p.update(&ok, f64::NAN).updated);
    assert_eq!(*p.estimate(), before);
    // A huge but finite dt just drives the estimate to the bounds.
    let s = p.update(&ok, 1e300);
    assert!(s.updated);
    for j in 0..3 {
        assert!(s.estimate[j] >= p.config().min[j] && s.estimate[j] <= p.config().max[j]);
    }
}

#[test]
fn set_gamma_keeps_the_estimate_and_rejects_bad_matrices() {
    let mut p = Projection::new(cfg3(Matrix3::identity())).unwrap();
    for _ in 0..10 {
        p.update(&V3::new(0.3, 0.2, 0.5), 0.1);
    }
    let before = *p.estimate();
    p.set_gamma(Matrix3::identity() * 5.0).unwrap();
    assert_eq!(*p.estimate(), before);
    let s = p.update(&V3::new(0.01, 0.0, 0.01), 0.1);
    assert!((s.estimate[0] - (before[0] + 0.1 * 5.0 * 0.01)).abs() < 1e-15);
    let before = *p.estimate();
    let g = p.config().gamma;
    assert_eq!(
        p.set_gamma(Matrix3::identity() * -1.0),
        Err(ConfigError::new("gamma", ErrorKind::NotPositive))
    );
    assert_eq!(p.config().gamma, g);
    assert_eq!(*p.estimate(), before);
    // Switching to a full Gamma also keeps the estimate.
    p.set_gamma(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0))
        .unwrap();
    assert_eq!(*p.estimate(), before);

    // set_config clamps the kept estimate into the new bounds.
    let mut c = cfg3(Matrix3::identity());
    c.max[0] = before[0] - 0.1;
    p.set_config(c).unwrap();
    assert_eq!(p.estimate()[0], before[0] - 0.1);
    assert_eq!(p.estimate()[2], before[2]);
    // set_estimate clamps and ignores NaN components.
    p.set_estimate(&V3::new(f64::NAN, 9.0, -9.0));
    assert_eq!(*p.estimate(), V3::new(before[0] - 0.1, 0.5, 2.0));
}

#[test]
fn componentwise_projection_breaks_15b_for_full_gamma() {
    // Component 0 sits on its upper bound; Gamma couples the components.
    let gamma = Matrix3::new(1.0, 0.9, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, 1.0);
    let (min, max) = (V3::new(-1.0, -1.0, -1.0), V3::new(1.0, 1.0, 1.0));
    let theta_hat = V3::new(1.0, 0.0, 0.0);
    let tau = V3::new(-1.0, 2.0, 0.0);
    let xi = gamma * tau; // (0.8, 1.1, 0): pushes component 0 outward
    let theta = V3::new(1.0, -1.0, 0.0); // a true parameter inside the box
    let (naive, _) = proj(&theta_hat, &xi, &min, &max);
    assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &naive) > 1.0);
    let (v, active) = proj_gamma(&theta_hat, &xi, &gamma, &min, &max);
    assert_eq!(active, [true, false, false]);
    // Closed form for one active bound: v = xi - Gamma e0 xi_0 / Gamma_00.
    assert!((v - V3::new(0.0, 1.1 - 0.9 * 0.8, 0.0)).amax() < 1e-15);
    assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &v) <= 1e-12);
}

#[test]
fn adaptation_with_projection_converges_to_the_true_parameter() {
    // Gradient law tau = phi (y - phi^T theta_hat) on a persistently
    // exciting regressor: the estimate converges to the true parameter
    // inside the bounds, starting from a corner of the box.
    let theta = Vector2::new(0.57, 0.03);
    for gamma in [
        nalgebra::Matrix2::new(20.0, 0.0, 0.0, 20.0),
        nalgebra::Matrix2::new(20.0, 8.0, 8.0, 10.0),
    ] {
        let c = ProjectionConfig {
            gamma,
            min: Vector2::new(0.5661, 0.0073),
            max: Vector2::new(0.5750, 0.0684),
            initial: Vector2::new(0.0, 1.0),
        };
        let mut p = Projection::new(c).unwrap();
        let dt = 1e-3;
        for k in 0..60_000 {
            let t = k as f64 * dt;
            let phi = Vector2::new(1.0 + (3.0 * t).sin(), -1.0 + (5.0 * t).cos());
            let y = phi.dot(&theta);
            p.update(&(phi * (y - phi.dot(p.estimate()))), dt);
        }
        assert!((p.estimate() - theta).amax() < 1e-6, "{:?}", p.estimate());
    }
}

#[test]
fn f32_instantiates_and_keeps_bounds() {
    let c = ProjectionConfig::<f32, 2>::diagonal(
        [10.0, 10.0],
        [0.5661, 0.0073],
        [0.5750, 0.0684],
        [0.57, 0.03],
    );
    let mut p = Projection::new(c).unwrap();
    for k in 0..10_000 {
        let t = k as f32 * 1e-3;
        let s = p.update(
            &nalgebra::Vector2::new(t.sin() * 50.0, t.cos() * 50.0),
            1e-3,
        );
        assert!(s.estimate[0] >= 0.5661 && s.estimate[0] <= 0.5750);
        assert!(s.estimate[1] >= 0.0073 && s.estimate[1] <= 0.0684);
    }
}

fn arb_gamma() -> impl Strategy<Value = Matrix3<f64>> {
    (
        prop::array::uniform3(-1.0..1.0f64),
        prop::array::uniform3(0.05..2.0f64),
        -3.0..3.0f64,
        any::<bool>(),
    )
        .prop_map(|(l, d, s, diag)| {
            let g = spd(&l, &d, 10f64.powf(s));
            if diag {
                Matrix3::from_diagonal(&g.diagonal())
            } else {
                g
            }
        })
}

/// The inputs of [`snap`]: a point of the unit cube and, per axis, where
/// it goes (0: interior, 1: min, 2: max).
fn arb_snap() -> impl Strategy<Value = ([f64; 3], [u8; 3])> {
    (
        prop::array::uniform3(0.0..1.0f64),
        prop::array::uniform3(0u8..3),
    )
}

/// An estimate in the box `cfg3` uses, with components snapped onto a
/// bound (0: interior, 1: min, 2: max).
fn snap(u: [f64; 3], which: [u8; 3]) -> V3 {
    let (min, max) = (V3::new(-1.0, 0.0, 2.0), V3::new(1.0, 0.5, 5.0));
    V3::from_fn(|j, _| match which[j] {
        1 => min[j],
        2 => max[j],
        _ => min[j] + u[j] * (max[j] - min[j]),
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    /// The exits of `proj_gamma` (one dimension; a rate already in the
    /// cone) give the iteration's bits, on and off the bounds, for full
    /// and diagonal metrics, and with a fixed component (min == max).
    #[test]
    fn proj_gamma_shortcuts_give_the_iterations_bits(
        gamma in arb_gamma(),
        (u, which) in arb_snap(),
        xi in prop::array::uniform3(prop_oneof![-1e3..1e3f64, Just(0.0), Just(-0.0)]),
        fixed in any::<bool>(),
        g1 in 1e-6..1e6f64,
    ) {
        let theta = snap(u, which);
        let (min, mut max) = (V3::new(-1.0, 0.0, 2.0), V3::new(1.0, 0.5, 5.0));
        if fixed {
            max[0] = min[0];
        }
        let theta = V3::from_fn(|j, _| theta[j].clamp(min[j], max[j]));
        let xi = V3::from(xi);
        let fast = proj_gamma_with(&theta, &xi, &gamma, &min, &max, true);
        let slow = proj_gamma_with(&theta, &xi, &gamma, &min, &max, false);
        prop_assert_eq!(fast.1, slow.1);
        for j in 0..3 {
            prop_assert_eq!(fast.0[j].to_bits(), slow.0[j].to_bits());
        }
        // N = 1: the componentwise projection.
        let one = |v: f64| SVector::<f64, 1>::from([v]);
        let (t1, x1, g) = (one(theta[0]), one(xi[0]), SMatrix::<f64, 1, 1>::new(g1));
        let fast = proj_gamma_with(&t1, &x1, &g, &one(min[0]), &one(max[0]), true);
        let slow = proj_gamma_with(&t1, &x1, &g, &one(min[0]), &one(max[0]), false);
        prop_assert_eq!(fast.1, slow.1);
        prop_assert_eq!(fast.0[0].to_bits(), slow.0[0].to_bits());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn estimate_never_leaves_the_bounds(
        gamma in arb_gamma(),
        taus in prop::collection::vec(prop::array::uniform3(-1e6..1e6f64), 1..40),
        log_dt in -6.0..6.0f64,
        u in prop::array::uniform3(0.0..1.0f64),
    ) {
        let mut c = cfg3(gamma);
        c.initial = snap(u, [0, 0, 0]);
        let mut p = Projection::new(c).unwrap();
        let dt = 10f64.powf(log_dt);
        for t in &taus {
            let s = p.update(&V3::from(*t), dt);
            prop_assert!(s.updated);
            for j in 0..3 {
                prop_assert!(s.estimate[j] >= c.min[j] && s.estimate[j] <= c.max[j]);
                // The projected rate lies in the tangent cone.
                prop_assert!(!(s.estimate[j] == c.max[j] && s.rate[j] > 0.0 && !s.active[j]));
            }
        }
    }

    #[test]
    fn equals_the_plain_law_in_the_interior(
        gamma in arb_gamma(),
        tau in prop::array::uniform3(-1.0..1.0f64),
        u in prop::array::uniform3(0.05..0.95f64),
    ) {
        let mut c = cfg3(gamma);
        c.initial = snap(u, [0, 0, 0]);
        let mut p = Projection::new(c).unwrap();
        let tau = V3::from(tau);
        let xi = p.config().gamma * tau;
        // A period small enough that the step stays inside the box.
        let dt = 0.01 / xi.amax().max(1e-12);
        let before = *p.estimate();
        let s = p.update(&tau, dt);
        prop_assert_eq!(s.active, [false; 3]);
        for j in 0..3 {
            let plain = before[j] + dt * xi[j];
            prop_assert!((s.estimate[j] - plain).abs() <= 1e-14 * (1.0 + plain.abs()));
            prop_assert!((s.rate[j] - xi[j]).abs() <= 1e-14 * xi.amax());
        }
    }

    #[test]
    fn satisfies_soft_paper_eq_15b(
        gamma in arb_gamma(),
        tau in prop::array::uniform3(-1e3..1e3f64),
        (u, which) in arb_snap(),
        w in prop::array::uniform3(0.0..1.0f64),
    ) {
        let c = cfg3(gamma);
        let theta_hat = snap(u, which);
        let theta = snap(w, [0, 0, 0]);
        let tau = V3::from(tau);
        let xi = gamma * tau;
        let (v, _) = proj_gamma(&theta_hat, &xi, &gamma, &c.min, &c.max);
        // Bounds of the worst case in the true parameter: the corners.
        for corner in 0..8u8 {
            let t = V3::from_fn(|j, _| if corner >> j & 1 == 1 { c.max[j] } else { c.min[j] });
            let tol = 1e-9 * (1.0 + tau.amax()) * 10.0;
            prop_assert!(lhs_15b(&theta_hat, &t, &gamma, &tau, &v) <= tol);
        }
        prop_assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &v) <= 1e-8 * (1.0 + tau.amax()));
        // Same through the runtime path with a tiny dt.
        let mut cc = c;
        cc.initial = theta_hat;
        let mut p = Projection::new(cc).unwrap();
        let s = p.update(&tau, 1e-9);
        prop_assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &s.rate) <= 1e-8 * (1.0 + tau.amax()));
    }

    #[test]
    fn proj_gamma_is_the_metric_projection(
        gamma in arb_gamma(),
        tau in prop::array::uniform3(-10.0..10.0f64),
        (u, which) in arb_snap(),
    ) {
        let c = cfg3(gamma);
        let theta_hat = snap(u, which);
        let xi = gamma * V3::from(tau);
        let (v, active) = proj_gamma(&theta_hat, &xi, &gamma, &c.min, &c.max);
        let reference = brute_cone(&theta_hat, &xi, &gamma, &c.min, &c.max);
        prop_assert!((v - reference).amax() <= 1e-9 * (1.0 + xi.amax()), "{v:?} vs {reference:?}");
        // Exact cone membership and flags only on bounds.
        for j in 0..3 {
            prop_assert!(!(theta_hat[j] >= c.max[j] && v[j] > 0.0));
            prop_assert!(!(theta_hat[j] <= c.min[j] && v[j] < 0.0));
            prop_assert!(!active[j] || which[j] != 0);
        }
        // For a diagonal Gamma it is SOFT eq. 14 exactly.
        if gamma.upper_triangle() == Matrix3::from_diagonal(&gamma.diagonal()) {
            let (v14, a14) = proj(&theta_hat, &xi, &c.min, &c.max);
            prop_assert_eq!(v, v14);
            prop_assert_eq!(active, a14);
        }
    }
}
