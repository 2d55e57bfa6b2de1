//! Discontinuous projection parameter adaptation (SOFT eq. 12-15, SYNC
//! eq. 20, 31 and 35).
//!
//! The adaptive robust controllers of the papers estimate a parameter vector
//! `theta` known to lie in a box `Omega = {theta : min <= theta <= max}`
//! (SOFT eq. 12) with the law
//!
//! ```text
//! theta_hat' = Proj_theta_hat(Gamma tau)            (SOFT eq. 13)
//! ```
//!
//! where `tau` is the adaptation function supplied by the controller (for
//! example `tau = psi S`, SOFT eq. 20a, or `z_2 / M`, SYNC eq. 20),
//! `Gamma` the symmetric positive definite adaptation-rate matrix and `Proj`
//! the discontinuous projection (SOFT eq. 14): a component sitting on a
//! bound and pushed outward gets a zero rate. The map guarantees
//! (SOFT eq. 15)
//!
//! - (15a) `theta_hat` stays in `Omega`, and
//! - (15b) `theta_tilde^T [Gamma^-1 Proj(Gamma tau) - tau] <= 0` for every
//!   `tau` and every true `theta` in `Omega`, with
//!   `theta_tilde = theta_hat - theta`,
//!
//! which is what the Lyapunov proofs (SOFT appendix C, eq. 28a) use.
//!
//! # Diagonal and full `Gamma`
//!
//! Eq. 14 applied component by component to `xi = Gamma tau` ([`proj`])
//! satisfies (15b) only for a **diagonal** `Gamma` (the case of both papers,
//! SOFT eq. 20b: `Gamma = diag(Gamma_1, Gamma_2)`). With a full `Gamma`
//! zeroing one component of `Gamma tau` changes its `Gamma^-1`-weighted
//! direction and (15b) fails (the unit test
//! `componentwise_projection_breaks_15b_for_full_gamma` shows a case). This
//! module therefore accepts a full symmetric positive definite `Gamma` and
//! then uses [`proj_gamma`]: the projection of `xi` onto the tangent cone of
//! the box at `theta_hat` in the `Gamma^-1` metric,
//!
//! ```text
//! Proj(xi) = argmin_v (v - xi)^T Gamma^-1 (v - xi)
//!            s.t. v_j <= 0 where theta_hat_j = max_j, v_j >= 0 where theta_hat_j = min_j,
//! ```
//!
//! which reduces to eq. 14 for a diagonal `Gamma` and satisfies (15a, 15b)
//! for any `Gamma` (proof at [`proj_gamma`]). It is solved exactly by a
//! Lawson-Hanson active-set iteration on the dual (a few `N x N` Cholesky
//! solves, only on ticks where a component sits on a bound). A diagonal
//! `Gamma` (all off-diagonal entries exactly zero) takes the cheap eq. 14 path.
//!
//! # Discretisation
//!
//! [`Projection::update`] integrates eq. 13 over one loop period `dt` with
//! explicit Euler and clamps the result into the box:
//! `theta_hat+ = clamp(theta_hat + dt Proj(Gamma tau), min, max)`. The
//! projection keeps components on a bound from leaving it, the clamp catches
//! steps that would cross a bound from inside, so the estimate never leaves
//! `Omega` for any input, including huge `tau` or `dt`. In the interior the
//! update is exactly the plain law `theta_hat + dt Gamma tau`.
//!
//! Units: those of `theta` (the papers' `K_c1`, `K_c0`, `d_F0` in N,
//! `d_pa0` [Pa/s]); `Gamma tau` is in units of `theta` per second, `dt` in s.

use crate::error::{self, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::{clamp_or, Real};
// Re-exported: the vector and matrix types of this module's API.
pub use nalgebra::{SMatrix, SVector};

/// Configuration of a projection adaptation law (SOFT eq. 12-14).
///
/// Plain data; validated by [`ProjectionConfig::validate`] and
/// [`Projection::new`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionConfig<T: Real, const N: usize> {
    /// Adaptation-rate matrix `Gamma` (SOFT eq. 13): finite, symmetric
    /// (asymmetry up to a few ulps of its largest entry is accepted and
    /// removed) and positive definite. A diagonal matrix selects the eq. 14
    /// fast path. Units: (units of `theta`)^2 per (unit of `tau` x s).
    pub gamma: SMatrix<T, N, N>,
    /// Lower bounds `min_j` (SOFT eq. 12, `gamma_min`): finite.
    pub min: SVector<T, N>,
    /// Upper bounds `max_j` (`gamma_max`): finite, `min_j <= max_j`
    /// (`min_j == max_j` freezes component `j`).
    pub max: SVector<T, N>,
    /// Initial estimate: finite; clamped into `[min, max]` at construction.
    pub initial: SVector<T, N>,
}

impl<T: Real, const N: usize> ProjectionConfig<T, N> {
    /// A config with the diagonal `Gamma = diag(gamma)` (the common case).
    pub fn diagonal(gamma: [T; N], min: [T; N], max: [T; N], initial: [T; N]) -> Self {
        Self {
            gamma: SMatrix::from_diagonal(&SVector::from(gamma)),
            min: SVector::from(min),
            max: SVector::from(max),
            initial: SVector::from(initial),
        }
    }

    /// Checks every field. Errors: `"gamma"` ([`ErrorKind::NotFinite`],
    /// [`ErrorKind::OutOfRange`] if not symmetric, [`ErrorKind::NotPositive`]
    /// if not positive definite), `"min"`/`"max"` (not finite, or
    /// [`ErrorKind::BoundsReversed`] on `"min"` if some `min_j > max_j`),
    /// `"initial"` (not finite).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.checked_gamma().map(drop)
    }

    /// [`validate`](Self::validate), returning [`check_gamma`]'s
    /// symmetrised `gamma` and whether it is diagonal.
    fn checked_gamma(&self) -> Result<(SMatrix<T, N, N>, bool), ConfigError> {
        let gamma = check_gamma("gamma", &self.gamma)?;
        check_box("min", &self.min, "max", &self.max)?;
        for x in self.initial.iter() {
            error::finite("initial", *x)?;
        }
        Ok(gamma)
    }
}

/// Checks that `g` is finite, symmetric (to a few ulps, see
/// [`ProjectionConfig::gamma`]) and positive definite. Returns the exactly
/// symmetrised matrix and whether it is diagonal.
pub(crate) fn check_gamma<T: Real, const N: usize>(
    field: &'static str,
    g: &SMatrix<T, N, N>,
) -> Result<(SMatrix<T, N, N>, bool), ConfigError> {
    let mut scale = T::zero();
    for x in g.iter() {
        error::finite(field, *x)?;
        scale = scale.max(x.abs());
    }
    let tol = T::default_epsilon() * T::of(8.0) * scale;
    let mut sym = *g;
    let mut diagonal = true;
    for i in 0..N {
        for j in (i + 1)..N {
            let (a, b) = (g[(i, j)], g[(j, i)]);
            if (a - b).abs() > tol {
                return Err(ConfigError::new(field, ErrorKind::OutOfRange));
            }
            let m = (a + b) * T::of(0.5);
            sym.put((i, j), m);
            sym.put((j, i), m);
            diagonal &= m == T::zero();
        }
    }
    let all = [true; N];
    if chol_solve(&sym, &all, &SVector::zeros()).is_none() {
        return Err(ConfigError::new(field, ErrorKind::NotPositive));
    }
    Ok((sym, diagonal))
}

/// Checks a box: every bound finite and `lo_j <= hi_j` (errors name the
/// arrays).
pub(crate) fn check_box<T: Real, const N: usize>(
    field_lo: &'static str,
    lo: &SVector<T, N>,
    field_hi: &'static str,
    hi: &SVector<T, N>,
) -> Result<(), ConfigError> {
    for j in 0..N {
        error::bounds(field_lo, lo[j], field_hi, hi[j])?;
    }
    Ok(())
}

/// Clamps `x` into the box componentwise; a NaN component gives `nan_to`'s.
pub(crate) fn clamp_box<T: Real, const N: usize>(
    x: &SVector<T, N>,
    lo: &SVector<T, N>,
    hi: &SVector<T, N>,
    nan_to: &SVector<T, N>,
) -> SVector<T, N> {
    SVector::from_fn(|j, _| clamp_or(x[j], lo[j], hi[j], nan_to[j]))
}

/// The discontinuous projection of SOFT eq. 14, applied componentwise to
/// a rate `xi` (normally `xi = Gamma tau`) at the estimate `theta_hat`:
/// `xi_j` is replaced by 0 when `theta_hat_j >= max_j` and `xi_j > 0`, or
/// `theta_hat_j <= min_j` and `xi_j < 0`. Returns the projected rate and
/// per-component flags telling which projections acted.
///
/// Satisfies SOFT eq. 15b only when `Gamma` is diagonal; use
/// [`proj_gamma`] for a full `Gamma`. A NaN `xi_j` passes through unchanged
/// (the caller decides; [`Projection::update`] rejects non-finite rates).
pub fn proj<T: Real, const N: usize>(
    theta_hat: &SVector<T, N>,
    xi: &SVector<T, N>,
    min: &SVector<T, N>,
    max: &SVector<T, N>,
) -> (SVector<T, N>, [bool; N]) {
    let mut v = *xi;
    let mut active = [false; N];
    for j in 0..N {
        let x = xi[j];
        if (theta_hat[j] >= max[j] && x > T::zero()) || (theta_hat[j] <= min[j] && x < T::zero()) {
            v.put(j, T::zero());
            active.put(j, true);
        }
    }
    (v, active)
}

/// The projection of a rate `xi = Gamma tau` onto the tangent cone of the box
/// `[min, max]` at `theta_hat`, in the `Gamma^-1` metric: the generalisation
/// of SOFT eq. 14 that keeps eq. 15b for a full symmetric positive
/// definite `Gamma`.
///
/// With `U = {j : theta_hat_j >= max_j}` and `L = {j : theta_hat_j <= min_j}`
/// the result is the unique minimiser of `(v - xi)^T Gamma^-1 (v - xi)` over
/// the cone `C = {v : v_j <= 0 (j in U), v_j >= 0 (j in L)}` (a component
/// with `min_j == max_j` gets `v_j = 0`). For a diagonal `Gamma` this is
/// exactly [`proj`]; with nothing on a bound it is `xi`.
///
/// Why it satisfies eq. 15b: for any true `theta` in the box the vector
/// `c = theta - theta_hat = -theta_tilde` lies in `C`. The minimiser `v` of a
/// `Gamma^-1`-norm distance over a convex cone obeys
/// `(c - v)^T Gamma^-1 (xi - v) <= 0` for all `c` in `C` and
/// `v^T Gamma^-1 (xi - v) = 0`; hence
/// `-theta_tilde^T Gamma^-1 (xi - v) <= 0`, that is
/// `theta_tilde^T [Gamma^-1 v - tau] <= 0`.
///
/// Solved on the dual: `v = xi - Gamma mu`, where `mu` (nonzero only on
/// `U ∪ L`, `mu_j >= 0` on `U`, `mu_j <= 0` on `L`) minimises
/// `mu^T Gamma mu / 2 - mu^T xi`; a Lawson-Hanson active-set iteration finds
/// it exactly in a few masked Cholesky solves. Cost: nothing beyond a scan
/// when no component is on a bound.
///
/// Returns the projected rate and flags for the components whose bound
/// constraint is active. `gamma` must be symmetric positive definite (as
/// validated by [`ProjectionConfig::validate`]). If `xi` is not finite, or the
/// iteration fails numerically (not observed; guarded by an iteration cap),
/// the result falls back to the componentwise [`proj`], which still keeps
/// every component on a bound from moving outward.
pub fn proj_gamma<T: Real, const N: usize>(
    theta_hat: &SVector<T, N>,
    xi: &SVector<T, N>,
    gamma: &SMatrix<T, N, N>,
    min: &SVector<T, N>,
    max: &SVector<T, N>,
) -> (SVector<T, N>, [bool; N]) {
    proj_gamma_with(theta_hat, xi, gamma, min, max, true)
}

/// [`proj_gamma`], with (`shortcuts`) or without the two exits that skip
/// the iteration where its result is known (the tests check that both give
/// the same bits). Inlined into [`proj_gamma`] so that the flag folds away.
#[inline(always)]
fn proj_gamma_with<T: Real, const N: usize>(
    theta_hat: &SVector<T, N>,
    xi: &SVector<T, N>,
    gamma: &SMatrix<T, N, N>,
    min: &SVector<T, N>,
    max: &SVector<T, N>,
    shortcuts: bool,
) -> (SVector<T, N>, [bool; N]) {
    let mut at_max = [false; N];
    let mut at_min = [false; N];
    let mut any = false;
    let mut scale = T::zero();
    for j in 0..N {
        at_max.put(j, theta_hat[j] >= max[j]);
        at_min.put(j, theta_hat[j] <= min[j]);
        any |= at_max.at(j) || at_min.at(j);
        scale = scale.max(xi[j].abs());
    }
    if !any || scale == T::zero() {
        return (*xi, [false; N]);
    }
    if !scale.is_finite() {
        return proj(theta_hat, xi, min, max);
    }
    // Two exits that give what the iteration below gives, bit for bit, at
    // the cost of a scan. A one-dimensional cone does not see the metric:
    // the minimiser is the componentwise projection (an outward rate gives
    // `v = 0`, flagged; an inward one `v = xi`). And a rate already in the
    // cone (every component on a bound moving inward or not at all, none
    // fixed) is its own projection: the iteration adds no constraint, so
    // `mu = 0` and `v = xi - Gamma 0 = xi` (the diagonal of `Gamma` is
    // positive, so `(Gamma 0)_j = +0`), with no flag.
    if shortcuts {
        if N == 1 {
            return proj(theta_hat, xi, min, max);
        }
        let mut inward = true;
        for j in 0..N {
            let (hi, lo) = (at_max.at(j), at_min.at(j));
            let outward = (hi && xi[j] > T::zero()) || (lo && xi[j] < T::zero());
            let fixed = hi && lo;
            inward &= !(fixed || outward);
        }
        if inward {
            return (*xi, [false; N]);
        }
    }
    match cone_dual(xi, gamma, &at_max, &at_min, scale) {
        Some((mu, passive)) => {
            let mut v = xi - gamma * mu;
            let mut active = [false; N];
            for j in 0..N {
                let fixed = at_max.at(j) && at_min.at(j);
                if passive.at(j) || fixed {
                    // On its bound by construction (v_j = 0 up to rounding).
                    active.put(j, mu.at(j) != T::zero() || v.at(j) != T::zero());
                    v.put(j, T::zero());
                } else if (at_max.at(j) && v.at(j) > T::zero())
                    || (at_min.at(j) && v.at(j) < T::zero())
                {
                    // Within the optimality tolerance: clip the rounding.
                    v.put(j, T::zero());
                    active.put(j, true);
                }
            }
            (v, active)
        }
        None => proj(theta_hat, xi, min, max),
    }
}

/// Lawson-Hanson on the dual of [`proj_gamma`]. Returns `mu` and the passive
/// (constraint active) set, or `None` on numerical failure.
fn cone_dual<T: Real, const N: usize>(
    xi: &SVector<T, N>,
    gamma: &SMatrix<T, N, N>,
    at_max: &[bool; N],
    at_min: &[bool; N],
    scale: T,
) -> Option<(SVector<T, N>, [bool; N])> {
    // Sign of the multiplier allowed for each constrained component
    // (+1: upper bound, -1: lower bound, 0: fixed (free sign) or unconstrained).
    let sgn = |j: usize| -> T {
        match (at_max.at(j), at_min.at(j)) {
            (true, false) => T::one(),
            (false, true) => -T::one(),
            _ => T::zero(),
        }
    };
    let constrained = |j: usize| at_max.at(j) != at_min.at(j);
    let tol = T::default_epsilon() * T::of(64.0) * scale;

    let mut passive = [false; N];
    let mut any_fixed = false;
    for j in 0..N {
        passive.put(j, at_max.at(j) && at_min.at(j));
        any_fixed |= passive.at(j);
    }
    let masked = |mask: &[bool; N]| {
        SVector::<T, N>::from_fn(|j, _| if mask.at(j) { xi[j] } else { T::zero() })
    };
    let mut mu = if any_fixed {
        chol_solve(gamma, &passive, &masked(&passive))?
    } else {
        SVector::zeros()
    };

    let max_iter = 8 * N + 8;
    let mut iter = 0;
    'outer: loop {
        let v = xi - gamma * mu;
        let mut best: Option<usize> = None;
        let mut best_viol = tol;
        for j in 0..N {
            if passive.at(j) || !constrained(j) {
                continue;
            }
            let viol = sgn(j) * v.at(j);
            if viol > best_viol {
                best_viol = viol;
                best = Some(j);
            }
        }
        let Some(enter) = best else {
            return Some((mu, passive));
        };
        passive.put(enter, true);
        loop {
            iter += 1;
            if iter > max_iter {
                return None;
            }
            let z = chol_solve(gamma, &passive, &masked(&passive))?;
            let mut step = T::one();
            let mut block: Option<usize> = None;
            for k in 0..N {
                if !passive.at(k) || !constrained(k) {
                    continue;
                }
                let sz = sgn(k) * z.at(k);
                if sz <= T::zero() {
                    let sm = sgn(k) * mu.at(k);
                    let d = sm - sz;
                    let a = if d > T::zero() { sm / d } else { T::zero() };
                    if block.is_none() || a < step {
                        step = a;
                        block = Some(k);
                    }
                }
            }
            let Some(b) = block else {
                mu = z;
                continue 'outer;
            };
            mu += (z - mu) * step;
            passive.put(b, false);
            mu.put(b, T::zero());
            for k in 0..N {
                if passive.at(k) && constrained(k) && sgn(k) * mu.at(k) <= T::zero() {
                    passive.put(k, false);
                    mu.put(k, T::zero());
                }
            }
        }
    }
}

/// Solves `M x = rhs` where `M` is `g` restricted to the rows and columns in
/// `mask` (identity elsewhere, so `x_j = 0` outside `mask`), by Cholesky.
/// Returns `None` unless the masked block is numerically positive definite.
pub(crate) fn chol_solve<T: Real, const N: usize>(
    g: &SMatrix<T, N, N>,
    mask: &[bool; N],
    rhs: &SVector<T, N>,
) -> Option<SVector<T, N>> {
    let mut l = SMatrix::<T, N, N>::zeros();
    for i in 0..N {
        if !mask.at(i) {
            continue;
        }
        for j in 0..=i {
            if !mask.at(j) {
                continue;
            }
            let mut s = g[(i, j)];
            for k in 0..j {
                if mask.at(k) {
                    s -= l.at((i, k)) * l.at((j, k));
                }
            }
            if i == j {
                if !(s > T::zero() && s.is_finite()) {
                    return None;
                }
                l.put((i, i), s.sqrt());
            } else {
                l.put((i, j), s / l.at((j, j)));
            }
        }
    }
    let mut z = SVector::<T, N>::zeros();
    for i in 0..N {
        if mask.at(i) {
            let mut s = rhs[i];
            for k in 0..i {
                if mask.at(k) {
                    s -= l.at((i, k)) * z.at(k);
                }
            }
            z.put(i, s / l.at((i, i)));
        }
    }
    let mut x = SVector::<T, N>::zeros();
    for i in (0..N).rev() {
        if mask.at(i) {
            let mut s = z.at(i);
            for k in (i + 1)..N {
                if mask.at(k) {
                    s -= l.at((k, i)) * x.at(k);
                }
            }
            x.put(i, s / l.at((i, i)));
        }
    }
    Some(x)
}

/// What one [`Projection::update`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionStep<T: Real, const N: usize> {
    /// The estimate after the step (always inside `[min, max]`).
    pub estimate: SVector<T, N>,
    /// The projected rate `Proj(Gamma tau)` (units of `theta` per s); zero
    /// when the update was skipped.
    pub rate: SVector<T, N>,
    /// `active[j]`: the bound of component `j` acted this tick, either
    /// through the projection (the component sits on a bound and was pushed
    /// outward) or through the clamp of the discrete step (the step would
    /// have crossed the bound). Components whose rate changed only through
    /// the coupling of a full `Gamma` are not flagged.
    pub active: [bool; N],
    /// False when the inputs were rejected (non-finite `tau` or `Gamma tau`,
    /// `dt` not finite and positive) and the estimate was left unchanged.
    pub updated: bool,
}

/// Projection-type parameter adaptation `theta_hat' = Proj(Gamma tau)`
/// (SOFT eq. 13-15, SYNC eq. 20, 31, 35), discretised with the loop
/// period so that the estimate never leaves its bounds. See the module docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection<T: Real, const N: usize> {
    config: ProjectionConfig<T, N>,
    diagonal: bool,
    theta: SVector<T, N>,
}

impl<T: Real, const N: usize> Projection<T, N> {
    /// Validates `config` (see [`ProjectionConfig::validate`]) and starts
    /// from `initial` clamped into `[min, max]`.
    pub fn new(config: ProjectionConfig<T, N>) -> Result<Self, ConfigError> {
        let (config, diagonal) = Self::checked(config)?;
        let theta = clamp_box(&config.initial, &config.min, &config.max, &config.min);
        Ok(Self {
            config,
            diagonal,
            theta,
        })
    }

    fn checked(
        mut config: ProjectionConfig<T, N>,
    ) -> Result<(ProjectionConfig<T, N>, bool), ConfigError> {
        let (gamma, diagonal) = config.checked_gamma()?;
        config.gamma = gamma;
        Ok((config, diagonal))
    }

    /// One loop tick of `theta_hat' = Proj(Gamma tau)` over `dt` seconds:
    /// `theta_hat+ = clamp(theta_hat + dt Proj(Gamma tau), min, max)`.
    ///
    /// In the interior (and whenever no bound is touched) this is exactly the
    /// plain Euler step `theta_hat + dt Gamma tau`. A component on a bound and
    /// pushed outward stays exactly on it; pushed inward it leaves at once.
    ///
    /// Invalid input leaves the estimate unchanged and returns
    /// `updated == false`, a zero `rate` and no active flag: any NaN or
    /// infinite `tau_j`, a `Gamma tau` that overflows, and `dt` that is NaN,
    /// infinite, zero or negative. Any finite positive `dt` is accepted (a
    /// huge one just drives the estimate to the bounds).
    pub fn update(&mut self, tau: &SVector<T, N>, dt: T) -> ProjectionStep<T, N> {
        let skip = ProjectionStep {
            estimate: self.theta,
            rate: SVector::zeros(),
            active: [false; N],
            updated: false,
        };
        if !(dt > T::zero() && dt.is_finite()) || tau.iter().any(|x| !x.is_finite()) {
            return skip;
        }
        let c = &self.config;
        let xi = if self.diagonal {
            SVector::from_fn(|j, _| c.gamma.at((j, j)) * tau[j])
        } else {
            c.gamma * tau
        };
        if xi.iter().any(|x| !x.is_finite()) {
            return skip;
        }
        let (rate, mut active) = if self.diagonal {
            proj(&self.theta, &xi, &c.min, &c.max)
        } else {
            proj_gamma(&self.theta, &xi, &c.gamma, &c.min, &c.max)
        };
        for j in 0..N {
            let x = self.theta.at(j) + dt * rate.at(j);
            let clamped = clamp_or(x, c.min.at(j), c.max.at(j), self.theta.at(j));
            if let Some(slot) = active.get_mut(j) {
                *slot |= clamped != x;
            }
            self.theta.put(j, clamped);
        }
        ProjectionStep {
            estimate: self.theta,
            rate,
            active,
            updated: true,
        }
    }

    /// The current estimate `theta_hat` (inside `[min, max]`).
    pub fn estimate(&self) -> &SVector<T, N> {
        &self.theta
    }

    /// The validated configuration (with `gamma` exactly symmetrised).
    pub fn config(&self) -> &ProjectionConfig<T, N> {
        &self.config
    }

    /// Restarts from `initial` (clamped into the bounds).
    pub fn reset(&mut self) {
        self.theta = clamp_box(
            &self.config.initial,
            &self.config.min,
            &self.config.max,
            &self.config.min,
        );
    }

    /// Overwrites the estimate, clamped into the bounds; a NaN component
    /// keeps its current value (infinities clamp to the bound).
    pub fn set_estimate(&mut self, theta: &SVector<T, N>) {
        self.theta = clamp_box(theta, &self.config.min, &self.config.max, &self.theta);
    }

    /// Replaces `Gamma` and keeps the estimate (bumpless retuning). Errors as
    /// for [`ProjectionConfig::gamma`]; on error nothing changes.
    pub fn set_gamma(&mut self, gamma: SMatrix<T, N, N>) -> Result<(), ConfigError> {
        let (gamma, diagonal) = check_gamma("gamma", &gamma)?;
        self.config.gamma = gamma;
        self.diagonal = diagonal;
        Ok(())
    }

    /// Replaces the whole configuration and keeps the estimate, clamped into
    /// the new bounds (`initial` is used only by [`Projection::reset`]). On
    /// error nothing changes.
    pub fn set_config(&mut self, config: ProjectionConfig<T, N>) -> Result<(), ConfigError> {
        let (config, diagonal) = Self::checked(config)?;
        self.theta = clamp_box(&self.theta, &config.min, &config.max, &config.min);
        self.config = config;
        self.diagonal = diagonal;
        Ok(())
    }
}

#[cfg(test)]
mod tests;
