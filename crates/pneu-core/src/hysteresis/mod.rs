//! Rate-independent hysteresis: play operators, the Prandtl-Ishlinskii (PI)
//! sum, one-sided deadzones, the Modified PI (MPI) model of SOFT
//! (section III-B, eq. 5-9) and its analytic inverse (appendix A, eq. 25a-g),
//! plus allocation-free least-squares fitting of the weights.
//!
//! # The operators
//!
//! * Play operator, SOFT eq. 5a: `y(k) = max(x(k) - r, min(x(k) + r, y(k-1)))`
//!   ([`play`], [`Play`]). Eq. 5b is the same formula at the first sample with
//!   `y(-1) = y0`, the initial condition; we store `y0` as the state before the
//!   first sample, so both equations are one update.
//! * PI sum, eq. 6: `y = sum_i w_i H_{r_i}[x]` with `0 = r_0 <= r_1 <= ...`
//!   ([`PiParams`], [`Pi`]).
//! * One-sided deadzone, eq. 7: `D(y, 0) = y`, `D(y, d) = max(y - d, 0)` for
//!   `d > 0` ([`deadzone`]); the weighted sum of eq. 8,
//!   `z = sum_i w_i D(y, d_i)` with `0 = d_0 <= d_1 <= ...`
//!   ([`DeadzoneParams`], [`Deadzone`]). The zero threshold is the identity
//!   (not `max(y, 0)`): it lets negative `y` pass, which is what makes the sum
//!   invertible on all of R.
//! * MPI, eq. 9a: `z = w_d^T D(w_h^T H_r[x], d)` ([`MpiParams`], [`Mpi`]); its
//!   inverse, eq. 9b: `x = w'_h^T H_{r'}[w'_d^T D(z, d')]` ([`MpiInverse`]).
//!
//! # The inverse
//!
//! The inverse of a PI sum is a PI sum, of a deadzone sum a deadzone sum, with
//! the parameters of eq. 25a-c and 25e-g: `w'_0 = 1/w_0`,
//! `w'_i = -w_i / (W_i W_{i-1})` and `r'_i = r'_{i-1} + W_{i-1} (r_i - r_{i-1})`
//! (the recursive form: monotone in floating point, equal thresholds map to
//! equal inverse thresholds), with the cumulative weights
//! `W_i = sum_{j<=i} w_j`. It exists exactly when every `W_i > 0`; single
//! weights may be negative. Hence the rules the constructors check: first
//! threshold exactly 0, thresholds non-decreasing (correction C14), `w_0 > 0`
//! and every `W_i > 0`. The inverse's initial state is
//! `y'_{0,i} = W_i y_{0,i} + sum_{j>i} w_j y_{0,j}` (correction C12), so
//! [`Mpi::inverse`] can start an inverse from any running forward state; the
//! index ranges of eq. 8 and 25 are read as correction C13 says.
//!
//! Derivation (why the inverse of a PI is a PI, the initial state, the index
//! slips): docs/derivations.md, section "SOFT: the inverse of the MPI model".
//!
//! # Units
//!
//! The models are unit-agnostic. The Table II preset
//! ([`MpiParams::soft_table2_kpa_deg`]) maps gauge pressure in **kPa** to
//! rotation in **degrees** (correction C15); [`MpiParams::soft_table2_si`] is
//! the same model from Pa (gauge) to rad, obtained with [`MpiParams::scaled`].
//!
//! # Run-time rules
//!
//! Non-finite inputs (NaN, +-inf) leave every state untouched and return NaN,
//! so a single bad sample neither corrupts the memory nor hides itself.
//! No function on the per-sample path allocates, panics or returns `Result`.

mod deadzone;
mod fit;
mod mpi;
mod play;
#[cfg(target_arch = "x86_64")]
mod simd;

pub use deadzone::{deadzone, Deadzone, DeadzoneParams};
pub use fit::{
    fit_mpi_alternating, nnls, DeadzoneWeightFit, FitError, FitOptions, LsqAccumulator, MpiFit,
    PlayWeightFit, WeightConstraint, WeightFit,
};
pub use mpi::{Mpi, MpiInverse, MpiInverseParams, MpiParams};
pub use play::{play, Pi, PiParams, Play};

use crate::error::{finite, positive, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// Checks that `v` has at least one entry (`OutOfRange`) and that all are
/// finite; returns the first.
fn first_of_finite<T: Real, const K: usize>(
    field: &'static str,
    v: &SVector<T, K>,
) -> Result<T, ConfigError> {
    let mut first = None;
    for x in v.iter() {
        first.get_or_insert(finite(field, *x)?);
    }
    first.ok_or(ConfigError::new(field, ErrorKind::OutOfRange))
}

/// Checks a threshold vector: at least one entry, all finite, `t[0] == 0`,
/// non-decreasing. Errors name `field` (the whole array).
pub(crate) fn check_thresholds<T: Real, const K: usize>(
    field: &'static str,
    t: &SVector<T, K>,
) -> Result<(), ConfigError> {
    if first_of_finite(field, t)? != T::zero() {
        return Err(ConfigError::new(field, ErrorKind::OutOfRange));
    }
    for i in 1..K {
        if t[i] < t[i - 1] {
            return Err(ConfigError::new(field, ErrorKind::NotSorted));
        }
    }
    Ok(())
}

/// Checks a weight vector: all finite, `w[0] > 0` (`NotPositive`), every
/// cumulative sum `W_i = sum_{j<=i} w_j` finite and `> 0` (`NotInvertible`).
pub(crate) fn check_weights<T: Real, const K: usize>(
    field: &'static str,
    w: &SVector<T, K>,
) -> Result<(), ConfigError> {
    positive(field, first_of_finite(field, w)?)?;
    let mut cum = T::zero();
    for i in 0..K {
        cum += w[i];
        finite(field, cum)?;
        if cum <= T::zero() {
            return Err(ConfigError::new(field, ErrorKind::NotInvertible));
        }
    }
    Ok(())
}

/// Checks that a play state vector is finite and consistent with the
/// thresholds: `|y0[i] - y0[i-1]| <= r[i] - r[i-1]` (up to a few ulps), the
/// condition for a state to be reachable from rest and for the analytic
/// inverse to be exact (see the module doc). Errors name `field`. `r` must
/// have passed [`check_thresholds`].
pub(crate) fn check_play_state<T: Real, const K: usize>(
    field: &'static str,
    y0: &SVector<T, K>,
    r: &SVector<T, K>,
) -> Result<(), ConfigError> {
    for i in 0..K {
        finite(field, y0[i])?;
    }
    let tol = T::default_epsilon() * T::of(16.0);
    for i in 1..K {
        let gap = (y0[i] - y0[i - 1]).abs();
        let allowed = r[i] - r[i - 1];
        let slack = tol * (y0[i].abs() + y0[i - 1].abs() + r[i].abs());
        if gap > allowed + slack {
            return Err(ConfigError::new(field, ErrorKind::OutOfRange));
        }
    }
    Ok(())
}

/// Inverse weights and thresholds of a loading curve (SOFT eq. 25a-c and
/// 25e-g): returns `(w', t')` with `w'_0 = 1/w_0`,
/// `w'_i = -w_i / (W_i W_{i-1})` and `t'_i = t'_{i-1} + W_{i-1} (t_i - t_{i-1})`.
/// Inputs must have passed [`check_thresholds`] and [`check_weights`].
pub(crate) fn invert_loading_curve<T: Real, const K: usize>(
    w: &SVector<T, K>,
    t: &SVector<T, K>,
) -> (SVector<T, K>, SVector<T, K>) {
    let mut wi = SVector::<T, K>::zeros();
    let mut ti = SVector::<T, K>::zeros();
    if K == 0 {
        return (wi, ti);
    }
    wi.put(0, T::one() / w[0]);
    ti.put(0, T::zero());
    let mut cum_prev = w[0];
    for i in 1..K {
        let cum = cum_prev + w[i];
        wi.put(i, -w[i] / (cum * cum_prev));
        ti.put(i, ti.at(i - 1) + cum_prev * (t[i] - t[i - 1]));
        cum_prev = cum;
    }
    (wi, ti)
}

/// `N` values stored 16-byte aligned: the per-sample loops over the
/// operator arrays are unrolled into SSE2 operations, which can take an
/// operand straight from memory only when it is 16-byte aligned (otherwise
/// every pair costs a separate unaligned load).
#[derive(Clone, Copy, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Lanes<T, const N: usize>(pub(crate) [T; N]);

impl<T: core::fmt::Debug, const N: usize> core::fmt::Debug for Lanes<T, N> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        self.0.fmt(f)
    }
}

/// `max` for values known not to be NaN (one instruction, no NaN branch).
#[inline(always)]
pub(crate) fn fmax<T: Real>(a: T, b: T) -> T {
    if a > b {
        a
    } else {
        b
    }
}

/// `min` for values known not to be NaN.
#[inline(always)]
pub(crate) fn fmin<T: Real>(a: T, b: T) -> T {
    if a < b {
        a
    } else {
        b
    }
}

/// Test parameters of `K` operators: thresholds from the increments `inc`
/// (the first threshold 0; zeros give ties) and weights from the
/// cumulative weights `cum` (a falling one gives a negative weight), both
/// cycled.
#[cfg(test)]
pub(crate) fn test_operators<const K: usize>(inc: &[f64], cum: &[f64]) -> ([f64; K], [f64; K]) {
    let mut thresholds = [0.0; K];
    let mut weights = [0.0; K];
    let (mut acc, mut prev) = (0.0, 0.0);
    for i in 0..K {
        acc += if i == 0 { 0.0 } else { inc[i % inc.len()] };
        thresholds[i] = acc;
        let c = cum[i % cum.len()];
        weights[i] = c - prev;
        prev = c;
    }
    (thresholds, weights)
}

#[cfg(test)]
mod tests;
