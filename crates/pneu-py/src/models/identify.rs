//! Identification from measurements ([`pneu_core::identify`]): the PWM
//! valve's conductance line with its bounds over supply-pressure sets, and
//! the Stribeck friction. The Python wrappers in `pneu/models.py` turn the
//! dicts returned here into result objects with `to_toml()`.

use super::set_fields;
use crate::arrays::f64_slice;
use crate::errors::{config_error_in, fit_error_message};
use pneu_core::consts::{L_PER_S_BAR, RHO_REF, T_REF};
use pneu_core::identify::{
    fit_pwm_conductance, fit_stribeck, IdentifyError, PwmFlowData, StribeckFitOptions,
};
use pneu_core::valve::PwmValveConfig;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_fit_pwm_valve, m)?)?;
    m.add_function(wrap_pyfunction!(_fit_stribeck, m)?)?;
    Ok(())
}

/// The Python exception of an identification error: `ValueError` naming the
/// argument for bad data, `pneu.FitError` (kind `degenerate`) for data that
/// cannot determine the parameters, `pneu.ConfigError` for a bad option.
pub(crate) fn identify_error(e: &IdentifyError) -> PyErr {
    match e {
        IdentifyError::Config(c) => config_error_in(c, ""),
        IdentifyError::Degenerate { .. } => fit_error_message("degenerate", e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// Fits C(u) = max(K_c1 u - K_c0, 0) (SOFT eq. 2, Fig. 4) to flow data;
/// see `pneu.fit_pwm_valve`. Returns a dict of the results (SI).
#[pyfunction]
#[pyo3(signature = (duty, p_up, p_down, mass_flow, *, sets = None, temp = 293.15, b = 0.35,
                    m = 0.5, laminar_ratio = 0.995))]
#[allow(clippy::too_many_arguments)]
fn _fit_pwm_valve<'py>(
    py: Python<'py>,
    duty: &Bound<'py, PyAny>,
    p_up: &Bound<'py, PyAny>,
    p_down: &Bound<'py, PyAny>,
    mass_flow: &Bound<'py, PyAny>,
    sets: Option<&Bound<'py, PyAny>>,
    temp: f64,
    b: f64,
    m: f64,
    laminar_ratio: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let u = f64_slice(duty, "duty")?;
    let pu = f64_slice(p_up, "p_up")?;
    let pd = f64_slice(p_down, "p_down")?;
    let q = f64_slice(mass_flow, "mass_flow")?;
    let n = u.len();
    // Group the samples by set label (stable), as the core fit wants them
    // set after set.
    let (order, lengths, labels): (Vec<usize>, Vec<usize>, Vec<f64>) = match sets {
        None => ((0..n).collect(), vec![n], vec![f64::NAN]),
        Some(s) => {
            let lab = f64_slice(s, "sets")?;
            if lab.len() != n {
                return Err(PyValueError::new_err(format!(
                    "`sets` has length {} but `duty` has length {n}",
                    lab.len()
                )));
            }
            if let Some(i) = lab.iter().position(|x| !x.is_finite()) {
                return Err(PyValueError::new_err(format!(
                    "`sets` must be finite, got {} at index {i}",
                    pneu_sim::error::Num(lab[i])
                )));
            }
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_by(|&a, &b| lab[a].total_cmp(&lab[b]));
            let mut lengths = Vec::new();
            let mut labels = Vec::new();
            for &i in &order {
                if labels.last() == Some(&lab[i]) {
                    *lengths.last_mut().unwrap_or(&mut 0) += 1;
                } else {
                    labels.push(lab[i]);
                    lengths.push(1);
                }
            }
            (order, lengths, labels)
        }
    };
    let pick = |s: &[f64]| -> Vec<f64> {
        if s.len() == n {
            order.iter().map(|&i| s[i]).collect()
        } else if s.len() == 1 {
            // A scalar (one pressure for every sample) broadcasts.
            vec![s[0]; n]
        } else {
            s.to_vec()
        }
    };
    let (u, pu, pd, q) = (pick(&u), pick(&pu), pick(&pd), pick(&q));
    // k_c1, k_c0 are replaced by the fit.
    let law = PwmValveConfig {
        k_c1: 1.0,
        k_c0: 0.0,
        b,
        m,
        laminar_ratio,
        t_ref: T_REF,
        rho_ref: RHO_REF,
    };
    let fit = py
        .detach(|| {
            fit_pwm_conductance(
                PwmFlowData {
                    duty: &u,
                    p_up: &pu,
                    p_down: &pd,
                    mass_flow: &q,
                },
                &lengths,
                temp,
                &law,
            )
        })
        .map_err(|e| identify_error(&e))?;
    let d = PyDict::new(py);
    let c = fit.config;
    d.set_item("k_c1", c.k_c1)?;
    d.set_item("k_c0", c.k_c0)?;
    d.set_item("k_c1_l_per_s_bar", c.k_c1 / L_PER_S_BAR)?;
    d.set_item("k_c0_l_per_s_bar", c.k_c0 / L_PER_S_BAR)?;
    d.set_item("gamma_min", fit.gamma_min.to_vec())?;
    d.set_item("gamma_max", fit.gamma_max.to_vec())?;
    d.set_item(
        "gamma_min_l_per_s_bar",
        fit.gamma_min.map(|g| g / L_PER_S_BAR).to_vec(),
    )?;
    d.set_item(
        "gamma_max_l_per_s_bar",
        fit.gamma_max.map(|g| g / L_PER_S_BAR).to_vec(),
    )?;
    d.set_item("rmse", fit.rmse)?;
    d.set_item("rmse_flow", fit.rmse_flow)?;
    d.set_item("samples", fit.samples)?;
    d.set_item("sets", fit.sets)?;
    d.set_item(
        "set_labels",
        if sets.is_some() { labels } else { Vec::new() },
    )?;
    d.set_item("b", c.b)?;
    d.set_item("m", c.m)?;
    d.set_item("laminar_ratio", c.laminar_ratio)?;
    d.set_item("temp", temp)?;
    Ok(d)
}

/// Fits the Stribeck friction (SYNC eq. 2) to constant-velocity data;
/// see `pneu.fit_stribeck`. Returns a dict of the results.
#[pyfunction]
#[pyo3(signature = (v, force, *, eta = 1e-3, v_s_min = 1e-4, v_s_max = 1.0, grid = 81))]
fn _fit_stribeck<'py>(
    py: Python<'py>,
    v: &Bound<'py, PyAny>,
    force: &Bound<'py, PyAny>,
    eta: f64,
    v_s_min: f64,
    v_s_max: f64,
    grid: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let vs = f64_slice(v, "v")?;
    let fs = f64_slice(force, "force")?;
    let (vs, fs): (&[f64], &[f64]) = (&vs, &fs);
    let opts = StribeckFitOptions {
        eta,
        v_s_min,
        v_s_max,
        grid,
    };
    let fit = py
        .detach(|| fit_stribeck(vs, fs, &opts))
        .map_err(|e| identify_error(&e))?;
    let d = PyDict::new(py);
    let c = fit.config;
    set_fields!(d, c, [f_d, f_s, v_s, eta, f_v]);
    d.set_item("rmse", fit.rmse)?;
    d.set_item("samples", fit.samples)?;
    Ok(d)
}
