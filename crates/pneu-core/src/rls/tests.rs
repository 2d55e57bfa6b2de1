extern crate std;
use super::*;
use nalgebra::{Cholesky, Const, Matrix3, Vector3};
use std::time::Instant;

use pneu_testkit::SplitMix64;

/// A vector of `N` SplitMix64 samples in [-1, 1): seeded, reproducible test data.
fn random_vec<const N: usize>(rng: &mut SplitMix64) -> SVector<f64, N> {
    SVector::from_fn(|_, _| rng.next_signed())
}

fn config<const N: usize>(p0: f64) -> RlsConfig<f64, N> {
    RlsConfig {
        lambda: 1.0,
        alpha: 0.0,
        nu: 0.0,
        p0: SVector::repeat(p0),
        p_max: 1e12,
        q: 0.0,
        theta_min: SVector::repeat(-1e6),
        theta_max: SVector::repeat(1e6),
        theta0: SVector::zeros(),
    }
}

fn inverse<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    Cholesky::<f64, Const<N>>::new(*m).expect("SPD").inverse()
}

/// Symmetric (exactly), finite, positive definite (Cholesky and the
/// smallest eigenvalue), trace within the bound.
fn assert_healthy<const N: usize>(p: &SMatrix<f64, N, N>, p_max: f64) -> f64 {
    assert!(p.iter().all(|x| x.is_finite()), "{p}");
    assert_eq!(*p, p.transpose());
    assert!(Cholesky::<f64, Const<N>>::new(*p).is_some(), "{p}");
    let lmin = min_eigenvalue(p);
    assert!(lmin > 0.0, "{lmin}");
    assert!(
        p.trace() <= p_max * (1.0 + 1e-12),
        "{} > {p_max}",
        p.trace()
    );
    lmin
}

/// Smallest eigenvalue of a symmetric matrix by cyclic Jacobi rotations.
fn min_eigenvalue<const N: usize>(p: &SMatrix<f64, N, N>) -> f64 {
    let mut a = *p;
    for _sweep in 0..100 {
        let mut off = 0.0;
        for i in 0..N {
            for j in (i + 1)..N {
                off += a[(i, j)] * a[(i, j)];
            }
        }
        if off <= 1e-300 {
            break;
        }
        for i in 0..N {
            for j in (i + 1)..N {
                if a[(i, j)] == 0.0 {
                    continue;
                }
                let theta = (a[(j, j)] - a[(i, i)]) / (2.0 * a[(i, j)]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                let mut r = SMatrix::<f64, N, N>::identity();
                r[(i, i)] = c;
                r[(j, j)] = c;
                r[(i, j)] = s;
                r[(j, i)] = -s;
                a = r.transpose() * a * r;
            }
        }
    }
    a.diagonal().min()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

#[test]
fn validation_names_the_field() {
    let good = config::<3>(10.0);
    assert!(Rls::new(good).is_ok());
    let e = |c: RlsConfig<f64, 3>| Rls::new(c).unwrap_err();
    let ck = |f: &'static str, k: ErrorKind| ConfigError::new(f, k);
    let mut c = good;
    c.lambda = 0.0;
    assert_eq!(e(c), ck("lambda", ErrorKind::NotPositive));
    c.lambda = 1.0 + 1e-12;
    assert_eq!(e(c), ck("lambda", ErrorKind::OutOfRange));
    c.lambda = f64::NAN;
    assert_eq!(e(c), ck("lambda", ErrorKind::NotFinite));
    let mut c = good;
    c.alpha = -1.0;
    assert_eq!(e(c), ck("alpha", ErrorKind::Negative));
    let mut c = good;
    c.nu = f64::INFINITY;
    assert_eq!(e(c), ck("nu", ErrorKind::NotFinite));
    let mut c = good;
    c.p0[1] = 0.0;
    assert_eq!(e(c), ck("p0", ErrorKind::NotPositive));
    let mut c = good;
    c.p_max = 29.0; // below tr P0 = 30
    assert_eq!(e(c), ck("p_max", ErrorKind::OutOfRange));
    c.p_max = -1.0;
    assert_eq!(e(c), ck("p_max", ErrorKind::NotPositive));
    let mut c = good;
    c.q = -1e-9;
    assert_eq!(e(c), ck("q", ErrorKind::Negative));
    c.q = c.p_max / 5.0; // above p_max / (2 N)
    assert_eq!(e(c), ck("q", ErrorKind::OutOfRange));
    let mut c = good;
    c.theta_min[2] = 2e6;
    assert_eq!(e(c), ck("theta_min", ErrorKind::BoundsReversed));
    c.theta_min[2] = f64::NAN;
    assert_eq!(e(c), ck("theta_min", ErrorKind::NotFinite));
    let mut c = good;
    c.theta_max[0] = f64::INFINITY;
    assert_eq!(e(c), ck("theta_max", ErrorKind::NotFinite));
    let mut c = good;
    c.theta0[0] = f64::NAN;
    assert_eq!(e(c), ck("theta0", ErrorKind::NotFinite));
    // Boundary values are accepted.
    let mut c = good;
    c.lambda = 1.0;
    c.p_max = 30.0;
    c.q = 5.0;
    assert!(Rls::new(c).is_ok());
}

fn batch_check<const N: usize>(seed: u64) {
    let mut rng = SplitMix64(seed);
    let mut c = config::<N>(1e3);
    c.p0 = SVector::from_fn(|i, _| 1e3 * (1.0 + i as f64));
    c.theta0 = random_vec::<N>(&mut rng);
    let mut rls = Rls::new(c).unwrap();
    let theta = random_vec::<N>(&mut rng) * 3.0;
    let p0_inv = SMatrix::<f64, N, N>::from_diagonal(&c.p0.map(|x| 1.0 / x));
    let mut a = p0_inv;
    let mut b = p0_inv * c.theta0;
    for k in 1..=400 {
        let phi = random_vec::<N>(&mut rng) * 2.0;
        let y = phi.dot(&theta) + 0.1 * rng.next_signed();
        let step = rls.update(&phi, y);
        assert!(step.updated && !step.saturated && step.active == [false; N]);
        assert_eq!(step.forgetting, 1.0);
        a += phi * phi.transpose();
        b += phi * y;
        if k % 25 == 0 || k <= 2 * N {
            let p_batch = inverse(&a);
            let theta_batch = p_batch * b;
            let err = (rls.estimate() - theta_batch).norm() / theta_batch.norm();
            assert!(err < 1e-6, "k = {k}: {err}");
            let perr = (rls.covariance() - p_batch).norm() / p_batch.norm();
            assert!(perr < 1e-6, "k = {k}: {perr}");
        }
    }
    // And the data determine theta (noise 0.1, 400 samples).
    assert!((rls.estimate() - theta).amax() < 0.05);
}

#[test]
fn matches_batch_least_squares_with_the_prior() {
    batch_check::<1>(1);
    batch_check::<2>(2);
    batch_check::<3>(3);
    batch_check::<4>(4);
}

#[test]
fn matches_weighted_batch_with_forgetting_and_normalisation() {
    // The estimate minimises sum_k lambda^(n-k) w_k e_k^2 + prior, with
    // w_k = 1 / (1 + nu phi_k^T P_(k-1) phi_k); P_(k-1) recomputed here by
    // explicit summation, not by the recursion.
    let mut rng = SplitMix64(7);
    let mut c = config::<3>(100.0);
    c.lambda = 0.97;
    c.nu = 0.5;
    c.theta0 = Vector3::new(0.5, -0.5, 0.2);
    let mut rls = Rls::new(c).unwrap();
    let theta = Vector3::new(1.0, -2.0, 0.5);
    let p0_inv = Matrix3::from_diagonal(&c.p0.map(|x| 1.0 / x));
    let mut samples: std::vec::Vec<(Vector3<f64>, f64, f64)> = std::vec::Vec::new();
    let info = |samples: &[(Vector3<f64>, f64, f64)]| {
        let n = samples.len() as i32;
        let mut a = p0_inv * c.lambda.powi(n);
        let mut b = p0_inv * c.theta0 * c.lambda.powi(n);
        for (k, (phi, y, w)) in samples.iter().enumerate() {
            let l = c.lambda.powi(n - 1 - k as i32);
            a += phi * phi.transpose() * (l * w);
            b += phi * (l * w * y);
        }
        (a, b)
    };
    for _ in 0..150 {
        let phi = random_vec::<3>(&mut rng) * 3.0;
        let y = phi.dot(&theta) + 0.05 * rng.next_signed();
        let (a, _) = info(&samples);
        let p_prev = inverse(&a);
        let w = 1.0 / (1.0 + c.nu * phi.dot(&(p_prev * phi)));
        samples.push((phi, y, w));
        rls.update(&phi, y);
        let (a, b) = info(&samples);
        let p_batch = inverse(&a);
        let theta_batch = p_batch * b;
        assert!((rls.estimate() - theta_batch).norm() / theta_batch.norm() < 1e-8);
        assert!((rls.covariance() - p_batch).norm() / p_batch.norm() < 1e-8);
    }
}

#[test]
fn converges_on_persistently_exciting_data_f64_and_f32() {
    let theta = [0.8, -0.3, 1.7];
    // f64, discrete and continuous forms, with forgetting and normalisation.
    let mut rng = SplitMix64(11);
    let mut c = config::<3>(100.0);
    c.lambda = 0.995;
    c.alpha = 2.0;
    c.nu = 0.1;
    c.p_max = 1e3;
    c.theta_min = Vector3::repeat(-5.0);
    c.theta_max = Vector3::repeat(5.0);
    let mut d = Rls::new(c).unwrap();
    let mut ct = Rls::new(c).unwrap();
    let th = Vector3::from(theta);
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        let phi = Vector3::new((3.0 * t).sin(), (7.0 * t).cos(), 1.0);
        let y = phi.dot(&th) + 1e-3 * rng.next_signed();
        d.update(&phi, y);
        ct.update_continuous(&phi, y, 1e-3);
    }
    assert!((d.estimate() - th).amax() < 2e-3, "{}", d.estimate());
    assert!((ct.estimate() - th).amax() < 2e-3, "{}", ct.estimate());

    // f32.
    let c32 = RlsConfig::<f32, 3> {
        lambda: 0.995,
        alpha: 2.0,
        nu: 0.1,
        p0: SVector::repeat(100.0),
        p_max: 1e3,
        q: 1e-6,
        theta_min: SVector::repeat(-5.0),
        theta_max: SVector::repeat(5.0),
        theta0: SVector::zeros(),
    };
    let mut d = Rls::new(c32).unwrap();
    let mut ct = Rls::new(c32).unwrap();
    let th = SVector::<f32, 3>::new(0.8, -0.3, 1.7);
    for k in 0..20_000 {
        let t = k as f32 * 1e-3;
        let phi = SVector::<f32, 3>::new((3.0 * t).sin(), (7.0 * t).cos(), 1.0);
        let y = phi.dot(&th);
        d.update(&phi, y);
        ct.update_continuous(&phi, y, 1e-3);
    }
    assert!((d.estimate() - th).amax() < 1e-3, "{}", d.estimate());
    assert!((ct.estimate() - th).amax() < 1e-3, "{}", ct.estimate());
    assert_eq!(d.covariance(), &d.covariance().transpose());
}

/// The corrected SYNC eq. 35-37 (nu = 0) integrated by RK4 with the
/// inputs held over each period.
fn rk4_reference(
    theta: &mut Vector3<f64>,
    g: &mut Matrix3<f64>,
    phi: &Vector3<f64>,
    y: f64,
    alpha: f64,
    dt: f64,
    sub: usize,
) {
    let f = |th: &Vector3<f64>, gm: &Matrix3<f64>| {
        let e = y - phi.dot(th);
        let gp = gm * phi;
        (gp * e, gm * alpha - gp * gp.transpose())
    };
    let h = dt / sub as f64;
    for _ in 0..sub {
        let (k1t, k1g) = f(theta, g);
        let (k2t, k2g) = f(&(*theta + k1t * (h / 2.0)), &(*g + k1g * (h / 2.0)));
        let (k3t, k3g) = f(&(*theta + k2t * (h / 2.0)), &(*g + k2g * (h / 2.0)));
        let (k4t, k4g) = f(&(*theta + k3t * h), &(*g + k3g * h));
        *theta += (k1t + k2t * 2.0 + k3t * 2.0 + k4t) * (h / 6.0);
        *g += (k1g + k2g * 2.0 + k3g * 2.0 + k4g) * (h / 6.0);
    }
}

#[test]
fn continuous_form_integrates_eq_35_to_37_exactly_under_zero_order_hold() {
    let mut rng = SplitMix64(5);
    let mut c = config::<3>(2.0);
    c.alpha = 0.5;
    let mut rls = Rls::new(c).unwrap();
    let mut theta = c.theta0;
    let mut g = Matrix3::from_diagonal(&c.p0);
    let dt = 0.01;
    for k in 0..300 {
        let t = k as f64 * dt;
        let phi = Vector3::new((2.0 * t).sin(), 1.0, (5.0 * t).cos());
        let y = phi.dot(&Vector3::new(1.0, 0.5, -2.0)) + 0.01 * rng.next_signed();
        let s = rls.update_continuous(&phi, y, dt);
        assert!(s.updated && !s.saturated);
        rk4_reference(&mut theta, &mut g, &phi, y, c.alpha, dt, 50);
    }
    assert!(
        (rls.estimate() - theta).amax() < 1e-9,
        "{} vs {}",
        rls.estimate(),
        theta
    );
    assert!((rls.covariance() - g).amax() < 1e-9 * g.amax());
}

#[test]
fn continuous_form_with_normalisation_tends_to_the_ode() {
    // nu > 0: the normalisation is held over the period, so the step is
    // first-order accurate; halving dt halves the error.
    let run = |dt: f64| {
        let mut c = config::<3>(2.0);
        c.alpha = 0.5;
        c.nu = 2.0;
        let mut rls = Rls::new(c).unwrap();
        let n = (1.0 / dt).round() as usize;
        for k in 0..n {
            let t = k as f64 * dt;
            let phi = Vector3::new((2.0 * t).sin(), 1.0, (5.0 * t).cos());
            rls.update_continuous(&phi, phi.dot(&Vector3::new(1.0, 0.5, -2.0)), dt);
        }
        (*rls.estimate(), *rls.covariance())
    };
    let (t1, g1) = run(1e-2);
    let (t2, g2) = run(5e-3);
    let (t3, g3) = run(2.5e-3);
    let (e1, e2) = ((t1 - t2).norm(), (t2 - t3).norm());
    assert!(e1 > 0.0 && e2 < 0.6 * e1, "{e1} {e2}");
    let (f1, f2) = ((g1 - g2).norm(), (g2 - g3).norm());
    assert!(f2 < 0.6 * f1, "{f1} {f2}");
}

#[test]
fn continuous_form_is_consistent_under_splitting_and_stable_for_any_dt() {
    // With nu = 0 two half periods equal one full period (same held input).
    let mut c = config::<3>(5.0);
    c.alpha = 3.0;
    let phi = Vector3::new(0.3, -1.2, 0.7);
    let y = 2.5;
    let mut one = Rls::new(c).unwrap();
    let mut two = Rls::new(c).unwrap();
    one.update_continuous(&phi, y, 0.2);
    two.update_continuous(&phi, y, 0.1);
    two.update_continuous(&phi, y, 0.1);
    assert!((one.estimate() - two.estimate()).amax() < 1e-12);
    assert!((one.covariance() - two.covariance()).amax() < 1e-12);

    // Any finite positive dt gives a finite, bounded, positive definite
    // state and a non-overshooting estimate.
    for dt in [1e-300, 1e-9, 1.0, 1e3, 1e300] {
        let mut c = config::<3>(5.0);
        c.alpha = 3.0;
        c.p_max = 100.0;
        let mut r = Rls::new(c).unwrap();
        let before = phi.dot(r.estimate());
        let s = r.update_continuous(&phi, y, dt);
        assert!(s.updated, "dt = {dt}");
        assert_healthy(r.covariance(), 100.0);
        let after = phi.dot(r.estimate());
        // The a posteriori error has the sign of the a priori one and is
        // smaller: no overshoot.
        assert!((y - after).abs() <= (y - before).abs() && (y - after) * (y - before) >= 0.0);
    }
}

fn long_run<const N: usize>(phi: SVector<f64, N>, steps: u64, q: f64, continuous: bool) -> f64 {
    let mut c = config::<N>(10.0);
    c.lambda = 0.98;
    c.alpha = 20.0;
    c.p_max = 1e3;
    c.q = q;
    c.theta_min = SVector::repeat(-10.0);
    c.theta_max = SVector::repeat(10.0);
    let theta = SVector::<f64, N>::from_fn(|i, _| 0.5 - i as f64 * 0.3);
    let mut rls = Rls::new(c).unwrap();
    let y = phi.dot(&theta);
    let mut lmin = f64::INFINITY;
    for k in 1..=steps {
        let s = if continuous {
            rls.update_continuous(&phi, y, 1e-3)
        } else {
            rls.update(&phi, y)
        };
        assert!(s.updated && !s.reset, "step {k}");
        if k % 100_000 == 0 || k == steps || k < 50 {
            lmin = assert_healthy(rls.covariance(), c.p_max);
            if q > 0.0 && !continuous {
                assert!(lmin >= q * (1.0 - 1e-9), "{lmin} < {q}");
            }
        }
    }
    if phi.norm() > 0.0 {
        // The excited direction is learned.
        let e = phi.dot(rls.estimate()) - y;
        // From e = -0.11 at the start; after the trace bound saturates the
        // forgetting, the excited direction learns like plain LS (1/k).
        assert!(
            e.abs() < 1e-5,
            "e = {e}, q = {q}, continuous = {continuous}"
        );
    } else {
        // Without excitation P grew to the trace bound and stayed there.
        assert!(rel(rls.covariance().trace(), c.p_max) < 1e-9);
    }
    assert_eq!(rls.resets(), 0);
    lmin
}

#[test]
fn covariance_stays_healthy_over_1e6_updates_without_excitation() {
    let t0 = Instant::now();
    long_run(SVector::<f64, 3>::zeros(), 1_000_000, 0.0, false);
    // q = 0: the excited direction shrinks like 1/k but stays positive.
    long_run(
        SVector::<f64, 3>::new(0.6, -0.8, 0.3),
        1_000_000,
        0.0,
        false,
    );
    std::eprintln!(
        "2 x 1e6 RLS updates (N = 3) with checks: {:?}",
        t0.elapsed()
    );
}

#[test]
fn covariance_stays_healthy_with_floor_and_in_continuous_form() {
    let constant = SVector::<f64, 3>::new(0.6, -0.8, 0.3);
    long_run(constant, 200_000, 1e-6, false);
    long_run(SVector::<f64, 3>::zeros(), 200_000, 0.0, true);
    long_run(constant, 200_000, 0.0, true);
}

#[test]
#[ignore = "10^7 updates: run with --release -- --ignored"]
fn covariance_stays_healthy_over_1e7_updates_without_excitation() {
    let t0 = Instant::now();
    let zero = SVector::<f64, 4>::zeros();
    let constant = SVector::<f64, 4>::new(0.6, -0.8, 0.3, 1.1);
    long_run(zero, 10_000_000, 0.0, false);
    long_run(constant, 10_000_000, 0.0, false);
    long_run(constant, 10_000_000, 1e-6, false);
    long_run(zero, 10_000_000, 0.0, true);
    long_run(constant, 10_000_000, 0.0, true);
    std::eprintln!(
        "5 x 1e7 RLS updates (N = 4) with checks: {:?}",
        t0.elapsed()
    );
    let t0 = Instant::now();
    f32_long_run(10_000_000, 1e-4);
    std::eprintln!(
        "1e7 f32 RLS updates (N = 3) with checks: {:?}",
        t0.elapsed()
    );
}

fn f32_long_run(steps: u32, q: f32) {
    let c = RlsConfig::<f32, 3> {
        lambda: 0.98,
        alpha: 0.0,
        nu: 0.0,
        p0: SVector::repeat(10.0),
        p_max: 1e3,
        q,
        theta_min: SVector::repeat(-10.0),
        theta_max: SVector::repeat(10.0),
        theta0: SVector::zeros(),
    };
    let mut rls = Rls::new(c).unwrap();
    let phi = SVector::<f32, 3>::new(0.6, -0.8, 0.3);
    for k in 1..=steps {
        let s = rls.update(&phi, 1.0);
        assert!(s.updated);
        if k % 100_000 == 0 || k == steps {
            let p = rls.covariance();
            assert_eq!(*p, p.transpose());
            assert!(p.iter().all(|x| x.is_finite()));
            let lmin = min_eigenvalue(&p.map(|x| x as f64));
            assert!(lmin >= q as f64 * 0.99, "{k}: {lmin}");
            assert!(Cholesky::new(*p).is_some());
            assert!(p.trace() <= 1e3 * (1.0 + 1e-5));
        }
    }
    assert_eq!(rls.resets(), 0);
    assert!((rls.predict(&phi) - 1.0).abs() < 1e-4);
}

#[test]
fn f32_long_run_with_floor_stays_positive_definite() {
    f32_long_run(300_000, 1e-4);
}

#[test]
fn trace_bound_saturates_the_forgetting() {
    let mut c = config::<2>(1.0);
    c.lambda = 0.9;
    c.p_max = 50.0;
    let mut rls = Rls::new(c).unwrap();
    let zero = SVector::<f64, 2>::zeros();
    let mut trace = rls.covariance().trace();
    let mut saw_saturation = false;
    for _ in 0..100 {
        let s = rls.update(&zero, 0.0);
        let t = rls.covariance().trace();
        if s.saturated {
            saw_saturation = true;
            assert!(s.forgetting < 1.0 / 0.9);
            assert!(rel(t, 50.0) < 1e-14);
        } else {
            // Free forgetting: P / lambda exactly.
            assert_eq!(s.forgetting, 1.0 / 0.9);
            assert!(rel(t, trace / 0.9) < 1e-14);
        }
        assert!(t <= 50.0 * (1.0 + 1e-14));
        trace = t;
    }
    assert!(saw_saturation);
    // The shape of P is kept (uniform scaling).
    assert!(rel(rls.covariance()[(0, 0)], 25.0) < 1e-12);
    assert_eq!(rls.covariance()[(0, 1)], 0.0);
}

#[test]
fn invalid_input_leaves_the_state_unchanged() {
    let mut c = config::<3>(10.0);
    c.lambda = 0.99;
    c.alpha = 1.0;
    let mut rls = Rls::new(c).unwrap();
    let phi = Vector3::new(0.3, 0.2, -0.1);
    rls.update(&phi, 1.0);
    let before = rls;
    let cases = [
        (Vector3::new(f64::NAN, 0.0, 0.0), 1.0),
        (Vector3::new(0.0, f64::INFINITY, 0.0), 1.0),
        (phi, f64::NAN),
        (phi, f64::NEG_INFINITY),
        (Vector3::new(1e200, 1e200, 0.0), 1.0), // overflows
    ];
    for (phi, y) in cases {
        let s = rls.update(&phi, y);
        assert!(!s.updated && !s.reset);
        assert_eq!(s.error, 0.0);
        assert_eq!(rls, before);
        let s = rls.update_continuous(&phi, y, 1e-3);
        assert!(!s.updated);
        assert_eq!(rls, before);
    }
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(!rls.update_continuous(&phi, 1.0, dt).updated);
        assert_eq!(rls, before);
    }
}

#[test]
fn projection_keeps_the_estimate_in_bounds() {
    // True parameter outside the box in component 0: the estimate ends on
    // that bound and never leaves the box on the way.
    let mut rng = SplitMix64(3);
    let mut c = config::<3>(1e4);
    c.p_max = 1e5;
    c.lambda = 0.99;
    c.theta_min = Vector3::new(0.0, -1.0, -1.0);
    c.theta_max = Vector3::new(1.0, 1.0, 1.0);
    c.theta0 = Vector3::new(0.5, 0.0, 0.0);
    let theta = Vector3::new(1.5, 0.4, -0.6);
    for continuous in [false, true] {
        let mut rls = Rls::new(c).unwrap();
        let mut was_active = false;
        for _ in 0..2000 {
            let phi = random_vec::<3>(&mut rng) * 2.0;
            let y = phi.dot(&theta) + 0.01 * rng.next_signed();
            let s = if continuous {
                rls.update_continuous(&phi, y, 0.01)
            } else {
                rls.update(&phi, y)
            };
            was_active |= s.active[0];
            for j in 0..3 {
                assert!(rls.estimate()[j] >= c.theta_min[j] && rls.estimate()[j] <= c.theta_max[j]);
            }
        }
        assert!(was_active);
        assert_eq!(rls.estimate()[0], 1.0);
    }
    // True parameter inside tight bounds: converges to it.
    // (With forgetting, so that the offset the clamp leaves behind decays
    // exponentially rather than like 1/k.)
    let mut c = config::<2>(1e4);
    c.p_max = 1e5;
    c.lambda = 0.95;
    c.theta_min = SVector::<f64, 2>::new(0.5661, 0.0073);
    c.theta_max = SVector::<f64, 2>::new(0.5750, 0.0684);
    c.theta0 = SVector::<f64, 2>::new(0.0, 1.0);
    let theta = SVector::<f64, 2>::new(0.57, 0.03);
    let mut rls = Rls::new(c).unwrap();
    for _ in 0..500 {
        let phi = random_vec::<2>(&mut rng);
        rls.update(&phi, phi.dot(&theta));
    }
    assert!((rls.estimate() - theta).amax() < 1e-9);
}

#[test]
fn covariance_is_reset_when_rounding_destroyed_definiteness() {
    let c = config::<2>(3.0);
    let mut rls = Rls::new(c).unwrap();
    let theta = *rls.estimate();
    rls.p = SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 1.0); // indefinite
    let s = rls.update(&SVector::<f64, 2>::new(1.0, -1.0), 1.0); // s = -2
    assert!(s.reset && !s.updated);
    assert_eq!(s.error, 1.0);
    assert_eq!(
        *rls.covariance(),
        SMatrix::<f64, 2, 2>::from_diagonal(&c.p0)
    );
    assert_eq!(*rls.estimate(), theta);
    assert_eq!(rls.resets(), 1);
    rls.reset();
    assert_eq!(rls.resets(), 0);
}

#[test]
fn retuning_keeps_the_state_and_reset_restarts() {
    let mut c = config::<2>(10.0);
    c.p_max = 100.0;
    let mut rls = Rls::new(c).unwrap();
    let mut rng = SplitMix64(9);
    for _ in 0..20 {
        let phi = random_vec::<2>(&mut rng);
        rls.update(&phi, phi.dot(&SVector::<f64, 2>::new(2.0, 3.0)));
    }
    let (theta, p) = (*rls.estimate(), *rls.covariance());
    let mut c2 = c;
    c2.lambda = 0.95;
    rls.set_config(c2).unwrap();
    assert_eq!((*rls.estimate(), *rls.covariance()), (theta, p));
    // New bounds and a smaller trace bound: estimate clamped, P scaled.
    let mut c3 = c2;
    c3.theta_max = SVector::<f64, 2>::new(1.0, 10.0);
    c3.p_max = p.trace() / 2.0;
    c3.p0 = SVector::repeat(c3.p_max / 4.0);
    rls.set_config(c3).unwrap();
    assert_eq!(rls.estimate()[0], 1.0);
    assert_eq!(rls.estimate()[1], theta[1]);
    assert!((rls.covariance() - p * 0.5).amax() < 1e-15);
    // Invalid config: nothing changes.
    let before = rls;
    let mut bad = c3;
    bad.nu = -1.0;
    assert_eq!(
        rls.set_config(bad),
        Err(ConfigError::new("nu", ErrorKind::Negative))
    );
    assert_eq!(rls, before);
    rls.reset();
    assert_eq!(*rls.estimate(), SVector::<f64, 2>::zeros());
    assert_eq!(
        *rls.covariance(),
        SMatrix::<f64, 2, 2>::from_diagonal(&c3.p0)
    );
    assert_eq!(rls.predict(&SVector::<f64, 2>::new(1.0, 1.0)), 0.0);
}

/// Any float, including the special values and extreme magnitudes.
fn any_float() -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::prelude::*;
    prop_oneof![
        4 => -3.0..3.0f64,
        2 => (-300.0..300.0f64, any::<bool>()).prop_map(|(e, neg)| if neg { -(10f64.powf(e)) } else { 10f64.powf(e) }),
        1 => Just(0.0),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config::with_cases(256))]

    #[test]
    fn never_panics_and_keeps_every_invariant(
        samples in proptest::collection::vec(
            (proptest::array::uniform3(any_float()), any_float(), any_float()), 1..60),
        lambda in 0.5..1.0f64,
        nu in 0.0..2.0f64,
        q in 0.0..1e-3f64,
    ) {
        let mut c = config::<3>(10.0);
        c.lambda = lambda;
        c.alpha = 5.0;
        c.nu = nu;
        c.q = q;
        c.p_max = 100.0;
        c.theta_min = Vector3::new(-1.0, 0.0, -5.0);
        c.theta_max = Vector3::new(1.0, 2.0, 5.0);
        let mut rls = Rls::new(c).unwrap();
        for (k, (phi, y, dt)) in samples.iter().enumerate() {
            let phi = Vector3::from(*phi);
            let s = if k % 2 == 0 { rls.update(&phi, *y) } else { rls.update_continuous(&phi, *y, *dt) };
            proptest::prop_assert!(s.error.is_finite());
            let p = rls.covariance();
            proptest::prop_assert!(p.iter().all(|x| x.is_finite()));
            proptest::prop_assert_eq!(*p, p.transpose());
            proptest::prop_assert!(p.trace() <= 100.0 * (1.0 + 1e-12));
            proptest::prop_assert!(Cholesky::<f64, Const<3>>::new(*p).is_some(), "{}", p);
            for j in 0..3 {
                let t = rls.estimate()[j];
                proptest::prop_assert!(t >= c.theta_min[j] && t <= c.theta_max[j]);
            }
        }
    }
}
