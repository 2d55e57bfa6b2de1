//! Friction over arrays: the Stribeck + tanh law of SYNC eq. 2 with the
//! even exponent of correction C2 ([`pneu_core::friction::Stribeck`]).

use super::map;
use crate::errors::config_error_in;
use pneu_core::friction::{Stribeck as CoreStribeck, StribeckConfig};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Stribeck>()?;
    Ok(())
}

/// Stribeck friction (SYNC eq. 2, correction C2: the exponent is squared so
/// the law is odd in v):
/// F(v) = [f_d + (f_s - f_d) exp(-(v/v_s)^2)] tanh(v/eta) + f_v v.
///
/// Units: f_d, f_s in N, v_s and eta in m/s, f_v in N s/m. Rules: f_d >= 0,
/// f_s >= f_d, v_s > 0, eta > 0, f_v >= 0 (else `pneu.ConfigError` naming
/// the field).
///
/// Example:
///
/// >>> import numpy as np, pneu
/// >>> s = pneu.Stribeck.reference_cylinder()
/// >>> f = s.force(np.array([-0.1, 0.0, 0.1]))
/// >>> bool(f[0] == -f[2] and f[1] == 0.0)
/// True
#[pyclass(module = "pneu", name = "Stribeck", frozen)]
pub struct Stribeck {
    pub(crate) law: CoreStribeck<f64>,
}

impl Stribeck {
    pub(crate) fn build(cfg: StribeckConfig<f64>) -> PyResult<Self> {
        Ok(Self {
            law: CoreStribeck::new(cfg).map_err(|e| config_error_in(&e, ""))?,
        })
    }
}

#[pymethods]
impl Stribeck {
    #[new]
    #[pyo3(signature = (f_d, f_s, v_s, eta, f_v))]
    fn new(f_d: f64, f_s: f64, v_s: f64, eta: f64, f_v: f64) -> PyResult<Self> {
        Self::build(StribeckConfig {
            f_d,
            f_s,
            v_s,
            eta,
            f_v,
        })
    }

    /// The reference-cylinder benchmark (docs/reference-cylinder.md): (20 + 10 exp(-(v/0.01)^2)) tanh(v/1e-3) + 50 v.
    #[staticmethod]
    fn reference_cylinder() -> PyResult<Self> {
        Self::build(StribeckConfig::reference_cylinder())
    }

    /// Friction force F(v) [N] at the velocities `v` [m/s] (NaN gives NaN).
    fn force<'py>(&self, py: Python<'py>, v: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(v, "v")], move |[v]| law.force(v))
    }

    /// The parameters as a dict (`f_d`, `f_s`, `v_s`, `eta`, `f_v`).
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.law.config();
        let d = PyDict::new(py);
        d.set_item("f_d", c.f_d)?;
        d.set_item("f_s", c.f_s)?;
        d.set_item("v_s", c.v_s)?;
        d.set_item("eta", c.eta)?;
        d.set_item("f_v", c.f_v)?;
        Ok(d)
    }

    /// Coulomb friction f_d [N].
    #[getter]
    fn f_d(&self) -> f64 {
        self.law.config().f_d
    }
    /// Static friction f_s [N].
    #[getter]
    fn f_s(&self) -> f64 {
        self.law.config().f_s
    }
    /// Stribeck velocity v_s [m/s].
    #[getter]
    fn v_s(&self) -> f64 {
        self.law.config().v_s
    }
    /// tanh smoothing velocity eta [m/s].
    #[getter]
    fn eta(&self) -> f64 {
        self.law.config().eta
    }
    /// Viscous coefficient f_v [N s/m].
    #[getter]
    fn f_v(&self) -> f64 {
        self.law.config().f_v
    }

    fn __repr__(&self) -> String {
        let c = self.law.config();
        format!(
            "Stribeck(f_d={}, f_s={}, v_s={}, eta={}, f_v={})",
            c.f_d, c.f_s, c.v_s, c.eta, c.f_v
        )
    }
}
