//! The Modified Prandtl-Ishlinskii model (SOFT eq. 8, 9a) and its analytic
//! inverse (eq. 9b, 25a-g).

use super::deadzone::{Deadzone, DeadzoneParams};
use super::play::{inverse_state, Pi, PiParams};
use super::{check_play_state, check_thresholds, check_weights, invert_loading_curve};
use crate::error::{positive, Checks, ConfigError};
use crate::num::At;
use crate::num::Real;
use nalgebra::SVector;

/// Parameters of the forward MPI model with `N` play and `M` deadzone
/// operators, SOFT eq. 9a: `z = w_d^T D(w_h^T H_r[x], d)`.
///
/// Rules checked by [`Mpi::new`] / [`MpiParams::validate`], each error naming
/// the field:
/// - `r_h`, `d`: finite, first entry exactly 0, non-decreasing (equal
///   thresholds allowed; the paper's strict `<` is relaxed, correction C14);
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
        let mut c = Checks::new();
        c.record(check_thresholds("r_h", &self.r_h));
        c.record(check_weights("w_h", &self.w_h));
        c.record(check_play_state("y0", &self.y0, &self.r_h));
        c.record(check_thresholds("d", &self.d));
        c.record(check_weights("w_d", &self.w_d));
        c.done()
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

    /// The inverse model's parameters (SOFT eq. 25a-g, eq. 25d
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
    /// SOFT Table II (10 + 10 operators, at rest), **input: chamber
    /// pressure in kPa gauge, output: rotation in degrees**.
    ///
    /// Units are not printed in the table (correction C15); this reading is
    /// the only one that gives a plausible actuator. From rest the loading curve gives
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
    pub fn soft_table2_kpa_deg() -> Self {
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

    /// [`MpiParams::soft_table2_kpa_deg`] in SI: input gauge pressure in
    /// Pa, output rotation in rad (`scaled(1000, pi/180)`).
    pub fn soft_table2_si() -> Self {
        let kpa_deg = Self::soft_table2_kpa_deg();
        Self {
            r_h: kpa_deg.r_h * T::of(1000.0),
            w_h: kpa_deg.w_h,
            y0: kpa_deg.y0,
            d: kpa_deg.d * T::of(1000.0),
            w_d: kpa_deg.w_d * T::of(core::f64::consts::PI / 180.0 / 1000.0),
        }
    }
}

/// Parameters of the inverse MPI model, SOFT eq. 9b:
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

/// The forward MPI model with state (SOFT eq. 9a).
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

/// The inverse MPI model with state (SOFT eq. 9b): given a desired output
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

    /// The inverse of forward parameters that have passed `validate` (its
    /// owner's `validate` checked them as one of its sections), without
    /// checking them again.
    pub(crate) fn from_validated(forward: MpiParams<T, N, M>) -> Self {
        debug_assert!(forward.validate().is_ok());
        Self::build(&forward)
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
    #[inline(always)]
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
    /// `dx/dt = slope(z' >= 0) z'` (SOFT eq. 16b needs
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
mod tests;
