//! Two synchronised rodless cylinders (seed 000 Fig. 2): per cylinder an ARC
//! motion controller on chamber A and an ARC pressure controller on chamber
//! B, plus the synchronisation PID whose output corrects the two chamber-A
//! valve commands (eq. 40-41).
//!
//! Per tick:
//! 1. `e_s = e_x1 - e_x2` from the two tracking errors and `u_s` from the
//!    synchronisation PID ([`crate::control::sync`]).
//! 2. Motion controller 1 gets the correction `-u_s`, motion controller 2
//!    `+u_s` ([`ArcMotion::update_with_correction`]: added before the valve
//!    limits).
//! 3. Each pressure controller keeps its chamber B on the counter-pressure
//!    trajectory; with `share_flow_coefficient` it uses its cylinder's
//!    on-line C_q estimate (the same valve type on both chambers).
//!
//! Anti-windup of the synchronisation integral: it is restored to its value
//! before the tick if either motion controller rejected the tick (bad
//! input), or if a motion controller's command sits on the valve limit in
//! the direction its correction pushes (the correction could not act).
//! The motion and pressure controllers keep their own fault policies; the
//! pair's flags are the union of theirs.

use crate::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionOutput, ArcMotionReference};
use crate::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, ArcPressureOutput, CylinderMeasurement, PressureReference,
    Saturation,
};
use crate::control::fault::FaultFlags;
use crate::control::sync::{SyncConfig, SyncOutput, SyncPid};
use crate::error::{ConfigError, InSection};
use crate::num::Real;
use crate::trajectory::RefSample;

/// The two controllers of one cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CylinderControlConfig<T: Real> {
    /// ARC motion controller (chamber A).
    pub motion: ArcMotionConfig<T>,
    /// ARC pressure controller (chamber B).
    pub pressure: ArcPressureConfig<T>,
}

/// Configuration of a [`SyncPair`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SyncPairConfig<T: Real> {
    /// Cylinder 1's controllers.
    pub cylinder1: CylinderControlConfig<T>,
    /// Cylinder 2's controllers.
    pub cylinder2: CylinderControlConfig<T>,
    /// Synchronisation PID (zero gains switch it off).
    pub sync: SyncConfig<T>,
    /// Pass each motion controller's C_q estimate to its pressure controller.
    pub share_flow_coefficient: bool,
}

impl<T: Real> SyncPairConfig<T> {
    /// Seed 000's presets on both cylinders, with a synchronisation PID of
    /// kp = 100 V/m, ki = 1000 V/(m s), kd = 0, limited to +-1 V.
    pub fn seed000() -> Self {
        let cylinder = CylinderControlConfig {
            motion: ArcMotionConfig::seed000(),
            pressure: ArcPressureConfig::seed000(),
        };
        Self {
            cylinder1: cylinder,
            cylinder2: cylinder,
            sync: SyncConfig {
                pid: crate::control::pid::PidConfig {
                    kp: T::of(100.0),
                    ki: T::of(1000.0),
                    kd: T::zero(),
                    derivative_cutoff_hz: T::of(50.0),
                    out_min: T::of(-1.0),
                    out_max: T::of(1.0),
                },
            },
            share_flow_coefficient: true,
        }
    }

    /// Checks every part; errors are named `cylinder1.motion.gains.k2`, ...
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.cylinder1
            .motion
            .validate()
            .in_section("motion")
            .in_section("cylinder1")?;
        self.cylinder1
            .pressure
            .validate()
            .in_section("pressure")
            .in_section("cylinder1")?;
        self.cylinder2
            .motion
            .validate()
            .in_section("motion")
            .in_section("cylinder2")?;
        self.cylinder2
            .pressure
            .validate()
            .in_section("pressure")
            .in_section("cylinder2")?;
        self.sync.validate().in_section("sync")
    }
}

/// Reference shared by both cylinders.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SyncPairReference<T> {
    /// x_d and its derivatives [m, m/s, m/s^2, m/s^3].
    pub motion: RefSample<T>,
    /// Counter-pressure trajectory p_bd [Pa abs], p_bd' [Pa/s].
    pub counter: PressureReference<T>,
}

/// Output of one [`SyncPair`] tick (about 1.1 kB in f64: every term of the
/// four controllers; [`SyncPair::update_into`] fills one in place instead
/// of returning it).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SyncPairOutput<T> {
    /// Valve commands \[V\]: `commands[i] = [chamber A, chamber B]` of
    /// cylinder `i + 1`; finite and inside each valve's limits.
    pub commands: [[T; 2]; 2],
    /// The motion controllers' outputs (commands include the correction).
    pub motion: [ArcMotionOutput<T>; 2],
    /// The pressure controllers' outputs.
    pub pressure: [ArcPressureOutput<T>; 2],
    /// The synchronisation term.
    pub sync: SyncOutput<T>,
    /// True if the synchronisation integral was held this tick.
    pub sync_held: bool,
    /// Union of the four controllers' flags.
    pub flags: FaultFlags,
}

/// Two cylinders under ARC with synchronisation (module docs).
#[derive(Debug, Clone, Copy)]
pub struct SyncPair<T: Real> {
    config: SyncPairConfig<T>,
    motion: [ArcMotion<T>; 2],
    pressure: [ArcPressure<T>; 2],
    sync: SyncPid<T>,
}

impl<T: Real> SyncPair<T> {
    /// Builds the four controllers and the synchronisation PID.
    pub fn new(config: SyncPairConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        let c1 = &config.cylinder1;
        let c2 = &config.cylinder2;
        Ok(Self {
            config,
            motion: [
                ArcMotion::new(c1.motion)
                    .in_section("motion")
                    .in_section("cylinder1")?,
                ArcMotion::new(c2.motion)
                    .in_section("motion")
                    .in_section("cylinder2")?,
            ],
            pressure: [
                ArcPressure::new(c1.pressure)
                    .in_section("pressure")
                    .in_section("cylinder1")?,
                ArcPressure::new(c2.pressure)
                    .in_section("pressure")
                    .in_section("cylinder2")?,
            ],
            sync: SyncPid::new(config.sync).in_section("sync")?,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &SyncPairConfig<T> {
        &self.config
    }

    /// Retunes every part, keeping all states (bumpless). Validates first, so
    /// an invalid config changes nothing.
    pub fn set_config(&mut self, config: SyncPairConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        let mut next = *self;
        next.motion[0]
            .set_config(config.cylinder1.motion)
            .in_section("motion")
            .in_section("cylinder1")?;
        next.pressure[0]
            .set_config(config.cylinder1.pressure)
            .in_section("pressure")
            .in_section("cylinder1")?;
        next.motion[1]
            .set_config(config.cylinder2.motion)
            .in_section("motion")
            .in_section("cylinder2")?;
        next.pressure[1]
            .set_config(config.cylinder2.pressure)
            .in_section("pressure")
            .in_section("cylinder2")?;
        next.sync.set_config(config.sync).in_section("sync")?;
        next.config = config;
        *self = next;
        Ok(())
    }

    /// Back to the initial state.
    pub fn reset(&mut self) {
        for m in &mut self.motion {
            m.reset();
        }
        for p in &mut self.pressure {
            p.reset();
        }
        self.sync.reset();
    }

    /// The motion controllers (for their estimates).
    pub fn motion(&self) -> &[ArcMotion<T>; 2] {
        &self.motion
    }

    /// The pressure controllers.
    pub fn pressure(&self) -> &[ArcPressure<T>; 2] {
        &self.pressure
    }

    /// One tick of period `dt` \[s\] with both cylinders' measurements.
    ///
    /// Returns the whole output by value; a loop that keeps one output
    /// around can call [`update_into`](Self::update_into) instead, which
    /// writes the same values in place without copying the four
    /// controllers' diagnostics (about 1.1 kB in f64) through the stack.
    pub fn update(
        &mut self,
        meas: &[CylinderMeasurement<T>; 2],
        reference: &SyncPairReference<T>,
        dt: T,
    ) -> SyncPairOutput<T> {
        let mut out = SyncPairOutput::default();
        self.update_into(meas, reference, dt, &mut out);
        out
    }

    /// [`update`](Self::update) writing its output into `out` (every field
    /// is overwritten; the previous contents do not matter).
    pub fn update_into(
        &mut self,
        meas: &[CylinderMeasurement<T>; 2],
        reference: &SyncPairReference<T>,
        dt: T,
        out: &mut SyncPairOutput<T>,
    ) {
        let x_d = reference.motion.pos;
        let integral_before = self.sync.integral();
        out.sync = self.sync.update(meas[0].x - x_d, meas[1].x - x_d, dt);
        let sync = &out.sync;
        // A correction that is not finite (bad position) is not applied.
        let u_s = if sync.correction.is_finite() {
            sync.correction
        } else {
            T::zero()
        };
        let sync_updated = sync.updated;
        let r = ArcMotionReference {
            motion: reference.motion,
            counter: reference.counter,
        };
        let [motion1, motion2] = &mut self.motion;
        let [m1, m2] = &mut out.motion;
        motion1.update_with_correction_into(&meas[0], &r, dt, -u_s, m1);
        motion2.update_with_correction_into(&meas[1], &r, dt, u_s, m2);
        let [pressure1, pressure2] = &mut self.pressure;
        if self.config.share_flow_coefficient {
            pressure1.set_flow_coefficient(motion1.flow_coefficient());
            pressure2.set_flow_coefficient(motion2.flow_coefficient());
        }
        let [p1, p2] = &mut out.pressure;
        pressure1.update_with_correction_into(&meas[0], &reference.counter, dt, T::zero(), p1);
        pressure2.update_with_correction_into(&meas[1], &reference.counter, dt, T::zero(), p2);

        let rejected = m1.diag.flags.contains(FaultFlags::BAD_INPUT)
            || m2.diag.flags.contains(FaultFlags::BAD_INPUT)
            || !sync_updated;
        // Cylinder 1 gets -u_s: it is stuck if u_s > 0 at the low limit or
        // u_s < 0 at the high limit; cylinder 2 (+u_s) the other way round.
        let pos = u_s > T::zero();
        let neg = u_s < T::zero();
        let stuck = (pos && m1.saturation == Saturation::Low)
            || (neg && m1.saturation == Saturation::High)
            || (pos && m2.saturation == Saturation::High)
            || (neg && m2.saturation == Saturation::Low);
        let sync_held = rejected || stuck;
        if sync_held {
            self.sync.set_integral(integral_before);
        }
        out.commands = [[m1.command, p1.command], [m2.command, p2.command]];
        out.flags = m1.diag.flags | m2.diag.flags | p1.diag.flags | p2.diag.flags;
        out.sync_held = sync_held;
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::consts::P_ATM;
    use crate::control::arc_motion::test_plant::{Plant, PlantConfig};
    use crate::error::ErrorKind;
    use crate::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};

    fn counter() -> PressureReference<f64> {
        PressureReference::constant_gauge(2.0e5, P_ATM)
    }

    /// Two cylinders with clearly different friction and mass run seed 000's
    /// step; returns (max |e_x1|, max |e_x2|, max |e_s|) after checking the
    /// command limits at every tick. The plants are f64 (the physics); the
    /// controllers run in `T`, seeing the measurements rounded to `T` (for
    /// `T = f64` the conversions are the identity).
    fn run<T: Real>(config: SyncPairConfig<T>, duration: f64) -> (f64, f64, f64) {
        let mut pair = SyncPair::new(config).unwrap();
        let traj = SmoothStep::new(SmoothStepConfig::seed000()).unwrap();
        let pb = counter();
        let mut c1 = PlantConfig::seed000();
        let mut c2 = PlantConfig::seed000();
        // Cylinder 2: 60 % more Coulomb and static friction, 30 % more mass,
        // 15 % weaker valves (the paper saw clearly different friction).
        c2.friction.f_d *= 1.6;
        c2.friction.f_s *= 1.6;
        c2.mass *= 1.3;
        c2 = c2.scale_conductance(0.85);
        c1.friction.f_v *= 0.8;
        let mut plants = [
            Plant::new(c1, [0.0, 0.0, pb.p, pb.p]),
            Plant::new(c2, [0.0, 0.0, pb.p, pb.p]),
        ];
        let to_t = |m: CylinderMeasurement<f64>| CylinderMeasurement {
            x: T::of(m.x),
            v: T::of(m.v),
            p_a: T::of(m.p_a),
            p_b: T::of(m.p_b),
            p_s: T::of(m.p_s),
        };
        let reference_at = |t: f64| {
            let r = traj.sample(t);
            SyncPairReference {
                motion: RefSample {
                    pos: T::of(r.pos),
                    vel: T::of(r.vel),
                    acc: T::of(r.acc),
                    jerk: T::of(r.jerk),
                },
                counter: PressureReference {
                    p: T::of(pb.p),
                    rate: T::of(pb.rate),
                },
            }
        };
        let measure =
            |plants: &[Plant<f64>; 2]| [to_t(plants[0].measure()), to_t(plants[1].measure())];
        // Start chamber A at the virtual pressure of the first tick.
        let probe = { pair }.update(&measure(&plants), &reference_at(0.0), T::of(1e-3));
        plants[0].state[2] = probe.motion[0].diag.p_ad.to_f64();
        plants[1].state[2] = probe.motion[1].diag.p_ad.to_f64();
        let n = (duration / 1e-3) as usize;
        let (mut e1, mut e2, mut es) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..n {
            let t = i as f64 * 1e-3;
            let r = reference_at(t);
            let out = pair.update(&measure(&plants), &r, T::of(1e-3));
            let u = out.commands.map(|c| c.map(|u| u.to_f64()));
            for cmd in u.iter().flatten() {
                assert!(
                    cmd.is_finite() && (0.0..=10.0).contains(cmd),
                    "t {t}: {cmd}"
                );
            }
            let x_d = traj.sample(t).pos;
            let (x1, x2) = (plants[0].state[0], plants[1].state[0]);
            e1 = e1.max((x1 - x_d).abs());
            e2 = e2.max((x2 - x_d).abs());
            es = es.max((x1 - x2).abs());
            plants[0].advance(u[0][0], u[0][1], 1e-3, 10);
            plants[1].advance(u[1][0], u[1][1], 1e-3, 10);
        }
        (e1, e2, es)
    }

    #[test]
    fn synchronisation_reduces_the_synchronisation_error() {
        let with = SyncPairConfig::seed000();
        let mut without = with;
        without.sync.pid.kp = 0.0;
        without.sync.pid.ki = 0.0;
        let (a1, a2, a_s) = run(with, 3.0);
        let (b1, b2, b_s) = run(without, 3.0);
        std::println!("with sync: e1 {a1:.3e} e2 {a2:.3e} es {a_s:.3e}; without: e1 {b1:.3e} e2 {b2:.3e} es {b_s:.3e}");
        // Measured: 0.71 mm with, 1.47 mm without.
        assert!(a_s < 0.7 * b_s, "sync error with {a_s}, without {b_s}");
        // The paper's experimental figures: 3.2 mm tracking, 3.3 mm sync.
        assert!(a1 < 3.2e-3 && a2 < 3.2e-3 && a_s < 3.3e-3);
    }

    /// The f32 build of the pair on the same plants for the same 3 s: the
    /// f64 test's bounds hold (the only tolerance is that f32 rounding of
    /// the measurements, about 1e-7 relative, may move the maxima; the
    /// bounds are far from them, see the measured values below).
    #[test]
    fn f32_synchronisation_reduces_the_synchronisation_error() {
        let with = SyncPairConfig::<f32>::seed000();
        let mut without = with;
        without.sync.pid.kp = 0.0;
        without.sync.pid.ki = 0.0;
        let (a1, a2, a_s) = run(with, 3.0);
        let (b1, b2, b_s) = run(without, 3.0);
        std::println!("f32 with sync: e1 {a1:.3e} e2 {a2:.3e} es {a_s:.3e}; without: e1 {b1:.3e} e2 {b2:.3e} es {b_s:.3e}");
        assert!(a_s < 0.7 * b_s, "sync error with {a_s}, without {b_s}");
        assert!(a1 < 3.2e-3 && a2 < 3.2e-3 && a_s < 3.3e-3);
        // And the f32 pair tracks like the f64 one: the maxima agree within
        // 1 % of the f64 values (plus 1 um for the rounding of x in f32).
        let (c1, c2, c_s) = run(SyncPairConfig::<f64>::seed000(), 3.0);
        for (f32_max, f64_max) in [(a1, c1), (a2, c2), (a_s, c_s)] {
            assert!(
                (f32_max - f64_max).abs() <= 0.01 * f64_max + 1e-6,
                "f32 {f32_max} vs f64 {f64_max}"
            );
        }
    }

    /// The in-place entry points give exactly what the by-value ones give,
    /// whatever the output held before (every field is overwritten), on
    /// good ticks, a bad sample and a bad period.
    #[test]
    fn update_into_equals_update() {
        let pb = counter();
        let garbage = {
            let mut o = SyncPair::new(SyncPairConfig::<f64>::seed000())
                .unwrap()
                .update(
                    &[CylinderMeasurement::default(); 2],
                    &SyncPairReference::default(),
                    0.0,
                );
            o.commands = [[f64::NAN; 2]; 2];
            o.motion[0].diag.q_md = 1e30;
            o.pressure[1].diag.z = -7.0;
            o.sync_held = true;
            o
        };
        let mut by_value = SyncPair::new(SyncPairConfig::<f64>::seed000()).unwrap();
        let mut in_place = by_value;
        let mut motion = by_value.motion;
        let mut motion_in_place = motion;
        let mut pressure = by_value.pressure;
        let mut pressure_in_place = pressure;
        for k in 0..400u32 {
            let t = f64::from(k) * 1e-3;
            let r = SyncPairReference {
                motion: RefSample {
                    pos: 0.1 + 0.02 * (6.0 * t).sin(),
                    vel: 0.12 * (6.0 * t).cos(),
                    acc: -0.72 * (6.0 * t).sin(),
                    jerk: -4.32 * (6.0 * t).cos(),
                },
                counter: pb,
            };
            let m = |dx: f64, dp: f64| CylinderMeasurement {
                x: r.motion.pos + dx,
                v: r.motion.vel,
                p_a: 3.0e5 + dp,
                p_b: pb.p - dp,
                p_s: 6.0e5 + P_ATM,
            };
            let mut meas = [
                m(1e-4 * (37.0 * t).sin(), 2e4 * (11.0 * t).sin()),
                m(-2e-4, 1e4 * (5.0 * t).cos()),
            ];
            if k == 150 {
                meas[1].p_a = f64::NAN;
            }
            let dt = if k == 250 { 0.0 } else { 1e-3 };
            let expected = by_value.update(&meas, &r, dt);
            let mut out = garbage;
            in_place.update_into(&meas, &r, dt, &mut out);
            assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");

            let rm = ArcMotionReference {
                motion: r.motion,
                counter: r.counter,
            };
            let u = 0.3 * (9.0 * t).sin();
            let expected = motion[0].update_with_correction(&meas[0], &rm, dt, u);
            let mut out = garbage.motion[0];
            motion_in_place[0].update_with_correction_into(&meas[0], &rm, dt, u, &mut out);
            assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");
            let expected = pressure[1].update_with_correction(&meas[1], &pb, dt, u);
            let mut out = garbage.pressure[1];
            pressure_in_place[1].update_with_correction_into(&meas[1], &pb, dt, u, &mut out);
            assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");
        }
    }

    #[test]
    fn validation_names_the_full_path() {
        let mut c = SyncPairConfig::<f64>::seed000();
        c.cylinder2.motion.gains.k2 = -1.0;
        let e = SyncPair::new(c).unwrap_err();
        assert!(e.is_at("cylinder2.motion.gains.k2"), "{e}");
        let mut c = SyncPairConfig::<f64>::seed000();
        c.sync.pid.out_min = 2.0;
        let e = SyncPair::new(c).unwrap_err();
        assert!(e.is_at("sync.pid.out_min"), "{e}");
        assert_eq!(e.kind, ErrorKind::BoundsReversed);
        // A rejected retune changes nothing.
        let mut pair = SyncPair::new(SyncPairConfig::<f64>::seed000()).unwrap();
        assert!(pair.set_config(c).is_err());
        assert_eq!(pair.config().sync.pid.out_min, -1.0);
    }

    #[test]
    fn a_bad_sample_holds_the_synchronisation_integral() {
        let mut pair = SyncPair::new(SyncPairConfig::<f64>::seed000()).unwrap();
        let pb = counter();
        let m = CylinderMeasurement {
            x: 0.1,
            v: 0.0,
            p_a: 3.0e5,
            p_b: pb.p,
            p_s: 6.0e5 + P_ATM,
        };
        let r = SyncPairReference {
            motion: RefSample {
                pos: 0.1,
                vel: 0.0,
                acc: 0.0,
                jerk: 0.0,
            },
            counter: pb,
        };
        let mut ahead = m;
        ahead.x = 0.102;
        pair.update(&[ahead, m], &r, 1e-3);
        let i = pair.sync.integral();
        assert!(i > 0.0);
        let mut bad = m;
        bad.x = f64::NAN;
        let out = pair.update(&[ahead, bad], &r, 1e-3);
        assert!(out.sync_held);
        assert!(out.flags.contains(FaultFlags::BAD_MEASUREMENT));
        assert_eq!(pair.sync.integral(), i);
        for cmd in out.commands.iter().flatten() {
            assert!(cmd.is_finite());
        }
        let out = pair.update(&[ahead, m], &r, 0.0);
        assert!(out.sync_held);
        assert_eq!(pair.sync.integral(), i);
    }

    #[test]
    fn f32_instantiates_and_runs() {
        let mut pair = SyncPair::new(SyncPairConfig::<f32>::seed000()).unwrap();
        let pb = PressureReference::constant_gauge(2.0e5f32, P_ATM as f32);
        let m = CylinderMeasurement {
            x: 0.1f32,
            v: 0.0,
            p_a: 3.0e5,
            p_b: pb.p,
            p_s: 6.0e5 + P_ATM as f32,
        };
        let r = SyncPairReference {
            motion: RefSample {
                pos: 0.1f32,
                vel: 0.0,
                acc: 0.0,
                jerk: 0.0,
            },
            counter: pb,
        };
        let out = pair.update(&[m, m], &r, 1e-3);
        for cmd in out.commands.iter().flatten() {
            assert!(cmd.is_finite() && (0.0..=10.0).contains(cmd));
        }
    }
}
