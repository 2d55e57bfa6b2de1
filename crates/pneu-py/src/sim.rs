//! Scenarios and simulation: `scenarios()`, `scenario_toml(name)` and the
//! run behind `pneu.simulate` / `pneu.sweep` (`_simulate`).
//!
//! `_simulate` reads the scenario (a built-in name, a TOML file or TOML
//! text), applies the overrides (a dict of dotted keys, like the command's
//! `--set`) and the duration, validates everything, then runs every case
//! with the GIL released ([`Python::detach`]) through pneu-sim's run loop
//! ([`pneu_sim::scenario::run_cases`]): the same code as `pneu-sim run`, so
//! the summary's numbers are the command's bit for bit. The signals are
//! recorded in memory ([`pneu_sim::record::Recorder`]) and, when `out` is
//! given, written to MCAP at the same time ([`pneu_sim::record::Tee`]), one
//! file per case named like the command's (`run.a1.fixed.mcap`). Ctrl-C is
//! checked every 1000 ticks and stops the run (the log is finished) with
//! `KeyboardInterrupt`.

use crate::arrays::to_numpy;
use crate::errors;
use pneu_sim::config::Override;
use pneu_sim::log::{McapLogger, StopFlag};
use pneu_sim::record::{RecordedEvent, Recorder, Tee};
use pneu_sim::scenario::builtin::{builtin, load_builtin, BUILTIN};
use pneu_sim::scenario::{case_log_path, run_cases, RunOptions, RunSummary, ScenarioConfig};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyMapping, PySequence, PyString};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The names of the built-in scenarios, in `pneu-sim list` order.
#[pyfunction]
pub fn scenarios() -> Vec<&'static str> {
    BUILTIN.iter().map(|b| b.name).collect()
}

/// The built-in scenario `name` as TOML text (the file under `scenarios/`,
/// with its comments), as `pneu-sim show NAME` prints it.
#[pyfunction]
pub fn scenario_toml(name: &str) -> PyResult<&'static str> {
    builtin(name)
        .map(|b| b.toml)
        .ok_or_else(|| errors::scenario_not_found(name))
}

/// A Python override value as TOML: bool, int, float, str, and lists and
/// dicts of them. `key` names the override in the error.
pub(crate) fn to_toml(key: &str, v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() || (!v.is_instance_of::<PyFloat>() && v.hasattr("__index__")?) {
        return v.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            errors::sim_config_error(&pneu_sim::SimConfigError::new(
                key,
                "the integer does not fit in 64 bits",
            ))
        });
    }
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(m) = v.cast::<PyMapping>() {
        let mut t = toml::Table::new();
        for item in m.items()?.iter() {
            let (k, x): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let k: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("override `{key}`: table keys must be strings"))
            })?;
            let sub = format!("{key}.{k}");
            t.insert(k, to_toml(&sub, &x)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if let Ok(s) = v.cast::<PySequence>() {
        let mut a = Vec::new();
        for (i, x) in s.try_iter()?.enumerate() {
            a.push(to_toml(&format!("{key}[{i}]"), &x?)?);
        }
        return Ok(toml::Value::Array(a));
    }
    let tname = v
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_default();
    Err(PyTypeError::new_err(format!(
        "override `{key}`: a value of type `{tname}` has no TOML form (use bool, int, float, str, list or dict)"
    )))
}

/// The overrides dict as pneu-sim overrides, in the dict's order, then the
/// duration (as `duration_s`, like `--duration`).
fn overrides(
    overrides: Option<&Bound<'_, PyAny>>,
    duration: Option<f64>,
) -> PyResult<Vec<Override>> {
    let mut out = Vec::new();
    if let Some(o) = overrides.filter(|o| !o.is_none()) {
        let m = o.cast::<PyMapping>().map_err(|_| {
            PyTypeError::new_err(format!(
                "`overrides` must be a dict of dotted keys to values, got `{}`",
                o.get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_default()
            ))
        })?;
        for item in m.items()?.iter() {
            let (k, v): (Bound<'_, PyAny>, Bound<'_, PyAny>) = item.extract()?;
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "`overrides` keys must be dotted key strings ('plant.mass_kg'), got {}",
                    k.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            })?;
            let value = to_toml(&key, &v)?;
            out.push(Override { key, value });
        }
    }
    if let Some(d) = duration {
        out.push(Override {
            key: "duration_s".into(),
            value: toml::Value::Float(d),
        });
    }
    Ok(out)
}

/// Reads the scenario: a built-in name, a TOML file (a path object, a name
/// ending in `.toml` or an existing file) or TOML text (a string with a
/// newline or `=`).
fn load(scenario: &Bound<'_, PyAny>, overrides: &[Override]) -> PyResult<ScenarioConfig> {
    let from_file = |path: PathBuf| -> PyResult<ScenarioConfig> {
        let text = std::fs::read_to_string(&path).map_err(PyErr::from)?;
        ScenarioConfig::from_toml(&text, overrides).map_err(|e| errors::scenario_error(&e))
    };
    if let Ok(s) = scenario.cast::<PyString>() {
        let s = s.to_str()?;
        if builtin(s).is_some() {
            return load_builtin(s, overrides).map_err(|e| errors::scenario_error(&e));
        }
        if s.contains('\n') || s.contains('=') {
            return ScenarioConfig::from_toml(s, overrides).map_err(|e| errors::scenario_error(&e));
        }
        if s.ends_with(".toml") || Path::new(s).is_file() {
            return from_file(PathBuf::from(s));
        }
        return Err(errors::scenario_not_found(s));
    }
    if scenario.hasattr("__fspath__")? {
        return from_file(scenario.extract::<PathBuf>()?);
    }
    Err(PyTypeError::new_err(format!(
        "`scenario` must be a built-in scenario name, a TOML file path or TOML text, got `{}`",
        scenario
            .get_type()
            .name()
            .map(|n| n.to_string())
            .unwrap_or_default()
    )))
}

/// The `out` argument: a path whose folder exists and that is not a folder.
fn out_path(out: Option<&Bound<'_, PyAny>>) -> PyResult<Option<PathBuf>> {
    let Some(o) = out.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let p: PathBuf = o
        .extract()
        .map_err(|_| PyTypeError::new_err("`out` must be a path (str or os.PathLike) or None"))?;
    if p.is_dir() {
        return Err(errors::log_error_message(format!(
            "`out` {}: is a folder",
            p.display()
        )));
    }
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        if !dir.is_dir() {
            return Err(errors::log_error_message(format!(
                "`out` {}: the folder {} does not exist",
                p.display(),
                dir.display()
            )));
        }
    }
    Ok(Some(p))
}

/// One case's recording.
struct CaseRecord {
    name: String,
    columns: Vec<(String, Vec<f64>)>,
    events: Vec<RecordedEvent>,
}

/// What a detached run hands back.
struct Outcome {
    summary: RunSummary,
    /// Every case's name, run order.
    names: Vec<String>,
    /// The recordings (empty when not recording).
    cases: Vec<CaseRecord>,
    logs: Vec<PathBuf>,
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value as V;
    Ok(match v {
        V::Null => py.None().into_bound(py),
        V::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        V::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        V::String(s) => PyString::new(py, s).into_any(),
        V::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        V::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn float_dict<'py>(
    py: Python<'py>,
    m: &std::collections::BTreeMap<String, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in m {
        d.set_item(k, *v)?;
    }
    Ok(d)
}

/// Runs a scenario and returns its summary and recorded signals as a dict
/// (the Python `SimResult` is built from it; see `pneu.simulate`).
///
/// Keys: `scenario`, `duration_s`, `control_rate_hz`, `wall_time_s` (the
/// run loops alone, as in `summary.json`), `metrics` (float per dotted key,
/// NaN where `summary.json` has `null`), `faults` (list of dicts, as in
/// `summary.json`), `ticks`, `interrupted`, `final_state`, `cases` (case
/// names, `[""]` for a scenario without cases), `signals` (name to float64
/// array, without copies; a multi-case scenario prefixes each name with
/// `CASE.`, and each case has its own `CASE.t`), `events` (list of
/// `(case, topic, t_s, dict)`), `logs` (MCAP files written).
#[pyfunction]
#[pyo3(signature = (scenario, overrides=None, *, duration=None, out=None, record=true))]
pub fn _simulate<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    overrides: Option<&Bound<'py, PyAny>>,
    duration: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    record: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let duration = match duration.filter(|d| !d.is_none()) {
        None => None,
        Some(d) => {
            if d.is_instance_of::<PyBool>() || d.extract::<f64>().is_err() {
                return Err(PyTypeError::new_err(format!(
                    "`duration` must be a number of seconds or None, got `{}`",
                    d.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                )));
            }
            Some(d.extract::<f64>()?)
        }
    };
    let list = self::overrides(overrides, duration)?;
    let config = load(scenario, &list)?;
    // Everything is validated before any file is created, as by the command.
    config
        .expand_cases()
        .map_err(|e| errors::sim_config_error(&e))?;
    let out = out_path(out)?;

    let stop = StopFlag::new();
    let interrupt: Mutex<Option<PyErr>> = Mutex::new(None);
    let result = py.detach(|| {
        let mut cases = Vec::new();
        let mut names = Vec::new();
        let mut logs = Vec::new();
        let r = run_cases(&config, |case, sim| {
            names.push(case.to_owned());
            let mut on_progress = |_done: u64, _total: u64| {
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    if let Ok(mut slot) = interrupt.lock() {
                        slot.get_or_insert(e);
                    }
                    stop.request_stop();
                }
            };
            let options = RunOptions {
                stop: Some(stop.clone()),
                progress: Some(&mut on_progress),
                progress_every: 1000,
            };
            let mut rec = Recorder::with_capacity(if record {
                usize::try_from(sim.ticks()).unwrap_or(0)
            } else {
                0
            });
            let summary = match (&out, record) {
                (Some(path), rec_on) => {
                    let path = case_log_path(path, case);
                    let mut log = McapLogger::create(&path)?;
                    logs.push(path);
                    if rec_on {
                        let mut tee = Tee::new(&mut log, &mut rec);
                        sim.run(Some(&mut tee), options)
                    } else {
                        sim.run(Some(&mut log), options)
                    }
                }
                (None, true) => sim.run(Some(&mut rec), options),
                (None, false) => sim.run_unlogged(options),
            };
            if record {
                let events = rec.events().to_vec();
                cases.push(CaseRecord {
                    name: case.to_owned(),
                    columns: rec.into_columns(),
                    events,
                });
            }
            summary
        });
        r.map(|inner| {
            inner.map(|summary| Outcome {
                summary,
                names,
                cases,
                logs,
            })
        })
    });
    if let Some(e) = interrupt.lock().ok().and_then(|mut s| s.take()) {
        return Err(e);
    }
    let outcome = result
        .map_err(|e| errors::sim_config_error(&e))?
        .map_err(|e| errors::run_error(&e))?;
    result_dict(py, outcome)
}

fn result_dict(py: Python<'_>, o: Outcome) -> PyResult<Bound<'_, PyDict>> {
    let s = &o.summary;
    let d = PyDict::new(py);
    d.set_item("scenario", &s.scenario)?;
    d.set_item("duration_s", s.duration_s)?;
    d.set_item("control_rate_hz", s.control_rate_hz)?;
    d.set_item("wall_time_s", s.wall_time_s)?;
    d.set_item("metrics", float_dict(py, &s.metrics)?)?;
    let faults = serde_json::to_value(&s.faults)
        .map_err(|e| PyValueError::new_err(format!("cannot convert the fault records: {e}")))?;
    d.set_item("faults", json_to_py(py, &faults)?)?;
    d.set_item("ticks", s.ticks)?;
    d.set_item("interrupted", s.interrupted)?;
    d.set_item("final_state", float_dict(py, &s.final_state)?)?;
    let signals = PyDict::new(py);
    let events = PyList::empty(py);
    for c in o.cases {
        for (k, v) in c.columns {
            signals.set_item(pneu_sim::metrics::key(&c.name, &k), to_numpy(py, v))?;
        }
        for e in c.events {
            events.append((&c.name, &e.topic, e.t_s, json_to_py(py, &e.value)?))?;
        }
    }
    d.set_item("cases", o.names)?;
    d.set_item("signals", signals)?;
    d.set_item("events", events)?;
    let logs: Vec<String> = o
        .logs
        .iter()
        .map(|p| p.to_string_lossy().into_owned())
        .collect();
    d.set_item("logs", logs)?;
    Ok(d)
}

/// The scenario (a built-in name, a TOML file or TOML text) with the
/// overrides applied and, when `case` is given, that case's patch merged
/// (the config of that one run, without `cases`), validated in full like a
/// run (`Simulation::new`: a replay's recording is read and checked), as
/// `(TOML text, dict)`. A multi-case scenario without `case` is refused
/// (key `cases`, the message listing them). What `pneu.calibrate` reads
/// nominal values from and writes calibrated scenarios with.
#[pyfunction]
#[pyo3(signature = (scenario, overrides=None, *, case=None))]
pub fn _resolve_scenario<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    overrides: Option<&Bound<'py, PyAny>>,
    case: Option<&str>,
) -> PyResult<(String, Bound<'py, PyAny>)> {
    let list = self::overrides(overrides, None)?;
    let config = load(scenario, &list)?;
    let cases = config
        .expand_cases()
        .map_err(|e| errors::sim_config_error(&e))?;
    let names: Vec<&str> = cases.iter().map(|(n, _)| n.as_str()).collect();
    let pick = match case {
        Some(c) => cases.iter().find(|(n, _)| n == c),
        None if names == [""] => cases.first(),
        None => None,
    };
    let Some((name, one)) = pick else {
        let reason = match case {
            Some(c) => format!("has no case `{c}` (cases: {})", names.join(", ")),
            None => format!("has cases ({}): pick one with `case`", names.join(", ")),
        };
        return Err(errors::sim_config_error(&pneu_sim::SimConfigError::new(
            "cases", reason,
        )));
    };
    let prefix = if name.is_empty() {
        String::new()
    } else {
        format!("cases.{name}")
    };
    pneu_sim::scenario::Simulation::new(one)
        .map_err(|e| errors::sim_config_error(&e.prefixed(&prefix)))?;
    let value = serde_json::to_value(one)
        .map_err(|e| PyValueError::new_err(format!("cannot convert the scenario: {e}")))?;
    Ok((one.to_toml(), json_to_py(py, &value)?))
}

/// Adds the simulation functions to `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(_resolve_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenarios, m)?)?;
    m.add_function(wrap_pyfunction!(scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    Ok(())
}
