//! Stribeck friction parameters from constant-velocity force data (SYNC
//! eq. 2 with the even exponent of correction C2).
//!
//! # Model and method
//!
//! At constant velocity the measured driving force equals the friction
//!
//! `F(v) = [F_d + (F_s - F_d) exp(-(v/v_s)^2)] tanh(v/eta) + f_v v`
//!
//! ([`crate::friction::Stribeck::force`]). For a fixed Stribeck velocity
//! `v_s` and smoothing velocity `eta` this is linear in
//! `(F_d, F_s - F_d, f_v)` with the regressors `tanh(v/eta)`,
//! `exp(-(v/v_s)^2) tanh(v/eta)` and `v`; the three are fitted by
//! non-negative least squares ([`crate::hysteresis::LsqAccumulator`], Givens
//! QR + Lawson-Hanson), which keeps `F_d >= 0`, `F_s >= F_d`, `f_v >= 0`
//! (the rules of [`StribeckConfig::validate`]). `v_s` is found by a 1-D
//! search of the residual sum of squares: a log-spaced grid over
//! `[v_s_min, v_s_max]`, then golden-section refinement between the grid
//! neighbours of the best point. The model has no free exponent (it is 2).
//!
//! `eta` is not identified: constant-velocity data with `|v| >> eta` hardly
//! depend on it, and it is a smoothing choice of the model (the stick zone
//! of a real guide is not a tanh). It is taken from the options.
//!
//! Data: velocities of both signs may be mixed (the model is odd); samples
//! at `v = 0` carry no information (the model is 0 there) and are only
//! counted in the RMSE. The Stribeck velocity is identifiable only if some
//! velocities lie around it (a few times `v_s` and below).

use super::{check_finite, check_len, IdentifyError};
use crate::error::{check_fields, ConfigError, ErrorKind};
use crate::friction::StribeckConfig;
use crate::hysteresis::{FitOptions, LsqAccumulator, WeightConstraint};
use crate::num::{At, Real};
use nalgebra::SVector;

/// Options of [`fit_stribeck`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StribeckFitOptions<T> {
    /// Smoothing velocity eta of the tanh [m/s], > 0 (kept, not fitted).
    pub eta: T,
    /// Smallest Stribeck velocity searched [m/s], > 0.
    pub v_s_min: T,
    /// Largest Stribeck velocity searched [m/s], > `v_s_min`.
    pub v_s_max: T,
    /// Points of the log-spaced grid, >= 3.
    pub grid: usize,
}

impl<T: Real> Default for StribeckFitOptions<T> {
    /// `eta = 1 mm/s` (the reference cylinder's), `v_s` in [0.1 mm/s,
    /// 1 m/s], 81 grid points (8.5 % steps before refinement).
    fn default() -> Self {
        Self {
            eta: T::of(1e-3),
            v_s_min: T::of(1e-4),
            v_s_max: T::one(),
            grid: 81,
        }
    }
}

impl<T: Real> StribeckFitOptions<T> {
    /// Checks `eta > 0`, `0 < v_s_min < v_s_max` (else `"v_s_min"`,
    /// `BoundsReversed`) and `grid >= 3` (`"grid"`, `OutOfRange`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: eta, v_s_min, v_s_max);
        if self.v_s_min >= self.v_s_max {
            return Err(ConfigError::new("v_s_min", ErrorKind::BoundsReversed));
        }
        if self.grid < 3 {
            return Err(ConfigError::new("grid", ErrorKind::OutOfRange));
        }
        Ok(())
    }
}

/// A fitted Stribeck friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StribeckFit<T> {
    /// The parameters (`eta` from the options); a valid [`StribeckConfig`].
    pub config: StribeckConfig<T>,
    /// RMSE of the force over all samples \[N\].
    pub rmse: T,
    /// Number of samples.
    pub samples: usize,
}

/// Fewest samples (four parameters and one degree of freedom).
const MIN_SAMPLES: usize = 5;

/// Golden-section steps (the bracket shrinks by 0.618 per step).
const GOLDEN_STEPS: usize = 60;

/// The non-negative least-squares fit at Stribeck velocity `v_s`:
/// `(sse, [F_d, F_s - F_d, f_v])`.
fn linear_fit<T: Real>(v: &[T], f: &[T], v_s: T, eta: T) -> Option<(T, SVector<T, 3>)> {
    let mut acc = LsqAccumulator::<T, 3>::new();
    let (inv_s, inv_eta) = (T::one() / v_s, T::one() / eta);
    for (&vk, &fk) in v.iter().zip(f) {
        let th = (vk * inv_eta).tanh();
        let r = vk * inv_s;
        let phi = SVector::<T, 3>::new(th, (-(r * r)).exp() * th, vk);
        acc.push(&phi, fk);
    }
    let opts = FitOptions {
        constraint: WeightConstraint::NonNegative,
        lower: T::zero(),
        ridge: T::zero(),
        max_iter: 50,
    };
    let w = acc.solve(&opts).ok()?.weights;
    Some((acc.sse(&w), w))
}

/// Fits the Stribeck friction to constant-velocity data: velocities `v`
/// [m/s] and the measured steady forces `force` \[N\] (see the
/// [module doc](self) for the method).
///
/// Errors (each naming the argument): `force` longer or shorter than `v`
/// (`LengthMismatch`); fewer than 5 samples (`TooFewPoints`, `"v"`); NaN or
/// infinite entries (`NotFinite`); fewer than three distinct non-zero
/// speeds `|v|`, or no parameters found (`Degenerate`, `"v"`); invalid
/// options (`Config`, naming the field).
///
/// If the best `v_s` is at an end of the searched range the data do not pin
/// it down inside the range; the fit is still returned (widen the range).
pub fn fit_stribeck<T: Real>(
    v: &[T],
    force: &[T],
    options: &StribeckFitOptions<T>,
) -> Result<StribeckFit<T>, IdentifyError> {
    options.validate()?;
    let n = v.len();
    check_len("force", force, n)?;
    check_finite("v", v)?;
    check_finite("force", force)?;
    if n < MIN_SAMPLES {
        return Err(IdentifyError::TooFewPoints {
            arg: "v",
            found: n,
            needed: MIN_SAMPLES,
        });
    }
    // Three distinct non-zero speeds (for the three shapes of the model).
    let mut speeds = [T::zero(); 3];
    let mut distinct = 0;
    for &vk in v {
        let s = vk.abs();
        if s > T::zero() && !speeds.get(..distinct).unwrap_or(&[]).contains(&s) {
            speeds.put(distinct, s);
            distinct += 1;
            if distinct == 3 {
                break;
            }
        }
    }
    if distinct < 3 {
        return Err(IdentifyError::Degenerate { arg: "v" });
    }
    let eta = options.eta;
    let sse = |ln_vs: T| linear_fit(v, force, ln_vs.exp(), eta).map(|(s, _)| s);
    // Grid over ln(v_s).
    let (lo, hi) = (options.v_s_min.ln(), options.v_s_max.ln());
    let step = (hi - lo) / T::of((options.grid - 1) as f64);
    let mut best: Option<(usize, T)> = None;
    for i in 0..options.grid {
        if let Some(s) = sse(lo + step * T::of(i as f64)) {
            if best.is_none_or(|(_, b)| s < b) {
                best = Some((i, s));
            }
        }
    }
    let (i, _) = best.ok_or(IdentifyError::Degenerate { arg: "v" })?;
    // Golden section between the grid neighbours of the best point.
    let at = |i: usize| lo + step * T::of(i as f64);
    let (mut a, mut b) = (at(i.saturating_sub(1)), at((i + 1).min(options.grid - 1)));
    // (sqrt(5) - 1) / 2
    let g = T::of(0.618_033_988_749_894_9);
    let big = T::of(f64::INFINITY);
    let eval = |x: T| sse(x).unwrap_or(big);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (eval(c), eval(d));
    for _ in 0..GOLDEN_STEPS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = eval(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = eval(d);
        }
    }
    // The best of the refined point and the grid point.
    let grid_best = at(i);
    let refined = if fc <= fd { c } else { d };
    let ln_vs = if eval(refined) <= eval(grid_best) {
        refined
    } else {
        grid_best
    };
    let v_s = ln_vs.exp();
    let (sse, w) = linear_fit(v, force, v_s, eta).ok_or(IdentifyError::Degenerate { arg: "v" })?;
    let config = StribeckConfig {
        f_d: w.at(0),
        f_s: w.at(0) + w.at(1),
        v_s,
        eta,
        f_v: w.at(2),
    };
    config
        .validate()
        .map_err(|_| IdentifyError::Degenerate { arg: "v" })?;
    Ok(StribeckFit {
        config,
        rmse: (sse / T::of(n as f64)).sqrt(),
        samples: n,
    })
}

#[cfg(test)]
mod tests;
