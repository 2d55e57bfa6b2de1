//! The fuzz harnesses of `fuzz/fuzz_targets/*.rs` (cargo-fuzz, libFuzzer),
//! shared with `tests/fuzz_corpus.rs`, which replays the committed corpus
//! through them in the normal test run.
//!
//! Every harness reads its input as raw little-endian `f64` bit patterns
//! (any NaN payload, infinities, subnormals, huge values): first a mask byte
//! choosing which config fields are overwritten with raw floats, then those
//! floats, then ticks of (measurements, reference, period) until the input
//! ends. A config the constructor accepts must give a controller whose every
//! command is finite and inside its limits and whose estimates stay inside
//! their bounds, whatever the ticks; a refused config must name a field.
//! Violations panic (a libFuzzer crash).
#![allow(dead_code)]

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::fault::FaultConfig;
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{
    Pid, PidConfig, PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, VolumeMode,
};
use pneu_core::control::sync::SyncPid;
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::hysteresis::{Mpi, MpiInverse, MpiParams};
use pneu_core::trajectory::RefSample;
use pneu_core::ConfigError;

/// Names of the targets, in `fuzz/Cargo.toml` and `fuzz/corpus/<name>/`.
pub const TARGETS: [&str; 7] = [
    "arc_pressure",
    "arc_motion",
    "sync_pair",
    "pid",
    "soft_rotary",
    "fsbasmc",
    "mpi",
];

/// Runs the harness of target `name` on `data`.
pub fn run(name: &str, data: &[u8]) {
    match name {
        "arc_pressure" => arc_pressure(data),
        "arc_motion" => arc_motion(data),
        "sync_pair" => sync_pair(data),
        "pid" => pid(data),
        "soft_rotary" => soft_rotary(data),
        "fsbasmc" => fsbasmc(data),
        "mpi" => mpi(data),
        _ => panic!("unknown fuzz target {name}"),
    }
}

/// The input as a stream of raw floats.
pub struct Input<'a>(&'a [u8]);

impl<'a> Input<'a> {
    pub fn new(data: &'a [u8]) -> Self {
        Self(data)
    }
    pub fn byte(&mut self) -> u8 {
        match self.0.split_first() {
            Some((&b, rest)) => {
                self.0 = rest;
                b
            }
            None => 0,
        }
    }
    /// The next 8 bytes as an `f64` bit pattern; `None` at the end.
    pub fn f64(&mut self) -> Option<f64> {
        let (head, rest) = self.0.split_first_chunk::<8>()?;
        self.0 = rest;
        Some(f64::from_bits(u64::from_le_bytes(*head)))
    }
    /// `K` floats, or `None` if the input ends first.
    pub fn floats<const K: usize>(&mut self) -> Option<[f64; K]> {
        let mut out = [0.0; K];
        for x in &mut out {
            *x = self.f64()?;
        }
        Some(out)
    }
}

/// Overwrites the fields whose bit is set in a mask byte with raw floats.
fn tweak(inp: &mut Input, fields: &mut [&mut f64]) {
    let mask = inp.byte();
    for (i, f) in fields.iter_mut().enumerate() {
        if i < 8 && mask & (1 << i) != 0 {
            if let Some(x) = inp.f64() {
                **f = x;
            }
        }
    }
}

fn refused(e: ConfigError) {
    assert!(!e.field.is_empty(), "a config error names no field: {e:?}");
}

/// The controller `built`, or `None` after checking that its config error
/// names the field (a tweaked config may be refused).
fn accepted<C>(built: Result<C, ConfigError>) -> Option<C> {
    built.map_err(refused).ok()
}

fn inside(x: f64, lo: f64, hi: f64) -> bool {
    x.is_finite() && x >= lo && x <= hi
}

/// A cylinder measurement from `[x, v, p_a, p_b, p_s]`.
pub fn cyl(v: &[f64]) -> CylinderMeasurement<f64> {
    CylinderMeasurement {
        x: v[0],
        v: v[1],
        p_a: v[2],
        p_b: v[3],
        p_s: v[4],
    }
}

/// A motion reference from `[pos, vel, acc, jerk, p, rate]`.
pub fn motion_ref(v: &[f64]) -> ArcMotionReference<f64> {
    ArcMotionReference {
        motion: RefSample {
            pos: v[0],
            vel: v[1],
            acc: v[2],
            jerk: v[3],
        },
        counter: PressureReference {
            p: v[4],
            rate: v[5],
        },
    }
}

/// Panics unless the command `u` and the estimates are inside their limits.
pub fn check_pressure(c: &ArcPressure<f64>, u: f64) {
    let k = c.config();
    assert!(inside(u, k.valve.u_min, k.valve.u_max), "command {u}");
    let d = c.disturbance_estimate();
    assert!(inside(d, k.adaptation.min, k.adaptation.max), "d_p0 {d}");
    let q = c.flow_coefficient();
    assert!(inside(q, k.c_q_min, k.c_q_max), "c_q {q}");
}

/// Panics unless the command `u` and the estimates are inside their limits.
pub fn check_motion(c: &ArcMotion<f64>, u: f64) {
    let k = c.config();
    assert!(inside(u, k.valve.u_min, k.valve.u_max), "command {u}");
    assert!(
        inside(c.d_f0(), k.d_f0.min, k.d_f0.max),
        "d_f0 {}",
        c.d_f0()
    );
    assert!(
        inside(c.d_pa0(), k.d_pa0.min, k.d_pa0.max),
        "d_pa0 {}",
        c.d_pa0()
    );
    let q = c.flow_coefficient();
    assert!(
        inside(q, k.c_q.rls.theta_min[0], k.c_q.rls.theta_max[0]),
        "c_q {q}"
    );
}

pub fn arc_pressure(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut cfg = ArcPressureConfig::<f64>::sync_paper();
    tweak(
        &mut inp,
        &mut [
            &mut cfg.gains.k,
            &mut cfg.gains.h,
            &mut cfg.gains.eps,
            &mut cfg.adaptation.gamma,
            &mut cfg.adaptation.min,
            &mut cfg.adaptation.max,
            &mut cfg.c_q_min,
            &mut cfg.limits.p_max,
        ],
    );
    let Some(mut c) = accepted(ArcPressure::new(cfg)) else {
        return;
    };
    while let (Some(m), Some(r), Some([dt, corr])) =
        (inp.floats::<5>(), inp.floats::<2>(), inp.floats::<2>())
    {
        let out = c.update_with_correction(
            &cyl(&m),
            &PressureReference {
                p: r[0],
                rate: r[1],
            },
            dt,
            corr,
        );
        check_pressure(&c, out.command);
    }
}

pub fn arc_motion(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut cfg = ArcMotionConfig::<f64>::sync_paper();
    tweak(
        &mut inp,
        &mut [
            &mut cfg.gains.k1,
            &mut cfg.gains.k2,
            &mut cfg.gains.k3,
            &mut cfg.mass,
            &mut cfg.d_f0.gamma,
            &mut cfg.c_q.rls.lambda,
            &mut cfg.c_q.rls.p_max,
            &mut cfg.accel_filter.pole_hz,
        ],
    );
    let Some(mut c) = accepted(ArcMotion::new(cfg)) else {
        return;
    };
    while let (Some(m), Some(r), Some([dt, corr])) =
        (inp.floats::<5>(), inp.floats::<6>(), inp.floats::<2>())
    {
        let out = c.update_with_correction(&cyl(&m), &motion_ref(&r), dt, corr);
        check_motion(&c, out.command);
    }
}

pub fn sync_pair(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut cfg = SyncPairConfig::<f64>::sync_paper();
    tweak(
        &mut inp,
        &mut [
            &mut cfg.sync.pid.kp,
            &mut cfg.sync.pid.ki,
            &mut cfg.sync.pid.kd,
            &mut cfg.sync.pid.out_min,
            &mut cfg.sync.pid.out_max,
            &mut cfg.cylinder2.motion.gains.k1,
            &mut cfg.cylinder2.pressure.gains.k,
            &mut cfg.cylinder1.motion.valve.u_max,
        ],
    );
    let Some(mut c) = accepted(SyncPair::new(cfg)) else {
        return;
    };
    while let (Some(m1), Some(m2), Some(r), Some([dt])) = (
        inp.floats::<5>(),
        inp.floats::<5>(),
        inp.floats::<6>(),
        inp.floats::<1>(),
    ) {
        let r = motion_ref(&r);
        let out = c.update(
            &[cyl(&m1), cyl(&m2)],
            &SyncPairReference {
                motion: r.motion,
                counter: r.counter,
            },
            dt,
        );
        for i in 0..2 {
            check_motion(&c.motion()[i], out.commands[i][0]);
            check_pressure(&c.pressure()[i], out.commands[i][1]);
        }
    }
}

pub fn pid(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut pid = PidConfig {
        kp: 40.0,
        ki: 10.0,
        kd: 2.0,
        derivative_cutoff_hz: 50.0,
        out_min: 0.0,
        out_max: 10.0,
    };
    let mut offset = 5.0;
    let x_min = -0.01;
    let mut x_max = 0.51;
    tweak(
        &mut inp,
        &mut [
            &mut pid.kp,
            &mut pid.ki,
            &mut pid.kd,
            &mut pid.derivative_cutoff_hz,
            &mut pid.out_min,
            &mut pid.out_max,
            &mut offset,
            &mut x_max,
        ],
    );
    let cfg = PidPositionConfig {
        pid,
        offset,
        x_min,
        x_max,
        safe_command: offset,
        fault: FaultConfig::default(),
    };
    let (mut p, mut pos, mut sync) = match (
        Pid::new(pid),
        PidPosition::new(cfg),
        SyncPid::new(pneu_core::control::sync::SyncConfig { pid }),
    ) {
        (Ok(a), Ok(b), Ok(c)) => (a, b, c),
        (a, b, c) => {
            for e in [a.err(), b.err(), c.err()].into_iter().flatten() {
                refused(e);
            }
            return;
        }
    };
    while let Some([x, v, xr, vr, dt]) = inp.floats::<5>() {
        let t = p.update_with_rate(x - xr, v - vr, dt);
        assert!(
            inside(t.output, pid.out_min, pid.out_max),
            "pid {}",
            t.output
        );
        assert!(p.integral().is_finite());
        let o = pos.update(
            &PositionMeasurement { x, v },
            &PositionReference { x: xr, v: vr },
            dt,
        );
        assert!(
            inside(o.command, pid.out_min, pid.out_max),
            "position {}",
            o.command
        );
        let s = sync.update(x, xr, dt);
        assert!(
            inside(s.correction, pid.out_min, pid.out_max),
            "sync {}",
            s.correction
        );
        assert!(sync.integral().is_finite());
    }
}

pub fn soft_rotary(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut cfg = SoftRotaryConfig::<f64>::soft_paper();
    if inp.byte() & 1 != 0 {
        cfg = cfg.with_volume_mode(VolumeMode::Fixed { volume: 2.0e-4 });
    }
    tweak(
        &mut inp,
        &mut [
            &mut cfg.k_p,
            &mut cfg.k_i,
            &mut cfg.k,
            &mut cfg.epsilon,
            &mut cfg.adaptation_gain[0],
            &mut cfg.gamma_max[1],
            &mut cfg.switch_band,
            &mut cfg.duty_max,
        ],
    );
    let mut c: SoftRotary<f64> = match SoftRotary::new(cfg) {
        Ok(c) => c,
        Err(e) => return refused(e),
    };
    while let Some([theta, p, p_reg, tof, tof_on, r, rr, dt]) = inp.floats::<8>() {
        let out = c.update(
            &SoftRotaryMeasurement {
                theta_rad: theta,
                pressure: p,
                p_reg,
                tof_distance: (tof_on > 0.0).then_some(tof),
            },
            &SoftRotaryReference {
                theta_rad: r,
                theta_rate_rad_s: rr,
                theta_accel_rad_s2: Default::default(),
            },
            dt,
        );
        assert!(
            inside(out.u1, 0.0, cfg.duty_max) && inside(out.u2, 0.0, cfg.duty_max),
            "duties {} {}",
            out.u1,
            out.u2
        );
        assert!(out.u1 == 0.0 || out.u2 == 0.0, "both valves open");
        let g = c.gamma_hat();
        assert!(
            (0..2).all(|j| inside(g[j], cfg.gamma_min[j], cfg.gamma_max[j])),
            "gamma_hat {g:?}"
        );
        let st = c.state();
        assert!(st.integral.is_finite() && st.inverse_plays.iter().all(|x| x.is_finite()));
    }
}

pub fn fsbasmc(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut cfg = FsbasmcConfig::<f64>::vert_paper();
    tweak(
        &mut inp,
        &mut [
            &mut cfg.a1,
            &mut cfg.a2,
            &mut cfg.rho,
            &mut cfg.basis_period_s,
            &mut cfg.eta_f,
            &mut cfg.eta_g,
            &mut cfg.w_f_max,
            &mut cfg.g_min,
        ],
    );
    let Some(mut c) = accepted(Fsbasmc::<f64, 5>::new(cfg)) else {
        return;
    };
    while let Some([pos, vel, acc, rp, rv, ra, rj, dt]) = inp.floats::<8>() {
        let out = c.update(
            &FsbasmcMeasurement { pos, vel, acc },
            &RefSample {
                pos: rp,
                vel: rv,
                acc: ra,
                jerk: rj,
            },
            dt,
        );
        assert!(
            inside(out.command, cfg.u_min, cfg.u_max),
            "command {}",
            out.command
        );
        let (f, g) = (c.weights_f(), c.weights_g());
        assert!(
            f.c0.abs() <= cfg.w_f_max
                && f.cos
                    .iter()
                    .chain(f.sin.iter())
                    .all(|x| x.abs() <= cfg.w_f_max)
        );
        assert!(inside(g.c0, cfg.w_g_floor(5), cfg.g_max), "W_G,0 {}", g.c0);
        assert!(g
            .cos
            .iter()
            .chain(g.sin.iter())
            .all(|x| x.abs() <= cfg.w_g_harmonic_max));
    }
}

/// MPI forward model and its inverse (SOFT eq. 9a-b) with fuzzed
/// thresholds and weights.
pub fn mpi(data: &[u8]) {
    let mut inp = Input::new(data);
    let mut params = MpiParams::<f64, 10, 10>::soft_table2_si();
    let mask = inp.byte();
    for i in 0..4 {
        if mask & (1 << i) != 0 {
            if let Some(x) = inp.f64() {
                params.r_h[1 + i] = x;
            }
        }
        if mask & (1 << (i + 4)) != 0 {
            if let Some(x) = inp.f64() {
                params.w_d[i] = x;
            }
        }
    }
    let (mut fwd, mut inv) = match (Mpi::new(params), MpiInverse::new(params)) {
        (Ok(f), Ok(i)) => (f, i),
        (f, i) => {
            for e in [f.err(), i.err()].into_iter().flatten() {
                refused(e);
            }
            return;
        }
    };
    // With the paper's parameters a finite input below 1e250 must give a
    // finite output; fuzzed weights can be extreme enough (1e-158) for a
    // moderate input to overflow, which is allowed (the output is then
    // non-finite but the play states are kept finite).
    let preset = mask == 0;
    while let Some([x, z]) = inp.floats::<2>() {
        let y = fwd.forward(x);
        let w = inv.inverse(z);
        if !x.is_finite() {
            assert!(y.is_nan(), "forward({x}) = {y}");
        } else if preset && x.abs() < 1e250 {
            assert!(y.is_finite(), "forward({x}) = {y}");
        }
        if !z.is_finite() {
            assert!(w.is_nan(), "inverse({z}) = {w}");
        } else if preset && z.abs() < 1e250 {
            assert!(w.is_finite(), "inverse({z}) = {w}");
        }
        assert!(
            fwd.state()
                .iter()
                .chain(inv.state().iter())
                .all(|s| s.is_finite()),
            "play state not finite"
        );
    }
}
