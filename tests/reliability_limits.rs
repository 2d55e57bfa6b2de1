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

/// Narrows the valve-command limits of an ARC config towards its safe
/// command by [`narrowed`].
macro_rules! narrow_valve {
    ($k:expr, $a:expr, $b:expr) => {{
        let keep = $k.safe_command;
        narrow(&mut $k.valve.u_min, &mut $k.valve.u_max, keep, $a, $b)
    }};
}

/// Asserts that every command of a tick is finite and inside its limits.
fn check<T: Real, const N: usize>(
    commands: [T; N],
    limits: [(T, T); N],
) -> Result<(), TestCaseError> {
    for (j, (u, (lo, hi))) in commands.into_iter().zip(limits).enumerate() {
        prop_assert!(
            u.is_finite() && lo <= u && u <= hi,
            "command {}: {:?} outside [{:?}, {:?}]",
            j,
            u,
            lo,
            hi
        );
    }
    Ok(())
}

/// One runner per controller, from rows
/// `fn name(controller type, preset) { retune, tick, limits }`. The runner
/// builds the controller from the preset and goes through the ops: on
/// `Op::Retune(a, b)` it applies `retune: |k, a, b| edit` to a copy `k` of
/// the preset and sets it (a refused config is kept out, as `set_config`
/// promises); on a good tick at phase `p` it runs `tick: |c, phase| commands`
/// with `Some(p)`, on a bad one with `None`, and checks each command against
/// `limits: |k| [(lo, hi), ..]` of the config then in use. It also
/// writes `every_controller`, which runs each in f64 and in f32.
macro_rules! limit_runners {
    ($(fn $name:ident($ctl:ty, $preset:expr) {
        retune: |$k:ident, $a:pat_param, $b:pat_param| $retune:expr,
        tick: |$c:ident, $phase:ident| $tick:expr,
        limits: |$kl:ident| $limits:expr $(,)?
    })*) => {
        $(
            fn $name<T: Real>(ops: &[Op]) -> Result<(), TestCaseError> {
                let preset = $preset;
                let mut ctl = <$ctl>::new(preset).unwrap();
                for &op in ops {
                    let $phase = match op {
                        Op::Retune(a, b) => {
                            let (mut $k, $a, $b) = (preset, a, b);
                            $retune;
                            let _ = ctl.set_config($k);
                            continue;
                        }
                        Op::Good(p) => Some(p),
                        Op::Bad => None,
                    };
                    let $c = &mut ctl;
                    let commands = $tick;
                    let $kl = ctl.config();
                    check(commands, $limits)?;
                }
                Ok(())
            }
        )*

        /// Every runner, in f64 and in f32.
        fn every_controller(ops: &[Op]) -> Result<(), TestCaseError> {
            $(
                $name::<f64>(ops)?;
                $name::<f32>(ops)?;
            )*
            Ok(())
        }
    };
}

limit_runners! {
    fn arc_pressure(ArcPressure<T>, ArcPressureConfig::sync_paper()) {
        retune: |k, a, b| narrow_valve!(k, a, b),
        tick: |c, phase| {
            let (meas, p) = match phase {
                Some(p) => (cylinder(p, false), 2.0e5 + 3.0e5 * p),
                None => (cylinder(0.5, true), 3.0e5),
            };
            let r = PressureReference { p: t(p), rate: T::zero() };
            [c.update(&meas, &r, t(1e-3)).command]
        },
        limits: |k| [(k.valve.u_min, k.valve.u_max)],
    }

    fn arc_motion(ArcMotion<T>, ArcMotionConfig::sync_paper()) {
        retune: |k, a, b| narrow_valve!(k, a, b),
        tick: |c, phase| {
            let (p, bad) = phase_or_bad(phase);
            [c.update(&cylinder(p, bad), &motion_ref(p), t(1e-3)).command]
        },
        limits: |k| [(k.valve.u_min, k.valve.u_max)],
    }

    fn sync_pair(SyncPair<T>, SyncPairConfig::sync_paper()) {
        // The two cylinders and their two valves get different limits.
        retune: |k, a, b| {
            narrow_valve!(k.cylinder1.motion, a, b);
            narrow_valve!(k.cylinder1.pressure, b, a);
            narrow_valve!(k.cylinder2.motion, b, a);
            narrow_valve!(k.cylinder2.pressure, a, b);
        },
        tick: |c, phase| {
            let (meas, r) = match phase {
                Some(p) => ([cylinder(p, false), cylinder(1.0 - p, false)], motion_ref(p)),
                None => ([cylinder(0.5, true), cylinder(0.5, false)], motion_ref(0.5)),
            };
            let r = SyncPairReference { motion: r.motion, counter: r.counter };
            let [[u1m, u1p], [u2m, u2p]] = c.update(&meas, &r, t(1e-3)).commands;
            [u1m, u1p, u2m, u2p]
        },
        limits: |k| {
            let (m1, p1) = (k.cylinder1.motion.valve, k.cylinder1.pressure.valve);
            let (m2, p2) = (k.cylinder2.motion.valve, k.cylinder2.pressure.valve);
            [(m1.u_min, m1.u_max), (p1.u_min, p1.u_max), (m2.u_min, m2.u_max), (p2.u_min, p2.u_max)]
        },
    }

    fn fsbasmc(Fsbasmc<T, 5>, FsbasmcConfig::vert_paper()) {
        retune: |k, a, b| narrow(&mut k.u_min, &mut k.u_max, k.u_neutral, a, b),
        tick: |c, phase| {
            let (meas, r) = match phase {
                Some(p) => (
                    FsbasmcMeasurement { pos: t(0.2 * p), vel: t(0.1), acc: T::zero() },
                    RefSample { pos: t(0.2 * (1.0 - p)), vel: t(0.1), acc: T::zero(), jerk: T::zero() },
                ),
                None => (
                    FsbasmcMeasurement { pos: t(f64::NAN), vel: T::zero(), acc: T::zero() },
                    RefSample::default(),
                ),
            };
            [c.update(&meas, &r, t(1e-3)).command]
        },
        limits: |k| [(k.u_min, k.u_max)],
    }

    fn pid_position(PidPosition<T>, rel_common::pid_position_config()) {
        retune: |k, a, b| {
            let (lo, hi) = narrowed(0.0, 10.0, 5.0, a, b);
            (k.pid.out_min, k.pid.out_max) = (t(lo), t(hi));
        },
        // Far from the reference: the command saturates at a limit.
        tick: |c, phase| {
            let (x, x_ref) = match phase {
                Some(p) => (t(0.5 * p), t(0.5 * (1.0 - p))),
                None => (t(f64::NAN), T::zero()),
            };
            let meas = PositionMeasurement { x, v: T::zero() };
            let r = PositionReference { x: x_ref, v: T::zero() };
            [c.update(&meas, &r, t(1e-3)).command]
        },
        limits: |k| [(k.pid.out_min, k.pid.out_max)],
    }

    fn soft_rotary(SoftRotary<T>, SoftRotaryConfig::soft_paper()) {
        retune: |k, a, _| k.duty_max = t(0.05 + 0.95 * a),
        tick: |c, phase| {
            let (theta_rad, pressure) = match phase {
                Some(p) => (t(4.0 * p), t(1.0e5 + 0.9e5 * p)),
                None => (t(f64::NAN), t(1.5e5)),
            };
            let meas = SoftRotaryMeasurement { theta_rad, pressure, p_reg: t(2.5e5), tof_distance: None };
            let r = SoftRotaryReference {
                theta_rad: t(2.0),
                theta_rate_rad_s: T::zero(),
                theta_accel_rad_s2: Default::default(),
            };
            let out = c.update(&meas, &r, t(1e-3));
            [out.u1, out.u2]
        },
        limits: |k| [(T::zero(), k.duty_max), (T::zero(), k.duty_max)],
    }
}

proptest! {
    #![proptest_config(config("reliability_limits", 64))]

    #[test]
    fn every_command_inside_the_limits_in_use_across_retunes(ops in ops()) {
        every_controller(&ops)?;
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
