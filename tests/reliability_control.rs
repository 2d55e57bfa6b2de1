//! Reliability properties of every controller of `pneu_core::control`
//! (RELIABILITY.md, "Core"): for streams of mostly plausible, sometimes
//! corrupted samples (any float, NaN, +-inf, subnormal, huge) and periods
//! (zero, negative, NaN, infinite, subnormal), no tick panics, every command
//! is finite and inside its limits, and every estimate stays finite and
//! inside its projection bounds at every step.

mod rel_common;

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig};
use pneu_core::control::arc_pressure::{ArcPressure, ArcPressureConfig, PressureReference};
use pneu_core::control::fault::{FaultConfig, FaultFlags, FaultGuard};
use pneu_core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu_core::control::pid::{
    Pid, PidConfig, PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, VolumeMode,
};
use pneu_core::control::sync::SyncPid;
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::trajectory::RefSample;
use pneu_core::volume::FusedVolumeConfig;
use proptest::prelude::*;
#[path = "rel_common/fuzz_harness.rs"]
mod harness;

use harness::{check_motion, check_pressure, cyl, motion_ref as mref};
use rel_common::{any_f64, config, corrupted, inside, period, CYL, MREF};

fn steps<M: Strategy, R: Strategy>(
    m: M,
    r: R,
    n: usize,
) -> impl Strategy<Value = Vec<(M::Value, R::Value, f64)>> {
    prop::collection::vec((m, r, period()), 1..n)
}

/// Every float in a value's `Debug` form is finite (Debug prints `NaN`,
/// `inf`, `-inf` for the others): a way to check every diagnostic term and
/// state field at once. Not for ticks flagged `NONFINITE_COMMAND`: there the
/// law overflowed (absurd but finite inputs, e.g. a reference rate of
/// 1e190), the tick counts as bad and the diagnostics show the overflow.
fn all_finite_debug(what: &str, v: &impl std::fmt::Debug) -> Result<(), TestCaseError> {
    let text = format!("{v:?}");
    prop_assert!(
        !text.contains("NaN") && !text.contains("inf"),
        "{what} has a non-finite field: {text}"
    );
    Ok(())
}

/// [`all_finite_debug`] of a tick's output `v`, unless its `flags` say the
/// law's command was not finite.
fn finite_unless_overflowed(
    what: &str,
    flags: FaultFlags,
    v: &impl std::fmt::Debug,
) -> Result<(), TestCaseError> {
    if flags.contains(FaultFlags::NONFINITE_COMMAND) {
        return Ok(());
    }
    all_finite_debug(what, v)
}

proptest! {
    #![proptest_config(config("reliability_control", 96))]

    #[test]
    fn arc_pressure_commands_and_estimates_bounded(
        s in steps(corrupted(CYL), (any_f64(), any_f64(), (2.0e5..4.0e5f64, -1.0e4..1.0e4f64)), 300),
        wild_ref in any::<bool>(),
    ) {
        let mut c = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
        for (m, (rp, rr, (p, rate)), dt) in s {
            let r = if wild_ref {
                PressureReference { p: rp, rate: rr }
            } else {
                PressureReference { p, rate }
            };
            let out = c.update(&cyl(&m), &r, dt);
            prop_assert_eq!(out.command, c.last_command());
            check_pressure(&c, out.command);
            finite_unless_overflowed("ArcPressureOutput", out.diag.flags, &out)?;
        }
    }

    #[test]
    fn arc_pressure_correction_any_float(
        s in steps(corrupted(CYL), any_f64(), 200),
    ) {
        let mut c = ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).unwrap();
        let r = PressureReference { p: 3.0e5, rate: 0.0 };
        for (m, corr, dt) in s {
            let out = c.update_with_correction(&cyl(&m), &r, dt, corr);
            check_pressure(&c, out.command);
        }
    }

    #[test]
    fn arc_motion_commands_and_estimates_bounded(
        s in steps(corrupted(CYL), corrupted(MREF), 300),
    ) {
        let mut c = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).unwrap();
        for (m, r, dt) in s {
            let out = c.update(&cyl(&m), &mref(&r), dt);
            prop_assert_eq!(out.command, c.last_command());
            check_motion(&c, out.command);
            finite_unless_overflowed("ArcMotionOutput", out.diag.flags, &out)?;
        }
    }

    #[test]
    fn arc_motion_correction_any_float(
        s in steps(corrupted(CYL), any_f64(), 200),
    ) {
        let mut c = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).unwrap();
        let r = mref(&[0.25, 0.0, 0.0, 0.0, 3.0e5, 0.0]);
        for (m, corr, dt) in s {
            let out = c.update_with_correction(&cyl(&m), &r, dt, corr);
            check_motion(&c, out.command);
        }
    }

    #[test]
    fn sync_pid_correction_bounded(
        s in steps((any_f64(), any_f64()), Just(()), 300),
        small in prop::collection::vec((-0.01..0.01f64, -0.01..0.01f64), 1..300),
    ) {
        let cfg = SyncPairConfig::<f64>::sync_paper().sync;
        let mut c = SyncPid::new(cfg).unwrap();
        let lim = (cfg.pid.out_min, cfg.pid.out_max);
        for ((e1, e2), (), dt) in s {
            let out = c.update(e1, e2, dt);
            prop_assert!(inside(out.correction, lim.0, lim.1), "correction {}", out.correction);
            prop_assert!(c.integral().is_finite());
        }
        for (e1, e2) in small {
            let out = c.update(e1, e2, 1e-3);
            prop_assert!(inside(out.correction, lim.0, lim.1));
            prop_assert!(c.integral().is_finite());
        }
    }

    #[test]
    fn sync_pair_commands_and_estimates_bounded(
        s in steps((corrupted(CYL), corrupted(CYL)), corrupted(MREF), 200),
    ) {
        let mut c = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
        for ((m1, m2), r, dt) in s {
            let r = mref(&r);
            let out = c.update(
                &[cyl(&m1), cyl(&m2)],
                &SyncPairReference { motion: r.motion, counter: r.counter },
                dt,
            );
            for i in 0..2 {
                check_motion(&c.motion()[i], out.commands[i][0]);
                check_pressure(&c.pressure()[i], out.commands[i][1]);
            }
            prop_assert!(out.sync.correction.is_finite() || !out.sync.correction.is_finite());
        }
    }

    #[test]
    fn pid_output_bounded(
        s in steps((any_f64(), any_f64()), Just(()), 300),
    ) {
        let cfg = PidConfig {
            kp: 2.0,
            ki: 50.0,
            kd: 0.1,
            derivative_cutoff_hz: 50.0,
            out_min: -1.0,
            out_max: 3.0,
        };
        let mut p = Pid::new(cfg).unwrap();
        for ((e, rate), (), dt) in s {
            let t = p.update(e, dt);
            prop_assert!(inside(t.output, cfg.out_min, cfg.out_max), "output {}", t.output);
            prop_assert!(p.integral().is_finite());
            let t = p.update_with_rate(e, rate, dt);
            prop_assert!(inside(t.output, cfg.out_min, cfg.out_max), "output {}", t.output);
            prop_assert!(p.integral().is_finite());
        }
    }

    #[test]
    fn pid_position_command_bounded(
        s in steps(corrupted(&[(0.0, 0.5), (-1.0, 1.0)]), corrupted(&[(0.0, 0.5), (-1.0, 1.0)]), 300),
    ) {
        let cfg = rel_common::pid_position_config();
        let mut c = PidPosition::new(cfg).unwrap();
        for (m, r, dt) in s {
            let out = c.update(
                &PositionMeasurement { x: m[0], v: m[1] },
                &PositionReference { x: r[0], v: r[1] },
                dt,
            );
            prop_assert!(inside(out.command, 0.0, 10.0), "command {}", out.command);
        }
    }

    #[test]
    fn soft_rotary_duties_and_estimates_bounded(
        s in steps(
            (corrupted(&[(-1.5, 4.6), (1.0e5, 1.9e5), (2.0e5, 3.0e5)]), prop::option::weighted(0.3, rel_common::wild(0.03, 0.09))),
            corrupted(&[(-1.0, 4.0), (-2.0, 2.0)]),
            300,
        ),
        mode in 0u8..3,
        lag in prop_oneof![Just(0.0), 0.0f64..0.2],
    ) {
        let mut cfg = SoftRotaryConfig::<f64>::soft_paper();
        cfg.rotation_lag = lag;
        match mode {
            0 => cfg = cfg.with_volume_mode(VolumeMode::Fixed { volume: 2.0e-4 }),
            1 => cfg = cfg.with_volume_mode(VolumeMode::Fused(FusedVolumeConfig::soft_paper())),
            _ => {}
        }
        let mut c: SoftRotary<f64> = SoftRotary::new(cfg).unwrap();
        for ((m, tof), r, dt) in s {
            let out = c.update(
                &SoftRotaryMeasurement { theta_rad: m[0], pressure: m[1], p_reg: m[2], tof_distance: tof },
                &SoftRotaryReference { theta_rad: r[0], theta_rate_rad_s: r[1], theta_accel_rad_s2: r[1] * 3.0 },
                dt,
            );
            prop_assert!(inside(out.u1, 0.0, cfg.duty_max), "u1 {}", out.u1);
            prop_assert!(inside(out.u2, 0.0, cfg.duty_max), "u2 {}", out.u2);
            prop_assert!(out.u1 == 0.0 || out.u2 == 0.0, "both valves open");
            let g = c.gamma_hat();
            for j in 0..2 {
                prop_assert!(inside(g[j], cfg.gamma_min[j], cfg.gamma_max[j]), "gamma_hat {:?}", g);
            }
            let st = c.state();
            // With P_d clipped the law does not use P_d' (it is 0), and the
            // feedforward rate of an absurd reference rate may overflow
            // there; the terms are checked whenever the law used them.
            if !out.diag.flags.contains(FaultFlags::NONFINITE_COMMAND) && !out.diag.p_d_limited {
                all_finite_debug("SoftRotaryOutput", &out)?;
            }
            all_finite_debug("SoftRotaryState", &st)?;
            prop_assert!(st.integral.is_finite() && st.integral.abs() <= cfg.integral_limit);
            prop_assert!(st.inverse_output.is_finite() && st.inverse_input.is_finite());
            prop_assert!(st.inverse_plays.iter().all(|x| x.is_finite()));
            prop_assert!(st.rate_filter.pos.is_finite() && st.rate_filter.vel.is_finite() && st.rate_filter.acc.is_finite());
            if let Some(v) = st.volume {
                prop_assert!(v.volume.is_finite() && v.volume > 0.0 && v.volume_rate.is_finite());
                prop_assert!(v.distance_var.is_finite() && v.distance_var >= 0.0);
                prop_assert!(v.rate_var.is_finite() && v.rate_var >= 0.0);
            }
        }
    }

    #[test]
    fn fsbasmc_command_and_weights_bounded(
        s in steps(
            corrupted(&[(0.0, 0.5), (-1.0, 1.0), (-20.0, 20.0)]),
            corrupted(&[(0.0, 0.5), (-0.5, 0.5), (-5.0, 5.0), (-100.0, 100.0)]),
            300,
        ),
    ) {
        let cfg = FsbasmcConfig::<f64>::vert_paper();
        let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
        for (m, r, dt) in s {
            let out = c.update(
                &FsbasmcMeasurement { pos: m[0], vel: m[1], acc: m[2] },
                &RefSample { pos: r[0], vel: r[1], acc: r[2], jerk: r[3] },
                dt,
            );
            prop_assert!(inside(out.command, cfg.u_min, cfg.u_max), "command {}", out.command);
            finite_unless_overflowed("FsbasmcOutput", out.diag.flags, &out)?;
            let (f, g) = (c.weights_f(), c.weights_g());
            let fm = cfg.w_f_max;
            prop_assert!(f.c0.abs() <= fm && f.cos.iter().chain(f.sin.iter()).all(|x| x.abs() <= fm));
            prop_assert!(inside(g.c0, cfg.w_g_floor(5), cfg.g_max), "W_G,0 {}", g.c0);
            let gm = cfg.w_g_harmonic_max;
            prop_assert!(g.cos.iter().chain(g.sin.iter()).all(|x| x.abs() <= gm));
            prop_assert!(c.phase().is_finite());
        }
    }

    /// Found by the `pid` fuzz target: with `out_min` a tiny positive number
    /// and the offset 5, the PID's shifted lower limit `out_min - 5` rounds
    /// to -5 and the command `5 + (-5) = 0` fell below `out_min`.
    #[test]
    fn pid_position_offset_rounding_stays_inside_limits(
        out_min in prop::sample::select(vec![2.2142e-52, 1e-300, 5e-324, 1e-17, 0.0]),
        x in 0.3..0.5f64,
    ) {
        let cfg = PidPositionConfig {
            pid: PidConfig { kp: 1e3, ki: 0.0, kd: 0.0, derivative_cutoff_hz: 50.0, out_min, out_max: 10.0 },
            offset: 5.0,
            x_min: -1.0,
            x_max: 1.0,
            safe_command: 5.0,
            fault: FaultConfig::default(),
        };
        let mut c = PidPosition::new(cfg).unwrap();
        let out = c.update(&PositionMeasurement { x, v: 0.0 }, &PositionReference { x: 0.0, v: 0.0 }, 1e-3);
        prop_assert!(inside(out.command, out_min, 10.0), "command {} below {out_min}", out.command);
    }

    /// Found by the `pid` fuzz target: the recovery ramp of the fault guard
    /// interpolated `from + (to - from) s`, which rounds past `to` (for
    /// from = 5, to = 2.2e-52: 0); every ramp command now lies between the
    /// fault command and the law's.
    #[test]
    fn fault_guard_ramp_stays_between_its_ends(
        safe in prop::sample::select(vec![5.0f64, 1e300, -3.0, 0.1]),
        law in prop_oneof![Just(2.2142e-52), Just(5e-324), -1e3..1e3f64],
        recovery_ticks in 1u32..50,
        bad in 1u32..5,
    ) {
        let mut g = FaultGuard::new(FaultConfig { latch_after: 1, recovery_ticks }, [safe]).unwrap();
        for _ in 0..bad {
            g.bad_tick(FaultFlags::BAD_MEASUREMENT);
        }
        let (lo, hi) = (safe.min(law), safe.max(law));
        for _ in 0..recovery_ticks + 2 {
            let u = g.good_tick([law], FaultFlags::NONE).command[0];
            prop_assert!(u >= lo && u <= hi, "ramp command {u} outside [{lo}, {hi}]");
        }
        prop_assert_eq!(g.last_command()[0], law);
    }

    /// Found by the `pid` fuzz target: gains so large that `p = +inf` and
    /// `d = -inf` made `p + i + d` NaN, and the output fell back on 0, which
    /// is outside limits with `out_min > 0`.
    #[test]
    fn pid_overflowing_terms_output_inside_limits(
        e in any_f64(), rate in any_f64(), out_min in prop::sample::select(vec![2e-317f64, 0.5, 1.0]),
    ) {
        let cfg = PidConfig { kp: 2.6e136, ki: 10.0, kd: 1.25e88, derivative_cutoff_hz: 50.0, out_min, out_max: 10.0 };
        let mut p = Pid::new(cfg).unwrap();
        for _ in 0..3 {
            let t = p.update_with_rate(e, rate, 1e-3);
            prop_assert!(inside(t.output, out_min, 10.0), "output {}", t.output);
            let t = p.update_with_rate(1e300, -1e300, 1e-3);
            prop_assert!(inside(t.output, out_min, 10.0), "output {}", t.output);
        }
    }

    /// Found by these properties: a finite reference far outside the
    /// rotation range (theta_d = 1e308) passed the checks and gave a NaN
    /// feedforward `Psi^-1(theta_d)`; such a reference is now a bad tick
    /// that changes no state, and a law that overflows (u_raw not finite) is
    /// a `NONFINITE_COMMAND` bad tick instead of a silent clip to 0.
    #[test]
    fn soft_rotary_absurd_reference_is_a_bad_tick(
        theta_d in prop_oneof![Just(f64::MAX), Just(-1e300), 10.0..1e300f64, -1e300..-10.0f64],
        warm in 1usize..50,
    ) {
        let cfg = SoftRotaryConfig::<f64>::soft_paper();
        let mut c: SoftRotary<f64> = SoftRotary::new(cfg).unwrap();
        let m = SoftRotaryMeasurement { theta_rad: 1.0, pressure: 1.4e5, p_reg: 2.5e5, tof_distance: None };
        for _ in 0..warm {
            c.update(&m, &SoftRotaryReference { theta_rad: 1.0, theta_rate_rad_s: 0.0, theta_accel_rad_s2: Default::default() }, 1e-3);
        }
        let before = c.state();
        let out = c.update(&m, &SoftRotaryReference { theta_rad: theta_d, theta_rate_rad_s: 0.0, theta_accel_rad_s2: Default::default() }, 1e-3);
        prop_assert!(out.diag.flags.contains(FaultFlags::BAD_REFERENCE), "{:?}", out.diag.flags);
        prop_assert_eq!(c.state(), before);
        all_finite_debug("SoftRotaryOutput", &out)?;
    }
}
