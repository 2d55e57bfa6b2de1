//! Valve maps over arrays, forward (command -> mass flow) and inverse
//! (desired mass flow -> command): the proportional spool valve as a 5/3
//! valve (VERT eq. 1) or a single-chamber valve (SYNC), and the
//! on/off valve with PWM (SOFT eq. 2, 4a-4b) ([`pneu_core::valve`]).

use super::{at, py_methods, set_fields, Broadcast};
use crate::errors::config_error_in;
use pneu_core::consts::L_PER_S_BAR;
use pneu_core::flow::Iso6358Config;
use pneu_core::valve::{
    ChamberValve, DirectionalValve, ProportionalValveConfig, PwmValve as CorePwm, PwmValveConfig,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Proportional spool valve (Festo MPYE class): spool X = k_v (u - u_neutral)
/// with the command u saturated to [u_min, u_max]; each metering edge has
/// the ISO 6358 conductance `conductance * min(|X|/x_max, 1) +
/// leak_conductance` (closed edges leak with `leak_conductance`).
///
/// Use it as a 5/3 directional valve (VERT eq. 1-2: `flows`,
/// `command_for_flow_a`, `command_for_flow_b`) or as the single-chamber
/// valve of SYNC's separate meter-in/meter-out control (`chamber_flow`,
/// `command_for_chamber_flow`). Units: V, m, Pa abs, K, kg/s, conductances
/// in m^3/(s Pa). Array arguments broadcast; NaN commands count as neutral,
/// NaN pressures give NaN flows; the inverse maps never return NaN (a NaN
/// input gives the neutral command with `saturated = True`).
///
/// Example:
///
/// >>> import numpy as np, pneu
/// >>> v = pneu.ProportionalValve.mpye_5_1_8_hf()
/// >>> f = v.flows(np.array([2.0, 8.0]), 7e5, 1.013e5, 3e5, 3e5)
/// >>> bool(f["into_a"][1] > 0 > f["into_a"][0])
/// True
/// >>> u, sat = v.command_for_flow_a(f["into_a"], 7e5, 1.013e5, 3e5)
/// >>> bool(np.allclose(u, [2.0, 8.0]) and not sat.any())
/// True
#[pyclass(module = "pneu", name = "ProportionalValve", frozen)]
pub struct ProportionalValve {
    five_three: DirectionalValve<f64>,
    chamber: ChamberValve<f64>,
}

impl ProportionalValve {
    fn build(cfg: ProportionalValveConfig<f64>) -> PyResult<Self> {
        let err = |e| config_error_in(&e, "");
        Ok(Self {
            five_three: DirectionalValve::new(cfg).map_err(err)?,
            chamber: ChamberValve::new(cfg).map_err(err)?,
        })
    }
}

/// Evaluates `f` (returning `O` values) over broadcast arguments.
fn map_n<'py, const K: usize, const O: usize, F>(
    py: Python<'py>,
    args: [(&Bound<'py, PyAny>, &str); K],
    kwargs: &[(&str, f64)],
    names: [&str; O],
    f: F,
) -> PyResult<Bound<'py, PyDict>>
where
    F: Fn([f64; K]) -> [f64; O] + Send + Sync,
{
    let b = Broadcast::new(args)?;
    let vals = b.values();
    let n = b.n;
    let outs: [Vec<f64>; O] = py.detach(|| {
        let mut outs: [Vec<f64>; O] = core::array::from_fn(|_| Vec::with_capacity(n));
        for i in 0..n {
            let r = f(vals.map(|s| at(s, i)));
            for (o, v) in outs.iter_mut().zip(r) {
                o.push(v);
            }
        }
        outs
    });
    for v in &outs {
        b.check_finite(kwargs, v, 1)?;
    }
    let d = PyDict::new(py);
    for (name, v) in names.into_iter().zip(outs) {
        d.set_item(name, b.result(py, v)?)?;
    }
    Ok(d)
}

py_methods! {
    impl ProportionalValve {
        /// The configuration as a dict (SI units, field names of the Rust config).
        fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let c = self.five_three.config();
            let d = PyDict::new(py);
            set_fields!(d, c.flow, [conductance, b, m, laminar_ratio]);
            set_fields!(d, c, [leak_conductance, k_v, u_neutral, u_min, u_max, x_max, tau]);
            Ok(d)
        }

        /// 5/3 valve edge flows [kg/s] at command `u` [V] (no spool lag): a dict
        /// with `supply_to_a`, `a_to_exhaust`, `supply_to_b`, `b_to_exhaust`
        /// (each signed in the direction of its name) and the net `into_a`,
        /// `into_b`.
        #[pyo3(signature = (u, p_s, p_e, p_a, p_b, temp = 293.15))]
        #[allow(clippy::too_many_arguments)]
        fn flows<'py>(
            &self,
            py: Python<'py>,
            u: &Bound<'py, PyAny>,
            p_s: &Bound<'py, PyAny>,
            p_e: &Bound<'py, PyAny>,
            p_a: &Bound<'py, PyAny>,
            p_b: &Bound<'py, PyAny>,
            #[pyo3(from_py_with = crate::args::real_arg::temp)] temp: f64,
        ) -> PyResult<Bound<'py, PyDict>> {
            let v = self.five_three;
            map_n(
                py,
                [
                    (u, "u"),
                    (p_s, "p_s"),
                    (p_e, "p_e"),
                    (p_a, "p_a"),
                    (p_b, "p_b"),
                ],
                &[("temp", temp)],
                [
                    "supply_to_a",
                    "a_to_exhaust",
                    "supply_to_b",
                    "b_to_exhaust",
                    "into_a",
                    "into_b",
                ],
                move |[u, s, e, a, b]| {
                    let f = v.flows_command(u, s, e, a, b, temp);
                    [
                        f.supply_to_a,
                        f.a_to_exhaust,
                        f.supply_to_b,
                        f.b_to_exhaust,
                        f.into_a(),
                        f.into_b(),
                    ]
                },
            )
        }
    }
    new(conductance, b; m = 0.5, laminar_ratio = 1.0, leak_conductance = 0.0, k_v = 2.0e-4,
        u_neutral = 5.0, u_min = 0.0, u_max = 10.0, x_max = 1.0e-3, tau = 0.0) => {
        Self::build(ProportionalValveConfig {
            flow: Iso6358Config::with_conductance(conductance, b)
                .with_exponent(m)
                .with_laminar_ratio(laminar_ratio),
            leak_conductance, k_v, u_neutral, u_min, u_max, x_max, tau,
        })
    };
    presets(ProportionalValveConfig<f64>) {
        /// Festo MPYE-5-1/8-HF class valve (2.6 l/(s bar) per edge, b = 0.4,
        /// 0-10 V, neutral 5 V, 1 % leakage, 3 ms spool lag).
        mpye_5_1_8_hf,
        /// Festo MPYE-5-M5 class valve (0.4 l/(s bar), b = 0.3).
        mpye_5_m5,
    }
    map {
        /// Spool position X [m] of command `u` [V] (saturated; NaN gives 0).
        fn spool(u) five_three => five_three.spool(u);
        /// Single-chamber valve (SYNC): net mass flow [kg/s] into the chamber
        /// at pressure `p` for command `u` [V].
        fn chamber_flow(u, p_s, p_e, p; temp: f64 = 293.15)
            chamber => chamber.flow_command(u, p_s, p_e, p, temp).net();
        /// Inverse map of the 5/3 valve: the command [V] that makes the net flow
        /// into chamber A equal `q_a` [kg/s]; returns `(command, saturated)`.
        fn command_for_flow_a(q_a, p_s, p_e, p_a; temp: f64 = 293.15)
            five_three => five_three.command_for_flow_a(q_a, p_s, p_e, p_a, temp);
        /// Inverse map of the 5/3 valve for chamber B; returns `(command,
        /// saturated)`.
        fn command_for_flow_b(q_b, p_s, p_e, p_b; temp: f64 = 293.15)
            five_three => five_three.command_for_flow_b(q_b, p_s, p_e, p_b, temp);
        /// Inverse map of the single-chamber valve: the command [V] giving the
        /// net flow `q` [kg/s] into the chamber; returns `(command, saturated)`.
        fn command_for_chamber_flow(q, p_s, p_e, p; temp: f64 = 293.15)
            chamber => chamber.command_for_flow(q, p_s, p_e, p, temp);
    }
}

/// On/off valve driven by PWM, averaged over a period (SOFT eq. 2,
/// 4a-4b): conductance C(u) = max(k_c1 u - k_c0, 0) for the duty u in
/// [0, 1], ISO 6358 metering. k_c1, k_c0 in m^3/(s Pa) (see
/// `from_l_per_s_bar` for the catalogue unit). NaN duty counts as closed;
/// the inverse maps never return NaN.
///
/// Example:
///
/// >>> import pneu
/// >>> v = pneu.PwmValve.soft_paper()
/// >>> q = v.charge_flow(0.6, 2e5, 1.2e5)
/// >>> u, sat = v.duty_for_charge(q, 2e5, 1.2e5)
/// >>> bool(abs(u - 0.6) < 1e-12 and not sat)
/// True
#[pyclass(module = "pneu", name = "PwmValve", frozen)]
pub struct PwmValve {
    valve: CorePwm<f64>,
}

impl PwmValve {
    fn build(cfg: PwmValveConfig<f64>) -> PyResult<Self> {
        Ok(Self {
            valve: CorePwm::new(cfg).map_err(|e| config_error_in(&e, ""))?,
        })
    }
}

py_methods! {
    impl PwmValve {
        /// K_c1, K_c0 in l/(s bar) (converted to m^3/(s Pa)); m = 0.5, ISO 8778
        /// reference.
        #[staticmethod]
        #[pyo3(signature = (k_c1, k_c0, b, *, laminar_ratio = 1.0))]
        fn from_l_per_s_bar(#[pyo3(from_py_with = crate::args::real_arg::k_c1)] k_c1: f64, #[pyo3(from_py_with = crate::args::real_arg::k_c0)] k_c0: f64, #[pyo3(from_py_with = crate::args::real_arg::b)] b: f64, #[pyo3(from_py_with = crate::args::real_arg::laminar_ratio)] laminar_ratio: f64) -> PyResult<Self> {
            Self::build(
                PwmValveConfig::with_coefficients_l_per_s_bar(k_c1, k_c0, b)
                    .with_laminar_ratio(laminar_ratio),
            )
        }

        /// The configuration as a dict (SI) with `k_c1_l_per_s_bar`,
        /// `k_c0_l_per_s_bar` added.
        fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let c = self.valve.config();
            let d = PyDict::new(py);
            set_fields!(d, c, [k_c1, k_c0, b, m, laminar_ratio, t_ref, rho_ref]);
            d.set_item("k_c1_l_per_s_bar", c.k_c1 / L_PER_S_BAR)?;
            d.set_item("k_c0_l_per_s_bar", c.k_c0 / L_PER_S_BAR)?;
            Ok(d)
        }

        /// The duty below which the valve passes nothing, K_c0 / K_c1.
        #[getter]
        fn dead_duty(&self) -> f64 {
            self.valve.dead_duty()
        }
    }
    new(k_c1, k_c0, b; m = 0.5, laminar_ratio = 1.0, t_ref = 293.15, rho_ref = 1.185) => {
        Self::build(PwmValveConfig { k_c1, k_c0, b, m, laminar_ratio, t_ref, rho_ref })
    };
    presets(PwmValveConfig<f64>) {
        /// SOFT's MHJ10 valve: midpoints of the eq. 12 bounds read as
        /// l/(s bar), b = 0.35, laminar region above 0.995.
        soft_paper,
    }
    map {
        /// Average conductance C(u) [m^3/(s Pa)] (u clamped to [0, 1]).
        fn conductance(u) valve => valve.conductance(u);
        /// Charging flow [kg/s] from the supply at `p_supply` into the chamber at
        /// `p` (SOFT eq. 4a), negative for a back flow.
        fn charge_flow(u, p_supply, p; temp: f64 = 293.15)
            valve => valve.charge_flow(u, p_supply, p, temp);
        /// Exhausting flow [kg/s] out of the chamber at `p` to `p_atm` (SOFT
        /// eq. 4b), positive out of the chamber.
        fn exhaust_flow(u, p; p_atm: f64 = 101_325.0, temp: f64 = 293.15)
            valve => valve.exhaust_flow(u, p, p_atm, temp);
        /// Inverse of `charge_flow`: the duty giving the flow `q` [kg/s];
        /// returns `(duty, saturated)`.
        fn duty_for_charge(q, p_supply, p; temp: f64 = 293.15)
            valve => valve.duty_for_charge(q, p_supply, p, temp);
        /// Inverse of `exhaust_flow`; returns `(duty, saturated)`.
        fn duty_for_exhaust(q, p; p_atm: f64 = 101_325.0, temp: f64 = 293.15)
            valve => valve.duty_for_exhaust(q, p, p_atm, temp);
    }
}
