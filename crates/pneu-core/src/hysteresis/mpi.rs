//! The Modified Prandtl-Ishlinskii model (seed 001 eq. 8, 9a) and its analytic
//! inverse (eq. 9b, 25a-g).

use super::deadzone::{Deadzone, DeadzoneParams};
use super::play::{inverse_state, Pi, PiParams};
use super::{check_play_state, check_thresholds, check_weights, invert_loading_curve};
use crate::error::{positive, ConfigError};
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// Parameters of the forward MPI model with `N` play and `M` deadzone
/// operators, seed 001 eq. 9a: `z = w_d^T D(w_h^T H_r[x], d)`.
///
/// Rules checked by [`Mpi::new`] / [`MpiParams::validate`], each error naming
/// the field:
/// - `r_h`, `d`: finite, first entry exactly 0, non-decreasing (equal
///   thresholds allowed; the seed's strict `<` is relaxed, see the module doc);
/// - `w_h`, `w_d`: finite, first entry > 0 (`NotPositive`), every cumulative
///   sum `sum_{j<=i} w_j > 0` (`NotInvertible`); single weights may be negative;
/// - `y0`: finite and consistent with `r_h`
///   (`|y0[i] - y0[i-1]| <= r_h[i] - r_h[i-1]`, so that the inverse is exact;
///   all zeros is the rest state).
///
/// `N >= 1` and `M >= 1`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpiParams<T: Real, const N: usize, const M: usize> {
    /// Play thresholds `r_h` (input units).
    pub r_h: SVector<T, N>,
    /// Play weights `w_h` (dimensionless: the intermediate `y` is in input
    /// units).
    pub w_h: SVector<T, N>,
    /// Initial play states `y_0` (input units; zeros = rest).
    pub y0: SVector<T, N>,
    /// Deadzone thresholds `d` (units of `y`, i.e. input units).
    pub d: SVector<T, M>,
    /// Deadzone weights `w_d` (output units per input unit).
    pub w_d: SVector<T, M>,
}

impl<T: Real, const N: usize, const M: usize> MpiParams<T, N, M> {
    /// Checks every rule listed on the type.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_thresholds("r_h", &self.r_h)?;
        check_weights("w_h", &self.w_h)?;
        check_play_state("y0", &self.y0, &self.r_h)?;
        check_thresholds("d", &self.d)?;
        check_weights("w_d", &self.w_d)
    }

    /// The same physical model in other units: input multiplied by
    /// `input_scale` (for example 1000 for kPa -> Pa) and output by
    /// `output_scale` (for example pi/180 for deg -> rad).
    ///
    /// Because `H_{a r}[a x] = a H_r[x]` and `D(a y, a d) = a D(y, d)`, the
    /// new parameters are `r_h, y0, d` times `a`, `w_h` unchanged and `w_d`
    /// times `b / a`. Both scales must be finite and > 0 (errors name
    /// `"input_scale"` / `"output_scale"`); the result is not re-validated
    /// (call [`MpiParams::validate`] or [`Mpi::new`]).
    pub fn scaled(&self, input_scale: T, output_scale: T) -> Result<Self, ConfigError> {
        let a = positive("input_scale", input_scale)?;
        let b = positive("output_scale", output_scale)?;
        Ok(Self {
            r_h: self.r_h * a,
            w_h: self.w_h,
            y0: self.y0 * a,
            d: self.d * a,
            w_d: self.w_d * (b / a),
        })
    }

    /// The inverse model's parameters (seed 001 eq. 25a-g, eq. 25d
    /// corrected): see [`MpiInverseParams`].
    pub fn inverse_params(&self) -> Result<MpiInverseParams<T, N, M>, ConfigError> {
        self.validate()?;
        let (w_h, r_h) = invert_loading_curve(&self.w_h, &self.r_h);
        let (w_d, d) = invert_loading_curve(&self.w_d, &self.d);
        Ok(MpiInverseParams {
            r_h,
            w_h,
            y0: inverse_state(&self.w_h, &self.y0),
            d,
            w_d,
        })
    }

    fn pi(&self) -> PiParams<T, N> {
        PiParams {
            r: self.r_h,
            w: self.w_h,
            y0: self.y0,
        }
    }

    fn deadzone(&self) -> DeadzoneParams<T, M> {
        DeadzoneParams {
            d: self.d,
            w: self.w_d,
        }
    }
}

impl<T: Real> MpiParams<T, 10, 10> {
    /// Seed 001 Table II (10 + 10 operators, at rest), **input: chamber
    /// pressure in kPa gauge, output: rotation in degrees**.
    ///
    /// Units are not printed in the table; this reading is the only one that
    /// gives a plausible actuator. From rest the loading curve gives
    /// 2.4 deg at 10 kPa, 15.6 deg at 20 kPa, 49.8 deg at 35 kPa and
    /// 110.2 deg at 60 kPa (recomputed in the tests): a soft rotary
    /// actuator's range, nearly flat at low pressure (the deadzones at
    /// `y = 14..47` switch on one after the other), then about 2.4 deg/kPa,
    /// with a loop about 11 deg wide at 40 kPa when unloading from 80 kPa,
    /// the shape Fig. 2(c) describes. The play thresholds (0..37) lie inside
    /// a 0..80 kPa pressure range and the deadzone thresholds inside the range
    /// of `y` (0..190). Read in bar the same weights would give a few
    /// hundredths of a degree, read in Pa hundreds of thousands of degrees.
    /// Table I also reports pressures in kPa and rotations in degrees, and
    /// the fit RMSE of 0.7399 is stated in degrees.
    ///
    /// The table repeats `d = 45.17` (`d[7] == d[8]`); that is valid here.
    pub fn seed001_table2_kpa_deg() -> Self {
        // One `T::of` per literal (not `[f64; 10].map(T::of)`): each
        // conversion is then folded at compile time; the array form can stay
        // a run-time loop over an f64 table, which in an f32 build on a
        // single-precision FPU links the soft-float `__aeabi_d2f`.
        macro_rules! tab {
            ($($x:expr),* $(,)?) => {
                SVector::<T, 10>::from([$(T::of($x)),*])
            };
        }
        Self {
            r_h: tab![0.0, 0.3478, 0.5160, 1.143, 2.072, 3.074, 5.573, 10.10, 22.38, 36.84],
            w_h: tab![0.05, 0.696, 0.999, 0.122, 0.0125, 0.292, 0.050, 0.050, 0.050, 0.100],
            y0: SVector::zeros(),
            d: tab![0.0, 14.21, 27.122, 28.00, 38.28, 38.35, 45.16, 45.17, 45.17, 46.52],
            w_d: tab![0.062, 0.195, 0.394, 0.050, 0.050, 0.050, 0.050, 0.050, 0.050, 0.050],
        }
    }

    /// [`MpiParams::seed001_table2_kpa_deg`] in SI: input gauge pressure in
    /// Pa, output rotation in rad (`scaled(1000, pi/180)`).
    pub fn seed001_table2_si() -> Self {
        let kpa_deg = Self::seed001_table2_kpa_deg();
        Self {
            r_h: kpa_deg.r_h * T::of(1000.0),
            w_h: kpa_deg.w_h,
            y0: kpa_deg.y0,
            d: kpa_deg.d * T::of(1000.0),
            w_d: kpa_deg.w_d * T::of(core::f64::consts::PI / 180.0 / 1000.0),
        }
    }
}

/// Parameters of the inverse MPI model, seed 001 eq. 9b:
/// `x = w'_h^T H_{r'}[w'_d^T D(z, d')]` (deadzone first, then plays).
/// Computed from [`MpiParams`] by eq. 25a-g; see the module doc for the
/// derivation and the corrected eq. 25d.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpiInverseParams<T: Real, const N: usize, const M: usize> {
    /// Inverse play thresholds `r'_i = sum_{j<=i} w_hj (r_i - r_j)` (25c),
    /// units of `y`.
    pub r_h: SVector<T, N>,
    /// Inverse play weights `w'_h` (25a, 25b).
    pub w_h: SVector<T, N>,
    /// Inverse initial play states `y'_0,i = W_i y0_i + sum_{j>i} w_hj y0_j`
    /// (25d corrected).
    pub y0: SVector<T, N>,
    /// Inverse deadzone thresholds `d'` (25g), output units.
    pub d: SVector<T, M>,
    /// Inverse deadzone weights `w'_d` (25e, 25f).
    pub w_d: SVector<T, M>,
}

/// The forward MPI model with state (seed 001 eq. 9a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mpi<T: Real, const N: usize, const M: usize> {
    params: MpiParams<T, N, M>,
    pi: Pi<T, N>,
    dz: Deadzone<T, M>,
    // Cumulative weights W_h,i and W_d,i: the local slopes (see `slope`).
    wh_cum: [T; N],
    wd_cum: [T; M],
}

impl<T: Real, const N: usize, const M: usize> Mpi<T, N, M> {
    /// Validates `params` and starts from `params.y0`.
    pub fn new(params: MpiParams<T, N, M>) -> Result<Self, ConfigError> {
        params.validate()?;
        Ok(Self {
            params,
            pi: Pi::build(params.pi()),
            dz: Deadzone::build(params.deadzone()),
            wh_cum: cumulative(&params.w_h),
            wd_cum: cumulative(&params.w_d),
        })
    }

    /// One sample: `z = w_d^T D(w_h^T H_r[x], d)` (eq. 9a).
    ///
    /// Non-finite `x` (NaN, +-inf): the play states are kept and NaN is
    /// returned. Finite inputs beyond about `1e300` can overflow.
    #[inline]
    pub fn forward(&mut self, x: T) -> T {
        if !x.is_finite() {
            return T::of(f64::NAN);
        }
        let y = self.pi.update(x);
        self.dz.apply(y)
    }

    /// Runs [`Mpi::forward`] over `xs`, writing `out`; processes
    /// `min(xs.len(), out.len())` samples.
    pub fn forward_slice(&mut self, xs: &[T], out: &mut [T]) {
        for (x, o) in xs.iter().zip(out.iter_mut()) {
            *o = self.forward(*x);
        }
    }

    /// The output the model gives for its current state (the last `z`, or
    /// `w_d^T D(w_h^T y0, d)` before the first sample).
    pub fn output(&self) -> T {
        self.dz.apply(self.pi.output())
    }

    /// The intermediate PI output `y = w_h^T H_r[x]` of the last sample.
    pub fn play_output(&self) -> T {
        self.pi.output()
    }

    /// The play states.
    pub fn state(&self) -> SVector<T, N> {
        self.pi.state()
    }

    /// The parameters.
    pub fn params(&self) -> &MpiParams<T, N, M> {
        &self.params
    }

    /// Returns the plays to `params.y0`.
    pub fn reset(&mut self) {
        self.pi.reset();
    }

    /// Replaces the parameters and keeps the play states (bumpless
    /// retuning). An [`MpiInverse`] built earlier keeps the old model:
    /// rebuild it with [`Mpi::inverse`]. On error nothing changes.
    pub fn retune(&mut self, params: MpiParams<T, N, M>) -> Result<(), ConfigError> {
        params.validate()?;
        self.pi.retune(params.pi())?;
        self.dz = Deadzone::build(params.deadzone());
        self.wh_cum = cumulative(&params.w_h);
        self.wd_cum = cumulative(&params.w_d);
        self.params = params;
        Ok(())
    }

    /// The local slope `dz/dx` of the model at its current state for an
    /// input that moves on upwards (`rising`) or downwards: the one-sided
    /// derivative of eq. 9a, `W_d,m W_h,k`, where `W_h,k` is the cumulative
    /// play weight over the plays that the input drags along (those on the
    /// edge of their band in the direction of motion, a prefix `0..=k`
    /// since the thresholds are sorted; play 0, `r = 0`, always moves) and
    /// `W_d,m` the cumulative deadzone weight over the deadzones that pass
    /// the current PI output `y` (`d_i = 0`, or `y >= d_i` rising, `y > d_i`
    /// falling). Along a monotone input the output moves at exactly this
    /// rate until the next corner (a play reaching its edge or `y` crossing
    /// a `d_i`). Always > 0 (validated weights); no NaN for any state.
    pub fn slope(&self, rising: bool) -> T {
        let k = dragged_prefix(self.pi.plays(), self.pi.thresholds(), rising);
        let m = passed_prefix(self.pi.output(), &self.params.d, rising);
        self.wh_cum.at(k) * self.wd_cum.at(m)
    }

    /// The inverse model started at the **current** forward state (its
    /// initial state from the corrected eq. 25d), so that feeding it the
    /// future outputs of `self` returns the future inputs. Its
    /// [`MpiInverse::reset`] returns to this state.
    pub fn inverse(&self) -> MpiInverse<T, N, M> {
        let mut p = self.params;
        p.y0 = self.pi.state();
        MpiInverse::build(&p)
    }
}

/// The inverse MPI model with state (seed 001 eq. 9b): given a desired output
/// `z` (rotation) it returns the input `x` (pressure) that the forward model
/// maps to it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpiInverse<T: Real, const N: usize, const M: usize> {
    params: MpiInverseParams<T, N, M>,
    dz: Deadzone<T, M>,
    pi: Pi<T, N>,
    // Cumulative inverse weights, taken exactly as 1/W_i of the forward
    // weights (see `slope`).
    wh_cum: [T; N],
    wd_cum: [T; M],
    // Last input z (and its value at the initial state, for `reset`).
    z: T,
    z0: T,
}

impl<T: Real, const N: usize, const M: usize> MpiInverse<T, N, M> {
    /// Validates the **forward** parameters and builds their inverse
    /// (eq. 25a-g), started at the image of `forward.y0`.
    pub fn new(forward: MpiParams<T, N, M>) -> Result<Self, ConfigError> {
        forward.validate()?;
        Ok(Self::build(&forward))
    }

    fn build(forward: &MpiParams<T, N, M>) -> Self {
        let fwd_dz = Deadzone::build(forward.deadzone());
        let dz = fwd_dz.inverse();
        let pi = Pi::build(forward.pi()).inverse();
        let params = MpiInverseParams {
            r_h: pi.params().r,
            w_h: pi.params().w,
            y0: pi.params().y0,
            d: dz.params().d,
            w_d: dz.params().w,
        };
        // The input that corresponds to the initial state: the forward
        // output at `forward.y0`.
        let z0 = fwd_dz.apply(Pi::build(forward.pi()).output());
        Self {
            params,
            dz,
            pi,
            wh_cum: cumulative(&forward.w_h).map(|w| T::one() / w),
            wd_cum: cumulative(&forward.w_d).map(|w| T::one() / w),
            z: z0,
            z0,
        }
    }

    /// One sample: `x = w'_h^T H_{r'}[w'_d^T D(z, d')]` (eq. 9b).
    ///
    /// Non-finite `z` (NaN, +-inf): the play states are kept and NaN is
    /// returned.
    #[inline]
    pub fn inverse(&mut self, z: T) -> T {
        if !z.is_finite() {
            return T::of(f64::NAN);
        }
        self.z = z;
        let y = self.dz.apply(z);
        self.pi.update(y)
    }

    /// Runs [`MpiInverse::inverse`] over `zs`, writing `out`; processes
    /// `min(zs.len(), out.len())` samples.
    pub fn inverse_slice(&mut self, zs: &[T], out: &mut [T]) {
        for (z, o) in zs.iter().zip(out.iter_mut()) {
            *o = self.inverse(*z);
        }
    }

    /// The last output `x`.
    pub fn output(&self) -> T {
        self.pi.output()
    }

    /// The inverse play states.
    pub fn state(&self) -> SVector<T, N> {
        self.pi.state()
    }

    /// The inverse parameters (eq. 25a-g).
    pub fn params(&self) -> &MpiInverseParams<T, N, M> {
        &self.params
    }

    /// The last input `z` (before the first sample: the forward output of
    /// the initial state).
    pub fn input(&self) -> T {
        self.z
    }

    /// Returns the inverse plays to their initial state `params().y0`.
    pub fn reset(&mut self) {
        self.pi.reset();
        self.z = self.z0;
    }

    /// The local slope `dx/dz` of the inverse at its current state for an
    /// input `z` that moves on upwards (`rising`) or downwards: the
    /// one-sided derivative of eq. 9b, `W'_h,k W'_d,m`, with `W'_d,m` the
    /// cumulative inverse deadzone weight over the deadzones that pass the
    /// last `z` (`d'_i = 0`, or `z >= d'_i` rising, `z > d'_i` falling) and
    /// `W'_h,k` the cumulative inverse play weight over the plays that the
    /// intermediate `y` drags along (on the edge of their band in the
    /// direction of motion, a prefix `0..=k`). The cumulative inverse
    /// weights are exactly `1/W_i` of the forward weights (module doc), so
    /// this is the reciprocal of [`Mpi::slope`] of the matching forward
    /// model and state.
    ///
    /// Use: the time derivative of the inverse output along a smooth input,
    /// `dx/dt = slope(z' >= 0) z'` (seed 001 eq. 16b needs
    /// `d Psi^-1(theta_d)/dt`), exact between corners, without
    /// differencing the output. Always > 0; no NaN for any state.
    pub fn slope(&self, rising: bool) -> T {
        let k = dragged_prefix(self.pi.plays(), self.pi.thresholds(), rising);
        let m = passed_prefix(self.z, &self.params.d, rising);
        self.wh_cum.at(k) * self.wd_cum.at(m)
    }
}

/// Cumulative sums `W_i = sum_{j<=i} w_j`.
fn cumulative<T: Real, const K: usize>(w: &SVector<T, K>) -> [T; K] {
    let mut out = [T::zero(); K];
    let mut c = T::zero();
    for (i, o) in out.iter_mut().enumerate() {
        c += w[i];
        *o = c;
    }
    out
}

/// Index of the last play of the prefix that the input drags along: plays
/// on the lower edge of their band (`p_i <= p_0 - r_i`) for a rising input,
/// on the upper edge (`p_i >= p_0 + r_i`) for a falling one. Play 0
/// (`r_0 = 0`) has `p_0` equal to the input, so the prefix is never empty.
/// The play update assigns the edge value itself, so the comparison is
/// exact for a dragged play.
fn dragged_prefix<T: Real, const N: usize>(p: &[T; N], r: &[T; N], rising: bool) -> usize {
    let x = p.at(0);
    let mut k = 0;
    for i in 1..N {
        let on_edge = if rising {
            p.at(i) <= x - r.at(i)
        } else {
            p.at(i) >= x + r.at(i)
        };
        if !on_edge {
            break;
        }
        k = i;
    }
    k
}

/// Index of the last deadzone that the input `y` passes: `d_i = 0`
/// (identity), or `y >= d_i` for a rising input (the next operator engages
/// at its corner), `y > d_i` for a falling one. Operator 0 (`d_0 = 0`)
/// always passes, so the result is at least 0.
///
/// The thresholds are sorted (validated, and eq. 25g keeps them sorted in
/// floating point), so the operators that pass are a prefix and `m` is
/// their count: counted without branches.
fn passed_prefix<T: Real, const M: usize>(y: T, d: &SVector<T, M>, rising: bool) -> usize {
    let zero = T::zero();
    let rest = d.iter().skip(1);
    if rising {
        rest.map(|&d| usize::from((d <= zero) | (y >= d))).sum()
    } else {
        rest.map(|&d| usize::from((d <= zero) | (y > d))).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ErrorKind;
    use crate::hysteresis::{deadzone, play};
    use proptest::prelude::*;
    use std::vec::Vec;

    type P10 = MpiParams<f64, 10, 10>;

    /// A seeded random walk in [lo, hi] starting at 0 (the rest input).
    fn walk(seed: u64, n: usize, lo: f64, hi: f64, step: f64) -> Vec<f64> {
        let mut s = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let mut x = 0.0f64;
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            x = (x + step * (2.0 * u - 1.0)).clamp(lo, hi);
            out.push(x);
        }
        out
    }

    /// Reference forward model written straight from eq. 5-9 with the
    /// scalar operators.
    fn reference_forward(p: &P10, xs: &[f64]) -> Vec<f64> {
        let mut state: [f64; 10] = p.y0.into();
        xs.iter()
            .map(|&x| {
                let mut y = 0.0;
                for (i, s) in state.iter_mut().enumerate() {
                    *s = play(x, *s, p.r_h[i]);
                    y += p.w_h[i] * *s;
                }
                (0..10).map(|i| p.w_d[i] * deadzone(y, p.d[i])).sum()
            })
            .collect()
    }

    #[test]
    fn table2_matches_reference_and_loading_curve() {
        let p = P10::seed001_table2_kpa_deg();
        let mut m = Mpi::new(p).unwrap();
        let xs = walk(7, 2000, 0.0, 70.0, 4.0);
        let want = reference_forward(&p, &xs);
        for (x, w) in xs.iter().zip(&want) {
            assert!((m.forward(*x) - w).abs() < 1e-12);
        }
        // Loading curve from rest at a few pressures (kPa -> deg), the
        // figures quoted in the preset's doc.
        let mut m = Mpi::new(p).unwrap();
        let mut at = [(10.0, 0.0), (20.0, 0.0), (35.0, 0.0), (60.0, 0.0)];
        let mut k = 0;
        for i in 0..=600 {
            let x = i as f64 * 0.1;
            let z = m.forward(x);
            if k < at.len() && (x - at[k].0).abs() < 1e-9 {
                at[k].1 = z;
                k += 1;
            }
        }
        let expect = [2.4, 15.6, 49.8, 110.2];
        for (i, (x, z)) in at.iter().enumerate() {
            assert!(
                (z - expect[i]).abs() < 0.01 * expect[i],
                "z({x} kPa) = {z} deg, doc says {}",
                expect[i]
            );
        }
    }

    #[test]
    fn table2_inverse_parameters_by_eq25() {
        let p = P10::seed001_table2_kpa_deg();
        let ip = p.inverse_params().unwrap();
        // Recompute each printed formula directly.
        let cum = |w: &SVector<f64, 10>, i: usize| -> f64 { (0..=i).map(|j| w[j]).sum() };
        assert_eq!(ip.w_h[0], 1.0 / p.w_h[0]);
        assert_eq!(ip.w_d[0], 1.0 / p.w_d[0]);
        for i in 1..10 {
            let wh = -p.w_h[i] / (cum(&p.w_h, i) * cum(&p.w_h, i - 1));
            let wd = -p.w_d[i] / (cum(&p.w_d, i) * cum(&p.w_d, i - 1));
            assert!((ip.w_h[i] - wh).abs() < 1e-12 * wh.abs().max(1.0));
            assert!((ip.w_d[i] - wd).abs() < 1e-12 * wd.abs().max(1.0));
        }
        for i in 0..10 {
            let r: f64 = (0..=i).map(|j| p.w_h[j] * (p.r_h[i] - p.r_h[j])).sum();
            let d: f64 = (0..=i).map(|j| p.w_d[j] * (p.d[i] - p.d[j])).sum();
            assert!((ip.r_h[i] - r).abs() < 1e-12 * r.max(1.0));
            assert!((ip.d[i] - d).abs() < 1e-12 * d.max(1.0));
            assert_eq!(ip.y0[i], 0.0);
        }
        // Equal forward thresholds -> equal inverse thresholds.
        assert_eq!(p.d[7], p.d[8]);
        assert_eq!(ip.d[7], ip.d[8]);
        // Inverse cumulative weights are the reciprocals 1/W_i.
        for i in 0..10 {
            assert!((cum(&ip.w_h, i) - 1.0 / cum(&p.w_h, i)).abs() < 1e-9);
            assert!((cum(&ip.w_d, i) - 1.0 / cum(&p.w_d, i)).abs() < 1e-9);
        }
    }

    fn round_trip_error(p: &P10, xs: &[f64]) -> f64 {
        let mut f = Mpi::new(*p).unwrap();
        let mut g = MpiInverse::new(*p).unwrap();
        xs.iter()
            .map(|&x| (g.inverse(f.forward(x)) - x).abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn table2_round_trip_from_rest() {
        let p = P10::seed001_table2_kpa_deg();
        for seed in 0..20 {
            let xs = walk(seed, 5000, -10.0, 80.0, 6.0);
            let e = round_trip_error(&p, &xs);
            assert!(e < 1e-9, "seed {seed}: {e}");
        }
        // Large jumps, including crossing every threshold in one sample.
        let xs = [60.0, -5.0, 70.0, 0.0, 33.3, 33.2, 0.0, 80.0];
        assert!(round_trip_error(&p, &xs) < 1e-9);
    }

    #[test]
    fn table2_round_trip_si_and_scaling() {
        let si = P10::seed001_table2_si();
        let kpa = P10::seed001_table2_kpa_deg();
        let scaled = kpa.scaled(1000.0, core::f64::consts::PI / 180.0).unwrap();
        let mut a = Mpi::new(si).unwrap();
        let mut b = Mpi::new(scaled).unwrap();
        let mut c = Mpi::new(kpa).unwrap();
        let mut inv = MpiInverse::new(si).unwrap();
        for x in walk(3, 3000, 0.0, 70.0, 5.0) {
            let za = a.forward(x * 1000.0);
            let zb = b.forward(x * 1000.0);
            let zc = c.forward(x).to_radians();
            assert!((za - zb).abs() < 1e-12);
            assert!((za - zc).abs() < 1e-9);
            assert!((inv.inverse(za) - x * 1000.0).abs() < 1e-6);
        }
        assert_eq!(
            kpa.scaled(0.0, 1.0).unwrap_err(),
            ConfigError::new("input_scale", ErrorKind::NotPositive)
        );
        assert_eq!(
            kpa.scaled(1.0, f64::NAN).unwrap_err(),
            ConfigError::new("output_scale", ErrorKind::NotFinite)
        );
    }

    #[test]
    fn inverse_started_mid_run_continues_exactly() {
        let p = P10::seed001_table2_kpa_deg();
        let mut f = Mpi::new(p).unwrap();
        let xs = walk(11, 4000, 0.0, 70.0, 5.0);
        for x in &xs[..1234] {
            f.forward(*x);
        }
        let mut g = f.inverse();
        for x in &xs[1234..] {
            let back = g.inverse(f.forward(*x));
            assert!((back - x).abs() < 1e-9);
        }
        // reset() goes back to the state at creation.
        let state_at_start = f.inverse().state();
        let mut g2 = f.inverse();
        g2.inverse(3.0);
        g2.reset();
        assert_eq!(g2.state(), state_at_start);
    }

    #[test]
    fn slopes_match_finite_differences_and_are_reciprocal() {
        // Table II in kPa -> deg. Along a seeded walk with small steps:
        // (1) the one-sided slope at the state before a step predicts the
        //     step exactly when no corner lies inside it (the slope after
        //     the step, in the same direction, is the same), for the
        //     forward and the inverse model;
        // (2) forward and inverse slopes at matching states are reciprocal.
        let p = P10::seed001_table2_kpa_deg();
        let mut f = Mpi::new(p).unwrap();
        let mut g = MpiInverse::new(p).unwrap();
        let xs = walk(21, 20000, 0.0, 75.0, 0.05);
        let (mut checked_f, mut checked_g) = (0usize, 0usize);
        let mut x_prev = 0.0;
        let mut z_prev = f.output();
        for &x in &xs {
            let dx = x - x_prev;
            let rising = dx >= 0.0;
            let sf = f.slope(rising);
            let sg = g.slope(rising);
            assert!(sf > 0.0 && sg > 0.0);
            assert!((sf * sg - 1.0).abs() < 1e-9, "x = {x}: {sf} * {sg}");
            let z = f.forward(x);
            let xb = g.inverse(z);
            assert!((xb - x).abs() < 1e-9);
            if dx != 0.0 && f.slope(rising) == sf {
                assert!(
                    (z - z_prev - sf * dx).abs() < 1e-9 * (1.0 + z.abs()),
                    "forward step {dx} at {x}"
                );
                checked_f += 1;
            }
            let dz = z - z_prev;
            if dz != 0.0 && g.slope(dz >= 0.0) == sg && (dz >= 0.0) == rising {
                assert!((xb - x_prev - sg * dz).abs() < 1e-8, "inverse step at {x}");
                checked_g += 1;
            }
            x_prev = x;
            z_prev = z;
        }
        // Corners are rare with small steps: nearly every step is checked.
        assert!(
            checked_f > 19000 && checked_g > 19000,
            "{checked_f} {checked_g}"
        );
        // From rest the inverse of the virgin loading curve: at z = 0 rising
        // only play 0 and deadzone 0 pass, slope 1/(w_h0 w_d0).
        let g0 = MpiInverse::new(p).unwrap();
        assert!((g0.slope(true) - 1.0 / (0.05 * 0.062)).abs() < 1e-9);
        // ... and after a long rise every play below y is dragged.
        let mut f1 = Mpi::new(p).unwrap();
        f1.forward(40.0);
        let y = f1.play_output();
        let wh: f64 = (0..10)
            .filter(|&i| p.r_h[i] <= 40.0)
            .map(|i| p.w_h[i])
            .sum();
        let wd: f64 = (0..10).filter(|&i| p.d[i] <= y).map(|i| p.w_d[i]).sum();
        assert!((f1.slope(true) - wh * wd).abs() < 1e-12);
        // Reversing: only play 0 moves.
        assert!((f1.slope(false) - p.w_h[0] * wd).abs() < 1e-12);
        // reset restores the initial input and slope.
        let mut g1 = MpiInverse::new(p).unwrap();
        let s0 = (g1.input(), g1.slope(true));
        g1.inverse(30.0);
        g1.reset();
        assert_eq!((g1.input(), g1.slope(true)), s0);
        // Non-finite input changes nothing.
        g1.inverse(30.0);
        let before = (g1.input(), g1.slope(true), g1.slope(false));
        assert!(g1.inverse(f64::NAN).is_nan());
        assert_eq!((g1.input(), g1.slope(true), g1.slope(false)), before);
    }

    #[test]
    fn nan_and_inf_keep_state() {
        let p = P10::seed001_table2_kpa_deg();
        let mut f = Mpi::new(p).unwrap();
        let mut g = MpiInverse::new(p).unwrap();
        let z = f.forward(40.0);
        let x = g.inverse(z);
        let (sf, sg) = (f.state(), g.state());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(f.forward(bad).is_nan());
            assert!(g.inverse(bad).is_nan());
        }
        assert_eq!(f.state(), sf);
        assert_eq!(g.state(), sg);
        assert_eq!(f.output(), z);
        assert_eq!(g.output(), x);
        // The next good sample continues as if the bad ones never came.
        let mut f2 = Mpi::new(p).unwrap();
        f2.forward(40.0);
        assert_eq!(f.forward(35.0), f2.forward(35.0));
    }

    #[test]
    fn reset_and_retune() {
        let p = P10::seed001_table2_kpa_deg();
        let mut f = Mpi::new(p).unwrap();
        let first: Vec<f64> = [10.0, 30.0, 20.0].iter().map(|&x| f.forward(x)).collect();
        f.reset();
        let again: Vec<f64> = [10.0, 30.0, 20.0].iter().map(|&x| f.forward(x)).collect();
        assert_eq!(first, again);
        let s = f.state();
        let mut q = p;
        q.w_d[0] = 0.1;
        f.retune(q).unwrap();
        assert_eq!(f.state(), s);
        assert_eq!(f.params().w_d[0], 0.1);
        let mut bad = p;
        bad.w_h[0] = 0.0;
        assert!(f.retune(bad).is_err());
        assert_eq!(f.params().w_d[0], 0.1);
    }

    #[test]
    fn slices_process_the_shorter_length() {
        let p = P10::seed001_table2_kpa_deg();
        let xs = [1.0, 5.0, 20.0, 40.0, 10.0];
        let mut zs = [0.0; 4];
        let mut f = Mpi::new(p).unwrap();
        f.forward_slice(&xs, &mut zs);
        let mut back = [f64::NAN; 6];
        let mut g = MpiInverse::new(p).unwrap();
        g.inverse_slice(&zs, &mut back);
        for i in 0..4 {
            assert!((back[i] - xs[i]).abs() < 1e-9);
        }
        assert!(back[4].is_nan() && back[5].is_nan());
    }

    #[test]
    fn every_rule_is_refused_with_its_field() {
        use ErrorKind::*;
        let good = P10::seed001_table2_kpa_deg();
        type Case = (fn(&mut P10), &'static str, ErrorKind);
        let cases: [Case; 14] = [
            (|p| p.r_h[0] = 0.1, "r_h", OutOfRange),
            (|p| p.r_h[3] = 0.1, "r_h", NotSorted),
            (|p| p.r_h[9] = f64::INFINITY, "r_h", NotFinite),
            (|p| p.d[0] = 1.0, "d", OutOfRange),
            (|p| p.d[5] = 1.0, "d", NotSorted),
            (|p| p.d[2] = f64::NAN, "d", NotFinite),
            (|p| p.w_h[0] = 0.0, "w_h", NotPositive),
            (|p| p.w_h[1] = -0.05, "w_h", NotInvertible),
            (|p| p.w_h[4] = f64::NAN, "w_h", NotFinite),
            (|p| p.w_d[0] = -0.1, "w_d", NotPositive),
            (|p| p.w_d[3] = -0.7, "w_d", NotInvertible),
            (|p| p.w_d[9] = f64::NEG_INFINITY, "w_d", NotFinite),
            (|p| p.y0[0] = f64::NAN, "y0", NotFinite),
            (|p| p.y0[9] = 40.0, "y0", OutOfRange),
        ];
        for (edit, field, kind) in cases {
            let mut p = good;
            edit(&mut p);
            let want = ConfigError::new(field, kind);
            assert_eq!(Mpi::new(p).unwrap_err(), want);
            assert_eq!(MpiInverse::new(p).unwrap_err(), want);
            assert_eq!(p.inverse_params().unwrap_err(), want);
        }
        // A negative weight with positive cumulative sums is valid.
        let mut p = good;
        p.w_h[3] = -0.5;
        assert!(Mpi::new(p).is_ok());
        // Zero-size models are refused.
        let z = MpiParams::<f64, 0, 1> {
            r_h: SVector::zeros(),
            w_h: SVector::zeros(),
            y0: SVector::zeros(),
            d: SVector::zeros(),
            w_d: SVector::from([1.0]),
        };
        assert_eq!(
            Mpi::new(z).unwrap_err(),
            ConfigError::new("r_h", OutOfRange)
        );
    }

    #[test]
    fn equal_deadzone_thresholds_work() {
        // Table II has d[7] == d[8]; also test ties at zero and a triple tie,
        // and compare with the same model with the tied operators merged.
        let base = P10::seed001_table2_kpa_deg();
        let mut p = base;
        p.d = SVector::from([0.0, 0.0, 14.0, 30.0, 30.0, 30.0, 40.0, 45.17, 45.17, 46.0]);
        for q in [base, p] {
            let xs = walk(5, 3000, -10.0, 80.0, 6.0);
            assert!(round_trip_error(&q, &xs) < 1e-9);
        }
        // Merging d[7] == d[8] (weights added) gives the same forward output.
        let mut merged = MpiParams::<f64, 10, 9> {
            r_h: base.r_h,
            w_h: base.w_h,
            y0: base.y0,
            d: SVector::zeros(),
            w_d: SVector::zeros(),
        };
        for i in 0..8 {
            merged.d[i] = base.d[i];
            merged.w_d[i] = base.w_d[i];
        }
        merged.w_d[7] += base.w_d[8];
        merged.d[8] = base.d[9];
        merged.w_d[8] = base.w_d[9];
        let mut a = Mpi::new(base).unwrap();
        let mut b = Mpi::new(merged).unwrap();
        for x in walk(9, 2000, 0.0, 80.0, 5.0) {
            assert!((a.forward(x) - b.forward(x)).abs() < 1e-12);
        }
    }

    #[test]
    fn f32_round_trip() {
        // f32 is limited by conditioning: near a reversal only the first
        // play and (at small y) the first deadzone move, so the inverse slope
        // reaches 1/(w_h0 w_d0) = 323 for Table II. With the cancellation-free
        // evaluation (Abel sums, segment tables) the measured worst case over
        // these seeds is 8e-6 of the input range; we ask for 1e-4.
        let p = MpiParams::<f32, 10, 10>::seed001_table2_kpa_deg();
        let mut worst = 0.0f64;
        for seed in 0..10 {
            let xs = walk(seed, 5000, 0.0, 70.0, 5.0);
            let mut f = Mpi::new(p).unwrap();
            let mut g = MpiInverse::new(p).unwrap();
            let scale = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for x in xs {
                let x = x as f32;
                let back = g.inverse(f.forward(x));
                worst = worst.max(((back - x) as f64).abs() / scale);
            }
        }
        assert!(worst <= 1e-4, "{worst}");
    }

    /// Random valid parameters: thresholds with ties, weights through
    /// positive cumulative sums (so single weights can be negative).
    fn params_strategy() -> impl Strategy<Value = MpiParams<f64, 6, 5>> {
        let inc = prop_oneof![1 => Just(0.0f64), 3 => 0.0f64..8.0];
        (
            proptest::collection::vec(inc.clone(), 5),
            proptest::collection::vec(0.05f64..3.0, 6),
            proptest::collection::vec(inc, 4),
            proptest::collection::vec(0.05f64..3.0, 5),
        )
            .prop_map(|(ri, wc, di, dc)| {
                let mut p = MpiParams::<f64, 6, 5> {
                    r_h: SVector::zeros(),
                    w_h: SVector::zeros(),
                    y0: SVector::zeros(),
                    d: SVector::zeros(),
                    w_d: SVector::zeros(),
                };
                for i in 0..6 {
                    if i > 0 {
                        p.r_h[i] = p.r_h[i - 1] + ri[i - 1];
                    }
                    p.w_h[i] = wc[i] - if i > 0 { wc[i - 1] } else { 0.0 };
                }
                for i in 0..5 {
                    if i > 0 {
                        p.d[i] = p.d[i - 1] + di[i - 1];
                    }
                    p.w_d[i] = dc[i] - if i > 0 { dc[i - 1] } else { 0.0 };
                }
                p
            })
    }

    proptest! {
        #[test]
        fn random_params_round_trip(
            p in params_strategy(),
            steps in proptest::collection::vec(-25.0f64..25.0, 1..300),
        ) {
            prop_assert!(p.validate().is_ok());
            let mut f = Mpi::new(p).unwrap();
            let mut g = MpiInverse::new(p).unwrap();
            let mut x = 0.0;
            for s in steps {
                x += s;
                let back = g.inverse(f.forward(x));
                prop_assert!((back - x).abs() < 1e-9 * (1.0 + x.abs()), "{} vs {}", back, x);
            }
        }

        /// Monotone inputs give monotone outputs (forward and inverse), from
        /// any state reached by a random prefix.
        #[test]
        fn monotone_along_monotone_inputs(
            p in params_strategy(),
            prefix in proptest::collection::vec(-25.0f64..25.0, 0..50),
            incs in proptest::collection::vec(0.0f64..5.0, 1..100),
            up in any::<bool>(),
        ) {
            let mut f = Mpi::new(p).unwrap();
            let mut g = MpiInverse::new(p).unwrap();
            let mut x = 0.0;
            for s in prefix {
                x += s;
                g.inverse(f.forward(x));
            }
            let sgn = if up { 1.0 } else { -1.0 };
            let mut lastz = f.output();
            let mut lastx = g.output();
            let mut zc = lastz;
            for dx in incs {
                x += sgn * dx;
                let z = f.forward(x);
                prop_assert!(sgn * (z - lastz) >= -1e-12 * (1.0 + z.abs()));
                lastz = z;
                zc += sgn * dx;
                let xi = g.inverse(zc);
                prop_assert!(sgn * (xi - lastx) >= -1e-12 * (1.0 + xi.abs()));
                lastx = xi;
            }
        }
    }
}
