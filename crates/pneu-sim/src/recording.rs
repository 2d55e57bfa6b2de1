//! Recordings read back: one channel of a table of samples over time, from
//! an MCAP log or a CSV file, as the `replay` controller and calibration
//! read them.
//!
//! - **MCAP** ([`RecordingFormat::Mcap`]): the JSON messages of one topic
//!   (`/command`) of a log written by pneu-sim ([`crate::log`]) or by any
//!   writer of JSON messages; each message is an object of numbers (`null`
//!   reads as NaN), its time the field named by `time` (pneu-sim's `t_s`),
//!   or the message's log time in nanoseconds with `time = "log_time"`. The
//!   fields are those of the first message; a later message without one of
//!   them is an error. The metadata record `pneu.scenario`, when present,
//!   gives the scenario TOML the log was written from.
//! - **CSV** ([`RecordingFormat::Csv`]): a header row of column names, then
//!   one row of numbers per sample, comma-separated (cells may be quoted,
//!   but not contain commas); an empty cell or `nan` reads as NaN; the time
//!   is the column named by `time` (`t`, as `SimResult.to_pandas()` writes
//!   it). The columns of channel `/command` are those named
//!   `command.FIELD` ([`crate::record::column_name`], the Python names);
//!   channel `""` takes every column by its own name.
//!
//! Reading checks the file's structure only (readable, complete, one value
//! per field and sample); what a value may be (finite, increasing times) is
//! the reader's business, which names the time of the first bad sample.

use crate::record::column_name;
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

/// The time field of a pneu-sim MCAP message (s).
pub const DEFAULT_MCAP_TIME: &str = crate::log::TIME_FIELD;
/// The CSV time column of `SimResult.to_pandas().to_csv()` (s).
pub const DEFAULT_CSV_TIME: &str = crate::record::TIME_COLUMN;
/// `time = "log_time"` reads an MCAP message's log time (ns) instead of a
/// JSON field.
pub const LOG_TIME: &str = "log_time";

/// The file formats a recording may have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RecordingFormat {
    /// An MCAP log of JSON messages.
    Mcap,
    /// A CSV table with a header row.
    Csv,
}

impl RecordingFormat {
    /// The format of `path` by its extension (`.mcap`, `.csv`), if known.
    pub fn from_path(path: &Path) -> Option<Self> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "mcap" => Some(Self::Mcap),
            "csv" => Some(Self::Csv),
            _ => None,
        }
    }
}

/// A recording that could not be read: the file, the channel and what is
/// wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingError {
    /// The file.
    pub file: PathBuf,
    /// The channel asked for.
    pub channel: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "recording {}, channel `{}`: {}",
            self.file.display(),
            self.channel,
            self.reason
        )
    }
}

impl std::error::Error for RecordingError {}

/// One channel of a recording: sample times and the fields' values, as
/// read (no check of their values).
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedChannel {
    /// The file read.
    pub file: PathBuf,
    /// The channel (MCAP topic, or CSV column prefix).
    pub channel: String,
    /// Sample times (s), in file order.
    pub time_s: Vec<f64>,
    /// Each field's values, one per sample, by field name.
    pub fields: BTreeMap<String, Vec<f64>>,
    /// The scenario TOML of the `pneu.scenario` metadata record (MCAP logs
    /// written by pneu-sim), if any.
    pub scenario_toml: Option<String>,
}

impl RecordedChannel {
    /// Reads `channel` of the recording `file` in `format` (by extension when
    /// `None`), the time from field / column `time` (the format's default
    /// when `None`).
    pub fn read(
        file: &Path,
        format: Option<RecordingFormat>,
        channel: &str,
        time: Option<&str>,
    ) -> Result<Self, RecordingError> {
        let err = |reason: String| RecordingError {
            file: file.to_path_buf(),
            channel: channel.to_owned(),
            reason,
        };
        let format = match format.or_else(|| RecordingFormat::from_path(file)) {
            Some(f) => f,
            None => {
                return Err(err(
                    "unknown format: the file name must end in .mcap or .csv (or set `format`)"
                        .into(),
                ))
            }
        };
        let bytes = std::fs::read(file).map_err(|e| err(format!("cannot be read: {e}")))?;
        match format {
            RecordingFormat::Mcap => {
                read_mcap(&bytes, channel, time.unwrap_or(DEFAULT_MCAP_TIME)).map_err(err)
            }
            RecordingFormat::Csv => {
                read_csv(&bytes, channel, time.unwrap_or(DEFAULT_CSV_TIME)).map_err(err)
            }
        }
        .map(|(time_s, fields, scenario_toml)| Self {
            file: file.to_path_buf(),
            channel: channel.to_owned(),
            time_s,
            fields,
            scenario_toml,
        })
    }

    /// The field names, sorted.
    pub fn field_names(&self) -> Vec<&str> {
        self.fields.keys().map(String::as_str).collect()
    }

    /// The plant kind of the scenario the log was written from
    /// (`plant.kind` of [`scenario_toml`](Self::scenario_toml)), if known.
    pub fn recorded_plant_kind(&self) -> Option<String> {
        let table: toml::Table = toml::from_str(self.scenario_toml.as_deref()?).ok()?;
        let kind = table.get("plant")?.get("kind")?.as_str()?;
        Some(kind.to_owned())
    }
}

type Columns = (Vec<f64>, BTreeMap<String, Vec<f64>>, Option<String>);

/// The largest uncompressed size of one MCAP chunk a recording may declare
/// (bytes): far above what MCAP writers use (about 1 MiB), and a damaged
/// size field is refused before anything is allocated for it.
pub const MAX_MCAP_CHUNK_BYTES: u64 = 1 << 28;

/// Checks the records of an MCAP file without decompressing them: each
/// record fits in the file and no chunk declares more than
/// [`MAX_MCAP_CHUNK_BYTES`] uncompressed (the message reader would
/// allocate what a damaged size field says).
fn check_mcap_records(bytes: &[u8]) -> Result<(), mcap::McapError> {
    for record in mcap::read::LinearReader::new(bytes)? {
        if let mcap::records::Record::Chunk { header, .. } = record? {
            if header.uncompressed_size > MAX_MCAP_CHUNK_BYTES {
                return Err(mcap::McapError::ChunkTooLarge(header.uncompressed_size));
            }
        }
    }
    Ok(())
}

fn read_mcap(bytes: &[u8], topic: &str, time: &str) -> Result<Columns, String> {
    let not_mcap = |e: mcap::McapError| format!("not a complete MCAP file: {e}");
    check_mcap_records(bytes).map_err(not_mcap)?;
    let stream = mcap::MessageStream::new(bytes).map_err(not_mcap)?;
    let mut time_s = Vec::new();
    let mut fields: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut topics: Vec<String> = Vec::new();
    for msg in stream {
        let msg = msg.map_err(not_mcap)?;
        if msg.channel.topic != topic {
            if !topics.contains(&msg.channel.topic) {
                topics.push(msg.channel.topic.clone());
            }
            continue;
        }
        let n = time_s.len();
        if msg.channel.message_encoding != "json" {
            return Err(format!(
                "messages are encoded as `{}`; only JSON messages can be read",
                msg.channel.message_encoding
            ));
        }
        let value: serde_json::Value = serde_json::from_slice(&msg.data)
            .map_err(|e| format!("message {n} is not JSON: {e}"))?;
        let serde_json::Value::Object(obj) = value else {
            return Err(format!("message {n} is not a JSON object"));
        };
        let number = |key: &str, v: &serde_json::Value| match v {
            serde_json::Value::Null => Ok(f64::NAN),
            serde_json::Value::Number(x) => Ok(x.as_f64().unwrap_or(f64::NAN)),
            _ => Err(format!(
                "message {n}: field `{key}` is not a number or null"
            )),
        };
        let t = if time == LOG_TIME {
            msg.log_time as f64 * 1e-9
        } else {
            match obj.get(time) {
                Some(v) => number(time, v)?,
                None => {
                    return Err(format!(
                        "message {n} has no time field `{time}` (set `time`, or \
                         `time = \"{LOG_TIME}\"` for the message log time)"
                    ))
                }
            }
        };
        if n == 0 {
            for key in obj.keys().filter(|k| k.as_str() != time) {
                fields.insert(key.clone(), Vec::new());
            }
        }
        for (key, column) in &mut fields {
            match obj.get(key) {
                Some(v) => column.push(number(key, v)?),
                None => {
                    return Err(format!(
                        "message {n} at t = {t} s has no field `{key}` (the first message has it)"
                    ))
                }
            }
        }
        time_s.push(t);
    }
    if time_s.is_empty() {
        return Err(format!(
            "no messages on this topic (topics with messages: {})",
            if topics.is_empty() {
                "none".to_owned()
            } else {
                topics.join(", ")
            }
        ));
    }
    Ok((time_s, fields, mcap_scenario_toml(bytes)))
}

/// The `toml` entry of the `pneu.scenario` metadata record, if the file has
/// a summary with one.
fn mcap_scenario_toml(bytes: &[u8]) -> Option<String> {
    let summary = mcap::Summary::read(bytes).ok()??;
    summary
        .metadata_indexes
        .iter()
        .filter(|i| i.name == "pneu.scenario")
        .find_map(|i| mcap::read::metadata(bytes, i).ok())
        .and_then(|m| m.metadata.get("toml").cloned())
}

fn read_csv(bytes: &[u8], channel: &str, time: &str) -> Result<Columns, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| format!("is not UTF-8 text: {e}"))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err("is empty (a CSV recording needs a header row)".into());
    };
    let names: Vec<String> = header.split(',').map(cell).map(str::to_owned).collect();
    let Some(time_col) = names.iter().position(|n| n == time) else {
        return Err(format!(
            "has no time column `{time}` (columns: {})",
            names.join(", ")
        ));
    };
    let prefix = column_name(channel, "");
    let wanted: Vec<(usize, String)> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| *i != time_col)
        .filter_map(|(i, n)| {
            let field = if prefix.is_empty() {
                Some(n.as_str())
            } else {
                n.strip_prefix(prefix.as_str())
            };
            field.filter(|f| !f.is_empty()).map(|f| (i, f.to_owned()))
        })
        .collect();
    let mut time_s = Vec::new();
    let mut fields: BTreeMap<String, Vec<f64>> = wanted
        .iter()
        .map(|(_, f)| (f.clone(), Vec::new()))
        .collect();
    for (line_no, line) in lines {
        let cells: Vec<&str> = line.split(',').map(cell).collect();
        if cells.len() != names.len() {
            return Err(format!(
                "line {} has {} cells, the header {}",
                line_no + 1,
                cells.len(),
                names.len()
            ));
        }
        let parse = |i: usize| -> Result<f64, String> {
            let c = cells[i];
            if c.is_empty() || c.eq_ignore_ascii_case("nan") {
                return Ok(f64::NAN);
            }
            c.parse::<f64>().map_err(|_| {
                format!(
                    "line {}, column `{}`: `{c}` is not a number",
                    line_no + 1,
                    names[i]
                )
            })
        };
        time_s.push(parse(time_col)?);
        for (i, f) in &wanted {
            if let Some(col) = fields.get_mut(f) {
                col.push(parse(*i)?);
            }
        }
    }
    if time_s.is_empty() {
        return Err("has a header but no rows".into());
    }
    Ok((time_s, fields, None))
}

/// A CSV cell without surrounding blanks and double quotes.
fn cell(c: &str) -> &str {
    let c = c.trim();
    c.strip_prefix('"')
        .and_then(|s| s.strip_suffix('"'))
        .unwrap_or(c)
}

#[cfg(test)]
mod tests;
