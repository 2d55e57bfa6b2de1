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
//!   ([`DeadzoneParams`], [`Deadzone`]). Note the jump in the parameter at
//!   `d = 0` (identity) versus `d -> 0+` (`max(y, 0)`): the zero threshold
//!   lets negative `y` pass, which is what makes the sum invertible on all of R.
//! * MPI, eq. 9a: `z = w_d^T D(w_h^T H_r[x], d)` ([`MpiParams`], [`Mpi`]); its
//!   inverse, eq. 9b: `x = w'_h^T H_{r'}[w'_d^T D(z, d')]` ([`MpiInverse`]).
//!
//! # Why the inverse of a PI is a PI (and of a deadzone sum a deadzone sum)
//!
//! Both sums are described by their *initial loading curve*, the response of
//! the virgin operator to a monotone input from 0:
//! `phi(s) = sum_{j: r_j <= s} w_j (s - r_j)` for `s >= 0`.
//! It is piecewise linear with corners at the thresholds and slope
//! `W_i = sum_{j <= i} w_j` (the *cumulative weight*) on `[r_i, r_{i+1})`.
//! A PI operator is fixed by its loading curve (Krejci; Kuhnen 2003,
//! "Modeling, identification and compensation of complex hysteretic
//! nonlinearities"), and the inverse operator is the PI operator whose loading
//! curve is `phi^{-1}`: corners at `r'_i = phi(r_i)` and slopes `1/W_i`.
//! Reading the weights off the slopes gives eq. 25a-c:
//!
//! * `w'_0 = 1/w_0` (25a),
//! * `w'_i = 1/W_i - 1/W_{i-1} = -w_i / (W_i W_{i-1})`, `i = 1..n-1` (25b),
//! * `r'_i = phi(r_i) = sum_{j <= i} w_j (r_i - r_j)
//!        = r'_{i-1} + W_{i-1} (r_i - r_{i-1})` (25c; the recursive form is
//!   what the code evaluates: it is monotone in floating point and maps equal
//!   thresholds to exactly equal inverse thresholds).
//!
//! `phi^{-1}` exists, and the `r'` are non-decreasing, exactly when every
//! cumulative weight `W_i > 0` (the loading curve is strictly increasing);
//! the weights themselves may be negative. That is why the constructors demand
//! `w_0 > 0` and `W_i > 0` for every `i`, and why a zero-width segment (equal
//! thresholds, Table II's `d_7 = d_8 = 45.17`) is harmless: it maps to a
//! zero-width segment `r'_i = r'_{i-1}` of the inverse.
//!
//! The same algebra applied to the memoryless deadzone sum (corners `d_i`,
//! slopes `W_i`, and slope `W_k` for `y < 0` where `k` is the last zero
//! threshold) gives eq. 25e-g: the inverse of a one-sided deadzone sum is a
//! one-sided deadzone sum with thresholds `d'_i = sum_{j<=i} w_j (d_i - d_j)`
//! and weights `w'_0 = 1/w_0`, `w'_i = -w_i / (W_i W_{i-1})`.
//!
//! ## The inverse's initial state (eq. 25d, corrected)
//!
//! Write `p_j` for the forward play outputs and `q_i` for the inverse play
//! outputs. Then at every sample
//!
//! `q_i = W_i p_i + sum_{j > i} w_j p_j`.
//!
//! Proof sketch: `q_0 = sum_j w_j p_j = y` (the zero threshold play is the
//! identity); `q_i - q_{i+1} = W_i (p_i - p_{i+1})`, so
//! `x = p_0 = sum_i w'_i q_i` with the weights above. While the input rises,
//! the forward plays `0..=k` sit on their lower edge `p_j = x - r_j` and move
//! with `x`; then `q_i` moves with `y` for `i <= k` and
//! `y - q_i = sum_{l < i} W_l (p_l - p_{l+1}) = r'_i`, i.e. `q_i` sits on
//! its lower edge too, while for `i > k` it stays put and
//! `|y - q_i| <= sum_{l<i} W_l (r_{l+1} - r_l) = r'_i` (this step needs
//! `W_l > 0`, and `|p_l - p_{l+1}| <= r_{l+1} - r_l`, which holds for every
//! state reachable from a consistent one). Falling inputs are symmetric, and
//! the sampled play is exact for any step because the play output at the end
//! of a monotone segment depends only on its end value.
//!
//! So the inverse initial state is `y'_{0,i} = W_i y_{0,i} + sum_{j>i} w_j y_{0,j}`.
//! **SOFT eq. 25d prints `y'_{0,i} = sum_{j<=i} w_j y_{0,j}`**, which drops
//! the tail and mixes the indices; it agrees with the formula above only at
//! rest (`y_0 = 0`, the case the paper uses, eq. 16). We implement the
//! corrected formula, and [`Mpi::inverse`] uses it to start an inverse from any
//! running forward state.
//!
//! Other index slips of the paper: eq. 25b, 25d and 25f run to `n` (resp. `m`)
//! for `n` operators indexed `0..n-1` (read `1..n-1`); eq. 8 lists
//! `D_d(y, d_1) .. D_d(y, d_{m-1})` (read `d_0 .. d_{m-1}`, `d` having `m`
//! entries, not `n`); eq. 6 and 8 ask for strictly increasing thresholds, but
//! Table II itself repeats `d = 45.17`, and equal thresholds are harmless
//! (see above): we accept non-decreasing thresholds.
//!
//! # Units
//!
//! The models are unit-agnostic. The Table II preset
//! ([`MpiParams::soft_table2_kpa_deg`]) maps gauge pressure in **kPa** to
//! rotation in **degrees**; [`MpiParams::soft_table2_si`] is the same
//! model from Pa (gauge) to rad, obtained with [`MpiParams::scaled`].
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

/// Checks a threshold vector: at least one entry, all finite, `t[0] == 0`,
/// non-decreasing. Errors name `field` (the whole array).
pub(crate) fn check_thresholds<T: Real, const K: usize>(
    field: &'static str,
    t: &SVector<T, K>,
) -> Result<(), ConfigError> {
    if K == 0 {
        return Err(ConfigError::new(field, ErrorKind::OutOfRange));
    }
    for i in 0..K {
        finite(field, t[i])?;
    }
    if t[0] != T::zero() {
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
    if K == 0 {
        return Err(ConfigError::new(field, ErrorKind::OutOfRange));
    }
    for i in 0..K {
        finite(field, w[i])?;
    }
    positive(field, w[0])?;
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
