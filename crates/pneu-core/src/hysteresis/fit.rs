//! Least-squares fitting of hysteresis weights for given thresholds, without
//! allocation: a streaming least-squares accumulator (Givens QR) and a
//! Lawson-Hanson active-set solver for the small bound-constrained problem.
//!
//! # What is linear
//!
//! For fixed thresholds (and initial state) the PI output
//! `y = sum_i w_i H_{r_i}[x]` is linear in the weights, and so is the
//! deadzone sum `z = sum_i w_i D(y, d_i)` for a known `y`. Hence:
//!
//! * [`PlayWeightFit`]: play weights of a PI model from `(x, y)` samples;
//!   least squares in `y`.
//! * [`DeadzoneWeightFit`]: deadzone weights from `(y, z)` samples; for an
//!   MPI with known play part feed `y = pi.update(x)`; least squares in `z`.
//! * Play weights of an MPI with known deadzone part: `z = D_w(y)` is
//!   nonlinear in `y`, but invertible, so [`PlayWeightFit::push_mpi`] fits
//!   `y` to `D_w^{-1}(z)`. This is an *equation-error* fit (residuals
//!   measured in `y`, not in `z`): exact data is fitted exactly, noisy data
//!   is weighted by the local inverse slope.
//! * All MPI weights jointly is a nonlinear (bilinear) problem. It is offered
//!   as the alternating scheme [`fit_mpi_alternating`], which does several
//!   passes over slices and keeps the best model by output RMSE in `z`. The
//!   true model is a fixed point of it, but from a neutral start it can stall
//!   in a local minimum (numbers on the function). For the paper's
//!   optimiser-based joint fit use a global or multi-start nonlinear
//!   least-squares tool offline, and this scheme to polish.
//!
//! # Constraints
//!
//! Invertibility (module doc of [`crate::hysteresis`]) needs `w_0 > 0` and
//! every cumulative weight `W_i = sum_{j<=i} w_j > 0`. [`FitOptions`] offers
//! either `w_i >= lower` ([`WeightConstraint::NonNegative`], the classical
//! positive-weight PI, always monotone) or `W_i >= lower`
//! ([`WeightConstraint::CumulativeNonNegative`], the exact invertibility
//! region, which admits negative single weights). With `lower > 0` the
//! result is always a valid parameter set. Both are solved as one
//! non-negative least-squares problem ([`nnls`]) in shifted variables
//! `v = C w - lower >= 0` (`C` = identity or the cumulative-sum matrix),
//! `w = C^{-1} (v + lower)`, on the accumulated triangular factor.
//!
//! # Precision
//!
//! The data are accumulated by Givens QR ([`LsqAccumulator`]), not as normal
//! equations, so the condition number is not squared, and the RMSE is
//! evaluated as `|R w - q|^2 + rss` without cancellation. Nearly equal
//! thresholds (Table II's `d = 45.16, 45.17, 45.17`) still give nearly
//! collinear regressors whose single weights are less well determined than
//! their sum; identical thresholds give identical regressors, of which the
//! active-set method keeps one (only the sum is identifiable). Measured on
//! exact Table II data: with normal equations the deadzone weight at 45.16
//! came out 7e-5 off, with the QR accumulator 1e-11.

use super::deadzone::{Deadzone, DeadzoneParams};
use super::mpi::{Mpi, MpiParams};
use super::play::{Pi, PiParams};
use super::{check_play_state, check_thresholds, fmax, fmin};
use crate::error::{check_fields, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::Real;
use core::fmt;
use nalgebra::{SMatrix, SVector};

/// Which weights the fit keeps above `FitOptions::lower`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WeightConstraint {
    /// Every weight: `w_i >= lower`.
    NonNegative,
    /// Every cumulative weight: `sum_{j<=i} w_j >= lower` (the exact
    /// invertibility condition when `lower > 0`).
    CumulativeNonNegative,
}

/// Options of a weight fit.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions<T> {
    /// The constraint.
    pub constraint: WeightConstraint,
    /// Lower bound of the constrained quantity (finite; `> 0` guarantees an
    /// invertible model, `0` is plain non-negative least squares).
    pub lower: T,
    /// Relative Tikhonov term (finite, `>= 0`): the diagonal of the reduced
    /// normal matrix is increased by `ridge * (A_ii + mean_j A_jj)`. The
    /// default 0 is exact; identical regressors (equal thresholds) and
    /// unexcited operators (threshold beyond the data) are already handled
    /// by the active set (their gradient vanishes, so they stay at the bound
    /// or one of a tied pair takes the whole weight). Use a small value
    /// (1e-12) if [`FitError::Singular`] is returned; it biases the weights
    /// by about `ridge` times the condition number.
    pub ridge: T,
    /// Maximum number of active-set changes (`>= 1`).
    pub max_iter: usize,
}

impl<T: Real> Default for FitOptions<T> {
    /// `NonNegative`, `lower = 0`, `ridge = 0`, `max_iter = 200`.
    fn default() -> Self {
        Self {
            constraint: WeightConstraint::NonNegative,
            lower: T::zero(),
            ridge: T::zero(),
            max_iter: 200,
        }
    }
}

impl<T: Real> FitOptions<T> {
    /// Checks `lower` (finite), `ridge` (finite, >= 0) and `max_iter` (>= 1).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; finite: lower; non_negative: ridge);
        if self.max_iter == 0 {
            return Err(ConfigError::new("max_iter", ErrorKind::NotPositive));
        }
        Ok(())
    }
}

/// Why a fit failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FitError {
    /// No finite sample was accumulated.
    NoSamples,
    /// The accumulated sums overflowed (not finite).
    NotFinite,
    /// A reduced normal matrix was not positive definite (use `ridge > 0`).
    Singular,
    /// The active-set method did not finish within `max_iter` steps.
    NotConverged,
    /// Invalid options, thresholds, or a fitted model that fails validation
    /// (for example a zero first weight with `lower = 0`).
    Config(ConfigError),
}

impl fmt::Display for FitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FitError::NoSamples => write!(f, "no finite sample to fit"),
            FitError::NotFinite => write!(f, "accumulated sums are not finite"),
            FitError::Singular => write!(f, "normal matrix is singular (increase ridge)"),
            FitError::NotConverged => write!(f, "active-set method did not converge"),
            FitError::Config(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for FitError {}

impl From<ConfigError> for FitError {
    fn from(e: ConfigError) -> Self {
        FitError::Config(e)
    }
}

/// Fitted weights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeightFit<T: Real, const N: usize> {
    /// The weights.
    pub weights: SVector<T, N>,
    /// Root-mean-square residual over the accepted samples (target units).
    pub rmse: T,
    /// Number of accepted samples.
    pub samples: usize,
    /// Active-set changes used by [`nnls`].
    pub iterations: usize,
}

/// Streaming linear least squares `t ~ phi^T w` with `N` unknowns, by
/// Givens QR: each sample row is rotated into an upper-triangular `R` and a
/// rotated right-hand side `q = Q^T t`, so that for every `w`
/// `sum_k (t_k - phi_k^T w)^2 = |R w - q|^2 + rss`. Unlike the normal
/// equations this does not square the condition number, which matters for
/// nearly equal thresholds (Table II's `d = 45.16, 45.17`). Cost `O(N^2)`
/// per sample, storage `N^2 + N + 1` scalars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LsqAccumulator<T: Real, const N: usize> {
    r: SMatrix<T, N, N>,
    q: SVector<T, N>,
    rss: T,
    count: usize,
    skipped: usize,
}

impl<T: Real, const N: usize> Default for LsqAccumulator<T, N> {
    fn default() -> Self {
        Self::new()
    }
}

/// `(c, s, r)` with `[c s; -s c] [a; b] = [r; 0]`.
#[inline]
fn givens<T: Real>(a: T, b: T) -> (T, T, T) {
    if b == T::zero() {
        return (T::one(), T::zero(), a);
    }
    let r = a.hypot(b);
    (a / r, b / r, r)
}

impl<T: Real, const N: usize> LsqAccumulator<T, N> {
    /// No data.
    pub fn new() -> Self {
        Self {
            r: SMatrix::zeros(),
            q: SVector::zeros(),
            rss: T::zero(),
            count: 0,
            skipped: 0,
        }
    }

    /// Rotates one row into `R`, `q`; returns the part of `t` it cannot fit.
    fn rotate_in(&mut self, mut row: SVector<T, N>, mut t: T) -> T {
        for k in 0..N {
            if row.at(k) == T::zero() {
                continue;
            }
            let (c, s, r) = givens(self.r.at((k, k)), row.at(k));
            self.r.put((k, k), r);
            row.put(k, T::zero());
            for j in (k + 1)..N {
                let (a, b) = (self.r.at((k, j)), row.at(j));
                self.r.put((k, j), c * a + s * b);
                row.put(j, c * b - s * a);
            }
            let a = self.q.at(k);
            self.q.put(k, c * a + s * t);
            t = c * t - s * a;
        }
        t
    }

    /// Adds one sample. A sample with any non-finite entry is skipped
    /// (counted in [`LsqAccumulator::skipped`]) and `false` is returned.
    #[inline]
    pub fn push(&mut self, phi: &SVector<T, N>, target: T) -> bool {
        let mut ok = target.is_finite();
        for i in 0..N {
            ok &= phi[i].is_finite();
        }
        if !ok {
            self.skipped += 1;
            return false;
        }
        let rest = self.rotate_in(*phi, target);
        self.rss += rest * rest;
        self.count += 1;
        true
    }

    /// Adds the data of `other` (the rows of its `R` are rotated in).
    pub fn merge(&mut self, other: &Self) {
        for k in 0..N {
            let rest = self.rotate_in(other.r.row(k).transpose(), other.q.at(k));
            self.rss += rest * rest;
        }
        self.rss += other.rss;
        self.count += other.count;
        self.skipped += other.skipped;
    }

    /// Accepted samples.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Skipped (non-finite) samples.
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// The triangular factor `R` (`R^T R = sum phi phi^T`).
    pub fn factor(&self) -> &SMatrix<T, N, N> {
        &self.r
    }

    /// The rotated right-hand side `q = Q^T t`.
    pub fn rotated_rhs(&self) -> &SVector<T, N> {
        &self.q
    }

    /// Residual sum of squares of weights `w` on the accumulated data,
    /// `|R w - q|^2 + rss` (no cancellation).
    pub fn sse(&self, w: &SVector<T, N>) -> T {
        (self.r * w - self.q).norm_squared() + self.rss
    }

    /// Solves for the weights under `opts` (see the module doc).
    pub fn solve(&self, opts: &FitOptions<T>) -> Result<WeightFit<T, N>, FitError> {
        opts.validate()?;
        if self.count == 0 {
            return Err(FitError::NoSamples);
        }
        let finite = self.rss.is_finite()
            && self.q.iter().all(|v| v.is_finite())
            && self.r.iter().all(|v| v.is_finite());
        if !finite {
            return Err(FitError::NotFinite);
        }
        // w = G v + g0, v >= 0.
        let mut g = SMatrix::<T, N, N>::identity();
        let mut g0 = SVector::<T, N>::zeros();
        match opts.constraint {
            WeightConstraint::NonNegative => g0.fill(opts.lower),
            WeightConstraint::CumulativeNonNegative => {
                for i in 1..N {
                    g.put((i, i - 1), -T::one());
                }
                if N > 0 {
                    g0.put(0, opts.lower);
                }
            }
        }
        // Reduced problem min |W v - h|^2 (+ ridge rows), re-triangularised.
        let w = self.r * g;
        let h = self.q - self.r * g0;
        let mut red = LsqAccumulator::<T, N>::new();
        for i in 0..N {
            red.rotate_in(w.row(i).transpose(), h.at(i));
        }
        if opts.ridge > T::zero() && N > 0 {
            let mut mean = T::zero();
            for j in 0..N {
                mean += w.column(j).norm_squared();
            }
            mean /= T::of(N as f64);
            for j in 0..N {
                let lam = opts.ridge * (w.column(j).norm_squared() + mean);
                let mut row = SVector::<T, N>::zeros();
                row.put(j, lam.sqrt());
                red.rotate_in(row, T::zero());
            }
        }
        let (v, iterations) = nnls(&red.r, &red.q, opts.max_iter)?;
        let weights = g * v + g0;
        let rmse = (self.sse(&weights) / T::of(self.count as f64)).sqrt();
        Ok(WeightFit {
            weights,
            rmse,
            samples: self.count,
            iterations,
        })
    }
}

/// Non-negative least squares (Lawson and Hanson, *Solving Least Squares
/// Problems*, 1974, ch. 23, algorithm NNLS) for a square system: minimises
/// `|A x - b|^2` subject to `x >= 0`. Returns the solution and the number of
/// active-set changes.
///
/// Each sub-problem (least squares on the passive columns) is solved by a
/// Givens QR of those columns in an `N x N` work matrix (no allocation). A
/// variable whose column is linearly dependent on the passive ones (equal
/// thresholds give identical regressors), or whose sub-problem value is not
/// positive right after entering, is blocked until the iterate changes; this
/// is the method's own independence test and guards against cycling in
/// rounding. Terminates when no free variable has a gradient
/// `A^T (b - A x)` above `100 eps max_j |A e_j| |b|`. Errors: `NotConverged`
/// after `max_iter` changes, `Singular` if a dependency shows up later in a
/// step, `NotFinite` for non-finite input.
pub fn nnls<T: Real, const N: usize>(
    a: &SMatrix<T, N, N>,
    b: &SVector<T, N>,
    max_iter: usize,
) -> Result<(SVector<T, N>, usize), FitError> {
    if !(a.iter().all(|v| v.is_finite()) && b.iter().all(|v| v.is_finite())) {
        return Err(FitError::NotFinite);
    }
    let mut colmax = T::zero();
    for j in 0..N {
        colmax = fmax(colmax, a.column(j).norm());
    }
    let tol = T::default_epsilon() * T::of(100.0) * colmax * b.norm();
    let mut x = SVector::<T, N>::zeros();
    let mut passive = [false; N];
    let mut blocked = [false; N];
    let mut iter = 0usize;
    loop {
        let grad = a.tr_mul(&(b - a * x));
        let mut pick = None;
        let mut best = tol;
        for i in 0..N {
            if !passive.at(i) && !blocked.at(i) && grad.at(i) > best {
                best = grad.at(i);
                pick = Some(i);
            }
        }
        let Some(j) = pick else {
            return Ok((x, iter));
        };
        iter += 1;
        if iter > max_iter {
            return Err(FitError::NotConverged);
        }
        passive.put(j, true);
        let mut first = true;
        loop {
            let s = match solve_passive(a, b, &passive) {
                Some(s) => s,
                None if first => {
                    passive.put(j, false);
                    blocked.put(j, true);
                    break;
                }
                None => return Err(FitError::Singular),
            };
            if first && s.at(j) <= T::zero() {
                passive.put(j, false);
                blocked.put(j, true);
                break;
            }
            first = false;
            let feasible = (0..N).all(|i| !passive.at(i) || s.at(i) > T::zero());
            if feasible {
                x = s;
                blocked = [false; N];
                break;
            }
            // Step from x towards s until the first passive variable hits 0.
            let mut alpha = T::one();
            let mut hit = j;
            for i in 0..N {
                if passive.at(i) && s.at(i) <= T::zero() {
                    let ai = x.at(i) / (x.at(i) - s.at(i));
                    if ai < alpha {
                        alpha = ai;
                        hit = i;
                    }
                }
            }
            for i in 0..N {
                if passive.at(i) {
                    let xi = x.at(i);
                    x.put(i, xi + alpha * (s.at(i) - xi));
                }
            }
            x.put(hit, T::zero());
            for i in 0..N {
                if passive.at(i) && x.at(i) <= T::zero() {
                    x.put(i, T::zero());
                    passive.put(i, false);
                }
            }
            iter += 1;
            if iter > max_iter {
                return Err(FitError::NotConverged);
            }
        }
    }
}

/// Least squares on the passive columns of `a` by Givens QR; `None` if they
/// are (numerically) linearly dependent.
fn solve_passive<T: Real, const N: usize>(
    a: &SMatrix<T, N, N>,
    b: &SVector<T, N>,
    passive: &[bool; N],
) -> Option<SVector<T, N>> {
    let mut idx = [0usize; N];
    let mut n = 0;
    for (i, &p) in passive.iter().enumerate() {
        if p {
            idx.put(n, i);
            n += 1;
        }
    }
    let mut w = SMatrix::<T, N, N>::zeros();
    let mut norms = [T::zero(); N];
    for k in 0..n {
        for i in 0..N {
            w.put((i, k), a[(i, idx.at(k))]);
        }
        norms.put(k, w.column(k).norm());
    }
    let mut rhs = *b;
    let tol = T::default_epsilon() * T::of(100.0);
    for k in 0..n {
        for i in (k + 1)..N {
            if w.at((i, k)) == T::zero() {
                continue;
            }
            let (c, s, r) = givens(w.at((k, k)), w.at((i, k)));
            w.put((k, k), r);
            w.put((i, k), T::zero());
            for col in (k + 1)..n {
                let (p, q) = (w.at((k, col)), w.at((i, col)));
                w.put((k, col), c * p + s * q);
                w.put((i, col), c * q - s * p);
            }
            let (p, q) = (rhs.at(k), rhs.at(i));
            rhs.put(k, c * p + s * q);
            rhs.put(i, c * q - s * p);
        }
        // Inputs are finite (checked by `nnls`), so `<=` is the negation.
        if w.at((k, k)).abs() <= tol * norms.at(k) {
            return None;
        }
    }
    let mut sol = [T::zero(); N];
    for k in (0..n).rev() {
        let mut acc = rhs.at(k);
        for col in (k + 1)..n {
            acc -= w.at((k, col)) * sol.at(col);
        }
        sol.put(k, acc / w.at((k, k)));
    }
    let mut out = SVector::<T, N>::zeros();
    for k in 0..n {
        if !sol.at(k).is_finite() {
            return None;
        }
        out.put(idx.at(k), sol.at(k));
    }
    Some(out)
}

/// Streaming fit of the play weights of a PI model (SOFT eq. 6) with
/// given thresholds `r` and initial state `y0`: feed `(x, y)` samples in
/// time order (the plays run inside the fitter), then [`PlayWeightFit::solve`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlayWeightFit<T: Real, const N: usize> {
    r: SVector<T, N>,
    y0: SVector<T, N>,
    p: SVector<T, N>,
    ne: LsqAccumulator<T, N>,
}

impl<T: Real, const N: usize> PlayWeightFit<T, N> {
    /// Thresholds `r` (rules of [`PiParams`], field `"r"`) and initial play
    /// states `y0` (field `"y0"`).
    pub fn new(r: SVector<T, N>, y0: SVector<T, N>) -> Result<Self, ConfigError> {
        check_thresholds("r", &r)?;
        check_play_state("y0", &y0, &r)?;
        Ok(Self {
            r,
            y0,
            p: y0,
            ne: LsqAccumulator::new(),
        })
    }

    /// Like [`PlayWeightFit::new`], starting at rest.
    pub fn at_rest(r: SVector<T, N>) -> Result<Self, ConfigError> {
        Self::new(r, SVector::zeros())
    }

    /// Feeds one sample. Non-finite `x`: nothing changes (as in
    /// [`Pi::update`]) and the sample counts as skipped; non-finite `y`: the
    /// plays advance but the sample is skipped. Returns whether it was used.
    #[inline]
    pub fn push(&mut self, x: T, y: T) -> bool {
        if !x.is_finite() {
            self.ne.skipped += 1;
            return false;
        }
        for i in 0..N {
            self.p.put(
                i,
                fmax(x - self.r.at(i), fmin(x + self.r.at(i), self.p.at(i))),
            );
        }
        self.ne.push(&self.p, y)
    }

    /// Feeds `min(xs.len(), ys.len())` samples; returns how many were used.
    pub fn push_slice(&mut self, xs: &[T], ys: &[T]) -> usize {
        xs.iter()
            .zip(ys)
            .filter(|(x, y)| self.push(**x, **y))
            .count()
    }

    /// Feeds one sample of an MPI model whose deadzone part is known: the
    /// target is `deadzone_inverse.apply(z)` (pass `deadzone.inverse()`,
    /// computed once). An equation-error fit, see the module doc.
    #[inline]
    pub fn push_mpi<const M: usize>(
        &mut self,
        x: T,
        z: T,
        deadzone_inverse: &Deadzone<T, M>,
    ) -> bool {
        self.push(x, deadzone_inverse.apply(z))
    }

    /// Solves for the weights; the RMSE is in units of `y`.
    pub fn solve(&self, opts: &FitOptions<T>) -> Result<WeightFit<T, N>, FitError> {
        self.ne.solve(opts)
    }

    /// The accumulated least-squares data.
    pub fn accumulator(&self) -> &LsqAccumulator<T, N> {
        &self.ne
    }

    /// Clears the sums and returns the plays to `y0`.
    pub fn reset(&mut self) {
        self.p = self.y0;
        self.ne = LsqAccumulator::new();
    }
}

/// Streaming fit of the weights of a deadzone sum (SOFT eq. 8) with given
/// thresholds `d`: feed `(y, z)` samples (order does not matter; for an MPI
/// with a known play part feed `y = pi.update(x)` in time order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeadzoneWeightFit<T: Real, const M: usize> {
    d: SVector<T, M>,
    floor: [T; M],
    ne: LsqAccumulator<T, M>,
}

impl<T: Real, const M: usize> DeadzoneWeightFit<T, M> {
    /// Thresholds `d` (rules of [`DeadzoneParams`], field `"d"`).
    pub fn new(d: SVector<T, M>) -> Result<Self, ConfigError> {
        check_thresholds("d", &d)?;
        let mut floor = [T::zero(); M];
        for i in 0..M {
            if d.at(i) <= T::zero() {
                floor.put(i, T::of(f64::NEG_INFINITY));
            }
        }
        Ok(Self {
            d,
            floor,
            ne: LsqAccumulator::new(),
        })
    }

    /// Feeds one sample; non-finite `y` or `z` is skipped. Returns whether
    /// it was used.
    #[inline]
    pub fn push(&mut self, y: T, z: T) -> bool {
        if !y.is_finite() {
            self.ne.skipped += 1;
            return false;
        }
        let mut phi = SVector::<T, M>::zeros();
        for i in 0..M {
            phi.put(i, fmax(y - self.d.at(i), self.floor.at(i)));
        }
        self.ne.push(&phi, z)
    }

    /// Feeds `min(ys.len(), zs.len())` samples; returns how many were used.
    pub fn push_slice(&mut self, ys: &[T], zs: &[T]) -> usize {
        ys.iter()
            .zip(zs)
            .filter(|(y, z)| self.push(**y, **z))
            .count()
    }

    /// Solves for the weights; the RMSE is in units of `z`.
    pub fn solve(&self, opts: &FitOptions<T>) -> Result<WeightFit<T, M>, FitError> {
        self.ne.solve(opts)
    }

    /// The accumulated least-squares data.
    pub fn accumulator(&self) -> &LsqAccumulator<T, M> {
        &self.ne
    }

    /// Clears the sums.
    pub fn reset(&mut self) {
        self.ne = LsqAccumulator::new();
    }
}

/// Result of [`fit_mpi_alternating`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpiFit<T: Real, const N: usize, const M: usize> {
    /// The best model found (validated).
    pub params: MpiParams<T, N, M>,
    /// Its output RMSE in `z` units over the finite samples (the figure the
    /// paper reports as 0.7399 deg for its data).
    pub rmse: T,
    /// The round (1-based) that produced `params`.
    pub round: usize,
}

/// Fits all MPI weights for the thresholds `start.r_h`, `start.d` and
/// initial state `start.y0` to the time series `(xs[k], zs[k])` (`min` of the
/// lengths) by alternating the two linear sub-problems, `rounds` times:
///
/// 1. play weights given the current deadzone weights (equation error in
///    `y`, as [`PlayWeightFit::push_mpi`]); the first round uses
///    `start.w_d`;
/// 2. deadzone weights given the new play part (least squares in `z`);
/// 3. the output RMSE in `z` of the pair, by a forward pass.
///
/// Returns the model with the smallest output RMSE among `start` (round 0)
/// and the rounds. `start.w_h` only competes as round 0. Without prior
/// knowledge start from the identity deadzone `w_d = (1, 0, ..., 0)`
/// (`d_0 = 0`), which makes round 1 a plain PI fit to `z`.
///
/// The joint problem is nonconvex (bilinear in the two weight vectors, with
/// a piecewise-linear Jacobian) and has local minima: from the identity
/// deadzone on exact Table II data (the test's 4000-sample excitation over
/// 0..64 kPa) the output RMSE is 1.31 deg after round 1, 0.26 deg after 4 and
/// 0.198 deg after 30 rounds, where it stalls; a joint Levenberg-Marquardt
/// iteration from the round-1 model stalls as well (0.147 deg).
/// Started with the true deadzone weights it lands on the exact model in
/// one round (the true model is a fixed point; tested). The
/// paper's 0.7399 deg is the residual of its optimiser on measured data,
/// which we do not have. Use `opts.lower > 0` so that every intermediate model
/// is valid; otherwise a fitted zero first weight ends the fit with
/// `FitError::Config`. Non-finite samples are skipped. Errors: invalid
/// `start` or `opts` (`Config`), `rounds == 0` (`Config` naming `"rounds"`),
/// no finite sample (`NoSamples`).
pub fn fit_mpi_alternating<T: Real, const N: usize, const M: usize>(
    xs: &[T],
    zs: &[T],
    start: &MpiParams<T, N, M>,
    opts: &FitOptions<T>,
    rounds: usize,
) -> Result<MpiFit<T, N, M>, FitError> {
    opts.validate()?;
    if rounds == 0 {
        return Err(ConfigError::new("rounds", ErrorKind::NotPositive).into());
    }
    start.validate()?;
    let (r_h, y0, d) = (start.r_h, start.y0, start.d);
    let mut best = MpiFit {
        params: *start,
        rmse: output_rmse(start, xs, zs)?,
        round: 0,
    };
    let mut w_d = start.w_d;
    for round in 1..=rounds {
        let dz_inv = Deadzone::build(DeadzoneParams { d, w: w_d }).inverse();
        let mut pf = PlayWeightFit::new(r_h, y0)?;
        for (x, z) in xs.iter().zip(zs) {
            pf.push_mpi(*x, *z, &dz_inv);
        }
        let w_h = pf.solve(opts)?.weights;
        let pi_params = PiParams { r: r_h, w: w_h, y0 };
        pi_params.validate()?;
        let mut pi = Pi::build(pi_params);
        let mut df = DeadzoneWeightFit::new(d)?;
        for (x, z) in xs.iter().zip(zs) {
            let y = pi.update(*x);
            df.push(y, *z);
        }
        w_d = df.solve(opts)?.weights;
        let params = MpiParams {
            r_h,
            w_h,
            y0,
            d,
            w_d,
        };
        params.validate()?;
        let rmse = output_rmse(&params, xs, zs)?;
        if rmse < best.rmse {
            best = MpiFit {
                params,
                rmse,
                round,
            };
        }
    }
    Ok(best)
}

/// Output RMSE of a (validated) model over the finite samples.
fn output_rmse<T: Real, const N: usize, const M: usize>(
    params: &MpiParams<T, N, M>,
    xs: &[T],
    zs: &[T],
) -> Result<T, FitError> {
    let mut mpi = Mpi::new(*params)?;
    let mut sse = T::zero();
    let mut n = 0usize;
    for (x, z) in xs.iter().zip(zs) {
        let zh = mpi.forward(*x);
        if zh.is_finite() && z.is_finite() {
            sse += (zh - *z) * (zh - *z);
            n += 1;
        }
    }
    if n == 0 {
        return Err(FitError::NoSamples);
    }
    Ok((sse / T::of(n as f64)).sqrt())
}

#[cfg(test)]
mod tests;
