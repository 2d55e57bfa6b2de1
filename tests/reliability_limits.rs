//! Actuator limits that hold across retuning (RELIABILITY.md, "Core"):
//! every controller, in f32 and f64, driven through random `set_config`
//! changes of its output limits (narrowed and widened) interleaved with good
//! ticks and runs of bad ticks, outputs a command inside the limits of the
//! config in use on every tick: the law's command, the held command, the
//! safe command and the recovery ramp after a fault.

mod rel_common;

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{PidPosition, PositionMeasurement, PositionReference};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::num::Real;
use pneu_core::trajectory::RefSample;
use proptest::prelude::*;
use rel_common::config;

/// One step of a run: a tick (good, or with a NaN measurement), or a
/// retune to limits drawn as fractions `(a, b)` of the preset's range.
#[derive(Debug, Clone, Copy)]
enum Op {
    Good(f64),
    Bad,
    Retune(f64, f64),
}

fn ops() -> impl Strategy<Value = Vec<Op>> {
    prop::collection::vec(
        prop_oneof![
            6 => (0.0..1.0f64).prop_map(Op::Good),
            3 => Just(Op::Bad),
            1 => (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| Op::Retune(a, b)),
        ],
        1..400,
    )
}

/// Limits `[lo, hi]` inside the preset's `[min, max]` that keep `keep`
/// (the safe command) inside: `a` and `b` pick how far each end moves in.
fn narrowed(min: f64, max: f64, keep: f64, a: f64, b: f64) -> (f64, f64) {
    (min + (keep - min) * a, max - (max - keep) * b)
}

/// Moves the limits `[lo, hi]` (the preset's) in by [`narrowed`].
fn narrow<T: Real>(lo: &mut T, hi: &mut T, keep: T, a: f64, b: f64) {
    let (l, h) = narrowed(lo.to_f64(), hi.to_f64(), keep.to_f64(), a, b);
    (*lo, *hi) = (t(l), t(h));
}

fn t<T: Real>(x: f64) -> T {
    T::of(x)
}

/// The phase of a good tick, or `None` for a bad one: the phase and
/// whether the measurement is NaN.
fn phase_or_bad(phase: Option<f64>) -> (f64, bool) {
    phase.map_or((0.5, true), |p| (p, false))
}

fn cylinder<T: Real>(phase: f64, bad: bool) -> CylinderMeasurement<T> {
    let x = 0.1 + 0.3 * phase;
    CylinderMeasurement {
        x: if bad { t(f64::NAN) } else { t(x) },
        v: t(0.2 * (phase - 0.5)),
        p_a: t(2.0e5 + 3.0e5 * phase),
        p_b: t(4.0e5 - 2.0e5 * phase),
        p_s: t(6.0e5),
    }
}

fn motion_ref<T: Real>(phase: f64) -> ArcMotionReference<T> {
    ArcMotionReference {
        motion: RefSample {
            pos: t(0.05 + 0.4 * (1.0 - phase)),
            vel: t(0.1),
            acc: T::zero(),
            jerk: T::zero(),
        },
        counter: PressureReference {
            p: t(3.0e5),
            rate: T::zero(),
        },
    }
}

/// Runs `ops` on `c`: `Op::Retune(a, b)` through `retune(c, a, b)`, a good
/// tick at phase `p` through `tick(c, Some(p))` and a bad one through
/// `tick(c, None)`, which returns each command of the tick with the limits
/// `(lo, hi)` of the config then in use. Every command must be finite and
/// inside its limits.
fn drive<T: Real, C, const N: usize>(
    ops: &[Op],
    c: &mut C,
    retune: impl Fn(&mut C, f64, f64),
    tick: impl Fn(&mut C, Option<f64>) -> [(T, T, T); N],
) -> Result<(), TestCaseError> {
    for &op in ops {
        let commands = match op {
            Op::Retune(a, b) => {
                retune(c, a, b);
                continue;
            }
            Op::Good(p) => tick(c, Some(p)),
            Op::Bad => tick(c, None),
        };
        for (j, (u, lo, hi)) in commands.into_iter().enumerate() {
            prop_assert!(
                u.is_finite() && lo <= u && u <= hi,
                "command {}: {:?} outside [{:?}, {:?}]",
                j,
                u,
                lo,
                hi
            );
        }
    }
    Ok(())
}

fn arc_pressure<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = ArcPressureConfig::<T>::sync_paper();
    let retune = |c: &mut ArcPressure<T>, a, b| {
        let mut k = preset;
        narrow(
            &mut k.valve.u_min,
            &mut k.valve.u_max,
            preset.safe_command,
            a,
            b,
        );
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut ArcPressure::new(preset).unwrap(),
        retune,
        |c, phase| {
            let (meas, p) = match phase {
                Some(p) => (cylinder(p, false), 2.0e5 + 3.0e5 * p),
                None => (cylinder(0.5, true), 3.0e5),
            };
            let r = PressureReference {
                p: t(p),
                rate: T::zero(),
            };
            let out = c.update(&meas, &r, t(1e-3));
            let v = c.config().valve;
            [(out.command, v.u_min, v.u_max)]
        },
    )
}

fn arc_motion<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = ArcMotionConfig::<T>::sync_paper();
    let retune = |c: &mut ArcMotion<T>, a, b| {
        let mut k = preset;
        narrow(
            &mut k.valve.u_min,
            &mut k.valve.u_max,
            preset.safe_command,
            a,
            b,
        );
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut ArcMotion::new(preset).unwrap(),
        retune,
        |c, phase| {
            let (p, bad) = phase_or_bad(phase);
            let out = c.update(&cylinder(p, bad), &motion_ref(p), t(1e-3));
            let v = c.config().valve;
            [(out.command, v.u_min, v.u_max)]
        },
    )
}

fn sync_pair<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = SyncPairConfig::<T>::sync_paper();
    let retune = |c: &mut SyncPair<T>, a, b| {
        let mut k = preset;
        for (i, cyl) in [&mut k.cylinder1, &mut k.cylinder2].into_iter().enumerate() {
            // The two cylinders and their two valves get different limits.
            let (a, b) = if i == 0 { (a, b) } else { (b, a) };
            let (m, p) = (&mut cyl.motion, &mut cyl.pressure);
            narrow(&mut m.valve.u_min, &mut m.valve.u_max, m.safe_command, a, b);
            narrow(&mut p.valve.u_min, &mut p.valve.u_max, p.safe_command, b, a);
        }
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut SyncPair::new(preset).unwrap(),
        retune,
        |c, phase| {
            let (meas, r) = match phase {
                Some(p) => (
                    [cylinder(p, false), cylinder(1.0 - p, false)],
                    motion_ref(p),
                ),
                None => ([cylinder(0.5, true), cylinder(0.5, false)], motion_ref(0.5)),
            };
            let r = SyncPairReference {
                motion: r.motion,
                counter: r.counter,
            };
            let out = c.update(&meas, &r, t(1e-3));
            let k = c.config();
            let (m1, p1) = (k.cylinder1.motion.valve, k.cylinder1.pressure.valve);
            let (m2, p2) = (k.cylinder2.motion.valve, k.cylinder2.pressure.valve);
            let [[u1m, u1p], [u2m, u2p]] = out.commands;
            [
                (u1m, m1.u_min, m1.u_max),
                (u1p, p1.u_min, p1.u_max),
                (u2m, m2.u_min, m2.u_max),
                (u2p, p2.u_min, p2.u_max),
            ]
        },
    )
}

fn fsbasmc<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = FsbasmcConfig::<T>::vert_paper();
    let retune = |c: &mut Fsbasmc<T, 5>, a, b| {
        let mut k = preset;
        narrow(&mut k.u_min, &mut k.u_max, preset.u_neutral, a, b);
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut Fsbasmc::new(preset).unwrap(),
        retune,
        |c, phase| {
            let (meas, r) = match phase {
                Some(p) => (
                    FsbasmcMeasurement {
                        pos: t(0.2 * p),
                        vel: t(0.1),
                        acc: T::zero(),
                    },
                    RefSample {
                        pos: t(0.2 * (1.0 - p)),
                        vel: t(0.1),
                        acc: T::zero(),
                        jerk: T::zero(),
                    },
                ),
                None => (
                    FsbasmcMeasurement {
                        pos: t(f64::NAN),
                        vel: T::zero(),
                        acc: T::zero(),
                    },
                    RefSample::default(),
                ),
            };
            let out = c.update(&meas, &r, t(1e-3));
            let k = c.config();
            [(out.command, k.u_min, k.u_max)]
        },
    )
}

fn pid_position<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = rel_common::pid_position_config::<T>();
    let retune = |c: &mut PidPosition<T>, a, b| {
        let (lo, hi) = narrowed(0.0, 10.0, 5.0, a, b);
        let mut k = preset;
        (k.pid.out_min, k.pid.out_max) = (t(lo), t(hi));
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut PidPosition::new(preset).unwrap(),
        retune,
        |c, phase| {
            // Far from the reference: the command saturates at a limit.
            let (x, x_ref) = match phase {
                Some(p) => (t(0.5 * p), t(0.5 * (1.0 - p))),
                None => (t(f64::NAN), T::zero()),
            };
            let meas = PositionMeasurement { x, v: T::zero() };
            let r = PositionReference {
                x: x_ref,
                v: T::zero(),
            };
            let out = c.update(&meas, &r, t(1e-3));
            let k = c.config().pid;
            [(out.command, k.out_min, k.out_max)]
        },
    )
}

fn soft_rotary<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = SoftRotaryConfig::<T>::soft_paper();
    let retune = |c: &mut SoftRotary<T>, a, _| {
        let mut k = preset;
        k.duty_max = t(0.05 + 0.95 * a);
        let _ = c.set_config(k);
    };
    drive(
        ops,
        &mut SoftRotary::new(preset).unwrap(),
        retune,
        |c, phase| {
            let (theta, pressure) = match phase {
                Some(p) => (t(4.0 * p), t(1.0e5 + 0.9e5 * p)),
                None => (t(f64::NAN), t(1.5e5)),
            };
            let out = c.update(
                &SoftRotaryMeasurement {
                    theta_rad: theta,
                    pressure,
                    p_reg: t(2.5e5),
                    tof_distance: None,
                },
                &SoftRotaryReference {
                    theta_rad: t(2.0),
                    theta_rate_rad_s: T::zero(),
                    theta_accel_rad_s2: Default::default(),
                },
                t(1e-3),
            );
            let d = c.config().duty_max;
            [(out.u1, T::zero(), d), (out.u2, T::zero(), d)]
        },
    )
}

proptest! {
    #![proptest_config(config("reliability_limits", 64))]

    #[test]
    fn every_command_inside_the_limits_in_use_across_retunes(ops in ops()) {
        arc_pressure::<f64>(&ops)?;
        arc_pressure::<f32>(&ops)?;
        arc_motion::<f64>(&ops)?;
        arc_motion::<f32>(&ops)?;
        sync_pair::<f64>(&ops)?;
        sync_pair::<f32>(&ops)?;
        fsbasmc::<f64>(&ops)?;
        fsbasmc::<f32>(&ops)?;
        pid_position::<f64>(&ops)?;
        pid_position::<f32>(&ops)?;
        soft_rotary::<f64>(&ops)?;
        soft_rotary::<f32>(&ops)?;
    }
}

/// The case that showed the hole: PidPosition saturated at 0 V in [0, 10],
/// then retuned to [2, 8]: the held command of a bad tick and the start of
/// the recovery ramp were the old limit's 0 V.
#[test]
fn pid_position_narrowed_after_saturation_holds_inside() {
    let ops: Vec<Op> = std::iter::repeat_n(Op::Good(1.0), 10)
        .chain([Op::Retune(0.4, 0.4), Op::Bad, Op::Good(1.0), Op::Good(1.0)])
        .collect();
    pid_position::<f64>(&ops).unwrap();
    pid_position::<f32>(&ops).unwrap();
}
