//! In-memory recording of a run: every logged signal as a column.
//!
//! [`Recorder`] is a [`SignalSink`]: the run loop writes into it exactly what
//! it writes into an MCAP log ([`crate::log::McapLogger`]), and it keeps one
//! `Vec<f64>` per numeric field instead of JSON messages. Columns are named
//! `<topic without the leading slash>.<field>` (`plant.x`, `command.u1`,
//! `command.u1_applied`, `reference.x_d`; a topic `/a/b` gives `a.b.field`),
//! which is the MCAP field's Foxglove path without the slash, and share the
//! time column `t` (s): the run loop writes every numeric channel once per
//! tick at the same time. A channel whose message times differ from the
//! first channel's gets its own time column `<topic>.t_s`. Values are as
//! logged (a missing measurement is NaN, where the MCAP file has `null`).
//! Event messages (fault transitions) are kept as JSON values with their
//! topic and time, metadata records as given.
//!
//! [`Tee`] writes into two sinks at once (an MCAP file and a recorder).
//!
//! Memory grows with the run (8 bytes per field per tick); give the tick
//! count to [`Recorder::with_capacity`] and the columns are allocated once,
//! so the loop does not allocate per tick.

use crate::log::{ChannelId, LogError, LogSummary, SignalSink, TIME_FIELD};
use crate::metrics::key;
use serde::Serialize;
use std::collections::BTreeMap;

/// Name of the common time column (s).
pub const TIME_COLUMN: &str = "t";

/// The column name of `field` on `topic`: `/plant`, `x` gives `plant.x`.
pub fn column_name(topic: &str, field: &str) -> String {
    key(&topic.trim_start_matches('/').replace('/', "."), field)
}

/// One event message: its topic, time (s) and JSON value.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedEvent {
    /// The event channel's topic (`/fault_events`).
    pub topic: String,
    /// Simulated time (s).
    pub t_s: f64,
    /// The message.
    pub value: serde_json::Value,
}

#[derive(Debug)]
enum RecChannel {
    Numeric {
        topic: String,
        fields: Vec<String>,
        /// Message times (s).
        t: Vec<f64>,
        /// One column per field.
        columns: Vec<Vec<f64>>,
    },
    Json {
        topic: String,
        count: u64,
    },
}

impl RecChannel {
    fn topic(&self) -> &str {
        match self {
            RecChannel::Numeric { topic, .. } | RecChannel::Json { topic, .. } => topic,
        }
    }

    fn count(&self) -> u64 {
        match self {
            RecChannel::Numeric { t, .. } => t.len() as u64,
            RecChannel::Json { count, .. } => *count,
        }
    }
}

/// A [`SignalSink`] that keeps every numeric field as a column (module doc).
#[derive(Debug, Default)]
pub struct Recorder {
    channels: Vec<RecChannel>,
    events: Vec<RecordedEvent>,
    metadata: Vec<(String, BTreeMap<String, String>)>,
    capacity: usize,
    finished: bool,
}

impl Recorder {
    /// An empty recorder.
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty recorder whose columns reserve `messages` values each when
    /// their channel is added (the run's tick count: no reallocation during
    /// the run).
    pub fn with_capacity(messages: usize) -> Self {
        Self {
            capacity: messages,
            ..Self::default()
        }
    }

    /// Messages recorded on `ch` (0 for an unknown id).
    pub fn message_count(&self, ch: ChannelId) -> u64 {
        self.channels.get(ch.index()).map_or(0, RecChannel::count)
    }

    /// The event messages, in the order written.
    pub fn events(&self) -> &[RecordedEvent] {
        &self.events
    }

    /// The metadata records, in the order written.
    pub fn metadata(&self) -> &[(String, BTreeMap<String, String>)] {
        &self.metadata
    }

    /// The numeric channels' topics and field names, in registration order.
    pub fn channels(&self) -> Vec<(&str, Vec<&str>)> {
        self.channels
            .iter()
            .filter_map(|c| match c {
                RecChannel::Numeric { topic, fields, .. } => {
                    Some((topic.as_str(), fields.iter().map(String::as_str).collect()))
                }
                RecChannel::Json { .. } => None,
            })
            .collect()
    }

    /// The column named `name` (`t` or `topic.field`, module doc).
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let mut first_t: Option<&[f64]> = None;
        for c in &self.channels {
            if let RecChannel::Numeric {
                topic,
                fields,
                t,
                columns,
            } = c
            {
                let t0 = *first_t.get_or_insert(t.as_slice());
                if name == TIME_COLUMN {
                    return Some(t0);
                }
                if t.as_slice() != t0 && name == column_name(topic, TIME_FIELD) {
                    return Some(t);
                }
                for (f, col) in fields.iter().zip(columns) {
                    if column_name(topic, f) == name {
                        return Some(col);
                    }
                }
            }
        }
        None
    }

    /// Every column by name, moved out: `t` first, then each numeric
    /// channel's fields in registration order (with a `<topic>.t_s` column
    /// before a channel whose times differ from the first channel's). Empty
    /// when no numeric channel was added.
    pub fn into_columns(self) -> Vec<(String, Vec<f64>)> {
        let mut out = Vec::new();
        let mut first_t: Option<Vec<f64>> = None;
        for c in self.channels {
            if let RecChannel::Numeric {
                topic,
                fields,
                t,
                columns,
            } = c
            {
                match &first_t {
                    None => {
                        out.push((TIME_COLUMN.to_owned(), t.clone()));
                        first_t = Some(t);
                    }
                    Some(t0) if *t0 != t => out.push((column_name(&topic, TIME_FIELD), t)),
                    Some(_) => {}
                }
                for (f, col) in fields.into_iter().zip(columns) {
                    out.push((column_name(&topic, &f), col));
                }
            }
        }
        out
    }

    fn check_topic(&self, topic: &str) -> Result<(), LogError> {
        if self.finished {
            return Err(LogError::Finished);
        }
        if topic.is_empty() || self.channels.iter().any(|c| c.topic() == topic) {
            return Err(LogError::BadTopic(topic.to_owned()));
        }
        Ok(())
    }
}

/// The channel `ch` of a recorder for a write: an error for a finished
/// recorder or an unknown id.
fn open_channel(
    channels: &mut [RecChannel],
    finished: bool,
    ch: ChannelId,
) -> Result<&mut RecChannel, LogError> {
    if finished {
        return Err(LogError::Finished);
    }
    channels
        .get_mut(ch.index())
        .ok_or(LogError::UnknownChannel(ch))
}

fn check_time(topic: &str, t_s: f64) -> Result<(), LogError> {
    if t_s.is_finite() && t_s >= 0.0 {
        Ok(())
    } else {
        Err(LogError::BadTime {
            topic: topic.to_owned(),
            t_s,
        })
    }
}

impl SignalSink for Recorder {
    fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        if self.finished {
            return Err(LogError::Finished);
        }
        self.metadata.push((name.to_owned(), entries.clone()));
        Ok(())
    }

    /// Field names as for [`crate::log::McapLogger::add_channel`]: unique,
    /// not `t_s`, not empty.
    fn add_channel(&mut self, topic: &str, fields: &[&str]) -> Result<ChannelId, LogError> {
        self.check_topic(topic)?;
        for (i, f) in fields.iter().enumerate() {
            if f.is_empty() || *f == TIME_FIELD || fields[..i].contains(f) {
                return Err(LogError::BadField {
                    topic: topic.to_owned(),
                    field: (*f).to_owned(),
                });
            }
        }
        self.channels.push(RecChannel::Numeric {
            topic: topic.to_owned(),
            fields: fields.iter().map(|f| (*f).to_owned()).collect(),
            t: Vec::with_capacity(self.capacity),
            columns: fields
                .iter()
                .map(|_| Vec::with_capacity(self.capacity))
                .collect(),
        });
        Ok(ChannelId::from_index(self.channels.len() - 1))
    }

    fn add_json_channel(
        &mut self,
        topic: &str,
        _schema_name: &str,
        _schema: &serde_json::Value,
    ) -> Result<ChannelId, LogError> {
        self.check_topic(topic)?;
        self.channels.push(RecChannel::Json {
            topic: topic.to_owned(),
            count: 0,
        });
        Ok(ChannelId::from_index(self.channels.len() - 1))
    }

    fn write(&mut self, ch: ChannelId, t_s: f64, values: &[f64]) -> Result<(), LogError> {
        match open_channel(&mut self.channels, self.finished, ch)? {
            RecChannel::Json { topic, .. } => Err(LogError::WrongChannelKind {
                topic: topic.clone(),
            }),
            RecChannel::Numeric {
                topic, t, columns, ..
            } => {
                if columns.len() != values.len() {
                    return Err(LogError::FieldCount {
                        topic: topic.clone(),
                        expected: columns.len(),
                        got: values.len(),
                    });
                }
                check_time(topic, t_s)?;
                t.push(t_s);
                for (col, v) in columns.iter_mut().zip(values) {
                    col.push(*v);
                }
                Ok(())
            }
        }
    }

    fn write_json<T: Serialize + ?Sized>(
        &mut self,
        ch: ChannelId,
        t_s: f64,
        value: &T,
    ) -> Result<(), LogError> {
        match open_channel(&mut self.channels, self.finished, ch)? {
            RecChannel::Numeric { topic, .. } => Err(LogError::WrongChannelKind {
                topic: topic.clone(),
            }),
            RecChannel::Json { topic, count } => {
                check_time(topic, t_s)?;
                let value = serde_json::to_value(value).map_err(LogError::Json)?;
                *count += 1;
                self.events.push(RecordedEvent {
                    topic: topic.clone(),
                    t_s,
                    value,
                });
                Ok(())
            }
        }
    }

    fn finish(&mut self) -> Result<LogSummary, LogError> {
        self.finished = true;
        Ok(LogSummary {
            path: None,
            messages: self
                .channels
                .iter()
                .map(|c| (c.topic().to_owned(), c.count()))
                .collect(),
        })
    }
}

/// Two sinks written together (an MCAP file and a [`Recorder`]): every call
/// goes to `a` then `b`; the ids handed out are this tee's own
/// (registration order), mapped to each sink's. The summary of `finish` is
/// `a`'s (the file's path and counts); both are finished even when the
/// first fails.
#[derive(Debug)]
pub struct Tee<'s, A: SignalSink, B: SignalSink> {
    a: &'s mut A,
    b: &'s mut B,
    ids: Vec<(ChannelId, ChannelId)>,
}

impl<'s, A: SignalSink, B: SignalSink> Tee<'s, A, B> {
    /// A tee over `a` and `b`.
    pub fn new(a: &'s mut A, b: &'s mut B) -> Self {
        Self {
            a,
            b,
            ids: Vec::new(),
        }
    }

    fn pair(&self, ch: ChannelId) -> Result<(ChannelId, ChannelId), LogError> {
        self.ids
            .get(ch.index())
            .copied()
            .ok_or(LogError::UnknownChannel(ch))
    }

    fn push(&mut self, a: ChannelId, b: ChannelId) -> ChannelId {
        self.ids.push((a, b));
        ChannelId::from_index(self.ids.len() - 1)
    }
}

/// Registers a channel on `a` then `b` with the same arguments and hands
/// out the tee's id for the pair.
macro_rules! register_both {
    ($tee:ident, $method:ident($($arg:expr),*)) => {{
        let a = $tee.a.$method($($arg),*)?;
        let b = $tee.b.$method($($arg),*)?;
        Ok($tee.push(a, b))
    }};
}

impl<A: SignalSink, B: SignalSink> SignalSink for Tee<'_, A, B> {
    fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        self.a.write_metadata(name, entries)?;
        self.b.write_metadata(name, entries)
    }

    fn add_channel(&mut self, topic: &str, fields: &[&str]) -> Result<ChannelId, LogError> {
        register_both!(self, add_channel(topic, fields))
    }

    fn add_fields_channel(
        &mut self,
        topic: &str,
        fields: &[crate::log::Field],
    ) -> Result<ChannelId, LogError> {
        register_both!(self, add_fields_channel(topic, fields))
    }

    fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> Result<ChannelId, LogError> {
        register_both!(self, add_json_channel(topic, schema_name, schema))
    }

    fn write(&mut self, ch: ChannelId, t_s: f64, values: &[f64]) -> Result<(), LogError> {
        let (a, b) = self.pair(ch)?;
        self.a.write(a, t_s, values)?;
        self.b.write(b, t_s, values)
    }

    fn write_json<T: Serialize + ?Sized>(
        &mut self,
        ch: ChannelId,
        t_s: f64,
        value: &T,
    ) -> Result<(), LogError> {
        let (a, b) = self.pair(ch)?;
        self.a.write_json(a, t_s, value)?;
        self.b.write_json(b, t_s, value)
    }

    fn finish(&mut self) -> Result<LogSummary, LogError> {
        let a = self.a.finish();
        let b = self.b.finish();
        let summary = a?;
        b?;
        Ok(summary)
    }
}

#[cfg(test)]
mod tests;
