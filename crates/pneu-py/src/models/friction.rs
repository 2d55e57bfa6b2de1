//! Friction over arrays: the Stribeck + tanh law of SYNC eq. 2 with the
//! even exponent of correction C2 ([`pneu_core::friction::Stribeck`]).

use super::{py_methods, set_fields};
use crate::errors::config_error_in;
use pneu_core::friction::{Stribeck as CoreStribeck, StribeckConfig};
use pyo3::prelude::*;
use pyo3::types::PyDict;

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

py_methods! {
    impl Stribeck {
        /// The parameters as a dict (`f_d`, `f_s`, `v_s`, `eta`, `f_v`).
        fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            set_fields!(d, self.law.config(), [f_d, f_s, v_s, eta, f_v]);
            Ok(d)
        }

        fn __repr__(&self) -> String {
            let c = self.law.config();
            format!(
                "Stribeck(f_d={}, f_s={}, v_s={}, eta={}, f_v={})",
                c.f_d, c.f_s, c.v_s, c.eta, c.f_v
            )
        }
    }
    new(f_d, f_s, v_s, eta, f_v) => Self::build(StribeckConfig { f_d, f_s, v_s, eta, f_v });
    presets(StribeckConfig<f64>) {
        /// The reference-cylinder benchmark (docs/reference-cylinder.md): (20 + 10 exp(-(v/0.01)^2)) tanh(v/1e-3) + 50 v.
        reference_cylinder,
    }
    getters(law) {
        /// Coulomb friction f_d [N].
        f_d,
        /// Static friction f_s [N].
        f_s,
        /// Stribeck velocity v_s [m/s].
        v_s,
        /// tanh smoothing velocity eta [m/s].
        eta,
        /// Viscous coefficient f_v [N s/m].
        f_v,
    }
    map {
        /// Friction force F(v) [N] at the velocities `v` [m/s] (NaN gives NaN).
        fn force(v) law => law.force(v);
    }
}
