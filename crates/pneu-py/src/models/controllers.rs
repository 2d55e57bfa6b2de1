//! The controllers as stateful Python objects, through the simulator's
//! controller adapters ([`pneu_sim::scenario::Controller`]): the same code,
//! the same `[controller]` TOML keys, measurement, reference, command,
//! estimate and diagnostic names as in a scenario run and its MCAP log.
//!
//! A controller is built from the `[controller]` section of a built-in
//! scenario (or of scenario TOML text) with optional overrides (a nested
//! dict merged into that section, the same keys as the TOML), at the
//! scenario's control period (`1 / rk4.control_rate_hz` of the scenario as
//! the simulator parses it) unless `period` is given.

use crate::errors::{scenario_error, scenario_not_found, sim_config_error};
use pneu_sim::config;
use pneu_sim::rk4::Rk4;
use pneu_sim::scenario::builtin::builtin;
use pneu_sim::scenario::controller::fsbasmc::FsbasmcController;
use pneu_sim::scenario::controller::soft_rotary::SoftRotaryController;
use pneu_sim::scenario::controller::sync_pair::{
    SyncPairController, COMMANDS as SYNC_PAIR_COMMANDS,
};
use pneu_sim::scenario::{
    deep_merge, ControlBuffers, Controller as SimController, ControllerConfig, ControllerContext,
    ReferencePd, ScenarioConfig, ScenarioError,
};
use pneu_sim::SimConfigError;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};
use std::sync::Arc;

/// Reference signals and plant commands each controller kind works with
/// (what its adapter asks of the scenario).
fn interface(kind: &str) -> (&'static [&'static str], &'static [&'static str]) {
    const X_REF: &[&str] = &["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"];
    match kind {
        "sync_pair" => (X_REF, &SYNC_PAIR_COMMANDS),
        "fsbasmc" => (X_REF, &["u"]),
        "soft_rotary" => (&["theta_ref", "theta_ref_dot"], &["u1", "u2"]),
        _ => (&["x_ref"], &["u"]),
    }
}

/// Names shared by a controller and its steps.
struct Names {
    measurements: Vec<String>,
    references: Vec<String>,
    commands: Vec<String>,
    estimates: Vec<String>,
    diagnostics: Vec<String>,
}

fn names_tuple<'py>(py: Python<'py>, v: &[String]) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, v)
}

/// The `#[pymethods]` block of [`Controller`] (pyo3 reads the block before
/// macros inside it expand): the items given, then a getter per list of
/// `self.names`, as a tuple of str.
macro_rules! controller_methods {
    (
        impl $ty:ident { $($item:tt)* }
        names { $($(#[doc = $doc:literal])* $getter:ident => $field:ident),* $(,)? }
    ) => {
        #[pymethods]
        impl $ty {
            $($item)*

            $(
                $(#[doc = $doc])*
                #[getter]
                fn $getter<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
                    names_tuple(py, &self.names.$field)
                }
            )*
        }
    };
}

/// A controller of pneu-core run through the simulator's adapter, as a
/// stateful object (the kinds `sync_pair`: SYNC's two ARC motion + ARC
/// pressure controllers with synchronisation; `soft_rotary`: SOFT's ARC
/// with MPI inverse and volume estimate; `fsbasmc`: VERT's FSBASMC +
/// H-infinity; `reference_pd`: the benchmark PD).
///
/// `scenario` is a built-in scenario name (its `[controller]` section and
/// control rate are used) or scenario TOML text; `overrides` is a nested
/// dict merged into the `[controller]` section (same keys as the TOML;
/// unknown keys raise `pneu.ConfigError` naming them); `period` [s]
/// replaces the scenario's control period.
///
/// `update(measurements, reference)` runs one tick: `measurements` in the
/// order of `measurement_names` (floats; `None` for "no new reading", the
/// last one is kept; NaN is a bad sample the controller's fault guard
/// handles), `reference` in the order of `reference_names`. It returns a
/// `ControlStep` with `commands` (tuple, order `command_names`, always
/// finite and inside the actuator limits), `estimates` and `diagnostics`
/// (dicts by name, built on access). `reset()` returns to the initial state.
///
/// Example (SYNC's pair at rest, both cylinders at 0.1 m, asked to hold):
///
/// >>> import pneu
/// >>> c = pneu.Controller("sync-step")
/// >>> c.kind, len(c.measurement_names), c.command_names[0]
/// ('sync_pair', 10, 'cyl1_valve_a')
/// >>> m = [0.1, 0.0, 3e5, 3e5, 7e5] * 2
/// >>> step = c.update(m, [0.1, 0.0, 0.0, 0.0])
/// >>> len(step.commands), all(0.0 <= u <= 10.0 for u in step.commands)
/// (4, True)
#[pyclass(module = "pneu", name = "Controller", subclass)]
pub struct Controller {
    kind: String,
    config: ControllerConfig,
    period: f64,
    inner: Inner,
    names: Arc<Names>,
    /// What the controller reads and writes; estimates and diagnostics NaN
    /// before the first tick.
    buffers: ControlBuffers,
    ticks: u64,
}

/// The controller and the control period of a scenario, `overrides` (a
/// nested dict) merged into its `[controller]` table: the scenario parsed
/// and checked as the simulator does ([`ScenarioConfig`], its `[rk4]`
/// giving the period through [`Rk4`]).
fn scenario_controller(
    scenario: &str,
    overrides: Option<&Bound<'_, PyAny>>,
) -> PyResult<(ControllerConfig, f64)> {
    let text = match builtin(scenario) {
        Some(b) => b.toml,
        None if scenario.contains('\n') || scenario.contains('=') => scenario,
        None => return Err(scenario_not_found(scenario)),
    };
    let mut root: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| scenario_error(&ScenarioError::Parse(e.to_string())))?;
    let Some(toml::Value::Table(section)) = root.get_mut("controller") else {
        return Err(sim_config_error(&SimConfigError::new(
            "controller",
            "the scenario has no [controller] table",
        )));
    };
    if let Some(o) = overrides.filter(|o| !o.is_none()) {
        deep_merge(section, &crate::overrides::table("overrides", o)?);
    }
    let parsed: ScenarioConfig = config::deserialize(root).map_err(|e| sim_config_error(&e))?;
    parsed.validate().map_err(|e| sim_config_error(&e))?;
    let rk4 = Rk4::new(parsed.rk4).map_err(|e| sim_config_error(&e.prefixed("rk4")))?;
    Ok((parsed.controller, rk4.period()))
}

/// The adapters, by kind (concrete types, so that the class is `Send`).
enum Inner {
    ReferencePd(ReferencePd),
    Fsbasmc(Box<FsbasmcController>),
    SoftRotary(Box<SoftRotaryController>),
    SyncPair(Box<SyncPairController>),
}

impl Inner {
    fn get(&mut self) -> &mut dyn SimController {
        match self {
            Inner::ReferencePd(c) => c,
            Inner::Fsbasmc(c) => c.as_mut(),
            Inner::SoftRotary(c) => c.as_mut(),
            Inner::SyncPair(c) => c.as_mut(),
        }
    }
}

fn kind_of(config: &ControllerConfig) -> &'static str {
    match config {
        ControllerConfig::ReferencePd(_) => "reference_pd",
        ControllerConfig::Fsbasmc(_) => "fsbasmc",
        ControllerConfig::SoftRotary(_) => "soft_rotary",
        ControllerConfig::SyncPair(_) => "sync_pair",
        ControllerConfig::Replay(_) => "replay",
    }
}

fn build(config: &ControllerConfig, period: f64) -> PyResult<(Inner, Names)> {
    let (refs, commands) = interface(kind_of(config));
    let reference_names: Vec<String> = refs.iter().map(|s| (*s).to_owned()).collect();
    let ctx = ControllerContext {
        control_period_s: period,
        reference_names: &reference_names,
        plant_signal_names: &[],
        command_names: commands,
        seed: 0,
    };
    let err = |e: SimConfigError| sim_config_error(&e.prefixed("controller"));
    let mut inner = match config {
        ControllerConfig::ReferencePd(c) => {
            Inner::ReferencePd(ReferencePd::new(c, &ctx).map_err(err)?)
        }
        ControllerConfig::Fsbasmc(c) => {
            Inner::Fsbasmc(Box::new(FsbasmcController::new(c, &ctx).map_err(err)?))
        }
        ControllerConfig::SoftRotary(c) => {
            Inner::SoftRotary(Box::new(SoftRotaryController::new(c, &ctx).map_err(err)?))
        }
        ControllerConfig::SyncPair(c) => {
            Inner::SyncPair(Box::new(SyncPairController::new(c, &ctx).map_err(err)?))
        }
        ControllerConfig::Replay(_) => {
            return Err(sim_config_error(&SimConfigError::new(
                "controller.kind",
                "`replay` plays a recording through a scenario's plant (pneu.simulate); \
                 it is not a control law to step from Python",
            )))
        }
    };
    let c = inner.get();
    let names = Names {
        measurements: c.measurement_names(),
        references: reference_names,
        commands: commands.iter().map(|s| (*s).to_owned()).collect(),
        estimates: c.estimate_names(),
        diagnostics: c.diagnostic_names(),
    };
    Ok((inner, names))
}

/// A TOML table as a Python dict (through JSON).
fn table_to_dict<'py>(py: Python<'py>, t: &toml::Table) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(t).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.getattr("loads")?.call1((json,))
}

/// An item of a sequence argument of a tick, converted by its argument rule.
trait SequenceItem: Copy + Sized {
    /// The item `obj`, labelled `label` in errors.
    fn item(obj: &Bound<'_, PyAny>, label: &str) -> PyResult<Self>;
}

/// A reference value: a real number ([`crate::args::real`]).
impl SequenceItem for f64 {
    fn item(obj: &Bound<'_, PyAny>, label: &str) -> PyResult<Self> {
        crate::args::real(obj, label)
    }
}

/// A measurement: a real number or `None`, no reading
/// ([`crate::args::opt_real`]).
impl SequenceItem for Option<f64> {
    fn item(obj: &Bound<'_, PyAny>, label: &str) -> PyResult<Self> {
        crate::args::opt_real(obj, label)
    }
}

/// Reads the items of the sequence `obj` (the argument `name`) into `buf`
/// ([`SequenceItem`]): `TypeError` naming it unless it is a sized sequence
/// (list, tuple, numpy array, ...), `ValueError` naming it unless its
/// length is `buf.len()` (asked before any item is read, so an endless
/// iterable is refused at once). `buf` is left partly written when an item
/// is refused (the caller rejects the call then).
fn fill<T: SequenceItem>(
    obj: &Bound<'_, PyAny>,
    name: &str,
    names: &[String],
    buf: &mut [T],
) -> PyResult<()> {
    let len = buf.len();
    let wrong_type = || {
        PyTypeError::new_err(format!(
            "`{name}` must be a sequence of {len} floats ({}), got `{}`",
            names.join(", "),
            crate::args::type_name(obj)
        ))
    };
    if obj.is_instance_of::<PyString>() || !obj.hasattr("__len__")? {
        return Err(wrong_type());
    }
    let n = obj.len().map_err(|_| wrong_type())?;
    if n != len {
        return Err(PyValueError::new_err(format!(
            "`{name}` must have {len} entries ({}), got {n}",
            names.join(", ")
        )));
    }
    let mut put = |i: usize, o: &Bound<'_, PyAny>| -> PyResult<()> {
        let label = format!("{name}[{i}]");
        let slot = buf.get_mut(i).ok_or_else(|| {
            PyValueError::new_err(format!("`{name}` yields more entries than its length {n}"))
        })?;
        *slot = T::item(o, &label)?;
        Ok(())
    };
    if let Ok(l) = obj.cast::<PyList>() {
        for (i, o) in l.iter().enumerate() {
            put(i, &o)?;
        }
        return Ok(());
    }
    if let Ok(t) = obj.cast::<PyTuple>() {
        for (i, o) in t.iter().enumerate() {
            put(i, &o)?;
        }
        return Ok(());
    }
    for (i, o) in obj.try_iter().map_err(|_| wrong_type())?.enumerate() {
        put(i, &o?)?;
    }
    Ok(())
}

impl Controller {
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        measurements: &Bound<'py, PyAny>,
        reference: &Bound<'py, PyAny>,
    ) -> PyResult<()> {
        let (names, buffers) = (&self.names, &mut self.buffers);
        fill(
            measurements,
            "measurements",
            &names.measurements,
            &mut buffers.measurements,
        )?;
        fill(
            reference,
            "reference",
            &names.references,
            &mut buffers.reference,
        )?;
        let t = self.ticks as f64 * self.period;
        let _ = py;
        self.buffers.update(self.inner.get(), t);
        self.ticks += 1;
        Ok(())
    }
}

controller_methods! {
    impl Controller {
        #[new]
        #[pyo3(signature = (scenario, overrides = None, *, period = None))]
        fn new(
            #[pyo3(from_py_with = crate::args::text_arg::scenario)] scenario: String,
            overrides: Option<&Bound<'_, PyAny>>,
            #[pyo3(from_py_with = crate::args::opt_real_arg::period)] period: Option<f64>,
        ) -> PyResult<Self> {
            let (config, scenario_period) = scenario_controller(&scenario, overrides)?;
            let period = match period {
                Some(p) if p.is_finite() && p > 0.0 => p,
                Some(p) => {
                    return Err(PyValueError::new_err(format!(
                        "`period` must be finite and > 0, got {}",
                        pneu_sim::error::Num(p)
                    )))
                }
                None => scenario_period,
            };
            let (mut inner, names) = build(&config, period)?;
            let mut buffers =
                ControlBuffers::new(inner.get(), names.references.len(), names.commands.len());
            buffers.clear(f64::NAN);
            Ok(Self {
                kind: kind_of(&config).to_owned(),
                config,
                period,
                inner,
                buffers,
                names: Arc::new(names),
                ticks: 0,
            })
        }

        /// The controller kind (`sync_pair`, `soft_rotary`, `fsbasmc`, `reference_pd`).
        #[getter]
        fn kind(&self) -> &str {
            &self.kind
        }
        /// The control period [s].
        #[getter]
        fn period(&self) -> f64 {
            self.period
        }
        /// Ticks run since construction or `reset()`.
        #[getter]
        fn ticks(&self) -> u64 {
            self.ticks
        }

        /// The `[controller]` section in use (with `kind`), as a dict: paste it
        /// into a scenario file, or pass parts of it as `overrides`.
        fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
            let t = toml::Table::try_from(&self.config)
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            table_to_dict(py, &t)
        }

        /// One control tick (see the class doc); returns a `ControlStep`.
        fn update<'py>(
            &mut self,
            py: Python<'py>,
            measurements: &Bound<'py, PyAny>,
            reference: &Bound<'py, PyAny>,
        ) -> PyResult<ControlStep> {
            self.tick(py, measurements, reference)?;
            Ok(ControlStep {
                commands: self.buffers.commands.clone(),
                estimates: self.buffers.estimates.clone(),
                diagnostics: self.buffers.diagnostics.clone(),
                names: Arc::clone(&self.names),
            })
        }

        /// One control tick returning only the commands (a tuple, order
        /// `command_names`); the fast path for a plant loop in Python.
        fn step<'py>(
            &mut self,
            py: Python<'py>,
            measurements: &Bound<'py, PyAny>,
            reference: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, PyTuple>> {
            self.tick(py, measurements, reference)?;
            PyTuple::new(py, &self.buffers.commands)
        }

        /// Back to the initial state (the controller is rebuilt from its config).
        fn reset(&mut self) -> PyResult<()> {
            let (inner, _) = build(&self.config, self.period)?;
            self.inner = inner;
            self.ticks = 0;
            self.buffers.clear(f64::NAN);
            Ok(())
        }

        fn __repr__(&self) -> String {
            format!("Controller(kind={:?}, period={})", self.kind, self.period)
        }
    }
    names {
        /// Names of the measurements `update` takes, in order.
        measurement_names => measurements,
        /// Names of the reference signals `update` takes, in order.
        reference_names => references,
        /// Names of the commands, in the order of `ControlStep.commands`.
        command_names => commands,
        /// Names of the parameter estimates.
        estimate_names => estimates,
        /// Names of the diagnostics (the terms of the law).
        diagnostic_names => diagnostics,
    }
}

/// What one `Controller.update` returned: `commands` (tuple, order
/// `command_names`), and `estimates` / `diagnostics` as dicts by name
/// (built when read), or all three as one dict with `as_dict()`.
#[pyclass(module = "pneu", name = "ControlStep", frozen)]
pub struct ControlStep {
    commands: Vec<f64>,
    estimates: Vec<f64>,
    diagnostics: Vec<f64>,
    names: Arc<Names>,
}

fn named<'py>(py: Python<'py>, names: &[String], values: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in names.iter().zip(values) {
        d.set_item(k, *v)?;
    }
    Ok(d)
}

#[pymethods]
impl ControlStep {
    /// The commands, in the order of `Controller.command_names`.
    #[getter]
    fn commands<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, &self.commands)
    }
    /// The parameter estimates by name.
    #[getter]
    fn estimates<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.names.estimates, &self.estimates)
    }
    /// The diagnostics (terms of the law, flags) by name.
    #[getter]
    fn diagnostics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        named(py, &self.names.diagnostics, &self.diagnostics)
    }
    /// Commands, estimates and diagnostics in one dict by name.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = named(py, &self.names.commands, &self.commands)?;
        for (k, v) in self.names.estimates.iter().zip(&self.estimates) {
            d.set_item(k, *v)?;
        }
        for (k, v) in self.names.diagnostics.iter().zip(&self.diagnostics) {
            d.set_item(k, *v)?;
        }
        Ok(d)
    }
    fn __repr__(&self) -> String {
        format!("ControlStep(commands={:?})", self.commands)
    }
}
