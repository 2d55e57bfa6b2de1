//! Identification of model parameters from a user's own measurements.
//!
//! Offline fits over slices, without allocation (the data are read in place,
//! several passes where needed). Each fit returns the parameters in the units
//! of the corresponding config struct (SI, so the config can be built or a
//! scenario TOML written from them) together with the fit's root-mean-square
//! error, and rejects bad data with an [`IdentifyError`] that names the
//! offending argument.
//!
//! - [`pwm_valve`]: the conductance line `C(u) = K_c1 u - K_c0` of the
//!   on/off valve (SOFT eq. 2, Fig. 4) from flow-versus-PWM data at
//!   several supply pressures, with the bounds `gamma_min`, `gamma_max` of
//!   `gamma = [K_c1, K_c0]` over the pressure sets (SOFT eq. 12).
//! - [`stribeck`]: the Stribeck friction of SYNC eq. 2 (even exponent,
//!   correction C2) from constant-velocity force data.
//! - MPI hysteresis weights: [`crate::hysteresis`] has the fits
//!   ([`crate::hysteresis::PlayWeightFit`],
//!   [`crate::hysteresis::DeadzoneWeightFit`],
//!   [`crate::hysteresis::fit_mpi_alternating`]).

pub mod pwm_valve;
pub mod stribeck;

pub use pwm_valve::{fit_pwm_conductance, fit_pwm_conductance_set, PwmFlowData, PwmValveFit};
pub use stribeck::{fit_stribeck, StribeckFit, StribeckFitOptions};

use crate::error::ConfigError;
use crate::num::Real;
use core::fmt;

/// Why an identification failed. Every variant names the argument (or the
/// config field) at fault; [`IdentifyError::arg`] returns it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IdentifyError {
    /// `arg` has `len` entries where `expected` were required (the length of
    /// the first data slice, or the sum of the set lengths).
    LengthMismatch {
        /// The argument.
        arg: &'static str,
        /// Its length.
        len: usize,
        /// The required length.
        expected: usize,
    },
    /// `arg` has `found` usable points where at least `needed` are required.
    TooFewPoints {
        /// The argument.
        arg: &'static str,
        /// Points found.
        found: usize,
        /// Points needed.
        needed: usize,
    },
    /// `arg[index]` is NaN or infinite.
    NotFinite {
        /// The argument.
        arg: &'static str,
        /// The first offending index.
        index: usize,
    },
    /// `arg[index]` is outside its documented range.
    OutOfRange {
        /// The argument.
        arg: &'static str,
        /// The first offending index.
        index: usize,
    },
    /// The data in `arg` cannot determine the parameters (for example every
    /// velocity the same, every flow zero).
    Degenerate {
        /// The argument.
        arg: &'static str,
    },
    /// A configuration or option passed to the fit is invalid.
    Config(ConfigError),
}

impl IdentifyError {
    /// The argument at fault (for [`IdentifyError::Config`], the field).
    pub fn arg(&self) -> &'static str {
        match *self {
            IdentifyError::LengthMismatch { arg, .. }
            | IdentifyError::TooFewPoints { arg, .. }
            | IdentifyError::NotFinite { arg, .. }
            | IdentifyError::OutOfRange { arg, .. }
            | IdentifyError::Degenerate { arg } => arg,
            IdentifyError::Config(e) => e.field,
        }
    }
}

impl fmt::Display for IdentifyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            IdentifyError::LengthMismatch { arg, len, expected } => {
                write!(f, "`{arg}` has length {len}, expected {expected}")
            }
            IdentifyError::TooFewPoints { arg, found, needed } => {
                write!(
                    f,
                    "`{arg}` has {found} usable points, at least {needed} needed"
                )
            }
            IdentifyError::NotFinite { arg, index } => {
                write!(f, "`{arg}[{index}]` must be finite (not NaN or infinite)")
            }
            IdentifyError::OutOfRange { arg, index } => {
                write!(f, "`{arg}[{index}]` is outside its allowed range")
            }
            IdentifyError::Degenerate { arg } => {
                write!(
                    f,
                    "`{arg}` does not determine the parameters (degenerate data)"
                )
            }
            IdentifyError::Config(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for IdentifyError {}

impl From<ConfigError> for IdentifyError {
    fn from(e: ConfigError) -> Self {
        IdentifyError::Config(e)
    }
}

/// Checks `xs.len() == expected`.
pub(crate) fn check_len<T>(
    arg: &'static str,
    xs: &[T],
    expected: usize,
) -> Result<(), IdentifyError> {
    if xs.len() == expected {
        Ok(())
    } else {
        Err(IdentifyError::LengthMismatch {
            arg,
            len: xs.len(),
            expected,
        })
    }
}

/// Checks that every entry of `xs` is finite.
pub(crate) fn check_finite<T: Real>(arg: &'static str, xs: &[T]) -> Result<(), IdentifyError> {
    match xs.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(IdentifyError::NotFinite { arg, index }),
    }
}
