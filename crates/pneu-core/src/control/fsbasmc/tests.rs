extern crate std;
use super::*;
use crate::chamber::{Adiabatic, AdiabaticConfig, Cylinder, CylinderConfig};
use crate::consts::{G, P_ATM, T_REF};
use crate::error::ErrorKind;
use crate::friction::{Piston, PistonConfig, Stribeck, StribeckConfig};
use crate::trajectory::{Poly5, Poly5Config, Trajectory};
use crate::valve::{DirectionalValve, ProportionalValveConfig, SpoolLag};
use core::f64::consts::PI;
use pneu_testkit::refusals;
use pneu_testkit::Lcg64;
use proptest::prelude::*;
use std::println;

type W5 = FourierWeights<f64, 5>;

/// Weights with the constant term `c0` and no harmonics.
fn constant_weights(c0: f64) -> W5 {
    W5 {
        c0,
        cos: SVector::zeros(),
        sin: SVector::zeros(),
    }
}

fn path() -> Poly5<f64> {
    Poly5::new(Poly5Config::vert_paper()).unwrap()
}

/// `W^T q` with the basis computed directly (2H transcendental calls).
fn eval_direct<const H: usize>(w: &FourierWeights<f64, H>, theta: f64) -> f64 {
    let mut v = w.c0;
    for k in 0..H {
        let a = (k + 1) as f64 * theta;
        v += w.cos[k] * a.cos() + w.sin[k] * a.sin();
    }
    v
}

// -----------------------------------------------------------------------
// A third-order test plant with known smooth f and g
// -----------------------------------------------------------------------

/// `y''' = f(t, y', y'') + g(t) u + d(t)` with
/// `f = 30 + 40 sin(w t) - 15 cos(2 w t) - 20 y' - 3 y''`,
/// `g = 150 + 20 cos(w t)`, `d = 0.5 sin(11 t)`, `w = 2 pi / 4 s`.
/// The time parts of f and g lie exactly in the span of the basis; the
/// state part and d do not (they are the `eps` of the H-infinity bound).
/// `unmatched = false` drops both (then `eps = 0`).
struct Toy {
    w: f64,
    unmatched: f64,
}

impl Toy {
    const PERIOD: f64 = 4.0;

    fn new(unmatched: bool) -> Self {
        Self {
            w: 2.0 * PI / Self::PERIOD,
            unmatched: if unmatched { 1.0 } else { 0.0 },
        }
    }
    fn f_time(&self, t: f64) -> f64 {
        30.0 + 40.0 * (self.w * t).sin() - 15.0 * (2.0 * self.w * t).cos()
    }
    fn f(&self, t: f64, x: &[f64; 3]) -> f64 {
        self.f_time(t) - self.unmatched * (20.0 * x[1] + 3.0 * x[2])
    }
    fn g(&self, t: f64) -> f64 {
        150.0 + 20.0 * (self.w * t).cos()
    }
    fn d(&self, t: f64) -> f64 {
        self.unmatched * 0.5 * (11.0 * t).sin()
    }
    fn deriv(&self, t: f64, x: &[f64; 3], u: f64) -> [f64; 3] {
        [x[1], x[2], self.f(t, x) + self.g(t) * u + self.d(t)]
    }
    /// One RK4 step of length `h` from `t` with `u` held.
    fn step(&self, t: f64, x: &mut [f64; 3], u: f64, h: f64) {
        let add = |a: &[f64; 3], k: &[f64; 3], c: f64| {
            [a[0] + c * k[0], a[1] + c * k[1], a[2] + c * k[2]]
        };
        let k1 = self.deriv(t, x, u);
        let k2 = self.deriv(t + h / 2.0, &add(x, &k1, h / 2.0), u);
        let k3 = self.deriv(t + h / 2.0, &add(x, &k2, h / 2.0), u);
        let k4 = self.deriv(t + h, &add(x, &k3, h), u);
        for i in 0..3 {
            x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    /// The coefficients of the time parts (in the basis).
    fn w_f() -> W5 {
        let mut w = constant_weights(30.0);
        w.sin[0] = 40.0;
        w.cos[1] = -15.0;
        w
    }
    fn w_g() -> W5 {
        let mut w = constant_weights(150.0);
        w.cos[0] = 20.0;
        w
    }
}

/// Controller for the toy plant: the paper's surface and rho, neutral 0,
/// wide limits (the law never saturates), exact measured derivatives.
/// The true W_G = [150, 20, 0, ...] lies in the box (floor
/// 5 + sqrt(2) 5 20 = 146.4).
fn toy_config() -> FsbasmcConfig<f64> {
    FsbasmcConfig {
        basis_period_s: Toy::PERIOD,
        eta_f: 200.0,
        eta_g: 100.0,
        w_f_max: 1000.0,
        w_g_initial: 200.0,
        g_min: 5.0,
        g_max: 1000.0,
        w_g_harmonic_max: 20.0,
        derivatives: DerivativeSource::Measured,
        u_neutral: 0.0,
        u_min: -1.0e4,
        u_max: 1.0e4,
        pos_min: -10.0,
        pos_max: 10.0,
        vel_max: 100.0,
        acc_max: 1.0e4,
        ..FsbasmcConfig::vert_paper()
    }
}

fn inside_box<const H: usize>(c: &Fsbasmc<f64, H>) -> bool {
    let cfg = c.config();
    let (f, g) = (c.weights_f(), c.weights_g());
    let fm = cfg.w_f_max;
    let gm = cfg.w_g_harmonic_max;
    f.c0.abs() <= fm
        && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm)
        && g.c0 >= cfg.w_g_floor(H)
        && g.c0 <= cfg.g_max
        && g.cos.iter().chain(g.sin.iter()).all(|x| x.abs() <= gm)
}

fn dist2(a: &W5, b: &W5) -> f64 {
    (a.c0 - b.c0).powi(2) + (a.cos - b.cos).norm_squared() + (a.sin - b.sin).norm_squared()
}

struct HinfRun {
    /// int_0^T s^2 dt.
    int_s2: f64,
    /// 4 rho^2 V(0) + 4 rho^4 int eps^2 dt.
    bound: f64,
    /// min over ticks of V(0) + rho^2 int eps^2 - V(t) - int s^2 / (4 rho^2).
    min_margin: f64,
    /// max over ticks of |V(t) + int s^2 / (2 rho^2) - V(0)| (the energy
    /// balance that holds with equality when eps = 0).
    max_balance: f64,
    v0: f64,
    /// max |s| over the run, over its last second, and max |eps| there.
    s_max: f64,
    s_tail: f64,
    eps_tail: f64,
    final_e: f64,
    min_g_used: f64,
}

/// Runs the toy plant for `t_end` on the VERT path with the controller
/// at period `dt` and the plant in RK4 steps of 0.1 ms, and evaluates both
/// sides of the integrated H-infinity inequality (module docs) with the
/// comparison weights `Toy::w_f()`, `Toy::w_g()`.
fn hinf_run(offset: f64, start_exact: bool, unmatched: bool, dt: f64, t_end: f64) -> HinfRun {
    let toy = Toy::new(unmatched);
    let cfg = toy_config();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    if start_exact {
        c.set_weights(&Toy::w_f(), &Toy::w_g());
    }
    let (wf, wg) = (Toy::w_f(), Toy::w_g());
    let (rho, a1, a2) = (cfg.rho, cfg.a1, cfg.a2);
    let traj = path();
    let sub = (dt / 1.0e-4).round() as usize;
    let h = dt / sub as f64;
    let mut x = [offset, 0.0, 0.0];
    let s_of = |t: f64, x: &[f64; 3]| {
        let r = traj.sample(t);
        (x[2] - r.acc) + a2 * (x[1] - r.vel) + a1 * (x[0] - r.pos)
    };
    let lyap = |c: &Fsbasmc<f64, 5>, s: f64| {
        s * s / 2.0
            + dist2(&c.weights_f(), &wf) / (2.0 * cfg.eta_f)
            + dist2(&c.weights_g(), &wg) / (2.0 * cfg.eta_g)
    };
    let v0 = lyap(&c, s_of(0.0, &x));
    let (mut int_s2, mut int_e2) = (0.0, 0.0);
    let mut run = HinfRun {
        int_s2: 0.0,
        bound: 0.0,
        min_margin: f64::INFINITY,
        max_balance: 0.0,
        v0,
        s_max: 0.0,
        s_tail: 0.0,
        eps_tail: 0.0,
        final_e: 0.0,
        min_g_used: f64::INFINITY,
    };
    let n = (t_end / dt).round() as usize;
    for k in 0..n {
        let t = k as f64 * dt;
        // V(t_k) with the weights at t_k.
        let v = lyap(&c, s_of(t, &x));
        let m = v0 + rho * rho * int_e2 - v - int_s2 / (4.0 * rho * rho);
        run.min_margin = run.min_margin.min(m);
        let r = traj.sample(t);
        let out = c.update(
            &FsbasmcMeasurement {
                pos: x[0],
                vel: x[1],
                acc: x[2],
            },
            &r,
            dt,
        );
        run.max_balance = run
            .max_balance
            .max((v + int_s2 / (2.0 * rho * rho) - v0).abs());
        assert!(out.diag.flags.is_empty(), "{:?}", out.diag.flags);
        assert_eq!(out.diag.u_applied, out.diag.u_law);
        assert!(inside_box(&c));
        run.min_g_used = run.min_g_used.min(out.diag.g_hat);
        let u = out.command;
        for j in 0..sub {
            let tj = t + j as f64 * h;
            let theta = toy.w * tj;
            // The time part of f is represented exactly.
            assert!((toy.f_time(tj) - eval_direct(&wf, theta)).abs() < 1e-9);
            let eps = toy.f(tj, &x) - eval_direct(&wf, theta)
                + (toy.g(tj) - eval_direct(&wg, theta)) * u
                + toy.d(tj);
            let s = s_of(tj, &x);
            int_s2 += s * s * h;
            int_e2 += eps * eps * h;
            run.s_max = run.s_max.max(s.abs());
            if tj >= t_end - 1.0 {
                run.s_tail = run.s_tail.max(s.abs());
                run.eps_tail = run.eps_tail.max(eps.abs());
            }
            toy.step(tj, &mut x, u, h);
        }
    }
    run.int_s2 = int_s2;
    run.bound = 4.0 * rho * rho * v0 + 4.0 * rho.powi(4) * int_e2;
    run.final_e = x[0] - traj.sample(t_end).pos;
    run
}

/// The H-infinity tracking bound (docs/derivations.md, "H-infinity
/// tracking property") holds along
/// simulated runs of the 1 kHz law: in its final form
/// `int s^2 <= 4 rho^2 V(0) + 4 rho^4 int eps^2`, and in the integrated
/// form `V(T) + int s^2 / (4 rho^2) <= V(0) + rho^2 int eps^2` at every
/// tick up to a sampling term. That term exists because the sampled
/// adaptation reacts to `s_k`, one tick late, so a tick can gain about
/// `(s_{k+1} - s_k)^2 / 2`; it is O(dt) and is checked to shrink when the
/// loop runs 4 times faster. The sliding variable decays into a
/// neighbourhood: from exact initial weights into the one the nominal
/// loop gives (`2 rho^2 max |eps|`); from wrong initial weights to less
/// than half its early peak within 12 s (the persistent `eps` keeps the
/// weights from converging to the comparison values, so no sharper
/// claim follows from the theory). Weights stay in their box and `g_hat`
/// above `g_min` at every tick (asserted inside `hinf_run`).
#[test]
fn hinf_tracking_bound_holds_on_a_third_order_plant() {
    let rho = toy_config().rho;
    // (a) exact initial weights and a 5 mm initial error: V(0) = s(0)^2/2.
    // (b) the paper's kind of start: W_F = 0, W_G = [200, 0, ...].
    for (name, offset, exact) in [("exact start", 5.0e-3, true), ("wrong start", 0.0, false)] {
        let r = hinf_run(offset, exact, true, 1.0e-3, 4.0);
        let fast = hinf_run(offset, exact, true, 2.5e-4, 4.0);
        let long = hinf_run(offset, exact, true, 1.0e-3, 12.0);
        println!(
            "{name}: 4 s: int s^2 = {:.4e} <= bound {:.4e} (ratio {:.4}), V(0) = {:.4e}, \
                 min margin {:.3e} (1 kHz) {:.3e} (4 kHz), max |s| {:.4}, tail |s| {:.4} vs \
                 2 rho^2 tail |eps| {:.4}; 12 s: ratio {:.4}, tail |s| {:.4}, final e {:.3e} m; \
                 min g_hat {:.2}",
            r.int_s2,
            r.bound,
            r.int_s2 / r.bound,
            r.v0,
            r.min_margin,
            fast.min_margin,
            r.s_max,
            r.s_tail,
            2.0 * rho * rho * r.eps_tail,
            long.int_s2 / long.bound,
            long.s_tail,
            long.final_e,
            r.min_g_used.min(long.min_g_used)
        );
        for run in [&r, &long] {
            assert!(run.int_s2 <= run.bound, "{name}");
            assert!(
                run.min_margin >= -1.0e-4 * run.v0,
                "{name}: {}",
                run.min_margin
            );
            assert!(run.min_g_used >= toy_config().g_min);
        }
        // The sampling term shrinks with the period (first order or better).
        assert!(
            fast.min_margin.min(0.0) >= 0.5 * r.min_margin.min(0.0),
            "{name}: {} vs {}",
            fast.min_margin,
            r.min_margin
        );
        if exact {
            assert!(r.s_tail <= 2.0 * rho * rho * r.eps_tail, "{name}");
        }
        assert!(long.s_tail <= 0.5 * r.s_max, "{name}");
        assert!(long.final_e.abs() < 1.0e-3, "{name}: {}", long.final_e);
    }
}

/// With `eps = 0` (f and g exactly in the span of the basis, no
/// disturbance) the derivation gives `V' = -s^2 / (2 rho^2)` exactly: the
/// adaptive laws cancel every cross term. Integrated, `V(T) + int s^2 /
/// (2 rho^2) = V(0)` at every T, up to the sampling of the law, which
/// shrinks with the period. Any other adaptive law (wrong sign, wrong
/// regressor, missing u) leaves the cross terms and breaks the balance
/// by far more.
#[test]
fn lyapunov_energy_balances_when_eps_is_zero() {
    for (offset, exact) in [(5.0e-3, true), (5.0e-3, false), (0.0, false)] {
        let r = hinf_run(offset, exact, false, 1.0e-3, 4.0);
        let fast = hinf_run(offset, exact, false, 2.5e-4, 4.0);
        println!(
            "offset {offset}, exact start {exact}: V(0) = {:.4e}, int s^2 = {:.3e}, \
                 max |V + int s^2/(2 rho^2) - V(0)| / V(0) = {:.2e} at 1 kHz, {:.2e} at 4 kHz",
            r.v0,
            r.int_s2,
            r.max_balance / r.v0,
            fast.max_balance / fast.v0,
        );
        assert!(r.max_balance <= 2.0e-2 * r.v0, "{}", r.max_balance / r.v0);
        assert!(fast.max_balance <= 0.5 * r.max_balance);
        // Something happened: s was not zero.
        assert!(r.int_s2 > 0.0);
    }
}

// -----------------------------------------------------------------------
// Helpers shared by the remaining tests
// -----------------------------------------------------------------------

/// The same config in another float type.
fn cfg_as<T: Real>(c: &FsbasmcConfig<f64>) -> FsbasmcConfig<T> {
    let t = T::of;
    FsbasmcConfig {
        a1: t(c.a1),
        a2: t(c.a2),
        rho: t(c.rho),
        basis_period_s: t(c.basis_period_s),
        eta_f: t(c.eta_f),
        eta_g: t(c.eta_g),
        leakage: t(c.leakage),
        w_f_initial: t(c.w_f_initial),
        w_f_max: t(c.w_f_max),
        w_g_initial: t(c.w_g_initial),
        g_min: t(c.g_min),
        g_max: t(c.g_max),
        w_g_harmonic_max: t(c.w_g_harmonic_max),
        freeze_when_saturated: c.freeze_when_saturated,
        derivatives: c.derivatives,
        filter: StateVariableFilterConfig {
            pole_hz: t(c.filter.pole_hz),
        },
        u_neutral: t(c.u_neutral),
        u_min: t(c.u_min),
        u_max: t(c.u_max),
        pos_min: t(c.pos_min),
        pos_max: t(c.pos_max),
        vel_max: t(c.vel_max),
        acc_max: t(c.acc_max),
        fault: c.fault,
    }
}

fn in_box<T: Real, const H: usize>(c: &Fsbasmc<T, H>) -> bool {
    let cfg = c.config();
    let (f, g) = (c.weights_f(), c.weights_g());
    let (fm, gm) = (cfg.w_f_max, cfg.w_g_harmonic_max);
    f.c0.abs() <= fm
        && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm)
        && g.c0 >= cfg.w_g_floor(H)
        && g.c0 <= cfg.g_max
        && g.cos.iter().chain(g.sin.iter()).all(|x| x.abs() <= gm)
}

fn meas(pos: f64, vel: f64, acc: f64) -> FsbasmcMeasurement<f64> {
    FsbasmcMeasurement { pos, vel, acc }
}

fn refs(pos: f64, vel: f64, acc: f64, jerk: f64) -> FsbasmcReference<f64> {
    RefSample {
        pos,
        vel,
        acc,
        jerk,
    }
}

/// VERT config with measured derivatives (no filter state), used
/// where a test needs two controllers to compute identical laws.
fn measured_config() -> FsbasmcConfig<f64> {
    FsbasmcConfig {
        derivatives: DerivativeSource::Measured,
        ..FsbasmcConfig::vert_paper()
    }
}

/// Drives `c` with a fixed offset from a moving reference for `n` ticks.
fn warm_up(c: &mut Fsbasmc<f64, 5>, n: usize) -> FsbasmcOutput<f64> {
    let traj = path();
    let mut out = None;
    for k in 0..n {
        let r = traj.sample(0.5 + k as f64 * 1.0e-3);
        out = Some(c.update(
            &meas(r.pos + 1.0e-3, r.vel + 0.01, r.acc - 0.05),
            &r,
            1.0e-3,
        ));
    }
    out.unwrap()
}

// -----------------------------------------------------------------------
// Configuration
// -----------------------------------------------------------------------

#[test]
fn config_validation_names_the_field() {
    let ok = FsbasmcConfig::<f64>::vert_paper();
    assert!(Fsbasmc::<f64, 5>::new(ok).is_ok());
    let err = |c: FsbasmcConfig<f64>| Fsbasmc::<f64, 5>::new(c).unwrap_err();
    refusals! { ok, |c| (|c, field, kind| assert_eq!(err(c), ConfigError::new(field, kind), "{field}"));
        c.a1 = 0.0 => "a1", ErrorKind::NotPositive;
        c.a2 = -1.0 => "a2", ErrorKind::NotPositive;
        c.rho = f64::NAN => "rho", ErrorKind::NotFinite;
        c.rho = 1e-200 => "rho", ErrorKind::NotFinite;
        c.basis_period_s = 0.0 => "basis_period_s", ErrorKind::NotPositive;
        c.eta_f = -1.0 => "eta_f", ErrorKind::Negative;
        c.leakage = f64::INFINITY => "leakage", ErrorKind::NotFinite;
        c.w_f_initial = 2.0e4 => "w_f_initial", ErrorKind::OutOfRange;
        c.g_min = 0.0 => "g_min", ErrorKind::NotPositive;
        // 15 + sqrt(2) 5 0.5 = 18.54 > 18.
        c.w_g_initial = 18.0 => "w_g_initial", ErrorKind::OutOfRange;
        { c.g_max = 18.0; c.w_g_initial = 18.0 } => "g_max", ErrorKind::OutOfRange;
        c.u_neutral = 11.0 => "u_neutral", ErrorKind::OutOfRange;
        c.vel_max = 0.0 => "vel_max", ErrorKind::NotPositive;
        // (2H + 1) w_f_max / g_min would leave no headroom below overflow.
        c.w_f_max = 1.0e308 => "w_f_max", ErrorKind::OutOfRange;
    }
    let e = err(FsbasmcConfig {
        filter: StateVariableFilterConfig { pole_hz: -1.0 },
        ..ok
    });
    assert!(e.is_at("filter.pole_hz"), "{e}");
    let e = err(FsbasmcConfig {
        fault: FaultConfig {
            latch_after: 0,
            recovery_ticks: 1,
        },
        ..ok
    });
    assert_eq!(e.field, "fault.latch_after");
    let e = err(FsbasmcConfig { u_min: 11.0, ..ok });
    assert_eq!(e, ConfigError::new("u_min", ErrorKind::BoundsReversed));
    // The floor depends on H: with no harmonics 18 is admissible.
    assert!(Fsbasmc::<f64, 0>::new(FsbasmcConfig {
        w_g_initial: 18.0,
        ..ok
    })
    .is_ok());
}

/// The preset carries the paper's surface, rho and initial weights
/// (W_G(0) = 20000 mm/s^3/V = 20 m/s^3/V).
#[test]
fn vert_paper_preset_starts_from_the_papers_weights() {
    let c = Fsbasmc::<f64, 5>::new(FsbasmcConfig::vert_paper()).unwrap();
    let cfg = c.config();
    assert_eq!((cfg.a1, cfg.a2, cfg.rho), (40.0, 5.0, 0.2));
    let (f, g) = (c.weights_f(), c.weights_g());
    assert_eq!(f.norm(), 0.0);
    assert_eq!(g.c0, 20.0);
    assert_eq!(g.cos.norm() + g.sin.norm(), 0.0);
    assert_eq!(c.phase(), 0.0);
    assert_eq!(c.fault_guard().last_command(), [cfg.u_neutral]);
}

// -----------------------------------------------------------------------
// Basis, phase, law and adaptation step
// -----------------------------------------------------------------------

/// The angle-addition recurrence against 2H direct calls: the error of
/// harmonic k stays within a few ulps times k (f64, H = 32) and within
/// the same in f32 (H = 16, against f64 references).
#[test]
fn recurrence_matches_direct_harmonics() {
    let mut worst64 = 0.0f64;
    let mut worst32 = 0.0f64;
    for i in 0..4000 {
        let theta = i as f64 * (2.0 * PI / 4000.0) + 1.0e-3;
        let b = FourierBasis::<f64, 32>::at(theta);
        for k in 0..32 {
            let a = (k + 1) as f64 * theta;
            let err = (b.cos[k] - a.cos()).abs().max((b.sin[k] - a.sin()).abs());
            worst64 = worst64.max(err / ((k + 1) as f64 * f64::EPSILON));
        }
        let b32 = FourierBasis::<f32, 16>::at(theta as f32);
        let t32 = (theta as f32) as f64;
        for k in 0..16 {
            let a = (k + 1) as f64 * t32;
            let err = (b32.cos[k] as f64 - a.cos())
                .abs()
                .max((b32.sin[k] as f64 - a.sin()).abs());
            worst32 = worst32.max(err / ((k + 1) as f64 * f32::EPSILON as f64));
        }
    }
    println!("recurrence error: f64 {worst64:.2} k eps, f32 {worst32:.2} k eps");
    assert!(worst64 <= 6.0, "{worst64}");
    assert!(worst32 <= 6.0, "{worst32}");
    let w = FourierWeights::<f64, 3> {
        c0: 1.0,
        cos: SVector::from([0.5, -0.25, 2.0]),
        sin: SVector::from([1.5, 0.75, -1.0]),
    };
    let theta = 2.3;
    assert!((w.eval(&FourierBasis::at(theta)) - eval_direct(&w, theta)).abs() < 1e-14);
    assert!(FourierBasis::<f64, 2>::at(f64::NAN).cos[1].is_nan());
}

/// The phase advances by w dt per good tick from 0 at the first tick,
/// stays in [0, 2 pi) and within a few ulps of the exact phase over a
/// million ticks (compensated sum), in f64 and f32; huge finite periods
/// keep it in range, a period whose phase step overflows is a bad
/// period.
#[test]
fn phase_is_wrapped_and_accurate() {
    let mut c = Fsbasmc::<f64, 5>::new(FsbasmcConfig::vert_paper()).unwrap();
    let step = c.omega * 1.0e-3;
    let n = 1_000_000u64;
    for _ in 0..n {
        (c.phase, c.phase_comp) = c.advance(step);
        assert!(c.phase >= 0.0 && c.phase < 2.0 * PI);
    }
    // Distance on the circle (0 and 2 pi are the same phase).
    let circ = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(2.0 * PI);
        d.min(2.0 * PI - d)
    };
    let exact = (n as f64 * step).rem_euclid(2.0 * PI);
    println!(
        "f64 phase error after 1e6 ticks: {:.2e} rad",
        circ(c.phase, exact)
    );
    assert!(circ(c.phase, exact) < 1.0e-13);
    let mut c32 = Fsbasmc::<f32, 5>::new(cfg_as(&FsbasmcConfig::vert_paper())).unwrap();
    let step32 = c32.omega * 1.0e-3;
    for _ in 0..n {
        (c32.phase, c32.phase_comp) = c32.advance(step32);
        assert!(c32.phase >= 0.0 && c32.phase < 2.0 * core::f32::consts::PI);
    }
    // One turn is the f32 value of 2 pi (a 1.7e-7 rad shorter cycle).
    let tau32 = core::f32::consts::TAU as f64;
    let exact32 = (n as f64 * step32 as f64).rem_euclid(tau32);
    println!(
        "f32 phase error after 1e6 ticks: {:.2e} rad",
        circ(c32.phase as f64, exact32)
    );
    assert!(circ(c32.phase as f64, exact32) < 2.0e-6);
    // Through update: first tick at phase 0, then + w dt.
    let mut c = Fsbasmc::<f64, 5>::new(measured_config()).unwrap();
    let r = refs(0.1, 0.0, 0.0, 0.0);
    assert_eq!(c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e-3).diag.phase, 0.0);
    let p = c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e-3).diag.phase;
    assert!((p - c.omega * 1.0e-3).abs() < 1e-15);
    let huge = c.update(&meas(0.1, 0.0, 0.0), &r, 1.0e300);
    assert!(huge.diag.flags.is_empty());
    assert!(c.phase() >= 0.0 && c.phase() < 2.0 * PI);
    let overflow = c.update(&meas(0.1, 0.0, 0.0), &r, f64::MAX);
    assert!(overflow.diag.flags.contains(FaultFlags::BAD_PERIOD));
}

/// One tick recomputed from the documented formulas: the sliding
/// variable, each term of eq. 20 (with the W_F adapted first), and the
/// Euler steps `W_F += dt eta_F q s`, `W_G += dt eta_G q s u`.
#[test]
fn law_and_adaptation_step_match_the_formulas() {
    let cfg = toy_config();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let wf = W5 {
        c0: 3.0,
        cos: SVector::from([1.0, -2.0, 0.5, 0.25, -0.125]),
        sin: SVector::from([-1.5, 0.75, 2.0, -0.5, 1.0]),
    };
    let wg = W5 {
        c0: 170.0,
        cos: SVector::from([3.0, -1.0, 0.5, 2.0, -4.0]),
        sin: SVector::from([1.0, 2.0, -3.0, 0.5, 1.5]),
    };
    c.set_weights(&wf, &wg);
    assert_eq!(c.weights_f(), wf);
    assert_eq!(c.weights_g(), wg);
    // Zero error leaves the weights alone (s = 0) and moves the phase.
    let dt = 1.0e-3;
    let rest = refs(0.1, 0.05, 0.3, 1.5);
    for _ in 0..137 {
        c.update(&meas(0.1, 0.05, 0.3), &rest, dt);
    }
    assert_eq!(c.weights_f(), wf);
    assert_eq!(c.weights_g(), wg);
    let (e, ed, edd) = (2.0e-3, 0.01, -0.2);
    let out = c.update(&meas(0.1 + e, 0.05 + ed, 0.3 + edd), &rest, dt);
    let d = out.diag;
    let theta = (137.0 * c.omega * dt).rem_euclid(2.0 * PI);
    assert!((d.phase - theta).abs() < 1e-12);
    let s = edd + cfg.a2 * ed + cfg.a1 * e;
    assert!((d.s - s).abs() < 1e-12 && (d.e - e).abs() < 1e-15);
    assert!((d.e_dot - ed).abs() < 1e-15 && (d.e_ddot - edd).abs() < 1e-15);
    // q directly.
    let q = |k: usize, sin: bool| {
        let a = (k + 1) as f64 * theta;
        if sin {
            a.sin()
        } else {
            a.cos()
        }
    };
    let wf_new = c.weights_f();
    assert!((wf_new.c0 - (wf.c0 + dt * cfg.eta_f * s)).abs() < 1e-12);
    for k in 0..5 {
        assert!((wf_new.cos[k] - (wf.cos[k] + dt * cfg.eta_f * q(k, false) * s)).abs() < 1e-12);
        assert!((wf_new.sin[k] - (wf.sin[k] + dt * cfg.eta_f * q(k, true) * s)).abs() < 1e-12);
    }
    let f_hat = eval_direct(&wf_new, theta);
    let g_hat = eval_direct(&wg, theta);
    assert!((d.f_hat - f_hat).abs() < 1e-10 && (d.g_hat - g_hat).abs() < 1e-10);
    assert_eq!(d.g_used, d.g_hat);
    let k = 1.0 / (2.0 * cfg.rho * cfg.rho);
    let terms = [
        (d.u_f, -f_hat / g_hat),
        (d.u_e_dot, -cfg.a1 * ed / g_hat),
        (d.u_e_ddot, -cfg.a2 * edd / g_hat),
        (d.u_jerk, rest.jerk / g_hat),
        (d.u_robust, -s * k / g_hat),
    ];
    for (got, want) in terms {
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
    }
    let u = (-f_hat - cfg.a1 * ed - cfg.a2 * edd + rest.jerk - s * k) / g_hat;
    assert!((d.u_law - u).abs() < 1e-12);
    assert_eq!(d.u_applied, d.u_law);
    assert_eq!(out.command, cfg.u_neutral + d.u_law);
    let wg_new = c.weights_g();
    let ds = dt * cfg.eta_g * s * d.u_applied;
    assert!((wg_new.c0 - (wg.c0 + ds)).abs() < 1e-12);
    for k in 0..5 {
        assert!((wg_new.cos[k] - (wg.cos[k] + ds * q(k, false))).abs() < 1e-12);
        assert!((wg_new.sin[k] - (wg.sin[k] + ds * q(k, true))).abs() < 1e-12);
    }
    assert!((d.w_f_norm - wf_new.norm()).abs() < 1e-12);
    assert!((d.w_g_norm - wg_new.norm()).abs() < 1e-12);
    assert!(!d.gain_guard && !d.w_f_projection && !d.w_g_projection && !d.adaptation_frozen);
}

/// The fused adaptation step is `adapt::Projection`'s discrete law with
/// `Gamma = eta I` and `tau = q k - (sigma / eta) (W - W_0)`: both are
/// run side by side on a pseudo-random sequence that also drives
/// components into their bounds and back; estimates agree to rounding,
/// and the bound flags agree.
#[test]
fn adaptation_step_equals_adapt_projection() {
    use crate::adapt::{Projection, ProjectionConfig};
    const H: usize = 4;
    let (eta, sigma, dt) = (50.0, 0.7, 1.0e-3);
    let (lo, hi, hm, init) = (2.0, 9.0, 0.3, 4.0);
    let mut w = Weights::<f64, H>::new((lo, hi), hm, init);
    let mut p0 = Projection::new(ProjectionConfig::diagonal([eta], [lo], [hi], [init])).unwrap();
    let hcfg = ProjectionConfig::diagonal([eta; H], [-hm; H], [hm; H], [0.0; H]);
    let (mut pc, mut ps) = (
        Projection::new(hcfg).unwrap(),
        Projection::new(hcfg).unwrap(),
    );
    let mut rng = Lcg64::mmix(7);
    let mut rnd = || rng.next_signed();
    let (mut flagged, mut pushed) = (0, 0);
    for i in 0..20_000 {
        let basis = FourierBasis::<f64, H>::at(3.0 * rnd() + 3.0);
        // Long pushes in one direction alternate with noise.
        let k = match (i / 1000) % 4 {
            0 | 2 => 2.0 * rnd(),
            1 => 20.0 + rnd(),
            _ => -20.0 + rnd(),
        };
        let step = w.adapt(&basis, eta, k, sigma, dt);
        let leak = sigma / eta;
        let t0 = p0.update(&SVector::from([k - leak * (p0.estimate()[0] - init)]), dt);
        let tc = pc.update(&(basis.cos * k - pc.estimate() * leak), dt);
        let ts = ps.update(&(basis.sin * k - ps.estimate() * leak), dt);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
        assert!(
            close(w.w.c0, p0.estimate()[0]),
            "{i}: {} vs {}",
            w.w.c0,
            p0.estimate()[0]
        );
        for j in 0..H {
            assert!(close(w.w.cos[j], pc.estimate()[j]), "{i} cos {j}");
            assert!(close(w.w.sin[j], ps.estimate()[j]), "{i} sin {j}");
        }
        let any = t0.active[0] || tc.active.iter().chain(ts.active.iter()).any(|&a| a);
        assert_eq!(step.any_active, any, "{i}");
        flagged += step.any_active as usize;
        pushed += step.c0_active_low as usize;
        // Resynchronise rounding so the comparison stays step by step.
        p0.set_estimate(&SVector::from([w.w.c0]));
        pc.set_estimate(&w.w.cos);
        ps.set_estimate(&w.w.sin);
    }
    println!("bounds acted on {flagged} of 20000 steps ({pushed} at the lower bound of c0)");
    assert!(flagged > 2000 && flagged < 18_000 && pushed > 100);
}

/// With s = 0 the leakage alone acts: `W - W_0` shrinks by exactly
/// `1 - sigma dt` per tick (W_0 = the initial weights).
#[test]
fn leakage_pulls_the_weights_back_geometrically() {
    let sigma = 2.0;
    let cfg = FsbasmcConfig {
        leakage: sigma,
        ..toy_config()
    };
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let mut wf = Toy::w_f();
    wf.cos[4] = -7.0;
    let wg = Toy::w_g();
    c.set_weights(&wf, &wg);
    let dt = 1.0e-3;
    let r = refs(0.1, 0.0, 0.0, 0.0);
    let n = 500;
    for _ in 0..n {
        let out = c.update(&meas(0.1, 0.0, 0.0), &r, dt);
        assert_eq!(out.diag.s, 0.0);
    }
    let a = (1.0 - sigma * dt).powi(n);
    let (f, g) = (c.weights_f(), c.weights_g());
    assert!((f.c0 - a * wf.c0).abs() < 1e-9);
    assert!((f.sin[0] - a * wf.sin[0]).abs() < 1e-9);
    assert!((f.cos[4] - a * wf.cos[4]).abs() < 1e-9);
    assert!((g.c0 - (cfg.w_g_initial + a * (wg.c0 - cfg.w_g_initial))).abs() < 1e-9);
    assert!((g.cos[0] - a * wg.cos[0]).abs() < 1e-9);
}

/// The gain guard: an aggressive W_G adaptation that drives g_hat down
/// stops at the box, g_hat never goes below g_min, and the flag says
/// so; weights set far outside are clamped into the box.
#[test]
fn gain_guard_keeps_g_hat_above_g_min() {
    let cfg = FsbasmcConfig {
        eta_g: 1.0e6,
        w_g_harmonic_max: 1.0,
        ..toy_config()
    };
    let floor = cfg.w_g_floor(5);
    let toy = Toy::new(true);
    let traj = path();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let mut x = [0.0, 0.0, 0.0];
    let (dt, sub) = (1.0e-3, 10);
    let (mut guard_ticks, mut min_g) = (0, f64::INFINITY);
    for k in 0..4000 {
        let t = k as f64 * dt;
        let out = c.update(&meas(x[0], x[1], x[2]), &traj.sample(t), dt);
        assert!(out.diag.g_hat >= cfg.g_min - 1e-9, "{}", out.diag.g_hat);
        assert!(out.diag.g_used >= cfg.g_min);
        assert!(in_box(&c));
        min_g = min_g.min(out.diag.g_hat);
        if out.diag.gain_guard {
            guard_ticks += 1;
            assert!(c.weights_g().c0 <= floor);
        }
        for j in 0..sub {
            toy.step(
                t + j as f64 * dt / sub as f64,
                &mut x,
                out.command,
                dt / sub as f64,
            );
        }
    }
    println!("gain guard active on {guard_ticks} ticks, min g_hat {min_g:.3} (floor of W_G,0 {floor:.3})");
    assert!(guard_ticks > 0);
    let mut low = c.weights_g();
    low.c0 = -1.0e9;
    low.cos[0] = 1.0e9;
    c.set_weights(&c.weights_f(), &low);
    assert_eq!(c.weights_g().c0, floor);
    assert_eq!(c.weights_g().cos[0], cfg.w_g_harmonic_max);
}

/// Saturation: the command is clipped to the valve range and flagged;
/// with `freeze_when_saturated` the weights do not move on such ticks,
/// without it they do.
#[test]
fn saturation_is_clipped_and_optionally_freezes_the_adaptation() {
    for freeze in [true, false] {
        let cfg = FsbasmcConfig {
            freeze_when_saturated: freeze,
            ..measured_config()
        };
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        let before = (c.weights_f(), c.weights_g());
        // 40 cm below the reference and falling: the law asks for far
        // more than +5 V.
        let out = c.update(&meas(0.05, -0.5, 0.0), &refs(0.45, 0.0, 0.0, 0.0), 1.0e-3);
        assert!(out.diag.u_law > 5.0);
        assert_eq!(out.command, cfg.u_max);
        assert_eq!(out.diag.u_applied, cfg.u_max - cfg.u_neutral);
        assert!(out.diag.flags.contains(FaultFlags::SATURATED));
        assert_eq!(out.diag.adaptation_frozen, freeze);
        assert_eq!((c.weights_f(), c.weights_g()) == before, freeze);
    }
}

// -----------------------------------------------------------------------
// Faults, retuning, reset
// -----------------------------------------------------------------------

/// Bad ticks (NaN, inf, out of range, dt = 0 / NaN / negative / inf)
/// change no state, hold the last command, latch to the neutral valve on
/// the third in a row, and the command ramps back to the law without a
/// jump.
#[test]
fn bad_ticks_change_no_state_and_recover_without_a_jump() {
    let cfg = measured_config();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let last = warm_up(&mut c, 40).command;
    assert!((last - cfg.u_neutral).abs() > 0.05, "{last}");
    let snap = c;
    let r = refs(0.2, 0.1, 0.0, 0.0);
    let good = meas(0.201, 0.1, 0.0);
    let nan = f64::NAN;
    let bad: [(
        FsbasmcMeasurement<f64>,
        FsbasmcReference<f64>,
        f64,
        FaultFlags,
    ); 10] = [
        (meas(nan, 0.1, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
        (good, r, 0.0, FaultFlags::BAD_PERIOD),
        (good, r, nan, FaultFlags::BAD_PERIOD),
        (good, r, -1e-3, FaultFlags::BAD_PERIOD),
        (good, r, f64::INFINITY, FaultFlags::BAD_PERIOD),
        (meas(0.9, 0.1, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
        (meas(0.2, nan, 0.0), r, 1e-3, FaultFlags::BAD_MEASUREMENT),
        (
            meas(0.2, 0.1, f64::INFINITY),
            r,
            1e-3,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            meas(0.2, 0.1, 0.0),
            refs(0.2, 0.1, 0.0, nan),
            1e-3,
            FaultFlags::BAD_REFERENCE,
        ),
        (
            meas(0.2, 0.1, 0.0),
            refs(f64::INFINITY, 0.1, 0.0, 0.0),
            1e-3,
            FaultFlags::BAD_REFERENCE,
        ),
    ];
    for (i, (m, rr, dt, cause)) in bad.iter().enumerate() {
        let out = c.update(m, rr, *dt);
        assert!(
            out.diag.flags.contains(FaultFlags::BAD_INPUT | *cause),
            "{i}"
        );
        if i < 2 {
            assert_eq!(out.command, last, "{i}");
            assert!(!out.diag.flags.contains(FaultFlags::LATCHED));
        } else {
            assert_eq!(out.command, cfg.u_neutral, "{i}");
            assert!(out.diag.flags.contains(FaultFlags::LATCHED));
        }
        assert_eq!(out.diag.u_law, 0.0);
        assert_eq!(c.weights_f(), snap.weights_f());
        assert_eq!(c.weights_g(), snap.weights_g());
        assert_eq!(c.phase(), snap.phase());
        assert_eq!(c.svf, snap.svf);
    }
    // A finite reference so far away that the law overflows: a bad tick
    // (NONFINITE_COMMAND) that changes no state either.
    let huge = c.update(&good, &refs(1.0e308, 0.1, 0.0, 0.0), 1e-3);
    assert!(huge
        .diag
        .flags
        .contains(FaultFlags::BAD_INPUT | FaultFlags::NONFINITE_COMMAND));
    assert_eq!(huge.command, cfg.u_neutral);
    assert_eq!(
        (c.svf, c.phase(), c.weights_f()),
        (snap.svf, snap.phase(), snap.weights_f())
    );
    // Recovery: the first good tick computes the same law as a
    // controller that never saw the fault; the command ramps from the
    // neutral to the law over `recovery_ticks` ticks (FaultGuard: the
    // fraction k/n of the way), so it never jumps.
    let mut twin = snap;
    let want = twin.update(&good, &r, 1e-3);
    let n = cfg.fault.recovery_ticks as usize;
    let (lo, hi) = (cfg.u_min - cfg.u_neutral, cfg.u_max - cfg.u_neutral);
    let mut prev = cfg.u_neutral;
    for k in 1..=n + 1 {
        let out = c.update(&good, &r, 1e-3);
        if k == 1 {
            assert_eq!(out.diag.u_law, want.diag.u_law);
        }
        let law = out.diag.u_law.clamp(lo, hi);
        if k <= n {
            assert!(out.diag.flags.contains(FaultFlags::RECOVERING));
            let ramp = cfg.u_neutral + law * (k as f64 / n as f64);
            assert!(
                (out.command - ramp).abs() < 1e-12,
                "{k}: {} vs {ramp}",
                out.command
            );
            assert!((out.command - prev).abs() <= 1.5 * hi / n as f64, "{k}");
        } else {
            assert!(!out.diag.flags.contains(FaultFlags::RECOVERING));
            assert_eq!(out.command, cfg.u_neutral + law);
        }
        prev = out.command;
    }
}

/// With the position filter, a single bad sample is bridged (the filter
/// keeps its memory), while after a latched fault the filter restarts
/// at the next good sample (zero derivative estimates).
#[test]
fn derivative_filter_restarts_only_after_a_latched_fault() {
    let cfg = FsbasmcConfig::<f64>::vert_paper();
    let traj = path();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let mut k = 0;
    let mut tick = |c: &mut Fsbasmc<f64, 5>, bad: bool| {
        let t = 0.5 + k as f64 * 1e-3;
        k += 1;
        let r = traj.sample(t);
        // 1 mm/s slower than the path: e' = -1e-3 m/s.
        let y = r.pos - 1.0e-3 * t;
        c.update(
            &meas(if bad { f64::NAN } else { y }, f64::NAN, f64::NAN),
            &r,
            1e-3,
        )
    };
    let mut out = tick(&mut c, false);
    for _ in 0..300 {
        out = tick(&mut c, false);
    }
    assert!((out.diag.e_dot + 1.0e-3).abs() < 1e-5, "{}", out.diag.e_dot);
    tick(&mut c, true);
    let bridged = tick(&mut c, false);
    assert!(bridged.diag.e_dot < -0.5e-3, "{}", bridged.diag.e_dot);
    for _ in 0..3 {
        tick(&mut c, true);
    }
    assert!(c.fault_guard().is_latched());
    let restarted = tick(&mut c, false);
    assert_eq!((restarted.diag.e_dot, restarted.diag.e_ddot), (0.0, 0.0));
    // A law that overflows (a reference 1e308 m away) restores the filter
    // to its state before the sample.
    let before = c;
    let r = traj.sample(1.0);
    let out = c.update(
        &meas(r.pos, f64::NAN, f64::NAN),
        &refs(1.0e308, 0.0, 0.0, 0.0),
        1e-3,
    );
    assert!(out.diag.flags.contains(FaultFlags::NONFINITE_COMMAND));
    assert_eq!(c.svf, before.svf);
    assert_eq!(
        (c.phase(), c.weights_f(), c.weights_g()),
        (before.phase(), before.weights_f(), before.weights_g())
    );
}

/// set_config keeps weights, phase and filter: retuning rho changes the
/// next command by exactly the change of the robust term; retuning
/// eta_F by exactly the change of this tick's semi-implicit W_F step;
/// an invalid config is refused and changes nothing; narrower boxes
/// clamp the weights.
#[test]
fn retuning_is_bumpless() {
    let cfg = measured_config();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    warm_up(&mut c, 300);
    let (m, r, dt) = (meas(0.101, 0.02, 0.1), refs(0.1, 0.03, 0.0, 0.5), 1e-3);
    let mut base = c;
    let o0 = base.update(&m, &r, dt);
    // rho
    let mut b = c;
    b.set_config(FsbasmcConfig { rho: 0.3, ..cfg }).unwrap();
    assert_eq!(
        (b.weights_f(), b.weights_g(), b.phase()),
        (c.weights_f(), c.weights_g(), c.phase())
    );
    let o1 = b.update(&m, &r, dt);
    assert!((o1.diag.u_robust - o0.diag.u_robust * (0.04 / 0.09)).abs() < 1e-12);
    assert_eq!(
        (o1.diag.u_f, o1.diag.u_e_dot, o1.diag.u_jerk),
        (o0.diag.u_f, o0.diag.u_e_dot, o0.diag.u_jerk)
    );
    assert!(((o1.command - o0.command) - (o1.diag.u_robust - o0.diag.u_robust)).abs() < 1e-12);
    // eta_F: f_hat differs by dt (eta' - eta) |q|^2 s, |q|^2 = 1 + H.
    let mut b = c;
    b.set_config(FsbasmcConfig {
        eta_f: 2.0 * cfg.eta_f,
        ..cfg
    })
    .unwrap();
    let o2 = b.update(&m, &r, dt);
    let df = dt * cfg.eta_f * 6.0 * o0.diag.s;
    assert!(
        ((o2.diag.f_hat - o0.diag.f_hat) - df).abs() < 1e-9,
        "{} vs {df}",
        o2.diag.f_hat - o0.diag.f_hat
    );
    assert!(((o2.command - o0.command) + df / o0.diag.g_used).abs() < 1e-9);
    // Invalid: refused, nothing changes.
    let mut b = c;
    assert!(b
        .set_config(FsbasmcConfig { rho: -1.0, ..cfg })
        .unwrap_err()
        .is_at("rho"));
    assert_eq!(b.config(), c.config());
    assert_eq!(b.update(&m, &r, dt), o0);
    // Narrower boxes clamp.
    let mut b = c;
    let f_max = 0.5 * c.weights_f().c0.abs();
    b.set_config(FsbasmcConfig {
        w_f_max: f_max,
        ..cfg
    })
    .unwrap();
    assert_eq!(b.weights_f().c0.abs(), f_max);
}

/// reset returns to the state after construction.
#[test]
fn reset_returns_to_the_initial_state() {
    let cfg = FsbasmcConfig::<f64>::vert_paper();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let fresh = c;
    warm_up(&mut c, 200);
    assert_ne!(c.weights_f(), fresh.weights_f());
    c.reset();
    assert_eq!(
        (c.weights_f(), c.weights_g(), c.phase()),
        (fresh.weights_f(), fresh.weights_g(), 0.0)
    );
    let mut f = fresh;
    let (m, r) = (meas(0.101, 0.0, 0.0), refs(0.1, 0.0, 0.0, 0.0));
    assert_eq!(c.update(&m, &r, 1e-3), f.update(&m, &r, 1e-3));
}

// -----------------------------------------------------------------------
// Closed loops in f32 and f64
// -----------------------------------------------------------------------

/// The toy plant (f64) under a controller in `T` for 12 s (three basis
/// periods): the VERT path, then rest. Returns the max |e| over the
/// first period and over the last second.
fn toy_loop<T: Real, const H: usize>(cfg: FsbasmcConfig<f64>) -> (f64, f64) {
    let toy = Toy::new(true);
    let traj = path();
    let mut c = Fsbasmc::<T, H>::new(cfg_as::<T>(&cfg)).unwrap();
    let (lo, hi) = (cfg.u_min, cfg.u_max);
    let mut x = [0.0, 0.0, 0.0];
    let (dt, sub) = (1.0e-3, 10);
    let (mut early, mut tail) = (0.0f64, 0.0f64);
    for k in 0..12_000 {
        let t = k as f64 * dt;
        let r = traj.sample(t);
        let out = c.update(
            &FsbasmcMeasurement {
                pos: T::of(x[0]),
                vel: T::of(x[1]),
                acc: T::of(x[2]),
            },
            &RefSample::of(r),
            T::of(dt),
        );
        let u = out.command.to_f64();
        assert!(u.is_finite() && u >= lo && u <= hi);
        assert!(out.diag.flags.is_empty(), "{:?}", out.diag.flags);
        assert!(in_box(&c));
        for j in 0..sub {
            toy.step(t + j as f64 * dt / sub as f64, &mut x, u, dt / sub as f64);
        }
        let e = (x[0] - r.pos).abs();
        if t < 4.0 {
            early = early.max(e);
        }
        if t >= 11.0 {
            tail = tail.max(e);
        }
    }
    (early, tail)
}

/// Both float types instantiate and regulate the toy plant with every
/// derivative source (the filter sources see the plant's position, or
/// position and velocity): the error of the last second is less than
/// half that of the first period, and f32 follows f64 closely. H = 0
/// (constant estimates only) works too.
#[test]
fn closed_loops_in_f32_and_f64() {
    for src in [
        DerivativeSource::Measured,
        DerivativeSource::PositionVelocity,
        DerivativeSource::Position,
    ] {
        let cfg = FsbasmcConfig {
            derivatives: src,
            ..toy_config()
        };
        let (e64, t64) = toy_loop::<f64, 5>(cfg);
        let (e32, t32) = toy_loop::<f32, 5>(cfg);
        println!(
                "{src:?}: max |e| first period / last second: f64 {:.3} / {:.3} mm, f32 {:.3} / {:.3} mm",
                e64 * 1e3,
                t64 * 1e3,
                e32 * 1e3,
                t32 * 1e3
            );
        assert!(t64 < 0.5 * e64 && t32 < 0.5 * e32, "{src:?}");
        assert!((t32 - t64).abs() < 0.2 * t64 + 1.0e-5, "{src:?}");
    }
    let cfg = FsbasmcConfig {
        w_g_initial: 200.0,
        ..toy_config()
    };
    let (e0, t0) = toy_loop::<f64, 0>(cfg);
    println!(
        "H = 0: max |e| first period {:.3} mm, last second {:.3} mm",
        e0 * 1e3,
        t0 * 1e3
    );
    assert!(t0 < e0);
}

// -----------------------------------------------------------------------
// The vertical cylinder of VERT
// -----------------------------------------------------------------------

/// Vertical rodless cylinder (DGC-25-500 class: 4.909e-4 m^2, 0.5 m
/// stroke, 10 mm dead length) on an MPYE-5-M5 class 5/3 valve (0.4
/// l/(s bar), 3 ms spool lag), 2 kg moving mass with gravity, Stribeck
/// friction (Coulomb 25 N, static 35 N, Stribeck velocity 15 mm/s,
/// viscous 50 N s/m), adiabatic chambers, 0.5 MPa gauge supply. All from
/// pneu-core's models; RK4 at 20 kHz. State x (0 at the bottom end), v,
/// p_a (lower chamber), p_b.
struct Rig {
    cyl: Cylinder<f64>,
    gas: Adiabatic<f64>,
    piston: Piston<f64>,
    friction: Stribeck<f64>,
    valve: DirectionalValve<f64>,
    lag: SpoolLag<f64>,
    p_s: f64,
    x: [f64; 4],
}

impl Rig {
    /// Encoder zero (y = 0) at 150 mm from the bottom end.
    const X0: f64 = 0.15;
    const MASS: f64 = 2.0;

    fn new() -> Self {
        let cyl = Cylinder::new(CylinderConfig::dgpil_25_500()).unwrap();
        let area = cyl.config().area;
        let valve = DirectionalValve::new(ProportionalValveConfig::mpye_5_m5()).unwrap();
        let lag = valve.spool_lag();
        let p_b = 3.0e5;
        Self {
            cyl,
            gas: Adiabatic::new(AdiabaticConfig::air()).unwrap(),
            piston: Piston::new(PistonConfig::rodless(area, Self::MASS, G)).unwrap(),
            friction: Stribeck::new(StribeckConfig {
                f_d: 25.0,
                f_s: 35.0,
                v_s: 0.015,
                eta: 2.0e-3,
                f_v: 50.0,
            })
            .unwrap(),
            valve,
            lag,
            p_s: 5.0e5 + P_ATM,
            // At rest with the pressure force balancing the weight.
            x: [Self::X0, 0.0, p_b + Self::MASS * G / area, p_b],
        }
    }

    fn deriv(&self, st: &[f64; 4], spool: f64) -> [f64; 4] {
        let [x, v, pa, pb] = *st;
        let vol = self.cyl.volumes(x, v);
        let q = self.valve.flows(spool, self.p_s, P_ATM, pa, pb, T_REF);
        let dpa =
            self.gas
                .pressure_rate_net(pa, q.into_a(), T_REF, vol.volume_a, vol.volume_rate_a);
        let dpb =
            self.gas
                .pressure_rate_net(pb, q.into_b(), T_REF, vol.volume_b, vol.volume_rate_b);
        let m = self.piston.motion(&self.friction, x, v, pa, pb, 0.0);
        // End stops: stiff springs outside the stroke.
        let l = self.cyl.config().stroke;
        let stop = if x < 0.0 {
            -1.0e6 * x - 2.0e3 * v
        } else if x > l {
            -1.0e6 * (x - l) - 2.0e3 * v
        } else {
            0.0
        };
        [v, m.acceleration + stop / Self::MASS, dpa, dpb]
    }

    /// Advances by `h` with the valve command `u` [V] held (spool lag
    /// exact, mechanics and pressures RK4).
    fn step(&mut self, u: f64, h: f64) {
        let spool = self.lag.step(u, h);
        let add = |a: &[f64; 4], k: &[f64; 4], c: f64| {
            [
                a[0] + c * k[0],
                a[1] + c * k[1],
                a[2] + c * k[2],
                a[3] + c * k[3],
            ]
        };
        let k1 = self.deriv(&self.x, spool);
        let k2 = self.deriv(&add(&self.x, &k1, h / 2.0), spool);
        let k3 = self.deriv(&add(&self.x, &k2, h / 2.0), spool);
        let k4 = self.deriv(&add(&self.x, &k3, h), spool);
        for i in 0..4 {
            self.x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }

    /// The encoder reading: 0.1 um resolution, zero at `X0`.
    fn encoder(&self) -> f64 {
        ((self.x[0] - Self::X0) / 1.0e-7).round() * 1.0e-7
    }
}

/// The VERT path (0 -> 200 mm in 2 s) once, or repeated up and down
/// (period 4 s).
fn rig_reference(t: f64, cycle: bool) -> RefSample<f64> {
    let traj = path();
    if !cycle {
        return traj.sample(t);
    }
    let tc = t.rem_euclid(4.0);
    if tc < 2.0 {
        traj.sample(tc)
    } else {
        let d = traj.sample(tc - 2.0);
        RefSample {
            pos: 0.2 - d.pos,
            vel: -d.vel,
            acc: -d.acc,
            jerk: -d.jerk,
        }
    }
}

struct RigRun {
    /// max |e| per 2 s segment [m].
    max_e: std::vec::Vec<f64>,
    saturated: usize,
    /// Mean |command change| per tick [V].
    mean_du: f64,
    min_g_used: f64,
}

/// The rig under a controller in `T` at 1 kHz for `t_end`, the encoder
/// as the only measurement; asserts at every tick that the command is
/// finite and inside the valve range, the weights inside their box and
/// g_hat above g_min.
fn run_rig<T: Real>(cfg: FsbasmcConfig<f64>, t_end: f64, cycle: bool) -> RigRun {
    let cfg = FsbasmcConfig {
        pos_min: -Rig::X0,
        pos_max: 0.5 - Rig::X0,
        ..cfg
    };
    let mut rig = Rig::new();
    let mut c = Fsbasmc::<T, 5>::new(cfg_as::<T>(&cfg)).unwrap();
    let (dt, sub) = (1.0e-3, 20);
    let n = (t_end / dt).round() as usize;
    let mut run = RigRun {
        max_e: std::vec![0.0; n.div_ceil(2000)],
        saturated: 0,
        mean_du: 0.0,
        min_g_used: f64::INFINITY,
    };
    let mut prev = cfg.u_neutral;
    for k in 0..n {
        let t = k as f64 * dt;
        let r = rig_reference(t, cycle);
        let out = c.update(
            &FsbasmcMeasurement::position(T::of(rig.encoder())),
            &RefSample::of(r),
            T::of(dt),
        );
        let u = out.command.to_f64();
        assert!(u.is_finite() && u >= cfg.u_min && u <= cfg.u_max, "{u}");
        assert!(
            !out.diag.flags.contains(FaultFlags::BAD_INPUT),
            "{:?}",
            out.diag.flags
        );
        assert!(in_box(&c));
        assert!(out.diag.g_used.to_f64() >= cfg.g_min);
        run.min_g_used = run.min_g_used.min(out.diag.g_used.to_f64());
        if out.diag.flags.contains(FaultFlags::SATURATED) {
            run.saturated += 1;
        }
        run.mean_du += (u - prev).abs() / n as f64;
        prev = u;
        let e = (rig.x[0] - Rig::X0 - r.pos).abs();
        run.max_e[k / 2000] = run.max_e[k / 2000].max(e);
        for _ in 0..sub {
            rig.step(u, dt / sub as f64);
        }
    }
    run
}

/// VERT section 4: the 200 mm / 2 s path on the vertical cylinder
/// with the VERT preset (only the position range moved to the
/// encoder frame). The paper's experiment reached about 0.9 mm; this
/// rig's figures are printed. Asserted bounds, about twice the measured
/// values (2.2 mm moving, 1.2 mm at rest): 5 mm while moving (2.5 % of
/// the path) and 3 mm in the second after it. They separate the
/// adaptive law from what the same loop does without the Fourier
/// estimates (more than 30 mm, next test) with room for f32 and libm
/// differences. Commands stay inside 0-10 V at every tick (run_rig).
#[test]
fn cylinder_tracks_the_vert_paper_path() {
    let run = run_rig::<f64>(FsbasmcConfig::vert_paper(), 3.0, false);
    let run32 = run_rig::<f32>(FsbasmcConfig::vert_paper(), 3.0, false);
    println!(
        "cylinder, VERT preset: max |e| {:.3} mm moving, {:.3} mm in the next second \
             (f32 controller: {:.3} / {:.3} mm); {} saturated ticks, mean |du| {:.4} V/tick, \
             min g_hat {:.2}",
        run.max_e[0] * 1e3,
        run.max_e[1] * 1e3,
        run32.max_e[0] * 1e3,
        run32.max_e[1] * 1e3,
        run.saturated,
        run.mean_du,
        run.min_g_used
    );
    for r in [&run, &run32] {
        assert!(r.max_e[0] < 5.0e-3, "{}", r.max_e[0]);
        assert!(r.max_e[1] < 3.0e-3, "{}", r.max_e[1]);
    }
    assert!((run32.max_e[0] - run.max_e[0]).abs() < 0.25 * run.max_e[0]);
}

/// What does the tracking: the same loop with the adaptation off
/// (eta_F = eta_G = 0, only the robust and derivative terms on the
/// paper's initial weights) misses the path by more than ten times as
/// much; and the paper's W_G(0) = 20000 read in m/s^3/V instead of
/// mm/s^3/V leaves the piston nearly still (FsbasmcConfig::vert_paper).
#[test]
fn cylinder_needs_the_fourier_estimates_and_the_mm_reading() {
    let max_e = |c: FsbasmcConfig<f64>| run_rig::<f64>(c, 2.0, false).max_e[0];
    let paper = FsbasmcConfig::vert_paper();
    let adaptive = max_e(paper);
    let fixed = max_e(FsbasmcConfig {
        eta_f: 0.0,
        eta_g: 0.0,
        ..paper
    });
    let literal = max_e(FsbasmcConfig {
        w_g_initial: 20_000.0,
        g_max: 5.0e4,
        ..paper
    });
    println!(
            "max |e| over the path: adaptive {:.2} mm, no adaptation {:.2} mm, W_G(0) = 20000 m/s^3/V {:.1} mm",
            adaptive * 1e3,
            fixed * 1e3,
            literal * 1e3
        );
    assert!(fixed > 10.0 * adaptive);
    assert!(literal > 0.1, "{literal}");
}

/// The point of a Fourier basis in time: on a repeated path (up and down,
/// period 4 s = the basis period) the weights keep what they learned,
/// and the error of the third cycle is below that of the first.
#[test]
fn cylinder_error_shrinks_over_repeated_cycles() {
    let run = run_rig::<f64>(FsbasmcConfig::vert_paper(), 12.0, true);
    let cycle = |i: usize| run.max_e[2 * i].max(run.max_e[2 * i + 1]);
    println!(
        "repeated up/down cycles: max |e| per cycle {:.3} / {:.3} / {:.3} mm",
        cycle(0) * 1e3,
        cycle(1) * 1e3,
        cycle(2) * 1e3
    );
    assert!(cycle(2) < cycle(0), "{} vs {}", cycle(2), cycle(0));
}

/// Long runs on noise: the encoder reading jitters by a few um around a
/// reference at rest, so `s` is nothing but filtered noise, for 300 000
/// ticks (5 minutes at 1 kHz). Noise drifts `W_G` systematically: the
/// feedback makes `u` oppose `s`, so `W_G,0' = eta_G s u < 0` on
/// average. Without leakage the drift goes on until the box stops it, on
/// its floor; a leakage of 5/s settles it about halfway (module docs:
/// the box is the guarantee, leakage a trade-off). Weights stay in their
/// box, the command finite and in 0-10 V throughout.
#[test]
fn weights_stay_bounded_on_long_noisy_runs() {
    let r = refs(0.1, 0.0, 0.0, 0.0);
    let mut drift = [0.0f64; 2];
    let mut wf = [0.0f64; 2];
    let cfg0 = FsbasmcConfig::<f64>::vert_paper();
    for (i, sigma) in [0.0, 5.0].into_iter().enumerate() {
        let mut rng = Lcg64::mmix(11);
        let mut noise = move || (rng.next_f64() - 0.5) * 1.0e-5;
        let cfg = FsbasmcConfig {
            leakage: sigma,
            ..cfg0
        };
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        for k in 0..300_000 {
            let y = ((0.1 + noise()) / 1.0e-7).round() * 1.0e-7;
            let out = c.update(&meas(y, f64::NAN, f64::NAN), &r, 1.0e-3);
            assert!(out.command.is_finite() && (0.0..=10.0).contains(&out.command));
            if k % 100 == 0 {
                assert!(in_box(&c));
            }
            wf[i] = wf[i].max(out.diag.w_f_norm);
        }
        assert!(in_box(&c));
        drift[i] = c.weights_g().c0 - cfg.w_g_initial;
    }
    println!(
        "3e5 noisy ticks: W_G,0 drift {:.4} without leakage, {:.4} with sigma = 5 \
             (floor at {:.4}); max |W_F| {:.3} / {:.3} m/s^3",
        drift[0],
        drift[1],
        cfg0.w_g_floor(5) - cfg0.w_g_initial,
        wf[0],
        wf[1]
    );
    // Without leakage the drift ends on the floor of the box.
    assert!((drift[0] - (cfg0.w_g_floor(5) - cfg0.w_g_initial)).abs() < 1e-9);
    assert!(drift[1].abs() < 0.75 * drift[0].abs());
}

// -----------------------------------------------------------------------
// Arbitrary inputs
// -----------------------------------------------------------------------

/// Mostly plausible values, sometimes anything (NaN, inf, huge, tiny).
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![6 => -0.3f64..0.8, 1 => -1.0e6f64..1.0e6, 1 => prop::num::f64::ANY]
}

fn period() -> impl Strategy<Value = f64> {
    prop_oneof![6 => 1.0e-4f64..2.0e-2, 1 => prop::num::f64::ANY, 1 => Just(0.0)]
}

type Tick = (f64, f64, f64, f64, f64, f64, f64, f64);

fn check_arbitrary<T: Real>(ticks: &[Tick], src: DerivativeSource) -> Result<(), TestCaseError> {
    let cfg = cfg_as::<T>(&FsbasmcConfig {
        derivatives: src,
        ..FsbasmcConfig::vert_paper()
    });
    let mut c = Fsbasmc::<T, 5>::new(cfg).unwrap();
    for &(p, v, a, rp, rv, ra, rj, dt) in ticks {
        let out = c.update(
            &FsbasmcMeasurement {
                pos: T::of(p),
                vel: T::of(v),
                acc: T::of(a),
            },
            &RefSample {
                pos: T::of(rp),
                vel: T::of(rv),
                acc: T::of(ra),
                jerk: T::of(rj),
            },
            T::of(dt),
        );
        prop_assert!(out.command.is_finite());
        prop_assert!(out.command >= cfg.u_min && out.command <= cfg.u_max);
        prop_assert!(in_box(&c));
        prop_assert!(c.phase() >= T::zero() && c.phase() < T::two_pi());
        let d = out.diag;
        if !d.flags.contains(FaultFlags::BAD_INPUT) {
            prop_assert!(d.g_used >= cfg.g_min);
            for x in d.terms() {
                prop_assert!(x.is_finite());
            }
        }
        prop_assert!(d.w_f_norm.is_finite() && d.w_g_norm.is_finite());
    }
    Ok(())
}

proptest! {
    /// update never panics, and whatever comes in, the command is finite
    /// and inside the valve range, the weights inside their box, the
    /// phase in [0, 2 pi) and every diagnostic of a good tick finite.
    #[test]
    fn arbitrary_inputs_give_finite_in_range_commands(
        ticks in proptest::collection::vec(
            (value(), value(), value(), value(), value(), value(), value(), period()),
            1..60,
        ),
        src in 0usize..3,
    ) {
        let src = [
            DerivativeSource::Position,
            DerivativeSource::PositionVelocity,
            DerivativeSource::Measured,
        ][src];
        check_arbitrary::<f64>(&ticks, src)?;
        check_arbitrary::<f32>(&ticks, src)?;
    }
}
