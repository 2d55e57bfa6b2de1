//! Gas flow laws over arrays: ISO 6358 (SOFT eq. 1) and the orifice law
//! of SYNC eq. 5-6 ([`pneu_core::flow`]).

use super::py_methods;
use crate::errors::config_error_in;
use pneu_core::flow::{Iso6358 as CoreIso, Iso6358Config, Orifice as CoreOrifice, OrificeConfig};
use pyo3::prelude::*;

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

py_methods! {
    impl Iso6358 {
        fn __repr__(&self) -> String {
            let c = self.law.config();
            format!(
                "Iso6358(conductance={:e}, b={}, m={}, laminar_ratio={}, t_ref={}, rho_ref={})",
                c.conductance, c.b, c.m, c.laminar_ratio, c.t_ref, c.rho_ref
            )
        }
    }
    new(conductance, b; m = 0.5, laminar_ratio = 1.0, t_ref = 293.15, rho_ref = 1.185) => {
        let cfg = Iso6358Config { conductance, b, m, laminar_ratio, t_ref, rho_ref };
        Ok(Self { law: CoreIso::new(cfg).map_err(|e| config_error_in(&e, ""))? })
    };
    getters(law) {
        /// Sonic conductance C [m^3/(s Pa)].
        conductance,
        /// Critical pressure ratio b.
        b,
        /// Subsonic exponent m.
        m,
        /// Start of the laminar region (1 = none).
        laminar_ratio,
        /// Reference temperature T0 [K].
        t_ref,
        /// Reference density rho0 [kg/m^3].
        rho_ref,
    }
    map {
        /// The normalised flow function f(r) of the pressure ratio r = p_down/p_up.
        fn flow_function(ratio) law => law.flow_function(ratio);
        /// One-directional mass flow [kg/s] from p_up to p_down (0 when
        /// p_down >= p_up) at the upstream temperature `temp` [K].
        fn mass_flow(p_up, p_down; temp: f64 = 293.15) law => law.mass_flow(p_up, p_down, temp);
        /// Bidirectional mass flow [kg/s]: positive from 1 to 2 when p1 > p2,
        /// exactly antisymmetric.
        fn mass_flow_bidir(p1, p2; temp: f64 = 293.15) law => law.mass_flow_bidir(p1, p2, temp);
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

py_methods! {
    impl Orifice {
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
        fn equivalent_conductance(&self, #[pyo3(from_py_with = crate::args::real_arg::rho_ref)] rho_ref: f64, #[pyo3(from_py_with = crate::args::real_arg::t_ref)] t_ref: f64) -> f64 {
            self.law.equivalent_conductance(rho_ref, t_ref)
        }
    }
    new(a_e, c_q, b; lam = 1.0, gamma = 1.4, r_gas = 287.0) => {
        let cfg = OrificeConfig { a_e, c_q, b, lambda: lam, gamma, r_gas };
        Ok(Self { law: CoreOrifice::new(cfg).map_err(|e| config_error_in(&e, ""))? })
    };
    map {
        /// The flow parameter C_m(ratio) [sqrt(K) s/m].
        fn flow_parameter(ratio) law => law.flow_parameter(ratio);
        /// One-directional mass flow [kg/s] (0 when p_down >= p_up).
        fn mass_flow(p_up, p_down; temp: f64 = 293.15) law => law.mass_flow(p_up, p_down, temp);
        /// Bidirectional mass flow [kg/s], positive from 1 to 2 when p1 > p2.
        fn mass_flow_bidir(p1, p2; temp: f64 = 293.15) law => law.mass_flow_bidir(p1, p2, temp);
    }
}
