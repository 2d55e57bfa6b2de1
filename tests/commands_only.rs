//! The commands-only ticks (`update_commands`) against the full ticks
//! (`update`): over long randomised runs with corrupted samples, bad
//! periods and retunes, two controllers built alike, one ticked each way,
//! give the same commands and flags and the same state, bit for bit (the
//! `Debug` text of the whole controller, which prints every float in the
//! shortest form that round-trips), in f64 and f32. The ARC controllers
//! are checked with and without a valve-command correction (and the
//! saturation they report), the SyncPair against `update` and
//! `update_into`.

mod rel_common;

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::fault::{FaultConfig, Guarded};
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{PidPosition, PositionMeasurement, PositionReference};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, VolumeMode,
};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairOutput, SyncPairReference};
use pneu_core::num::Real;
use pneu_core::trajectory::RefSample;
use proptest::prelude::*;
use rel_common::{config, corrupted, period, CYL, MREF_CORRECTION as MREF};

/// Two cylinders' measurements (x, v, p_a, p_b, p_s each).
fn cyl2() -> &'static [(f64, f64)] {
    [CYL, CYL].concat().leak()
}
/// Soft rotary: angle, pressure, regulator pressure; reference angle, rate.
const SOFT: &[(f64, f64)] = &[(-0.5, 3.5), (1.0e5, 1.9e5), (1.9e5, 2.1e5)];
const SOFT_REF: &[(f64, f64)] = &[(0.3, 1.5), (-1.0, 1.0)];

/// One tick's inputs (measurement, reference, period) and whether the
/// controller is retuned (its fault policy) before the tick.
type Tick = (Vec<f64>, Vec<f64>, f64, bool);

/// One tick's inputs (plausible, sometimes corrupted), the period, and
/// whether the controller is retuned (its fault policy) before the tick.
fn ticks(
    meas: &'static [(f64, f64)],
    reference: &'static [(f64, f64)],
) -> impl Strategy<Value = Vec<Tick>> {
    prop::collection::vec(
        (
            corrupted(meas),
            corrupted(reference),
            period(),
            prop::bool::weighted(0.01),
        ),
        1..600,
    )
}

fn t<T: Real>(x: f64) -> T {
    T::of(x)
}

/// A fault policy that latches and ramps differently from the default.
fn other_fault() -> FaultConfig {
    FaultConfig {
        latch_after: 2,
        recovery_ticks: 7,
    }
}

/// The full tick's `(command, flags)` and the commands-only tick's
/// output, for one tick.
type Outputs<T, const K: usize> = (([T; K], u16), Guarded<T, K>);

/// Ticks two copies of `ctl` over `s`, both retuned by `retune` before a
/// retuning tick. `tick(i, full, commands, m, r, dt)` runs tick `i` of the
/// first through the full entry point and of the second through the
/// commands-only one; the two must give the same command and flags and
/// leave both controllers in the same state.
fn drive<T: Real, const K: usize, C: Copy + std::fmt::Debug>(
    s: &[Tick],
    ctl: C,
    retune: impl Fn(&mut C),
    mut tick: impl FnMut(
        usize,
        &mut C,
        &mut C,
        &[f64],
        &[f64],
        T,
    ) -> Result<Outputs<T, K>, TestCaseError>,
) -> Result<(), TestCaseError> {
    let (mut a, mut b) = (ctl, ctl);
    let bits = |u: [T; K]| u.map(|x| x.to_f64().to_bits());
    for (i, (m, r, dt, retuned)) in s.iter().enumerate() {
        if *retuned {
            retune(&mut a);
            retune(&mut b);
        }
        let (full, commands) = tick(i, &mut a, &mut b, m, r, t(*dt))?;
        prop_assert_eq!(bits(full.0), bits(commands.command));
        prop_assert_eq!(full.1, commands.flags.0);
        prop_assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
    Ok(())
}

/// One tick of an ARC controller: on odd ticks with the valve-command
/// correction `$corr` (`update_with_correction` against
/// `update_commands_with_correction`, which must also report the same
/// saturation), on even ones without (`update` against `update_commands`).
macro_rules! arc_tick {
    ($i:expr, $a:expr, $b:expr, $meas:expr, $reference:expr, $dt:expr, $corr:expr) => {{
        let (meas, reference, dt) = ($meas, $reference, $dt);
        if $i % 2 == 1 {
            let full = $a.update_with_correction(&meas, &reference, dt, $corr);
            let cmd = $b.update_commands_with_correction(&meas, &reference, dt, $corr);
            prop_assert_eq!(full.saturation, cmd.saturation);
            Ok((([full.command], full.diag.flags.0), cmd.guarded))
        } else {
            let full = $a.update(&meas, &reference, dt);
            let cmd = $b.update_commands(&meas, &reference, dt);
            Ok((([full.command], full.diag.flags.0), cmd))
        }
    }};
}

/// The first `N` values of `v` as reals.
fn reals<T: Real, const N: usize>(v: &[f64]) -> [T; N] {
    core::array::from_fn(|i| t(v[i]))
}

fn cylinder<T: Real>(m: &[f64]) -> CylinderMeasurement<T> {
    let [x, v, p_a, p_b, p_s] = reals(m);
    CylinderMeasurement {
        x,
        v,
        p_a,
        p_b,
        p_s,
    }
}

fn motion_reference<T: Real>(r: &[f64]) -> RefSample<T> {
    let [pos, vel, acc, jerk] = reals(r);
    RefSample {
        pos,
        vel,
        acc,
        jerk,
    }
}

fn counter<T: Real>(r: &[f64]) -> PressureReference<T> {
    let [p, rate] = reals(&r[4..]);
    PressureReference { p, rate }
}

/// One runner per controller, from rows
/// `fn name(controller type, config; further input) { retune, tick }`: the
/// runner builds two copies of the controller from the config and ticks
/// them through [`drive`] with `tick: |i, full, commands, m, r, dt| outputs`,
/// retuning both to the config edited by `retune: |k| edit`.
macro_rules! runners {
    ($(
        $(#[doc = $doc:literal])*
        fn $name:ident($ctl:ty, $cfg:expr $(; $arg:ident: $arg_ty:ty)?) {
            retune: |$k:ident| $retune:expr,
            tick: |$i:pat_param, $a:ident, $b:ident, $m:ident, $r:ident, $dt:ident| $tick:expr $(,)?
        }
    )*) => {
        $(
            $(#[doc = $doc])*
            fn $name<T: Real>(s: &[Tick] $(, $arg: $arg_ty)?) -> Result<(), TestCaseError> {
                let cfg = $cfg;
                let mut $k = cfg;
                $retune;
                let retuned = $k;
                let ctl = <$ctl>::new(cfg).unwrap();
                drive(s, ctl, |c| c.set_config(retuned).unwrap(), |$i, $a, $b, $m, $r, $dt| $tick)
            }
        )*
    };
}

runners! {
    /// The soft rotary with its variable volume or (`fixed`) a fixed one.
    fn soft_rotary(SoftRotary<T>, soft_rotary_config(*fixed); fixed: &bool) {
        retune: |k| k.fault = other_fault(),
        tick: |i, a, b, m, r, dt| {
            // The ToF gives a sample on every third tick.
            let tof = (i % 3 == 0).then(|| t(0.05 + 0.01 * m[0]));
            let [theta_rad, pressure, p_reg] = reals(m);
            let meas = SoftRotaryMeasurement { theta_rad, pressure, p_reg, tof_distance: tof };
            let [theta_rad, theta_rate_rad_s] = reals(r);
            let reference = SoftRotaryReference {
                theta_rad,
                theta_rate_rad_s,
                theta_accel_rad_s2: Default::default(),
            };
            let full = a.update(&meas, &reference, dt);
            let cmd = b.update_commands(&meas, &reference, dt);
            Ok((([full.u1, full.u2], full.diag.flags.0), cmd))
        },
    }

    fn fsbasmc(Fsbasmc<T, 5>, FsbasmcConfig::vert_paper()) {
        retune: |k| k.fault = other_fault(),
        tick: |_, a, b, m, r, dt| {
            let meas = FsbasmcMeasurement { pos: t(m[0]), vel: t(m[1]), acc: t(m[2] * 1e-4) };
            let reference = motion_reference(r);
            let full = a.update(&meas, &reference, dt);
            let cmd = b.update_commands(&meas, &reference, dt);
            Ok((([full.command], full.diag.flags.0), cmd))
        },
    }

    fn pid_position(PidPosition<T>, rel_common::pid_position_config()) {
        retune: |k| k.fault = other_fault(),
        tick: |_, a, b, m, r, dt| {
            let [x, v] = reals(m);
            let meas = PositionMeasurement { x, v };
            let [x, v] = reals(r);
            let reference = PositionReference { x, v };
            let full = a.update(&meas, &reference, dt);
            let cmd = b.update_commands(&meas, &reference, dt);
            Ok((([full.command], full.flags.0), cmd))
        },
    }

    /// ARC pressure on chamber B, with the correction of the reference
    /// vector on odd ticks (through `update_commands_with_correction`) and
    /// none on even ones (through `update_commands`).
    fn arc_pressure(ArcPressure<T>, ArcPressureConfig::sync_paper()) {
        retune: |k| k.fault = other_fault(),
        tick: |i, a, b, m, r, dt| arc_tick!(i, a, b, cylinder::<T>(m), counter::<T>(r), dt, t(r[6])),
    }

    /// ARC motion on chamber A, ticked like [`arc_pressure`].
    fn arc_motion(ArcMotion<T>, ArcMotionConfig::sync_paper()) {
        retune: |k| k.fault = other_fault(),
        tick: |i, a, b, m, r, dt| {
            let reference = ArcMotionReference { motion: motion_reference(r), counter: counter(r) };
            arc_tick!(i, a, b, cylinder::<T>(m), reference, dt, t(r[6]))
        },
    }
}

/// The soft rotary's preset, with a fixed chamber volume if `fixed`.
fn soft_rotary_config<T: Real>(fixed: bool) -> SoftRotaryConfig<T> {
    let cfg = SoftRotaryConfig::soft_paper();
    if fixed {
        cfg.with_volume_mode(VolumeMode::Fixed { volume: t(2.35e-5) })
    } else {
        cfg
    }
}

/// The SyncPair, the full tick alternating between `update` and
/// `update_into` (into one output kept across ticks).
fn sync_pair<T: Real>(s: &[Tick]) -> Result<(), TestCaseError> {
    let cfg = SyncPairConfig::<T>::sync_paper();
    let mut retuned = cfg;
    retuned.cylinder1.motion.fault = other_fault();
    retuned.cylinder2.pressure.fault = other_fault();
    let ctl = SyncPair::new(cfg).unwrap();
    let mut out = SyncPairOutput::default();
    drive(
        s,
        ctl,
        |c| c.set_config(retuned).unwrap(),
        |i, a, b, m, r, dt| {
            let meas = [cylinder::<T>(&m[..5]), cylinder::<T>(&m[5..])];
            let reference = SyncPairReference {
                motion: motion_reference(r),
                counter: counter(r),
            };
            if i % 2 == 1 {
                a.update_into(&meas, &reference, dt, &mut out);
            } else {
                out = a.update(&meas, &reference, dt);
            }
            let cmd = b.update_commands(&meas, &reference, dt);
            let [[u1a, u1b], [u2a, u2b]] = out.commands;
            Ok((([u1a, u1b, u2a, u2b], out.flags.0), cmd))
        },
    )
}

/// One proptest per controller, from a table of rows
/// `#[test] fn name(inputs) => runner;`: each test runs the same inputs
/// through `runner` in f64 and in f32 (the runner takes each input by
/// reference).
macro_rules! in_f64_and_f32 {
    ($(#[test] fn $name:ident($($arg:ident in $strategy:expr),+) => $run:ident;)*) => {
        proptest! {
            #![proptest_config(config("commands_only", 48))]
            $(
                #[test]
                fn $name($($arg in $strategy),+) {
                    $run::<f64>($(&$arg),+)?;
                    $run::<f32>($(&$arg),+)?;
                }
            )*
        }
    };
}

in_f64_and_f32! {
    #[test]
    fn soft_rotary_commands_only_equals_the_full_tick(
        s in ticks(SOFT, SOFT_REF),
        fixed in any::<bool>()
    ) => soft_rotary;
    #[test]
    fn fsbasmc_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) => fsbasmc;
    #[test]
    fn arc_pressure_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) => arc_pressure;
    #[test]
    fn arc_motion_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) => arc_motion;
    #[test]
    fn sync_pair_commands_only_equals_the_full_tick(s in ticks(cyl2(), MREF)) => sync_pair;
    #[test]
    fn pid_position_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) => pid_position;
}
