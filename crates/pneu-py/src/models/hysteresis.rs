//! The Modified Prandtl-Ishlinskii hysteresis model of SOFT (eq. 5-9)
//! and its analytic inverse (eq. 25a-g, eq. 25d corrected), over arrays,
//! with the weight fit of [`pneu_core::hysteresis::fit_mpi_alternating`].
//!
//! The core types have the operator counts as const generics; Python
//! models of any size up to [`MAX_OPERATORS`] use the smallest of a few
//! capacities (4, 10, 16, 32 operators) and are padded exactly: an extra
//! play repeats the last threshold and state with weight 0, an extra
//! deadzone repeats the last threshold with weight 0. Such operators change
//! neither the output nor the inverse (their inverse weights are 0 and
//! their inverse thresholds repeat the last one), so the padded model is the
//! same map. In the fit, a padded operator has the same regressor as the last
//! real one, so its weight is folded back into it (only the sum is
//! identifiable); with the `"non_negative"` constraint and `lower > 0` this
//! keeps the last weight at least `lower` times (1 + the number of padded
//! operators) instead of `lower` (the default `"cumulative"` constraint has
//! no such effect).

use crate::arrays::{check_same_len, f64_slice, f64_slice_finite, to_numpy};
use crate::errors::{config_error_in, fit_error, fit_error_message};
use pneu_core::hysteresis::{
    fit_mpi_alternating, FitOptions, Mpi as CoreMpi, MpiInverse, MpiParams, WeightConstraint,
};
use pneu_core::rls::SVector;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Most play (and deadzone) operators of a Python MPI model.
pub const MAX_OPERATORS: usize = 32;

/// The model at one capacity: forward model, inverse model (its own state).
/// It lives inside the Python object (on the heap), so the size of the
/// largest variant costs nothing per call; boxing would add an indirection.
#[derive(Clone)]
#[allow(clippy::large_enum_variant)]
enum Model {
    C4(CoreMpi<f64, 4, 4>, MpiInverse<f64, 4, 4>),
    C10(CoreMpi<f64, 10, 10>, MpiInverse<f64, 10, 10>),
    C16(CoreMpi<f64, 16, 16>, MpiInverse<f64, 16, 16>),
    C32(CoreMpi<f64, 32, 32>, MpiInverse<f64, 32, 32>),
}

/// Runs `$body` with `$f` (forward) and `$i` (inverse) bound to the model of
/// whatever capacity `$m` holds.
macro_rules! dispatch {
    ($m:expr, |$f:ident, $i:ident| $body:expr) => {
        match $m {
            Model::C4($f, $i) => $body,
            Model::C10($f, $i) => $body,
            Model::C16($f, $i) => $body,
            Model::C32($f, $i) => $body,
        }
    };
}

/// Unpadded parameters as plain vectors.
#[derive(Clone, Debug)]
struct Params {
    r_h: Vec<f64>,
    w_h: Vec<f64>,
    y0: Vec<f64>,
    d: Vec<f64>,
    w_d: Vec<f64>,
}

fn pad<const C: usize>(v: &[f64], fill_last: bool) -> SVector<f64, C> {
    let last = *v.last().unwrap_or(&0.0);
    SVector::from_fn(|i, _| {
        if let Some(x) = v.get(i) {
            *x
        } else if fill_last {
            last
        } else {
            0.0
        }
    })
}

impl Params {
    fn padded<const C: usize>(&self) -> MpiParams<f64, C, C> {
        MpiParams {
            r_h: pad(&self.r_h, true),
            w_h: pad(&self.w_h, false),
            y0: pad(&self.y0, true),
            d: pad(&self.d, true),
            w_d: pad(&self.w_d, false),
        }
    }

    /// The unpadded parameters of a padded model with `n` plays and `m`
    /// deadzones, the weights of the padded operators folded into the last
    /// real one.
    fn unpad<const C: usize>(p: &MpiParams<f64, C, C>, n: usize, m: usize) -> Self {
        let fold = |w: &SVector<f64, C>, k: usize| {
            let mut v: Vec<f64> = w.iter().take(k).copied().collect();
            let extra: f64 = w.iter().skip(k).sum();
            if let Some(last) = v.last_mut() {
                *last += extra;
            }
            v
        };
        Self {
            r_h: p.r_h.iter().take(n).copied().collect(),
            w_h: fold(&p.w_h, n),
            y0: p.y0.iter().take(n).copied().collect(),
            d: p.d.iter().take(m).copied().collect(),
            w_d: fold(&p.w_d, m),
        }
    }

    fn capacity(&self) -> usize {
        let k = self.r_h.len().max(self.d.len());
        [4, 10, 16, 32]
            .into_iter()
            .find(|&c| c >= k)
            .unwrap_or(MAX_OPERATORS)
    }

    fn build(&self) -> Result<Model, pneu_core::ConfigError> {
        fn one<const C: usize>(
            p: &Params,
        ) -> Result<(CoreMpi<f64, C, C>, MpiInverse<f64, C, C>), pneu_core::ConfigError> {
            let f = CoreMpi::new(p.padded::<C>())?;
            let i = f.inverse();
            Ok((f, i))
        }
        Ok(match self.capacity() {
            4 => {
                let (f, i) = one::<4>(self)?;
                Model::C4(f, i)
            }
            10 => {
                let (f, i) = one::<10>(self)?;
                Model::C10(f, i)
            }
            16 => {
                let (f, i) = one::<16>(self)?;
                Model::C16(f, i)
            }
            _ => {
                let (f, i) = one::<32>(self)?;
                Model::C32(f, i)
            }
        })
    }
}

/// Checks an operator vector: 1..=MAX_OPERATORS finite entries.
fn operators(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let s = f64_slice_finite(obj, name)?;
    if s.is_empty() || s.len() > MAX_OPERATORS {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have 1 to {MAX_OPERATORS} entries, got {}",
            s.len()
        )));
    }
    Ok(s.to_vec())
}

/// Modified Prandtl-Ishlinskii hysteresis model (SOFT eq. 9a):
/// z = w_d^T D(w_h^T H_r[x], d), with play operators H (thresholds `r_h`,
/// weights `w_h`, initial states `y0`) and one-sided deadzones D (thresholds
/// `d`, weights `w_d`), and its analytic inverse (eq. 9b, 25a-g, with the
/// initial state of eq. 25d corrected).
///
/// Rules (else `pneu.ConfigError` naming the field): thresholds finite,
/// non-decreasing, starting at 0 (`r_h[0] == 0`, `d[0] == 0`); `w[0] > 0`
/// and every cumulative sum of the weights > 0 (the invertibility
/// condition; single weights may be negative); `y0` consistent with `r_h`.
/// At most 32 operators of each kind.
///
/// The object is stateful: `forward(x)` continues from the plays' current
/// state, `inverse(z)` from the inverse model's own state (both start at
/// `y0`; `reset()` returns both there). Non-finite samples give NaN and
/// leave the state untouched. The GIL is released during the loops.
///
/// Example (SOFT Table II, kPa -> deg):
///
/// >>> import numpy as np, pneu
/// >>> m = pneu.Mpi.table2()
/// >>> x = 40.0 + 30.0 * np.sin(np.linspace(0.0, 20.0, 2001))
/// >>> z = m.forward(x)
/// >>> bool(np.max(np.abs(m.inverse(z) - x)) < 1e-9)
/// True
#[pyclass(module = "pneu", name = "Mpi")]
pub struct Mpi {
    params: Params,
    model: Model,
}

impl Mpi {
    fn from_params(params: Params) -> PyResult<Self> {
        let model = params.build().map_err(|e| config_error_in(&e, ""))?;
        Ok(Self { params, model })
    }
}

impl Mpi {
    /// Runs `step` (the forward or inverse slice map) over the argument
    /// `obj` called `name`, GIL released; on an overflow (a finite input
    /// giving a non-finite output) the model is put back as it was and
    /// `ValueError` names the argument and the index.
    fn run_slice<'py>(
        &mut self,
        py: Python<'py>,
        obj: &Bound<'py, PyAny>,
        name: &str,
        step: impl Fn(&mut Model, &[f64], &mut [f64]) + Send + Sync,
    ) -> PyResult<Bound<'py, PyAny>> {
        let values = f64_slice(obj, name)?;
        let values: &[f64] = &values;
        let before = self.model.clone();
        let model = &mut self.model;
        let out = py.detach(|| {
            let mut out = vec![0.0; values.len()];
            step(model, values, &mut out);
            out
        });
        let overflow = values
            .iter()
            .zip(&out)
            .position(|(v, o)| v.is_finite() && !o.is_finite());
        if let Some(i) = overflow {
            self.model = before;
            return Err(PyValueError::new_err(format!(
                "`{name}` at index {i} ({:e}) overflows the model (its output is not finite): values this large are outside its range",
                values.get(i).copied().unwrap_or(f64::NAN)
            )));
        }
        Ok(to_numpy(py, out).into_any())
    }
}

fn to_vec(py: Python<'_>, v: &[f64]) -> Py<PyAny> {
    to_numpy(py, v.to_vec()).into_any().unbind()
}

#[pymethods]
impl Mpi {
    #[new]
    #[pyo3(signature = (r_h, w_h, d, w_d, *, y0 = None))]
    fn new(
        r_h: &Bound<'_, PyAny>,
        w_h: &Bound<'_, PyAny>,
        d: &Bound<'_, PyAny>,
        w_d: &Bound<'_, PyAny>,
        y0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let r_h = operators(r_h, "r_h")?;
        let w_h = operators(w_h, "w_h")?;
        check_same_len("r_h", &r_h, "w_h", &w_h)?;
        let d = operators(d, "d")?;
        let w_d = operators(w_d, "w_d")?;
        check_same_len("d", &d, "w_d", &w_d)?;
        let y0 = match y0 {
            Some(o) => {
                let y = operators(o, "y0")?;
                check_same_len("r_h", &r_h, "y0", &y)?;
                y
            }
            None => vec![0.0; r_h.len()],
        };
        Self::from_params(Params {
            r_h,
            w_h,
            y0,
            d,
            w_d,
        })
    }

    /// SOFT Table II (10 plays, 10 deadzones, at rest). `units =
    /// "kpa_deg"` (default): input gauge pressure in kPa, output rotation in
    /// degrees; `"si"`: Pa (gauge) -> rad.
    #[staticmethod]
    #[pyo3(signature = (units = "kpa_deg".to_owned()), text_signature = "(units='kpa_deg')")]
    fn table2(
        #[pyo3(from_py_with = crate::args::text_arg::units)] units: String,
    ) -> PyResult<Self> {
        let p = match units.as_str() {
            "kpa_deg" => MpiParams::<f64, 10, 10>::soft_table2_kpa_deg(),
            "si" => MpiParams::<f64, 10, 10>::soft_table2_si(),
            other => {
                return Err(PyValueError::new_err(format!(
                    "`units` must be \"kpa_deg\" or \"si\", got {other:?}"
                )))
            }
        };
        Self::from_params(Params::unpad(&p, 10, 10))
    }

    /// Play thresholds r_h (input units).
    #[getter]
    fn r_h(&self, py: Python<'_>) -> Py<PyAny> {
        to_vec(py, &self.params.r_h)
    }
    /// Play weights w_h.
    #[getter]
    fn w_h(&self, py: Python<'_>) -> Py<PyAny> {
        to_vec(py, &self.params.w_h)
    }
    /// Initial play states y0.
    #[getter]
    fn y0(&self, py: Python<'_>) -> Py<PyAny> {
        to_vec(py, &self.params.y0)
    }
    /// Deadzone thresholds d.
    #[getter]
    fn d(&self, py: Python<'_>) -> Py<PyAny> {
        to_vec(py, &self.params.d)
    }
    /// Deadzone weights w_d.
    #[getter]
    fn w_d(&self, py: Python<'_>) -> Py<PyAny> {
        to_vec(py, &self.params.w_d)
    }
    /// The current play states of the forward model.
    #[getter]
    fn state(&self, py: Python<'_>) -> Py<PyAny> {
        let n = self.params.r_h.len();
        let s: Vec<f64> = dispatch!(&self.model, |f, _i| f
            .state()
            .iter()
            .take(n)
            .copied()
            .collect());
        to_numpy(py, s).into_any().unbind()
    }

    /// The parameters as a dict of lists (`r_h`, `w_h`, `y0`, `d`, `w_d`).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("r_h", self.params.r_h.clone())?;
        d.set_item("w_h", self.params.w_h.clone())?;
        d.set_item("y0", self.params.y0.clone())?;
        d.set_item("d", self.params.d.clone())?;
        d.set_item("w_d", self.params.w_d.clone())?;
        Ok(d)
    }

    /// The inverse model's parameters (eq. 25a-g, 25d corrected for the
    /// initial state `y0`) as a dict of lists.
    fn inverse_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (n, m) = (self.params.r_h.len(), self.params.d.len());
        let ip = dispatch!(&self.model, |f, _i| {
            let p = f
                .params()
                .inverse_params()
                .map_err(|e| config_error_in(&e, ""))?;
            let take = |v: &[f64], k: usize| v.iter().take(k).copied().collect::<Vec<f64>>();
            (
                take(p.r_h.as_slice(), n),
                take(p.w_h.as_slice(), n),
                take(p.y0.as_slice(), n),
                take(p.d.as_slice(), m),
                take(p.w_d.as_slice(), m),
            )
        });
        let d = PyDict::new(py);
        d.set_item("r_h", ip.0)?;
        d.set_item("w_h", ip.1)?;
        d.set_item("y0", ip.2)?;
        d.set_item("d", ip.3)?;
        d.set_item("w_d", ip.4)?;
        Ok(d)
    }

    /// Runs the forward model over `x` (continuing from the current state);
    /// returns z. NaN / inf samples give NaN and leave the state as it was.
    /// A finite sample whose output overflows (|x| near the largest
    /// float64) raises `ValueError` naming `x` and the index, the state
    /// left as it was before the call.
    fn forward<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        super::exclusive(slf)?.run_slice(py, x, "x", |model, xs, out| {
            dispatch!(model, |f, _i| f.forward_slice(xs, out))
        })
    }

    /// Runs the inverse model over the desired outputs `z` (continuing from
    /// its current state); returns the inputs x with forward(x) == z. The
    /// same rules as `forward` (`ValueError` naming `z` for an overflow).
    fn inverse<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
        z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        super::exclusive(slf)?.run_slice(py, z, "z", |model, zs, out| {
            dispatch!(model, |_f, i| i.inverse_slice(zs, out))
        })
    }

    /// Returns the forward and the inverse model to the initial state y0.
    fn reset(&mut self) {
        dispatch!(&mut self.model, |f, i| {
            f.reset();
            *i = f.inverse();
        });
    }

    /// Restarts the inverse model at the forward model's current state (the
    /// corrected eq. 25d), so that it inverts the forward model's future
    /// outputs.
    fn sync_inverse(&mut self) {
        dispatch!(&mut self.model, |f, i| *i = f.inverse());
    }

    /// Fits all weights for the thresholds `r_h`, `d` (and initial state
    /// `y0`) to the time series (x, z) by alternating least squares
    /// (`rounds` passes; pneu_core::hysteresis::fit_mpi_alternating) and
    /// returns `(model, rmse)`, the best model and its output RMSE in z
    /// units. The start is the identity deadzone (w_d = [1, 0, ...]) unless
    /// `w_d` is given (start weights). `constraint`: `"cumulative"` (every
    /// cumulative weight >= `lower`, the invertibility region; default) or
    /// `"non_negative"` (every weight >= `lower`). `lower > 0` keeps every
    /// intermediate model invertible.
    ///
    /// Errors: `ValueError` (array arguments; `x`, `z` lengths),
    /// `pneu.ConfigError` (thresholds, options, `rounds`), `pneu.FitError`
    /// (no finite sample, singular or not converged).
    #[staticmethod]
    #[pyo3(
        signature = (x, z, r_h, d, *, w_d = None, y0 = None, rounds = 30,
                     constraint = "cumulative".to_owned(), lower = 1e-6, ridge = 0.0, max_iter = 200),
        text_signature = "(x, z, r_h, d, *, w_d=None, y0=None, rounds=30, constraint='cumulative', lower=1e-6, ridge=0.0, max_iter=200)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn fit(
        py: Python<'_>,
        x: &Bound<'_, PyAny>,
        z: &Bound<'_, PyAny>,
        r_h: &Bound<'_, PyAny>,
        d: &Bound<'_, PyAny>,
        w_d: Option<&Bound<'_, PyAny>>,
        y0: Option<&Bound<'_, PyAny>>,
        #[pyo3(from_py_with = crate::args::count_arg::rounds)] rounds: usize,
        #[pyo3(from_py_with = crate::args::text_arg::constraint)] constraint: String,
        #[pyo3(from_py_with = crate::args::real_arg::lower)] lower: f64,
        #[pyo3(from_py_with = crate::args::real_arg::ridge)] ridge: f64,
        #[pyo3(from_py_with = crate::args::count_arg::max_iter)] max_iter: usize,
    ) -> PyResult<(Self, f64)> {
        let xs = f64_slice(x, "x")?;
        let zs = f64_slice(z, "z")?;
        check_same_len("x", &xs, "z", &zs)?;
        let r_h = operators(r_h, "r_h")?;
        let d = operators(d, "d")?;
        let w_d = match w_d {
            Some(o) => {
                let w = operators(o, "w_d")?;
                check_same_len("d", &d, "w_d", &w)?;
                w
            }
            None => {
                // The identity deadzone: [1, 0, ...].
                (0..d.len())
                    .map(|k| if k == 0 { 1.0 } else { 0.0 })
                    .collect()
            }
        };
        let y0 = match y0 {
            Some(o) => {
                let y = operators(o, "y0")?;
                check_same_len("r_h", &r_h, "y0", &y)?;
                y
            }
            None => vec![0.0; r_h.len()],
        };
        let w_h: Vec<f64> = (0..r_h.len())
            .map(|k| if k == 0 { 1.0 } else { 0.0 })
            .collect();
        let constraint = match constraint.as_str() {
            "cumulative" => WeightConstraint::CumulativeNonNegative,
            "non_negative" => WeightConstraint::NonNegative,
            other => {
                return Err(PyValueError::new_err(format!(
                    "`constraint` must be \"cumulative\" or \"non_negative\", got {other:?}"
                )))
            }
        };
        let opts = FitOptions {
            constraint,
            lower,
            ridge,
            max_iter,
        };
        let start = Params {
            r_h,
            w_h,
            y0,
            d,
            w_d,
        };
        // The start model is checked first, so that a config error from
        // the fit itself is one of its iterates (below).
        start.build().map_err(|e| config_error_in(&e, ""))?;
        let (n, m) = (start.r_h.len(), start.d.len());
        let (xs, zs): (&[f64], &[f64]) = (&xs, &zs);
        fn run<const C: usize>(
            start: &Params,
            xs: &[f64],
            zs: &[f64],
            opts: &FitOptions<f64>,
            rounds: usize,
            n: usize,
            m: usize,
        ) -> Result<(Params, f64), pneu_core::hysteresis::FitError> {
            let fit = fit_mpi_alternating(xs, zs, &start.padded::<C>(), opts, rounds)?;
            Ok((Params::unpad(&fit.params, n, m), fit.rmse))
        }
        let cap = start.capacity();
        let result = py.detach(|| match cap {
            4 => run::<4>(&start, xs, zs, &opts, rounds, n, m),
            10 => run::<10>(&start, xs, zs, &opts, rounds, n, m),
            16 => run::<16>(&start, xs, zs, &opts, rounds, n, m),
            _ => run::<32>(&start, xs, zs, &opts, rounds, n, m),
        });
        // An iterate or the result that is not invertible (a weight rule
        // broken) comes from the bound `lower` (0 lets a cumulative weight
        // reach 0): named as such; other config errors are the options'.
        let is_weight = |field: &str| matches!(field, "w" | "w_h" | "w_d");
        let not_invertible = |e: &pneu_core::ConfigError| {
            fit_error_message(
                "not_invertible",
                format!(
                    "the fitted weights give a map that is not invertible (`{}`: {}); a `lower` > 0 keeps every cumulative weight positive, got lower = {lower}",
                    crate::errors::core_key(e),
                    e.kind.describe()
                ),
            )
        };
        let (params, rmse) = result.map_err(|e| match &e {
            pneu_core::hysteresis::FitError::Config(c) if is_weight(c.field) => not_invertible(c),
            _ => fit_error(&e),
        })?;
        let model = params.build().map_err(|e| not_invertible(&e))?;
        Ok((Self { params, model }, rmse))
    }

    fn __repr__(&self) -> String {
        format!(
            "Mpi(r_h={:?}, w_h={:?}, d={:?}, w_d={:?})",
            self.params.r_h, self.params.w_h, self.params.d, self.params.w_d
        )
    }
}
