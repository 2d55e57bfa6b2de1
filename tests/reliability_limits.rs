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

fn inside<T: Real>(u: T, lo: T, hi: T) -> bool {
    u.is_finite() && lo <= u && u <= hi
}

fn t<T: Real>(x: f64) -> T {
    T::of(x)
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

fn arc_pressure<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = ArcPressureConfig::<T>::sync_paper();
    let mut c = ArcPressure::new(preset).unwrap();
    for &op in ops {
        let out = match op {
            Op::Retune(a, b) => {
                let v = preset.valve;
                let (lo, hi) = narrowed(
                    v.u_min.to_f64(),
                    v.u_max.to_f64(),
                    preset.safe_command.to_f64(),
                    a,
                    b,
                );
                let mut k = preset;
                (k.valve.u_min, k.valve.u_max) = (t(lo), t(hi));
                let _ = c.set_config(k);
                continue;
            }
            Op::Good(p) => c.update(
                &cylinder(p, false),
                &PressureReference {
                    p: t(2.0e5 + 3.0e5 * p),
                    rate: T::zero(),
                },
                t(1e-3),
            ),
            Op::Bad => c.update(
                &cylinder(0.5, true),
                &PressureReference {
                    p: t(3.0e5),
                    rate: T::zero(),
                },
                t(1e-3),
            ),
        };
        let v = c.config().valve;
        prop_assert!(
            inside(out.command, v.u_min, v.u_max),
            "{:?} outside [{:?}, {:?}]",
            out.command,
            v.u_min,
            v.u_max
        );
    }
    Ok(())
}

fn arc_motion<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = ArcMotionConfig::<T>::sync_paper();
    let mut c = ArcMotion::new(preset).unwrap();
    for &op in ops {
        let out = match op {
            Op::Retune(a, b) => {
                let v = preset.valve;
                let (lo, hi) = narrowed(
                    v.u_min.to_f64(),
                    v.u_max.to_f64(),
                    preset.safe_command.to_f64(),
                    a,
                    b,
                );
                let mut k = preset;
                (k.valve.u_min, k.valve.u_max) = (t(lo), t(hi));
                let _ = c.set_config(k);
                continue;
            }
            Op::Good(p) => c.update(&cylinder(p, false), &motion_ref(p), t(1e-3)),
            Op::Bad => c.update(&cylinder(0.5, true), &motion_ref(0.5), t(1e-3)),
        };
        let v = c.config().valve;
        prop_assert!(
            inside(out.command, v.u_min, v.u_max),
            "{:?} outside [{:?}, {:?}]",
            out.command,
            v.u_min,
            v.u_max
        );
    }
    Ok(())
}

fn sync_pair<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = SyncPairConfig::<T>::sync_paper();
    let mut c = SyncPair::new(preset).unwrap();
    for &op in ops {
        let (meas, r) = match op {
            Op::Retune(a, b) => {
                let mut k = preset;
                for (i, cyl) in [&mut k.cylinder1, &mut k.cylinder2].into_iter().enumerate() {
                    // The two cylinders and their two valves get different limits.
                    let (a, b) = if i == 0 { (a, b) } else { (b, a) };
                    let v = cyl.motion.valve;
                    let (lo, hi) = narrowed(
                        v.u_min.to_f64(),
                        v.u_max.to_f64(),
                        cyl.motion.safe_command.to_f64(),
                        a,
                        b,
                    );
                    (cyl.motion.valve.u_min, cyl.motion.valve.u_max) = (t(lo), t(hi));
                    let v = cyl.pressure.valve;
                    let (lo, hi) = narrowed(
                        v.u_min.to_f64(),
                        v.u_max.to_f64(),
                        cyl.pressure.safe_command.to_f64(),
                        b,
                        a,
                    );
                    (cyl.pressure.valve.u_min, cyl.pressure.valve.u_max) = (t(lo), t(hi));
                }
                let _ = c.set_config(k);
                continue;
            }
            Op::Good(p) => (
                [cylinder(p, false), cylinder(1.0 - p, false)],
                motion_ref(p),
            ),
            Op::Bad => ([cylinder(0.5, true), cylinder(0.5, false)], motion_ref(0.5)),
        };
        let out = c.update(
            &meas,
            &SyncPairReference {
                motion: r.motion,
                counter: r.counter,
            },
            t(1e-3),
        );
        let k = c.config();
        for (i, cyl) in [k.cylinder1, k.cylinder2].iter().enumerate() {
            let (m, p) = (cyl.motion.valve, cyl.pressure.valve);
            prop_assert!(
                inside(out.commands[i][0], m.u_min, m.u_max),
                "cylinder {} motion {:?}",
                i + 1,
                out.commands[i][0]
            );
            prop_assert!(
                inside(out.commands[i][1], p.u_min, p.u_max),
                "cylinder {} pressure {:?}",
                i + 1,
                out.commands[i][1]
            );
        }
    }
    Ok(())
}

fn fsbasmc<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = FsbasmcConfig::<T>::vert_paper();
    let mut c = Fsbasmc::<T, 5>::new(preset).unwrap();
    for &op in ops {
        let (meas, r) = match op {
            Op::Retune(a, b) => {
                let (lo, hi) = narrowed(
                    preset.u_min.to_f64(),
                    preset.u_max.to_f64(),
                    preset.u_neutral.to_f64(),
                    a,
                    b,
                );
                let mut k = preset;
                (k.u_min, k.u_max) = (t(lo), t(hi));
                let _ = c.set_config(k);
                continue;
            }
            Op::Good(p) => (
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
            Op::Bad => (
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
        prop_assert!(
            inside(out.command, k.u_min, k.u_max),
            "{:?} outside [{:?}, {:?}]",
            out.command,
            k.u_min,
            k.u_max
        );
    }
    Ok(())
}

fn pid_position<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = rel_common::pid_position_config::<T>();
    let mut c = PidPosition::new(preset).unwrap();
    for &op in ops {
        let out = match op {
            Op::Retune(a, b) => {
                let (lo, hi) = narrowed(0.0, 10.0, 5.0, a, b);
                let mut k = preset;
                (k.pid.out_min, k.pid.out_max) = (t(lo), t(hi));
                let _ = c.set_config(k);
                continue;
            }
            // Far from the reference: the command saturates at a limit.
            Op::Good(p) => c.update(
                &PositionMeasurement {
                    x: t(0.5 * p),
                    v: T::zero(),
                },
                &PositionReference {
                    x: t(0.5 * (1.0 - p)),
                    v: T::zero(),
                },
                t(1e-3),
            ),
            Op::Bad => c.update(
                &PositionMeasurement {
                    x: t(f64::NAN),
                    v: T::zero(),
                },
                &PositionReference {
                    x: T::zero(),
                    v: T::zero(),
                },
                t(1e-3),
            ),
        };
        let k = c.config().pid;
        prop_assert!(
            inside(out.command, k.out_min, k.out_max),
            "{:?} outside [{:?}, {:?}]",
            out.command,
            k.out_min,
            k.out_max
        );
    }
    Ok(())
}

fn soft_rotary<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
    let preset = SoftRotaryConfig::<T>::soft_paper();
    let mut c: SoftRotary<T> = SoftRotary::new(preset).unwrap();
    for &op in ops {
        let (theta, pressure) = match op {
            Op::Retune(a, _) => {
                let mut k = preset;
                k.duty_max = t(0.05 + 0.95 * a);
                let _ = c.set_config(k);
                continue;
            }
            Op::Good(p) => (t(4.0 * p), t(1.0e5 + 0.9e5 * p)),
            Op::Bad => (t(f64::NAN), t(1.5e5)),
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
        prop_assert!(
            inside(out.u1, T::zero(), d) && inside(out.u2, T::zero(), d),
            "duties {:?}, {:?} outside [0, {:?}]",
            out.u1,
            out.u2,
            d
        );
    }
    Ok(())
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
