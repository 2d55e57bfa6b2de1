//! The entry points of the controllers. [`entry_points!`] writes the
//! public `update` and the commands-only `update_commands` of a controller
//! around its inlined private `tick`: the same tick, with only the commands
//! and the flags read in `update_commands`, so that the diagnostics are not
//! computed.
//!
//! The ARC controllers share their tick too: it checks the inputs, answers
//! a bad tick from the fault guard, clamps the command correction to
//! `+-(u_max - u_min)` and runs the law. [`CorrectedLaw`] is what such a
//! controller supplies; [`corrected_entry_points!`] writes its public
//! `update`, `update_with_correction` and `update_with_correction_into`
//! around [`tick`], and the commands-only `update_commands` and
//! `update_commands_with_correction`, which read only the command, the
//! flags and the saturation.

use crate::control::fault::FaultFlags;
use crate::num::{clamp_or, Real};

/// A control law with an additive valve-command correction \[V\].
pub(crate) trait CorrectedLaw<T: Real> {
    /// The measurements of one tick.
    type Measurement;
    /// The reference of one tick.
    type Reference;
    /// The output of one tick.
    type Output;

    /// The fault cause of the inputs (period, measurements, reference,
    /// correction), empty when they are good.
    fn check(
        &self,
        meas: &Self::Measurement,
        reference: &Self::Reference,
        dt: T,
        correction: T,
    ) -> FaultFlags;

    /// `u_max - u_min` of the valve \[V\]: the bound of the correction.
    fn command_span(&self) -> T;

    /// The law on good inputs, with the correction already clamped.
    fn law(
        &mut self,
        meas: &Self::Measurement,
        reference: &Self::Reference,
        dt: T,
        correction: T,
    ) -> Self::Output;

    /// The output of a bad tick with fault `cause`. Implementations are
    /// `#[inline(always)]`, like `law`: every path of [`tick`] then builds
    /// the output where the caller receives it (an out-of-line `bad`
    /// returns it through a stack temporary, which
    /// `update_with_correction_into` then copies whole).
    fn bad(&mut self, cause: FaultFlags, dt: T) -> Self::Output;
}

/// The public `update` and `update_commands` of a controller, written into
/// its `impl<T: Real>` block around its `#[inline(always)] fn tick(&mut
/// self, meas, reference, dt) -> output`; `update_commands` picks the
/// commands and the flags from the output with the expression given. Each
/// takes the doc comments written above it.
macro_rules! entry_points {
    (
        $(#[$doc:meta])*
        fn update($meas:ty, $reference:ty) -> $out:ty;
        $(#[$commands_doc:meta])*
        fn update_commands(|$o:ident| $pick:expr) -> $commands:ty;
    ) => {
        $(#[$doc])*
        pub fn update(&mut self, meas: &$meas, reference: &$reference, dt: T) -> $out {
            self.tick(meas, reference, dt)
        }

        $(#[$commands_doc])*
        pub fn update_commands(
            &mut self,
            meas: &$meas,
            reference: &$reference,
            dt: T,
        ) -> $commands {
            let $o = self.tick(meas, reference, dt);
            $pick
        }
    };
}
pub(crate) use entry_points;

/// One tick of `law`: inlined into each entry point so that each builds
/// its output in place.
#[inline(always)]
pub(crate) fn tick<T: Real, L: CorrectedLaw<T>>(
    law: &mut L,
    meas: &L::Measurement,
    reference: &L::Reference,
    dt: T,
    correction: T,
) -> L::Output {
    let cause = law.check(meas, reference, dt, correction);
    if !cause.is_empty() {
        return law.bad(cause, dt);
    }
    let span = law.command_span();
    let correction = clamp_or(correction, -span, span, T::zero());
    law.law(meas, reference, dt, correction)
}

/// The public entry points of a [`CorrectedLaw`] controller, written into
/// its `impl<T: Real>` block; the doc comments given document
/// `update_with_correction`.
macro_rules! corrected_entry_points {
    (
        measurement: $meas:ty,
        reference: $reference:ty,
        output: $out:ty,
        $(#[$doc:meta])*
    ) => {
        /// One tick: [`update_with_correction`](Self::update_with_correction)
        /// with no correction.
        pub fn update(&mut self, meas: &$meas, reference: &$reference, dt: T) -> $out {
            self.update_with_correction(meas, reference, dt, T::zero())
        }

        $(#[$doc])*
        pub fn update_with_correction(
            &mut self,
            meas: &$meas,
            reference: &$reference,
            dt: T,
            correction: T,
        ) -> $out {
            $crate::control::entry::tick(self, meas, reference, dt, correction)
        }

        /// [`update_with_correction`](Self::update_with_correction) writing the
        /// output into `out` (every field overwritten) instead of returning it:
        /// the same values, without a copy of the diagnostics through the stack
        /// (used by [`crate::control::sync_pair::SyncPair::update_into`]).
        pub fn update_with_correction_into(
            &mut self,
            meas: &$meas,
            reference: &$reference,
            dt: T,
            correction: T,
            out: &mut $out,
        ) {
            *out = $crate::control::entry::tick(self, meas, reference, dt, correction);
        }

        /// [`update`](Self::update) returning only the valve command and the
        /// fault flags: the same law, state updates and fault handling (the
        /// same bits), with the diagnostics not computed (for firmware loops).
        pub fn update_commands(
            &mut self,
            meas: &$meas,
            reference: &$reference,
            dt: T,
        ) -> $crate::control::fault::Guarded<T, 1> {
            self.update_commands_with_correction(meas, reference, dt, T::zero())
                .guarded
        }

        /// [`update_with_correction`](Self::update_with_correction) returning
        /// only the valve command, the fault flags and the limit the command
        /// sits on (the same bits), with the diagnostics not computed.
        pub fn update_commands_with_correction(
            &mut self,
            meas: &$meas,
            reference: &$reference,
            dt: T,
            correction: T,
        ) -> $crate::control::arc_pressure::ArcCommand<T> {
            let out = $crate::control::entry::tick(self, meas, reference, dt, correction);
            $crate::control::arc_pressure::ArcCommand {
                guarded: $crate::control::fault::Guarded {
                    command: [out.command],
                    flags: out.diag.flags,
                },
                saturation: out.saturation,
            }
        }
    };
}
pub(crate) use corrected_entry_points;
