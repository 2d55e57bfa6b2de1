//! Discontinuous projection parameter adaptation (seed 001 eq. 12-15, seed 000
//! eq. 20, 31 and 35).
//!
//! The adaptive robust controllers of the seeds estimate a parameter vector
//! `theta` known to lie in a box `Omega = {theta : min <= theta <= max}`
//! (seed 001 eq. 12) with the law
//!
//! ```text
//! theta_hat' = Proj_theta_hat(Gamma tau)            (seed 001 eq. 13)
//! ```
//!
//! where `tau` is the adaptation function supplied by the controller (for
//! example `tau = psi S`, seed 001 eq. 20a, or `z_2 / M`, seed 000 eq. 20),
//! `Gamma` the symmetric positive definite adaptation-rate matrix and `Proj`
//! the discontinuous projection (seed 001 eq. 14): a component sitting on a
//! bound and pushed outward gets a zero rate. The map guarantees
//! (seed 001 eq. 15)
//!
//! - (15a) `theta_hat` stays in `Omega`, and
//! - (15b) `theta_tilde^T [Gamma^-1 Proj(Gamma tau) - tau] <= 0` for every
//!   `tau` and every true `theta` in `Omega`, with
//!   `theta_tilde = theta_hat - theta`,
//!
//! which is what the Lyapunov proofs (seed 001 appendix C, eq. 28a) use.
//!
//! # Diagonal and full `Gamma`
//!
//! Eq. 14 applied component by component to `xi = Gamma tau` ([`proj`])
//! satisfies (15b) only for a **diagonal** `Gamma` (the case of both seeds,
//! seed 001 eq. 20b: `Gamma = diag(Gamma_1, Gamma_2)`). With a full `Gamma`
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
//! Units: those of `theta` (the seeds' `K_c1`, `K_c0`, `d_F0` in N,
//! `d_pa0` [Pa/s]); `Gamma tau` is in units of `theta` per second, `dt` in s.

use crate::error::{self, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::{clamp_or, Real};
// Re-exported: the vector and matrix types of this module's API.
pub use nalgebra::{SMatrix, SVector};

/// Configuration of a projection adaptation law (seed 001 eq. 12-14).
///
/// Plain data; validated by [`ProjectionConfig::validate`] and
/// [`Projection::new`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionConfig<T: Real, const N: usize> {
    /// Adaptation-rate matrix `Gamma` (seed 001 eq. 13): finite, symmetric
    /// (asymmetry up to a few ulps of its largest entry is accepted and
    /// removed) and positive definite. A diagonal matrix selects the eq. 14
    /// fast path. Units: (units of `theta`)^2 per (unit of `tau` x s).
    pub gamma: SMatrix<T, N, N>,
    /// Lower bounds `min_j` (seed 001 eq. 12, `gamma_min`): finite.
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
        check_gamma("gamma", &self.gamma)?;
        check_box("min", &self.min, "max", &self.max)?;
        for x in self.initial.iter() {
            error::finite("initial", *x)?;
        }
        Ok(())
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

/// The discontinuous projection of seed 001 eq. 14, applied componentwise to
/// a rate `xi` (normally `xi = Gamma tau`) at the estimate `theta_hat`:
/// `xi_j` is replaced by 0 when `theta_hat_j >= max_j` and `xi_j > 0`, or
/// `theta_hat_j <= min_j` and `xi_j < 0`. Returns the projected rate and
/// per-component flags telling which projections acted.
///
/// Satisfies seed 001 eq. 15b only when `Gamma` is diagonal; use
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
/// of seed 001 eq. 14 that keeps eq. 15b for a full symmetric positive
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
/// (seed 001 eq. 13-15, seed 000 eq. 20, 31, 35), discretised with the loop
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
        config.validate()?;
        let (gamma, diagonal) = check_gamma("gamma", &config.gamma)?;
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
mod tests {
    extern crate std;
    use super::*;
    use nalgebra::{Matrix3, Vector2, Vector3};
    use proptest::prelude::*;
    use std::vec::Vec;

    type V3 = Vector3<f64>;

    fn cfg3(gamma: Matrix3<f64>) -> ProjectionConfig<f64, 3> {
        ProjectionConfig {
            gamma,
            min: V3::new(-1.0, 0.0, 2.0),
            max: V3::new(1.0, 0.5, 5.0),
            initial: V3::new(0.0, 0.25, 3.0),
        }
    }

    fn spd(l: &[f64; 3], diag: &[f64; 3], scale: f64) -> Matrix3<f64> {
        let lm = Matrix3::new(diag[0], 0.0, 0.0, l[0], diag[1], 0.0, l[1], l[2], diag[2]);
        (lm * lm.transpose()) * scale
    }

    /// The seed 001 eq. 15b left-hand side.
    fn lhs_15b(theta_hat: &V3, theta: &V3, gamma: &Matrix3<f64>, tau: &V3, v: &V3) -> f64 {
        let gi = gamma.try_inverse().unwrap();
        (theta_hat - theta).dot(&(gi * v - tau))
    }

    /// Independent reference for `proj_gamma`: enumerate every active set of
    /// the constrained components, keep the primal-feasible candidates and
    /// return the one nearest to `xi` in the `Gamma^-1` metric.
    fn brute_cone(theta_hat: &V3, xi: &V3, gamma: &Matrix3<f64>, min: &V3, max: &V3) -> V3 {
        let gi = gamma.try_inverse().unwrap();
        let on: Vec<usize> = (0..3)
            .filter(|&j| theta_hat[j] >= max[j] || theta_hat[j] <= min[j])
            .collect();
        let mut best: Option<(f64, V3)> = None;
        for bits in 0u32..(1 << on.len()) {
            let a: Vec<usize> = on
                .iter()
                .enumerate()
                .filter(|(b, _)| bits >> b & 1 == 1)
                .map(|(_, &j)| j)
                .collect();
            let fixed_ok = on
                .iter()
                .all(|&j| !(theta_hat[j] >= max[j] && theta_hat[j] <= min[j]) || a.contains(&j));
            if !fixed_ok {
                continue;
            }
            let mut v = *xi;
            if !a.is_empty() {
                // Masked system: Gamma on A x A, identity elsewhere (nalgebra LU).
                let m = Matrix3::from_fn(|r, c| {
                    if a.contains(&r) && a.contains(&c) {
                        gamma[(r, c)]
                    } else if r == c {
                        1.0
                    } else {
                        0.0
                    }
                });
                let xa = V3::from_fn(|r, _| if a.contains(&r) { xi[r] } else { 0.0 });
                let mu = m.lu().solve(&xa).unwrap();
                v -= gamma * mu;
                for &j in &a {
                    v[j] = 0.0;
                }
            }
            let tol = 1e-9 * xi.amax().max(1e-300);
            let feasible = on.iter().all(|&j| {
                (theta_hat[j] < max[j] || v[j] <= tol) && (theta_hat[j] > min[j] || v[j] >= -tol)
            });
            if feasible {
                let d = v - xi;
                let obj = d.dot(&(gi * d));
                if best.is_none_or(|(o, _)| obj < o) {
                    best = Some((obj, v));
                }
            }
        }
        best.unwrap().1
    }

    #[test]
    fn validation_names_the_field() {
        let good = cfg3(Matrix3::from_diagonal(&V3::new(1.0, 2.0, 3.0)));
        assert!(Projection::new(good).is_ok());
        let e = |c: ProjectionConfig<f64, 3>| Projection::new(c).unwrap_err();

        let mut c = good;
        c.gamma[(0, 1)] = f64::NAN;
        assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotFinite));
        let mut c = good;
        c.gamma[(0, 1)] = 0.1; // asymmetric
        assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::OutOfRange));
        let mut c = good;
        c.gamma = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0); // symmetric, indefinite
        assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
        let mut c = good;
        c.gamma[(2, 2)] = 0.0;
        assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
        let mut c = good;
        c.gamma[(1, 1)] = -1.0;
        assert_eq!(e(c), ConfigError::new("gamma", ErrorKind::NotPositive));
        let mut c = good;
        c.min[1] = 0.6;
        assert_eq!(e(c), ConfigError::new("min", ErrorKind::BoundsReversed));
        let mut c = good;
        c.max[2] = f64::INFINITY;
        assert_eq!(e(c), ConfigError::new("max", ErrorKind::NotFinite));
        let mut c = good;
        c.min[0] = f64::NAN;
        assert_eq!(e(c), ConfigError::new("min", ErrorKind::NotFinite));
        let mut c = good;
        c.initial[0] = f64::NEG_INFINITY;
        assert_eq!(e(c), ConfigError::new("initial", ErrorKind::NotFinite));
        assert_eq!(good.validate(), Ok(()));

        // Equal bounds (a frozen component) and ulp-level asymmetry are fine.
        let mut c = good;
        c.min[1] = 0.5;
        c.gamma = Matrix3::new(2.0, 0.5, 0.0, 0.5 + 1e-16, 2.0, 0.0, 0.0, 0.0, 1.0);
        let p = Projection::new(c).unwrap();
        assert_eq!(p.config().gamma[(0, 1)], p.config().gamma[(1, 0)]);
    }

    #[test]
    fn initial_estimate_is_clamped() {
        let mut c = cfg3(Matrix3::identity());
        c.initial = V3::new(7.0, -3.0, 4.0);
        let mut p = Projection::new(c).unwrap();
        assert_eq!(*p.estimate(), V3::new(1.0, 0.0, 4.0));
        p.update(&V3::new(-1.0, 1.0, 1.0), 0.1);
        p.reset();
        assert_eq!(*p.estimate(), V3::new(1.0, 0.0, 4.0));
    }

    #[test]
    fn stops_at_the_bound_pushing_outward_and_leaves_pushing_inward() {
        for gamma in [
            Matrix3::from_diagonal(&V3::new(2.0, 1.0, 1.0)),
            spd(&[0.3, -0.2, 0.4], &[1.4, 1.0, 0.8], 1.0),
        ] {
            let mut p = Projection::new(cfg3(gamma)).unwrap();
            let tau = V3::new(1.0, 0.0, 0.0);
            let dt = 0.01;
            let mut reached = None;
            for k in 0..1000 {
                let s = p.update(&tau, dt);
                assert!(s.updated);
                assert!(s.estimate[0] <= 1.0);
                if s.estimate[0] == 1.0 && reached.is_none() {
                    reached = Some(k);
                }
                if let Some(k0) = reached {
                    if k > k0 {
                        // Sitting on the bound and pushed outward: the rate of
                        // the component is exactly zero and flagged.
                        assert_eq!(s.rate[0], 0.0);
                        assert!(s.active[0]);
                        assert_eq!(s.estimate[0], 1.0);
                    }
                }
            }
            let k0 = reached.expect("the bound is reached");
            assert!(k0 < 100, "{k0}");
            for j in 0..3 {
                assert!(
                    p.estimate()[j] >= p.config().min[j] && p.estimate()[j] <= p.config().max[j]
                );
            }
            // Reverse the push: the estimate leaves the bound on the next tick
            // with the plain law's rate (Gamma tau has a negative first
            // component for this tau and these Gammas).
            let before = *p.estimate();
            let tau = V3::new(-1.0, 0.0, 0.0);
            let s = p.update(&tau, dt);
            let xi = p.config().gamma * tau;
            assert!(s.estimate[0] < 1.0);
            assert!((s.estimate[0] - (before[0] + dt * xi[0])).abs() < 1e-15);
        }
    }

    #[test]
    fn frozen_component_never_moves() {
        let mut c = cfg3(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0));
        c.min[1] = 0.3;
        c.max[1] = 0.3;
        let mut p = Projection::new(c).unwrap();
        for k in 0..100 {
            let t = k as f64;
            p.update(&V3::new(t.sin(), (0.7 * t).cos() * 5.0, -1.0), 0.05);
            assert_eq!(p.estimate()[1], 0.3);
        }
    }

    #[test]
    fn invalid_input_leaves_the_estimate_unchanged() {
        let mut p =
            Projection::new(cfg3(Matrix3::from_diagonal(&V3::new(1e10, 1.0, 1.0)))).unwrap();
        p.update(&V3::new(0.1, 0.1, 0.1), 0.1);
        let before = *p.estimate();
        let ok = V3::new(1.0, -1.0, 0.5);
        let bad_taus = [
            V3::new(f64::NAN, 0.0, 0.0),
            V3::new(0.0, f64::INFINITY, 0.0),
            V3::new(0.0, 0.0, f64::NEG_INFINITY),
            V3::new(1e300, 0.0, 0.0), // Gamma tau overflows
        ];
        for tau in bad_taus {
            let s = p.update(&tau, 0.01);
            assert!(!s.updated);
            assert_eq!(s.estimate, before);
            assert_eq!(s.rate, V3::zeros());
            assert_eq!(s.active, [false; 3]);
        }
        for dt in [0.0, -0.01, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let s = p.update(&ok, dt);
            assert!(!s.updated);
            assert_eq!(*p.estimate(), before);
        }
        // Full Gamma: same behaviour.
        let mut p = Projection::new(cfg3(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0))).unwrap();
        let before = *p.estimate();
        assert!(!p.update(&V3::new(f64::NAN, 0.0, 0.0), 0.01).updated);
        assert!(!p.update(&ok, f64::NAN).updated);
        assert_eq!(*p.estimate(), before);
        // A huge but finite dt just drives the estimate to the bounds.
        let s = p.update(&ok, 1e300);
        assert!(s.updated);
        for j in 0..3 {
            assert!(s.estimate[j] >= p.config().min[j] && s.estimate[j] <= p.config().max[j]);
        }
    }

    #[test]
    fn set_gamma_keeps_the_estimate_and_rejects_bad_matrices() {
        let mut p = Projection::new(cfg3(Matrix3::identity())).unwrap();
        for _ in 0..10 {
            p.update(&V3::new(0.3, 0.2, 0.5), 0.1);
        }
        let before = *p.estimate();
        p.set_gamma(Matrix3::identity() * 5.0).unwrap();
        assert_eq!(*p.estimate(), before);
        let s = p.update(&V3::new(0.01, 0.0, 0.01), 0.1);
        assert!((s.estimate[0] - (before[0] + 0.1 * 5.0 * 0.01)).abs() < 1e-15);
        let before = *p.estimate();
        let g = p.config().gamma;
        assert_eq!(
            p.set_gamma(Matrix3::identity() * -1.0),
            Err(ConfigError::new("gamma", ErrorKind::NotPositive))
        );
        assert_eq!(p.config().gamma, g);
        assert_eq!(*p.estimate(), before);
        // Switching to a full Gamma also keeps the estimate.
        p.set_gamma(spd(&[0.5, 0.1, -0.3], &[1.0, 1.0, 1.0], 1.0))
            .unwrap();
        assert_eq!(*p.estimate(), before);

        // set_config clamps the kept estimate into the new bounds.
        let mut c = cfg3(Matrix3::identity());
        c.max[0] = before[0] - 0.1;
        p.set_config(c).unwrap();
        assert_eq!(p.estimate()[0], before[0] - 0.1);
        assert_eq!(p.estimate()[2], before[2]);
        // set_estimate clamps and ignores NaN components.
        p.set_estimate(&V3::new(f64::NAN, 9.0, -9.0));
        assert_eq!(*p.estimate(), V3::new(before[0] - 0.1, 0.5, 2.0));
    }

    #[test]
    fn componentwise_projection_breaks_15b_for_full_gamma() {
        // Component 0 sits on its upper bound; Gamma couples the components.
        let gamma = Matrix3::new(1.0, 0.9, 0.0, 0.9, 1.0, 0.0, 0.0, 0.0, 1.0);
        let (min, max) = (V3::new(-1.0, -1.0, -1.0), V3::new(1.0, 1.0, 1.0));
        let theta_hat = V3::new(1.0, 0.0, 0.0);
        let tau = V3::new(-1.0, 2.0, 0.0);
        let xi = gamma * tau; // (0.8, 1.1, 0): pushes component 0 outward
        let theta = V3::new(1.0, -1.0, 0.0); // a true parameter inside the box
        let (naive, _) = proj(&theta_hat, &xi, &min, &max);
        assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &naive) > 1.0);
        let (v, active) = proj_gamma(&theta_hat, &xi, &gamma, &min, &max);
        assert_eq!(active, [true, false, false]);
        // Closed form for one active bound: v = xi - Gamma e0 xi_0 / Gamma_00.
        assert!((v - V3::new(0.0, 1.1 - 0.9 * 0.8, 0.0)).amax() < 1e-15);
        assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &v) <= 1e-12);
    }

    #[test]
    fn adaptation_with_projection_converges_to_the_true_parameter() {
        // Gradient law tau = phi (y - phi^T theta_hat) on a persistently
        // exciting regressor: the estimate converges to the true parameter
        // inside the bounds, starting from a corner of the box.
        let theta = Vector2::new(0.57, 0.03);
        for gamma in [
            nalgebra::Matrix2::new(20.0, 0.0, 0.0, 20.0),
            nalgebra::Matrix2::new(20.0, 8.0, 8.0, 10.0),
        ] {
            let c = ProjectionConfig {
                gamma,
                min: Vector2::new(0.5661, 0.0073),
                max: Vector2::new(0.5750, 0.0684),
                initial: Vector2::new(0.0, 1.0),
            };
            let mut p = Projection::new(c).unwrap();
            let dt = 1e-3;
            for k in 0..60_000 {
                let t = k as f64 * dt;
                let phi = Vector2::new(1.0 + (3.0 * t).sin(), -1.0 + (5.0 * t).cos());
                let y = phi.dot(&theta);
                p.update(&(phi * (y - phi.dot(p.estimate()))), dt);
            }
            assert!((p.estimate() - theta).amax() < 1e-6, "{:?}", p.estimate());
        }
    }

    #[test]
    fn f32_instantiates_and_keeps_bounds() {
        let c = ProjectionConfig::<f32, 2>::diagonal(
            [10.0, 10.0],
            [0.5661, 0.0073],
            [0.5750, 0.0684],
            [0.57, 0.03],
        );
        let mut p = Projection::new(c).unwrap();
        for k in 0..10_000 {
            let t = k as f32 * 1e-3;
            let s = p.update(
                &nalgebra::Vector2::new(t.sin() * 50.0, t.cos() * 50.0),
                1e-3,
            );
            assert!(s.estimate[0] >= 0.5661 && s.estimate[0] <= 0.5750);
            assert!(s.estimate[1] >= 0.0073 && s.estimate[1] <= 0.0684);
        }
    }

    fn arb_gamma() -> impl Strategy<Value = Matrix3<f64>> {
        (
            prop::array::uniform3(-1.0..1.0f64),
            prop::array::uniform3(0.05..2.0f64),
            -3.0..3.0f64,
            any::<bool>(),
        )
            .prop_map(|(l, d, s, diag)| {
                let g = spd(&l, &d, 10f64.powf(s));
                if diag {
                    Matrix3::from_diagonal(&g.diagonal())
                } else {
                    g
                }
            })
    }

    /// An estimate in the box `cfg3` uses, with components snapped onto a
    /// bound (0: interior, 1: min, 2: max).
    fn snap(u: [f64; 3], which: [u8; 3]) -> V3 {
        let (min, max) = (V3::new(-1.0, 0.0, 2.0), V3::new(1.0, 0.5, 5.0));
        V3::from_fn(|j, _| match which[j] {
            1 => min[j],
            2 => max[j],
            _ => min[j] + u[j] * (max[j] - min[j]),
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2048))]

        /// The exits of `proj_gamma` (one dimension; a rate already in the
        /// cone) give the iteration's bits, on and off the bounds, for full
        /// and diagonal metrics, and with a fixed component (min == max).
        #[test]
        fn proj_gamma_shortcuts_give_the_iterations_bits(
            gamma in arb_gamma(),
            u in prop::array::uniform3(0.0..1.0f64),
            which in prop::array::uniform3(0u8..3),
            xi in prop::array::uniform3(prop_oneof![-1e3..1e3f64, Just(0.0), Just(-0.0)]),
            fixed in any::<bool>(),
            g1 in 1e-6..1e6f64,
        ) {
            let theta = snap(u, which);
            let (min, mut max) = (V3::new(-1.0, 0.0, 2.0), V3::new(1.0, 0.5, 5.0));
            if fixed {
                max[0] = min[0];
            }
            let theta = V3::from_fn(|j, _| theta[j].clamp(min[j], max[j]));
            let xi = V3::from(xi);
            let fast = proj_gamma_with(&theta, &xi, &gamma, &min, &max, true);
            let slow = proj_gamma_with(&theta, &xi, &gamma, &min, &max, false);
            prop_assert_eq!(fast.1, slow.1);
            for j in 0..3 {
                prop_assert_eq!(fast.0[j].to_bits(), slow.0[j].to_bits());
            }
            // N = 1: the componentwise projection.
            let one = |v: f64| SVector::<f64, 1>::from([v]);
            let (t1, x1, g) = (one(theta[0]), one(xi[0]), SMatrix::<f64, 1, 1>::new(g1));
            let fast = proj_gamma_with(&t1, &x1, &g, &one(min[0]), &one(max[0]), true);
            let slow = proj_gamma_with(&t1, &x1, &g, &one(min[0]), &one(max[0]), false);
            prop_assert_eq!(fast.1, slow.1);
            prop_assert_eq!(fast.0[0].to_bits(), slow.0[0].to_bits());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn estimate_never_leaves_the_bounds(
            gamma in arb_gamma(),
            taus in prop::collection::vec(prop::array::uniform3(-1e6..1e6f64), 1..40),
            log_dt in -6.0..6.0f64,
            u in prop::array::uniform3(0.0..1.0f64),
        ) {
            let mut c = cfg3(gamma);
            c.initial = snap(u, [0, 0, 0]);
            let mut p = Projection::new(c).unwrap();
            let dt = 10f64.powf(log_dt);
            for t in &taus {
                let s = p.update(&V3::from(*t), dt);
                prop_assert!(s.updated);
                for j in 0..3 {
                    prop_assert!(s.estimate[j] >= c.min[j] && s.estimate[j] <= c.max[j]);
                    // The projected rate lies in the tangent cone.
                    prop_assert!(!(s.estimate[j] == c.max[j] && s.rate[j] > 0.0 && !s.active[j]));
                }
            }
        }

        #[test]
        fn equals_the_plain_law_in_the_interior(
            gamma in arb_gamma(),
            tau in prop::array::uniform3(-1.0..1.0f64),
            u in prop::array::uniform3(0.05..0.95f64),
        ) {
            let mut c = cfg3(gamma);
            c.initial = snap(u, [0, 0, 0]);
            let mut p = Projection::new(c).unwrap();
            let tau = V3::from(tau);
            let xi = p.config().gamma * tau;
            // A period small enough that the step stays inside the box.
            let dt = 0.01 / xi.amax().max(1e-12);
            let before = *p.estimate();
            let s = p.update(&tau, dt);
            prop_assert_eq!(s.active, [false; 3]);
            for j in 0..3 {
                let plain = before[j] + dt * xi[j];
                prop_assert!((s.estimate[j] - plain).abs() <= 1e-14 * (1.0 + plain.abs()));
                prop_assert!((s.rate[j] - xi[j]).abs() <= 1e-14 * xi.amax());
            }
        }

        #[test]
        fn satisfies_seed_001_eq_15b(
            gamma in arb_gamma(),
            tau in prop::array::uniform3(-1e3..1e3f64),
            u in prop::array::uniform3(0.0..1.0f64),
            which in prop::array::uniform3(0u8..3),
            w in prop::array::uniform3(0.0..1.0f64),
        ) {
            let c = cfg3(gamma);
            let theta_hat = snap(u, which);
            let theta = snap(w, [0, 0, 0]);
            let tau = V3::from(tau);
            let xi = gamma * tau;
            let (v, _) = proj_gamma(&theta_hat, &xi, &gamma, &c.min, &c.max);
            // Bounds of the worst case in the true parameter: the corners.
            for corner in 0..8u8 {
                let t = V3::from_fn(|j, _| if corner >> j & 1 == 1 { c.max[j] } else { c.min[j] });
                let tol = 1e-9 * (1.0 + tau.amax()) * 10.0;
                prop_assert!(lhs_15b(&theta_hat, &t, &gamma, &tau, &v) <= tol);
            }
            prop_assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &v) <= 1e-8 * (1.0 + tau.amax()));
            // Same through the runtime path with a tiny dt.
            let mut cc = c;
            cc.initial = theta_hat;
            let mut p = Projection::new(cc).unwrap();
            let s = p.update(&tau, 1e-9);
            prop_assert!(lhs_15b(&theta_hat, &theta, &gamma, &tau, &s.rate) <= 1e-8 * (1.0 + tau.amax()));
        }

        #[test]
        fn proj_gamma_is_the_metric_projection(
            gamma in arb_gamma(),
            tau in prop::array::uniform3(-10.0..10.0f64),
            u in prop::array::uniform3(0.0..1.0f64),
            which in prop::array::uniform3(0u8..3),
        ) {
            let c = cfg3(gamma);
            let theta_hat = snap(u, which);
            let xi = gamma * V3::from(tau);
            let (v, active) = proj_gamma(&theta_hat, &xi, &gamma, &c.min, &c.max);
            let reference = brute_cone(&theta_hat, &xi, &gamma, &c.min, &c.max);
            prop_assert!((v - reference).amax() <= 1e-9 * (1.0 + xi.amax()), "{v:?} vs {reference:?}");
            // Exact cone membership and flags only on bounds.
            for j in 0..3 {
                prop_assert!(!(theta_hat[j] >= c.max[j] && v[j] > 0.0));
                prop_assert!(!(theta_hat[j] <= c.min[j] && v[j] < 0.0));
                prop_assert!(!active[j] || which[j] != 0);
            }
            // For a diagonal Gamma it is seed 001 eq. 14 exactly.
            if gamma.upper_triangle() == Matrix3::from_diagonal(&gamma.diagonal()) {
                let (v14, a14) = proj(&theta_hat, &xi, &c.min, &c.max);
                prop_assert_eq!(v, v14);
                prop_assert_eq!(active, a14);
            }
        }
    }
}
