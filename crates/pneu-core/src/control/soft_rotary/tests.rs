extern crate std;
use super::*;
use crate::chamber::{Adiabatic, AdiabaticConfig, GasStream};
use crate::consts::{P_ATM, T_REF};
use crate::error::ErrorKind;
use crate::hysteresis::Mpi;
use crate::trajectory::{Sine, SineConfig, Trajectory};
use crate::valve::{PwmValve, PwmValveConfig};
use crate::volume::{K_L0_SOFT, K_L1_SOFT};
use pneu_testkit::XorShift64Star;
use proptest::prelude::*;
use std::vec::Vec;

const DEG: f64 = core::f64::consts::PI / 180.0;
/// Control period \[s\] and plant substeps per tick (20 kHz Euler).
const DT: f64 = 1.0e-3;
const SUB: usize = 20;
/// Regulator pressure [Pa abs] (about 100 kPa gauge).
const P_REG: f64 = 2.0e5;
/// True valve coefficients [l/(s bar)]: inside the bounds, away from the
/// initial estimate (the midpoints 0.57055, 0.03785).
const KC1_TRUE: f64 = 0.5720;
const KC0_TRUE: f64 = 0.0560;

/// The soft actuator plant (f64): adiabatic chamber (SOFT eq. 3,
/// `chamber::Adiabatic`) whose volume follows the rotation,
/// `V = K_l1 l + K_l0`, `l = L0 + K_L theta` (the `volume` preset's
/// coefficients), two PWM valves averaged over the period with the true
/// coefficients, and the rotation a first-order lag of the forward MPI
/// model (Table II, SI) of the gauge pressure. Explicit Euler.
struct Plant {
    p: f64,
    theta: f64,
    mpi: Mpi<f64, 10, 10>,
    charge: PwmValve<f64>,
    exhaust: PwmValve<f64>,
    gas: Adiabatic<f64>,
    /// Lag of the rotation \[s\].
    tau: f64,
    /// Rotation-independent volume instead of the soft chamber.
    rigid: Option<f64>,
}

const L0: f64 = 0.085;
/// Distance per rotation [m/rad]: 60 mm over 120 deg.
const K_L: f64 = 0.060 / (120.0 * DEG);

impl Plant {
    /// At rest at rotation `theta0` on the virgin loading curve.
    fn new(theta0: f64) -> Self {
        let params = MpiParams::<f64, 10, 10>::soft_table2_si();
        let p_gauge = MpiInverse::new(params).unwrap().inverse(theta0);
        let mut mpi = Mpi::new(params).unwrap();
        let theta = mpi.forward(p_gauge);
        let valve = PwmValve::new(
            PwmValveConfig::with_coefficients_l_per_s_bar(KC1_TRUE, KC0_TRUE, 0.35)
                .with_laminar_ratio(0.995),
        )
        .unwrap();
        Self {
            p: P_ATM + p_gauge,
            theta,
            mpi,
            charge: valve,
            exhaust: valve,
            gas: Adiabatic::new(AdiabaticConfig::air()).unwrap(),
            tau: 0.05,
            rigid: None,
        }
    }
    fn distance(&self) -> f64 {
        L0 + K_L * self.theta
    }
    fn volume(&self) -> f64 {
        self.rigid
            .unwrap_or(K_L1_SOFT * self.distance() + K_L0_SOFT)
    }
    /// Advances one control period with the duties held.
    fn step(&mut self, u1: f64, u2: f64) {
        let h = DT / SUB as f64;
        for _ in 0..SUB {
            let target = self.mpi.forward(self.p - P_ATM);
            let rate = (target - self.theta) / self.tau;
            let v = self.volume();
            let v_rate = if self.rigid.is_some() {
                0.0
            } else {
                K_L1_SOFT * K_L * rate
            };
            let q1 = self.charge.charge_flow(u1, P_REG, self.p, T_REF);
            let q2 = self.exhaust.exhaust_flow(u2, self.p, P_ATM, T_REF);
            let dp = self.gas.pressure_rate(
                self.p,
                GasStream {
                    mass_flow: q1,
                    temperature: T_REF,
                },
                GasStream {
                    mass_flow: q2,
                    temperature: T_REF,
                },
                v,
                v_rate,
            );
            self.p += h * dp;
            self.theta += h * rate;
        }
    }
}

/// The smooth reference: 20 -> 80 -> 20 deg, raised cosine at `hz`.
fn sine(hz: f64) -> Sine<f64> {
    Sine::new(SineConfig {
        amplitude: 30.0 * DEG,
        frequency_hz: hz,
        phase: -core::f64::consts::FRAC_PI_2,
        offset: 50.0 * DEG,
    })
    .unwrap()
}

/// Noise and sampling of one closed-loop run.
#[derive(Clone, Copy)]
struct Sensors {
    /// Pressure noise std \[Pa\].
    p_std: f64,
    /// ToF noise std \[m\].
    tof_std: f64,
    /// Control ticks per ToF sample.
    tof_every: usize,
    /// Spike window \[s\]: samples replaced by scattered spikes.
    spikes: Option<(f64, f64)>,
}

const CLEAN: Sensors = Sensors {
    p_std: 0.0,
    tof_std: 0.0,
    tof_every: 33,
    spikes: None,
};

/// One tick's record.
#[derive(Clone, Copy)]
struct Rec {
    t: f64,
    theta: f64,
    theta_d: f64,
    /// The plant's chamber volume [m^3].
    v_true: f64,
    u1: f64,
    u2: f64,
    diag: SoftRotaryDiagnostics<f64>,
}

/// Runs a closed loop of `secs` seconds with the controller in `T`.
fn run<T: Real>(
    config: SoftRotaryConfig<T>,
    reference: &dyn Fn(f64) -> (f64, f64),
    secs: f64,
    sensors: Sensors,
    plant: &mut Plant,
) -> Vec<Rec> {
    let mut ctrl = SoftRotary::new(config).unwrap();
    let mut rng = XorShift64Star(0x5eed_0001);
    let n = (secs / DT).round() as usize;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * DT;
        let (th_d, th_d_rate) = reference(t);
        let mut tof = None;
        if k % sensors.tof_every == 0 {
            let mut l = plant.distance() + sensors.tof_std * rng.next_normal();
            if let Some((a, b)) = sensors.spikes {
                if t >= a && t < b {
                    // A hand in the beam: scattered short readings.
                    l = 0.082 + 0.02 * rng.next_f64();
                }
            }
            tof = Some(T::of(l));
        }
        let meas = SoftRotaryMeasurement {
            theta_rad: T::of(plant.theta),
            pressure: T::of(plant.p + sensors.p_std * rng.next_normal()),
            p_reg: T::of(P_REG),
            tof_distance: tof,
        };
        let r = SoftRotaryReference {
            theta_rad: T::of(th_d),
            theta_rate_rad_s: T::of(th_d_rate),
            theta_accel_rad_s2: Default::default(),
        };
        let o = ctrl.update(&meas, &r, T::of(DT));
        let (u1, u2) = (o.u1.to_f64(), o.u2.to_f64());
        out.push(Rec {
            t,
            theta: plant.theta,
            theta_d: th_d,
            v_true: plant.volume(),
            u1,
            u2,
            diag: to_f64(&o.diag),
        });
        plant.step(u1, u2);
    }
    out
}

fn to_f64<T: Real>(d: &SoftRotaryDiagnostics<T>) -> SoftRotaryDiagnostics<f64> {
    let f = |x: T| x.to_f64();
    SoftRotaryDiagnostics {
        p_d: f(d.p_d),
        p_d_rate: f(d.p_d_rate),
        p_ff: f(d.p_ff),
        p_ff_rate: f(d.p_ff_rate),
        inverse_slope: f(d.inverse_slope),
        p_prop: f(d.p_prop),
        p_int: f(d.p_int),
        p_d_limited: d.p_d_limited,
        theta_rate: f(d.theta_rate),
        s: f(d.s),
        k_u1: f(d.k_u1),
        k_u2: f(d.k_u2),
        k_v: f(d.k_v),
        volume_term: f(d.volume_term),
        required_rate: f(d.required_rate),
        valve: d.valve,
        u_f: f(d.u_f),
        u_s1: f(d.u_s1),
        u_s2: f(d.u_s2),
        h: f(d.h),
        u_raw: f(d.u_raw),
        gamma_hat: d.gamma_hat.map(f),
        projection_active: d.projection_active,
        adapting: d.adapting,
        volume: f(d.volume),
        volume_rate: f(d.volume_rate),
        tof: d.tof.map(|o| match o {
            UpdateOutcome::Accepted { nis } => UpdateOutcome::Accepted { nis: f(nis) },
            UpdateOutcome::Rejected { nis } => UpdateOutcome::Rejected { nis: f(nis) },
            UpdateOutcome::OutOfRange => UpdateOutcome::OutOfRange,
            UpdateOutcome::Reacquired => UpdateOutcome::Reacquired,
            UpdateOutcome::Missing => UpdateOutcome::Missing,
        }),
        flags: d.flags,
    }
}

fn sine_ref(hz: f64) -> impl Fn(f64) -> (f64, f64) {
    let s = sine(hz);
    move |t| {
        let r = s.sample(t);
        (r.pos, r.vel)
    }
}

/// RMS of `x` over the records with `t >= from`.
fn rms(recs: &[Rec], from: f64, x: impl Fn(&Rec) -> f64) -> f64 {
    let v: Vec<f64> = recs.iter().filter(|r| r.t >= from).map(x).collect();
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The invariants every tick must satisfy: duties in `[0, duty_max]`, at
/// most one open, `^gamma` inside its bounds.
fn check_invariants(recs: &[Rec], cfg: &SoftRotaryConfig<f64>) {
    for r in recs {
        assert!(r.u1.is_finite() && r.u2.is_finite());
        assert!(
            (0.0..=cfg.duty_max).contains(&r.u1),
            "u1 {} at {}",
            r.u1,
            r.t
        );
        assert!(
            (0.0..=cfg.duty_max).contains(&r.u2),
            "u2 {} at {}",
            r.u2,
            r.t
        );
        assert!(r.u1 == 0.0 || r.u2 == 0.0, "both open at {}", r.t);
        for j in 0..2 {
            // The f32 estimate, widened, may sit on an f32-rounded bound.
            let tol = 1e-6 * cfg.gamma_max[j];
            assert!(
                r.diag.gamma_hat[j] >= cfg.gamma_min[j] - tol
                    && r.diag.gamma_hat[j] <= cfg.gamma_max[j] + tol,
                "gamma_hat[{j}] = {} at {}",
                r.diag.gamma_hat[j],
                r.t
            );
        }
    }
}

/// A mid-stroke volume for the fixed-volume mode: the soft chamber at
/// 50 deg.
fn mid_volume() -> f64 {
    K_L1_SOFT * (L0 + K_L * 50.0 * DEG) + K_L0_SOFT
}

fn fixed_config(volume: f64) -> SoftRotaryConfig<f64> {
    SoftRotaryConfig::soft_paper().with_volume_mode(VolumeMode::Fixed { volume })
}

fn meas(theta: f64, p: f64) -> SoftRotaryMeasurement<f64> {
    SoftRotaryMeasurement {
        theta_rad: theta,
        pressure: p,
        p_reg: P_REG,
        tof_distance: None,
    }
}

fn reference(theta: f64, rate: f64) -> SoftRotaryReference<f64> {
    SoftRotaryReference {
        theta_rad: theta,
        theta_rate_rad_s: rate,
        theta_accel_rad_s2: Default::default(),
    }
}

#[test]
fn preset_holds_the_papers_values_in_si() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    c.validate().unwrap();
    // 1.5 kPa/deg and 1.5 kPa/(deg s).
    assert!((c.k_p * DEG - 1500.0).abs() < 1e-9);
    assert!((c.k_i * DEG - 1500.0).abs() < 1e-9);
    assert_eq!(c.k, 15.0);
    assert_eq!(c.duty_max, 1.0);
    // Gamma = 10 in (l/(s bar))^2 / MPa^2.
    for g in c.adaptation_gain {
        assert!((g * GAMMA_SCALE - 10.0).abs() < 1e-12);
    }
    let lsb = |x: f64| x / L_PER_S_BAR;
    assert!((lsb(c.gamma_min[0]) - 0.5661).abs() < 1e-12);
    assert!((lsb(c.gamma_min[1]) - 0.0073).abs() < 1e-12);
    assert!((lsb(c.gamma_max[0]) - 0.5750).abs() < 1e-12);
    assert!((lsb(c.gamma_max[1]) - 0.0684).abs() < 1e-12);
    // The initial estimate is the middle of the box.
    let ctrl = SoftRotary::new(c).unwrap();
    let g = ctrl.gamma_hat();
    assert!((lsb(g[0]) - 0.5 * (0.5661 + 0.5750)).abs() < 1e-12);
    assert!((lsb(g[1]) - 0.5 * (0.0073 + 0.0684)).abs() < 1e-12);
    // f32 instantiates the same preset.
    SoftRotary::new(SoftRotaryConfig::<f32>::soft_paper()).unwrap();
}

#[test]
fn validation_names_the_field() {
    let good = SoftRotaryConfig::<f64>::soft_paper();
    type Edit = fn(&mut SoftRotaryConfig<f64>);
    let cases: [(Edit, &str, ErrorKind); 16] = [
        (
            |c| c.hysteresis.w_h[0] = 0.0,
            "hysteresis.w_h",
            ErrorKind::NotPositive,
        ),
        (|c| c.k_p = -1.0, "k_p", ErrorKind::Negative),
        (|c| c.k_i = f64::NAN, "k_i", ErrorKind::NotFinite),
        (
            |c| c.rate_filter_hz = 0.0,
            "rate_filter_hz",
            ErrorKind::NotPositive,
        ),
        (|c| c.k = 0.0, "k", ErrorKind::NotPositive),
        (|c| c.epsilon = -1.0, "epsilon", ErrorKind::NotPositive),
        (
            |c| c.adaptation_gain[1] = 0.0,
            "adaptation_gain",
            ErrorKind::NotPositive,
        ),
        (
            |c| c.gamma_min[0] = 1.0,
            "gamma_min",
            ErrorKind::BoundsReversed,
        ),
        (
            |c| c.gamma_max[1] = 0.6e-8,
            "gamma_max",
            ErrorKind::NotInvertible,
        ),
        (
            |c| c.valve.k_c1 = 0.58e-8,
            "valve.k_c1",
            ErrorKind::OutOfRange,
        ),
        (|c| c.valve.b = 1.0, "valve.b", ErrorKind::OutOfRange),
        (
            |c| c.chamber.min_volume = 0.0,
            "chamber.min_volume",
            ErrorKind::NotPositive,
        ),
        (|c| c.duty_max = 1.5, "duty_max", ErrorKind::OutOfRange),
        (|c| c.p_d_max = 0.5e5, "p_d_min", ErrorKind::BoundsReversed),
        (
            |c| c.volume = VolumeMode::Fixed { volume: 0.0 },
            "volume.volume",
            ErrorKind::NotPositive,
        ),
        (
            |c| c.fault.latch_after = 0,
            "fault.latch_after",
            ErrorKind::NotPositive,
        ),
    ];
    for (edit, path, kind) in cases {
        let mut c = good;
        edit(&mut c);
        let e = SoftRotary::new(c).unwrap_err();
        assert!(e.is_at(path), "{path}: got {e}");
        assert_eq!(e.kind, kind, "{path}");
    }
    let mut c = good;
    if let VolumeMode::Variable(ref mut v) = c.volume {
        v.gate_nis = 0.0;
    }
    assert!(SoftRotary::new(c).unwrap_err().is_at("volume.gate_nis"));
}

/// One tick's terms recomputed from the documented formulas (eq. 17-22
/// with correction C6), for both valves; plugging the duty into eq. 17 with
/// the estimates as the truth gives `S' = -(^gamma_1/gamma_1,min)
/// (K + h^2/(4 eps)) S`.
#[test]
fn arc_terms_follow_eq18_and_the_derived_exhausting_law() {
    let v = mid_volume();
    let c = fixed_config(v);
    let (k, r, t) = (1.4, 287.0, T_REF);
    let iso = Iso6358::new(c.iso()).unwrap();
    for (p, want) in [(1.20e5, Valve::Charging), (1.60e5, Valve::Exhausting)] {
        let mut ctrl = SoftRotary::new(c).unwrap();
        // theta_d = theta = 45 deg, at rest: P_d = P_atm + Psi^-1(45 deg).
        let th = 45.0 * DEG;
        let o = ctrl.update(&meas(th, p), &reference(th, 0.0), DT);
        let d = o.diag;
        let p_ff = MpiInverse::new(c.hysteresis).unwrap().inverse(th);
        assert!((d.p_ff - p_ff).abs() < 1e-9);
        assert!((d.p_d - (P_ATM + p_ff)).abs() < 1e-6);
        assert_eq!(d.p_d_rate, 0.0);
        let s = p - d.p_d;
        assert!((d.s - s).abs() < 1e-6);
        assert_eq!(d.valve, want);
        // The estimate the law used (update adapts it afterwards).
        let g = d.gamma_hat;
        let ku1 = k * r * t / v * iso.flow_per_conductance(P_REG, p, t);
        let ku2 = k * r * t / v * iso.flow_per_conductance(p, P_ATM, t);
        // The same as the paper's rho0 k R T0 / V * P f(P, ...) at T = T0.
        let f2 = iso.flow_function(P_ATM / p);
        assert!((ku2 - 1.185 * k * r * t / v * p * f2).abs() < 1e-9 * ku2);
        assert!((d.k_u1 - ku1).abs() < 1e-9 * ku1);
        assert!((d.k_u2 - ku2).abs() < 1e-9 * ku2);
        let kv = k * p / v;
        assert!((d.k_v - kv).abs() < 1e-9 * kv);
        let dg = [
            c.gamma_max[0] - c.gamma_min[0],
            c.gamma_max[1] - c.gamma_min[1],
        ];
        let (uf, us1, us2, h, ku) = if want == Valve::Charging {
            let uf = ku1 * g[1] / (ku1 * g[0]);
            let h = (ku1 * uf).abs() * dg[0] + ku1 * dg[1] + kv * c.delta_v_max;
            let den = ku1 * c.gamma_min[0];
            (
                uf,
                -c.k * s / den,
                -h * h * s / (4.0 * c.epsilon * den),
                h,
                ku1,
            )
        } else {
            let uf = ku2 * g[1] / (ku2 * g[0]);
            let h = (ku2 * uf).abs() * dg[0] + ku2 * dg[1] + kv * c.delta_v_max;
            let den = ku2 * c.gamma_min[0];
            (
                uf,
                c.k * s / den,
                h * h * s / (4.0 * c.epsilon * den),
                h,
                ku2,
            )
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
        assert!(close(d.u_f, uf) && close(d.u_s1, us1) && close(d.u_s2, us2));
        assert!(close(d.h, h));
        let u = uf + us1 + us2;
        assert!(u > 0.0 && u < 1.0, "unsaturated case: {u}");
        let (u1, u2) = if want == Valve::Charging {
            (u, 0.0)
        } else {
            (0.0, u)
        };
        assert!(close(o.u1, u1) && close(o.u2, u2));
        // Eq. 17 with gamma = ^gamma, dl/dt = 0, P_d' = 0.
        let s_rate = if want == Valve::Charging {
            ku * (g[0] * u - g[1])
        } else {
            -ku * (g[0] * u - g[1])
        };
        let designed = -(g[0] / c.gamma_min[0]) * (c.k + h * h / (4.0 * c.epsilon)) * s;
        assert!(
            (s_rate - designed).abs() < 1e-6 * designed.abs(),
            "{s_rate} vs {designed}"
        );
        // The error shrinks: charging when the pressure is low,
        // exhausting when it is high.
        assert!(s_rate * s < 0.0);
    }
}

/// Rigid chamber (rotation-independent volume), fixed-volume mode with
/// that exact volume, PI off (so `P_d' = dPsi^-1(theta_d)/dt` is exact):
/// the true model, the only uncertainty is `gamma`, inside its bounds.
/// After a step of the reference (up: charging, down: exhausting), on
/// the interval where that valve acts alone, unclipped and above the
/// true dead duty, the measured one-tick map `S_{k+1} = c_k S_k + b_k`
/// satisfies the lemma's conditions (module doc) on every tick, and
/// `V_1 = S^2/2` obeys eq. 23b at every tick.
#[test]
fn pressure_error_obeys_eq23b_on_a_one_valve_interval() {
    let v = mid_volume();
    let mut c = fixed_config(v);
    c.k_p = 0.0;
    c.k_i = 0.0;
    let dead_true = KC0_TRUE / KC1_TRUE;
    for (from, to, valve) in [
        (20.0, 70.0, Valve::Charging),
        (70.0, 35.0, Valve::Exhausting),
    ] {
        let mut plant = Plant::new(from * DEG);
        plant.rigid = Some(v);
        let step = |t: f64| {
            if t < 0.1 {
                (from * DEG, 0.0)
            } else {
                (to * DEG, 0.0)
            }
        };
        let recs = run(c, &step, 0.4, CLEAN, &mut plant);
        check_invariants(&recs, &c);
        let acts = |r: &Rec| {
            let u = r.u1 + r.u2;
            r.diag.valve == valve && u == r.diag.u_raw && u >= dead_true && u < c.duty_max
        };
        // The interval: from the first such tick after the step to the
        // last one before it first stops (or the end of the run).
        let k0 = (100..recs.len()).find(|&k| acts(&recs[k])).unwrap();
        let k1 = (k0..recs.len() - 1)
            .find(|&k| !acts(&recs[k]))
            .unwrap_or(recs.len() - 1);
        assert!(k1 - k0 >= 30, "{valve:?}: interval of {} ticks", k1 - k0);
        let g1 = KC1_TRUE * L_PER_S_BAR;
        let q = (-2.0 * c.k * DT).exp();
        let rhs = c.epsilon / c.k * (1.0 - q);
        let mut worst = 0.0f64;
        for k in k0..k1 {
            let d = &recs[k].diag;
            let a = g1 / c.gamma_min[0] * (c.k + d.h * d.h / (4.0 * c.epsilon));
            let ck = 1.0 - a * DT;
            let bk = recs[k + 1].diag.s - ck * d.s;
            assert!(ck >= 0.0 && ck * ck < q, "{valve:?} tick {k}: c = {ck}");
            let lhs = bk * bk * q / (q - ck * ck);
            worst = worst.max(lhs / rhs);
            assert!(lhs <= rhs, "{valve:?} tick {k}: {lhs} > {rhs}");
        }
        // The bound itself (eq. 23b), at every tick of the interval.
        let v0 = 0.5 * recs[k0].diag.s.powi(2);
        for (i, r) in recs[k0..=k1].iter().enumerate() {
            let t = i as f64 * DT;
            let e = (-2.0 * c.k * t).exp();
            let bound = v0 * e + c.epsilon / (2.0 * c.k) * (1.0 - e);
            let v1 = 0.5 * r.diag.s.powi(2);
            assert!(
                v1 <= bound,
                "{valve:?} tick {}: V1 = {v1} > {bound}",
                k0 + i
            );
        }
        // A large initial error (well above the ultimate bound
        // sqrt(eps/K) = 8.2 kPa, so the bound has teeth), of the sign
        // that calls for this valve, and a small final one.
        let s0 = recs[k0].diag.s;
        let s1 = recs[k1].diag.s.abs();
        assert!(s0.abs() > 1.5 * (c.epsilon / c.k).sqrt(), "{valve:?}: {s0}");
        assert_eq!(s0 < 0.0, valve == Valve::Charging);
        assert!(s1 < 0.1 * (c.epsilon / c.k).sqrt(), "{valve:?}: {s1}");
        std::println!(
                "eq. 23b, {valve:?}: {} ticks, |S| {:.0} -> {s1:.0} Pa, worst b-condition ratio {worst:.3}",
                k1 - k0,
                s0.abs()
            );
    }
}

const NOISY: Sensors = Sensors {
    p_std: 200.0,
    tof_std: 0.002,
    tof_every: 33,
    spikes: None,
};

fn tracking_metrics(recs: &[Rec], from: f64) -> (f64, f64, f64) {
    let e = rms(recs, from, |r| (r.theta - r.theta_d) / DEG);
    let s = rms(recs, from, |r| r.diag.s);
    let u = rms(recs, from, |r| r.u1 + r.u2);
    (e, s, u)
}

/// The paper's controller in `T` on a 0.25 Hz sine for 12 s from 20 deg,
/// with `sensors`: the invariants hold, and after the first cycle the
/// rotation RMSE is under 1 deg and the S RMS under 2 kPa, with the
/// adaptation active. Returns the records.
fn tracks_the_sine<T: Real>(label: &str, sensors: Sensors) -> Vec<Rec> {
    let mut plant = Plant::new(20.0 * DEG);
    let recs = run(
        SoftRotaryConfig::<T>::soft_paper(),
        &sine_ref(0.25),
        12.0,
        sensors,
        &mut plant,
    );
    check_invariants(&recs, &SoftRotaryConfig::<f64>::soft_paper());
    // After the first cycle: rotation RMSE [deg], S RMS [Pa], PWM RMS.
    let (e, s, u) = tracking_metrics(&recs, 4.0);
    std::println!("{label}: rotation RMSE {e:.3} deg, S RMS {s:.0} Pa, PWM RMS {u:.3}");
    assert!(e < 1.0, "{label}: rotation RMSE {e} deg");
    assert!(s < 2.0e3, "{label}: S RMS {s} Pa");
    assert!(recs.iter().any(|r| r.diag.adapting));
    recs
}

#[test]
fn tracks_a_smooth_reference_f64() {
    for (name, sensors) in [("f64 clean", CLEAN), ("f64 noisy", NOISY)] {
        let recs = tracks_the_sine::<f64>(name, sensors);
        assert!(recs.iter().any(|r| r.u1 > 0.0) && recs.iter().any(|r| r.u2 > 0.0));
    }
}

#[test]
fn tracks_a_smooth_reference_f32() {
    tracks_the_sine::<f32>("f32 noisy", NOISY);
}

/// Both volume modes on the same soft plant, sensors and reference; the
/// PWM RMS of each is reported, not ranked.
#[test]
fn variable_and_fixed_volume_modes_both_run() {
    for (name, cfg) in [
        ("variable", SoftRotaryConfig::<f64>::soft_paper()),
        ("fixed", fixed_config(mid_volume())),
    ] {
        let mut plant = Plant::new(20.0 * DEG);
        let recs = run(cfg, &sine_ref(0.25), 12.0, NOISY, &mut plant);
        check_invariants(&recs, &cfg);
        let (e, s, u) = tracking_metrics(&recs, 4.0);
        std::println!("{name} volume: rotation RMSE {e:.3} deg, S RMS {s:.0} Pa, PWM RMS {u:.3}");
        assert!(e < 1.5, "{name}: rotation RMSE {e} deg");
        if name == "fixed" {
            assert!(recs.iter().all(|r| r.diag.volume == mid_volume()));
            assert!(recs.iter().all(|r| r.diag.volume_rate == 0.0));
        } else {
            // The estimate follows the soft chamber.
            let vmin = recs
                .iter()
                .map(|r| r.diag.volume)
                .fold(f64::INFINITY, f64::min);
            let vmax = recs.iter().map(|r| r.diag.volume).fold(0.0, f64::max);
            assert!(vmax > 1.4 * vmin, "{vmin} .. {vmax}");
        }
    }
}

/// Bursts of scattered ToF readings (a hand in the beam): 0.5 s, and a
/// 2 s stress case. The estimator rejects them, `ESTIMATOR_DEGRADED` is
/// raised on those ticks and (nearly) no others, the law runs on through
/// the burst on the prediction, the volume estimate recovers after it,
/// and the tracking stays bounded: as good as without the burst for the
/// short one; for the long one (2 s of constant-velocity prediction
/// drifts the volume estimate to its range limits) degraded but stable,
/// and as good as the baseline once the samples are back.
#[test]
fn tof_spike_burst_does_not_destabilise() {
    let cfg = SoftRotaryConfig::<f64>::soft_paper();
    let mut plant = Plant::new(20.0 * DEG);
    let base = run(cfg, &sine_ref(0.25), 12.0, NOISY, &mut plant);
    // (burst, allowed RMSE during it as a multiple of the baseline)
    for (burst, during_factor) in [((5.0, 5.5), 1.2), ((5.0, 7.0), 5.0)] {
        let spiky = Sensors {
            spikes: Some(burst),
            ..NOISY
        };
        let mut plant = Plant::new(20.0 * DEG);
        let recs = run(cfg, &sine_ref(0.25), 12.0, spiky, &mut plant);
        check_invariants(&recs, &cfg);
        let degraded: Vec<&Rec> = recs
            .iter()
            .filter(|r| r.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED))
            .collect();
        // Most samples of the burst are gated out (a few may fall inside
        // the gate by chance).
        let samples = ((burst.1 - burst.0) / (33.0 * DT)) as usize;
        let inside = degraded
            .iter()
            .filter(|r| r.t >= burst.0 && r.t < burst.1)
            .count();
        assert!(inside > samples / 2, "{inside} of {samples}");
        // Outside the burst: the samples refused while the estimate
        // re-converges after it (the prediction drifted), and the
        // 3-sigma gate's ordinary false alarms (0.27 % of samples).
        let settle = burst.1 + 1.0;
        let stray = degraded
            .iter()
            .filter(|r| r.t < burst.0 || r.t >= settle)
            .count();
        let others = (12.0 - (settle - burst.0)) / (33.0 * DT);
        assert!((stray as f64) < 0.01 * others + 1.0, "{stray}");
        // The law ran on every tick (no bad tick, no latch).
        assert!(recs
            .iter()
            .all(|r| !r.diag.flags.contains(FaultFlags::BAD_INPUT)));
        // The volume estimate is back on the plant's volume.
        let v_err = rms(&recs, settle, |r| (r.diag.volume - r.v_true) / r.v_true);
        let v_err_base = rms(&base, settle, |r| (r.diag.volume - r.v_true) / r.v_true);
        assert!(v_err < 0.05 && v_err < 2.0 * v_err_base + 0.005, "{v_err}");
        let window = |recs: &[Rec], a: f64, b: f64| {
            let w: Vec<Rec> = recs
                .iter()
                .filter(|r| r.t >= a && r.t < b)
                .copied()
                .collect();
            rms(&w, a, |r| (r.theta - r.theta_d) / DEG)
        };
        let (a, b) = (burst.0, burst.1 + 0.5);
        let (e_base, e_burst) = (window(&base, a, b), window(&recs, a, b));
        let (e_base2, e_after) = (window(&base, 8.0, 12.0), window(&recs, 8.0, 12.0));
        std::println!(
            "ToF burst {:.1} s: {} degraded ticks ({inside} in the burst, {stray} stray), \
                 rotation RMSE {e_burst:.3} deg during (baseline {e_base:.3}), {e_after:.3} \
                 after (baseline {e_base2:.3}), volume error RMS after {v_err:.4}",
            burst.1 - burst.0,
            degraded.len()
        );
        assert!(
            e_burst < during_factor * e_base + 0.1,
            "{e_burst} vs {e_base}"
        );
        assert!(e_after < 1.2 * e_base2 + 0.1, "{e_after} vs {e_base2}");
        let p_max = recs
            .iter()
            .map(|r| r.diag.p_d + r.diag.s)
            .fold(0.0, f64::max);
        assert!(p_max < P_REG);
    }
}

/// Drives `ctrl` on the soft plant along the sine for `ticks` ticks
/// (clean sensors, ToF every 33 ticks); returns the last output.
/// The paper's controller after `ticks` ticks of [`drive`] on the plant
/// from 20 deg, with the plant it left and its last output.
fn driven(ticks: usize) -> (SoftRotary<f64>, Plant, SoftRotaryOutput<f64>) {
    let mut ctrl = SoftRotary::new(SoftRotaryConfig::soft_paper()).unwrap();
    let mut plant = Plant::new(20.0 * DEG);
    let last = drive(&mut ctrl, &mut plant, 0, ticks);
    (ctrl, plant, last)
}

fn drive(
    ctrl: &mut SoftRotary<f64>,
    plant: &mut Plant,
    t0: usize,
    ticks: usize,
) -> SoftRotaryOutput<f64> {
    let r = sine_ref(0.25);
    let mut last = None;
    for k in t0..t0 + ticks {
        let (th, rate) = r(k as f64 * DT);
        let mut m = meas(plant.theta, plant.p);
        if k % 33 == 0 {
            m.tof_distance = Some(plant.distance());
        }
        let o = ctrl.update(&m, &reference(th, rate), DT);
        plant.step(o.u1, o.u2);
        last = Some(o);
    }
    last.unwrap()
}

#[test]
fn pi_raises_the_pressure_when_the_rotation_lags() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let th_d = 45.0 * DEG;
    let lag = 0.05;
    let mut on = SoftRotary::new(c).unwrap();
    let mut lagging = SoftRotary::new(c).unwrap();
    let a = on
        .update(&meas(th_d, 1.3e5), &reference(th_d, 0.0), DT)
        .diag;
    let b = lagging
        .update(&meas(th_d - lag, 1.3e5), &reference(th_d, 0.0), DT)
        .diag;
    // P_d grows by K_p e + K_i e dt, P_d' by K_i e (first tick: the
    // rate filter starts at the sample, theta' = 0).
    let dp = b.p_d - a.p_d;
    assert!((dp - (c.k_p * lag + c.k_i * lag * DT)).abs() < 1e-6, "{dp}");
    assert!(dp > 0.0);
    assert!((b.p_d_rate - a.p_d_rate - c.k_i * lag).abs() < 1e-6);
    // Closed loop: the PI with this sign reduces the tracking error of
    // the feedforward alone.
    let mut ff_only = c;
    ff_only.k_p = 0.0;
    ff_only.k_i = 0.0;
    let mut e = [0.0; 2];
    for (i, cfg) in [c, ff_only].into_iter().enumerate() {
        let mut plant = Plant::new(20.0 * DEG);
        let recs = run(cfg, &sine_ref(0.25), 8.0, CLEAN, &mut plant);
        e[i] = tracking_metrics(&recs, 4.0).0;
    }
    std::println!(
        "rotation RMSE: PI + feedforward {:.3} deg, feedforward alone {:.3} deg",
        e[0],
        e[1]
    );
    assert!(e[0] < 0.5 * e[1], "{e:?}");
}

/// Fig. 3's `Psi^-1(theta_d)` against the printed eq. 16a's
/// `Psi^-1(x_1)` (the measured rotation), both with the PI off: the
/// reference's inverse tracks; the measured rotation's inverse asks for
/// the pressure the plant already has, and the rotation stays put.
#[test]
fn inverse_of_the_reference_is_the_feedforward() {
    let mut c = SoftRotaryConfig::<f64>::soft_paper();
    c.k_p = 0.0;
    c.k_i = 0.0;
    let r = sine_ref(0.25);
    let mut e = [0.0; 2];
    let mut travel = [0.0; 2];
    for (i, literal) in [false, true].into_iter().enumerate() {
        let mut ctrl = SoftRotary::new(c).unwrap();
        let mut plant = Plant::new(20.0 * DEG);
        let (mut sum, mut n, mut hi) = (0.0, 0.0, 0.0f64);
        for k in 0..8000 {
            let t = k as f64 * DT;
            let (th_d, rate) = r(t);
            let fed = if literal {
                reference(plant.theta, ctrl.state().rate_filter.vel)
            } else {
                reference(th_d, rate)
            };
            let mut m = meas(plant.theta, plant.p);
            if k % 33 == 0 {
                m.tof_distance = Some(plant.distance());
            }
            let o = ctrl.update(&m, &fed, DT);
            plant.step(o.u1, o.u2);
            if t >= 4.0 {
                sum += ((plant.theta - th_d) / DEG).powi(2);
                n += 1.0;
            }
            hi = hi.max(plant.theta / DEG);
        }
        e[i] = (sum / n).sqrt();
        travel[i] = hi - 20.0;
    }
    std::println!(
            "feedforward alone: Psi^-1(theta_d) RMSE {:.2} deg (travel {:.1} deg), Psi^-1(theta) RMSE {:.2} deg (travel {:.1} deg)",
            e[0], travel[0], e[1], travel[1]
        );
    assert!(e[0] < 3.0, "{e:?}");
    assert!(travel[0] > 55.0 && travel[1] < 2.0, "{travel:?}");
    assert!(e[1] > 10.0 * e[0]);
}

/// `P_ff' = slope * theta_d'` is the rate of the inverse model's output
/// along the reference: it matches the per-tick increments of `P_ff` to
/// first order on every tick without a corner, and is one-sided at the
/// corners.
#[test]
fn feedforward_rate_matches_the_inverse_model_increments() {
    let c = fixed_config(mid_volume());
    let mut ctrl = SoftRotary::new(c).unwrap();
    let r = sine_ref(0.25);
    let mut prev: Option<SoftRotaryDiagnostics<f64>> = None;
    let (mut ok, mut total) = (0usize, 0usize);
    for k in 0..8000 {
        let (th, rate) = r(k as f64 * DT);
        let d = ctrl.update(&meas(th, 1.3e5), &reference(th, rate), DT).diag;
        if let Some(p) = prev {
            // The increment over the tick, against the mean of the
            // one-sided rates at both ends (trapezoid: exact for a
            // constant slope and a linear reference rate).
            if p.inverse_slope == d.inverse_slope && p.p_ff_rate.abs() > 1.0 {
                let inc = (d.p_ff - p.p_ff) / DT;
                let mean = 0.5 * (p.p_ff_rate + d.p_ff_rate);
                assert!(
                    (inc - mean).abs() < 1e-3 * mean.abs() + 1e-3,
                    "tick {k}: {inc} vs {mean}"
                );
                ok += 1;
            }
            total += 1;
        }
        prev = Some(d);
    }
    // Corners (a play reaching its edge, a deadzone engaging, the
    // reversals) are a small fraction of the ticks.
    assert!(ok as f64 > 0.9 * total as f64, "{ok} of {total}");
}

#[test]
fn fault_handling_holds_latches_and_recovers_without_a_jump() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let (mut ctrl, plant, last) = driven(700);
    assert!(last.u1 + last.u2 > 0.0, "a valve is open before the fault");
    let twin = ctrl;
    let st = ctrl.state();
    let (th_d, rate) = sine_ref(0.25)(0.7);
    let good_m = meas(plant.theta, plant.p);
    let good_r = reference(th_d, rate);
    let mut bad_m = good_m;
    bad_m.theta_rad = f64::NAN;
    let mut bad_r = good_r;
    bad_r.theta_rad = f64::INFINITY;
    let mut p_out = good_m;
    p_out.pressure = 5.0e6;
    let mut reg_inf = good_m;
    reg_inf.p_reg = f64::INFINITY;
    let mut th_out = good_m;
    th_out.theta_rad = 10.0;
    let cases: [(
        SoftRotaryMeasurement<f64>,
        SoftRotaryReference<f64>,
        f64,
        FaultFlags,
    ); 8] = [
        (bad_m, good_r, DT, FaultFlags::BAD_MEASUREMENT),
        (good_m, good_r, 0.0, FaultFlags::BAD_PERIOD),
        (good_m, good_r, f64::NAN, FaultFlags::BAD_PERIOD),
        (good_m, good_r, -DT, FaultFlags::BAD_PERIOD),
        (good_m, bad_r, DT, FaultFlags::BAD_REFERENCE),
        (p_out, good_r, DT, FaultFlags::BAD_MEASUREMENT),
        (reg_inf, good_r, DT, FaultFlags::BAD_MEASUREMENT),
        (
            th_out,
            good_r,
            f64::INFINITY,
            FaultFlags::BAD_MEASUREMENT | FaultFlags::BAD_PERIOD,
        ),
    ];
    for (i, (m, r, dt, cause)) in cases.iter().enumerate() {
        let o = ctrl.update(m, r, *dt);
        assert!(
            o.diag.flags.contains(FaultFlags::BAD_INPUT | *cause),
            "case {i}"
        );
        // Nothing moved: no integral, filter, inverse, estimate, gamma.
        assert_eq!(ctrl.state(), st, "case {i}");
        if i + 1 < c.fault.latch_after as usize {
            // Held.
            assert_eq!((o.u1, o.u2), (last.u1, last.u2), "case {i}");
            assert!(!o.diag.flags.contains(FaultFlags::LATCHED));
        } else {
            // Latched: both valves closed.
            assert_eq!((o.u1, o.u2), (0.0, 0.0), "case {i}");
            assert!(o.diag.flags.contains(FaultFlags::LATCHED));
        }
    }
    // Recovery: the law runs from the held state (the same law output
    // as a twin that never saw the bad ticks), and the command ramps up
    // from closed over `recovery_ticks` ticks.
    let mut twin = twin;
    let o = ctrl.update(&good_m, &good_r, DT);
    let t = twin.update(&good_m, &good_r, DT);
    assert_eq!(o.diag.u_raw, t.diag.u_raw);
    // Everything advanced like the twin's, except `^gamma`: the valve
    // gets the ramp, not the law, so there is no adaptation while
    // recovering (the twin adapted).
    let (sc, mut st_twin) = (ctrl.state(), twin.state());
    assert!(t.diag.adapting && !o.diag.adapting);
    assert_eq!(sc.gamma_hat, st.gamma_hat);
    st_twin.gamma_hat = sc.gamma_hat;
    assert_eq!(sc, st_twin);
    assert!(o.diag.flags.contains(FaultFlags::RECOVERING));
    let n = c.fault.recovery_ticks as f64;
    let v = |o: &SoftRotaryOutput<f64>| o.u1 - o.u2;
    let law = |o: &SoftRotaryOutput<f64>| match o.diag.valve {
        Valve::Charging => clamp_or(o.diag.u_raw, 0.0, 1.0, 0.0),
        Valve::Exhausting => -clamp_or(o.diag.u_raw, 0.0, 1.0, 0.0),
    };
    assert!((v(&o) - law(&o) / n).abs() < 1e-12);
    let mut prev = v(&o);
    for k in 2..=c.fault.recovery_ticks as usize + 1 {
        let o = ctrl.update(&good_m, &good_r, DT);
        let expected = if k as f64 <= n {
            law(&o) * k as f64 / n
        } else {
            law(&o)
        };
        assert!((v(&o) - expected).abs() < 1e-12, "tick {k}");
        assert!((v(&o) - prev).abs() <= 1.0 / n + 1e-12, "tick {k}: jump");
        assert_eq!(o.diag.flags.contains(FaultFlags::RECOVERING), k as f64 <= n);
        if k as f64 <= n {
            assert!(!o.diag.adapting);
            assert_eq!(ctrl.gamma_hat(), st.gamma_hat);
        }
        prev = v(&o);
    }
    // A non-finite ToF sample is not a bad tick: the law runs on the
    // prediction and flags the estimator.
    let mut m = good_m;
    m.tof_distance = Some(f64::NAN);
    let before = ctrl.state();
    let o = ctrl.update(&m, &good_r, DT);
    assert!(o.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED));
    assert!(!o.diag.flags.contains(FaultFlags::BAD_INPUT));
    assert_ne!(ctrl.state(), before);
    // An out-of-range ToF sample as well.
    m.tof_distance = Some(5.0);
    let o = ctrl.update(&m, &good_r, DT);
    assert!(o.diag.flags.contains(FaultFlags::ESTIMATOR_DEGRADED));
    assert_eq!(o.diag.tof, Some(UpdateOutcome::OutOfRange));
}

#[test]
fn bumpless_retuning_changes_only_the_retuned_terms() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let (ctrl, plant, _) = driven(1500);
    let (th_d, rate) = sine_ref(0.25)(1.5);
    let m = meas(plant.theta - 0.01, plant.p);
    let r = reference(th_d, rate);
    let st = ctrl.state();
    let mut a = ctrl;
    let base = a.update(&m, &r, DT).diag;
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * (1.0 + x.abs().max(y.abs()));
    // K doubled: only u_s1 changes (doubles).
    let mut b = ctrl;
    let mut c2 = c;
    c2.k = 2.0 * c.k;
    b.set_config(c2).unwrap();
    assert_eq!(b.state(), st);
    let d = b.update(&m, &r, DT).diag;
    assert!(close(d.p_d, base.p_d) && close(d.s, base.s) && close(d.u_f, base.u_f));
    assert!(close(d.h, base.h) && close(d.u_s2, base.u_s2));
    assert!(close(d.u_s1, 2.0 * base.u_s1));
    assert!(!d.flags.contains(FaultFlags::RECOVERING));
    // eps doubled: only u_s2 changes (halves).
    let mut b = ctrl;
    let mut c2 = c;
    c2.epsilon = 2.0 * c.epsilon;
    b.set_config(c2).unwrap();
    assert_eq!(b.state(), st);
    let d = b.update(&m, &r, DT).diag;
    assert!(close(d.u_s1, base.u_s1) && close(d.u_s2, 0.5 * base.u_s2));
    // K_i tripled: the integral term keeps its value, only this tick's
    // increment changes.
    let mut b = ctrl;
    let mut c2 = c;
    c2.k_i = 3.0 * c.k_i;
    b.set_config(c2).unwrap();
    assert_eq!(b.state(), st);
    let d = b.update(&m, &r, DT).diag;
    let e = r.theta_rad - m.theta_rad;
    assert!(close(
        d.p_int - st.integral,
        3.0 * (base.p_int - st.integral)
    ));
    assert!((d.p_int - base.p_int - 2.0 * c.k_i * e * DT).abs() < 1e-9);
    assert!((d.p_d - base.p_d - 2.0 * c.k_i * e * DT).abs() < 1e-9);
    // Gamma doubled: this tick's law is unchanged, the adaptation step
    // doubles.
    let mut b = ctrl;
    let mut c2 = c;
    c2.adaptation_gain = [2.0 * c.adaptation_gain[0], 2.0 * c.adaptation_gain[1]];
    b.set_config(c2).unwrap();
    let d = b.update(&m, &r, DT).diag;
    assert_eq!(d.u_raw, base.u_raw);
    assert!(base.adapting);
    for j in 0..2 {
        let step_a = a.gamma_hat()[j] - st.gamma_hat[j];
        let step_b = b.gamma_hat()[j] - st.gamma_hat[j];
        assert!(
            (step_b - 2.0 * step_a).abs() < 1e-6 * step_a.abs() + 1e-24,
            "{j}"
        );
    }
    // An invalid config is refused and changes nothing.
    let mut b = ctrl;
    let mut bad = c;
    bad.epsilon = f64::NAN;
    assert!(b.set_config(bad).unwrap_err().is_at("epsilon"));
    assert_eq!(b.state(), st);
    assert_eq!(b.config(), &c);
    // Switching the volume mode: fixed, then variable again (a new
    // estimator at its prior).
    let mut b = ctrl;
    b.set_config(fixed_config(mid_volume())).unwrap();
    assert!(b.state().volume.is_none());
    assert_eq!(b.state().gamma_hat, st.gamma_hat);
    b.set_config(c).unwrap();
    assert!(b.state().volume.is_some());
}

/// A change of the hysteresis model keeps the pressure history: the
/// forward play state recovered from the inverse state maps back to the
/// same inverse state (only the deadzone weights changed here, which
/// leave the plays alone).
#[test]
fn hysteresis_retune_carries_the_inverse_state() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let (mut ctrl, _, _) = driven(2600);
    let st = ctrl.state();
    // Same parameters through the carrying path: a round trip.
    let same = ctrl.carried_inverse(&c.hysteresis).unwrap();
    for i in 0..10 {
        assert!((same.state()[i] - st.inverse_plays[i]).abs() < 1e-6, "{i}");
    }
    assert!((same.output() - st.inverse_output).abs() < 1e-6);
    // New deadzone weights: the plays are kept.
    let mut c2 = c;
    c2.hysteresis.w_d[0] *= 1.1;
    ctrl.set_config(c2).unwrap();
    let st2 = ctrl.state();
    for i in 0..10 {
        assert!(
            (st2.inverse_plays[i] - st.inverse_plays[i]).abs() < 1e-6,
            "{i}"
        );
    }
    assert!((st2.inverse_output - st.inverse_output).abs() < 1e-6);
}

#[test]
fn reset_returns_to_the_initial_state() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let fresh = SoftRotary::new(c).unwrap();
    let mut ctrl = fresh;
    let mut plant = Plant::new(20.0 * DEG);
    drive(&mut ctrl, &mut plant, 0, 1000);
    assert_ne!(ctrl.state(), fresh.state());
    ctrl.reset();
    assert_eq!(ctrl.state(), fresh.state());
    let (m, r) = (meas(0.5, 1.3e5), reference(0.6, 0.1));
    let mut f = fresh;
    assert_eq!(ctrl.update(&m, &r, DT), f.update(&m, &r, DT));
}

/// With pressure noise (300 Pa), the valve selection flips far less
/// often with the preset hysteresis band than without, along the sine
/// and at a constant reference, at no cost in tracking.
#[test]
fn switching_band_stops_valve_chatter() {
    let hold = |_t: f64| (50.0 * DEG, 0.0);
    let sine = sine_ref(0.25);
    type Case<'a> = (&'a str, &'a dyn Fn(f64) -> (f64, f64), f64);
    let refs: [Case; 2] = [("sine", &sine, 20.0), ("constant", &hold, 50.0)];
    let preset = SoftRotaryConfig::<f64>::soft_paper().switch_band;
    for (name, r, start) in refs {
        let mut flips = [0usize; 2];
        let mut e = [0.0; 2];
        for (i, band) in [0.0, preset].into_iter().enumerate() {
            let mut c = SoftRotaryConfig::<f64>::soft_paper();
            c.switch_band = band;
            let mut plant = Plant::new(start * DEG);
            let sensors = Sensors {
                p_std: 300.0,
                ..NOISY
            };
            let recs = run(c, r, 6.0, sensors, &mut plant);
            check_invariants(&recs, &c);
            flips[i] = recs
                .windows(2)
                .filter(|w| w[0].diag.valve != w[1].diag.valve)
                .count();
            e[i] = tracking_metrics(&recs, 2.0).0;
        }
        std::println!(
                "{name}: valve selection flips in 6 s: {} without band, {} with {preset} Pa/s; rotation RMSE {:.3} / {:.3} deg",
                flips[0], flips[1], e[0], e[1]
            );
        assert!(flips[1] * 3 < flips[0], "{name}: {flips:?}");
        assert!(e[1] < 1.2 * e[0] + 0.05, "{name}: {e:?}");
    }
}

/// `^gamma` moves only on ticks where the law was applied as computed
/// and at or above the estimated dead duty (module doc), and then by the
/// projected law.
#[test]
fn adaptation_only_where_the_model_holds() {
    let c = SoftRotaryConfig::<f64>::soft_paper();
    let mut plant = Plant::new(20.0 * DEG);
    let recs = run(c, &sine_ref(0.25), 6.0, NOISY, &mut plant);
    let (mut on, mut off) = (0, 0);
    for w in recs.windows(2) {
        let (d, next) = (&w[0].diag, &w[1].diag);
        if d.adapting {
            let u = w[0].u1 + w[0].u2;
            assert_eq!(u, d.u_raw);
            assert!(d.u_raw * d.gamma_hat[0] >= d.gamma_hat[1]);
            on += 1;
        } else {
            assert_eq!(next.gamma_hat, d.gamma_hat);
            assert_eq!(d.projection_active, [false; 2]);
            off += 1;
        }
    }
    assert!(on > 1000 && off > 100, "{on} {off}");
}

/// Arbitrary values (normal, extreme, NaN, +-inf) for every input.
fn any_value(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => lo..hi,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => -1.0e12f64..1.0e12,
        1 => Just(0.0),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn update_is_total_and_in_limits(
        fixed in any::<bool>(),
        ticks in proptest::collection::vec(
            (
                any_value(-0.5, 2.5),
                any_value(0.9e5, 2.2e5),
                any_value(1.5e5, 2.5e5),
                proptest::option::of(any_value(0.07, 0.17)),
                any_value(-0.5, 2.5),
                any_value(-5.0, 5.0),
                prop_oneof![4 => Just(DT), 1 => any_value(0.0, 0.1)],
            ),
            1..120,
        ),
    ) {
        let c = if fixed { fixed_config(mid_volume()) } else { SoftRotaryConfig::soft_paper() };
        let mut ctrl = SoftRotary::new(c).unwrap();
        for (th, p, preg, tof, th_d, rate, dt) in ticks {
            let m = SoftRotaryMeasurement { theta_rad: th, pressure: p, p_reg: preg, tof_distance: tof };
            let o = ctrl.update(&m, &reference(th_d, rate), dt);
            prop_assert!(o.u1.is_finite() && o.u2.is_finite());
            prop_assert!((0.0..=1.0).contains(&o.u1) && (0.0..=1.0).contains(&o.u2));
            prop_assert!(o.u1 == 0.0 || o.u2 == 0.0);
            let g = ctrl.gamma_hat();
            for (j, gj) in g.iter().enumerate() {
                prop_assert!(*gj >= c.gamma_min[j] && *gj <= c.gamma_max[j]);
            }
            let pressures = c.pressure_min..=c.pressure_max;
            let good = dt.is_finite() && dt > 0.0 && th_d.is_finite() && rate.is_finite()
                && (c.theta_min..=c.theta_max).contains(&th)
                && (c.theta_min..=c.theta_max).contains(&th_d)
                && pressures.contains(&p)
                && pressures.contains(&preg);
            let bad = !good;
            prop_assert_eq!(o.diag.flags.contains(FaultFlags::BAD_INPUT), bad);
        }
    }
}

/// Correction C17: with `rotation_lag = tau`, the feedforward pressure
/// `Psi^-1(theta_d + tau theta_d')` driven through the same hysteresis
/// model and the lag `tau theta' + theta = Psi(P)` gives back `theta_d`;
/// the static `Psi^-1(theta_d)` (tau = 0) leaves the lag's phase error.
#[test]
fn lagged_feedforward_inverts_the_rotation_lag() {
    let tau = 0.05;
    let s = sine(1.0);
    let mut e = [0.0; 2];
    for (i, lag) in [0.0, tau].into_iter().enumerate() {
        let mut c = fixed_config(mid_volume());
        c.rotation_lag = lag;
        let mut ctrl = SoftRotary::new(c).unwrap();
        let mut mpi = Mpi::new(c.hysteresis).unwrap();
        let r0 = s.sample(0.0);
        let mut theta = mpi.forward(MpiInverse::new(c.hysteresis).unwrap().inverse(r0.pos));
        let (mut sum, mut n) = (0.0, 0.0);
        for k in 0..4000 {
            let t = k as f64 * DT;
            let r = s.sample(t);
            let fed = SoftRotaryReference {
                theta_rad: r.pos,
                theta_rate_rad_s: r.vel,
                theta_accel_rad_s2: r.acc,
            };
            let d = ctrl.update(&meas(r.pos, 1.3e5), &fed, DT).diag;
            // The chamber at the feedforward pressure, exact first-order lag.
            let eq = mpi.forward(d.p_ff);
            theta = eq + (theta - eq) * (-DT / tau).exp();
            if t >= 2.0 {
                sum += ((theta - s.sample(t + DT).pos) / DEG).powi(2);
                n += 1.0;
            }
        }
        e[i] = (sum / n).sqrt();
    }
    std::println!(
        "1 Hz, tau 50 ms: static RMSE {:.3} deg, lagged {:.3} deg",
        e[0],
        e[1]
    );
    assert!(e[0] > 5.0, "{e:?}");
    assert!(e[1] < 0.1 * e[0], "{e:?}");
}
