//! The fields of a run's numeric channels as their schemas describe them
//! ([`crate::log::Field`]): which may be `null` and when, what the fault
//! count means, and the controller's description of its estimates and
//! diagnostics ([`crate::scenario::controller::Controller::signal_description`]);
//! the other signals' units come from their names ([`crate::log::unit_of`]).
//!
//! A value is `null` when it is NaN (JSON has no NaN). In a run that does
//! not diverge that happens only where a reading is missing: a measurement
//! on the ticks its sensor delivers nothing (a sensor slower than the
//! control rate, a filling delay line, a `dropout` or `nan` fault), and the
//! controller diagnostics computed from a lost reading
//! ([`crate::scenario::controller::Controller::lost_reading_diagnostics`]).
//! Plant signals, references, commands and estimates are finite on every
//! logged tick (the run stops at the first non-finite plant state, before
//! logging it; the controllers' commands are guarded).

use super::Simulation;
use crate::fault::FaultKind;
use crate::log::Field;
use crate::scenario::controller::MAX_HOLD_S;

/// How many of the faults that blank a sensor its field description names.
const NAMED_FAULTS: usize = 3;

impl Simulation {
    /// The numeric channels ([`Simulation::channels`]) with their fields
    /// described.
    pub(super) fn log_fields(&self) -> Vec<(&'static str, Vec<Field>)> {
        let measurement_null: Vec<Option<String>> = (0..self.names.measurement.len())
            .map(|i| self.measurement_null_when(i))
            .collect();
        let any_lost = measurement_null.iter().any(Option::is_some);
        self.channels()
            .into_iter()
            .map(|(topic, names)| {
                let fields = names
                    .into_iter()
                    .enumerate()
                    .map(|(i, name)| match topic {
                        "/measurement" => match &measurement_null[i] {
                            Some(when) => Field::nullable(name, when.clone()),
                            None => Field::finite(name),
                        },
                        "/diagnostics"
                            if any_lost && self.names.lost_diagnostics.contains(&name) =>
                        {
                            let f = Field::nullable(
                                name.clone(),
                                format!(
                                    "null on the ticks where a measurement it is computed from \
                                     is lost (no reading yet, none for more than {} s, or NaN), \
                                     which the nullable fields of /measurement can cause",
                                    crate::error::Num(MAX_HOLD_S)
                                ),
                            );
                            match self.controller.signal_description(&name) {
                                Some(d) => f.described(d),
                                None => f,
                            }
                        }
                        "/faults" => Field::finite(name).described(
                            "the number of the scenario's faults active on this tick \
                             (which ones: the start and end records on /fault_events)",
                        ),
                        "/estimates" | "/diagnostics" => {
                            match self.controller.signal_description(&name) {
                                Some(d) => Field::finite(name).described(d),
                                None => Field::finite(name),
                            }
                        }
                        _ => Field::finite(name),
                    })
                    .collect();
                (topic, fields)
            })
            .collect()
    }

    /// When measurement `i` is `null`: on the ticks its sensor delivers no
    /// valid reading (module doc); `None`: never.
    fn measurement_null_when(&self, i: usize) -> Option<String> {
        let cfg = self.sensors.get(i)?.config();
        let name = self.names.measurement.get(i)?;
        let mut why = Vec::new();
        if cfg
            .update_rate_hz
            .is_some_and(|r| r < self.config.rk4.control_rate_hz)
        {
            why.push(
                "on ticks without a new sample (update rate below the control rate)".to_owned(),
            );
        }
        if cfg.delay_ticks > 0 {
            why.push(format!(
                "on the first {} ticks (delay line filling)",
                cfg.delay_ticks
            ));
        }
        // The first few faults that blank the sensor by name, the others
        // counted (the description stays short whatever their number).
        let blanking =
            self.faults.events().iter().filter(|e| {
                e.target == *name && matches!(e.kind, FaultKind::Dropout | FaultKind::Nan)
            });
        let mut more = 0usize;
        for (k, e) in blanking.enumerate() {
            if k < NAMED_FAULTS {
                why.push(format!(
                    "while the `{}` fault ({}) is active",
                    e.kind.fault_type().name(),
                    e.cause
                ));
            } else {
                more += 1;
            }
        }
        if more > 0 {
            why.push(format!(
                "while one of {more} more `dropout` or `nan` faults on it is active"
            ));
        }
        (!why.is_empty()).then(|| {
            format!(
                "null when the sensor delivers no valid reading: {}",
                why.join("; ")
            )
        })
    }
}
