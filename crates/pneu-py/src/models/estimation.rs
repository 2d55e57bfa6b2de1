//! Estimators as stateful objects: recursive least squares (SYNC
//! eq. 34-37, [`pneu_core::rls`]) and the projection adaptation law (SOFT
//! eq. 12-15, [`pneu_core::adapt`]), for 1 to [`MAX_PARAMS`]
//! parameters (the core types are const-generic; one variant per size).

use super::{vector, vector_any};
use crate::arrays::{f64_slice_finite, to_numpy};
use crate::errors::config_error_in;
use numpy::{PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pneu_core::adapt::{Projection as CoreProjection, ProjectionConfig};
use pneu_core::rls::{Rls as CoreRls, RlsConfig, SMatrix, SVector};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Most parameters of a Python RLS or projection object.
pub const MAX_PARAMS: usize = 6;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Rls>()?;
    m.add_class::<Projection>()?;
    Ok(())
}

/// A 2-D float64 array argument with `cols` columns, as row-major values
/// and the row count (`TypeError` for a non-real dtype, `ValueError` for
/// another shape).
pub(crate) fn f64_rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    cols: usize,
) -> PyResult<(Vec<f64>, usize)> {
    let py = obj.py();
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let dtype = a.dtype();
        if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
            return Err(PyTypeError::new_err(format!(
                "`{name}` must be a 2-D array of real numbers (float64), got an array of dtype {dtype}"
            )));
        }
    }
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let conv = np
        .getattr("ascontiguousarray")?
        .call((obj,), Some(&kwargs))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "`{name}` must be a 2-D array of real numbers (float64) ({e})"
            ))
        })?;
    let untyped = conv.cast::<PyUntypedArray>()?;
    let shape = untyped.shape().to_vec();
    if shape.len() != 2 || shape[1] != cols {
        let s: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
        return Err(PyValueError::new_err(format!(
            "`{name}` must have shape (k, {cols}), got ({})",
            s.join(", ")
        )));
    }
    let arr = conv.cast_into::<PyArray2<f64>>()?;
    let ro = arr
        .try_readonly()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let v = ro
        .as_slice()
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .to_vec();
    Ok((v, shape[0]))
}

/// A vector argument given as a scalar (repeated) or `n` entries.
fn vector_or_scalar(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let s = f64_slice_finite(obj, name)?;
    if s.len() == 1 {
        Ok(vec![s[0]; n])
    } else {
        vector(obj, name, n)
    }
}

fn rows_to_numpy(py: Python<'_>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'_, PyAny>> {
    let rows = v.len() / cols.max(1);
    Ok(to_numpy(py, v).reshape([rows, cols])?.into_any())
}

// ---------------------------------------------------------------------------
// RLS
// ---------------------------------------------------------------------------

macro_rules! sized {
    ($name:ident, $core:ident) => {
        #[derive(Clone)]
        enum $name {
            N1($core<f64, 1>),
            N2($core<f64, 2>),
            N3($core<f64, 3>),
            N4($core<f64, 4>),
            N5($core<f64, 5>),
            N6($core<f64, 6>),
        }
    };
}

sized!(RlsN, CoreRls);
sized!(ProjN, CoreProjection);

macro_rules! each {
    ($ty:ident, $m:expr, |$x:ident| $body:expr) => {
        match $m {
            $ty::N1($x) => $body,
            $ty::N2($x) => $body,
            $ty::N3($x) => $body,
            $ty::N4($x) => $body,
            $ty::N5($x) => $body,
            $ty::N6($x) => $body,
        }
    };
}

fn check_size(n: usize, name: &str) -> PyResult<usize> {
    if (1..=MAX_PARAMS).contains(&n) {
        Ok(n)
    } else {
        Err(PyValueError::new_err(format!(
            "`{name}` must have 1 to {MAX_PARAMS} entries, got {n}"
        )))
    }
}

fn sv<const N: usize>(v: &[f64]) -> SVector<f64, N> {
    SVector::from_fn(|i, _| v[i])
}

/// Recursive least squares with forgetting, covariance bound and
/// projection (SYNC eq. 34-37, correction C4: the prediction error
/// restored, the covariance bounded by `p_max`).
///
/// `theta0`, `theta_min`, `theta_max` (1 to 6 entries) fix the number of
/// parameters; `p0` is the initial covariance diagonal (scalar or vector),
/// `p_max` the bound on its trace (default: `tr P0`). The estimate never
/// leaves [theta_min, theta_max]. Bad values raise `pneu.ConfigError`
/// naming the field (`lambda_` is the field `lambda`).
///
/// Example: identify y = 2 x1 - x2.
///
/// >>> import numpy as np, pneu
/// >>> rls = pneu.Rls(theta0=[0.0, 0.0], theta_min=[-10, -10], theta_max=[10, 10], p0=1e6)
/// >>> phi = np.random.default_rng(1).normal(size=(200, 2))
/// >>> est = rls.run(phi, phi @ np.array([2.0, -1.0]))
/// >>> bool(np.allclose(est[-1], [2.0, -1.0], atol=1e-6))
/// True
#[pyclass(module = "pneu", name = "Rls")]
pub struct Rls {
    inner: RlsN,
    n: usize,
}

#[pymethods]
impl Rls {
    #[new]
    #[pyo3(signature = (theta0, theta_min, theta_max, *, p0 = None, p_max = None, lambda_ = 1.0,
                        alpha = 0.0, nu = 0.0, q = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        theta0: &Bound<'_, PyAny>,
        theta_min: &Bound<'_, PyAny>,
        theta_max: &Bound<'_, PyAny>,
        p0: Option<&Bound<'_, PyAny>>,
        p_max: Option<f64>,
        lambda_: f64,
        alpha: f64,
        nu: f64,
        q: f64,
    ) -> PyResult<Self> {
        let t0 = f64_slice_finite(theta0, "theta0")?.to_vec();
        let n = check_size(t0.len(), "theta0")?;
        let lo = vector(theta_min, "theta_min", n)?;
        let hi = vector(theta_max, "theta_max", n)?;
        let p0 = match p0 {
            Some(o) => vector_or_scalar(o, "p0", n)?,
            None => vec![1.0; n],
        };
        let p_max = p_max.unwrap_or_else(|| p0.iter().sum());
        fn make<const N: usize>(
            t0: &[f64],
            lo: &[f64],
            hi: &[f64],
            p0: &[f64],
            lambda: f64,
            alpha: f64,
            nu: f64,
            p_max: f64,
            q: f64,
        ) -> PyResult<CoreRls<f64, N>> {
            CoreRls::new(RlsConfig {
                lambda,
                alpha,
                nu,
                p0: sv(p0),
                p_max,
                q,
                theta_min: sv(lo),
                theta_max: sv(hi),
                theta0: sv(t0),
            })
            .map_err(|e| config_error_in(&e, ""))
        }
        macro_rules! mk {
            ($k:literal) => {
                make::<$k>(&t0, &lo, &hi, &p0, lambda_, alpha, nu, p_max, q)
            };
        }
        let inner = match n {
            1 => RlsN::N1(mk!(1)?),
            2 => RlsN::N2(mk!(2)?),
            3 => RlsN::N3(mk!(3)?),
            4 => RlsN::N4(mk!(4)?),
            5 => RlsN::N5(mk!(5)?),
            _ => RlsN::N6(mk!(6)?),
        };
        Ok(Self { inner, n })
    }

    /// Number of parameters.
    #[getter]
    fn n(&self) -> usize {
        self.n
    }

    /// The current estimate.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let v: Vec<f64> = each!(RlsN, &self.inner, |r| r
            .estimate()
            .iter()
            .copied()
            .collect());
        to_numpy(py, v).into_any()
    }

    /// The covariance P (n x n).
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: Vec<f64> = each!(RlsN, &self.inner, |r| {
            let p = r.covariance();
            (0..p.nrows())
                .flat_map(|i| (0..p.ncols()).map(move |j| p[(i, j)]))
                .collect()
        });
        rows_to_numpy(py, v, self.n)
    }

    /// Covariance resets so far.
    #[getter]
    fn resets(&self) -> u32 {
        each!(RlsN, &self.inner, |r| r.resets())
    }

    /// The prediction phi^T theta_hat.
    fn predict(&self, phi: &Bound<'_, PyAny>) -> PyResult<f64> {
        let p = vector(phi, "phi", self.n)?;
        Ok(each!(RlsN, &self.inner, |r| r.predict(&sv(&p))))
    }

    /// One discrete update with regressor `phi` and measurement `y`; returns
    /// a dict: `error` (a priori prediction error), `updated`,
    /// `forgetting`, `saturated`, `reset`, `active` (bounds hit), `estimate`.
    /// A NaN input is rejected (`updated = False`, state unchanged).
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        y: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = vector_any(phi, "phi", self.n)?;
        let d = PyDict::new(py);
        each!(RlsN, &mut self.inner, |r| {
            let s = r.update(&sv(&p), y);
            d.set_item("error", s.error)?;
            d.set_item("updated", s.updated)?;
            d.set_item("forgetting", s.forgetting)?;
            d.set_item("saturated", s.saturated)?;
            d.set_item("reset", s.reset)?;
            d.set_item("active", s.active.to_vec())?;
            d.set_item(
                "estimate",
                r.estimate().iter().copied().collect::<Vec<f64>>(),
            )?;
        });
        Ok(d)
    }

    /// One continuous-time update over the period `dt` [s] (SYNC
    /// eq. 35-37); the same dict as `update`.
    fn update_continuous<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        y: f64,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = vector_any(phi, "phi", self.n)?;
        let d = PyDict::new(py);
        each!(RlsN, &mut self.inner, |r| {
            let s = r.update_continuous(&sv(&p), y, dt);
            d.set_item("error", s.error)?;
            d.set_item("updated", s.updated)?;
            d.set_item("forgetting", s.forgetting)?;
            d.set_item("saturated", s.saturated)?;
            d.set_item("reset", s.reset)?;
            d.set_item("active", s.active.to_vec())?;
            d.set_item(
                "estimate",
                r.estimate().iter().copied().collect::<Vec<f64>>(),
            )?;
        });
        Ok(d)
    }

    /// Discrete updates over the rows of `phi` (shape (k, n)) and `y`
    /// (length k); returns the estimates after each row, shape (k, n). With
    /// `dt` the continuous-time form is used. GIL released.
    #[pyo3(signature = (phi, y, dt = None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        dt: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (rows, k) = f64_rows(phi, "phi", self.n)?;
        let ys = crate::arrays::f64_slice(y, "y")?;
        if ys.len() != k {
            return Err(PyValueError::new_err(format!(
                "`phi` has {k} rows but `y` has length {}",
                ys.len()
            )));
        }
        let ys: &[f64] = &ys;
        let n = self.n;
        let inner = &mut self.inner;
        let out = py.detach(|| {
            let mut out = Vec::with_capacity(k * n);
            each!(RlsN, inner, |r| {
                for (row, &yk) in rows.chunks_exact(n).zip(ys) {
                    let phi = sv(row);
                    match dt {
                        Some(dt) => r.update_continuous(&phi, yk, dt),
                        None => r.update(&phi, yk),
                    };
                    out.extend(r.estimate().iter().copied());
                }
            });
            out
        });
        rows_to_numpy(py, out, n)
    }

    /// Back to theta0 and P0.
    fn reset(&mut self) {
        each!(RlsN, &mut self.inner, |r| r.reset());
    }
}

// ---------------------------------------------------------------------------
// Projection
// ---------------------------------------------------------------------------

/// Projection-type adaptation theta_hat' = Proj(Gamma tau) (SOFT
/// eq. 12-15, SYNC eq. 20), discretised with the loop period so that
/// the estimate never leaves [min, max].
///
/// `gamma` is a scalar, a diagonal (1-D) or a full symmetric positive
/// definite matrix (2-D); `min`, `max`, `initial` have 1 to 6 entries.
///
/// Example: the estimate stops at its bound.
///
/// >>> import pneu
/// >>> p = pneu.Projection(gamma=1.0, min=[0.0], max=[1.0], initial=[0.5])
/// >>> est = p.run([[10.0]] * 10, dt=0.01)
/// >>> float(est[-1][0])
/// 1.0
#[pyclass(module = "pneu", name = "Projection")]
pub struct Projection {
    inner: ProjN,
    n: usize,
}

#[pymethods]
impl Projection {
    #[new]
    #[pyo3(signature = (gamma, min, max, initial))]
    fn new(
        gamma: &Bound<'_, PyAny>,
        min: &Bound<'_, PyAny>,
        max: &Bound<'_, PyAny>,
        initial: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        let lo = f64_slice_finite(min, "min")?.to_vec();
        let n = check_size(lo.len(), "min")?;
        let hi = vector(max, "max", n)?;
        let init = vector(initial, "initial", n)?;
        // Gamma: scalar, diagonal, or matrix.
        let g: Vec<f64> = match f64_rows(gamma, "gamma", n) {
            Ok((m, rows)) if rows == n => m,
            Ok((_, rows)) => {
                return Err(PyValueError::new_err(format!(
                    "`gamma` must be a scalar, {n} values or an ({n}, {n}) matrix, got {rows} rows"
                )))
            }
            Err(_) => {
                let diag = vector_or_scalar(gamma, "gamma", n)?;
                let mut m = vec![0.0; n * n];
                for i in 0..n {
                    m[i * n + i] = diag[i];
                }
                m
            }
        };
        let make = |n_: usize| -> PyResult<ProjN> {
            macro_rules! mk {
                ($k:literal) => {{
                    let cfg = ProjectionConfig::<f64, $k> {
                        gamma: SMatrix::from_fn(|i, j| g[i * $k + j]),
                        min: sv(&lo),
                        max: sv(&hi),
                        initial: sv(&init),
                    };
                    CoreProjection::new(cfg).map_err(|e| config_error_in(&e, ""))?
                }};
            }
            Ok(match n_ {
                1 => ProjN::N1(mk!(1)),
                2 => ProjN::N2(mk!(2)),
                3 => ProjN::N3(mk!(3)),
                4 => ProjN::N4(mk!(4)),
                5 => ProjN::N5(mk!(5)),
                _ => ProjN::N6(mk!(6)),
            })
        };
        Ok(Self { inner: make(n)?, n })
    }

    /// Number of parameters.
    #[getter]
    fn n(&self) -> usize {
        self.n
    }

    /// The current estimate.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        let v: Vec<f64> = each!(ProjN, &self.inner, |p| p
            .estimate()
            .iter()
            .copied()
            .collect());
        to_numpy(py, v).into_any()
    }

    /// One step of length `dt` [s] with the adaptation function `tau`;
    /// returns a dict: `estimate`, `rate` (projected Gamma tau), `active`
    /// (bounds that acted), `updated` (False: NaN tau or bad dt rejected).
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let t = vector_any(tau, "tau", self.n)?;
        let d = PyDict::new(py);
        each!(ProjN, &mut self.inner, |p| {
            let s = p.update(&sv(&t), dt);
            d.set_item("estimate", s.estimate.iter().copied().collect::<Vec<f64>>())?;
            d.set_item("rate", s.rate.iter().copied().collect::<Vec<f64>>())?;
            d.set_item("active", s.active.to_vec())?;
            d.set_item("updated", s.updated)?;
        });
        Ok(d)
    }

    /// Steps over the rows of `tau` (shape (k, n)) with period `dt`;
    /// returns the estimates after each step, shape (k, n). GIL released.
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (rows, k) = f64_rows(tau, "tau", self.n)?;
        let n = self.n;
        let inner = &mut self.inner;
        let out = py.detach(|| {
            let mut out = Vec::with_capacity(k * n);
            each!(ProjN, inner, |p| {
                for row in rows.chunks_exact(n) {
                    p.update(&sv(row), dt);
                    out.extend(p.estimate().iter().copied());
                }
            });
            out
        });
        rows_to_numpy(py, out, n)
    }

    /// Overwrites the estimate (clamped into the bounds).
    fn set_estimate(&mut self, theta: &Bound<'_, PyAny>) -> PyResult<()> {
        let t = vector(theta, "theta", self.n)?;
        each!(ProjN, &mut self.inner, |p| p.set_estimate(&sv(&t)));
        Ok(())
    }

    /// Back to `initial`.
    fn reset(&mut self) {
        each!(ProjN, &mut self.inner, |p| p.reset());
    }
}
