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
use pneu_core::control::pid::{
    PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, VolumeMode,
};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairOutput, SyncPairReference};
use pneu_core::num::Real;
use pneu_core::trajectory::RefSample;
use proptest::prelude::*;
use rel_common::{config, corrupted, period, CYL};

/// Motion reference ranges: pos, vel, acc, jerk, counter p, counter rate,
/// valve-command correction of the ARC controllers \[V\].
const MREF: &[(f64, f64)] = &[
    (0.05, 0.45),
    (-0.3, 0.3),
    (-5.0, 5.0),
    (-100.0, 100.0),
    (2.0e5, 4.0e5),
    (-1.0e4, 1.0e4),
    (-3.0, 3.0),
];

/// Two cylinders' measurements (x, v, p_a, p_b, p_s each).
const CYL2: &[(f64, f64)] = &[
    (0.0, 0.5),
    (-0.5, 0.5),
    (1.0e5, 7.0e5),
    (1.0e5, 7.0e5),
    (5.0e5, 7.0e5),
    (0.0, 0.5),
    (-0.5, 0.5),
    (1.0e5, 7.0e5),
    (1.0e5, 7.0e5),
    (5.0e5, 7.0e5),
];
/// Soft rotary: angle, pressure, regulator pressure; reference angle, rate.
const SOFT: &[(f64, f64)] = &[(-0.5, 3.5), (1.0e5, 1.9e5), (1.9e5, 2.1e5)];
const SOFT_REF: &[(f64, f64)] = &[(0.3, 1.5), (-1.0, 1.0)];

/// One tick's inputs (plausible, sometimes corrupted), the period, and
/// whether the controller is retuned (its fault policy) before the tick.
fn ticks(
    meas: &'static [(f64, f64)],
    reference: &'static [(f64, f64)],
) -> impl Strategy<Value = Vec<(Vec<f64>, Vec<f64>, f64, bool)>> {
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

/// Asserts that the full tick's `(command, flags)` and the commands-only
/// tick's agree, and that both controllers are in the same state.
fn same<T: Real, const K: usize, C: std::fmt::Debug>(
    full: ([T; K], u16),
    commands: Guarded<T, K>,
    a: &C,
    b: &C,
) -> Result<(), TestCaseError> {
    let bits = |u: [T; K]| u.map(|x| x.to_f64().to_bits());
    prop_assert_eq!(bits(full.0), bits(commands.command));
    prop_assert_eq!(full.1, commands.flags.0);
    prop_assert_eq!(format!("{a:?}"), format!("{b:?}"));
    Ok(())
}

fn soft_rotary<T: Real>(
    s: &[(Vec<f64>, Vec<f64>, f64, bool)],
    fixed: bool,
) -> Result<(), TestCaseError> {
    let mut cfg = SoftRotaryConfig::<T>::soft_paper();
    if fixed {
        cfg = cfg.with_volume_mode(VolumeMode::Fixed { volume: t(2.35e-5) });
    }
    let mut a: SoftRotary<T> = SoftRotary::new(cfg).unwrap();
    let mut b = a;
    for (i, (m, r, dt, retune)) in s.iter().enumerate() {
        if *retune {
            let k = SoftRotaryConfig {
                fault: other_fault(),
                ..cfg
            };
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        // The ToF gives a sample on every third tick.
        let tof = (i % 3 == 0).then(|| t(0.05 + 0.01 * m[0]));
        let meas = SoftRotaryMeasurement {
            theta_rad: t(m[0]),
            pressure: t(m[1]),
            p_reg: t(m[2]),
            tof_distance: tof,
        };
        let reference = SoftRotaryReference {
            theta_rad: t(r[0]),
            theta_rate_rad_s: t(r[1]),
            theta_accel_rad_s2: Default::default(),
        };
        let full = a.update(&meas, &reference, t(*dt));
        let cmd = b.update_commands(&meas, &reference, t(*dt));
        same(([full.u1, full.u2], full.diag.flags.0), cmd, &a, &b)?;
    }
    Ok(())
}

fn fsbasmc<T: Real>(s: &[(Vec<f64>, Vec<f64>, f64, bool)]) -> Result<(), TestCaseError> {
    let cfg = FsbasmcConfig::<T>::vert_paper();
    let mut a = Fsbasmc::<T, 5>::new(cfg).unwrap();
    let mut b = a;
    for (m, r, dt, retune) in s {
        if *retune {
            let k = FsbasmcConfig {
                fault: other_fault(),
                ..cfg
            };
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        let meas = FsbasmcMeasurement {
            pos: t(m[0]),
            vel: t(m[1]),
            acc: t(m[2] * 1e-4),
        };
        let reference = RefSample {
            pos: t(r[0]),
            vel: t(r[1]),
            acc: t(r[2]),
            jerk: t(r[3]),
        };
        let full = a.update(&meas, &reference, t(*dt));
        let cmd = b.update_commands(&meas, &reference, t(*dt));
        same(([full.command], full.diag.flags.0), cmd, &a, &b)?;
    }
    Ok(())
}

fn pid_position<T: Real>(s: &[(Vec<f64>, Vec<f64>, f64, bool)]) -> Result<(), TestCaseError> {
    let cfg = rel_common::pid_position_config::<T>();
    let mut a = PidPosition::new(cfg).unwrap();
    let mut b = a;
    for (m, r, dt, retune) in s {
        if *retune {
            let k = PidPositionConfig {
                fault: other_fault(),
                ..cfg
            };
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        let meas = PositionMeasurement {
            x: t(m[0]),
            v: t(m[1]),
        };
        let reference = PositionReference {
            x: t(r[0]),
            v: t(r[1]),
        };
        let full = a.update(&meas, &reference, t(*dt));
        let cmd = b.update_commands(&meas, &reference, t(*dt));
        same(([full.command], full.flags.0), cmd, &a, &b)?;
    }
    Ok(())
}

fn cylinder<T: Real>(m: &[f64]) -> CylinderMeasurement<T> {
    CylinderMeasurement {
        x: t(m[0]),
        v: t(m[1]),
        p_a: t(m[2]),
        p_b: t(m[3]),
        p_s: t(m[4]),
    }
}

fn motion_reference<T: Real>(r: &[f64]) -> RefSample<T> {
    RefSample {
        pos: t(r[0]),
        vel: t(r[1]),
        acc: t(r[2]),
        jerk: t(r[3]),
    }
}

fn counter<T: Real>(r: &[f64]) -> PressureReference<T> {
    PressureReference {
        p: t(r[4]),
        rate: t(r[5]),
    }
}

/// ARC pressure on chamber B, with the correction of the reference vector
/// on odd ticks (through `update_commands_with_correction`) and none on
/// even ones (through `update_commands`).
fn arc_pressure<T: Real>(s: &[(Vec<f64>, Vec<f64>, f64, bool)]) -> Result<(), TestCaseError> {
    let cfg = ArcPressureConfig::<T>::sync_paper();
    let mut a = ArcPressure::new(cfg).unwrap();
    let mut b = a;
    for (i, (m, r, dt, retune)) in s.iter().enumerate() {
        if *retune {
            let k = ArcPressureConfig {
                fault: other_fault(),
                ..cfg
            };
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        let (meas, reference, dt) = (cylinder::<T>(m), counter::<T>(r), t::<T>(*dt));
        if i % 2 == 1 {
            let full = a.update_with_correction(&meas, &reference, dt, t(r[6]));
            let cmd = b.update_commands_with_correction(&meas, &reference, dt, t(r[6]));
            prop_assert_eq!(full.saturation, cmd.saturation);
            same(([full.command], full.diag.flags.0), cmd.guarded, &a, &b)?;
        } else {
            let full = a.update(&meas, &reference, dt);
            let cmd = b.update_commands(&meas, &reference, dt);
            same(([full.command], full.diag.flags.0), cmd, &a, &b)?;
        }
    }
    Ok(())
}

/// ARC motion on chamber A, ticked like [`arc_pressure`].
fn arc_motion<T: Real>(s: &[(Vec<f64>, Vec<f64>, f64, bool)]) -> Result<(), TestCaseError> {
    let cfg = ArcMotionConfig::<T>::sync_paper();
    let mut a = ArcMotion::new(cfg).unwrap();
    let mut b = a;
    for (i, (m, r, dt, retune)) in s.iter().enumerate() {
        if *retune {
            let k = ArcMotionConfig {
                fault: other_fault(),
                ..cfg
            };
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        let meas = cylinder::<T>(m);
        let reference = ArcMotionReference {
            motion: motion_reference(r),
            counter: counter(r),
        };
        let dt = t::<T>(*dt);
        if i % 2 == 1 {
            let full = a.update_with_correction(&meas, &reference, dt, t(r[6]));
            let cmd = b.update_commands_with_correction(&meas, &reference, dt, t(r[6]));
            prop_assert_eq!(full.saturation, cmd.saturation);
            same(([full.command], full.diag.flags.0), cmd.guarded, &a, &b)?;
        } else {
            let full = a.update(&meas, &reference, dt);
            let cmd = b.update_commands(&meas, &reference, dt);
            same(([full.command], full.diag.flags.0), cmd, &a, &b)?;
        }
    }
    Ok(())
}

/// The SyncPair, the full tick alternating between `update` and
/// `update_into` (into one output kept across ticks).
fn sync_pair<T: Real>(s: &[(Vec<f64>, Vec<f64>, f64, bool)]) -> Result<(), TestCaseError> {
    let cfg = SyncPairConfig::<T>::sync_paper();
    let mut a = SyncPair::new(cfg).unwrap();
    let mut b = a;
    let mut out = SyncPairOutput::default();
    for (i, (m, r, dt, retune)) in s.iter().enumerate() {
        if *retune {
            let mut k = cfg;
            k.cylinder1.motion.fault = other_fault();
            k.cylinder2.pressure.fault = other_fault();
            a.set_config(k).unwrap();
            b.set_config(k).unwrap();
        }
        let meas = [cylinder::<T>(&m[..5]), cylinder::<T>(&m[5..])];
        let reference = SyncPairReference {
            motion: motion_reference(r),
            counter: counter(r),
        };
        let dt = t::<T>(*dt);
        if i % 2 == 1 {
            a.update_into(&meas, &reference, dt, &mut out);
        } else {
            out = a.update(&meas, &reference, dt);
        }
        let cmd = b.update_commands(&meas, &reference, dt);
        let [[u1a, u1b], [u2a, u2b]] = out.commands;
        same(([u1a, u1b, u2a, u2b], out.flags.0), cmd, &a, &b)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(config("commands_only", 48))]

    #[test]
    fn soft_rotary_commands_only_equals_the_full_tick(
        s in ticks(SOFT, SOFT_REF),
        fixed in any::<bool>(),
    ) {
        soft_rotary::<f64>(&s, fixed)?;
        soft_rotary::<f32>(&s, fixed)?;
    }

    #[test]
    fn fsbasmc_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) {
        fsbasmc::<f64>(&s)?;
        fsbasmc::<f32>(&s)?;
    }

    #[test]
    fn arc_pressure_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) {
        arc_pressure::<f64>(&s)?;
        arc_pressure::<f32>(&s)?;
    }

    #[test]
    fn arc_motion_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) {
        arc_motion::<f64>(&s)?;
        arc_motion::<f32>(&s)?;
    }

    #[test]
    fn sync_pair_commands_only_equals_the_full_tick(s in ticks(CYL2, MREF)) {
        sync_pair::<f64>(&s)?;
        sync_pair::<f32>(&s)?;
    }

    #[test]
    fn pid_position_commands_only_equals_the_full_tick(s in ticks(CYL, MREF)) {
        pid_position::<f64>(&s)?;
        pid_position::<f32>(&s)?;
    }
}
