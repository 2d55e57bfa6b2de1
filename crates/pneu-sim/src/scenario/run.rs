//! The run loop: one control tick after another, from a validated scenario
//! to a summary.
//!
//! Per tick `k` at `t = k / control_rate_hz`:
//!
//! 1. the fault schedule moves to `t` (transitions go to the summary and the
//!    `/fault_events` channel); the loads and supply pressures, passed
//!    through it, are set on the plant;
//! 2. the reference is evaluated at `t`; the true plant signals are read;
//!    each measured signal goes through its [`Sensor`] and the sensor faults;
//! 3. the controller computes the commands, which go through the valve
//!    faults (a stuck valve freezes its command);
//! 4. one message per channel is logged (if a log is given) and each metric
//!    takes its sample, all at time `t`;
//! 5. the plant integrates to `t + 1 / control_rate_hz` with the commands
//!    held ([`crate::rk4::Rk4::advance`]).
//!
//! The loop allocates nothing per tick (fault transitions excepted). It
//! stops early when the [`StopFlag`] is set (the summary says
//! `interrupted`) or when the plant diverges ([`RunError::Diverged`]); in
//! every case the log is finished, so the MCAP file is complete and indexed
//! up to the last tick run.

use crate::error::SimConfigError;
use crate::fault::{fault_record_schema, FaultRecord, FaultSchedule, FaultTargets};
use crate::log::{ChannelId, LogError, LogSummary, McapLogger, SignalSink, StopFlag};
use crate::metrics::{MetricId, Metrics};
use crate::plant::{OutsideDomain, PlantModel};
use crate::rk4::Rk4;
use crate::scenario::{
    ControlBuffers, Controller, ControllerContext, MetricSignal, MetricSpec, Reference, Sampling,
    ScenarioConfig, Source,
};
use crate::sensor::{derive_seed, Sensor, SensorConfig};
use crate::text::excerpt;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

mod log_fields;

/// What a finished (or interrupted) run reports: `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSummary {
    /// The scenario's name.
    pub scenario: String,
    /// Simulated time (s): ticks run times the control period.
    pub duration_s: f64,
    /// Control rate (Hz).
    pub control_rate_hz: f64,
    /// Wall-clock time of the simulation loop (s) and, for a logged run, of
    /// finishing its log (the last chunks' compression, the MCAP summary):
    /// no setup, no summary file writing.
    pub wall_time_s: f64,
    /// The figures of merit, flat with dotted keys; NaN (a diverged signal,
    /// no samples) is written as `null`.
    pub metrics: BTreeMap<String, f64>,
    /// Every fault transition, in order.
    pub faults: Vec<FaultRecord>,
    /// Control ticks run.
    pub ticks: u64,
    /// True when the run was stopped by the stop flag (Ctrl-C) before the
    /// end.
    pub interrupted: bool,
    /// The true plant signals at the end of the run, by name (SI).
    pub final_state: BTreeMap<String, f64>,
}

/// Why a run stopped with an error.
#[derive(Debug)]
pub enum RunError {
    /// The plant state became NaN or infinite, or left its physical domain
    /// (an absolute pressure at or below 0 Pa).
    Diverged {
        /// Start time of the RK4 substep that failed (s); for a state that
        /// left its domain, the start of the tick after which it was seen.
        t_s: f64,
        /// The state component that became non-finite or left its domain.
        component: String,
        /// `None`: the component became non-finite; else the domain it
        /// left and its value.
        outside: Option<OutsideDomain>,
        /// Ticks run (and logged) before the failure, the failing one
        /// included.
        ticks: u64,
        /// The finished log, if a log was written.
        log: Option<LogSummary>,
    },
    /// Writing the log failed.
    Log(LogError),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Diverged {
                t_s,
                component,
                outside,
                ticks,
                log,
            } => {
                let tick = ticks.saturating_sub(1);
                let t = crate::error::Num(*t_s);
                match outside {
                    None => write!(
                        f,
                        "the plant diverged: state `{component}` became NaN or infinite in the RK4 \
                         step starting at t = {t} s (tick {tick})"
                    )?,
                    Some(o) => write!(
                        f,
                        "the plant diverged: state `{component}` left its physical domain ({}), \
                         got {}, in the tick starting at t = {t} s (tick {tick})",
                        o.domain,
                        crate::error::Num(o.value)
                    )?,
                }
                if let Some(l) = log {
                    if let Some(p) = &l.path {
                        write!(
                            f,
                            "; the log {} holds the {ticks} ticks up to it",
                            p.display()
                        )?;
                    }
                }
                Ok(())
            }
            RunError::Log(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<LogError> for RunError {
    fn from(e: LogError) -> Self {
        RunError::Log(e)
    }
}

/// Options of [`Simulation::run`].
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Polled once per tick; when set, the run stops and finishes its log.
    pub stop: Option<StopFlag>,
    /// Called with `(ticks done, total ticks)` every `progress_every` ticks
    /// and at the end.
    pub progress: Option<&'a mut dyn FnMut(u64, u64)>,
    /// Ticks between progress calls (0: 1000).
    pub progress_every: u64,
}

/// Where a metric's value sits in the tick buffers.
#[derive(Debug, Clone, Copy)]
enum Slot {
    Reference(usize),
    Plant(usize),
    Measurement(usize),
    Command(usize),
    Estimate(usize),
    Diagnostic(usize),
}

#[derive(Debug, Clone, Copy)]
struct ResolvedMetric {
    id: MetricId,
    a: Slot,
    b: Option<Slot>,
    sampling: Sampling,
}

/// The per-tick signal buffers, allocated once.
#[derive(Debug, Default)]
struct Buffers {
    /// What the controller reads and writes: its measurements, then those
    /// of the other configured sensors.
    control: ControlBuffers,
    plant: Vec<f64>,
    /// Measurements as logged (NaN where `None`).
    measurement_log: Vec<f64>,
    applied: Vec<f64>,
    /// Commands then applied commands, as logged.
    command_log: Vec<f64>,
    flags: Vec<f64>,
    loads: Vec<f64>,
    supplies: Vec<f64>,
}

impl Buffers {
    fn get(&self, slot: Slot) -> f64 {
        let pick = |v: &[f64], i: usize| v.get(i).copied().unwrap_or(f64::NAN);
        let c = &self.control;
        match slot {
            Slot::Reference(i) => pick(&c.reference, i),
            Slot::Plant(i) => pick(&self.plant, i),
            Slot::Measurement(i) => c.measurements.get(i).copied().flatten().unwrap_or(f64::NAN),
            Slot::Command(i) => pick(&c.commands, i),
            Slot::Estimate(i) => pick(&c.estimates, i),
            Slot::Diagnostic(i) => pick(&c.diagnostics, i),
        }
    }
}

/// The names of every signal group (the log's channel fields).
#[derive(Debug, Clone, Default)]
struct Names {
    reference: Vec<String>,
    plant: Vec<String>,
    measurement: Vec<String>,
    commands: Vec<String>,
    estimates: Vec<String>,
    diagnostics: Vec<String>,
    /// The diagnostics computed from measurements
    /// ([`Controller::lost_reading_diagnostics`]).
    lost_diagnostics: Vec<String>,
    /// The `/faults` fields: [`FAULTS_ACTIVE_FIELD`] when the scenario has
    /// faults, else none.
    flags: Vec<String>,
}

/// The field of the `/faults` channel: how many of the scenario's faults
/// are active on the tick (which ones: their start and end records on
/// `/fault_events`), so that the channel's schema and messages have the
/// same size whatever the number of faults.
pub const FAULTS_ACTIVE_FIELD: &str = "active";

/// A scenario built and validated, ready to run once.
pub struct Simulation {
    config: ScenarioConfig,
    rk: Rk4,
    ticks: u64,
    plant: Box<dyn PlantModel>,
    controller: Box<dyn Controller>,
    reference: Box<dyn Reference>,
    sensors: Vec<Sensor>,
    /// Plant-signal index of each sensor.
    sensor_signal: Vec<usize>,
    faults: FaultSchedule,
    metrics: Metrics,
    resolved: Vec<ResolvedMetric>,
    nominal_loads: Vec<f64>,
    nominal_supplies: Vec<f64>,
    atmosphere: f64,
    names: Names,
    buf: Buffers,
}

impl fmt::Debug for Simulation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Simulation")
            .field("scenario", &self.config.name)
            .field("ticks", &self.ticks)
            .finish_non_exhaustive()
    }
}

fn resolve(source: &Source, names: &Names) -> Result<Slot, SimConfigError> {
    let find = |list: &[String], name: &str, what: &str, wrap: fn(usize) -> Slot| {
        list.iter()
            .position(|n| n == name)
            .map(wrap)
            .ok_or_else(|| {
                SimConfigError::new(
                    "metrics",
                    format!(
                        "a metric reads the {what} `{name}`, which does not exist (known: {})",
                        list.join(", ")
                    ),
                )
            })
    };
    match source {
        Source::Reference(n) => find(&names.reference, n, "reference signal", Slot::Reference),
        Source::Plant(n) => find(&names.plant, n, "plant signal", Slot::Plant),
        Source::Measurement(n) => find(&names.measurement, n, "measurement", Slot::Measurement),
        Source::Command(n) => find(&names.commands, n, "command", Slot::Command),
        Source::Estimate(n) => find(&names.estimates, n, "estimate", Slot::Estimate),
        Source::Diagnostic(n) => find(&names.diagnostics, n, "diagnostic", Slot::Diagnostic),
    }
}

impl Simulation {
    /// Validates every part of `config` and builds the simulation: the
    /// plant, the RK4 grid (and that the plant accepts its step), the
    /// reference, the controller, a sensor for each measured signal, the
    /// fault schedule against the scenario's targets, and the metrics.
    /// Errors name the full key path (`plant.valve.b`, `sensors.x.noise_std`,
    /// `faults[0].target`) and the allowed range. Nothing is written
    /// anywhere.
    pub fn new(config: &ScenarioConfig) -> Result<Self, SimConfigError> {
        config.validate()?;
        let rk = Rk4::new(config.rk4).map_err(|e| e.prefixed("rk4"))?;
        let plant = config.plant.build().map_err(|e| e.prefixed("plant"))?;
        plant
            .check_step(rk.step_size())
            .map_err(|e| e.prefixed("plant"))?;
        let reference = config
            .reference
            .build()
            .map_err(|e| e.prefixed("reference"))?;
        let reference_names = reference.names();
        let ctx = ControllerContext {
            control_period_s: rk.period(),
            reference_names: &reference_names,
            plant_signal_names: plant.signal_names(),
            command_names: plant.command_names(),
            seed: config.seed,
        };
        let controller = config
            .controller
            .build(&ctx)
            .map_err(|e| e.prefixed("controller"))?;
        controller
            .check_run(config.ticks(), config.plant.kind())
            .map_err(|e| e.prefixed("controller"))?;
        let command_ranges = plant.command_ranges();
        for limits in controller.output_limits() {
            let name = plant.command_names().get(limits.command).copied();
            if let (Some(name), Some(&range)) = (name, command_ranges.get(limits.command)) {
                limits
                    .check(name, range)
                    .map_err(|e| e.prefixed("controller"))?;
            }
        }
        let plant_names: Vec<String> = plant
            .signal_names()
            .iter()
            .map(|s| (*s).to_owned())
            .collect();
        // Measurements: the controller's, then any other configured sensor.
        let mut measured = controller.measurement_names();
        for name in &measured {
            if !plant_names.contains(name) {
                return Err(SimConfigError::new(
                    "controller.kind",
                    format!(
                        "measures `{name}`, which the plant does not have (plant signals: {})",
                        plant_names.join(", ")
                    ),
                ));
            }
        }
        for name in config.sensors.keys() {
            if !plant_names.contains(name) {
                return Err(SimConfigError::new(
                    format!("sensors.{}", excerpt(name)),
                    format!(
                        "is not a plant signal (plant signals: {})",
                        plant_names.join(", ")
                    ),
                ));
            }
            if !measured.contains(name) {
                measured.push(name.clone());
            }
        }
        let ideal = SensorConfig::default();
        let mut sensors = Vec::with_capacity(measured.len());
        let mut sensor_signal = Vec::with_capacity(measured.len());
        for name in &measured {
            let cfg = config.sensors.get(name).unwrap_or(&ideal);
            let seed = derive_seed(config.seed, &format!("sensor.{name}"));
            sensors.push(
                Sensor::new(cfg, rk.period(), seed)
                    .map_err(|e| e.prefixed(&format!("sensors.{name}")))?,
            );
            sensor_signal.push(plant_names.iter().position(|n| n == name).unwrap_or(0));
        }
        let sensor_refs: Vec<&str> = measured.iter().map(String::as_str).collect();
        let load_ranges = plant.load_ranges();
        let signal_spans = plant.signal_spans();
        let sensor_spans: Vec<Option<f64>> = sensor_signal
            .iter()
            .map(|&i| signal_spans.get(i).copied().flatten())
            .collect();
        let targets = FaultTargets {
            sensors: &sensor_refs,
            loads: plant.load_names(),
            supplies: plant.supply_names(),
            valves: plant.command_names(),
            load_ranges: &load_ranges,
            valve_ranges: &command_ranges,
            sensor_spans: &sensor_spans,
        };
        let faults = FaultSchedule::new(&config.faults, &targets, config.seed)?;
        let names = Names {
            reference: reference_names.clone(),
            plant: plant_names,
            measurement: measured,
            commands: plant
                .command_names()
                .iter()
                .map(|s| (*s).to_owned())
                .collect(),
            estimates: controller.estimate_names(),
            diagnostics: controller.diagnostic_names(),
            lost_diagnostics: controller.lost_reading_diagnostics(),
            flags: if faults.events().is_empty() {
                Vec::new()
            } else {
                vec![FAULTS_ACTIVE_FIELD.to_owned()]
            },
        };
        let mut metrics = Metrics::new();
        let mut resolved = Vec::new();
        let specs: Vec<MetricSpec> = controller
            .metrics()
            .into_iter()
            .chain(plant.metrics())
            .collect();
        for spec in &specs {
            let id = metrics
                .add(&spec.outputs, spec.scale)
                .map_err(|e| SimConfigError::new("metrics", e.to_string()))?;
            let (a, b) = match &spec.signal {
                MetricSignal::Value(s) => (resolve(s, &names)?, None),
                MetricSignal::Difference(x, y) => (resolve(x, &names)?, Some(resolve(y, &names)?)),
            };
            resolved.push(ResolvedMetric {
                id,
                a,
                b,
                sampling: spec.sampling,
            });
        }
        let mut control = ControlBuffers::new(
            controller.as_ref(),
            names.reference.len(),
            names.commands.len(),
        );
        control.measurements.resize(names.measurement.len(), None);
        let buf = Buffers {
            control,
            plant: vec![0.0; names.plant.len()],
            measurement_log: vec![0.0; names.measurement.len()],
            applied: vec![0.0; names.commands.len()],
            command_log: vec![0.0; 2 * names.commands.len()],
            flags: vec![0.0; names.flags.len()],
            loads: vec![0.0; plant.load_names().len()],
            supplies: vec![0.0; plant.supply_names().len()],
        };
        Ok(Self {
            ticks: config.ticks(),
            config: config.clone(),
            rk,
            nominal_loads: plant.nominal_loads(),
            nominal_supplies: plant.nominal_supplies(),
            atmosphere: plant.atmosphere(),
            plant,
            controller,
            reference,
            sensors,
            sensor_signal,
            faults,
            metrics,
            resolved,
            names,
            buf,
        })
    }

    /// The scenario.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }

    /// Control ticks the run will take.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The log channels a run writes, with their field names: one message
    /// per tick on each. `/estimates`, `/diagnostics` and `/faults` exist
    /// only when they have fields; a scenario with faults also has the
    /// event channel `/fault_events` (one message per transition).
    pub fn channels(&self) -> Vec<(&'static str, Vec<String>)> {
        let n = &self.names;
        let mut commands = n.commands.clone();
        commands.extend(n.commands.iter().map(|c| format!("{c}_applied")));
        let mut out = vec![
            ("/reference", n.reference.clone()),
            ("/measurement", n.measurement.clone()),
            ("/plant", n.plant.clone()),
            ("/command", commands),
        ];
        for (topic, list) in [
            ("/estimates", &n.estimates),
            ("/diagnostics", &n.diagnostics),
            ("/faults", &n.flags),
        ] {
            if !list.is_empty() {
                out.push((topic, list.clone()));
            }
        }
        out
    }

    /// Runs every tick without a log (see [`run`](Self::run)).
    pub fn run_unlogged(self, options: RunOptions<'_>) -> Result<RunSummary, RunError> {
        self.run::<McapLogger<std::io::Cursor<Vec<u8>>>>(None, options)
    }

    /// Runs the scenario (module doc), writing one message per channel per
    /// tick to `log` if given (an MCAP file, an in-memory
    /// [`crate::record::Recorder`], or both through a
    /// [`crate::record::Tee`]), and returns the summary. The log is finished
    /// before returning, whatever happens (its own write errors aside).
    pub fn run<S: SignalSink>(
        mut self,
        mut log: Option<&mut S>,
        mut options: RunOptions<'_>,
    ) -> Result<RunSummary, RunError> {
        let channels = match log.as_deref_mut() {
            Some(l) => Some(self.open_channels(l)?),
            None => None,
        };
        let every = if options.progress_every == 0 {
            1000
        } else {
            options.progress_every
        };
        let mut records: Vec<FaultRecord> = Vec::new();
        let mut interrupted = false;
        let mut done = 0u64;
        let start = Instant::now();
        for k in 0..self.ticks {
            if options
                .stop
                .as_ref()
                .is_some_and(StopFlag::is_stop_requested)
            {
                interrupted = true;
                break;
            }
            let t = self.rk.tick_time(k);
            if !self.faults.update(t).is_empty() {
                self.record_transitions(&mut records, log.as_deref_mut(), channels.as_ref(), t)?;
            }
            self.tick_signals(t);
            if let (Some(l), Some(ch)) = (log.as_deref_mut(), channels.as_ref()) {
                if let Err(e) = self.write_tick(l, ch, t) {
                    let _ = l.finish();
                    return Err(e.into());
                }
            }
            self.sample_metrics();
            done = k + 1;
            let failed = match self.plant.advance(&self.rk, t, &self.buf.applied) {
                Err(d) => Some((d.t, d.component, None)),
                Ok(()) => self
                    .plant
                    .outside_domain()
                    .map(|o| (t, o.component, Some(o))),
            };
            if let Some((t_s, index, outside)) = failed {
                let summary = match log.as_deref_mut() {
                    Some(l) => Some(l.finish()?),
                    None => None,
                };
                let component = self
                    .plant
                    .state_names()
                    .get(index)
                    .map_or_else(|| format!("#{index}"), |s| (*s).to_owned());
                return Err(RunError::Diverged {
                    t_s,
                    component,
                    outside,
                    ticks: done,
                    log: summary,
                });
            }
            if done % every == 0 {
                if let Some(p) = options.progress.as_deref_mut() {
                    p(done, self.ticks);
                }
            }
        }
        // The log's last chunks are compressed and its summary written in
        // `finish`: part of what a logged run costs, so inside the timing.
        if let Some(l) = log {
            l.finish()?;
        }
        let wall_time_s = start.elapsed().as_secs_f64();
        if let Some(p) = options.progress.as_deref_mut() {
            p(done, self.ticks);
        }
        // Final values: the plant after the last period.
        self.plant.read_signals(&mut self.buf.plant);
        for m in &self.resolved {
            if m.sampling == Sampling::Final {
                let v = self.value(m);
                self.metrics.push(m.id, v);
            }
        }
        let final_state = self
            .names
            .plant
            .iter()
            .cloned()
            .zip(self.buf.plant.iter().copied())
            .collect();
        Ok(RunSummary {
            scenario: self.config.name.clone(),
            duration_s: done as f64 * self.rk.period(),
            control_rate_hz: self.config.rk4.control_rate_hz,
            wall_time_s,
            metrics: self.metrics.summary(),
            faults: records,
            ticks: done,
            interrupted,
            final_state,
        })
    }

    fn value(&self, m: &ResolvedMetric) -> f64 {
        let a = self.buf.get(m.a);
        match m.b {
            Some(b) => a - self.buf.get(b),
            None => a,
        }
    }

    /// Steps 1-3 of the module doc (boundary, reference, sensors,
    /// controller, valve faults) for the tick at `t`.
    fn tick_signals(&mut self, t: f64) {
        let buf = &mut self.buf;
        for (i, (l, n)) in buf.loads.iter_mut().zip(&self.nominal_loads).enumerate() {
            *l = self.faults.load(i, *n);
        }
        for (i, (s, n)) in buf
            .supplies
            .iter_mut()
            .zip(&self.nominal_supplies)
            .enumerate()
        {
            *s = self.faults.supply_pressure(i, *n, self.atmosphere);
        }
        self.plant.set_boundary(&buf.loads, &buf.supplies);
        self.reference.eval(t, &mut buf.control.reference);
        self.plant.read_signals(&mut buf.plant);
        for (i, sensor) in self.sensors.iter_mut().enumerate() {
            let truth = buf.plant[self.sensor_signal[i]];
            let reading = self.faults.apply_sensor(i, sensor.sample(truth));
            buf.control.measurements[i] = reading;
            buf.measurement_log[i] = reading.unwrap_or(f64::NAN);
        }
        buf.control.update(self.controller.as_mut(), t);
        let commands = &buf.control.commands;
        let n = commands.len();
        for (j, (a, c)) in buf.applied.iter_mut().zip(commands).enumerate() {
            *a = self.faults.apply_command(j, *c);
        }
        buf.command_log[..n].copy_from_slice(commands);
        buf.command_log[n..].copy_from_slice(&buf.applied);
    }

    fn sample_metrics(&mut self) {
        for i in 0..self.resolved.len() {
            let m = self.resolved[i];
            if m.sampling == Sampling::EveryTick {
                let v = self.value(&m);
                self.metrics.push(m.id, v);
            }
        }
    }

    fn record_transitions<S: SignalSink>(
        &mut self,
        records: &mut Vec<FaultRecord>,
        log: Option<&mut S>,
        channels: Option<&Channels>,
        t: f64,
    ) -> Result<(), RunError> {
        let new: Vec<FaultRecord> = self
            .faults
            .transitions()
            .iter()
            .filter_map(|tr| self.faults.record(tr))
            .collect();
        if let (Some(l), Some(Some(ev))) = (log, channels.map(|c| c.events)) {
            for r in &new {
                if let Err(e) = l.write_json(ev, t, r) {
                    let _ = l.finish();
                    return Err(e.into());
                }
            }
        }
        records.extend(new);
        Ok(())
    }

    fn open_channels<S: SignalSink>(&self, log: &mut S) -> Result<Channels, LogError> {
        let mut meta = BTreeMap::new();
        meta.insert("scenario".to_owned(), self.config.name.clone());
        meta.insert("seed".to_owned(), self.config.seed.to_string());
        meta.insert("ticks".to_owned(), self.ticks.to_string());
        meta.insert("toml".to_owned(), self.config.to_toml());
        log.write_metadata("pneu.scenario", &meta)?;
        let mut numeric = Vec::new();
        for (topic, fields) in self.log_fields() {
            numeric.push((topic, log.add_fields_channel(topic, &fields)?));
        }
        let events = if self.faults.events().is_empty() {
            None
        } else {
            Some(log.add_json_channel(
                "/fault_events",
                "pneu.fault_event",
                &fault_record_schema(),
            )?)
        };
        Ok(Channels { numeric, events })
    }

    fn write_tick<S: SignalSink>(
        &mut self,
        log: &mut S,
        ch: &Channels,
        t: f64,
    ) -> Result<(), LogError> {
        if let Some(active) = self.buf.flags.first_mut() {
            *active = self.faults.active().len() as f64;
        }
        let b = &self.buf;
        for (topic, id) in &ch.numeric {
            let values: &[f64] = match *topic {
                "/reference" => &b.control.reference,
                "/measurement" => &b.measurement_log,
                "/plant" => &b.plant,
                "/command" => &b.command_log,
                "/estimates" => &b.control.estimates,
                "/diagnostics" => &b.control.diagnostics,
                _ => &b.flags,
            };
            log.write(*id, t, values)?;
        }
        Ok(())
    }
}

/// The channels of one run's log.
struct Channels {
    numeric: Vec<(&'static str, ChannelId)>,
    events: Option<ChannelId>,
}

/// Runs every case of `config` ([`ScenarioConfig::expand_cases`]) one after
/// the other and merges their summaries into one: metric and final-state
/// keys prefixed with `CASE.`, fault records in run order, `duration_s` and
/// `ticks` summed over the cases, `wall_time_s` summed, `interrupted` if any
/// case was. `log` is called with each case's name and built simulation and
/// runs it (logged or not); a scenario without cases is one run with no
/// prefix. Everything is validated before the first case runs.
pub fn run_cases(
    config: &ScenarioConfig,
    mut run_one: impl FnMut(&str, Simulation) -> Result<RunSummary, RunError>,
) -> Result<Result<RunSummary, RunError>, SimConfigError> {
    let cases = config.expand_cases()?;
    let mut sims = Vec::with_capacity(cases.len());
    for (name, c) in &cases {
        let sim = Simulation::new(c).map_err(|e| {
            if name.is_empty() {
                e
            } else {
                e.prefixed(&format!("cases.{name}"))
            }
        })?;
        sims.push((name.clone(), sim));
    }
    let mut merged = RunSummary {
        scenario: config.name.clone(),
        duration_s: 0.0,
        control_rate_hz: config.rk4.control_rate_hz,
        wall_time_s: 0.0,
        metrics: BTreeMap::new(),
        faults: Vec::new(),
        ticks: 0,
        interrupted: false,
        final_state: BTreeMap::new(),
    };
    for (name, sim) in sims {
        let s = match run_one(&name, sim) {
            Ok(s) => s,
            Err(e) => return Ok(Err(e)),
        };
        let key = |k: &str| crate::metrics::key(&name, k);
        merged.duration_s += s.duration_s;
        merged.wall_time_s += s.wall_time_s;
        merged.ticks += s.ticks;
        merged
            .metrics
            .extend(s.metrics.iter().map(|(k, v)| (key(k), *v)));
        merged
            .final_state
            .extend(s.final_state.iter().map(|(k, v)| (key(k), *v)));
        merged.faults.extend(s.faults);
        if s.interrupted {
            merged.interrupted = true;
            break;
        }
    }
    Ok(Ok(merged))
}

/// The log file of case `case` (what `pneu-sim run --out` and the Python
/// `simulate(out=...)` write): `out` itself for a plain run (empty name), else
/// `out` with `.CASE` before its extension (`soft-rotary.a1.fixed.mcap`).
pub fn case_log_path(out: &Path, case: &str) -> PathBuf {
    if case.is_empty() {
        return out.to_path_buf();
    }
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = out
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    out.with_file_name(format!("{stem}.{case}{ext}"))
}
