//! Runs one controller (or the MPI model) for N ticks on seeded synthetic
//! inputs, for deterministic instruction counts under callgrind
//! (`scripts/instr_counts.sh`).
//!
//! ```sh
//! cargo run --release --example tick_counts -- <path> <f32|f64> <N>
//! ```
//!
//! `<path>` is one of [`PATHS`]. The inputs are a fixed table of [`TABLE`]
//! samples generated before the loop (the same cost whatever N is), cycled
//! through N times, so `(I(N2) - I(N1)) / (N2 - N1)` is the cost of one tick
//! plus the loop's few instructions. The inputs follow the criterion benches
//! of the same paths (`benches/`): a 1 Hz sine with two cylinders a few
//! tenths of a millimetre off for the ARC and the SyncPair, a lagging noisy
//! rotation for the soft rotary ARC, the VERT path for FSBASMC, a random
//! walk in [0, 70] kPa for the MPI. The program prints a checksum of every
//! command so that nothing is optimised away.

use pneu::core::consts::P_ATM;
use pneu::core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu::core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu::core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu::core::control::pid::{
    PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu::core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu::core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairOutput, SyncPairReference};
use pneu::core::hysteresis::{Mpi, MpiInverse, MpiParams};
use pneu::core::trajectory::{Poly5, Poly5Config, RefSample, Sine, SineConfig, Trajectory};
use pneu::core::Real;
use pneu_testkit::{Lcg64, XorShift64};
use std::hint::black_box;
use std::process::ExitCode;

/// Samples in the input table (a power of two).
const TABLE: usize = 1024;
/// The paths this harness runs.
const PATHS: [&str; 9] = [
    "arc",
    "arc_motion",
    "arc_pressure",
    "sync_pair",
    "sync_pair_by_value",
    "soft_rotary",
    "fsbasmc",
    "pid",
    "mpi",
];

/// Runs `tick` `n` times, cycling through `inputs` (the first [`TABLE`]),
/// with the checksum it adds its commands to.
fn cycle<I>(inputs: &[I], n: usize, mut tick: impl FnMut(&I, &mut f64)) -> f64 {
    let mut sum = 0.0;
    for k in 0..n {
        tick(&inputs[k & (TABLE - 1)], &mut sum);
    }
    sum
}

fn sine<T: Real>(amplitude: f64, hz: f64, offset: f64) -> Sine<T> {
    // The config is a valid constant; an error cannot happen here.
    match Sine::new(SineConfig {
        amplitude: T::of(amplitude),
        frequency_hz: T::of(hz),
        phase: T::zero(),
        offset: T::of(offset),
    }) {
        Ok(s) => s,
        Err(e) => panic!("sine: {e}"),
    }
}

/// Two cylinders around a 1 Hz sine, as in `benches/control_sync_pair.rs`.
fn cylinder_inputs<T: Real>() -> Vec<([CylinderMeasurement<T>; 2], SyncPairReference<T>)> {
    let s = sine::<T>(0.05, 1.0, 0.25);
    let counter = PressureReference::constant_gauge(T::of(2.0e5), T::of(P_ATM));
    let mut noise = XorShift64(0x2545_f491_4f6c_dd1d);
    (0..TABLE)
        .map(|k| {
            let r = s.sample(T::of(k as f64 * 1e-3));
            let mut m = |offset: f64| {
                let n = noise.next_centred();
                CylinderMeasurement {
                    x: r.pos + T::of(offset + 1e-5 * n),
                    v: r.vel,
                    p_a: T::of(3.2e5 + 2.0e4 * n),
                    p_b: counter.p + T::of(500.0 * n),
                    p_s: T::of(5.0e5 + P_ATM),
                }
            };
            let pair = [m(3e-4), m(-2e-4)];
            (pair, SyncPairReference { motion: r, counter })
        })
        .collect()
}

fn run_arc<T: Real>(n: usize, motion_on: bool, pressure_on: bool) -> Result<f64, String> {
    let inputs = cylinder_inputs::<T>();
    let mut motion =
        ArcMotion::new(ArcMotionConfig::<T>::sync_paper()).map_err(|e| e.to_string())?;
    let mut pressure =
        ArcPressure::new(ArcPressureConfig::<T>::sync_paper()).map_err(|e| e.to_string())?;
    let dt = T::of(1e-3);
    Ok(cycle(&inputs, n, |(meas, r), sum| {
        let reference = ArcMotionReference {
            motion: r.motion,
            counter: r.counter,
        };
        if motion_on {
            let m = motion.update(black_box(&meas[0]), black_box(&reference), black_box(dt));
            *sum += black_box(&m).command.to_f64();
        }
        if pressure_on {
            let p = pressure.update(black_box(&meas[0]), black_box(&r.counter), black_box(dt));
            *sum += black_box(&p).command.to_f64();
        }
    }))
}

/// `SyncPair::update_into` into one reused output (`by_value`: `update`,
/// which returns the output).
fn run_sync_pair<T: Real>(n: usize, by_value: bool) -> Result<f64, String> {
    let inputs = cylinder_inputs::<T>();
    let mut pair = SyncPair::new(SyncPairConfig::<T>::sync_paper()).map_err(|e| e.to_string())?;
    let dt = T::of(1e-3);
    let mut out = SyncPairOutput::default();
    Ok(cycle(&inputs, n, |(meas, r), sum| {
        if by_value {
            out = pair.update(black_box(meas), black_box(r), black_box(dt));
        } else {
            pair.update_into(black_box(meas), black_box(r), black_box(dt), &mut out);
        }
        let o = black_box(&out);
        *sum += (o.commands[0][0] + o.commands[1][0]).to_f64();
    }))
}

/// As in `benches/control_soft_rotary.rs`: 0.25 Hz between 20 and 80 deg.
fn run_soft_rotary<T: Real>(n: usize) -> Result<f64, String> {
    let deg = std::f64::consts::PI / 180.0;
    let w = std::f64::consts::TAU * 0.25;
    let mut noise = XorShift64(0x9E37_79B9_7F4A_7C15);
    let inputs: Vec<_> = (0..TABLE)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let th_d = (50.0 - 30.0 * (w * t).cos()) * deg;
            let th =
                (50.0 - 30.0 * (w * (t - 0.02)).cos()) * deg + 0.1 * deg * noise.next_centred();
            let p = 1.2e5 + 0.3e5 * (1.0 - (w * (t - 0.02)).cos()) + 400.0 * noise.next_centred();
            let tof =
                (k % 33 == 0).then(|| T::of(0.085 + 0.0286 * th + 0.004 * noise.next_centred()));
            (
                SoftRotaryMeasurement {
                    theta_rad: T::of(th),
                    pressure: T::of(p),
                    p_reg: T::of(2.0e5),
                    tof_distance: tof,
                },
                SoftRotaryReference {
                    theta_rad: T::of(th_d),
                    theta_rate_rad_s: T::of(30.0 * deg * w * (w * t).sin()),
                    theta_accel_rad_s2: Default::default(),
                },
            )
        })
        .collect();
    let mut ctrl =
        SoftRotary::new(SoftRotaryConfig::<T>::soft_paper()).map_err(|e| e.to_string())?;
    let dt = T::of(1e-3);
    Ok(cycle(&inputs, n, |(m, r), sum| {
        let o = ctrl.update(black_box(m), black_box(r), black_box(dt));
        let o = black_box(&o);
        *sum += (o.u1 + o.u2).to_f64();
    }))
}

/// As in `benches/control_fsbasmc.rs`: the VERT path, a lagging noisy
/// position, derivatives from the controller's own filter.
fn run_fsbasmc<T: Real>(n: usize) -> Result<f64, String> {
    let traj = Poly5::new(Poly5Config::vert_paper()).map_err(|e| e.to_string())?;
    let mut noise = XorShift64(2);
    let inputs: Vec<_> = (0..TABLE)
        .map(|k| {
            let t = k as f64 * 1.0e-3;
            let r = traj.sample(t);
            let y = r.pos - 2.0e-3 * (3.0 * t).sin() + 2.0e-5 * noise.next_centred();
            (FsbasmcMeasurement::position(T::of(y)), RefSample::of(r))
        })
        .collect();
    let mut ctl =
        Fsbasmc::<T, 5>::new(FsbasmcConfig::<T>::vert_paper()).map_err(|e| e.to_string())?;
    let dt = T::of(1.0e-3);
    Ok(cycle(&inputs, n, |(m, r), sum| {
        let o = ctl.update(black_box(m), black_box(r), black_box(dt));
        *sum += black_box(&o).command.to_f64();
    }))
}

/// The baseline PID position controller (a PD-like tuning with a small
/// integral, 0..10 V around the 5 V neutral) on a lagging sine.
fn run_pid<T: Real>(n: usize) -> Result<f64, String> {
    let s = sine::<T>(0.05, 1.0, 0.25);
    let lag = sine::<T>(0.048, 1.0, 0.25);
    let mut noise = XorShift64(7);
    let inputs: Vec<_> = (0..TABLE)
        .map(|k| {
            let t = T::of(k as f64 * 1e-3);
            let (r, y) = (s.sample(t), lag.sample(t - T::of(0.01)));
            (
                PositionMeasurement {
                    x: y.pos + T::of(1e-5 * noise.next_centred()),
                    v: y.vel,
                },
                PositionReference { x: r.pos, v: r.vel },
            )
        })
        .collect();
    let mut pid = PidPosition::new(PidPositionConfig::mpye_dgpil_25_500(
        T::of(60.0),
        T::of(100.0),
        T::of(5.0),
        T::of(100.0),
    ))
    .map_err(|e| e.to_string())?;
    let dt = T::of(1e-3);
    Ok(cycle(&inputs, n, |(m, r), sum| {
        let o = pid.update(black_box(m), black_box(r), black_box(dt));
        *sum += black_box(&o).command.to_f64();
    }))
}

/// MPI forward then inverse (SOFT Table II, 10 + 10 operators) per
/// sample, as in `benches/hysteresis.rs`.
fn run_mpi<T: Real>(n: usize) -> Result<f64, String> {
    let params = MpiParams::<T, 10, 10>::soft_table2_kpa_deg();
    let xs: Vec<T> = Lcg64::mmix(0x5eed_0001)
        .walk(TABLE, 0.0, 70.0, 6.0)
        .into_iter()
        .map(T::of)
        .collect();
    let mut fwd = Mpi::new(params).map_err(|e| e.to_string())?;
    let mut inv = MpiInverse::new(params).map_err(|e| e.to_string())?;
    Ok(cycle(&xs, n, |&x, sum| {
        let y = fwd.forward(black_box(x));
        *sum += black_box(inv.inverse(black_box(y))).to_f64();
    }))
}

fn run<T: Real>(path: &str, n: usize) -> Result<f64, String> {
    match path {
        "arc" => run_arc::<T>(n, true, true),
        "arc_motion" => run_arc::<T>(n, true, false),
        "arc_pressure" => run_arc::<T>(n, false, true),
        "sync_pair" => run_sync_pair::<T>(n, false),
        "sync_pair_by_value" => run_sync_pair::<T>(n, true),
        "soft_rotary" => run_soft_rotary::<T>(n),
        "fsbasmc" => run_fsbasmc::<T>(n),
        "pid" => run_pid::<T>(n),
        "mpi" => run_mpi::<T>(n),
        _ => Err(format!("unknown path {path:?}; one of {PATHS:?}")),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let parsed = match args.as_slice() {
        [path, ty, n] => n.parse::<usize>().map(|n| (path, ty, n)).ok(),
        _ => None,
    };
    let Some((path, ty, n)) = parsed else {
        eprintln!("usage: tick_counts <path> <f32|f64> <N>; paths: {PATHS:?}");
        return ExitCode::from(2);
    };
    let result = match ty.as_str() {
        "f64" => run::<f64>(path, n),
        "f32" => run::<f32>(path, n),
        _ => Err(format!("unknown type {ty:?}; f32 or f64")),
    };
    match result {
        Ok(sum) => {
            println!(
                "{path} {ty} {n} ticks: checksum {sum:.9e} (bits {:016x})",
                sum.to_bits()
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("tick_counts: {e}");
            ExitCode::from(2)
        }
    }
}
