//! Soak (RELIABILITY.md, "Core"): every controller, and the
//! RLS estimator inside ARC motion, runs for a long stretch of ticks with
//! noisy, poorly exciting inputs (a reference at rest, measurements at rest
//! plus noise, a regressor that barely moves). At every tick: the command is
//! finite and inside its limits, every estimate inside its bounds, the RLS
//! covariance symmetric, positive definite and under its trace bound, and no
//! subnormal number appears in the command, the estimates or the covariance
//! (subnormal arithmetic is what slows a long-running filter down: counting
//! them is timing-free evidence). The time of each tenth of the run is
//! measured too and the end of the run compared with its start.
//!
//! The normal test run does 10^5 ticks per controller; the 10^7-tick version
//! is `#[ignore]`d and runs with
//! `cargo test --release --test soak -- --ignored --nocapture`.

mod rel_common;

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::fault::FaultFlags;
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{PidPosition, PositionMeasurement, PositionReference};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::rls::SVector;
use pneu_core::rls::{Rls, RlsConfig};
use pneu_core::trajectory::RefSample;
use pneu_testkit::XorShift64Star;
use std::time::{Duration, Instant};

const SHORT: u64 = 100_000;
const LONG: u64 = 10_000_000;

/// xorshift64*: deterministic noise, roughly Gaussian (sum of 4 uniforms,
/// unit variance).
struct Noise(XorShift64Star);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0.next_signed()
    }
    fn gauss(&mut self) -> f64 {
        (self.uniform() + self.uniform() + self.uniform() + self.uniform()) * 0.866
    }
}

/// What a soak saw.
#[derive(Debug, Default)]
struct Report {
    ticks: u64,
    /// Subnormal values seen in commands, estimates, covariances.
    subnormals: u64,
    /// Ticks whose invariants failed (first few described in `failures`).
    bad: u64,
    failures: Vec<String>,
    /// Ticks the controller flagged as bad input, latched or non-finite
    /// (none expected: the inputs are plausible, so the law itself runs).
    faulted: u64,
    /// Wall time of each tenth of the run.
    chunks: Vec<Duration>,
}

impl Report {
    fn check(&mut self, ok: bool, what: impl FnOnce() -> String) {
        if !ok {
            self.bad += 1;
            if self.failures.len() < 5 {
                self.failures.push(what());
            }
        }
    }
    fn flags(&mut self, f: FaultFlags) {
        let bad = FaultFlags::BAD_INPUT
            .union(FaultFlags::LATCHED)
            .union(FaultFlags::NONFINITE_COMMAND);
        if f.intersects(bad) {
            self.faulted += 1;
        }
    }
    fn values(&mut self, xs: &[f64]) {
        self.subnormals += xs.iter().filter(|x| x.is_subnormal()).count() as u64;
    }
    fn assert_clean(&self, name: &str) {
        assert_eq!(
            self.bad, 0,
            "{name}: {} bad ticks: {:?}",
            self.bad, self.failures
        );
        assert_eq!(self.subnormals, 0, "{name}: subnormals in the state");
        assert_eq!(self.faulted, 0, "{name}: ticks flagged bad or latched");
        assert_eq!(self.chunks.len(), 10);
    }
    /// Slowdown over the run: the fastest of the last three tenths over the
    /// fastest of the first three (minima, because preemption on a shared
    /// machine only ever adds time).
    fn slowdown(&self) -> f64 {
        let min = |c: &[Duration]| c.iter().min().map_or(0.0, Duration::as_secs_f64);
        min(&self.chunks[7..]) / min(&self.chunks[..3]).max(1e-9)
    }
}

fn inside(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && x >= lo && x <= hi
}

/// Runs `tick(k, report)` `ticks` times in ten timed chunks.
fn run(ticks: u64, mut tick: impl FnMut(u64, &mut Report)) -> Report {
    let mut r = Report {
        ticks,
        ..Report::default()
    };
    let chunk = ticks / 10;
    for c in 0..10 {
        let t0 = Instant::now();
        for k in c * chunk..(c + 1) * chunk {
            tick(k, &mut r);
        }
        r.chunks.push(t0.elapsed());
    }
    r
}

fn cyl_at_rest(n: &mut Noise, x: f64) -> CylinderMeasurement<f64> {
    CylinderMeasurement {
        x: x + 1e-5 * n.gauss(),
        v: 1e-3 * n.gauss(),
        p_a: 3.0e5 + 500.0 * n.gauss(),
        p_b: 3.0e5 + 500.0 * n.gauss(),
        p_s: 6.0e5 + 1000.0 * n.gauss(),
    }
}

/// The ARC motion reference of the soak runs: at rest at 0.25 m, counter
/// pressure 3 bar (absolute).
fn held_at_quarter_metre() -> ArcMotionReference<f64> {
    ArcMotionReference {
        motion: RefSample::at_rest(0.25),
        counter: PressureReference {
            p: 3.0e5,
            rate: 0.0,
        },
    }
}

fn arc_pressure(ticks: u64) -> Report {
    let mut c = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
    let k = *c.config();
    let mut n = Noise(XorShift64Star(1));
    let r = PressureReference {
        p: 3.0e5,
        rate: 0.0,
    };
    run(ticks, |i, rep| {
        let out = c.update(&cyl_at_rest(&mut n, 0.25), &r, 1e-3);
        rep.flags(out.diag.flags);
        let (d, cq) = (c.disturbance_estimate(), c.flow_coefficient());
        rep.values(&[out.command, d, cq]);
        rep.check(
            inside(out.command, k.valve.u_min, k.valve.u_max)
                && inside(d, k.adaptation.min, k.adaptation.max)
                && inside(cq, k.c_q_min, k.c_q_max),
            || format!("tick {i}: u {} d {d} c_q {cq}", out.command),
        );
    })
}

fn arc_motion(ticks: u64) -> Report {
    let mut c = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).unwrap();
    let k = *c.config();
    let mut n = Noise(XorShift64Star(2));
    let r = held_at_quarter_metre();
    run(ticks, |i, rep| {
        let out = c.update(&cyl_at_rest(&mut n, 0.25), &r, 1e-3);
        rep.flags(out.diag.flags);
        let est = [c.d_f0(), c.d_pa0(), c.flow_coefficient()];
        rep.values(&[out.command, est[0], est[1], est[2]]);
        rep.check(
            inside(out.command, k.valve.u_min, k.valve.u_max)
                && inside(est[0], k.d_f0.min, k.d_f0.max)
                && inside(est[1], k.d_pa0.min, k.d_pa0.max)
                && inside(est[2], k.c_q.rls.theta_min[0], k.c_q.rls.theta_max[0]),
            || format!("tick {i}: u {} estimates {est:?}", out.command),
        );
    })
}

fn sync_pair(ticks: u64) -> Report {
    let mut c = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
    let mut n = Noise(XorShift64Star(3));
    let ArcMotionReference { motion, counter } = held_at_quarter_metre();
    let r = SyncPairReference { motion, counter };
    run(ticks, |i, rep| {
        let m = [cyl_at_rest(&mut n, 0.25), cyl_at_rest(&mut n, 0.2501)];
        let out = c.update(&m, &r, 1e-3);
        rep.flags(out.flags);
        let mut ok = out.sync.correction.is_finite();
        for j in 0..2 {
            let (mo, pr) = (&c.motion()[j], &c.pressure()[j]);
            let (km, kp) = (mo.config(), pr.config());
            ok &= inside(out.commands[j][0], km.valve.u_min, km.valve.u_max)
                && inside(out.commands[j][1], kp.valve.u_min, kp.valve.u_max)
                && inside(mo.d_f0(), km.d_f0.min, km.d_f0.max)
                && inside(mo.d_pa0(), km.d_pa0.min, km.d_pa0.max)
                && inside(
                    mo.flow_coefficient(),
                    km.c_q.rls.theta_min[0],
                    km.c_q.rls.theta_max[0],
                )
                && inside(
                    pr.disturbance_estimate(),
                    kp.adaptation.min,
                    kp.adaptation.max,
                );
            rep.values(&[
                out.commands[j][0],
                out.commands[j][1],
                mo.d_f0(),
                mo.d_pa0(),
                mo.flow_coefficient(),
                pr.disturbance_estimate(),
            ]);
        }
        rep.values(&[out.sync.correction]);
        rep.check(ok, || format!("tick {i}: {:?}", out.commands));
    })
}

fn pid_position(ticks: u64) -> Report {
    let mut c = PidPosition::new(rel_common::pid_position_config()).unwrap();
    let mut n = Noise(XorShift64Star(4));
    let r = PositionReference { x: 0.25, v: 0.0 };
    run(ticks, |i, rep| {
        let (x, v) = (0.25 + 1e-5 * n.gauss(), 1e-3 * n.gauss());
        let out = c.update(&PositionMeasurement { x, v }, &r, 1e-3);
        rep.flags(out.flags);
        rep.values(&[out.command, out.terms.output]);
        rep.check(inside(out.command, 0.0, 10.0), || {
            format!("tick {i}: {}", out.command)
        });
    })
}

fn soft_rotary(ticks: u64) -> Report {
    let cfg = SoftRotaryConfig::<f64>::soft_paper();
    let mut c: SoftRotary<f64> = SoftRotary::new(cfg).unwrap();
    let mut n = Noise(XorShift64Star(5));
    run(ticks, |i, rep| {
        let tof = (i % 33 == 0).then(|| 0.06 + 2e-4 * n.gauss());
        let out = c.update(
            &SoftRotaryMeasurement {
                theta_rad: 1.0 + 1e-3 * n.gauss(),
                pressure: 1.4e5 + 200.0 * n.gauss(),
                p_reg: 2.5e5,
                tof_distance: tof,
            },
            &SoftRotaryReference {
                theta_rad: 1.0,
                theta_rate_rad_s: 0.0,
                theta_accel_rad_s2: Default::default(),
            },
            1e-3,
        );
        rep.flags(out.diag.flags);
        let g = c.gamma_hat();
        let st = c.state();
        rep.values(&[out.u1, out.u2, g[0], g[1], st.integral]);
        if let Some(v) = st.volume {
            rep.values(&[v.volume, v.distance_var, v.rate_var]);
        }
        rep.check(
            inside(out.u1, 0.0, cfg.duty_max)
                && inside(out.u2, 0.0, cfg.duty_max)
                && (out.u1 == 0.0 || out.u2 == 0.0)
                && (0..2).all(|j| inside(g[j], cfg.gamma_min[j], cfg.gamma_max[j]))
                && st.integral.abs() <= cfg.integral_limit,
            || format!("tick {i}: u {} {} gamma {g:?}", out.u1, out.u2),
        );
    })
}

fn fsbasmc(ticks: u64) -> Report {
    let cfg = FsbasmcConfig::<f64>::vert_paper();
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let mut n = Noise(XorShift64Star(6));
    run(ticks, |i, rep| {
        let out = c.update(
            &FsbasmcMeasurement {
                pos: 0.1 + 1e-5 * n.gauss(),
                vel: 1e-3 * n.gauss(),
                acc: 0.1 * n.gauss(),
            },
            &RefSample::at_rest(0.1),
            1e-3,
        );
        rep.flags(out.diag.flags);
        let (f, g) = (c.weights_f(), c.weights_g());
        rep.values(&[out.command, f.c0, g.c0, c.phase()]);
        rep.values(f.cos.as_slice());
        rep.values(f.sin.as_slice());
        rep.values(g.cos.as_slice());
        rep.values(g.sin.as_slice());
        let fm = cfg.w_f_max;
        rep.check(
            inside(out.command, cfg.u_min, cfg.u_max)
                && f.c0.abs() <= fm
                && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm)
                && inside(g.c0, cfg.w_g_floor(5), cfg.g_max)
                && g.cos
                    .iter()
                    .chain(g.sin.iter())
                    .all(|x| x.abs() <= cfg.w_g_harmonic_max),
            || format!("tick {i}: u {}", out.command),
        );
    })
}

/// The RLS of ARC motion's C_q estimator on its own (its covariance is not
/// exposed by the controller): a regressor of noise only, no forgetting cut.
fn rls(ticks: u64) -> Report {
    let cfg = RlsConfig {
        lambda: 0.995,
        alpha: 5.0,
        nu: 1.0,
        p0: SVector::from([100.0, 100.0]),
        p_max: 1.0e3,
        q: 0.0,
        theta_min: SVector::from([-5.0, 0.1]),
        theta_max: SVector::from([5.0, 10.0]),
        theta0: SVector::from([0.0, 1.0]),
    };
    let mut r = Rls::new(cfg).unwrap();
    let mut n = Noise(XorShift64Star(7));
    run(ticks, |i, rep| {
        let phi = SVector::from([1e-6 * n.gauss(), 1e-9 * n.gauss()]);
        if i % 2 == 0 {
            r.update(&phi, 1e-3 * n.gauss());
        } else {
            r.update_continuous(&phi, 1e-3 * n.gauss(), 1e-3);
        }
        let p = *r.covariance();
        let t = *r.estimate();
        rep.values(p.as_slice());
        rep.values(t.as_slice());
        rep.check(
            p[(0, 1)] == p[(1, 0)]
                && p.iter().all(|x| x.is_finite())
                && p.trace() <= cfg.p_max * (1.0 + 1e-12)
                && p[(0, 0)] > 0.0
                && p[(0, 0)] * p[(1, 1)] - p[(0, 1)] * p[(1, 0)] > 0.0
                && (0..2).all(|j| inside(t[j], cfg.theta_min[j], cfg.theta_max[j])),
            || format!("tick {i}: P {p} theta {t}"),
        );
    })
}

/// A soak: ticks in, report out.
type Soak = fn(u64) -> Report;

const ALL: [(&str, Soak); 7] = [
    ("arc_pressure", arc_pressure),
    ("arc_motion", arc_motion),
    ("sync_pair", sync_pair),
    ("pid_position", pid_position),
    ("soft_rotary", soft_rotary),
    ("fsbasmc", fsbasmc),
    ("rls", rls),
];

fn soak(name: &str, ticks: u64) -> Report {
    let f = ALL.iter().find(|(n, _)| *n == name).unwrap().1;
    let r = f(ticks);
    println!(
        "soak {name}: {} ticks, {} subnormals, {} bad, {} flagged, tenths [ms] {:?}, end/start {:.2}",
        r.ticks,
        r.subnormals,
        r.bad,
        r.faulted,
        r.chunks.iter().map(|d| d.as_millis()).collect::<Vec<_>>(),
        r.slowdown()
    );
    r.assert_clean(name);
    r
}

/// The 10^7-tick version (run by
/// `cargo test --release --test soak -- --ignored`): besides the checks of
/// the short run, the end of the run may not be more than 3 times slower
/// than its start (the fastest of the last three tenths over the fastest of
/// the first three; a generous bound, the machine is shared; subnormals, the
/// real cause of slowdowns, are counted exactly).
fn long(name: &str) {
    let r = soak(name, LONG);
    assert!(
        r.slowdown() < 3.0,
        "{name}: the end of the run is {:.2} times slower than its start",
        r.slowdown()
    );
}

#[test]
fn soak_arc_pressure() {
    soak("arc_pressure", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_arc_pressure() {
    long("arc_pressure");
}

#[test]
fn soak_arc_motion() {
    soak("arc_motion", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_arc_motion() {
    long("arc_motion");
}

#[test]
fn soak_sync_pair() {
    soak("sync_pair", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_sync_pair() {
    long("sync_pair");
}

#[test]
fn soak_pid_position() {
    soak("pid_position", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_pid_position() {
    long("pid_position");
}

#[test]
fn soak_soft_rotary() {
    soak("soft_rotary", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_soft_rotary() {
    long("soft_rotary");
}

#[test]
fn soak_fsbasmc() {
    soak("fsbasmc", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_fsbasmc() {
    long("fsbasmc");
}

#[test]
fn soak_rls() {
    soak("rls", SHORT);
}

/// 10^7 ticks; see [`long`].
#[test]
#[ignore]
fn soak_long_rls() {
    long("rls");
}
