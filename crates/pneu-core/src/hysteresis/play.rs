//! Play operator (seed 001 eq. 5a-5b) and the weighted Prandtl-Ishlinskii sum
//! (eq. 6).

use super::{
    check_play_state, check_thresholds, check_weights, fmax, fmin, invert_loading_curve, Lanes,
};
use crate::error::{finite, non_negative, ConfigError};
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// One step of the play operator, seed 001 eq. 5a:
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

/// A single play operator `H_r` with its state (seed 001 eq. 5a-5b).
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
/// (seed 001 eq. 6): `y = sum_i w[i] H_{r[i]}[x]`, initial play states `y0`.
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

    /// The parameters of the inverse PI operator (seed 001 eq. 25a-d, 25d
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
/// `q_i = W_i p_i + sum_{j>i} w_j p_j` (corrected seed 001 eq. 25d).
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

/// A Prandtl-Ishlinskii operator of `N` plays with state (seed 001 eq. 6).
///
/// With non-negative weights the output is the plain `sum_i w_i p_i`. With
/// a negative weight (always the case for an inverse operator, whose weights
/// alternate in sign and are large, `w'_0 = 1/w_0`) it is evaluated by Abel
/// summation, `y = sum_{i<N-1} W_i (p_i - p_{i+1}) + W_{N-1} p_{N-1}` with
/// the cumulative weights `W_i`, which avoids the cancellation of
/// `sum_i w'_i q_i`; an inverse's cumulative weights are taken exactly as
/// `1/W_i` instead of re-summing eq. 25b. (Measured on Table II in f32:
/// worst round-trip error 8e-6 of the input range, against 1.9e-4 with the
/// plain sums.)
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
/// per-sample cost (measured; four partial sums or a tree were slower with
/// SSE2).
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
    /// inlining: forcing it out of line (`#[inline(never)]`) gives fewer
    /// instructions (`tick_counts mpi`: 259 against 306 per sample in f64)
    /// but a slower chain, forward then inverse, in time (criterion
    /// `mpi_10x10/forward_inverse`, side by side: f64 48.8 ns against 42.4
    /// ns inlined; not explained: perhaps its wide loads of the states just
    /// stored wait on those stores).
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
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn v<const N: usize>(a: [f64; N]) -> SVector<f64, N> {
        SVector::from(a)
    }

    #[test]
    fn play_follows_eq5() {
        // Reference recomputed by hand: r = 1, start 0.
        let mut p = Play::new(1.0, 0.0).unwrap();
        let xs = [0.5, 2.0, 3.0, 2.5, 1.0, -1.0, 0.0];
        let want = [0.0, 1.0, 2.0, 2.0, 2.0, 0.0, 0.0];
        for (x, w) in xs.iter().zip(want) {
            assert_eq!(p.update(*x), w);
        }
        // Eq. 5b: the initial state is clamped into [x0 - r, x0 + r].
        let mut p = Play::new(1.0, 5.0).unwrap();
        assert_eq!(p.update(0.0), 1.0);
        p.reset();
        assert_eq!(p.output(), 5.0);
        assert_eq!(play(0.0, -5.0, 1.0), -1.0);
        assert!(play(f64::NAN, 0.0, 1.0).is_nan());
        assert!(Play::new(-1.0, 0.0).is_err());
        assert!(Play::new(1.0, f64::NAN).is_err());
    }

    #[test]
    fn non_finite_input_keeps_state_and_returns_nan() {
        let mut p = Play::new(0.5, 0.0).unwrap();
        p.update(2.0);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(p.update(bad).is_nan());
            assert_eq!(p.output(), 1.5);
        }
        let mut pi = Pi::new(PiParams::at_rest(v([0.0, 1.0]), v([1.0, 0.5]))).unwrap();
        pi.update(3.0);
        let s = pi.state();
        let y = pi.output();
        assert!(pi.update(f64::NAN).is_nan());
        assert!(pi.update(f64::INFINITY).is_nan());
        assert_eq!(pi.state(), s);
        assert_eq!(pi.output(), y);
    }

    #[test]
    fn pi_sum_is_weighted_sum_of_plays() {
        let r = [0.0, 0.4, 1.3];
        let w = [0.7, -0.2, 1.1];
        let mut pi = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
        let mut plays = [0, 1, 2].map(|i| Play::new(r[i], 0.0).unwrap());
        for k in 0..200 {
            let x = 3.0 * (k as f64 * 0.13).sin() * (1.0 - k as f64 / 250.0);
            let want: f64 = (0..3).map(|i| w[i] * plays[i].update(x)).sum();
            assert!((pi.update(x) - want).abs() < 1e-14);
        }
    }

    #[test]
    fn pi_validation_names_fields() {
        use crate::error::ErrorKind::*;
        let good = PiParams::at_rest(v([0.0, 1.0]), v([1.0, 0.5]));
        assert!(Pi::new(good).is_ok());
        let mut p = good;
        p.r[0] = 0.5;
        assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("r", OutOfRange));
        let mut p = good;
        p.w[0] = -1.0;
        assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("w", NotPositive));
        let mut p = good;
        p.y0 = v([0.0, 2.0]);
        assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("y0", OutOfRange));
    }

    #[test]
    fn inverse_of_inverse_is_identity_on_parameters() {
        let p = PiParams {
            r: v([0.0, 0.5, 0.5, 2.0]),
            w: v([0.3, 1.0, -0.6, 0.2]),
            y0: v([1.0, 0.8, 0.8, -0.2]),
        };
        let ii = p.inverse().unwrap().inverse().unwrap();
        for i in 0..4 {
            assert!((ii.r[i] - p.r[i]).abs() < 1e-12);
            assert!((ii.w[i] - p.w[i]).abs() < 1e-12);
            assert!((ii.y0[i] - p.y0[i]).abs() < 1e-12);
        }
    }

    /// A piecewise-linear path through `corners`, sampled with `sub`
    /// intermediate points per segment (the corners are always samples).
    fn densify(corners: &[f64], sub: usize) -> std::vec::Vec<f64> {
        let mut out = std::vec![corners[0]];
        for w in corners.windows(2) {
            for k in 1..=sub {
                out.push(w[0] + (w[1] - w[0]) * k as f64 / sub as f64);
            }
        }
        out
    }

    /// A PI of `N` plays from increments of `r` and cumulative weights
    /// (some weights negative), then its inverse; runs both over `xs`
    /// through [`Pi::update`] and [`Pi::update_generic`] and checks every
    /// output and state bit for bit.
    fn two_lane_step_matches_generic<const N: usize>(
        inc: &[f64],
        cum: &[f64],
        xs: &[f64],
    ) -> Result<(), TestCaseError> {
        let (r, w) = super::super::test_operators::<N>(inc, cum);
        let forward = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
        // A falling cumulative weight makes the forward sum the Abel form;
        // the inverse of a rising one is the Abel form too.
        let inverse = forward.inverse();
        for pi in [forward, inverse] {
            let (mut a, mut b) = (pi, pi);
            for &x in xs {
                let (ya, yb) = (a.update(x), b.update_generic(x));
                prop_assert_eq!(ya.to_bits(), yb.to_bits(), "x = {}", x);
                prop_assert_eq!(a.p.0.map(f64::to_bits), b.p.0.map(f64::to_bits));
            }
        }
        Ok(())
    }

    /// The zero-started two-accumulator loop `pairwise_sum` replaces.
    fn zero_started<const N: usize>(t: &[f64; N]) -> f64 {
        let (mut even, mut odd) = (0.0, 0.0);
        for (i, &x) in t.iter().enumerate() {
            if i % 2 == 0 {
                even += x;
            } else {
                odd += x;
            }
        }
        even + odd
    }

    fn pairwise_sum_against_zero_started<const N: usize>(
        pool: &[f64],
    ) -> Result<(), TestCaseError> {
        let t: [f64; N] = core::array::from_fn(|i| pool[i % pool.len()]);
        let (got, want) = (pairwise_sum(&t), zero_started(&t));
        if N >= 2 && t.iter().all(|x| x.to_bits() == (-0.0f64).to_bits()) {
            prop_assert_eq!(got.to_bits(), (-0.0f64).to_bits());
            prop_assert_eq!(want.to_bits(), 0.0f64.to_bits());
        } else {
            prop_assert_eq!(got.to_bits(), want.to_bits(), "{:?}", t);
        }
        Ok(())
    }

    #[test]
    fn pairwise_sum_keeps_the_sign_of_an_all_negative_zero_sum_only() {
        assert_eq!(pairwise_sum(&[-0.0f64; 4]).to_bits(), (-0.0f64).to_bits());
        assert_eq!(pairwise_sum(&[-0.0f64; 1]).to_bits(), 0.0f64.to_bits());
        assert_eq!(pairwise_sum::<f64, 0>(&[]).to_bits(), 0.0f64.to_bits());
        assert_eq!(
            pairwise_sum(&[-0.0f64, 0.0, -0.0]).to_bits(),
            0.0f64.to_bits()
        );
    }

    proptest! {
        /// `pairwise_sum` is the zero-started loop's sum bit for bit, but
        /// for the one documented case (every term `-0.0`).
        #[test]
        fn pairwise_sum_is_the_zero_started_sum(
            pool in proptest::collection::vec(
                prop_oneof![-1e3f64..1e3, Just(0.0), Just(-0.0), Just(1e300), Just(-1e300)],
                1..12),
        ) {
            pairwise_sum_against_zero_started::<1>(&pool)?;
            pairwise_sum_against_zero_started::<2>(&pool)?;
            pairwise_sum_against_zero_started::<3>(&pool)?;
            pairwise_sum_against_zero_started::<10>(&pool)?;
            pairwise_sum_against_zero_started::<11>(&pool)?;
        }

        /// [`Pi::update`] (two lanes for `f64` on x86-64) gives what the
        /// generic loop gives, bit for bit, for even and odd `N`, the direct
        /// sum (non-negative weights) and the Abel form (an inverse, or
        /// negative weights), signed zeros and repeated thresholds included.
        #[test]
        fn pi_update_is_the_generic_loop_bit_for_bit(
            inc in proptest::collection::vec(prop_oneof![0.0f64..5.0, Just(0.0)], 1..10),
            cum in proptest::collection::vec(prop_oneof![0.05f64..3.0, Just(1.0)], 1..10),
            xs in proptest::collection::vec(
                prop_oneof![-40.0f64..40.0, Just(0.0), Just(-0.0)], 1..120),
        ) {
            two_lane_step_matches_generic::<1>(&inc, &cum, &xs)?;
            two_lane_step_matches_generic::<2>(&inc, &cum, &xs)?;
            two_lane_step_matches_generic::<5>(&inc, &cum, &xs)?;
            two_lane_step_matches_generic::<10>(&inc, &cum, &xs)?;
            two_lane_step_matches_generic::<11>(&inc, &cum, &xs)?;
        }

        /// Rate independence: the same input path sampled at different rates
        /// gives the same output at the turning points and at every common
        /// sample (the coarse samples are a subset of the fine ones).
        #[test]
        fn play_and_pi_are_rate_independent(
            corners in proptest::collection::vec(-10.0f64..10.0, 2..12),
            r in proptest::collection::vec(0.0f64..4.0, 3),
            w in proptest::collection::vec(0.1f64..2.0, 3),
            sub in 2usize..9,
        ) {
            let mut r = [r[0], r[1], r[2]];
            r.sort_by(|a, b| a.partial_cmp(b).unwrap());
            r[0] = 0.0;
            let params = PiParams::at_rest(v(r), v([w[0], w[1], w[2]]));
            let coarse = densify(&corners, 1);
            let fine = densify(&corners, sub);
            let mut a = Pi::new(params).unwrap();
            let mut b = Pi::new(params).unwrap();
            let mut pa = Play::new(r[2], 0.0).unwrap();
            let mut pb = Play::new(r[2], 0.0).unwrap();
            let mut fine_iter = fine.iter();
            for (k, x) in coarse.iter().enumerate() {
                let ya = a.update(*x);
                let qa = pa.update(*x);
                // Advance the fine sampling to the same corner.
                let steps = if k == 0 { 1 } else { sub };
                let mut yb = 0.0;
                let mut qb = 0.0;
                for _ in 0..steps {
                    let xf = *fine_iter.next().unwrap();
                    yb = b.update(xf);
                    qb = pb.update(xf);
                }
                prop_assert!((ya - yb).abs() <= 1e-12 * (1.0 + ya.abs()), "{} vs {}", ya, yb);
                prop_assert!((qa - qb).abs() <= 1e-12 * (1.0 + qa.abs()));
            }
        }

        /// The inverse PI started at a running state inverts from there on,
        /// and its state stays the image `q_i = W_i p_i + sum_{j>i} w_j p_j`
        /// of the forward state (the identity behind corrected eq. 25d).
        #[test]
        fn pi_inverse_from_running_state(
            xs in proptest::collection::vec(-20.0f64..20.0, 1..80),
            split in 0usize..80,
            inc in proptest::collection::vec(0.0f64..3.0, 3),
            cum in proptest::collection::vec(0.05f64..3.0, 4),
        ) {
            let r = [0.0, inc[0], inc[0] + inc[1], inc[0] + inc[1] + inc[2]];
            let w = [cum[0], cum[1] - cum[0], cum[2] - cum[1], cum[3] - cum[2]];
            let mut fwd = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
            let split = split.min(xs.len());
            for x in &xs[..split] {
                fwd.update(*x);
            }
            let mut inv = fwd.inverse();
            for x in &xs[split..] {
                let y = fwd.update(*x);
                let back = inv.update(y);
                prop_assert!((back - x).abs() < 1e-9, "{} vs {}", back, x);
                let q = inverse_state(&v(w), &fwd.state());
                for i in 0..4 {
                    prop_assert!((inv.state()[i] - q[i]).abs() < 1e-9);
                }
            }
        }
    }
}
