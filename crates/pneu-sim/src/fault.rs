//! Injected faults with start and end times.
//!
//! A scenario lists its faults as a TOML array; each entry has a `kind`, the
//! `target` signal it acts on, a window `[start_s, end_s)` within [0, 1e6] s
//! (no `end_s`: permanent) and the parameters of its kind:
//!
//! ```toml
//! [[faults]]                  # SOFT scenario a2: a hand in the ToF beam
//! kind = "disturbance"
//! target = "tof"
//! start_s = 4.0
//! end_s = 6.0
//! amplitude = 0.03            # spikes uniform in [-0.03, 0.03] (signal unit)
//! probability = 0.3           # per sensor reading
//! cause = "hand in the ToF beam (SOFT a2)"
//!
//! [[faults]]                  # SOFT b1 -> b2
//! kind = "load_step"
//! target = "load"
//! start_s = 10.0
//! value = 0.9                 # N m while active (replaces the nominal 0.5)
//! ```
//!
//! | kind           | target class | parameters | effect while active |
//! |----------------|--------------|------------|---------------------|
//! | `dropout`      | sensor | - | no reading (`None`) |
//! | `nan`          | sensor | - | each reading is NaN |
//! | `stuck_sensor` | sensor | - | each reading repeats the last reading before the onset |
//! | `disturbance`  | sensor | `amplitude` in (0, the sensor's span], `probability` in (0, 1] | with that probability per reading, a spike uniform in `[-amplitude, amplitude]` is added |
//! | `load_step`    | load   | `value` in the load's range | the load is `value` instead of its nominal |
//! | `supply_drop`  | supply | `fraction` in [0, 1] | the supply gauge pressure is scaled by `fraction` (0: atmosphere) |
//! | `stuck_valve`  | valve  | `value` (optional) in the valve's command range | the command is frozen at `value`, or at the last command before the onset |
//!
//! The ranges come from the plant: a load's and a valve's from
//! [`PlantModel::load_ranges`](crate::plant::PlantModel::load_ranges) and
//! [`command_ranges`](crate::plant::PlantModel::command_ranges), a
//! sensor's span from
//! [`signal_spans`](crate::plant::PlantModel::signal_spans) (the stroke for a
//! position, 0 to the supply for a pressure, the rotation range for an
//! angle, 0 to the farthest distance for the ToF; a velocity has none and
//! takes any finite amplitude): a spike wider than the whole range of the
//! signal is bad input, refused with the key (`faults[0].amplitude`) and
//! the range.
//!
//! Every entry may also have a `cause` (free text for the log; by default
//! `"<kind> on <target>"`). The names of the targets are the caller's: the
//! scenario passes its sensors, loads, supplies and valves as
//! [`FaultTargets`], and a name that is not there (or is there in another
//! class) is rejected with the key (`faults[1].target`) and the known names.
//!
//! Per tick the simulation calls [`FaultSchedule::update`] with the tick
//! time, which returns the start and end [`Transition`]s of that tick (for the
//! log and `summary.json`, see [`FaultSchedule::record`]), then routes each
//! sensor reading through [`FaultSchedule::apply_sensor`], each valve command
//! through [`FaultSchedule::apply_command`], and asks [`FaultSchedule::load`]
//! and [`FaultSchedule::supply_pressure`] for the boundary conditions. Nothing
//! allocates per tick: targets are resolved to indices at construction and
//! the transition buffer has its final capacity.
//!
//! Faults on the same target apply in the order they are listed.

use crate::config::{check_pos_within, check_range, check_within};
use crate::error::{check_finite, check_in_closed, check_positive, SimConfigError};
use crate::sensor::derive_seed;
use crate::text::excerpt;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The latest fault time (s): `start_s` and `end_s` are in [0, 1e6], the
/// span of the longest scenario.
pub const MAX_TIME_S: f64 = 1.0e6;

/// The kinds of fault, as spelled in TOML (`kind = "stuck_sensor"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultType {
    /// Sensor delivers no reading.
    Dropout,
    /// Sensor delivers NaN.
    Nan,
    /// Sensor repeats its last reading.
    StuckSensor,
    /// Random spikes are added to the sensor's readings.
    Disturbance,
    /// The load takes a new value.
    LoadStep,
    /// The supply pressure drops.
    SupplyDrop,
    /// The valve command is frozen.
    StuckValve,
}

impl FaultType {
    /// The TOML spelling.
    pub const fn name(self) -> &'static str {
        match self {
            FaultType::Dropout => "dropout",
            FaultType::Nan => "nan",
            FaultType::StuckSensor => "stuck_sensor",
            FaultType::Disturbance => "disturbance",
            FaultType::LoadStep => "load_step",
            FaultType::SupplyDrop => "supply_drop",
            FaultType::StuckValve => "stuck_valve",
        }
    }

    /// Which class of signal the kind acts on.
    pub const fn target_class(self) -> TargetClass {
        match self {
            FaultType::Dropout
            | FaultType::Nan
            | FaultType::StuckSensor
            | FaultType::Disturbance => TargetClass::Sensor,
            FaultType::LoadStep => TargetClass::Load,
            FaultType::SupplyDrop => TargetClass::Supply,
            FaultType::StuckValve => TargetClass::Valve,
        }
    }

    /// The parameter keys the kind accepts.
    pub const fn parameters(self) -> &'static [&'static str] {
        match self {
            FaultType::Dropout | FaultType::Nan | FaultType::StuckSensor => &[],
            FaultType::Disturbance => &["amplitude", "probability"],
            FaultType::LoadStep | FaultType::StuckValve => &["value"],
            FaultType::SupplyDrop => &["fraction"],
        }
    }
}

/// The classes of signal a fault can target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetClass {
    /// A measured signal (readings pass through [`FaultSchedule::apply_sensor`]).
    Sensor,
    /// An external load force or torque.
    Load,
    /// A supply pressure.
    Supply,
    /// A valve command.
    Valve,
}

impl TargetClass {
    /// Singular noun for messages.
    pub const fn noun(self) -> &'static str {
        match self {
            TargetClass::Sensor => "sensor",
            TargetClass::Load => "load",
            TargetClass::Supply => "supply",
            TargetClass::Valve => "valve",
        }
    }

    const ALL: [TargetClass; 4] = [
        TargetClass::Sensor,
        TargetClass::Load,
        TargetClass::Supply,
        TargetClass::Valve,
    ];
}

/// The signal names a scenario offers as fault targets, by class. The index
/// of a name in its list is the index the runtime queries use
/// ([`FaultSchedule::apply_sensor`]`(i, ..)` for `sensors[i]`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FaultTargets<'a> {
    /// Measured signals (`"x"`, `"p_a"`, `"tof"`).
    pub sensors: &'a [&'a str],
    /// External loads (`"load"`).
    pub loads: &'a [&'a str],
    /// Supply pressures (`"supply"`).
    pub supplies: &'a [&'a str],
    /// Valve commands (`"u_a"`, `"u_b"`).
    pub valves: &'a [&'a str],
    /// The range `[min, max]` of each load (a `load_step` value must lie
    /// in it); a load without an entry takes any finite value.
    pub load_ranges: &'a [[f64; 2]],
    /// The range `[min, max]` of each valve command (a `stuck_valve` value
    /// must lie in it); a valve without an entry takes any finite value.
    pub valve_ranges: &'a [[f64; 2]],
    /// The width of each sensor's physical range (a `disturbance` amplitude
    /// must lie in `(0, span]`); a sensor without an entry, or with `None`,
    /// takes any finite amplitude `> 0`.
    pub sensor_spans: &'a [Option<f64>],
}

impl<'a> FaultTargets<'a> {
    /// The names of one class.
    pub fn of(&self, class: TargetClass) -> &'a [&'a str] {
        match class {
            TargetClass::Sensor => self.sensors,
            TargetClass::Load => self.loads,
            TargetClass::Supply => self.supplies,
            TargetClass::Valve => self.valves,
        }
    }
}

/// One `[[faults]]` entry as read from TOML (see the module doc for the
/// keys of each kind). Validated by [`FaultSchedule::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultEventConfig {
    /// The kind of fault.
    pub kind: FaultType,
    /// The target signal's name (one of the caller's [`FaultTargets`]).
    pub target: String,
    /// Onset time (s), in [0, 1e6].
    pub start_s: f64,
    /// End time (s), in (start_s, 1e6]; absent: the fault is permanent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_s: Option<f64>,
    /// `disturbance`: largest spike magnitude (signal unit), in (0, span]
    /// where span is the width of the sensor's physical range.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// `disturbance`: probability that a reading gets a spike, in (0, 1].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub probability: Option<f64>,
    /// `load_step`: the load while active (N or N m), in the load's range;
    /// `stuck_valve`: the frozen command, in the valve's range, absent = the
    /// last command before onset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<f64>,
    /// `supply_drop`: the fraction of the nominal gauge supply pressure that
    /// remains, in [0, 1] (0 = atmosphere).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fraction: Option<f64>,
    /// Free text recorded with the fault's transitions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cause: Option<String>,
}

/// A validated fault kind with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// No reading.
    Dropout,
    /// NaN readings.
    Nan,
    /// Readings frozen at the last one before onset.
    StuckSensor,
    /// Spikes uniform in `[-amplitude, amplitude]` with `probability` per reading.
    Disturbance {
        /// Largest spike (signal unit).
        amplitude: f64,
        /// Probability per reading, in (0, 1].
        probability: f64,
    },
    /// The load while active (N or N m).
    LoadStep {
        /// The load value.
        value: f64,
    },
    /// The gauge supply pressure scaled by `fraction`.
    SupplyDrop {
        /// Remaining fraction of the gauge pressure, in [0, 1].
        fraction: f64,
    },
    /// The command frozen at `value`, or at the last command before onset.
    StuckValve {
        /// The frozen command, if given.
        value: Option<f64>,
    },
}

impl FaultKind {
    /// The kind without its parameters.
    pub const fn fault_type(&self) -> FaultType {
        match self {
            FaultKind::Dropout => FaultType::Dropout,
            FaultKind::Nan => FaultType::Nan,
            FaultKind::StuckSensor => FaultType::StuckSensor,
            FaultKind::Disturbance { .. } => FaultType::Disturbance,
            FaultKind::LoadStep { .. } => FaultType::LoadStep,
            FaultKind::SupplyDrop { .. } => FaultType::SupplyDrop,
            FaultKind::StuckValve { .. } => FaultType::StuckValve,
        }
    }
}

/// A validated fault event.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultEvent {
    /// Kind and parameters.
    pub kind: FaultKind,
    /// The target's name.
    pub target: String,
    /// The target's index in its class list of [`FaultTargets`].
    pub target_index: usize,
    /// Onset (s).
    pub start_s: f64,
    /// End (s), exclusive; `None` = permanent.
    pub end_s: Option<f64>,
    /// Text recorded with the transitions.
    pub cause: String,
}

impl FaultEvent {
    /// `true` if the event acts at time `t`: `start_s <= t < end_s`. NaN `t`
    /// gives `false`.
    pub fn is_active(&self, t: f64) -> bool {
        t >= self.start_s && self.end_s.is_none_or(|end| t < end)
    }
}

/// Start or end of a fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// The fault became active.
    Start,
    /// The fault stopped acting.
    End,
}

/// A fault starting or ending, seen at the tick time `t_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Index of the event in [`FaultSchedule::events`].
    pub event: usize,
    /// Start or end.
    pub edge: Edge,
    /// The tick time (s) at which the change was seen.
    pub t_s: f64,
}

/// A fault transition as written to the log's `/faults` event channel and to
/// `summary.json` (see [`fault_record_schema`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultRecord {
    /// Tick time (s) at which the transition was seen.
    pub t_s: f64,
    /// Index of the event in the schedule.
    pub event: usize,
    /// `"start"` or `"end"`.
    pub edge: Edge,
    /// The kind's TOML spelling.
    pub kind: &'static str,
    /// The target's name.
    pub target: String,
    /// The event's cause text.
    pub cause: String,
    /// The configured onset (s).
    pub start_s: f64,
    /// The configured end (s), `null` when permanent.
    pub end_s: Option<f64>,
}

/// The JSON Schema of a [`FaultRecord`] message (for an MCAP channel with
/// `jsonschema` encoding).
pub fn fault_record_schema() -> serde_json::Value {
    let kinds: Vec<&str> = ALL_TYPES.iter().map(|k| k.name()).collect();
    serde_json::json!({
        "$schema": crate::log::SCHEMA_DIALECT,
        "title": "pneu fault transition",
        "description": "A fault of the scenario's schedule starting or ending, at the tick time t_s (s).",
        "type": "object",
        "properties": {
            "t_s": {"type": "number", "description": "s (tick time the transition was seen at)"},
            "event": {"type": "integer", "minimum": 0, "description": "index of the event in the scenario's faults list"},
            "edge": {"type": "string", "enum": ["start", "end"]},
            "kind": {"type": "string", "enum": kinds},
            "target": {"type": "string", "description": "the sensor, load, supply or valve the fault acts on"},
            "cause": {"type": "string", "description": "the fault's cause text (its `cause` key)"},
            "start_s": {"type": "number", "description": "s (the configured onset)"},
            "end_s": {"type": ["number", "null"], "description": "s (the configured end); null when the fault is permanent (no end_s configured)"}
        },
        "required": ["t_s", "event", "edge", "kind", "target", "cause", "start_s", "end_s"],
        "additionalProperties": false
    })
}

const ALL_TYPES: [FaultType; 7] = [
    FaultType::Dropout,
    FaultType::Nan,
    FaultType::StuckSensor,
    FaultType::Disturbance,
    FaultType::LoadStep,
    FaultType::SupplyDrop,
    FaultType::StuckValve,
];

/// The validated schedule and its runtime state.
///
/// Indexed so that a tick touches only the faults that can change state:
/// the events sorted by onset with a cursor at the first one not yet
/// started, the active events with an end in a min-heap by end time, and
/// the active events as a list in event order (what the sensor, valve,
/// load and supply queries walk). Building it is `O(n log n)` in the number
/// of events, a tick `O(k log n)` in the `k` transitions it sees plus the
/// active events the queries walk.
///
/// Not `Clone` (the spike generators are not): build another from the same
/// configs and seed to repeat a run.
#[derive(Debug)]
pub struct FaultSchedule {
    events: Vec<FaultEvent>,
    seed: u64,
    active: Vec<bool>,
    /// The active events, in event order.
    active_list: Vec<usize>,
    /// Event indices sorted by `start_s` (ties in event order).
    by_start: Vec<usize>,
    /// `by_start[..next_start]` have started (their onset is at or before
    /// the last update's time).
    next_start: usize,
    /// The active events that have an end, earliest end first.
    ends: BinaryHeap<Reverse<EndAt>>,
    /// Stuck sensor / stuck valve: the value held while active.
    held: Vec<Option<f64>>,
    /// The spike generator of each `disturbance` event, by event index
    /// (ascending; the other kinds have none).
    rngs: Vec<(usize, ChaCha8Rng)>,
    /// The last reading each sensor delivered (before faults).
    last_reading: Vec<Option<f64>>,
    /// The last command each valve received (before faults).
    last_command: Vec<Option<f64>>,
    transitions: Vec<Transition>,
    last_t: Option<f64>,
}

/// An active event's end time (s), ordered by time, then event index.
#[derive(Debug, Clone, Copy, PartialEq)]
struct EndAt {
    end_s: f64,
    event: usize,
}

impl Eq for EndAt {}

impl PartialOrd for EndAt {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for EndAt {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.end_s
            .total_cmp(&other.end_s)
            .then(self.event.cmp(&other.event))
    }
}

/// `x` checked against the range of its target (`must be in [-100000,
/// 100000] (the range of load `load`), got 1e30`), or only for finiteness
/// when the target has none.
fn in_target_range(
    key: &str,
    x: f64,
    class: TargetClass,
    target: &str,
    range: Option<&[f64; 2]>,
) -> Result<f64, SimConfigError> {
    match range {
        Some(&r) => check_within(
            key,
            x,
            r,
            &format!("the range of {} `{target}`", class.noun()),
        ),
        None => check_finite(key, x),
    }
}

/// A `disturbance` amplitude checked against the span of its sensor (`must
/// be in (0, 0.19] (the span of sensor `tof`), got 1e300`), or only for
/// `> 0` when the sensor has none.
fn amplitude_in_span(
    key: &str,
    x: f64,
    target: &str,
    span: Option<f64>,
) -> Result<f64, SimConfigError> {
    match span {
        Some(span) => check_pos_within(key, x, span, &format!("the span of sensor `{target}`")),
        None => check_positive(key, x),
    }
}

fn validate_event(
    i: usize,
    c: &FaultEventConfig,
    targets: &FaultTargets<'_>,
) -> Result<FaultEvent, SimConfigError> {
    let key = |field: &str| format!("faults[{i}].{field}");
    let kind_name = c.kind.name();
    // The keys are formatted only for a message (no allocation per valid
    // fault).
    if !(0.0..=MAX_TIME_S).contains(&c.start_s) {
        check_range(&key("start_s"), c.start_s, 0.0, true, MAX_TIME_S, true)?;
    }
    if let Some(end) = c.end_s {
        if !(end > 0.0 && end <= MAX_TIME_S) {
            check_range(&key("end_s"), end, 0.0, false, MAX_TIME_S, true)?;
        }
        if end <= c.start_s {
            return Err(SimConfigError::new(
                key("end_s"),
                format!(
                    "must be greater than start_s ({}), got {}",
                    crate::error::Num(c.start_s),
                    crate::error::Num(end)
                ),
            ));
        }
    }
    // The target must exist in the class the kind acts on.
    let class = c.kind.target_class();
    let names = targets.of(class);
    let target_index = match names.iter().position(|n| *n == c.target) {
        Some(idx) => idx,
        None => {
            let elsewhere = TargetClass::ALL
                .iter()
                .find(|other| targets.of(**other).contains(&c.target.as_str()));
            let known = if names.is_empty() {
                format!("this scenario has no {} targets", class.noun())
            } else {
                format!("known {}s: {}", class.noun(), names.join(", "))
            };
            let reason = match elsewhere {
                Some(other) => format!(
                    "`{}` is a {}, but `{kind_name}` acts on a {} ({known})",
                    excerpt(&c.target),
                    other.noun(),
                    class.noun()
                ),
                None => format!(
                    "unknown {} `{}` ({known})",
                    class.noun(),
                    excerpt(&c.target)
                ),
            };
            return Err(SimConfigError::new(key("target"), reason));
        }
    };
    // Parameters: the kind's own, no others.
    let given: [(&str, Option<f64>); 4] = [
        ("amplitude", c.amplitude),
        ("probability", c.probability),
        ("value", c.value),
        ("fraction", c.fraction),
    ];
    let allowed = c.kind.parameters();
    for (name, v) in given {
        if v.is_some() && !allowed.contains(&name) {
            let accepts = if allowed.is_empty() {
                "it takes no parameters".to_owned()
            } else {
                format!("its parameters: {}", allowed.join(", "))
            };
            return Err(SimConfigError::new(
                key(name),
                format!("is not a parameter of kind `{kind_name}` ({accepts})"),
            ));
        }
    }
    let required = |name: &str, v: Option<f64>| {
        v.ok_or_else(|| {
            SimConfigError::new(key(name), format!("is required for kind `{kind_name}`"))
        })
    };
    let kind = match c.kind {
        FaultType::Dropout => FaultKind::Dropout,
        FaultType::Nan => FaultKind::Nan,
        FaultType::StuckSensor => FaultKind::StuckSensor,
        FaultType::Disturbance => {
            let amplitude = amplitude_in_span(
                &key("amplitude"),
                required("amplitude", c.amplitude)?,
                &c.target,
                targets.sensor_spans.get(target_index).copied().flatten(),
            )?;
            let p = required("probability", c.probability)?;
            check_finite(&key("probability"), p)?;
            if !(p > 0.0 && p <= 1.0) {
                return Err(SimConfigError::new(
                    key("probability"),
                    format!("must be in (0, 1], got {}", crate::error::Num(p)),
                ));
            }
            FaultKind::Disturbance {
                amplitude,
                probability: p,
            }
        }
        FaultType::LoadStep => FaultKind::LoadStep {
            value: in_target_range(
                &key("value"),
                required("value", c.value)?,
                class,
                &c.target,
                targets.load_ranges.get(target_index),
            )?,
        },
        FaultType::SupplyDrop => FaultKind::SupplyDrop {
            fraction: check_in_closed(
                &key("fraction"),
                required("fraction", c.fraction)?,
                0.0,
                1.0,
            )?,
        },
        FaultType::StuckValve => FaultKind::StuckValve {
            value: match c.value {
                Some(v) => Some(in_target_range(
                    &key("value"),
                    v,
                    class,
                    &c.target,
                    targets.valve_ranges.get(target_index),
                )?),
                None => None,
            },
        },
    };
    let cause = match &c.cause {
        Some(text) => text.clone(),
        None => format!("{kind_name} on {}", c.target),
    };
    Ok(FaultEvent {
        kind,
        target: c.target.clone(),
        target_index,
        start_s: c.start_s,
        end_s: c.end_s,
        cause,
    })
}

impl FaultSchedule {
    /// A schedule without faults.
    pub fn empty() -> Self {
        Self::build(Vec::new(), &FaultTargets::default(), 0)
    }

    /// Validates `configs` against the caller's `targets` and builds the
    /// schedule; `seed` seeds the spike generator of each `disturbance`
    /// event (event `i` uses `derive_seed(seed, "fault[i]")`).
    ///
    /// Errors name the key as `faults[i].field` with the allowed range or
    /// the known target names: a `start_s` or `end_s` outside [0, 1e6], an
    /// `end_s` not after `start_s`, a `load_step` or `stuck_valve` value
    /// outside its target's range (`targets.load_ranges`, `valve_ranges`), a
    /// `disturbance` amplitude above its sensor's span (`sensor_spans`), an unknown target or one of the wrong
    /// class, a missing or out-of-range parameter, a parameter the kind does
    /// not take. (An unknown `kind` is rejected by serde when reading the
    /// TOML, with the list of kinds.)
    pub fn new(
        configs: &[FaultEventConfig],
        targets: &FaultTargets<'_>,
        seed: u64,
    ) -> Result<Self, SimConfigError> {
        let events = configs
            .iter()
            .enumerate()
            .map(|(i, c)| validate_event(i, c, targets))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self::build(events, targets, seed))
    }

    fn build(events: Vec<FaultEvent>, targets: &FaultTargets<'_>, seed: u64) -> Self {
        let n = events.len();
        let mut by_start: Vec<usize> = (0..n).collect();
        // Stable: faults with the same onset stay in event order.
        by_start.sort_by(|&a, &b| events[a].start_s.total_cmp(&events[b].start_s));
        let mut s = Self {
            seed,
            active: vec![false; n],
            active_list: Vec::with_capacity(n),
            by_start,
            next_start: 0,
            ends: BinaryHeap::with_capacity(n),
            held: vec![None; n],
            rngs: Vec::new(),
            last_reading: vec![None; targets.sensors.len()],
            last_command: vec![None; targets.valves.len()],
            transitions: Vec::with_capacity(2 * n),
            last_t: None,
            events,
        };
        s.reseed();
        s
    }

    fn reseed(&mut self) {
        self.rngs.clear();
        for (i, e) in self.events.iter().enumerate() {
            if let FaultKind::Disturbance { .. } = e.kind {
                let seed = derive_seed(self.seed, &format!("fault[{i}]"));
                self.rngs.push((i, ChaCha8Rng::seed_from_u64(seed)));
            }
        }
    }

    /// The validated events, in configuration order.
    pub fn events(&self) -> &[FaultEvent] {
        &self.events
    }

    /// Whether event `i` was active at the last [`update`](Self::update)
    /// (`false` for an index out of range).
    pub fn is_active(&self, i: usize) -> bool {
        self.active.get(i).copied().unwrap_or(false)
    }

    /// Whether any event was active at the last update.
    pub fn any_active(&self) -> bool {
        !self.active_list.is_empty()
    }

    /// The events active at the last update, by index, in event order.
    pub fn active(&self) -> &[usize] {
        &self.active_list
    }

    /// Moves the schedule to tick time `t` (s) and returns the transitions
    /// seen since the previous update, in event order (a start before an
    /// end). A window that opened and closed entirely between two updates
    /// (shorter than a tick) is reported as a start and an end at `t`; it
    /// never acted.
    ///
    /// At a start, a `stuck_sensor` takes the target's last reading and a
    /// `stuck_valve` without `value` the target's last command (if there was
    /// none yet, the first one seen while active is held).
    ///
    /// `t` is meant to be non-decreasing: then only the events that start or
    /// end are touched. An earlier `t` re-evaluates every window at that
    /// time (use [`reset`](Self::reset) to rerun). A NaN `t` changes nothing
    /// and returns no transitions. Allocates nothing.
    pub fn update(&mut self, t: f64) -> &[Transition] {
        self.transitions.clear();
        if t.is_nan() {
            return &self.transitions;
        }
        if self.last_t.is_some_and(|last| t < last) {
            self.rewind(t);
        } else {
            self.advance(t);
        }
        self.last_t = Some(t);
        &self.transitions
    }

    /// [`update`](Self::update) for `t` at or after the last update.
    fn advance(&mut self, t: f64) {
        while let Some(&Reverse(EndAt { end_s, event })) = self.ends.peek() {
            if end_s > t {
                break;
            }
            self.ends.pop();
            self.set_active(event, false);
            self.transitions.push(Transition {
                event,
                edge: Edge::End,
                t_s: t,
            });
        }
        while let Some(&i) = self.by_start.get(self.next_start) {
            let e = &self.events[i];
            if e.start_s > t {
                break;
            }
            self.next_start += 1;
            if e.end_s.is_some_and(|end| end <= t) {
                // Opened and closed since the last update (on the first
                // update there is no "since": it is not reported).
                if self.last_t.is_some() {
                    for edge in [Edge::Start, Edge::End] {
                        self.transitions.push(Transition {
                            event: i,
                            edge,
                            t_s: t,
                        });
                    }
                }
                continue;
            }
            if let Some(end_s) = e.end_s {
                self.ends.push(Reverse(EndAt { end_s, event: i }));
            }
            self.set_active(i, true);
            self.transitions.push(Transition {
                event: i,
                edge: Edge::Start,
                t_s: t,
            });
        }
        // Event order, a start before an end (the keys are unique).
        self.transitions
            .sort_unstable_by_key(|tr| (tr.event, tr.edge == Edge::End));
    }

    /// [`update`](Self::update) for `t` before the last update: every window
    /// evaluated at `t`, then the indexes rebuilt.
    fn rewind(&mut self, t: f64) {
        for i in 0..self.events.len() {
            let now = self.events[i].is_active(t);
            if now != self.active[i] {
                self.set_active(i, now);
                self.transitions.push(Transition {
                    event: i,
                    edge: if now { Edge::Start } else { Edge::End },
                    t_s: t,
                });
            }
        }
        let events = &self.events;
        self.next_start = self.by_start.partition_point(|&i| events[i].start_s <= t);
        self.ends.clear();
        for &i in &self.active_list {
            if let Some(end_s) = events[i].end_s {
                self.ends.push(Reverse(EndAt { end_s, event: i }));
            }
        }
    }

    /// Marks event `i` active or not; at a start takes the value a stuck
    /// sensor or valve holds.
    fn set_active(&mut self, i: usize, now: bool) {
        self.active[i] = now;
        let pos = self.active_list.partition_point(|&j| j < i);
        if now {
            let e = &self.events[i];
            self.held[i] = match e.kind {
                FaultKind::StuckSensor => self.last_reading[e.target_index],
                FaultKind::StuckValve { value } => value.or(self.last_command[e.target_index]),
                _ => None,
            };
            self.active_list.insert(pos, i);
        } else if self.active_list.get(pos) == Some(&i) {
            self.active_list.remove(pos);
        }
    }

    /// The active events on target `index` of `class`, in event order.
    fn active_on<'s>(
        active: &'s [usize],
        events: &'s [FaultEvent],
        class: TargetClass,
        index: usize,
    ) -> impl Iterator<Item = usize> + 's {
        active.iter().copied().filter(move |&i| {
            let e = &events[i];
            e.target_index == index && e.kind.fault_type().target_class() == class
        })
    }

    /// The transitions returned by the last [`update`](Self::update).
    pub fn transitions(&self) -> &[Transition] {
        &self.transitions
    }

    /// Passes sensor `sensor`'s reading (`None`: no reading this tick)
    /// through the active faults on it, in order: `dropout` gives `None`;
    /// `nan` turns a reading into NaN; `stuck_sensor` replaces a reading by
    /// the held one; `disturbance` adds a spike to a reading with its
    /// probability. Ticks without a reading stay without one (a stuck or
    /// disturbed ToF keeps its update rate). An index out of range returns
    /// the reading unchanged. NaN readings pass as they are (and are
    /// remembered as the last reading). Allocates nothing.
    pub fn apply_sensor(&mut self, sensor: usize, reading: Option<f64>) -> Option<f64> {
        let Some(last) = self.last_reading.get_mut(sensor) else {
            return reading;
        };
        if reading.is_some() {
            *last = reading;
        }
        let mut out = reading;
        let Self {
            active_list,
            events,
            held,
            rngs,
            ..
        } = self;
        for i in Self::active_on(active_list, events, TargetClass::Sensor, sensor) {
            out = match events[i].kind {
                FaultKind::Dropout => None,
                FaultKind::Nan => out.map(|_| f64::NAN),
                FaultKind::StuckSensor => out.map(|v| *held[i].get_or_insert(v)),
                FaultKind::Disturbance {
                    amplitude,
                    probability,
                } => out.map(|v| {
                    let Ok(k) = rngs.binary_search_by_key(&i, |(j, _)| *j) else {
                        return v;
                    };
                    let rng = &mut rngs[k].1;
                    if rng.random::<f64>() < probability {
                        v + amplitude * (2.0 * rng.random::<f64>() - 1.0)
                    } else {
                        v
                    }
                }),
                _ => out,
            };
        }
        out
    }

    /// Passes valve `valve`'s command through the active `stuck_valve`
    /// faults on it: while one is active, the valve gets the held command
    /// instead of `u`. An index out of range returns `u`. A NaN `u` passes
    /// when no fault is active (the plant decides what NaN means).
    pub fn apply_command(&mut self, valve: usize, u: f64) -> f64 {
        if valve >= self.last_command.len() {
            return u;
        }
        let mut out = u;
        let Self {
            active_list,
            events,
            held,
            ..
        } = self;
        for i in Self::active_on(active_list, events, TargetClass::Valve, valve) {
            out = *held[i].get_or_insert(u);
        }
        self.last_command[valve] = Some(u);
        out
    }

    /// The load `load` at the last update: the `value` of the last active
    /// `load_step` on it, else `nominal`. An index out of range gives
    /// `nominal`.
    pub fn load(&self, load: usize, nominal: f64) -> f64 {
        let mut out = nominal;
        for i in Self::active_on(&self.active_list, &self.events, TargetClass::Load, load) {
            if let FaultKind::LoadStep { value } = self.events[i].kind {
                out = value;
            }
        }
        out
    }

    /// The supply pressure (Pa abs) of `supply` at the last update:
    /// `atm_abs + fraction * (nominal_abs - atm_abs)` for each active
    /// `supply_drop` on it (they compound), else `nominal_abs`. An index out
    /// of range gives `nominal_abs`; NaN inputs propagate.
    pub fn supply_pressure(&self, supply: usize, nominal_abs: f64, atm_abs: f64) -> f64 {
        let mut out = nominal_abs;
        for i in Self::active_on(&self.active_list, &self.events, TargetClass::Supply, supply) {
            if let FaultKind::SupplyDrop { fraction } = self.events[i].kind {
                out = atm_abs + fraction * (out - atm_abs);
            }
        }
        out
    }

    /// The log / summary record of a transition (allocates the strings: call
    /// it at transitions, not per tick). A transition whose event index is
    /// out of range gives `None`.
    pub fn record(&self, tr: &Transition) -> Option<FaultRecord> {
        let e = self.events.get(tr.event)?;
        Some(FaultRecord {
            t_s: tr.t_s,
            event: tr.event,
            edge: tr.edge,
            kind: e.kind.fault_type().name(),
            target: e.target.clone(),
            cause: e.cause.clone(),
            start_s: e.start_s,
            end_s: e.end_s,
        })
    }

    /// Back to the state after construction: nothing active, no remembered
    /// readings or commands, spike generators restarted from their seeds.
    pub fn reset(&mut self) {
        self.active.fill(false);
        self.active_list.clear();
        self.next_start = 0;
        self.ends.clear();
        self.held.fill(None);
        self.last_reading.fill(None);
        self.last_command.fill(None);
        self.transitions.clear();
        self.last_t = None;
        self.reseed();
    }
}

#[cfg(test)]
mod tests;
