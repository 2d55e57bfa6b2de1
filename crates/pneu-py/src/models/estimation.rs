//! Estimators as stateful objects: recursive least squares (SYNC
//! eq. 34-37, [`pneu_core::rls`]) and the projection adaptation law (SOFT
//! eq. 12-15, [`pneu_core::adapt`]), for 1 to [`MAX_PARAMS`]
//! parameters (the core types are const-generic; one variant per size).

use super::{vector, vector_any};
use crate::arrays::{f64_slice_finite, to_numpy};
use crate::errors::config_error_in;
use numpy::{PyArray2, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pneu_core::adapt::{Projection as CoreProjection, ProjectionConfig};
use pneu_core::rls::{Rls as CoreRls, RlsConfig, SMatrix, SVector};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Most parameters of a Python RLS or projection object.
pub const MAX_PARAMS: usize = 6;

/// A 2-D float64 array argument with `cols` columns, as row-major values
/// and the row count (`TypeError` for a non-real dtype, `ValueError` for
/// another shape).
pub(crate) fn f64_rows(
    obj: &Bound<'_, PyAny>,
    name: &str,
    cols: usize,
) -> PyResult<(Vec<f64>, usize)> {
    let py = obj.py();
    // The dtype numpy infers (lists of complex numbers or strings refused,
    // not cast), as for 1-D arguments.
    let given = crate::arrays::real_array(obj, name)?;
    let np = py.import("numpy")?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let conv = np
        .getattr("ascontiguousarray")?
        .call((&given,), Some(&kwargs))
        .map_err(|e| {
            PyTypeError::new_err(format!(
                "`{name}` must be a 2-D array of real numbers (float64) ({e})"
            ))
        })?;
    let untyped = conv.cast::<PyUntypedArray>()?;
    let shape = untyped.shape().to_vec();
    let [rows, c] = shape.as_slice() else {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have shape (k, {cols}), got {} dimensions",
            shape.len()
        )));
    };
    if *c != cols {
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
    Ok((v, *rows))
}

/// A vector argument given as a scalar (repeated) or `n` entries.
fn vector_or_scalar(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<Vec<f64>> {
    let s = f64_slice_finite(obj, name)?;
    match *s {
        [x] => Ok(vec![x; n]),
        _ => vector(obj, name, n),
    }
}

fn rows_to_numpy(py: Python<'_>, v: Vec<f64>, cols: usize) -> PyResult<Bound<'_, PyAny>> {
    let rows = v.len() / cols.max(1);
    Ok(to_numpy(py, v).reshape([rows, cols])?.into_any())
}

// ---------------------------------------------------------------------------
// RLS
// ---------------------------------------------------------------------------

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

/// One variant per size of the const-generic core type, with the
/// estimate as a `Vec`.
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

        impl $name {
            fn estimate(&self) -> Vec<f64> {
                each!($name, self, |x| x.estimate().iter().copied().collect())
            }
        }
    };
}

sized!(RlsN, CoreRls);
sized!(ProjN, CoreProjection);

/// `$ty::N<n>($make!(n))` for a size `n` in 1..=6 (checked before).
macro_rules! by_size {
    ($ty:ident, $n:expr, $make:ident) => {
        match $n {
            1 => $ty::N1($make!(1)),
            2 => $ty::N2($make!(2)),
            3 => $ty::N3($make!(3)),
            4 => $ty::N4($make!(4)),
            5 => $ty::N5($make!(5)),
            _ => $ty::N6($make!(6)),
        }
    };
}

/// The `#[pymethods]` block of an estimator class (fields `inner`, a sized
/// enum, and `n`, its size): the items given, then the getters `n` and
/// `estimate` (pyo3 reads the block before macros inside it expand).
macro_rules! estimator_methods {
    (impl $ty:ident { $($item:tt)* }) => {
        #[pymethods]
        impl $ty {
            $($item)*

            /// Number of parameters.
            #[getter]
            fn n(&self) -> usize {
                self.n
            }

            /// The current estimate.
            #[getter]
            fn estimate<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
                to_numpy(py, self.inner.estimate()).into_any()
            }
        }
    };
}

/// The estimates after each of `k` steps as a (k, n) array: `steps` pushes
/// `n` values per step into the vector it is given, with the GIL released.
fn estimates_per_step<'py>(
    py: Python<'py>,
    k: usize,
    n: usize,
    steps: impl FnOnce(&mut Vec<f64>) + Send,
) -> PyResult<Bound<'py, PyAny>> {
    let out = py.detach(|| {
        let mut out = Vec::with_capacity(k * n);
        steps(&mut out);
        out
    });
    rows_to_numpy(py, out, n)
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
    SVector::from_fn(|i, _| v.get(i).copied().unwrap_or(0.0))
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

estimator_methods! {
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
        #[pyo3(from_py_with = crate::args::opt_real_arg::p_max)] p_max: Option<f64>,
        #[pyo3(from_py_with = crate::args::real_arg::lambda_)] lambda_: f64,
        #[pyo3(from_py_with = crate::args::real_arg::alpha)] alpha: f64,
        #[pyo3(from_py_with = crate::args::real_arg::nu)] nu: f64,
        #[pyo3(from_py_with = crate::args::real_arg::q)] q: f64,
    ) -> PyResult<Self> {
        let t0 = f64_slice_finite(theta0, "theta0")?.to_vec();
        let n = check_size(t0.len(), "theta0")?;
        let lo = vector(theta_min, "theta_min", n)?;
        let hi = vector(theta_max, "theta_max", n)?;
        let p0 = match p0 {
            Some(o) => vector_or_scalar(o, "p0", n)?,
            None => vec![1.0; n],
        };
        let p_max = match p_max {
            Some(p) => p,
            None => {
                let trace: f64 = p0.iter().sum();
                if !trace.is_finite() {
                    return Err(PyValueError::new_err(format!(
                        "`p0` sums to {trace} (the default `p_max` is its trace, tr P0): give `p0` entries whose sum is finite, or `p_max`"
                    )));
                }
                trace
            }
        };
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
                make::<$k>(&t0, &lo, &hi, &p0, lambda_, alpha, nu, p_max, q)?
            };
        }
        Ok(Self {
            inner: by_size!(RlsN, n, mk),
            n,
        })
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
        #[pyo3(from_py_with = crate::args::real_arg::y)] y: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.step(py, phi, y, None)
    }

    /// One continuous-time update over the period `dt` [s] (SYNC
    /// eq. 35-37); the same dict as `update`.
    fn update_continuous<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::args::real_arg::y)] y: f64,
        #[pyo3(from_py_with = crate::args::real_arg::dt)] dt: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.step(py, phi, y, Some(dt))
    }

    /// Discrete updates over the rows of `phi` (shape (k, n)) and `y`
    /// (length k); returns the estimates after each row, shape (k, n). With
    /// `dt` the continuous-time form is used. GIL released.
    #[pyo3(signature = (phi, y, dt = None))]
    fn run<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        y: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::args::opt_real_arg::dt)] dt: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut this = super::exclusive(slf)?;
        let (rows, k) = f64_rows(phi, "phi", this.n)?;
        let ys = crate::arrays::f64_slice(y, "y")?;
        if ys.len() != k {
            return Err(PyValueError::new_err(format!(
                "`phi` has {k} rows but `y` has length {}",
                ys.len()
            )));
        }
        let ys: &[f64] = &ys;
        let n = this.n;
        let inner = &mut this.inner;
        estimates_per_step(py, k, n, |out| {
            each!(RlsN, inner, |r| {
                for (row, &yk) in rows.chunks_exact(n).zip(ys) {
                    let phi = sv(row);
                    match dt {
                        Some(dt) => r.update_continuous(&phi, yk, dt),
                        None => r.update(&phi, yk),
                    };
                    out.extend(r.estimate().iter().copied());
                }
            })
        })
    }

    /// Back to theta0 and P0.
    fn reset(&mut self) {
        each!(RlsN, &mut self.inner, |r| r.reset());
    }
}
}

impl Rls {
    /// One update (discrete, or continuous-time over `dt`) as the dict of
    /// `update`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        phi: &Bound<'py, PyAny>,
        y: f64,
        dt: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let p = vector_any(phi, "phi", self.n)?;
        let d = PyDict::new(py);
        each!(RlsN, &mut self.inner, |r| {
            let s = match dt {
                Some(dt) => r.update_continuous(&sv(&p), y, dt),
                None => r.update(&sv(&p), y),
            };
            d.set_item("error", s.error)?;
            d.set_item("updated", s.updated)?;
            d.set_item("forgetting", s.forgetting)?;
            d.set_item("saturated", s.saturated)?;
            d.set_item("reset", s.reset)?;
            d.set_item("active", s.active.to_vec())?;
        });
        d.set_item("estimate", self.inner.estimate())?;
        Ok(d)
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

estimator_methods! {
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
                (0..n * n)
                    .map(|k| {
                        if k % n == k / n {
                            diag.get(k / n).copied().unwrap_or(0.0)
                        } else {
                            0.0
                        }
                    })
                    .collect()
            }
        };
        macro_rules! mk {
            ($k:literal) => {{
                let cfg = ProjectionConfig::<f64, $k> {
                    gamma: SMatrix::from_fn(|i, j| g.get(i * $k + j).copied().unwrap_or(0.0)),
                    min: sv(&lo),
                    max: sv(&hi),
                    initial: sv(&init),
                };
                CoreProjection::new(cfg).map_err(|e| config_error_in(&e, ""))?
            }};
        }
        Ok(Self {
            inner: by_size!(ProjN, n, mk),
            n,
        })
    }

    /// One step of length `dt` [s] with the adaptation function `tau`;
    /// returns a dict: `estimate`, `rate` (projected Gamma tau), `active`
    /// (bounds that acted), `updated` (False: NaN tau or bad dt rejected).
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::args::real_arg::dt)] dt: f64,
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
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        tau: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = crate::args::real_arg::dt)] dt: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let mut this = super::exclusive(slf)?;
        let (rows, k) = f64_rows(tau, "tau", this.n)?;
        let n = this.n;
        let inner = &mut this.inner;
        estimates_per_step(py, k, n, |out| {
            each!(ProjN, inner, |p| {
                for row in rows.chunks_exact(n) {
                    p.update(&sv(row), dt);
                    out.extend(p.estimate().iter().copied());
                }
            })
        })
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
}
