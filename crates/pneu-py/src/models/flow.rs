//! Gas flow laws over arrays: ISO 6358 (SOFT eq. 1) and the orifice law
//! of SYNC eq. 5-6 ([`pneu_core::flow`]).

use super::map;
use crate::errors::config_error_in;
use pneu_core::flow::{Iso6358 as CoreIso, Iso6358Config, Orifice as CoreOrifice, OrificeConfig};
use pyo3::prelude::*;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Iso6358>()?;
    m.add_class::<Orifice>()?;
    Ok(())
}

/// ISO 6358 flow law (SOFT eq. 1): q = C rho0 sqrt(T0/T) p_up f(p_down/p_up).
///
/// `f = 1` for ratios up to the critical ratio `b` (choked), the ISO 6358
/// ellipse `sqrt(1 - ((r - b)/(1 - b))^2)` (exponent `m`, 0.5 classic) up to
/// `laminar_ratio`, and a linear (laminar) branch to 0 at `r = 1`.
/// Units: conductance in m^3/(s Pa) (1 l/(s bar) = 1e-8), pressures in Pa
/// absolute, temperatures in K, density in kg/m^3, flows in kg/s.
///
/// Array arguments broadcast (length 1 or n); scalars give a float. NaN in
/// any argument gives NaN in that sample.
///
/// Example:
///
/// >>> import numpy as np, pneu
/// >>> law = pneu.Iso6358(conductance=1e-8, b=0.3)
/// >>> q = law.mass_flow(np.array([6e5, 3e5]), 1.013e5)
/// >>> bool(abs(q[0] - 1e-8 * 1.185 * 6e5) < 1e-12)   # choked
/// True
#[pyclass(module = "pneu", name = "Iso6358", frozen)]
pub struct Iso6358 {
    law: CoreIso<f64>,
}

#[pymethods]
impl Iso6358 {
    #[new]
    #[pyo3(signature = (conductance, b, *, m = 0.5, laminar_ratio = 1.0, t_ref = 293.15, rho_ref = 1.185))]
    fn new(
        conductance: f64,
        b: f64,
        m: f64,
        laminar_ratio: f64,
        t_ref: f64,
        rho_ref: f64,
    ) -> PyResult<Self> {
        let cfg = Iso6358Config {
            conductance,
            b,
            m,
            laminar_ratio,
            t_ref,
            rho_ref,
        };
        Ok(Self {
            law: CoreIso::new(cfg).map_err(|e| config_error_in(&e, ""))?,
        })
    }

    /// Sonic conductance C [m^3/(s Pa)].
    #[getter]
    fn conductance(&self) -> f64 {
        self.law.config().conductance
    }
    /// Critical pressure ratio b.
    #[getter]
    fn b(&self) -> f64 {
        self.law.config().b
    }
    /// Subsonic exponent m.
    #[getter]
    fn m(&self) -> f64 {
        self.law.config().m
    }
    /// Start of the laminar region (1 = none).
    #[getter]
    fn laminar_ratio(&self) -> f64 {
        self.law.config().laminar_ratio
    }
    /// Reference temperature T0 [K].
    #[getter]
    fn t_ref(&self) -> f64 {
        self.law.config().t_ref
    }
    /// Reference density rho0 [kg/m^3].
    #[getter]
    fn rho_ref(&self) -> f64 {
        self.law.config().rho_ref
    }

    /// The normalised flow function f(r) of the pressure ratio r = p_down/p_up.
    fn flow_function<'py>(
        &self,
        py: Python<'py>,
        ratio: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(ratio, "ratio")], move |[r]| law.flow_function(r))
    }

    /// One-directional mass flow [kg/s] from p_up to p_down (0 when
    /// p_down >= p_up) at the upstream temperature `temp` [K].
    #[pyo3(signature = (p_up, p_down, temp = 293.15))]
    fn mass_flow<'py>(
        &self,
        py: Python<'py>,
        p_up: &Bound<'py, PyAny>,
        p_down: &Bound<'py, PyAny>,
        temp: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(p_up, "p_up"), (p_down, "p_down")], move |[a, b]| {
            law.mass_flow(a, b, temp)
        })
    }

    /// Bidirectional mass flow [kg/s]: positive from 1 to 2 when p1 > p2,
    /// exactly antisymmetric.
    #[pyo3(signature = (p1, p2, temp = 293.15))]
    fn mass_flow_bidir<'py>(
        &self,
        py: Python<'py>,
        p1: &Bound<'py, PyAny>,
        p2: &Bound<'py, PyAny>,
        temp: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(p1, "p1"), (p2, "p2")], move |[a, b]| {
            law.mass_flow_bidir(a, b, temp)
        })
    }

    fn __repr__(&self) -> String {
        let c = self.law.config();
        format!(
            "Iso6358(conductance={:e}, b={}, m={}, laminar_ratio={}, t_ref={}, rho_ref={})",
            c.conductance, c.b, c.m, c.laminar_ratio, c.t_ref, c.rho_ref
        )
    }
}

/// Orifice flow law of SYNC eq. 5-6: q = A_e C_q C_m(r) p_up / sqrt(T_up).
///
/// The garbled eq. 6 is repaired (correction C3): C_t follows from
/// continuity at b, which makes the subsonic branch the ISO 6358 ellipse;
/// above `lam` a laminar branch goes linearly to 0 at r = 1. Units: a_e in
/// m^2, pressures Pa abs, temperature K, flow kg/s.
///
/// Example:
///
/// >>> import pneu
/// >>> o = pneu.Orifice(a_e=1e-6, c_q=0.8, b=0.3)
/// >>> q = o.mass_flow(6e5, 1e5)
/// >>> bool(abs(q - 1e-6 * 0.8 * o.sonic_parameter * 6e5 / 293.15 ** 0.5) < 1e-15)
/// True
#[pyclass(module = "pneu", name = "Orifice", frozen)]
pub struct Orifice {
    law: CoreOrifice<f64>,
}

#[pymethods]
impl Orifice {
    #[new]
    #[pyo3(signature = (a_e, c_q, b, *, lam = 1.0, gamma = 1.4, r_gas = 287.0))]
    fn new(a_e: f64, c_q: f64, b: f64, lam: f64, gamma: f64, r_gas: f64) -> PyResult<Self> {
        let cfg = OrificeConfig {
            a_e,
            c_q,
            b,
            lambda: lam,
            gamma,
            r_gas,
        };
        Ok(Self {
            law: CoreOrifice::new(cfg).map_err(|e| config_error_in(&e, ""))?,
        })
    }

    /// The sonic value of C_m [sqrt(K) s/m] (0.040418 for air).
    #[getter]
    fn sonic_parameter(&self) -> f64 {
        self.law.sonic_parameter()
    }

    /// C_t derived from continuity at b.
    #[getter]
    fn c_t(&self) -> f64 {
        self.law.c_t()
    }

    /// The ISO 6358 conductance [m^3/(s Pa)] of the same law for the
    /// reference density and temperature.
    #[pyo3(signature = (rho_ref = 1.185, t_ref = 293.15))]
    fn equivalent_conductance(&self, rho_ref: f64, t_ref: f64) -> f64 {
        self.law.equivalent_conductance(rho_ref, t_ref)
    }

    /// The flow parameter C_m(ratio) [sqrt(K) s/m].
    fn flow_parameter<'py>(
        &self,
        py: Python<'py>,
        ratio: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(ratio, "ratio")], move |[r]| law.flow_parameter(r))
    }

    /// One-directional mass flow [kg/s] (0 when p_down >= p_up).
    #[pyo3(signature = (p_up, p_down, temp = 293.15))]
    fn mass_flow<'py>(
        &self,
        py: Python<'py>,
        p_up: &Bound<'py, PyAny>,
        p_down: &Bound<'py, PyAny>,
        temp: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(p_up, "p_up"), (p_down, "p_down")], move |[a, b]| {
            law.mass_flow(a, b, temp)
        })
    }

    /// Bidirectional mass flow [kg/s], positive from 1 to 2 when p1 > p2.
    #[pyo3(signature = (p1, p2, temp = 293.15))]
    fn mass_flow_bidir<'py>(
        &self,
        py: Python<'py>,
        p1: &Bound<'py, PyAny>,
        p2: &Bound<'py, PyAny>,
        temp: f64,
    ) -> PyResult<Bound<'py, PyAny>> {
        let law = self.law;
        map(py, [(p1, "p1"), (p2, "p2")], move |[a, b]| {
            law.mass_flow_bidir(a, b, temp)
        })
    }
}
