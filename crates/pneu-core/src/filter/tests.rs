extern crate std;
use super::*;
use proptest::prelude::*;
use std::vec::Vec;

const TAU: f64 = core::f64::consts::TAU;

fn lp1(f: f64) -> LowPass1<f64> {
    LowPass1::new(LowPass1Config { cutoff_hz: f }).unwrap()
}
fn lp2(f: f64, zeta: f64) -> LowPass2<f64> {
    LowPass2::new(LowPass2Config {
        natural_freq_hz: f,
        damping: zeta,
    })
    .unwrap()
}
fn svf(f: f64) -> StateVariableFilter<f64> {
    StateVariableFilter::new(StateVariableFilterConfig { pole_hz: f }).unwrap()
}
fn rf<const N: usize>(f: f64) -> RegressorFilter<f64, N> {
    RegressorFilter::new(RegressorFilterConfig { cutoff_hz: f }).unwrap()
}

/// Unit step response of w^2/(s^2 + 2 zeta w s + w^2) and its derivative.
fn lp2_step(w: f64, zeta: f64, t: f64) -> (f64, f64) {
    if zeta < 1.0 {
        let wd = w * (1.0 - zeta * zeta).sqrt();
        let e = (-zeta * w * t).exp();
        let y = 1.0 - e * ((wd * t).cos() + zeta * w / wd * (wd * t).sin());
        let dy = e * w * w / wd * (wd * t).sin();
        (y, dy)
    } else if zeta == 1.0 {
        let e = (-w * t).exp();
        (1.0 - e * (1.0 + w * t), w * w * t * e)
    } else {
        let r = (zeta * zeta - 1.0).sqrt();
        let (s1, s2) = (-w * (zeta - r), -w * (zeta + r));
        let y = 1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2);
        let dy = s1 * s2 * ((s1 * t).exp() - (s2 * t).exp()) / (s1 - s2);
        (y, dy)
    }
}

/// l1 norm of the impulse response of the second-order low-pass:
/// (1 + q) / (1 - q), q = exp(-pi zeta / sqrt(1 - zeta^2)) (alternating
/// half-cycle lobes decaying by q); 1 when not underdamped.
fn lp2_l1(zeta: f64) -> f64 {
    if zeta >= 1.0 {
        1.0
    } else {
        let q = (-core::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt()).exp();
        (1.0 + q) / (1.0 - q)
    }
}

/// Unit step response of w^3/(s+w)^3 and its first two derivatives.
fn svf_step(w: f64, t: f64) -> (f64, f64, f64) {
    let a = w * t;
    let e = (-a).exp();
    (
        1.0 - e * (1.0 + a + a * a / 2.0),
        w * a * a / 2.0 * e,
        w * w * e * (a - a * a / 2.0),
    )
}

/// Unit ramp response of w^3/(s+w)^3 from rest (value; derivative = step
/// response; second derivative = impulse response).
fn svf_ramp(w: f64, t: f64) -> (f64, f64, f64) {
    let a = w * t;
    let e = (-a).exp();
    let (s, ds, _) = svf_step(w, t);
    (t - (3.0 - e * (3.0 + 2.0 * a + a * a / 2.0)) / w, s, ds)
}

#[test]
fn config_errors_name_the_field() {
    let e = LowPass1::<f64>::new(LowPass1Config { cutoff_hz: 0.0 }).unwrap_err();
    assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotPositive));
    let e = LowPass1::<f64>::new(LowPass1Config {
        cutoff_hz: f64::NAN,
    })
    .unwrap_err();
    assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
    // 2 pi f overflows to inf in f32.
    let e = LowPass1::<f32>::new(LowPass1Config { cutoff_hz: 3.0e38 }).unwrap_err();
    assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
    let e = LowPass2::<f64>::new(LowPass2Config {
        natural_freq_hz: -1.0,
        damping: 0.7,
    })
    .unwrap_err();
    assert_eq!(
        e,
        ConfigError::new("natural_freq_hz", ErrorKind::NotPositive)
    );
    for (zeta, kind) in [
        (0.0, ErrorKind::NotPositive),
        (f64::INFINITY, ErrorKind::NotFinite),
        (101.0, ErrorKind::OutOfRange),
    ] {
        let e = LowPass2::<f64>::new(LowPass2Config {
            natural_freq_hz: 1.0,
            damping: zeta,
        })
        .unwrap_err();
        assert_eq!(e, ConfigError::new("damping", kind));
    }
    let e =
        StateVariableFilter::<f64>::new(StateVariableFilterConfig { pole_hz: -0.0 }).unwrap_err();
    assert_eq!(e, ConfigError::new("pole_hz", ErrorKind::NotPositive));
    let e = RegressorFilter::<f64, 2>::new(RegressorFilterConfig {
        cutoff_hz: f64::NEG_INFINITY,
    })
    .unwrap_err();
    assert_eq!(e, ConfigError::new("cutoff_hz", ErrorKind::NotFinite));
    // A refused retune leaves the filter as it was.
    let mut f = lp1(5.0);
    f.update(1e-3, 1.0);
    let before = f;
    assert!(f.set_config(LowPass1Config { cutoff_hz: 0.0 }).is_err());
    assert_eq!(f, before);
}

#[test]
fn lowpass1_is_the_exact_step_response_and_dc_gain_one() {
    let f_c = 10.0;
    let w = TAU * f_c;
    let mut f = lp1(f_c);
    let mut t = 0.0;
    // Changing periods: each change recomputes the cached coefficient.
    for k in 0..3000 {
        let dt = [1e-3, 2.5e-4, 3e-3][k % 3];
        t += dt;
        let y = f.update(dt, 2.5);
        let exact = 2.5 * (1.0 - (-w * t).exp());
        assert!((y - exact).abs() < 1e-12, "k {k}: {y} vs {exact}");
    }
    // DC gain 1 (to the last bits), and an equilibrium is kept exactly.
    assert!((f.output() - 2.5).abs() < 4.0 * f64::EPSILON * 2.5);
    f.reset(-4.0);
    for _ in 0..10 {
        assert_eq!(f.update(1e-3, -4.0), -4.0);
    }
}

#[test]
fn coefficients_are_cached_per_dt() {
    let mut f = lp1(3.0);
    f.update(1e-3, 1.0);
    assert_eq!(f.coef_dt, 1e-3);
    let c = f.coef;
    assert_eq!(c, -(-TAU * 3.0 * 1e-3f64).exp_m1());
    f.update(1e-3, 1.0);
    assert_eq!((f.coef, f.coef_dt), (c, 1e-3));
    f.update(2e-3, 1.0);
    assert_eq!(f.coef_dt, 2e-3);
    assert_eq!(f.coef, -(-TAU * 3.0 * 2e-3f64).exp_m1());
    // Retuning invalidates the cache.
    f.set_config(LowPass1Config { cutoff_hz: 6.0 }).unwrap();
    assert_eq!(f.coef_dt, 0.0);
    f.update(2e-3, 1.0);
    assert_eq!(f.coef, -(-TAU * 6.0 * 2e-3f64).exp_m1());
    // Matrix filters: same dt keeps the gains, a new dt replaces them.
    let mut s = svf(4.0);
    s.update(1e-3, 1.0);
    let (m1, m_dt) = (s.m1, s.m_dt);
    s.update(1e-3, 2.0);
    assert_eq!((s.m1, s.m_dt), (m1, m_dt));
    s.update(2e-3, 2.0);
    assert_eq!(s.m_dt, 2e-3);
    assert_ne!(s.m1, m1);
}

#[test]
fn lowpass2_matches_the_continuous_step_response_for_every_damping() {
    for zeta in [0.05, 0.3, core::f64::consts::FRAC_1_SQRT_2, 1.0, 1.5, 20.0] {
        let f_n = 4.0;
        let w = TAU * f_n;
        let mut f = lp2(f_n, zeta);
        let mut t = 0.0;
        let mut max_err: f64 = 0.0;
        for k in 0..4000 {
            let dt = if k % 2 == 0 { 1e-3 } else { 4e-4 };
            t += dt;
            f.update(dt, 1.0);
            let (y, dy) = lp2_step(w, zeta, t);
            max_err = max_err.max((f.output() - y).abs());
            max_err = max_err.max((f.rate() - dy).abs() / w);
        }
        assert!(max_err < 1e-11, "zeta {zeta}: {max_err}");
    }
}

#[test]
fn lowpass2_dc_gain_is_one() {
    let mut f = lp2(2.0, 0.7);
    for _ in 0..20_000 {
        f.update(1e-3, -3.25);
    }
    assert!((f.output() + 3.25).abs() < 1e-12);
    assert!(f.rate().abs() < 1e-10);
    // Equilibrium is kept bit for bit.
    f.reset(7.5);
    for _ in 0..100 {
        assert_eq!(f.update(1e-3, 7.5), 7.5);
    }
    assert_eq!(f.rate(), 0.0);
}

#[test]
fn svf_is_the_exact_foh_ramp_response() {
    // Linear interpolation reproduces a ramp exactly, so the samples are
    // the continuous ramp response, whatever the (changing) step.
    let (f_p, r) = (5.0, 0.4);
    let w = TAU * f_p;
    let mut f = svf(f_p);
    let mut t = 0.0;
    for k in 0..3000 {
        let dt = [1e-3, 5e-4, 2e-3, 0.05][k % 4];
        t += dt;
        let d = f.update(dt, r * t);
        let (y, dy, ddy) = svf_ramp(w, t);
        assert!((d.pos - r * y).abs() < 1e-12 * (1.0 + t), "{t}");
        assert!((d.vel - r * dy).abs() < 1e-12 * w, "{t}");
        assert!((d.acc - r * ddy).abs() < 1e-12 * w * w, "{t}");
    }
    // After the transient: exact slope, zero acceleration, lag 3/w.
    let d = f.output();
    assert!((d.vel - r).abs() < 1e-12, "{}", d.vel);
    assert!(d.acc.abs() < 1e-9, "{}", d.acc);
    assert!((d.pos - r * (t - 3.0 / w)).abs() < 1e-11);
}

#[test]
fn svf_dc_gain_is_one() {
    let mut f = svf(5.0);
    for _ in 0..20_000 {
        f.update(1e-3, 0.125);
    }
    let d = f.output();
    assert!((d.pos - 0.125).abs() < 1e-14);
    assert!(d.vel.abs() < 1e-12 && d.acc.abs() < 1e-10);
    f.reset(-0.75);
    let rest = Derivatives {
        pos: -0.75,
        vel: 0.0,
        acc: 0.0,
    };
    for _ in 0..100 {
        assert_eq!(f.update(1e-3, -0.75), rest);
    }
}

#[test]
fn svf_recovers_the_derivatives_of_a_slow_sinusoid() {
    // Signal at 0.1 Hz, filter pole at 50 Hz: omega/w = 0.002, phase lag
    // 3 atan(0.002) = 0.006 rad, so velocity and acceleration are within
    // 1 % of their amplitude after the transient.
    let (amp, f_s, dt) = (0.05, 0.1, 1e-3);
    let om = TAU * f_s;
    let mut f = svf(50.0);
    let (mut ev, mut ea): (f64, f64) = (0.0, 0.0);
    for k in 1..=40_000 {
        let t = k as f64 * dt;
        let d = f.update(dt, amp * (om * t).sin());
        if t > 1.0 {
            ev = ev.max((d.vel - amp * om * (om * t).cos()).abs());
            ea = ea.max((d.acc + amp * om * om * (om * t).sin()).abs());
        }
    }
    let (ev, ea) = (ev / (amp * om), ea / (amp * om * om));
    std::println!("svf sine: relative vel err {ev:.3e}, acc err {ea:.3e}");
    assert!(ev < 0.01, "vel err {ev}");
    assert!(ea < 0.01, "acc err {ea}");
}

#[test]
fn regressor_filter_derivative_is_the_derivative_of_its_value() {
    // x_f' output against central differences of the x_f sequence. FOH
    // makes x_f continuously differentiable, so the central-difference
    // error is O(dt^2): measured 2.5e-4 of the derivative amplitude at
    // dt = 1 ms and 6.4e-5 at 0.5 ms (factor 3.9).
    let sig = |t: f64| 0.8 * (TAU * 1.3 * t).sin() + 0.3 * (TAU * 4.1 * t + 0.4).cos() + 0.2;
    let mut errs = [0.0; 2];
    for (slot, dt) in [1e-3, 5e-4].into_iter().enumerate() {
        let mut f = rf::<1>(8.0);
        let n = (2.0 / dt) as usize;
        let out: Vec<Filtered<f64, 1>> = (0..=n)
            .map(|k| f.update(dt, &[sig(k as f64 * dt)]))
            .collect();
        let scale = out
            .iter()
            .map(|o| o.derivative[0].abs())
            .fold(0.0, f64::max);
        let mut err: f64 = 0.0;
        for k in 1..n {
            let fd = (out[k + 1].value[0] - out[k - 1].value[0]) / (2.0 * dt);
            err = err.max((fd - out[k].derivative[0]).abs());
        }
        errs[slot] = err / scale;
    }
    std::println!("regressor filter: derivative vs central difference {errs:?}");
    assert!(errs[0] < 1e-3, "{errs:?}");
    assert!(errs[1] < errs[0] / 3.0, "{errs:?}");
}

#[test]
fn regressor_filter_satisfies_the_filtered_regression() {
    // p' = phi * beta with p = sin(w t), phi = w cos(w t), beta = 1.5: the
    // filtered derivative of p equals beta times the filtered phi (both
    // sides through the same G), without differentiating p.
    let beta = 1.5;
    let om = TAU * 2.0;
    let dt = 1e-3;
    let mut f = rf::<2>(5.0);
    let mut err: f64 = 0.0;
    for k in 0..4000 {
        let t = k as f64 * dt;
        let o = f.update(dt, &[(om * t).sin(), beta * om * (om * t).cos()]);
        // After the start-up transient (e^{-lambda t} < 1e-13 at 1 s):
        // the filter starts at rest at 0 and phi(0) = beta om != 0.
        if t > 1.0 {
            err = err.max((beta * o.derivative[0] - o.value[1]).abs());
        }
    }
    // Amplitude of G phi: beta om / sqrt(1 + (om/lambda)^2) = 17; the
    // difference is the interpolation error, O(dt^2) (measured 6.2e-4,
    // i.e. 4e-5 of the amplitude).
    std::println!("regressor filter: regression residual {err:.3e}");
    assert!(err < 2e-3, "{err}");
    // Equilibrium reproduced exactly, derivative 0.
    f.reset(&[2.0, -1.0]);
    let o = f.update(dt, &[2.0, -1.0]);
    assert_eq!(o.value, [2.0, -1.0]);
    assert_eq!(o.derivative, [0.0, 0.0]);
}

#[test]
fn regressor_filter_is_the_exact_foh_response() {
    // A ramp x = r t is reproduced exactly by linear interpolation, so the
    // samples equal the continuous response r (t - (1 - e^{-l t})/l).
    let r = 2.0;
    let l = TAU * 3.0;
    let mut f = rf::<1>(3.0);
    let mut t = 0.0;
    for k in 0..3000 {
        let dt = [1e-3, 7e-3, 2e-5, 0.5][k % 4];
        t += dt;
        let o = f.update(dt, &[r * t]);
        let exact = r * (t - (1.0 - (-l * t).exp()) / l);
        let dexact = r * (1.0 - (-l * t).exp());
        assert!((o.value[0] - exact).abs() < 1e-12 * (1.0 + t), "{t}");
        assert!((o.derivative[0] - dexact).abs() < 1e-10, "{t}");
    }
}

#[test]
fn every_filter_holds_on_bad_dt_or_input() {
    let bad_dt = [0.0, -1e-3, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    let bad_u = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    let mut a = lp1(5.0);
    let mut b = lp2(5.0, 0.5);
    let mut c = svf(5.0);
    let mut d = rf::<2>(5.0);
    for k in 0..50 {
        let u = (k as f64 * 0.3).sin();
        a.update(1e-3, u);
        b.update(1e-3, u);
        c.update(1e-3, u);
        d.update(1e-3, &[u, -u]);
    }
    let (a0, b0, c0, d0) = (a, b, c, d);
    for dt in bad_dt {
        assert_eq!(a.update(dt, 1.0), a0.output());
        assert_eq!(b.update(dt, 1.0), b0.output());
        assert_eq!(c.update(dt, 1.0), c0.output());
        assert_eq!(d.update(dt, &[1.0, 1.0]), d0.output());
    }
    for u in bad_u {
        assert_eq!(a.update(1e-3, u), a0.output());
        assert_eq!(b.update(1e-3, u), b0.output());
        assert_eq!(c.update(1e-3, u), c0.output());
        // One bad channel holds all channels.
        assert_eq!(d.update(1e-3, &[0.5, u]), d0.output());
    }
    assert_eq!((a, b, c, d), (a0, b0, c0, d0));
    // reset with a non-finite value is ignored.
    a.reset(f64::NAN);
    b.reset(f64::INFINITY);
    c.reset(f64::NAN);
    d.reset(&[0.0, f64::NAN]);
    assert_eq!((a, b, c, d), (a0, b0, c0, d0));
}

#[test]
fn stable_for_dt_far_beyond_the_time_constant() {
    // dt = 10 tau (tau = 1/w) and far more, with a bounded input |u| <= 1.
    // ZOH/FOH samples are the continuous response to a held/interpolated
    // input bounded by 1, so |y| <= l1 norm of the impulse response: 1 for
    // the first-order filters and the SVF, lp2_l1(0.2) = 3.2 for LowPass2.
    let f_c = 50.0;
    let tau = 1.0 / (TAU * f_c);
    let zeta = 0.2;
    for dt in [10.0 * tau, 1e3 * tau, 1e6, 1e300] {
        let mut a = lp1(f_c);
        let mut b = lp2(f_c, zeta);
        let mut c = svf(f_c);
        let mut d = rf::<1>(f_c);
        for k in 0..10_000 {
            let u = ((k * 7919 % 1000) as f64 / 500.0) - 1.0;
            let ya = a.update(dt, u);
            let yb = b.update(dt, u);
            let yc = c.update(dt, u);
            let yd = d.update(dt, &[u]).value[0];
            assert!(ya.abs() <= 1.0 && yd.abs() <= 1.0);
            assert!(yb.abs() <= lp2_l1(zeta) + 1e-9 && b.rate().is_finite());
            assert!(yc.pos.abs() <= 1.0 + 1e-9 && yc.vel.is_finite() && yc.acc.is_finite());
        }
        for _ in 0..200 {
            a.update(dt, 0.5);
            b.update(dt, 0.5);
            c.update(dt, 0.5);
            d.update(dt, &[0.5]);
        }
        for y in [a.output(), b.output(), c.output().pos, d.output().value[0]] {
            assert!((y - 0.5).abs() < 1e-9, "dt {dt}: {y}");
        }
    }
    // One step far longer than the time constants: the FOH SVF sits on
    // the ramp asymptote, value u1 - 3 (u1 - u0) / (w dt), slope
    // (u1 - u0) / dt, no acceleration.
    let w = TAU * f_c;
    let mut c = svf(f_c);
    let d = c.update(1e6, 2.0);
    assert!((d.pos - (2.0 - 6.0 / (w * 1e6))).abs() < 1e-15, "{d:?}");
    assert!(
        (d.vel - 2.0e-6).abs() < 1e-18 && d.acc.abs() < 1e-18,
        "{d:?}"
    );
}

#[test]
fn hold_gains_are_continuous_at_the_asymptotic_switch() {
    let a0 = StateVariableFilter::<f64>::a0();
    let inv = StateVariableFilter::<f64>::a0_inv();
    assert!((a0 * inv - SMatrix::<f64, 3, 3>::identity()).abs().max() < 1e-15);
    let cap = MAX_TIME_CONSTANTS;
    let below = hold_gains(&a0, &inv, cap, cap);
    let above = hold_gains(&a0, &inv, cap * (1.0 + 1e-12), cap);
    assert!(
        (below.0 - above.0).abs().max() < 1e-11,
        "{:?}",
        below.0 - above.0
    );
    assert!(
        (below.1 - above.1).abs().max() < 1e-11,
        "{:?}",
        below.1 - above.1
    );
    let mut b = lp2(1.0, 0.3);
    b.update(1.0, 0.0);
    let (a0, inv, cap) = (b.a0, b.a0_inv, b.theta_cap);
    assert!((a0 * inv - SMatrix::<f64, 2, 2>::identity()).abs().max() < 1e-15);
    let below = hold_gains(&a0, &inv, cap, cap);
    let above = hold_gains(&a0, &inv, cap * (1.0 + 1e-12), cap);
    assert!((below.0 - above.0).abs().max() < 1e-11);
    // Against the definitions at a moderate theta (scaling and squaring
    // used): e^X = I + X phi_1 and phi_1 = I + X phi_2, with e^X from a
    // plain 80-term Taylor series (||X|| = 4).
    let x = a0 * 2.5;
    let (m1, m2) = hold_gains(&a0, &inv, 2.5, cap);
    let id = SMatrix::<f64, 2, 2>::identity();
    let (mut e, mut term) = (id, id);
    for k in 1..80 {
        term = term * x / k as f64;
        e += term;
    }
    assert!((id + x * m1 / 2.5 - e).abs().max() < 1e-13);
    assert!((id + x * m2 / 2.5 - m1 / 2.5).abs().max() < 1e-13);
}

#[test]
fn discrete_poles_are_inside_the_unit_circle() {
    // The ZOH transition Ad = I + M A0 = e^{theta A0}: its determinant is
    // e^{tr(theta A0)} = e^{-2 zeta theta} (Liouville) and its trace the
    // sum of e^{s_i h}; Jury's conditions |det| < 1, |tr| < 1 + det put
    // both eigenvalues inside the unit circle.
    for zeta in [0.1, 1.0, 3.0] {
        for theta in [1e-3, 0.5, 10.0, 300.0] {
            let mut f = lp2(1.0, zeta);
            let dt = theta / f.w;
            f.update(dt, 0.0);
            let ad = SMatrix::<f64, 2, 2>::identity() + f.m * f.a0;
            let (tr, det) = (ad.trace(), ad.determinant());
            let tr_exact = if zeta < 1.0 {
                let wd = (1.0 - zeta * zeta).sqrt();
                2.0 * (-zeta * theta).exp() * (wd * theta).cos()
            } else if zeta == 1.0 {
                2.0 * (-theta).exp()
            } else {
                let r = (zeta * zeta - 1.0).sqrt();
                (-(zeta - r) * theta).exp() + (-(zeta + r) * theta).exp()
            };
            let det_exact = (-2.0 * zeta * theta).exp();
            assert!(
                det.abs() < 1.0 && tr.abs() < 1.0 + det,
                "zeta {zeta} theta {theta}"
            );
            if theta <= f.theta_cap {
                assert!((det - det_exact).abs() < 1e-12, "zeta {zeta} theta {theta}");
                assert!((tr - tr_exact).abs() < 1e-12, "zeta {zeta} theta {theta}");
            } else {
                // Asymptotic branch: Ad = 0 to within e^{-100}.
                assert!(ad.abs().max() < 1e-15);
            }
        }
    }
}

#[test]
fn f32_filters_have_unit_dc_gain_and_track_the_responses() {
    let mut a = LowPass1::<f32>::new(LowPass1Config { cutoff_hz: 10.0 }).unwrap();
    let mut b = LowPass2::<f32>::new(LowPass2Config {
        natural_freq_hz: 10.0,
        damping: 0.7,
    })
    .unwrap();
    let mut c =
        StateVariableFilter::<f32>::new(StateVariableFilterConfig { pole_hz: 10.0 }).unwrap();
    let mut d = RegressorFilter::<f32, 1>::new(RegressorFilterConfig { cutoff_hz: 10.0 }).unwrap();
    let w = TAU * 10.0;
    for k in 1..=5000 {
        let t = k as f64 * 1e-3;
        a.update(1e-3, 1.0);
        b.update(1e-3, 1.0);
        let o = c.update(1e-3, (t as f32).min(0.2));
        d.update(1e-3, &[1.0]);
        if k <= 200 {
            assert!((a.output() as f64 - (1.0 - (-w * t).exp())).abs() < 1e-5);
            assert!((b.output() as f64 - lp2_step(w, 0.7, t).0).abs() < 1e-5);
            let (y, dy, _) = svf_ramp(w, t);
            assert!((o.pos as f64 - y).abs() < 1e-5, "{t}");
            assert!((o.vel as f64 - dy).abs() < 1e-4, "{t}");
        }
    }
    // In f32 the increment z += M (A0 z + B0 u) stops once it falls below
    // half an ulp: within about eps / (w dt) = 2e-6 of the target here.
    for y in [a.output(), b.output(), d.output().value[0]] {
        assert!((y - 1.0).abs() < 1e-5, "{y}");
    }
    assert!((c.output().pos - 0.2).abs() < 1e-6);
}

proptest! {
    #[test]
    fn first_order_filters_stay_in_the_hull_of_their_inputs(
        steps in proptest::collection::vec(
            (prop_oneof![
                4 => 1e-6f64..10.0,
                1 => Just(f64::NAN),
                1 => Just(-1.0),
                1 => Just(0.0),
                1 => Just(f64::INFINITY),
                1 => Just(1e300),
            ],
            prop_oneof![8 => -100.0f64..100.0, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)]),
            1..200),
        f_c in 0.01f64..1e3,
    ) {
        let mut a = lp1(f_c);
        let mut d = rf::<1>(f_c);
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for (dt, u) in steps {
            if dt.is_finite() && dt > 0.0 && u.is_finite() {
                lo = lo.min(u);
                hi = hi.max(u);
            }
            let ya = a.update(dt, u);
            let o = d.update(dt, &[u]);
            let tol = 1e-12 * hi.abs().max(lo.abs()).max(1.0);
            prop_assert!(ya >= lo - tol && ya <= hi + tol);
            prop_assert!(o.value[0] >= lo - tol && o.value[0] <= hi + tol);
            prop_assert!(o.derivative[0].is_finite());
        }
    }

    #[test]
    fn higher_order_filters_respect_their_l1_bound(
        steps in proptest::collection::vec((1e-7f64..1e3, -1.0f64..1.0), 1..300),
        f_c in 0.01f64..1e3,
        zeta in 0.05f64..100.0,
    ) {
        // |y| <= ||h||_1 max |u| for the continuous response to the held
        // (ZOH) or interpolated (FOH) input, which the samples reproduce.
        let mut b = lp2(f_c, zeta);
        let mut c = svf(f_c);
        let bound = lp2_l1(zeta);
        for (dt, u) in steps {
            let yb = b.update(dt, u);
            let yc = c.update(dt, u);
            prop_assert!(yb.abs() <= bound * (1.0 + 1e-9) && b.rate().is_finite());
            prop_assert!(yc.pos.abs() <= 1.0 + 1e-9);
            prop_assert!(yc.vel.is_finite() && yc.acc.is_finite());
        }
    }
}
