//! The Python exceptions of `pneu` and the conversions from the Rust errors.
//!
//! Hierarchy (every class lives in `pneu` and `pneu._pneu`):
//!
//! ```text
//! PneuError(Exception)                      base of everything raised by pneu
//! ├── ConfigError(PneuError, ValueError)    a rejected configuration value:
//! │   │                                     pneu_core::ConfigError,
//! │   │                                     pneu_sim::SimConfigError, a bad
//! │   │                                     scenario key or `--set` override;
//! │   │                                     attributes `key` (dotted path,
//! │   │                                     `plant.mass`), `reason`, `kind`
//! │   └── ScenarioParseError(ConfigError)   scenario text that is not TOML
//! ├── ScenarioNotFound(PneuError, KeyError) no built-in scenario of that
//! │                                         name (attribute `name`)
//! ├── SimulationError(PneuError, RuntimeError)  the plant diverged
//! │                                         (attributes `t_s`, `component`,
//! │                                         `ticks`)
//! ├── LogError(PneuError, OSError)          writing or reading an MCAP log
//! └── FitError(PneuError, RuntimeError)     an identification fit failed
//!                                           (no samples, singular, not
//!                                           converged); attribute `kind`
//! ```
//!
//! Each Rust error variant maps to one Python type:
//!
//! | Rust | Python |
//! | --- | --- |
//! | `pneu_core::ConfigError` (every `ErrorKind`) | `ConfigError`, `kind` = `not_finite`, `not_positive`, ... |
//! | `pneu_sim::SimConfigError` | `ConfigError`, `kind` = `invalid` |
//! | `ScenarioError::Parse` | `ScenarioParseError` |
//! | `ScenarioError::Invalid` | `ConfigError` |
//! | `ScenarioError::Unknown` | `ScenarioNotFound` |
//! | `RunError::Diverged` | `SimulationError` |
//! | `RunError::Log`, `LogError` | `LogError` |
//! | `FitError::{NoSamples, NotFinite, Singular, NotConverged}` | `FitError`, `kind` = `no_samples`, ... |
//! | `FitError::Config` | `ConfigError` |
//!
//! Wrong Python argument types and shapes are plain `TypeError` /
//! `ValueError` naming the argument (see [`crate::arrays`]); the helpers of
//! that module are re-exported here because they are how the bindings raise
//! argument errors.
//!
//! The classes are built once per interpreter, with both bases, by calling
//! `type(name, bases, dict)` (pyo3's `create_exception!` takes one base);
//! `__module__` is `pneu`, so they pickle by reference (a `dask` worker
//! re-raises the same class). `ScenarioNotFound.__str__` is
//! `BaseException.__str__`: the message is shown as written, not quoted as
//! `KeyError` would.

pub use crate::arrays::{check_same_len, f64_slice, f64_slice_finite, finite_f64, F64Slice};

use pneu_core::ErrorKind;
use pneu_sim::log::LogError as SimLogError;
use pneu_sim::scenario::{RunError, ScenarioError};
use pneu_sim::SimConfigError;
use pyo3::exceptions::{PyException, PyKeyError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

/// Which builtin or pneu classes a pneu exception derives from.
#[derive(Clone, Copy)]
enum Base {
    Exception,
    Value,
    Key,
    Runtime,
    Os,
    Pneu,
    Config,
}

fn base_type<'py>(py: Python<'py>, b: Base) -> PyResult<Bound<'py, PyType>> {
    Ok(match b {
        Base::Exception => py.get_type::<PyException>(),
        Base::Value => py.get_type::<PyValueError>(),
        Base::Key => py.get_type::<PyKeyError>(),
        Base::Runtime => py.get_type::<PyRuntimeError>(),
        Base::Os => py.get_type::<PyOSError>(),
        Base::Pneu => pneu_error_type(py)?,
        Base::Config => config_error_type(py)?,
    })
}

/// Builds `type(name, bases, {"__module__": "pneu", "__doc__": doc, **attrs})`.
fn build<'py>(
    py: Python<'py>,
    name: &str,
    doc: &str,
    bases: &[Base],
    attrs: &[(&str, Bound<'py, PyAny>)],
) -> PyResult<Py<PyType>> {
    let bases: Vec<Bound<'py, PyType>> = bases
        .iter()
        .map(|b| base_type(py, *b))
        .collect::<PyResult<_>>()?;
    let dict = PyDict::new(py);
    dict.set_item("__module__", "pneu")?;
    dict.set_item("__doc__", doc)?;
    for (k, v) in attrs {
        dict.set_item(*k, v)?;
    }
    let ty =
        py.import("builtins")?
            .getattr("type")?
            .call1((name, PyTuple::new(py, bases)?, dict))?;
    Ok(ty.cast_into::<PyType>()?.unbind())
}

macro_rules! exception_type {
    ($(#[$m:meta])* $fn_name:ident, $name:literal, [$($base:ident),+], $doc:literal, |$py:ident| $attrs:expr) => {
        $(#[$m])*
        pub fn $fn_name(py: Python<'_>) -> PyResult<Bound<'_, PyType>> {
            static CELL: PyOnceLock<Py<PyType>> = PyOnceLock::new();
            let ty = CELL.get_or_try_init(py, || {
                let $py = py;
                let attrs: Vec<(&str, Bound<'_, PyAny>)> = $attrs;
                build(py, $name, $doc, &[$(Base::$base),+], &attrs)
            })?;
            Ok(ty.bind(py).clone())
        }
    };
}

exception_type!(
    /// `pneu.PneuError(Exception)`: the base of every pneu exception.
    pneu_error_type,
    "PneuError",
    [Exception],
    "Base class of every exception raised by pneu.",
    |_py| Vec::new()
);

exception_type!(
    /// `pneu.ConfigError(PneuError, ValueError)`: a rejected configuration
    /// value, with `key`, `reason` and `kind`.
    config_error_type,
    "ConfigError",
    [Pneu, Value],
    "A rejected configuration value.\n\nAttributes: key (the dotted path of the value, as in the scenario TOML or the config struct: 'plant.mass', 'motion.rls.lambda'), reason (what is wrong and what is allowed), kind ('invalid' for simulator configs, else the core error kind: 'not_finite', 'not_positive', 'negative', 'out_of_range', 'bounds_reversed', 'not_sorted', 'not_invertible', 'parse').",
    |py| vec![
        ("key", "".into_pyobject(py)?.into_any()),
        ("reason", "".into_pyobject(py)?.into_any()),
        ("kind", "".into_pyobject(py)?.into_any()),
    ]
);

exception_type!(
    /// `pneu.ScenarioParseError(ConfigError)`: scenario text that is not
    /// valid TOML.
    scenario_parse_error_type,
    "ScenarioParseError",
    [Config],
    "Scenario text that is not valid TOML (the message has the line and column).",
    |_py| Vec::new()
);

exception_type!(
    /// `pneu.ScenarioNotFound(PneuError, KeyError)`: no built-in scenario of
    /// that name (attribute `name`).
    scenario_not_found_type,
    "ScenarioNotFound",
    [Pneu, Key],
    "No built-in scenario has this name (and it is not a TOML file or TOML text).\n\nAttribute: name (the name asked for).",
    |py| vec![
        ("name", "".into_pyobject(py)?.into_any()),
        ("__str__", py.get_type::<pyo3::exceptions::PyBaseException>().getattr("__str__")?),
    ]
);

exception_type!(
    /// `pneu.SimulationError(PneuError, RuntimeError)`: the plant diverged.
    simulation_error_type,
    "SimulationError",
    [Pneu, Runtime],
    "A simulation that could not finish: the plant state became NaN or infinite, or left its physical domain (an absolute pressure at or below 0 Pa).\n\nAttributes: t_s (start of the failing RK4 step, or of the tick after which the state was outside its domain, s), component (the state component), ticks (ticks run, the failing one included).",
    |py| vec![
        ("t_s", f64::NAN.into_pyobject(py)?.into_any()),
        ("component", "".into_pyobject(py)?.into_any()),
        ("ticks", 0u64.into_pyobject(py)?.into_any()),
    ]
);

exception_type!(
    /// `pneu.LogError(PneuError, OSError)`: writing or reading an MCAP log.
    log_error_type,
    "LogError",
    [Pneu, Os],
    "Writing or reading an MCAP log failed (a missing folder, a full disk, a file that is not a pneu-sim log).",
    |_py| Vec::new()
);

exception_type!(
    /// `pneu.FitError(PneuError, RuntimeError)`: an identification fit
    /// failed (attribute `kind`).
    fit_error_type,
    "FitError",
    [Pneu, Runtime],
    "An identification fit failed.\n\nAttribute: kind ('no_samples', 'not_finite', 'singular', 'not_converged', 'not_invertible', 'degenerate').",
    |py| vec![("kind", "".into_pyobject(py)?.into_any())]
);

/// Adds every exception class to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PneuError", pneu_error_type(py)?)?;
    m.add("ConfigError", config_error_type(py)?)?;
    m.add("ScenarioParseError", scenario_parse_error_type(py)?)?;
    m.add("ScenarioNotFound", scenario_not_found_type(py)?)?;
    m.add("SimulationError", simulation_error_type(py)?)?;
    m.add("LogError", log_error_type(py)?)?;
    m.add("FitError", fit_error_type(py)?)?;
    Ok(())
}

/// An instance of `ty` with `message`, the given attributes set. Any
/// failure while building it (there should be none) is returned instead.
fn raise<'py>(
    ty: PyResult<Bound<'py, PyType>>,
    message: String,
    attrs: &[(&str, Bound<'py, PyAny>)],
) -> PyErr {
    let ty = match ty {
        Ok(t) => t,
        Err(e) => return e,
    };
    let err = PyErr::from_type(ty.clone(), message);
    let py = ty.py();
    let value = err.value(py);
    for (k, v) in attrs {
        if let Err(e) = value.setattr(*k, v) {
            return e;
        }
    }
    err
}

fn s<'py>(py: Python<'py>, x: &str) -> Bound<'py, PyAny> {
    pyo3::types::PyString::new(py, x).into_any()
}

/// The snake-case name of a core error kind (`not_finite`, ...).
pub fn kind_name(kind: ErrorKind) -> &'static str {
    match kind {
        ErrorKind::NotFinite => "not_finite",
        ErrorKind::NotPositive => "not_positive",
        ErrorKind::Negative => "negative",
        ErrorKind::OutOfRange => "out_of_range",
        ErrorKind::BoundsReversed => "bounds_reversed",
        ErrorKind::NotSorted => "not_sorted",
        ErrorKind::NotInvertible => "not_invertible",
        _ => "invalid",
    }
}

/// The dotted path of a core error: its sections, then its field
/// (`motion.rls.lambda`).
pub fn core_key(e: &pneu_core::ConfigError) -> String {
    let mut key = String::new();
    for s in e.sections() {
        key.push_str(s);
        key.push('.');
    }
    key.push_str(e.field);
    key
}

/// `pneu.ConfigError` for a rejected pneu-core config; the message is the
/// Rust one (`invalid \`motion.rls.lambda\`: must be finite ...`), `key` the
/// dotted path, `kind` the [`kind_name`].
pub fn config_error(e: &pneu_core::ConfigError) -> PyErr {
    config_error_in(e, "")
}

/// [`config_error`] for a config passed as the Python argument `arg`: the
/// key becomes `arg.path` (`config.lambda`), so that the message names the
/// argument. An empty `arg` adds nothing.
pub fn config_error_in(e: &pneu_core::ConfigError, arg: &str) -> PyErr {
    let key = if arg.is_empty() {
        core_key(e)
    } else {
        format!("{arg}.{}", core_key(e))
    };
    let reason = e.kind.describe();
    Python::attach(|py| {
        raise(
            config_error_type(py),
            format!("invalid `{key}`: {reason}"),
            &[
                ("key", s(py, &key)),
                ("reason", s(py, reason)),
                ("kind", s(py, kind_name(e.kind))),
            ],
        )
    })
}

/// `pneu.ConfigError` for a rejected simulator config (kind `invalid`).
pub fn sim_config_error(e: &SimConfigError) -> PyErr {
    Python::attach(|py| {
        raise(
            config_error_type(py),
            e.to_string(),
            &[
                ("key", s(py, &e.key)),
                ("reason", s(py, &e.reason)),
                ("kind", s(py, "invalid")),
            ],
        )
    })
}

/// The Python exception of a scenario error: `ScenarioParseError`,
/// `ConfigError` or `ScenarioNotFound`.
pub fn scenario_error(e: &ScenarioError) -> PyErr {
    match e {
        ScenarioError::Invalid(c) => sim_config_error(c),
        ScenarioError::Parse(m) => Python::attach(|py| {
            raise(
                scenario_parse_error_type(py),
                e.to_string(),
                &[
                    ("key", s(py, "")),
                    ("reason", s(py, m)),
                    ("kind", s(py, "parse")),
                ],
            )
        }),
        ScenarioError::Unknown { name } => scenario_not_found(name),
    }
}

/// `pneu.ScenarioNotFound` for `name`, listing the built-in names.
pub fn scenario_not_found(name: &str) -> PyErr {
    let message = ScenarioError::Unknown {
        name: name.to_owned(),
    }
    .to_string();
    Python::attach(|py| {
        raise(
            scenario_not_found_type(py),
            message,
            &[("name", s(py, name))],
        )
    })
}

/// The Python exception of a failed run: `SimulationError` (diverged) or
/// `LogError`.
pub fn run_error(e: &RunError) -> PyErr {
    match e {
        RunError::Diverged {
            t_s,
            component,
            ticks,
            ..
        } => Python::attach(|py| {
            let attrs = (|| -> PyResult<Vec<(&str, Bound<'_, PyAny>)>> {
                Ok(vec![
                    ("t_s", t_s.into_pyobject(py)?.into_any()),
                    ("component", s(py, component)),
                    ("ticks", ticks.into_pyobject(py)?.into_any()),
                ])
            })();
            match attrs {
                Ok(a) => raise(simulation_error_type(py), e.to_string(), &a),
                Err(err) => err,
            }
        }),
        RunError::Log(l) => log_error(l),
    }
}

/// `pneu.LogError` for a simulator log error.
pub fn log_error(e: &SimLogError) -> PyErr {
    log_error_message(e.to_string())
}

/// `pneu.LogError` with a message (MCAP reading, a path that cannot be
/// created).
pub fn log_error_message(message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| raise(log_error_type(py), message, &[]))
}

/// The Python exception of a hysteresis weight fit: `ConfigError` for its
/// `Config` variant, else `FitError` with `kind`.
pub fn fit_error(e: &pneu_core::hysteresis::FitError) -> PyErr {
    use pneu_core::hysteresis::FitError as F;
    let kind = match e {
        F::Config(c) => return config_error(c),
        F::NoSamples => "no_samples",
        F::NotFinite => "not_finite",
        F::Singular => "singular",
        F::NotConverged => "not_converged",
    };
    fit_error_message(kind, e.to_string())
}

/// `pneu.FitError` of `kind` with `message`, for fits other than the
/// hysteresis one (valve conductance, friction).
pub fn fit_error_message(kind: &str, message: impl Into<String>) -> PyErr {
    let message = message.into();
    Python::attach(|py| raise(fit_error_type(py), message, &[("kind", s(py, kind))]))
}
