//! Recursive least squares with forgetting, normalisation, projection of the
//! estimate into bounds and a guarded covariance (SYNC eq. 34-37, with
//! correction C4).
//!
//! Model (SYNC eq. 34): `y = phi^T theta + noise`, `theta` in `R^N`, with `y`
//! and `phi` typically the outputs of the stable regressor filter (SYNC
//! step 3). The code is unit-agnostic: `P` has the units of
//! `theta theta^T / y^2` (discrete form) or `theta theta^T / (y^2 s)`
//! (continuous form). Two forms share one state (estimate `theta_hat`,
//! covariance `P`):
//!
//! - Discrete ([`Rls::update`]): with `e = y - phi^T theta_hat`, `g = P phi`,
//!   `s = phi^T P phi`, `m^2 = 1 + nu s`, forgetting factor `lambda` in (0, 1]:
//!
//!   ```text
//!   r      = lambda m^2 + s,    K = g / r
//!   theta+ = clamp(theta_hat + Proj(K e))
//!   P+     = f (P - g g^T / r) + q I,   f = min(1/lambda, (p_max - N q) / tr(P - g g^T / r))
//!   ```
//!
//!   Weighted least squares with exponential forgetting while neither the
//!   projection, the trace bound nor `q` acts.
//! - Continuous ([`Rls::update_continuous`], SYNC eq. 35-37 corrected):
//!   `theta_hat' = Proj(Gamma phi e / (1 + nu phi^T Gamma phi))`,
//!   `Gamma' = alpha Gamma - Gamma phi phi^T Gamma / (1 + nu phi^T Gamma phi)`,
//!   integrated exactly over a period with `phi`, `y` held: the discrete
//!   update with `lambda = e^(-alpha dt)`.
//!
//! Guards: `P` exactly symmetric (upper triangle mirrored); `tr P <= p_max` by
//! cutting the forgetting; `lambda_min(P) >= q` with the optional floor `q`;
//! per-step forgetting limited to `1/sqrt(eps)`; `P` reset to `diag(p0)` if
//! rounding ever makes it indefinite ([`Rls::resets`] counts it). The step
//! `K e` is projected with [`proj_gamma`] (`Gamma = P`), then clamped into
//! `[theta_min, theta_max]`; for no projection give wide (finite) bounds.
//!
//! Derivation (the least-squares equivalence, the exact integration of
//! eq. 35-37, the guards and their sources): docs/derivations.md, section
//! "SYNC: recursive least squares".

use crate::adapt::{check_box, clamp_box, proj_gamma};
use crate::error::{self, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::{clamp_or, Real};
// Re-exported: the vector and matrix types of this module's API.
pub use nalgebra::{SMatrix, SVector};

/// Configuration of a recursive least-squares estimator (SYNC eq. 34-37).
///
/// Plain data, validated by [`RlsConfig::validate`] and [`Rls::new`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsConfig<T: Real, const N: usize> {
    /// Forgetting factor of the discrete form [`Rls::update`], in (0, 1]
    /// (1: no forgetting). Memory about `1 / (1 - lambda)` samples.
    pub lambda: T,
    /// Forgetting rate `alpha` of the continuous form
    /// [`Rls::update_continuous`] (SYNC eq. 37), >= 0 [1/s].
    pub alpha: T,
    /// Normalisation `nu` >= 0 (SYNC eq. 36-37): samples are weighted by
    /// `1 / (1 + nu phi^T P phi)`. 0: plain least squares.
    pub nu: T,
    /// Diagonal of the initial covariance `P0` (each > 0). Large values mean
    /// a weak prior on `theta0`.
    pub p0: SVector<T, N>,
    /// Bound on the trace of `P` (> 0, at least `tr P0 = sum p0`): the
    /// forgetting is saturated so that `tr P <= p_max` (this bounds every
    /// eigenvalue).
    pub p_max: T,
    /// Covariance floor / random-walk intensity `q` >= 0: `q I` is added per
    /// discrete update, `q dt I` per continuous-time update (so [1/s] there).
    /// At most `p_max / (2 N)`. 0: pure least squares.
    pub q: T,
    /// Lower bounds of the estimate (finite).
    pub theta_min: SVector<T, N>,
    /// Upper bounds of the estimate (finite, `theta_min <= theta_max`).
    pub theta_max: SVector<T, N>,
    /// Initial estimate (finite; clamped into the bounds).
    pub theta0: SVector<T, N>,
}

impl<T: Real, const N: usize> RlsConfig<T, N> {
    /// Checks every field. Errors (field, kind): `"lambda"` not finite, not
    /// positive, or > 1 ([`ErrorKind::OutOfRange`]); `"alpha"`, `"nu"`, `"q"`
    /// not finite or negative; `"p0"` not finite or not positive; `"p_max"`
    /// not finite, not positive, or below `sum p0` (`OutOfRange`); `"q"` above
    /// `p_max / (2 N)` (`OutOfRange`); `"theta_min"`/`"theta_max"` not finite
    /// or reversed ([`ErrorKind::BoundsReversed`] on `"theta_min"`);
    /// `"theta0"` not finite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = error::Checks::new();
        c.positive("lambda", self.lambda);
        c.refuse(self.lambda > T::one(), "lambda", ErrorKind::OutOfRange);
        error::check_clauses!(c, self; non_negative: alpha, nu);
        let mut trace = T::zero();
        for x in self.p0.iter() {
            c.positive("p0", *x);
            trace += *x;
        }
        c.positive("p_max", self.p_max);
        c.refuse(trace > self.p_max, "p_max", ErrorKind::OutOfRange);
        c.non_negative("q", self.q);
        c.refuse(
            self.q * T::of(2.0 * N as f64) > self.p_max,
            "q",
            ErrorKind::OutOfRange,
        );
        c.record(check_box(
            "theta_min",
            &self.theta_min,
            "theta_max",
            &self.theta_max,
        ));
        for x in self.theta0.iter() {
            c.finite("theta0", *x);
        }
        c.done()
    }
}

/// What one RLS update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsStep<T: Real, const N: usize> {
    /// A priori prediction error `e = y - phi^T theta_hat` (0 when the input
    /// was rejected).
    pub error: T,
    /// False when the input was rejected (state unchanged) or the covariance
    /// was reset instead of updated.
    pub updated: bool,
    /// Factor `f` the covariance was multiplied by after the data step
    /// (`1/lambda`, or `e^(alpha dt)` in the continuous form, when the trace
    /// bound does not act; never more than `1/sqrt(eps)`; 1 when not
    /// updated).
    pub forgetting: T,
    /// The trace bound `p_max` cut the forgetting this step.
    pub saturated: bool,
    /// Rounding had destroyed positive definiteness and `P` was reset to
    /// `diag(p0)` (see the module docs).
    pub reset: bool,
    /// Per component: the bound of the estimate acted (projection or clamp).
    pub active: [bool; N],
}

/// Recursive least squares (discrete and continuous-time forms, SYNC
/// eq. 34-37) with guarded covariance and bounded estimate. See the module
/// docs for the equations and guards.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls<T: Real, const N: usize> {
    config: RlsConfig<T, N>,
    derived: Derived<T>,
    theta: SVector<T, N>,
    p: SMatrix<T, N, N>,
    resets: u32,
}

/// Per-sample constants computed once from the config.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived<T> {
    /// `max(lambda, lambda_floor)`.
    lambda: T,
    /// `1 / lambda` (of the floored value).
    inv_lambda: T,
    /// `sqrt(eps)`: least per-step forgetting factor.
    lambda_floor: T,
    /// `p_max / (2 N)`: largest floor injection per step.
    c_max: T,
}

impl<T: Real> Derived<T> {
    fn new<const N: usize>(c: &RlsConfig<T, N>) -> Self {
        let lambda_floor = T::default_epsilon().sqrt();
        let lambda = c.lambda.max(lambda_floor);
        Self {
            lambda,
            inv_lambda: T::one() / lambda,
            lambda_floor,
            c_max: c.p_max / T::of(2.0 * N as f64),
        }
    }
}

impl<T: Real, const N: usize> Rls<T, N> {
    /// Validates `config` and starts from `theta0` (clamped into the bounds)
    /// and `P = diag(p0)`.
    pub fn new(config: RlsConfig<T, N>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: RlsConfig<T, N>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            derived: Derived::new(&config),
            theta: clamp_box(
                &config.theta0,
                &config.theta_min,
                &config.theta_max,
                &config.theta_min,
            ),
            p: SMatrix::from_diagonal(&config.p0),
            resets: 0,
        }
    }

    /// One sample of the discrete form (see the module docs).
    ///
    /// Rejected, state unchanged, `updated == false`: any NaN or infinite
    /// `phi_j` or `y`, and inputs so large that the update overflows. A zero
    /// regressor is valid: no data step, only the (bounded) forgetting.
    pub fn update(&mut self, phi: &SVector<T, N>, y: T) -> RlsStep<T, N> {
        let d = self.derived;
        self.step(phi, y, d.lambda, d.inv_lambda, T::one(), self.config.q)
    }

    /// One loop period `dt` (s) of the continuous-time form, SYNC
    /// eq. 35-37 with the prediction error restored (see the module docs for
    /// the exact zero-order-hold discretisation).
    ///
    /// Rejected, state unchanged, `updated == false`: non-finite `phi_j` or
    /// `y`, `dt` NaN, infinite, zero or negative, and overflowing inputs. Any
    /// finite positive `dt` gives a stable step.
    pub fn update_continuous(&mut self, phi: &SVector<T, N>, y: T, dt: T) -> RlsStep<T, N> {
        if !(dt > T::zero() && dt.is_finite()) {
            return self.skipped();
        }
        let alpha = self.config.alpha;
        let (a, b) = if alpha == T::zero() {
            (T::one(), dt)
        } else {
            let x = alpha * dt;
            ((-x).exp(), -(-x).exp_m1() / alpha)
        };
        let a = a.max(self.derived.lambda_floor);
        let c = (self.config.q * dt).min(self.derived.c_max);
        self.step(phi, y, a, T::one() / a, T::one() / b, c)
    }

    fn skipped(&self) -> RlsStep<T, N> {
        RlsStep {
            error: T::zero(),
            updated: false,
            forgetting: T::one(),
            saturated: false,
            reset: false,
            active: [false; N],
        }
    }

    /// The common update: forgetting `lam` (per step, floored) and
    /// `f_max = 1/lam`, `inv_b` the inverse sample weight before
    /// normalisation, floor injection `c` (at most `p_max / (2N)`).
    fn step(
        &mut self,
        phi: &SVector<T, N>,
        y: T,
        lam: T,
        f_max: T,
        inv_b: T,
        c: T,
    ) -> RlsStep<T, N> {
        if !y.is_finite() || phi.iter().any(|x| !x.is_finite()) {
            return self.skipped();
        }
        let cfg = &self.config;
        let p = &self.p;
        // g = P phi, by columns (P is exactly symmetric).
        let mut g = SVector::<T, N>::zeros();
        for i in 0..N {
            let mut acc = T::zero();
            for k in 0..N {
                acc += p[(k, i)] * phi[k];
            }
            g.put(i, acc);
        }
        let s = phi.dot(&g);
        let e = y - phi.dot(&self.theta);
        if !(s.is_finite() && e.is_finite()) {
            // Overflow: the sample is unusable.
            return self.skipped();
        }
        if s < T::zero() {
            return self.reset_covariance(e);
        }
        let m2 = T::one() + cfg.nu * s;
        let r = lam * m2 * inv_b + s;
        // r >= s > 0 for phi != 0; r = 0 only for a zero regressor with a
        // zero weight factor; r = inf for a vanishing weight: no data step.
        let inv_r = if r > T::zero() {
            T::one() / r
        } else {
            T::zero()
        };
        let k = g * inv_r;

        // Data step on the upper triangle (|g_i k_j| <= |g|^2 / r <= p_max:
        // no overflow), then forgetting and floor, mirrored.
        let mut pn = SMatrix::<T, N, N>::zeros();
        let mut trace = T::zero();
        for j in 0..N {
            for i in 0..=j {
                pn.put((i, j), p[(i, j)] - g.at(i) * k.at(j));
            }
            trace += pn.at((j, j));
        }
        if trace <= T::zero() {
            return self.reset_covariance(e);
        }
        let budget = cfg.p_max - T::of(N as f64) * c;
        let saturated = f_max * trace > budget;
        let f = if saturated { budget / trace } else { f_max };
        for j in 0..N {
            for i in 0..j {
                let x = f * pn.at((i, j));
                pn.put((i, j), x);
                pn.put((j, i), x);
            }
            let d = f * pn.at((j, j)) + c;
            if d <= T::zero() {
                return self.reset_covariance(e);
            }
            pn.put((j, j), d);
        }

        // Estimate: least-squares step K e, projected (P metric) and clamped.
        let delta = k * e;
        let mut on_bound = false;
        for j in 0..N {
            on_bound |=
                self.theta.at(j) >= cfg.theta_max.at(j) || self.theta.at(j) <= cfg.theta_min.at(j);
        }
        let (v, mut active) = if on_bound {
            proj_gamma(&self.theta, &delta, p, &cfg.theta_min, &cfg.theta_max)
        } else {
            (delta, [false; N])
        };
        for j in 0..N {
            let x = self.theta.at(j) + v.at(j);
            let clamped = clamp_or(
                x,
                cfg.theta_min.at(j),
                cfg.theta_max.at(j),
                self.theta.at(j),
            );
            if let Some(slot) = active.get_mut(j) {
                *slot |= clamped != x;
            }
            self.theta.put(j, clamped);
        }
        self.p = pn;
        RlsStep {
            error: e,
            updated: true,
            forgetting: f,
            saturated,
            reset: false,
            active,
        }
    }

    fn reset_covariance(&mut self, e: T) -> RlsStep<T, N> {
        self.p = SMatrix::from_diagonal(&self.config.p0);
        self.resets = self.resets.saturating_add(1);
        RlsStep {
            error: e,
            updated: false,
            forgetting: T::one(),
            saturated: false,
            reset: true,
            active: [false; N],
        }
    }

    /// The prediction `phi^T theta_hat` (NaN/inf in `phi` propagate).
    pub fn predict(&self, phi: &SVector<T, N>) -> T {
        phi.dot(&self.theta)
    }

    /// The current estimate (inside `[theta_min, theta_max]`).
    pub fn estimate(&self) -> &SVector<T, N> {
        &self.theta
    }

    /// The current covariance `P` (the adaptation-rate matrix `Gamma_4` of
    /// SYNC eq. 37): symmetric, positive definite, `tr P <= p_max`.
    pub fn covariance(&self) -> &SMatrix<T, N, N> {
        &self.p
    }

    /// How many times the covariance was reset because rounding had destroyed
    /// its positive definiteness (saturating).
    pub fn resets(&self) -> u32 {
        self.resets
    }

    /// The validated configuration.
    pub fn config(&self) -> &RlsConfig<T, N> {
        &self.config
    }

    /// Restarts from `theta0` (clamped) and `diag(p0)`; clears the reset count.
    pub fn reset(&mut self) {
        *self = Self {
            config: self.config,
            derived: self.derived,
            theta: clamp_box(
                &self.config.theta0,
                &self.config.theta_min,
                &self.config.theta_max,
                &self.config.theta_min,
            ),
            p: SMatrix::from_diagonal(&self.config.p0),
            resets: 0,
        };
    }

    /// Replaces the configuration and keeps the state (bumpless retuning):
    /// the estimate is clamped into the new bounds and `P` scaled down if its
    /// trace exceeds the new `p_max`. On error nothing changes.
    pub fn set_config(&mut self, config: RlsConfig<T, N>) -> Result<(), ConfigError> {
        config.validate()?;
        self.theta = clamp_box(
            &self.theta,
            &config.theta_min,
            &config.theta_max,
            &config.theta_min,
        );
        let trace = self.p.trace();
        if trace > config.p_max {
            self.p *= config.p_max / trace;
        }
        self.config = config;
        self.derived = Derived::new(&config);
        Ok(())
    }
}

#[cfg(test)]
mod tests;
