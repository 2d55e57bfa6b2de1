//! One-sided deadzone operator (SOFT eq. 7) and its weighted sum (eq. 8).

use super::{check_thresholds, check_weights, fmax, fmin, invert_loading_curve, Lanes};
use crate::error::ConfigError;
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// The one-sided deadzone operator of SOFT eq. 7: `D(y, 0) = y` and
/// `D(y, d) = max(y - d, 0)` for `d > 0`.
///
/// NaN `y` or `d` gives NaN. A negative `d` is outside eq. 7 and is treated
/// like `d = 0` (identity).
#[inline]
pub fn deadzone<T: Real>(y: T, d: T) -> T {
    if y.is_nan() || d.is_nan() {
        return T::of(f64::NAN);
    }
    if d > T::zero() {
        fmax(y - d, T::zero())
    } else {
        y
    }
}

/// Parameters of a weighted sum of `M` one-sided deadzones (SOFT eq. 8):
/// `z = sum_i w[i] D(y, d[i])`.
///
/// Rules checked by [`Deadzone::new`] / [`DeadzoneParams::validate`]:
/// `d` finite, `d[0] == 0`, non-decreasing (`"d"`; equal thresholds are
/// allowed); `w` finite, `w[0] > 0`, every cumulative sum
/// `sum_{j<=i} w[j] > 0` (`"w"`). `M >= 1`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadzoneParams<T: Real, const M: usize> {
    /// Deadzone thresholds `d` (units of the deadzone input).
    pub d: SVector<T, M>,
    /// Deadzone weights `w_d` (output units per input unit).
    pub w: SVector<T, M>,
}

impl<T: Real, const M: usize> DeadzoneParams<T, M> {
    /// Checks every rule listed on the type.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_thresholds("d", &self.d)?;
        check_weights("w", &self.w)
    }

    /// The parameters of the inverse sum (SOFT eq. 25e-g):
    /// `w'_0 = 1/w_0`, `w'_i = -w_i / (W_i W_{i-1})`,
    /// `d'_i = sum_{j<=i} w_j (d_i - d_j)`.
    pub fn inverse(&self) -> Result<Self, ConfigError> {
        self.validate()?;
        let (w, d) = invert_loading_curve(&self.w, &self.d);
        Ok(Self { d, w })
    }
}

/// A validated weighted deadzone sum (memoryless), SOFT eq. 8.
///
/// Evaluated by Abel summation over the operator outputs `t_i = D(y, d_i)`:
/// `z = sum_{i<M-1} W_i (t_i - t_{i+1}) + W_{M-1} t_{M-1}` with the
/// cumulative weights `W_i`, where each difference is a clamp,
/// `t_i - t_{i+1} = clamp(y - d_i, lo_i, d_{i+1} - d_i)` (`lo_i = 0`, or
/// `-inf` for the last identity operator; both bounds 0 between two identity
/// operators; no upper bound for the last operator). In real arithmetic this
/// is `sum_i w_i t_i`; in floating point it avoids the cancellation of the
/// inverse's large alternating weights (`w'_0 = 1/w_0`, ...), whose
/// cumulative weights are taken exactly as `1/W_i` instead of re-summing
/// eq. 25f. (Measured on Table II in f32: worst round-trip error 8e-6 of the
/// input range, against 1.9e-4 with `sum_i w'_i t_i`.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deadzone<T: Real, const M: usize> {
    params: DeadzoneParams<T, M>,
    d: Lanes<T, M>,
    wc: Lanes<T, M>,
    lo: Lanes<T, M>,
    hi: Lanes<T, M>,
    // Number of identity operators (d == 0, a prefix of the sorted d).
    k0: usize,
}

impl<T: Real, const M: usize> Deadzone<T, M> {
    /// Validates `params`.
    pub fn new(params: DeadzoneParams<T, M>) -> Result<Self, ConfigError> {
        params.validate()?;
        Ok(Self::build(params))
    }

    /// Builds without validation (callers have validated).
    pub(crate) fn build(params: DeadzoneParams<T, M>) -> Self {
        let k0 = params.d.iter().filter(|d| **d <= T::zero()).count();
        let mut wc = [T::zero(); M];
        let mut c = T::zero();
        for (i, v) in wc.iter_mut().enumerate() {
            c += params.w.at(i);
            *v = c;
        }
        Self::from_parts(params, wc, k0)
    }

    fn from_parts(params: DeadzoneParams<T, M>, wc: [T; M], k0: usize) -> Self {
        let inf = T::of(f64::INFINITY);
        let mut lo = [T::zero(); M];
        let mut hi = [T::zero(); M];
        for i in 0..M {
            // t_i - t_{i+1} (with t_M = 0) as clamp(y - d_i, lo_i, hi_i):
            // between two identity operators y - y = 0; from the last identity
            // to the first deadzone y - max(y - d_{i+1}, 0) = min(y, d_{i+1});
            // between two deadzones clamp(y - d_i, 0, d_{i+1} - d_i).
            lo.put(i, if i + 1 == k0 { -inf } else { T::zero() });
            hi.put(
                i,
                if i + 1 == M {
                    inf
                } else if i + 1 < k0 {
                    T::zero()
                } else {
                    params.d.at(i + 1) - params.d.at(i)
                },
            );
        }
        Self {
            params,
            d: Lanes(params.d.into()),
            wc: Lanes(wc),
            lo: Lanes(lo),
            hi: Lanes(hi),
            k0,
        }
    }

    /// `z = sum_i w_i D(y, d_i)` (eq. 8). Non-finite `y` (NaN, +-inf)
    /// gives NaN.
    #[inline]
    pub fn apply(&self, y: T) -> T {
        if !y.is_finite() {
            return T::of(f64::NAN);
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(z) = super::simd::deadzone_sum(&self.wc.0, &self.d.0, &self.lo.0, &self.hi.0, y)
        {
            return z;
        }
        self.apply_generic(y)
    }

    /// [`apply`](Self::apply)'s sum for any `T` (finite `y`): what the
    /// two-lane `f64` sum on x86-64 computes, bit for bit.
    #[inline]
    fn apply_generic(&self, y: T) -> T {
        let (wc, d, lo, hi) = (&self.wc.0, &self.d.0, &self.lo.0, &self.hi.0);
        let terms: [T; M] =
            core::array::from_fn(|i| wc.at(i) * fmin(fmax(y - d.at(i), lo.at(i)), hi.at(i)));
        super::play::pairwise_sum(&terms)
    }

    /// Runs [`Deadzone::apply`] over `ys`; processes
    /// `min(ys.len(), out.len())` samples.
    pub fn apply_slice(&self, ys: &[T], out: &mut [T]) {
        for (y, o) in ys.iter().zip(out.iter_mut()) {
            *o = self.apply(*y);
        }
    }

    /// The inverse sum (eq. 25e-g): `inverse().apply(apply(y)) == y` to
    /// rounding. Its parameters are those of eq. 25e-g; it keeps this sum's
    /// identity operators (so rounding cannot turn `d = 0` into `d > 0`) and
    /// uses the cumulative weights `1/W_i`.
    pub fn inverse(&self) -> Deadzone<T, M> {
        let (w, d) = invert_loading_curve(&self.params.w, &self.params.d);
        let mut wc = [T::zero(); M];
        for (i, c) in wc.iter_mut().enumerate() {
            *c = T::one() / self.wc.0.at(i);
        }
        Deadzone::from_parts(DeadzoneParams { d, w }, wc, self.k0)
    }

    /// The parameters.
    pub fn params(&self) -> &DeadzoneParams<T, M> {
        &self.params
    }
}

#[cfg(test)]
mod tests;
