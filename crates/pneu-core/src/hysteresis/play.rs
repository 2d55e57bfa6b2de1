//! Play operator (SOFT eq. 5a-5b) and the weighted Prandtl-Ishlinskii sum
//! (eq. 6).

use super::{
    check_play_state, check_thresholds, check_weights, fmax, fmin, invert_loading_curve, Lanes,
};
use crate::error::{finite, non_negative, ConfigError};
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// One step of the play operator, SOFT eq. 5a:
/// `max(x - r, min(x + r, y_prev))`; with `y_prev = y0` it is eq. 5b.
///
/// Units: `x`, `r` and the output share the input's unit.
/// NaN in any argument gives NaN; `r < 0` is not a play (the band is
/// inverted) and gives `x - r`.
#[inline]
pub fn play<T: Real>(x: T, y_prev: T, r: T) -> T {
    if x.is_nan() || y_prev.is_nan() || r.is_nan() {
        return T::of(f64::NAN);
    }
    fmax(x - r, fmin(x + r, y_prev))
}

/// A single play operator `H_r` with its state (SOFT eq. 5a-5b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Play<T: Real> {
    r: T,
    y0: T,
    y: T,
}

impl<T: Real> Play<T> {
    /// A play operator of half-width `r >= 0` (field `"r"`) whose state before
    /// the first sample is `y0` (field `"y0"`, finite; eq. 5b).
    pub fn new(r: T, y0: T) -> Result<Self, ConfigError> {
        non_negative("r", r)?;
        finite("y0", y0)?;
        Ok(Self { r, y0, y: y0 })
    }

    /// Feeds one input sample and returns the new output (eq. 5a).
    ///
    /// Non-finite `x` (NaN, +-inf): the state is kept and NaN is returned.
    #[inline]
    pub fn update(&mut self, x: T) -> T {
        if !x.is_finite() {
            return T::of(f64::NAN);
        }
        self.y = fmax(x - self.r, fmin(x + self.r, self.y));
        self.y
    }

    /// The current output (the state).
    pub fn output(&self) -> T {
        self.y
    }

    /// The half-width `r`.
    pub fn threshold(&self) -> T {
        self.r
    }

    /// Returns the state to the initial condition `y0`.
    pub fn reset(&mut self) {
        self.y = self.y0;
    }
}

/// Parameters of a Prandtl-Ishlinskii sum of `N` play operators
/// (SOFT eq. 6): `y = sum_i w[i] H_{r[i]}[x]`, initial play states `y0`.
///
/// Rules checked by [`Pi::new`] / [`PiParams::validate`]:
/// `r` finite, `r[0] == 0`, non-decreasing (`"r"`); `w` finite, `w[0] > 0`,
/// every cumulative sum `sum_{j<=i} w[j] > 0` (`"w"`, the invertibility
/// condition, see the module doc); `y0` finite and consistent,
/// `|y0[i] - y0[i-1]| <= r[i] - r[i-1]` (`"y0"`; zeros = rest).
/// `N >= 1`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiParams<T: Real, const N: usize> {
    /// Play thresholds (half-widths) `r_h`, input units.
    pub r: SVector<T, N>,
    /// Play weights `w_h` (output units per input unit).
    pub w: SVector<T, N>,
    /// Initial play states `y_0` (input units), the states before the first
    /// sample.
    pub y0: SVector<T, N>,
}

impl<T: Real, const N: usize> PiParams<T, N> {
    /// Parameters at rest (`y0 = 0`).
    pub fn at_rest(r: SVector<T, N>, w: SVector<T, N>) -> Self {
        Self {
            r,
            w,
            y0: SVector::zeros(),
        }
    }

    /// Checks every rule listed on the type.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_thresholds("r", &self.r)?;
        check_weights("w", &self.w)?;
        check_play_state("y0", &self.y0, &self.r)
    }

    /// The parameters of the inverse PI operator (SOFT eq. 25a-d, 25d
    /// corrected, see the module doc): thresholds `r'`, weights `w'`, and
    /// initial states `y'_0,i = W_i y0_i + sum_{j>i} w_j y0_j`.
    /// The inverse of the inverse gives these parameters back (to rounding).
    pub fn inverse(&self) -> Result<Self, ConfigError> {
        self.validate()?;
        let (w, r) = invert_loading_curve(&self.w, &self.r);
        Ok(Self {
            r,
            w,
            y0: inverse_state(&self.w, &self.y0),
        })
    }
}

/// Cumulative sums `W_i = sum_{j<=i} w_j`.
fn cumulative<T: Real, const N: usize>(w: &SVector<T, N>) -> [T; N] {
    let mut wc = [T::zero(); N];
    let mut c = T::zero();
    for (i, v) in wc.iter_mut().enumerate() {
        c += w[i];
        *v = c;
    }
    wc
}

/// Maps forward play states `p` to the inverse play states
/// `q_i = W_i p_i + sum_{j>i} w_j p_j` (corrected SOFT eq. 25d).
pub(crate) fn inverse_state<T: Real, const N: usize>(
    w: &SVector<T, N>,
    p: &SVector<T, N>,
) -> SVector<T, N> {
    let mut q = SVector::<T, N>::zeros();
    // Tail sums from the back: q_i = W_i p_i + tail_{i+1}.
    let mut tail = T::zero();
    let mut cum = SVector::<T, N>::zeros();
    let mut c = T::zero();
    for i in 0..N {
        c += w[i];
        cum.put(i, c);
    }
    for i in (0..N).rev() {
        q.put(i, cum.at(i) * p[i] + tail);
        tail += w[i] * p[i];
    }
    q
}

/// A Prandtl-Ishlinskii operator of `N` plays with state (SOFT eq. 6).
///
/// With non-negative weights the output is the plain `sum_i w_i p_i`. With
/// a negative weight (always the case for an inverse operator, whose weights
/// alternate in sign and are large, `w'_0 = 1/w_0`) it is evaluated by Abel
/// summation, `y = sum_{i<N-1} W_i (p_i - p_{i+1}) + W_{N-1} p_{N-1}` with
/// the cumulative weights `W_i`, which avoids the cancellation of
/// `sum_i w'_i q_i`; an inverse's cumulative weights are taken exactly as
/// `1/W_i` instead of re-summing eq. 25b. (On Table II in f32 this keeps
/// the worst round-trip error near 1e-5 of the input range, where the
/// plain sums give about 2e-4.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pi<T: Real, const N: usize> {
    params: PiParams<T, N>,
    r: Lanes<T, N>,
    // Weights for the output sum: the plain weights when all are >= 0
    // (`direct`, no cancellation possible), else the cumulative weights for
    // the Abel form.
    wo: Lanes<T, N>,
    direct: bool,
    p: Lanes<T, N>,
    y: T,
}

/// `sum_i w_i p_i` with two partial sums (one per SSE2 lane): a chain of
/// about `N/2` dependent adds instead of `N`, which is most of the
/// per-sample cost (four partial sums or a tree are slower with SSE2).
#[inline(always)]
fn dot<T: Real, const N: usize>(w: &[T; N], p: &[T; N]) -> T {
    let terms: [T; N] = core::array::from_fn(|i| w.at(i) * p.at(i));
    pairwise_sum(&terms)
}

/// `terms` summed in two partial sums, the even-indexed and the odd-indexed
/// terms, each started from its first term (not from zero: one add less on
/// the chain), then added. Every partial sum is the one a zero-started
/// loop gives except an exactly zero sum of `-0.0` terms, which stays
/// `-0.0`; so the result is the zero-started loop's bit for bit, except
/// that it is `-0.0` when every term is `-0.0` (and there are at least
/// two).
#[inline(always)]
pub(crate) fn pairwise_sum<T: Real, const N: usize>(terms: &[T; N]) -> T {
    let (mut even, mut odd) = match terms.as_slice() {
        [] => return T::zero(),
        [only] => (*only, T::zero()),
        [first, second, ..] => (*first, *second),
    };
    let rest = terms.get(2..).unwrap_or(&[]);
    let mut pairs = rest.chunks_exact(2);
    for pair in &mut pairs {
        if let [a, b] = pair {
            even += *a;
            odd += *b;
        }
    }
    if let [last] = pairs.remainder() {
        even += *last;
    }
    even + odd
}

/// `sum_{i<N-1} wc_i (p_i - p_{i+1}) + wc_{N-1} p_{N-1}` (Abel summation of
/// `sum_i w_i p_i` with cumulative weights `wc`), two partial sums.
#[inline(always)]
fn abel<T: Real, const N: usize>(wc: &[T; N], p: &[T; N]) -> T {
    let mut diff = *p;
    for ((d, &a), &b) in diff.iter_mut().zip(p).zip(p.iter().skip(1)) {
        *d = a - b;
    }
    let terms: [T; N] = core::array::from_fn(|i| wc.at(i) * diff.at(i));
    pairwise_sum(&terms)
}

impl<T: Real, const N: usize> Pi<T, N> {
    /// Validates `params` and starts from `params.y0`.
    pub fn new(params: PiParams<T, N>) -> Result<Self, ConfigError> {
        params.validate()?;
        Ok(Self::build(params))
    }

    /// Builds without validation (callers have validated).
    pub(crate) fn build(params: PiParams<T, N>) -> Self {
        let mut s = Self {
            params,
            r: Lanes(params.r.into()),
            wo: Lanes([T::zero(); N]),
            direct: false,
            p: Lanes(params.y0.into()),
            y: T::zero(),
        };
        s.set_output_weights(cumulative(&params.w));
        s.y = s.sum();
        s
    }

    /// Chooses the output form from the weights and the cumulative weights
    /// `wc` (exact reciprocals for an inverse).
    fn set_output_weights(&mut self, wc: [T; N]) {
        self.direct = self.params.w.iter().all(|w| *w >= T::zero());
        self.wo = Lanes(if self.direct {
            self.params.w.into()
        } else {
            wc
        });
    }

    /// The output sum of the stored play states. Left to the compiler's
    /// inlining: out of line (`#[inline(never)]`) it takes fewer
    /// instructions but the forward-then-inverse chain runs slower in time
    /// (criterion `mpi_10x10/forward_inverse`), probably because its wide
    /// loads of the states just stored wait on those stores.
    #[inline]
    fn sum(&self) -> T {
        if self.direct {
            dot(&self.wo.0, &self.p.0)
        } else {
            abel(&self.wo.0, &self.p.0)
        }
    }

    /// Feeds one input sample `x` and returns `y = sum_i w_i H_{r_i}[x]`.
    ///
    /// Non-finite `x`: the state is kept and NaN is returned.
    #[inline(always)]
    pub fn update(&mut self, x: T) -> T {
        if !x.is_finite() {
            return T::of(f64::NAN);
        }
        #[cfg(target_arch = "x86_64")]
        if let Some(y) =
            super::simd::play_step(&mut self.p.0, &self.r.0, &self.wo.0, self.direct, x)
        {
            self.y = y;
            return y;
        }
        self.update_generic(x)
    }

    /// [`update`](Self::update)'s loop for any `T` (finite `x`): what the
    /// two-lane `f64` step on x86-64 computes, bit for bit.
    #[inline]
    fn update_generic(&mut self, x: T) -> T {
        for (p, &r) in self.p.0.iter_mut().zip(&self.r.0) {
            *p = fmax(x - r, fmin(x + r, *p));
        }
        let y = self.sum();
        self.y = y;
        y
    }

    /// Runs [`Pi::update`] over `xs`, writing `out`; processes
    /// `min(xs.len(), out.len())` samples.
    pub fn update_slice(&mut self, xs: &[T], out: &mut [T]) {
        for (x, o) in xs.iter().zip(out.iter_mut()) {
            *o = self.update(*x);
        }
    }

    /// The last output (`w^T y0` before the first sample).
    pub fn output(&self) -> T {
        self.y
    }

    /// The play outputs (state).
    pub fn state(&self) -> SVector<T, N> {
        SVector::from(self.p.0)
    }

    /// The play outputs (state), by reference.
    pub(crate) fn plays(&self) -> &[T; N] {
        &self.p.0
    }

    /// The thresholds `r` in use.
    pub(crate) fn thresholds(&self) -> &[T; N] {
        &self.r.0
    }

    /// The parameters.
    pub fn params(&self) -> &PiParams<T, N> {
        &self.params
    }

    /// Returns the plays to `params.y0`.
    pub fn reset(&mut self) {
        self.p = Lanes(self.params.y0.into());
        self.y = self.sum();
    }

    /// Replaces the parameters and keeps the play states (bumpless retuning).
    /// If the thresholds change, the states are projected into the new bands
    /// at the next sample. On error nothing changes.
    pub fn retune(&mut self, params: PiParams<T, N>) -> Result<(), ConfigError> {
        params.validate()?;
        self.params = params;
        self.r = Lanes(params.r.into());
        self.set_output_weights(cumulative(&params.w));
        Ok(())
    }

    /// The inverse PI operator started at the *current* state, so that
    /// feeding it the future outputs of `self` returns the future inputs.
    pub fn inverse(&self) -> Pi<T, N> {
        let (w, r) = invert_loading_curve(&self.params.w, &self.params.r);
        let q = inverse_state(&self.params.w, &self.state());
        let fwd_wc = cumulative(&self.params.w);
        let mut wc = [T::zero(); N];
        for (i, c) in wc.iter_mut().enumerate() {
            *c = T::one() / fwd_wc.at(i);
        }
        let mut inv = Pi {
            params: PiParams { r, w, y0: q },
            r: Lanes(r.into()),
            wo: Lanes([T::zero(); N]),
            direct: false,
            p: Lanes(q.into()),
            y: T::zero(),
        };
        inv.set_output_weights(wc);
        inv.y = inv.sum();
        inv
    }
}

#[cfg(test)]
mod tests;
