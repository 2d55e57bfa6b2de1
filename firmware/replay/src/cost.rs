//! Per-tick cost of every controller of pneu-core in f32, measured on the
//! target with a clock the caller supplies (the firmware's `pneu-cost`
//! binary reads the SysTick counter; under QEMU with `-icount shift=0` one
//! count is a fixed number of executed instructions).
//!
//! Each controller runs alone over the whole recorded trace (the same
//! inputs as [`crate::run`]): ARC pressure (chamber B), ARC motion (chamber
//! A), the SyncPair (both cylinders fed the trace's cylinder, 2 x (motion +
//! pressure) + the synchronisation PID), the soft rotary ARC, FSBASMC with
//! 5 harmonics (position and velocity of the trace's cylinder against its
//! motion reference) and the position PID. Each is measured twice, from
//! rest: through `update` (`full`: every diagnostic computed and kept) and
//! through `update_commands` (`commands`: the commands and fault flags
//! only). The clock is read before and after every tick; the cost of
//! reading it is measured the same way around an empty region and
//! subtracted.
//!
//! One line per measurement: `cost NAME MODE ticks=N sum=S peak=P` with
//! `MODE` `full` or `commands`, `S` the summed clock counts over the ticks
//! and `P` the largest count of one tick, both net of the reading overhead
//! (`overhead=O` on a line of its own).

use crate::trace::{Tick, Trace};
use crate::{Line, RunError};
use core::hint::black_box;
use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::fault::FaultConfig;
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{
    PidConfig, PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::error::ConfigError;
use pneu_core::trajectory::RefSample;

/// Clock counts between two readings of a down-counting 24-bit timer
/// (SysTick): `before - after`, modulo 2^24.
#[inline(always)]
pub fn elapsed_down24(before: u32, after: u32) -> u32 {
    before.wrapping_sub(after) & 0x00FF_FFFF
}

/// Sum and peak of the per-tick counts of one controller.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Cost {
    /// Ticks measured.
    pub ticks: u32,
    /// Summed counts, net of the reading overhead.
    pub sum: u64,
    /// Largest count of one tick, net of the reading overhead.
    pub peak: u32,
}

fn cylinder(t: &Tick) -> CylinderMeasurement<f32> {
    CylinderMeasurement {
        x: t.x,
        v: t.v,
        p_a: t.p_a,
        p_b: t.p_b,
        p_s: t.p_s,
    }
}

fn motion(t: &Tick) -> RefSample<f32> {
    RefSample {
        pos: t.x_d[0],
        vel: t.x_d[1],
        acc: t.x_d[2],
        jerk: t.x_d[3],
    }
}

fn counter(t: &Tick) -> PressureReference<f32> {
    PressureReference {
        p: t.p_bd,
        rate: t.p_bd_rate,
    }
}

/// The position PID measured here: a PD-like servo on a 0-10 V valve
/// around its 5 V neutral (the gains of the reference-cylinder benchmark's
/// PD scaled to volts).
fn pid_config() -> PidPositionConfig<f32> {
    PidPositionConfig {
        pid: PidConfig {
            kp: 500.0,
            ki: 50.0,
            kd: 10.0,
            derivative_cutoff_hz: 100.0,
            out_min: 0.0,
            out_max: 10.0,
        },
        offset: 5.0,
        x_min: -0.01,
        x_max: 0.51,
        safe_command: 5.0,
        fault: FaultConfig::default(),
    }
}

/// Marks the start of measurement `k`: a function of its own
/// whose address an emulator's execution trace can split the run at
/// (`scripts/m4_cost.py` counts the VDIV/VSQRT and libm calls of each
/// controller that way).
#[inline(never)]
pub fn phase_marker(k: u32) {
    black_box(k);
}

/// Runs `update` on every tick of `trace` between two clock readings.
#[inline(always)]
fn measure<C: FnMut() -> u32, U: FnMut(&Tick)>(
    trace: &Trace<'_>,
    clock: &mut C,
    overhead: u32,
    mut update: U,
) -> Cost {
    let mut cost = Cost::default();
    for t in trace.ticks() {
        let t = black_box(t);
        let before = clock();
        update(&t);
        let after = clock();
        let n = elapsed_down24(before, after).saturating_sub(overhead);
        cost.ticks += 1;
        cost.sum += u64::from(n);
        cost.peak = cost.peak.max(n);
    }
    cost
}

/// The clock counts of an empty region (the smallest of 64 readings).
fn overhead<C: FnMut() -> u32>(clock: &mut C) -> u32 {
    (0..64)
        .map(|_| {
            let before = clock();
            let after = clock();
            elapsed_down24(before, after)
        })
        .min()
        .unwrap_or(0)
}

/// One controller's two measurements: `full` (the `update` with its
/// diagnostics, the whole output kept) and then `commands` (the
/// commands-only `update_commands`), each on a controller fresh from
/// `make`, after phase markers `2k` and `2k + 1`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn full_and_commands<S, C, M, F, K>(
    trace: &Trace<'_>,
    clock: &mut C,
    overhead: u32,
    out: &mut dyn FnMut(&[u8]),
    (k, name): (u32, &str),
    mut make: M,
    mut full: F,
    mut commands: K,
) -> Result<(), RunError>
where
    C: FnMut() -> u32,
    M: FnMut() -> Result<S, ConfigError>,
    F: FnMut(&mut S, &Tick),
    K: FnMut(&mut S, &Tick),
{
    let mut c = make().map_err(RunError::Config)?;
    phase_marker(2 * k);
    let cost = measure(trace, clock, overhead, |t| full(&mut c, t));
    line(out, name, "full", cost);
    let mut c = make().map_err(RunError::Config)?;
    phase_marker(2 * k + 1);
    let cost = measure(trace, clock, overhead, |t| commands(&mut c, t));
    line(out, name, "commands", cost);
    Ok(())
}

fn soft_rotary(t: &Tick) -> (SoftRotaryMeasurement<f32>, SoftRotaryReference<f32>) {
    (
        SoftRotaryMeasurement {
            theta_rad: t.theta,
            pressure: t.pressure,
            p_reg: t.p_reg,
            tof_distance: t.tof,
        },
        SoftRotaryReference {
            theta_rad: t.theta_d,
            theta_rate_rad_s: t.theta_d_rate,
            theta_accel_rad_s2: Default::default(),
        },
    )
}

fn arc_pressure(t: &Tick) -> (CylinderMeasurement<f32>, PressureReference<f32>) {
    (cylinder(t), counter(t))
}

fn arc_motion(t: &Tick) -> (CylinderMeasurement<f32>, ArcMotionReference<f32>) {
    let r = ArcMotionReference {
        motion: motion(t),
        counter: counter(t),
    };
    (cylinder(t), r)
}

fn sync_pair(t: &Tick) -> ([CylinderMeasurement<f32>; 2], SyncPairReference<f32>) {
    let m = cylinder(t);
    let r = SyncPairReference {
        motion: motion(t),
        counter: counter(t),
    };
    ([m, m], r)
}

fn fsbasmc(t: &Tick) -> (FsbasmcMeasurement<f32>, RefSample<f32>) {
    let m = FsbasmcMeasurement {
        pos: t.x,
        vel: t.v,
        acc: 0.0,
    };
    (m, motion(t))
}

fn pid_position(t: &Tick) -> (PositionMeasurement<f32>, PositionReference<f32>) {
    (
        PositionMeasurement { x: t.x, v: t.v },
        PositionReference {
            x: t.x_d[0],
            v: t.x_d[1],
        },
    )
}

/// Measures every controller over `trace` with `clock`, full and
/// commands-only, and writes one line per measurement to `out` (module
/// doc). The full tick's whole output is kept (`black_box` of a reference
/// to it), so its diagnostics are computed.
#[inline(never)]
pub fn run<C: FnMut() -> u32>(
    trace: &[u8],
    clock: &mut C,
    out: &mut dyn FnMut(&[u8]),
) -> Result<(), RunError> {
    let trace = Trace::parse(trace).map_err(RunError::Trace)?;
    let dt = trace.dt;
    let o = overhead(clock);
    let mut l = Line::new();
    l.text("overhead=");
    l.dec(o as usize);
    l.push(b'\n');
    out(l.bytes());

    // Each row: the phase index `k`, the function mapping a tick to the
    // measurement and reference of `update` / `update_commands` (it also
    // names the measurement) and the controller's constructor.
    macro_rules! measure {
        ($($k:literal $inputs:ident: $make:expr,)*) => {$(
            full_and_commands(
                &trace,
                clock,
                o,
                out,
                ($k, stringify!($inputs)),
                || $make,
                |c, t| {
                    let (m, r) = $inputs(t);
                    black_box(&c.update(&m, &r, dt));
                },
                |c, t| {
                    let (m, r) = $inputs(t);
                    black_box(c.update_commands(&m, &r, dt));
                },
            )?;
        )*};
    }
    measure! {
        0 arc_pressure: ArcPressure::new(ArcPressureConfig::sync_paper()),
        1 arc_motion: ArcMotion::new(ArcMotionConfig::sync_paper()),
        2 sync_pair: SyncPair::new(SyncPairConfig::sync_paper()),
        3 soft_rotary: SoftRotary::<f32>::new(SoftRotaryConfig::soft_paper()),
        4 fsbasmc: Fsbasmc::<f32, 5>::new(FsbasmcConfig::vert_paper()),
        5 pid_position: PidPosition::new(pid_config()),
    }
    Ok(())
}

fn line(out: &mut dyn FnMut(&[u8]), name: &str, mode: &str, cost: Cost) {
    let mut l = Line::new();
    l.text("cost ");
    l.text(name);
    l.push(b' ');
    l.text(mode);
    l.text(" ticks=");
    l.dec(cost.ticks as usize);
    l.text(" sum=");
    l.dec(usize::try_from(cost.sum).unwrap_or(usize::MAX));
    l.text(" peak=");
    l.dec(cost.peak as usize);
    l.push(b'\n');
    out(l.bytes());
}

/// Writes `total=N`: the clock counts of the whole measurement, for checking
/// the counts-to-instructions factor against an emulator's own count.
pub fn write_total(counts: u32, out: &mut dyn FnMut(&[u8])) {
    let mut l = Line::new();
    l.text("total=");
    l.dec(counts as usize);
    l.push(b'\n');
    out(l.bytes());
}
