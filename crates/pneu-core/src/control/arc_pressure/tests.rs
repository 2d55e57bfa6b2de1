extern crate std;
use super::*;
use crate::chamber::Polytropic;
use crate::consts::P_ATM;
use crate::control::arc_motion::test_plant::{
    assert_error_at, assert_hold_then_latch, hostile_ticks, measurement, p_bd,
};
use crate::error::ErrorKind;
use crate::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};
use pneu_testkit::refusals;
use proptest::prelude::*;
use std::vec::Vec;

/// One chamber of the cylinder with its valve (SYNC eq. 4 with
/// pneu-core's models), the piston moving on a prescribed path; RK4 on
/// the pressure with the command held over each period.
struct ChamberSim<T: Real> {
    chamber: Chamber,
    cyl: Cylinder<T>,
    poly: Polytropic<T>,
    valve: ChamberValve<T>,
    p_s: T,
    /// Additive pressure-rate disturbance [Pa/s].
    d: T,
    p: T,
}

impl<T: Real> ChamberSim<T> {
    fn new(cfg: &ArcPressureConfig<T>, valve_scale: T, d: T, p0: T) -> Self {
        let mut v = cfg.valve;
        v.flow.conductance *= valve_scale;
        v.leak_conductance *= valve_scale;
        Self {
            chamber: cfg.chamber,
            cyl: Cylinder::new(cfg.cylinder).unwrap(),
            poly: Polytropic::new(cfg.gas).unwrap(),
            valve: ChamberValve::new(v).unwrap(),
            p_s: T::of(5.0e5 + P_ATM),
            d,
            p: p0,
        }
    }

    fn rate(&self, p: T, x: T, v: T, u: T) -> T {
        let (vol, rate) = match self.chamber {
            Chamber::A => (self.cyl.volume_a(x), self.cyl.volume_rate_a(x, v)),
            Chamber::B => (self.cyl.volume_b(x), self.cyl.volume_rate_b(x, v)),
        };
        let temp = self.poly.config().temperature;
        let f = self.valve.flow_command(u, self.p_s, T::of(P_ATM), p, temp);
        self.poly
            .pressure_rate(p, f.inflow(), f.outflow(), vol, rate)
            + self.d
    }

    /// Advances from `t` by `dt` in 10 RK4 steps, piston on `path(t) = (x, v)`.
    fn advance(&mut self, u: T, t: T, dt: T, path: &dyn Fn(T) -> (T, T)) {
        let h = dt / T::of(10.0);
        let half = h * T::of(0.5);
        let mut tt = t;
        for _ in 0..10 {
            let (x0, v0) = path(tt);
            let (xm, vm) = path(tt + half);
            let (x1, v1) = path(tt + h);
            let k1 = self.rate(self.p, x0, v0, u);
            let k2 = self.rate(self.p + half * k1, xm, vm, u);
            let k3 = self.rate(self.p + half * k2, xm, vm, u);
            let k4 = self.rate(self.p + h * k3, x1, v1, u);
            self.p += h / T::of(6.0) * (k1 + (k2 + k3) * T::of(2.0) + k4);
            tt += h;
        }
    }

    fn meas(&self, x: T, v: T) -> CylinderMeasurement<T> {
        let (p_a, p_b) = match self.chamber {
            Chamber::A => (self.p, T::of(3.0e5)),
            Chamber::B => (T::of(3.0e5), self.p),
        };
        CylinderMeasurement {
            x,
            v,
            p_a,
            p_b,
            p_s: self.p_s,
        }
    }
}

/// Runs the pressure loop at 1 kHz for `duration` s; returns (t, z) per
/// tick. Asserts at every tick: command in [0, 10] V, estimate in bounds.
fn run<T: Real>(
    cfg: ArcPressureConfig<T>,
    sim: &mut ChamberSim<T>,
    c_q: T,
    duration: f64,
    path: &dyn Fn(T) -> (T, T),
) -> Vec<(f64, f64)> {
    let mut ctl = ArcPressure::new(cfg).unwrap();
    ctl.set_flow_coefficient(c_q);
    let dt = T::of(1e-3);
    let r = p_bd::<T>();
    let n = (duration / 1e-3).round() as usize;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let t = T::of(i as f64 * 1e-3);
        let (x, v) = path(t);
        let o = ctl.update(&sim.meas(x, v), &r, dt);
        assert!(o.command.is_finite() && o.command >= T::zero() && o.command <= T::of(10.0));
        let d = o.diag.d_p0;
        assert!(d >= cfg.adaptation.min && d <= cfg.adaptation.max);
        out.push((t.to_f64(), o.diag.z.to_f64()));
        sim.advance(o.command, t, dt, path);
    }
    out
}

fn still<T: Real>(x: f64) -> impl Fn(T) -> (T, T) {
    move |_| (T::of(x), T::zero())
}

/// SYNC's step as the piston path (the motion loop's reference).
fn step_path<T: Real>() -> impl Fn(T) -> (T, T) {
    let s = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    move |t| {
        let r = s.sample(t);
        (r.pos, r.vel)
    }
}

/// The guaranteed transient of the module docs,
/// z^2 <= z0^2 e^(-2kt) + (eps/k)(1 - e^(-2kt)), from a 20 kPa error
/// either way, piston still, true model.
fn decays_at_rate_k<T: Real>() -> f64 {
    let cfg = ArcPressureConfig::<T>::sync_paper();
    let (k, eps) = (cfg.gains.k.to_f64(), cfg.gains.eps.to_f64());
    let mut worst: f64 = 0.0;
    for dz in [2.0e4, -2.0e4] {
        let p0 = p_bd::<T>().p + T::of(dz);
        let mut sim = ChamberSim::new(&cfg, T::one(), T::zero(), p0);
        let r = run(cfg, &mut sim, T::one(), 2.0, &still(0.25));
        let z0 = r[0].1;
        assert!((z0 - dz).abs() < 1.0);
        for &(t, z) in &r {
            let e = (-2.0 * k * t).exp();
            let bound = z0 * z0 * e + eps / k * (1.0 - e);
            if t > 0.0 {
                worst = worst.max(z * z / bound);
            }
            assert!(z * z <= bound, "t {t}: z {z}, bound {}", bound.sqrt());
        }
        // Asymptotic tracking (V_a' <= -k z^2 with d~ = 0): the
        // estimate's excursion during the transient unwinds too.
        let end = r.last().unwrap().1.abs();
        assert!(end < 1.0, "{end}");
    }
    worst
}

#[test]
fn pressure_error_decays_at_least_at_rate_k_f64() {
    let w = decays_at_rate_k::<f64>();
    std::println!("f64: max z^2 / bound {w:.3}");
}

#[test]
fn pressure_error_decays_at_least_at_rate_k_f32() {
    let w = decays_at_rate_k::<f32>();
    std::println!("f32: max z^2 / bound {w:.3}");
}

/// SYNC's point: the counter pressure stays near 0.2 MPa (gauge)
/// while the piston moves (the step to 0.3 m compresses chamber B), and
/// inside the ball sqrt(eps/k) of the guaranteed transient.
#[test]
fn counter_pressure_stays_in_a_band_while_the_piston_moves() {
    let cfg = ArcPressureConfig::<f64>::sync_paper();
    let ball = (cfg.gains.eps / cfg.gains.k).sqrt();
    let mut sim = ChamberSim::new(&cfg, 1.0, 0.0, p_bd::<f64>().p);
    let r = run(cfg, &mut sim, 1.0, 3.0, &step_path());
    let max_z = r.iter().fold(0.0f64, |a, x| a.max(x.1.abs()));
    std::println!("max |p_b - p_bd| = {max_z:.1} Pa (ball {ball:.0} Pa)");
    assert!(max_z < 200.0);
    assert!(max_z < ball);
}

/// A constant leak d = -5e4 Pa/s, piston still: without adaptation the
/// error settles at d / (k + h^2/(4 eps)) (the closed loop of the module
/// docs with d_p0~ = -d); with adaptation it goes to zero.
#[test]
fn adaptation_removes_the_error_of_a_constant_disturbance() {
    let d = -5.0e4;
    let mut cfg = ArcPressureConfig::<f64>::sync_paper();
    let k_total = cfg.gains.k + cfg.gains.h * cfg.gains.h / (4.0 * cfg.gains.eps);
    let p0 = p_bd::<f64>().p;
    let mut sim = ChamberSim::new(&cfg, 1.0, d, p0);
    let on = run(cfg, &mut sim, 1.0, 2.0, &still(0.25));
    cfg.adaptation.enabled = false;
    let mut sim = ChamberSim::new(&cfg, 1.0, d, p0);
    let off = run(cfg, &mut sim, 1.0, 2.0, &still(0.25));
    let (z_on, z_off) = (on.last().unwrap().1, off.last().unwrap().1);
    let predicted = d / k_total;
    std::println!(
        "steady error: adaptation on {z_on:.2} Pa, off {z_off:.1} Pa (predicted {predicted:.1})"
    );
    assert!(
        (z_off - predicted).abs() < 0.02 * predicted.abs(),
        "{z_off} vs {predicted}"
    );
    assert!(z_on.abs() < 0.01 * z_off.abs());
}

/// A valve 30 % more conductive than the model: with the true C_q
/// shared in, the loop tracks better than with the nominal one.
#[test]
fn flow_coefficient_is_used_by_the_inversion() {
    let cfg = ArcPressureConfig::<f64>::sync_paper();
    let p0 = p_bd::<f64>().p;
    let rms = |c_q: f64| {
        let mut sim = ChamberSim::new(&cfg, 1.3, 0.0, p0);
        let r = run(cfg, &mut sim, c_q, 3.0, &step_path());
        (r.iter().map(|x| x.1 * x.1).sum::<f64>() / r.len() as f64).sqrt()
    };
    let (nominal, shared) = (rms(1.0), rms(1.3));
    std::println!("rms |z|: C_q 1.0 {nominal:.2} Pa, 1.3 {shared:.2} Pa");
    assert!(shared < 0.5 * nominal);
    let mut ctl = ArcPressure::new(cfg).unwrap();
    ctl.set_flow_coefficient(5.0);
    assert_eq!(ctl.flow_coefficient(), 2.0);
    ctl.set_flow_coefficient(f64::NAN);
    assert_eq!(ctl.flow_coefficient(), 2.0);
    ctl.set_flow_coefficient(0.1);
    assert_eq!(ctl.flow_coefficient(), 0.5);
}

#[test]
fn config_errors_name_the_field() {
    let ok = ArcPressureConfig::<f64>::sync_paper();
    assert!(ArcPressure::new(ok).is_ok());
    let err_at = |c, path, kind| assert_error_at(ArcPressure::new(c), path, kind);
    refusals! { ok, |c| err_at;
        c.gains.k = -1.0 => "gains.k", ErrorKind::NotPositive;
        c.gains.eps = 0.0 => "gains.eps", ErrorKind::NotPositive;
        c.gains.h = -1.0 => "gains.h", ErrorKind::Negative;
        c.adaptation.max = -2.0e5 => "adaptation.min", ErrorKind::BoundsReversed;
        c.valve.u_neutral = 12.0 => "valve.u_neutral", ErrorKind::OutOfRange;
        c.gas.temperature = f64::NAN => "gas.temperature", ErrorKind::NotFinite;
        c.cylinder.area = 0.0 => "cylinder.area", ErrorKind::NotPositive;
        c.c_q_min = 0.0 => "c_q_min", ErrorKind::NotPositive;
        c.c_q_initial = 3.0 => "c_q_initial", ErrorKind::OutOfRange;
        c.limits.p_max = f64::INFINITY => "limits.p_max", ErrorKind::NotFinite;
        c.limits.position_margin = -0.1 => "limits.position_margin", ErrorKind::Negative;
        c.p_atm = 0.0 => "p_atm", ErrorKind::NotPositive;
        c.safe_command = -0.5 => "safe_command", ErrorKind::OutOfRange;
    }
}

/// The tick's terms recomputed from the module docs' formulas, for
/// chamber B and chamber A, with a C_q^ that is not 1; the model valve
/// at the command gives exactly the virtual flow q_md / C_q^.
#[test]
fn every_term_follows_the_documented_law() {
    for chamber in [Chamber::B, Chamber::A] {
        let mut cfg = ArcPressureConfig::<f64>::sync_paper();
        cfg.chamber = chamber;
        let mut ctl = ArcPressure::new(cfg).unwrap();
        ctl.set_flow_coefficient(1.15);
        let r = PressureReference {
            p: 3.0e5,
            rate: 4.0e4,
        };
        let meas = CylinderMeasurement {
            x: 0.12,
            v: -0.2,
            p_a: 3.02e5,
            p_b: 2.99e5,
            p_s: 6.0e5,
        };
        let dt = 1e-3;
        for _ in 0..5 {
            ctl.update(&meas, &r, dt);
        }
        let d_old = ctl.disturbance_estimate();
        let o = ctl.update(&meas, &r, dt);
        let d = o.diag;
        let close = |x: f64, y: f64, what: &str| {
            assert!(
                (x - y).abs() <= 1e-10 * (1.0 + x.abs().max(y.abs())),
                "{chamber:?} {what}: {x} vs {y}"
            )
        };
        let (a, l, dead) = (
            cfg.cylinder.area,
            cfg.cylinder.stroke,
            cfg.cylinder.dead_length,
        );
        let (p, vol, vol_rate) = match chamber {
            Chamber::A => (meas.p_a, a * (meas.x + dead), a * meas.v),
            Chamber::B => (meas.p_b, a * (l - meas.x + dead), -a * meas.v),
        };
        let g = cfg.gas;
        let rt = g.gas_constant * g.temperature;
        let z = p - r.p;
        close(d.z, z, "z");
        close(d.volume, vol, "V");
        close(d.volume_rate, vol_rate, "V'");
        close(
            d.d_p0 - d_old,
            dt * cfg.adaptation.gamma * z,
            "adaptation step",
        );
        close(d.q_mda_volume, g.alpha * p * vol_rate / rt, "volume term");
        close(d.q_mda_reference, vol * r.rate / rt, "reference term");
        close(d.q_mda_disturbance, -vol * d.d_p0 / rt, "disturbance term");
        close(
            d.q_mda,
            d.q_mda_volume + d.q_mda_reference + d.q_mda_disturbance,
            "q_mda",
        );
        close(d.q_mds1, -cfg.gains.k * z * vol / rt, "q_mds1");
        let kappa = cfg.gains.h * cfg.gains.h / (4.0 * cfg.gains.eps);
        close(d.q_mds2, -kappa * z * vol / rt, "q_mds2");
        close(d.q_md, d.q_mda + d.q_mds1 + d.q_mds2, "q_md");
        assert_eq!(d.c_q, 1.15);
        assert_eq!(o.saturation, Saturation::None);
        let valve = ChamberValve::new(cfg.valve).unwrap();
        let f = valve.flow_command(o.command, meas.p_s, cfg.p_atm, p, g.temperature);
        let q_m = g.alpha_in * f.inflow() - g.alpha_out * f.outflow();
        close(
            q_m * 1e3,
            d.q_md / 1.15 * 1e3,
            "virtual flow at the command",
        );
        // The leak-aware split: the closed valve's virtual flow.
        let f0 = valve.flow(0.0, meas.p_s, cfg.p_atm, p, g.temperature);
        close(
            d.valve.q_m_closed,
            g.alpha_in * f0.inflow() - g.alpha_out * f0.outflow(),
            "closed-valve virtual flow",
        );
    }
}

/// The leak-aware split reduces to q / alpha_in, q / alpha_out without
/// leakage, and is continuous and increasing with it.
#[test]
fn leak_aware_split_is_continuous_and_reduces_to_the_plain_split() {
    let cfg = ArcPressureConfig::<f64>::sync_paper();
    let g = cfg.gas;
    let alpha = [g.alpha_in, g.alpha_out, 1.0 / g.alpha_in, 1.0 / g.alpha_out];
    let (p_s, p_e, p, t) = (6.0e5, P_ATM, 3.0e5, g.temperature);
    let invert_virtual_flow = |valve: &ChamberValve<f64>, q, closed| {
        let drives = valve.drives_at(p_s, p_e, p, valve.temperature_factor(t));
        invert_virtual_flow_with(valve, q, alpha, 1.0, closed, &drives, 0.0)
    };
    let mut no_leak = cfg.valve;
    no_leak.leak_conductance = 0.0;
    let valve0 = ChamberValve::new(no_leak).unwrap();
    let closed0 = valve0.flow(0.0, p_s, p_e, p, t);
    for q in [-3e-3, -1e-4, 0.0, 2e-4, 4e-3] {
        let c = invert_virtual_flow(&valve0, q, &closed0);
        let plain = if q >= 0.0 {
            q / g.alpha_in
        } else {
            q / g.alpha_out
        };
        assert!((c.q_net - plain).abs() < 1e-18, "{q}");
    }
    let valve = ChamberValve::new(cfg.valve).unwrap();
    let closed = valve.flow(0.0, p_s, p_e, p, t);
    let q0 = g.alpha_in * closed.inflow() - g.alpha_out * closed.outflow();
    let net = |q: f64| invert_virtual_flow(&valve, q, &closed).q_net;
    assert!((net(q0 + 1e-12) - net(q0 - 1e-12)).abs() < 1e-11);
    assert!((net(q0) - (closed.inflow() - closed.outflow())).abs() < 1e-18);
    let mut prev = f64::NEG_INFINITY;
    for k in -50..=50 {
        let q = q0 + k as f64 * 1e-4;
        assert!(net(q) > prev);
        prev = net(q);
    }
}

/// The paper's controller after `ticks` ticks with the piston at 0.2 m
/// (moving) and p_b `dp` above the counter-pressure reference, with its
/// config, the reference and the measurement.
fn warmed_up(
    dp: f64,
    ticks: usize,
) -> (
    ArcPressureConfig<f64>,
    ArcPressure<f64>,
    PressureReference<f64>,
    CylinderMeasurement<f64>,
) {
    let cfg = ArcPressureConfig::<f64>::sync_paper();
    let mut ctl = ArcPressure::new(cfg).unwrap();
    let r = p_bd::<f64>();
    let meas = CylinderMeasurement {
        x: 0.2,
        v: 0.1,
        p_a: 4.0e5,
        p_b: r.p + dp,
        p_s: 6.0e5,
    };
    for _ in 0..ticks {
        ctl.update(&meas, &r, 1e-3);
    }
    (cfg, ctl, r, meas)
}

#[test]
fn bad_ticks_change_nothing_hold_then_latch_and_recover_without_a_jump() {
    let (cfg, mut ctl, r, meas) = warmed_up(800.0, 20);
    let d = ctl.disturbance_estimate();
    let nan_p_b = CylinderMeasurement {
        p_b: f64::NAN,
        ..meas
    };
    assert_hold_then_latch!(ctl, nan_p_b, meas, r, cfg.safe_command);
    for (m, rr, corr, flag) in [
        (
            CylinderMeasurement { x: -1.0, ..meas },
            r,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            CylinderMeasurement { p_s: 0.0, ..meas },
            r,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            CylinderMeasurement {
                v: f64::INFINITY,
                ..meas
            },
            r,
            0.0,
            FaultFlags::BAD_MEASUREMENT,
        ),
        (
            meas,
            PressureReference { p: -1.0, rate: 0.0 },
            0.0,
            FaultFlags::BAD_REFERENCE,
        ),
        (
            meas,
            PressureReference {
                p: r.p,
                rate: f64::NAN,
            },
            0.0,
            FaultFlags::BAD_REFERENCE,
        ),
        (meas, r, f64::INFINITY, FaultFlags::BAD_REFERENCE),
    ] {
        let o = ctl.update_with_correction(&m, &rr, 1e-3, corr);
        assert!(
            o.diag.flags.contains(flag | FaultFlags::LATCHED),
            "{flag:?}"
        );
        assert_eq!(o.command, cfg.safe_command);
    }
    assert_eq!(ctl.disturbance_estimate(), d);
    // p_a is not used by a chamber-B controller.
    let o = ctl.update(
        &CylinderMeasurement {
            p_a: f64::NAN,
            ..meas
        },
        &r,
        1e-3,
    );
    assert!(o.diag.flags.contains(FaultFlags::RECOVERING));
    assert!(!o.diag.flags.contains(FaultFlags::BAD_INPUT));
    let n = cfg.fault.recovery_ticks as f64;
    let law = o.diag.valve.command;
    assert!((o.command - (cfg.safe_command + (law - cfg.safe_command) / n)).abs() < 1e-12);
}

#[test]
fn retuning_keeps_the_state_and_reset_restores_it() {
    let (cfg, mut ctl, r, meas) = warmed_up(800.0, 20);
    ctl.set_flow_coefficient(1.2);
    let mut same = ctl;
    same.set_config(cfg).unwrap();
    let mut retuned = ctl;
    let mut c2 = cfg;
    c2.gains.k = 90.0;
    c2.c_q_max = 1.1;
    retuned.set_config(c2).unwrap();
    assert_eq!(retuned.disturbance_estimate(), ctl.disturbance_estimate());
    assert_eq!(retuned.flow_coefficient(), 1.1);
    let a = ctl.update(&meas, &r, 1e-3);
    assert_eq!(same.update(&meas, &r, 1e-3), a);
    let b = retuned.update(&meas, &r, 1e-3);
    assert_eq!(
        (b.diag.z, b.diag.d_p0, b.diag.q_mda),
        (a.diag.z, a.diag.d_p0, a.diag.q_mda)
    );
    assert!((b.diag.q_mds1 - a.diag.q_mds1 * 90.0 / 60.0).abs() < 1e-18);
    assert!(!b.diag.flags.contains(FaultFlags::RECOVERING));
    let mut bad = c2;
    bad.gains.k = f64::NAN;
    assert!(retuned.set_config(bad).unwrap_err().is_at("gains.k"));
    assert_eq!(retuned.config().gains.k, 90.0);
    ctl.reset();
    let mut fresh = ArcPressure::new(cfg).unwrap();
    assert_eq!(ctl.flow_coefficient(), 1.0);
    assert_eq!(ctl.update(&meas, &r, 1e-3), fresh.update(&meas, &r, 1e-3));
}

#[test]
fn command_correction_is_added_before_the_limits() {
    let (_, ctl, r, meas) = warmed_up(300.0, 0);
    let base = { ctl }.update(&meas, &r, 1e-3);
    let u0 = base.diag.valve.inverse;
    for (corr, expect, sat) in [
        (0.3, u0 + 0.3, Saturation::None),
        (30.0, 10.0, Saturation::High),
        (-30.0, 0.0, Saturation::Low),
    ] {
        let o = { ctl }.update_with_correction(&meas, &r, 1e-3, corr);
        assert!((o.command - expect).abs() < 1e-12);
        assert_eq!(o.saturation, sat);
        assert_eq!(
            o.diag.flags.contains(FaultFlags::SATURATED),
            sat != Saturation::None
        );
    }
    // Anti-windup: after a saturated tick the adaptation pauses.
    let mut c = ctl;
    c.update_with_correction(&meas, &r, 1e-3, 30.0);
    let d = c.disturbance_estimate();
    let o = c.update(&meas, &r, 1e-3);
    assert!(o.diag.adaptation_frozen);
    assert_eq!(o.diag.d_p0, d);
    let o = c.update(&meas, &r, 1e-3);
    assert!(!o.diag.adaptation_frozen);
    assert_ne!(o.diag.d_p0, d);
    // A demand the valve cannot meet saturates the inverse itself.
    let far = PressureReference {
        p: 1.1e6,
        rate: 0.0,
    };
    let o = { ctl }.update(&meas, &far, 1e-3);
    assert!(o.diag.valve.inverse_saturated);
    assert_eq!((o.command, o.saturation), (10.0, Saturation::High));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    #[test]
    fn update_never_panics_and_commands_stay_in_limits(ticks in hostile_ticks::<9>()) {
        let cfg = ArcPressureConfig::<f64>::sync_paper();
        let mut ctl = ArcPressure::new(cfg).unwrap();
        for t in ticks {
            let meas = measurement(&t);
            let r = PressureReference { p: t[5], rate: t[6] };
            let o = ctl.update_with_correction(&meas, &r, t[7].abs() * 1e-2, t[8]);
            prop_assert!(o.command.is_finite() && (0.0..=10.0).contains(&o.command));
            let d = ctl.disturbance_estimate();
            prop_assert!(d >= cfg.adaptation.min && d <= cfg.adaptation.max);
        }
    }
}
