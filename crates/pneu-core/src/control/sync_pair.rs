//! Two synchronised rodless cylinders (SYNC Fig. 2): per cylinder an ARC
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
    ArcCommand, ArcPressure, ArcPressureConfig, ArcPressureOutput, CylinderMeasurement,
    PressureReference, Saturation,
};
use crate::control::fault::{FaultFlags, Guarded};
use crate::control::sync::{SyncConfig, SyncOutput, SyncPid};
use crate::error::{check_fields, ConfigError, InSection};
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

impl<T: Real> CylinderControlConfig<T> {
    /// Checks both controllers' configs (errors in sections `motion` and
    /// `pressure`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; sections: motion, pressure);
        Ok(())
    }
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
    /// SYNC's presets on both cylinders, with a synchronisation PID of
    /// kp = 100 V/m, ki = 1000 V/(m s), kd = 0, limited to +-1 V.
    pub fn sync_paper() -> Self {
        let cylinder = CylinderControlConfig {
            motion: ArcMotionConfig::sync_paper(),
            pressure: ArcPressureConfig::sync_paper(),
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
        check_fields!(self; sections: cylinder1, cylinder2, sync);
        Ok(())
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
                in_part(ArcMotion::new(c1.motion), "cylinder1", "motion")?,
                in_part(ArcMotion::new(c2.motion), "cylinder2", "motion")?,
            ],
            pressure: [
                in_part(ArcPressure::new(c1.pressure), "cylinder1", "pressure")?,
                in_part(ArcPressure::new(c2.pressure), "cylinder2", "pressure")?,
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
        let (c1, c2) = (&config.cylinder1, &config.cylinder2);
        let [motion1, motion2] = &mut next.motion;
        let [pressure1, pressure2] = &mut next.pressure;
        in_part(motion1.set_config(c1.motion), "cylinder1", "motion")?;
        in_part(pressure1.set_config(c1.pressure), "cylinder1", "pressure")?;
        in_part(motion2.set_config(c2.motion), "cylinder2", "motion")?;
        in_part(pressure2.set_config(c2.pressure), "cylinder2", "pressure")?;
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
        let [m1, m2] = &mut out.motion;
        let [p1, p2] = &mut out.pressure;
        let (g, sync, sync_held) = self.tick(
            meas,
            reference,
            dt,
            [m1, m2],
            [p1, p2],
            |c, o, m, r, dt, correction| {
                c.update_with_correction_into(m, r, dt, correction, o);
                ArcCommand {
                    guarded: Guarded {
                        command: [o.command],
                        flags: o.diag.flags,
                    },
                    saturation: o.saturation,
                }
            },
            |c, o, m, r, dt| {
                c.update_with_correction_into(m, r, dt, T::zero(), o);
                Guarded {
                    command: [o.command],
                    flags: o.diag.flags,
                }
            },
        );
        let u = g.command;
        out.commands = [[u[0], u[1]], [u[2], u[3]]];
        out.sync = sync;
        out.sync_held = sync_held;
        out.flags = g.flags;
    }

    /// [`update`](Self::update) returning only the four valve commands
    /// `[cylinder 1 A, cylinder 1 B, cylinder 2 A, cylinder 2 B]` \[V\]
    /// and the union of the flags: the same law, state updates and fault
    /// handling (the same bits), with the diagnostics not computed (the
    /// controllers' `update_commands_with_correction`).
    pub fn update_commands(
        &mut self,
        meas: &[CylinderMeasurement<T>; 2],
        reference: &SyncPairReference<T>,
        dt: T,
    ) -> Guarded<T, 4> {
        self.tick(
            meas,
            reference,
            dt,
            [(), ()],
            [(), ()],
            |c, (), m, r, dt, correction| c.update_commands_with_correction(m, r, dt, correction),
            |c, (), m, r, dt| c.update_commands(m, r, dt),
        )
        .0
    }

    /// One tick (module docs), with `motion(controller, slot, ..)` and
    /// `pressure(controller, slot, ..)` running cylinder `i`'s controllers
    /// with `motion_slots[i]` and `pressure_slots[i]` (where the full tick
    /// writes their outputs): returns the commands in the
    /// order of [`update_commands`](Self::update_commands) with the union
    /// of the flags, the synchronisation term and whether its integral was
    /// held. Inlined into both entry points.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn tick<M, P>(
        &mut self,
        meas: &[CylinderMeasurement<T>; 2],
        reference: &SyncPairReference<T>,
        dt: T,
        motion_slots: [M; 2],
        pressure_slots: [P; 2],
        mut motion: impl FnMut(
            &mut ArcMotion<T>,
            M,
            &CylinderMeasurement<T>,
            &ArcMotionReference<T>,
            T,
            T,
        ) -> ArcCommand<T>,
        mut pressure: impl FnMut(
            &mut ArcPressure<T>,
            P,
            &CylinderMeasurement<T>,
            &PressureReference<T>,
            T,
        ) -> Guarded<T, 1>,
    ) -> (Guarded<T, 4>, SyncOutput<T>, bool) {
        let x_d = reference.motion.pos;
        let integral_before = self.sync.integral();
        let sync = self.sync.update(meas[0].x - x_d, meas[1].x - x_d, dt);
        // A correction that is not finite (bad position) is not applied.
        let u_s = if sync.correction.is_finite() {
            sync.correction
        } else {
            T::zero()
        };
        let r = ArcMotionReference {
            motion: reference.motion,
            counter: reference.counter,
        };
        let [motion1, motion2] = &mut self.motion;
        let [ms1, ms2] = motion_slots;
        let m1 = motion(motion1, ms1, &meas[0], &r, dt, -u_s);
        let m2 = motion(motion2, ms2, &meas[1], &r, dt, u_s);
        let [pressure1, pressure2] = &mut self.pressure;
        if self.config.share_flow_coefficient {
            pressure1.set_flow_coefficient(motion1.flow_coefficient());
            pressure2.set_flow_coefficient(motion2.flow_coefficient());
        }
        let [ps1, ps2] = pressure_slots;
        let p1 = pressure(pressure1, ps1, &meas[0], &reference.counter, dt);
        let p2 = pressure(pressure2, ps2, &meas[1], &reference.counter, dt);

        let rejected = m1.guarded.flags.contains(FaultFlags::BAD_INPUT)
            || m2.guarded.flags.contains(FaultFlags::BAD_INPUT)
            || !sync.updated;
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
        let commands = Guarded {
            command: [
                m1.guarded.command[0],
                p1.command[0],
                m2.guarded.command[0],
                p2.command[0],
            ],
            flags: m1.guarded.flags | p1.flags | m2.guarded.flags | p2.flags,
        };
        (commands, sync, sync_held)
    }
}

/// `result` with its error put in section `part` of section `cylinder`.
fn in_part<R>(
    result: Result<R, ConfigError>,
    cylinder: &'static str,
    part: &'static str,
) -> Result<R, ConfigError> {
    result.in_section(part).in_section(cylinder)
}

#[cfg(test)]
mod tests;
