extern crate std;
use super::test_plant::{
    assert_error_at, assert_hold_then_latch, hostile_ticks, measurement, p_bd, Plant, PlantConfig,
};
use super::*;
use crate::consts::P_ATM;
use crate::control::arc_pressure::{ArcPressure, ArcPressureConfig, ScalarAdaptationConfig};
use crate::error::ErrorKind;
use crate::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};
use pneu_testkit::refusals;
use proptest::prelude::*;
use std::vec::Vec;

/// One tick of a closed-loop run.
#[derive(Debug, Clone, Copy)]
struct Rec {
    t: f64,
    z1: f64,
    z2: f64,
    z3: f64,
    p_b_err: f64,
    c_q: f64,
}

impl Rec {
    /// V3 = z2^2/2 + z3^2/2 (SYNC eq. 28).
    fn v3(&self) -> f64 {
        0.5 * (self.z2 * self.z2 + self.z3 * self.z3)
    }
}

struct Setup<T: Real> {
    motion: ArcMotionConfig<T>,
    pressure: ArcPressureConfig<T>,
    plant: PlantConfig<T>,
    duration: f64,
    /// (time, pressure step added to the plant's p_a).
    kick: Option<(f64, f64)>,
}

impl<T: Real> Setup<T> {
    fn sync_paper(duration: f64) -> Self {
        Self {
            motion: ArcMotionConfig::sync_paper(),
            pressure: ArcPressureConfig::sync_paper(),
            plant: PlantConfig::sync_paper(),
            duration,
            kick: None,
        }
    }
}

/// Runs motion + pressure controllers at 1 kHz on the plant (RK4 with
/// 10 substeps, 10 kHz) along SYNC's step, from rest at x = 0 with
/// p_b = p_bd and p_a = p_ad(0). Asserts at every tick: commands finite
/// and in [0, 10] V, every estimate inside its bounds.
fn run<T: Real>(setup: &Setup<T>) -> Vec<Rec> {
    let dt = T::of(1.0e-3);
    let mc = setup.motion;
    let mut motion = ArcMotion::new(mc).unwrap();
    let mut pressure = ArcPressure::new(setup.pressure).unwrap();
    let traj = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let pb = p_bd::<T>();
    let mut plant = Plant::new(setup.plant, [T::zero(), T::zero(), pb.p, pb.p]);
    let r0 = ArcMotionReference {
        motion: traj.sample(T::zero()),
        counter: pb,
    };
    let probe = { motion }.update(&plant.measure(), &r0, dt);
    plant.state[2] = probe.diag.p_ad;
    let n = (setup.duration / 1.0e-3).round() as usize;
    let mut out = Vec::with_capacity(n);
    let in_box = |x: T, c: &ScalarAdaptationConfig<T>| x >= c.min && x <= c.max;
    for i in 0..n {
        let t = i as f64 * 1.0e-3;
        if let Some((tk, dp)) = setup.kick {
            if i == (tk / 1.0e-3).round() as usize {
                plant.state[2] += T::of(dp);
            }
        }
        let meas = plant.measure();
        let r = ArcMotionReference {
            motion: traj.sample(T::of(t)),
            counter: pb,
        };
        let m = motion.update(&meas, &r, dt);
        let p = pressure.update(&meas, &pb, dt);
        for u in [m.command, p.command, m.diag.valve.command] {
            assert!(u.is_finite() && u >= T::zero() && u <= T::of(10.0), "t {t}");
        }
        assert!(in_box(m.diag.d_f0, &mc.d_f0), "t {t}");
        assert!(in_box(m.diag.d_pa0, &mc.d_pa0), "t {t}");
        let cq = m.diag.c_q;
        assert!(cq >= mc.c_q.rls.theta_min[0] && cq <= mc.c_q.rls.theta_max[0]);
        assert!(in_box(p.diag.d_p0, &setup.pressure.adaptation), "t {t}");
        assert!(m.diag.flags.is_empty() || m.diag.flags == FaultFlags::SATURATED);
        out.push(Rec {
            t,
            z1: m.diag.z1.to_f64(),
            z2: m.diag.z2.to_f64(),
            z3: m.diag.z3.to_f64(),
            p_b_err: p.diag.z.to_f64(),
            c_q: cq.to_f64(),
        });
        plant.advance(m.command, p.command, dt, 10);
    }
    out
}

fn max_abs(r: &[Rec], f: impl Fn(&Rec) -> f64) -> f64 {
    r.iter().map(f).fold(0.0, |a, b| a.max(b.abs()))
}

fn rms(r: &[Rec], f: impl Fn(&Rec) -> f64) -> f64 {
    (r.iter().map(|x| f(x).powi(2)).sum::<f64>() / r.len() as f64).sqrt()
}

/// SYNC's step with the true model and no disturbance: small
/// tracking error, small counter-pressure error, and C_q^ stays at the
/// truth (1).
fn true_model_tracks<T: Real>(label: &str) {
    let r = run(&Setup::<T>::sync_paper(3.0));
    let max_z1 = max_abs(&r, |x| x.z1);
    let final_z1 = r.last().unwrap().z1.abs();
    let max_pb = max_abs(&r, |x| x.p_b_err);
    let cq_err = max_abs(&r, |x| x.c_q - 1.0);
    std::println!("{label}: max |z1| {max_z1:.3e} m, |z1(3 s)| {final_z1:.3e} m, max |p_b - p_bd| {max_pb:.1} Pa, max |C_q^ - 1| {cq_err:.2e}");
    assert!(max_z1 < 5.0e-4, "{max_z1}");
    assert!(final_z1 < 1.0e-4, "{final_z1}");
    assert!(max_pb < 1.0e3, "{max_pb}");
    assert!(cq_err < 1.0e-2, "{cq_err}");
}

#[test]
fn true_model_tracks_the_seed_step_f64() {
    true_model_tracks::<f64>("f64");
}

#[test]
fn true_model_tracks_the_seed_step_f32() {
    true_model_tracks::<f32>("f32");
}

/// SYNC eq. 29 after a disturbance: a 30 kPa step of p_a in the
/// middle of the motion (t0 = 0.8 s, x' = 0.27 m/s). The step also
/// steps the acceleration (by 7.5 m/s^2), which the acceleration filter
/// sees only after its transient: until then `dp_ad/dx' (x'' - a^)`
/// (up to 2.7e6 Pa/s) exceeds the uncertainty bound h3 that eq. 27
/// assumes, so the bound is checked from t1 = t0 + 10 ms (five time
/// constants of the 80 Hz filter) on: with k = min(k2, k3) and
/// eps = eps2 + eps3, integrating V3' <= -2 k V3 + eps (eq. 29),
/// V3(t) <= V3(t1) e^(-2k(t-t1)) + eps/(2k) (1 - e^(-2k(t-t1))).
#[test]
fn v3_decays_at_least_at_the_designed_rate_after_a_pressure_kick() {
    let mut setup = Setup::<f64>::sync_paper(1.4);
    setup.kick = Some((0.8, 3.0e4));
    let r = run(&setup);
    let g = setup.motion.gains;
    let k = g.k2.min(g.k3);
    let eps = g.eps2 + g.eps3;
    let ball = eps / (2.0 * k);
    let i0 = r.iter().position(|x| x.t >= 0.8 - 1e-9).unwrap();
    assert!(r[i0].z3 > 2.9e4, "the kick shows in z3: {}", r[i0].z3);
    let i1 = i0 + 10;
    let v1 = r[i1].v3();
    assert!(
        v1 > 5.0 * ball,
        "still outside the ball at t1: {v1} vs {ball}"
    );
    let mut worst: f64 = 0.0;
    for x in &r[i1 + 1..] {
        let e = (-2.0 * k * (x.t - r[i1].t)).exp();
        let bound = v1 * e + ball * (1.0 - e);
        worst = worst.max(x.v3() / bound);
        assert!(
            x.v3() <= bound,
            "t {}: V3 {} > bound {}",
            x.t,
            x.v3(),
            bound
        );
    }
    std::println!("V3(t1) = {v1:.3e}, ball {ball:.3e}, max V3/bound {worst:.3}");
}

fn mismatched_plant() -> PlantConfig<f64> {
    let mut p = PlantConfig::sync_paper();
    p.mass = 2.6;
    p.friction.f_d *= 1.3;
    p.friction.f_s *= 1.3;
    p.friction.f_v *= 1.3;
    p
}

/// 30 % more mass and friction than the controller's nominal model: the
/// adaptation of d_F0 and d_pa0 reduces the tracking error.
#[test]
fn adaptation_reduces_the_error_under_mass_and_friction_mismatch() {
    let mut on = Setup::<f64>::sync_paper(3.0);
    on.plant = mismatched_plant();
    let mut off = Setup::<f64>::sync_paper(3.0);
    off.plant = mismatched_plant();
    off.motion.d_f0.enabled = false;
    off.motion.d_pa0.enabled = false;
    let (r_on, r_off) = (run(&on), run(&off));
    let (rms_on, rms_off) = (rms(&r_on, |x| x.z1), rms(&r_off, |x| x.z1));
    let (max_on, max_off) = (max_abs(&r_on, |x| x.z1), max_abs(&r_off, |x| x.z1));
    std::println!(
            "adaptation on: rms {rms_on:.3e} max {max_on:.3e}; off: rms {rms_off:.3e} max {max_off:.3e}"
        );
    assert!(rms_on < 0.2 * rms_off);
    assert!(max_on < 0.5 * max_off);
}

/// The plant's valves are 20 % more (less) conductive than the model:
/// C_q^ moves from 1 to the true ratio and stays in its bounds.
#[test]
fn flow_coefficient_estimate_converges_to_the_true_scaling() {
    for truth in [1.2, 0.8] {
        let mut s = Setup::<f64>::sync_paper(3.0);
        s.plant = s.plant.scale_conductance(truth);
        let r = run(&s);
        let end = r.last().unwrap().c_q;
        let at_1s = r[1000].c_q;
        std::println!("true {truth}: C_q^(1 s) = {at_1s:.4}, C_q^(3 s) = {end:.4}");
        assert!((end - truth).abs() < 0.02, "{end}");
        // Monotone approach from 1, never overshooting the truth by much.
        let (lo, hi) = if truth > 1.0 {
            (1.0 - 1e-3, truth + 0.02)
        } else {
            (truth - 0.02, 1.0 + 1e-3)
        };
        assert!(r.iter().all(|x| x.c_q >= lo && x.c_q <= hi));
    }
}

/// A valve three times the nominal one: C_q^ stops at its bound 2.
#[test]
fn flow_coefficient_estimate_stops_at_its_bound() {
    let mut s = Setup::<f64>::sync_paper(2.0);
    s.plant = s.plant.scale_conductance(3.0);
    let r = run(&s);
    let hi = s.motion.c_q.rls.theta_max[0];
    assert!(r.iter().all(|x| x.c_q <= hi));
    assert_eq!(r.last().unwrap().c_q, hi);
}

/// With the measured counter pressure in eq. 12 (correction C5)
/// the loop tracks as well.
#[test]
fn measured_counter_pressure_variant_tracks() {
    let mut s = Setup::<f64>::sync_paper(3.0);
    s.motion.counter_pressure = CounterPressure::Measured;
    let r = run(&s);
    let max_z1 = max_abs(&r, |x| x.z1);
    std::println!("counter pressure measured: max |z1| {max_z1:.3e}");
    assert!(max_z1 < 5.0e-4);
}

#[test]
fn config_errors_name_the_field() {
    let ok = ArcMotionConfig::<f64>::sync_paper();
    assert!(ArcMotion::new(ok).is_ok());
    let err_at = |c, path, kind| assert_error_at(ArcMotion::new(c), path, kind);
    refusals! { ok, |c| err_at;
        c.gains.k2 = 0.0 => "gains.k2", ErrorKind::NotPositive;
        c.gains.h3 = f64::NAN => "gains.h3", ErrorKind::NotFinite;
        c.mass = -2.0 => "mass", ErrorKind::NotPositive;
        c.valve.flow.b = 1.5 => "valve.flow.b", ErrorKind::OutOfRange;
        c.friction.f_s = 10.0 => "friction.f_s", ErrorKind::BoundsReversed;
        c.d_f0.min = 100.0 => "d_f0.min", ErrorKind::BoundsReversed;
        c.d_pa0.gamma = 0.0 => "d_pa0.gamma", ErrorKind::NotPositive;
        c.c_q.rls.p0[0] = -1.0 => "c_q.rls.p0", ErrorKind::NotPositive;
        c.c_q.rls.theta_min[0] = 0.0 => "c_q.rls.theta_min", ErrorKind::NotPositive;
        c.c_q.filter.cutoff_hz = f64::INFINITY => "c_q.filter.cutoff_hz", ErrorKind::NotFinite;
        c.c_q.min_excitation = -1.0 => "c_q.min_excitation", ErrorKind::Negative;
        c.accel_filter.pole_hz = 0.0 => "accel_filter.pole_hz", ErrorKind::NotPositive;
        c.limits.v_max = 0.0 => "limits.v_max", ErrorKind::NotPositive;
        c.cylinder.stroke = 0.0 => "cylinder.stroke", ErrorKind::NotPositive;
        c.gas.alpha = 0.0 => "gas.alpha", ErrorKind::NotPositive;
        c.safe_command = 11.0 => "safe_command", ErrorKind::OutOfRange;
        c.fault.latch_after = 0 => "fault.latch_after", ErrorKind::NotPositive;
    }
}

/// The friction and slope evaluated together equal `Stribeck::force`
/// and its derivative (central difference).
#[test]
fn friction_and_slope_match_the_stribeck_law() {
    let c = ArcMotionConfig::<f64>::sync_paper();
    let m = ArcMotion::new(c).unwrap();
    let st = Stribeck::new(c.friction).unwrap();
    for v in [
        -0.3, -0.02, -0.004, -1e-5, 0.0, 1e-5, 0.003, 0.015, 0.1, 0.5,
    ] {
        let (f, slope) = friction_and_slope(&m.friction, &m.k, v);
        assert!((f - st.force(v)).abs() <= 1e-12 * (1.0 + f.abs()), "{v}");
        let h = 1e-7;
        let num = (st.force(v + h) - st.force(v - h)) / (2.0 * h);
        assert!(
            (slope - num).abs() <= 1e-5 * (1.0 + slope.abs()),
            "{v}: {slope} vs {num}"
        );
    }
}

fn at_rest_state() -> (CylinderMeasurement<f64>, ArcMotionReference<f64>) {
    let pb = p_bd::<f64>();
    (
        CylinderMeasurement {
            x: 0.2,
            v: 0.05,
            p_a: pb.p + 1.0e5,
            p_b: pb.p + 2.0e3,
            p_s: P_ATM + 5.0e5,
        },
        ArcMotionReference {
            motion: crate::trajectory::RefSample {
                pos: 0.201,
                vel: 0.06,
                acc: 0.4,
                jerk: -3.0,
            },
            counter: PressureReference {
                p: pb.p,
                rate: 2.0e3,
            },
        },
    )
}

/// One tick's diagnostics recomputed from the documented formulas
/// (eq. 7-9, 11-15, 20, 22-27, 31 and the step-4 inversion).
#[test]
fn every_term_follows_the_documented_law() {
    for fv in [FrictionVelocity::Desired, FrictionVelocity::Measured] {
        let mut c = ArcMotionConfig::<f64>::sync_paper();
        c.friction_velocity = fv;
        let mut m = ArcMotion::new(c).unwrap();
        let (mut meas, r) = at_rest_state();
        let dt = 1e-3;
        // A few ticks to fill the filters and move the estimates, with
        // p_a kept 300 Pa above p_ad (the estimates stay inside).
        for k in 0..60 {
            meas.x = 0.2 + 0.05e-3 * k as f64;
            meas.p_a = m.update(&meas, &r, dt).diag.p_ad + 300.0;
        }
        meas.x = 0.2031;
        let (d_f0_old, d_pa0_old) = (m.d_f0(), m.d_pa0());
        let out = m.update(&meas, &r, dt);
        let d = out.diag;
        let g = c.gains;
        let (a, mass) = (c.cylinder.area, c.mass);
        let st = Stribeck::new(c.friction).unwrap();
        let close = |x: f64, y: f64, what: &str| {
            assert!(
                (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs())),
                "{what}: {x} vs {y}"
            )
        };
        let xd = r.motion;
        let z1 = meas.x - xd.pos;
        let z2 = meas.v - (xd.vel - g.k1 * z1);
        let xr_acc = xd.acc - g.k1 * (meas.v - xd.vel);
        close(d.z1, z1, "z1");
        close(d.z2, z2, "z2");
        close(d.xr_acc, xr_acc, "x_r''");
        // Eq. 20: one Euler step of Gamma2 z2 / M (inside the bounds).
        close(
            d.d_f0 - d_f0_old,
            dt * c.d_f0.gamma * z2 / mass,
            "d_F0 step",
        );
        let v_f = match fv {
            FrictionVelocity::Desired => xd.vel,
            FrictionVelocity::Measured => meas.v,
        };
        close(d.friction, st.force(v_f), "F_f");
        let p_ada = (a * r.counter.p + d.friction + mass * xr_acc - d.d_f0) / a;
        let (kappa2, kappa3) = g.robust_gains();
        close(kappa2, g.h2 * g.h2 / (4.0 * g.eps2), "kappa2");
        close(d.p_ada, p_ada, "p_ada");
        close(d.p_ads1, -mass / a * g.k2 * z2, "p_ads1");
        close(d.p_ads2, -mass / a * kappa2 * z2, "p_ads2");
        close(d.p_ad, p_ada + d.p_ads1 + d.p_ads2, "p_ad");
        let z3 = meas.p_a - d.p_ad;
        close(d.z3, z3, "z3");
        close(d.d_pa0 - d_pa0_old, dt * c.d_pa0.gamma * z3, "d_pa0 step");
        // Eq. 22 partials.
        let kk2 = g.k2 + kappa2;
        let (slope_v, slope_t) = match fv {
            FrictionVelocity::Desired => (0.0, d.friction_slope * xd.acc),
            FrictionVelocity::Measured => (d.friction_slope, 0.0),
        };
        close(d.dpad_dx, -mass / a * kk2 * g.k1, "dp_ad/dx");
        close(
            d.dpad_dv,
            (slope_v - mass * g.k1) / a - mass / a * kk2,
            "dp_ad/dv",
        );
        let dpad_dt = slope_t / a
            + mass / a * (xd.jerk + g.k1 * xd.acc)
            + mass / a * kk2 * (xd.acc + g.k1 * xd.vel)
            + r.counter.rate;
        close(d.dpad_dt, dpad_dt, "dp_ad/dt");
        close(
            d.dpad_adapt,
            -(d.d_f0 - d_f0_old) / (a * dt),
            "dp_ad/dd_F0 d_F0'",
        );
        let p_adc = d.dpad_dx * meas.v + d.dpad_dv * d.acc_estimate + d.dpad_dt + d.dpad_adapt;
        close(d.p_adc_rate, p_adc, "p_adc'");
        // Eq. 23-27.
        let gas = c.gas;
        let rt = gas.gas_constant * gas.temperature;
        let v_a = a * (meas.x + c.cylinder.dead_length);
        close(
            d.q_mda_volume,
            gas.alpha * meas.p_a * a * meas.v / rt,
            "q_mda volume",
        );
        close(d.q_mda_disturbance, -v_a * d.d_pa0 / rt, "q_mda d_pa0");
        close(d.q_mda_pad, v_a * p_adc / rt, "q_mda p_adc'");
        close(d.q_mda_coupling, -v_a * a * z2 / (rt * mass), "q_mda z2");
        close(
            d.q_mda,
            d.q_mda_volume + d.q_mda_disturbance + d.q_mda_pad + d.q_mda_coupling,
            "q_mda",
        );
        close(d.q_mds1, -g.k3 * z3 * v_a / rt, "q_mds1");
        close(d.q_mds2, -kappa3 * z3 * v_a / rt, "q_mds2");
        close(d.q_md, d.q_mda + d.q_mds1 + d.q_mds2, "q_md");
        // Step 4: the model valve at the command gives the virtual flow
        // q_md / C_q^ (alpha_in in - alpha_out out, leakage included).
        assert_eq!(out.saturation, Saturation::None);
        let valve = ChamberValve::new(c.valve).unwrap();
        let f = valve.flow_command(
            d.valve.command,
            meas.p_s,
            c.p_atm,
            meas.p_a,
            gas.temperature,
        );
        let q_m = gas.alpha_in * f.inflow() - gas.alpha_out * f.outflow();
        close(
            q_m * 1e3,
            d.q_md / d.c_q * 1e3,
            "virtual flow at the command",
        );
        assert_eq!(out.command, d.valve.command);
    }
}

/// p_adc' (eq. 22) with the true acceleration is the time derivative of
/// p_ad along a smooth motion (central difference), for both friction
/// velocities: this checks the analytic partial derivatives.
#[test]
fn analytic_partials_give_the_derivative_of_p_ad() {
    for fv in [FrictionVelocity::Desired, FrictionVelocity::Measured] {
        let mut c = ArcMotionConfig::<f64>::sync_paper();
        c.friction_velocity = fv;
        c.d_f0.enabled = false;
        c.d_pa0.enabled = false;
        c.d_f0.initial = 3.0;
        let m0 = ArcMotion::new(c).unwrap();
        let sine = crate::trajectory::Sine::new(crate::trajectory::SineConfig {
            amplitude: 0.08,
            frequency_hz: 0.7,
            phase: 0.3,
            offset: 0.25,
        })
        .unwrap();
        // Plant motion x = 0.25 + 0.07 sin(4.1 t + 0.2); p_bd = 3e5 + 1e4 sin(2 t).
        let x_of = |t: f64| 0.25 + 0.07 * (4.1 * t + 0.2).sin();
        let v_of = |t: f64| 0.07 * 4.1 * (4.1 * t + 0.2).cos();
        let a_of = |t: f64| -0.07 * 4.1 * 4.1 * (4.1 * t + 0.2).sin();
        let p_ad_at = |t: f64| {
            let meas = CylinderMeasurement {
                x: x_of(t),
                v: v_of(t),
                p_a: 3.5e5,
                p_b: 3.0e5,
                p_s: 6.0e5,
            };
            let r = ArcMotionReference {
                motion: sine.sample(t),
                counter: PressureReference {
                    p: 3.0e5 + 1.0e4 * (2.0 * t).sin(),
                    rate: 2.0e4 * (2.0 * t).cos(),
                },
            };
            { m0 }.update(&meas, &r, 1e-3).diag
        };
        for t in [0.1, 0.37, 0.81, 1.3] {
            let h = 1e-6;
            let num = (p_ad_at(t + h).p_ad - p_ad_at(t - h).p_ad) / (2.0 * h);
            let d = p_ad_at(t);
            let ana = d.dpad_dx * v_of(t) + d.dpad_dv * a_of(t) + d.dpad_dt + d.dpad_adapt;
            assert_eq!(d.dpad_adapt, 0.0);
            assert!(
                (num - ana).abs() <= 1e-5 * num.abs().max(1e3),
                "{fv:?} t {t}: numerical {num} vs analytic {ana}"
            );
        }
    }
}

/// A controller after `ticks` closed-loop ticks of the paper step, with
/// the measurement of the plant state it left and the reference of the
/// next tick.
fn warmed_up(
    ticks: usize,
) -> (
    ArcMotion<f64>,
    CylinderMeasurement<f64>,
    ArcMotionReference<f64>,
) {
    let dt = 1e-3;
    let mut m = ArcMotion::new(ArcMotionConfig::sync_paper()).unwrap();
    let mut p = ArcPressure::new(ArcPressureConfig::sync_paper()).unwrap();
    let traj = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let pb = p_bd::<f64>();
    let mut plant = Plant::new(PlantConfig::sync_paper(), [0.0, 0.0, pb.p, pb.p]);
    let mut probe = m;
    plant.state[2] = probe
        .update(&plant.measure(), &reference_at(&traj, 0.0), dt)
        .diag
        .p_ad;
    for i in 0..ticks {
        let meas = plant.measure();
        let um = m
            .update(&meas, &reference_at(&traj, i as f64 * dt), dt)
            .command;
        let up = p.update(&meas, &pb, dt).command;
        plant.advance(um, up, dt, 10);
    }
    let next = reference_at(&traj, ticks as f64 / 1000.0);
    (m, plant.measure(), next)
}

fn reference_at(traj: &SmoothStep<f64>, t: f64) -> ArcMotionReference<f64> {
    ArcMotionReference {
        motion: traj.sample(t),
        counter: p_bd(),
    }
}

/// The estimators and filters (what a bad tick must not touch).
fn estimator_state(m: &ArcMotion<f64>) -> impl PartialEq + core::fmt::Debug {
    (
        m.s.d_f0,
        m.s.d_pa0,
        m.s.rls,
        m.s.reg,
        m.s.accel,
        m.s.saturated,
    )
}

#[test]
fn bad_ticks_change_nothing_hold_then_latch_and_recover_without_a_jump() {
    let (mut m, meas, r) = warmed_up(600);
    let before = estimator_state(&m);
    let safe = m.config().safe_command;
    let nan_x = CylinderMeasurement {
        x: f64::NAN,
        ..meas
    };
    let o1 = assert_hold_then_latch!(m, nan_x, meas, r, safe);
    assert!(!o1.diag.flags.contains(FaultFlags::LATCHED));
    assert!(m.is_latched());
    // Every other kind of bad input.
    let mut bad_ref = r;
    bad_ref.motion.acc = f64::INFINITY;
    type Case = (
        CylinderMeasurement<f64>,
        ArcMotionReference<f64>,
        f64,
        f64,
        FaultFlags,
    );
    let cases: [Case; 7] = [
        (
            CylinderMeasurement { p_a: -1.0, ..meas },
            r,
            1e-3,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            CylinderMeasurement { x: 0.6, ..meas },
            r,
            1e-3,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            CylinderMeasurement { v: 9.0, ..meas },
            r,
            1e-3,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            CylinderMeasurement { p_s: 2.0e6, ..meas },
            r,
            1e-3,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (meas, bad_ref, 1e-3, 0.0, FaultFlags::BAD_REFERENCE),
        (meas, r, 1e-3, f64::NAN, FaultFlags::BAD_REFERENCE),
        (meas, r, -1e-3, 0.0, FaultFlags::BAD_PERIOD),
    ];
    for (mm, rr, dt, corr, flag) in cases {
        let o = m.update_with_correction(&mm, &rr, dt, corr);
        assert!(
            o.diag.flags.contains(flag | FaultFlags::LATCHED),
            "{flag:?}"
        );
        assert_eq!(o.command, safe);
    }
    // p_b is not used (nor checked) with the desired counter pressure.
    assert_eq!(estimator_state(&m), before);
    assert_eq!(m.d_f0(), o1.diag.d_f0);
    // Recovery: the law runs from the held state; the output ramps from
    // the safe command over `recovery_ticks`.
    let n = m.config().fault.recovery_ticks as f64;
    let mut prev = safe;
    for k in 1..=3 {
        let o = m.update(&meas, &r, 1e-3);
        assert!(o.diag.flags.contains(FaultFlags::RECOVERING));
        let law = o.diag.valve.command;
        if k == 1 {
            assert!((o.command - (safe + (law - safe) / n)).abs() < 1e-12);
        }
        assert!((o.command - prev).abs() <= (law - prev).abs() / (n - k as f64 + 1.0) + 1e-12);
        prev = o.command;
    }
    // An unused measurement may be bad without a fault.
    let o = m.update(
        &CylinderMeasurement {
            p_b: f64::NAN,
            ..meas
        },
        &r,
        1e-3,
    );
    assert!(!o.diag.flags.contains(FaultFlags::BAD_INPUT));
}

#[test]
fn retuning_keeps_the_state() {
    let (m, meas, r) = warmed_up(700);
    // Same config: the same next tick (up to the rounding of the
    // acceleration filter's rescaled state).
    let (mut a, mut b) = (m, m);
    b.set_config(*m.config()).unwrap();
    let (oa, ob) = (a.update(&meas, &r, 1e-3), b.update(&meas, &r, 1e-3));
    assert!((oa.command - ob.command).abs() < 1e-12);
    assert!((oa.diag.p_adc_rate - ob.diag.p_adc_rate).abs() < 1e-9 * oa.diag.p_adc_rate.abs());
    assert_eq!(oa.diag.flags, ob.diag.flags);
    // New gains: the state carries over, only the gain terms change.
    let (mut a, mut b) = (m, m);
    let mut c = *m.config();
    c.gains.k2 = 45.0;
    c.gains.k3 = 80.0;
    c.d_pa0.max = 1.0e5;
    b.set_config(c).unwrap();
    assert_eq!((a.d_f0(), a.d_pa0()), (b.d_f0(), b.d_pa0()));
    assert_eq!(a.s.reg.output(), b.s.reg.output());
    assert_eq!(a.s.rls, b.s.rls);
    let (oa, ob) = (a.update(&meas, &r, 1e-3), b.update(&meas, &r, 1e-3));
    let (da, db) = (oa.diag, ob.diag);
    assert_eq!((da.z1, da.z2, da.c_q), (db.z1, db.z2, db.c_q));
    assert!((da.acc_estimate - db.acc_estimate).abs() < 1e-9);
    assert_eq!(
        (da.d_f0, da.p_ada, da.friction),
        (db.d_f0, db.p_ada, db.friction)
    );
    let m_a = c.mass / c.cylinder.area;
    assert!((db.p_ads1 - (-m_a * 45.0 * db.z2)).abs() < 1e-9);
    assert!((db.q_mds1 * 60.0 - da.q_mds1 * 80.0 * (db.z3 / da.z3)).abs() < 1e-15);
    assert!(db.d_pa0 <= 1.0e5);
    assert!(!ob.diag.flags.contains(FaultFlags::RECOVERING));
    // A rejected config changes nothing.
    let mut bad = c;
    bad.gains.eps3 = 0.0;
    let e = b.set_config(bad).unwrap_err();
    assert!(e.is_at("gains.eps3"), "{e}");
    assert_eq!(b.config().gains.k2, 45.0);
}

#[test]
fn reset_returns_to_the_initial_state() {
    let (mut m, meas, r) = warmed_up(500);
    m.reset();
    let mut fresh = ArcMotion::new(ArcMotionConfig::sync_paper()).unwrap();
    assert_eq!(m.d_f0(), 0.0);
    assert_eq!(m.flow_coefficient(), 1.0);
    assert_eq!(m.last_command(), 5.0);
    assert_eq!(m.update(&meas, &r, 1e-3), fresh.update(&meas, &r, 1e-3));
}

/// SYNC eq. 40-41: the correction is added to the inverse's command
/// before the limits, and the saturation side is reported.
#[test]
fn command_correction_is_added_before_the_limits() {
    let (m, meas, r) = warmed_up(400);
    let base = { m }.update(&meas, &r, 1e-3);
    assert_eq!(base.saturation, Saturation::None);
    let u0 = base.diag.valve.inverse;
    for (corr, expect, sat) in [
        (0.7, u0 + 0.7, Saturation::None),
        (-0.4, u0 - 0.4, Saturation::None),
        (20.0, 10.0, Saturation::High),
        (-20.0, 0.0, Saturation::Low),
        (1e300, 10.0, Saturation::High),
    ] {
        let o = { m }.update_with_correction(&meas, &r, 1e-3, corr);
        assert_eq!(o.diag.valve.inverse, u0);
        assert!((o.command - expect).abs() < 1e-12, "{corr}: {}", o.command);
        assert_eq!(o.saturation, sat);
        assert_eq!(
            o.diag.flags.contains(FaultFlags::SATURATED),
            sat != Saturation::None
        );
        assert_eq!(o.diag.valve.correction, corr.clamp(-10.0, 10.0));
    }
    // Anti-windup: after a saturated tick the adaptation pauses.
    let mut c = m;
    c.update_with_correction(&meas, &r, 1e-3, 20.0);
    let (d_f0, d_pa0) = (c.d_f0(), c.d_pa0());
    let o = c.update(&meas, &r, 1e-3);
    assert!(o.diag.adaptation_frozen);
    assert_eq!((o.diag.d_f0, o.diag.d_pa0), (d_f0, d_pa0));
    let o = c.update(&meas, &r, 1e-3);
    assert!(!o.diag.adaptation_frozen);
    assert_ne!(o.diag.d_f0, d_f0);
}

/// Holding still, the valve is nearly closed: the regressor falls below
/// `min_excitation`, "RLS not excited" is flagged and C_q^ is frozen.
#[test]
fn rls_is_not_updated_without_excitation() {
    let dt = 1e-3;
    let mut m = ArcMotion::new(ArcMotionConfig::sync_paper()).unwrap();
    let mut p = ArcPressure::new(ArcPressureConfig::sync_paper()).unwrap();
    let pb = p_bd::<f64>();
    let hold = ArcMotionReference {
        motion: crate::trajectory::RefSample::at_rest(0.2),
        counter: pb,
    };
    let mut plant = Plant::new(
        PlantConfig::sync_paper().scale_conductance(1.2),
        [0.2, 0.0, pb.p, pb.p],
    );
    plant.state[2] = { m }.update(&plant.measure(), &hold, dt).diag.p_ad;
    let (mut idle, mut prev_cq) = (0, 1.0);
    for i in 0..1500 {
        let meas = plant.measure();
        let o = m.update(&meas, &hold, dt);
        let up = p.update(&meas, &pb, dt).command;
        if i > 200 && !o.diag.rls_excited {
            idle += 1;
            assert_eq!(o.diag.c_q, prev_cq);
            assert!(!o.diag.rls_updated);
        }
        prev_cq = o.diag.c_q;
        plant.advance(o.command, up, dt, 10);
    }
    assert!(idle > 1000, "{idle}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn update_never_panics_and_commands_stay_in_limits(ticks in hostile_ticks::<13>()) {
        let c = ArcMotionConfig::<f64>::sync_paper();
        let mut m = ArcMotion::new(c).unwrap();
        for t in ticks {
            let meas = measurement(&t);
            let r = ArcMotionReference {
                motion: crate::trajectory::RefSample { pos: t[5], vel: t[6], acc: t[7], jerk: t[8] },
                counter: PressureReference { p: t[9], rate: t[10] },
            };
            let o = m.update_with_correction(&meas, &r, t[11].abs() * 1e-2, t[12]);
            prop_assert!(o.command.is_finite() && (0.0..=10.0).contains(&o.command));
            prop_assert!(m.d_f0() >= c.d_f0.min && m.d_f0() <= c.d_f0.max);
            prop_assert!(m.d_pa0() >= c.d_pa0.min && m.d_pa0() <= c.d_pa0.max);
            let cq = m.flow_coefficient();
            prop_assert!((0.5..=2.0).contains(&cq));
        }
    }
}
