//! MCAP logs of a run: JSON messages on JSON-Schema channels, written with
//! the `mcap` crate's [`mcap::Writer`] (chunked, indexed, with a summary
//! section) and streamed to disk while the simulation runs.
//!
//! One channel per signal group (`/reference`, `/measurement`, `/plant`,
//! `/estimates`, `/command`, `/diagnostics`, `/faults`, ...), one message per
//! channel per tick. A numeric channel is declared with its field names
//! ([`McapLogger::add_channel`]) and written with one `f64` per field in the
//! same order ([`McapLogger::write`]): the message is the JSON object
//! `{"t_s": <time>, "<field>": <value>, ...}`, its schema (encoding
//! `jsonschema`, Draft 2020-12, [`numeric_schema`]) lists every field as
//! required, and Foxglove plots the fields without plug-ins (`/plant.x`).
//! NaN and infinite values are written as `null` (JSON has no NaN): a
//! channel declared with [`Field`]s ([`McapLogger::add_fields_channel`])
//! types the fields that can be null `["number", "null"]` and says when, the
//! others `"number"`; one declared by names alone types every field
//! `["number", "null"]`. Event
//! channels with their own schema (fault transitions, see
//! [`crate::fault::FaultRecord`]) take any `Serialize` value
//! ([`McapLogger::add_json_channel`], [`McapLogger::write_json`]).
//!
//! Times: `log_time` and `publish_time` are the simulated time in integer
//! nanoseconds (`round(t_s * 1e9)`); `t_s` repeats it in seconds for readers
//! that only see the JSON.
//!
//! What the logger adds to the MCAP writer: the JSON text of each numeric
//! message, built in a reused buffer (shortest round-trip floats, the text
//! serde_json writes, with a cache of recent values); the channel, field,
//! time and length checks ([`LogError`]); and the file's life cycle below.
//! The writer assembles each chunk in memory, compresses it on the caller's
//! thread and writes it whole with its message indexes; the summary
//! (schemas, channels, statistics, chunk and metadata indexes) and the
//! footer come at [`McapLogger::finish`]. Memory stays flat whatever the
//! run's length, except the summary's chunk index (about a hundred bytes
//! per chunk, a chunk per few thousand ticks).
//!
//! Compression and chunk size ([`LogOptions`]; `pneu-sim run
//! --log-compression zstd|lz4|none`): the default is zstd (level 1) in
//! chunks of 1 MiB of uncompressed records. On `pneu-sim run
//! reference-cylinder --duration 10` zstd writes a 2.0 MB file, lz4 3.0 MB
//! and uncompressed chunks 6.7 MB; lz4 is about 1.4x cheaper in time than
//! zstd and uncompressed chunks about 2x, but logs are kept and shared, so
//! the default is the smallest file, and the other two are there for runs
//! where the logging time matters more than the disk. Level 1 is both
//! faster and smaller here than zstd's default level 3; zstd's worker
//! threads do not pay on a machine whose cores run simulations; files
//! grow by 3 % from 1 MiB chunks down to 64 KiB and shrink by under 0.2 %
//! up to 4 MiB, at the same cost.
//!
//! Closing: [`McapLogger::finish`] writes the summary and footer and flushes
//! the file; if the logger is dropped without it (an early return, a panic
//! unwinding), `Drop` finishes it, so the file is complete and indexed. An
//! interrupted run (Ctrl-C, SIGTERM) should stop its loop and finish:
//! [`install_interrupt_handler`] returns a [`StopFlag`] the loop polls. I/O
//! errors (an unwritable path, a full disk) come back as [`LogError`], never
//! as a panic.

mod options;
mod schema;

use mcap::records::{MessageHeader, Metadata};
use mcap::write::NoSeek;
use mcap::{WriteOptions, Writer};
pub use options::{LogCompression, LogOptions, UnknownCompression, DEFAULT_CHUNK_SIZE};
pub use schema::{numeric_schema, unit_of, Field, SCHEMA_DIALECT};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The name of the time field every numeric message starts with.
pub const TIME_FIELD: &str = "t_s";

/// The start of every numeric message, up to the time's value.
const TIME_PREFIX: &[u8] = b"{\"t_s\":";

/// The compression level given to the MCAP writer: zstd level 1 (module
/// doc); for lz4 any level up to 2 is its fast default.
const COMPRESSION_LEVEL: u32 = 1;

/// Worker threads of the zstd encoder: none, the chunks are compressed on
/// the caller's thread (module doc).
const ZSTD_THREADS: u32 = 0;

/// What can go wrong while logging.
#[derive(Debug)]
#[non_exhaustive]
pub enum LogError {
    /// The file could not be created (missing folder, no permission, a
    /// folder of that name).
    Create {
        /// The path given.
        path: PathBuf,
        /// The operating system's error.
        source: io::Error,
    },
    /// Writing or closing the file failed (a full disk, a removed device).
    Io(io::Error),
    /// The MCAP writer reported an error that is not an I/O error.
    Mcap(mcap::McapError),
    /// A message could not be serialised to JSON.
    Json(serde_json::Error),
    /// A string or map longer than an MCAP `u32` length (4 GiB): `what`
    /// names it (`"a channel topic"`, `"a metadata map"`, ...). Nothing was
    /// written; the logger stays usable.
    TooLong {
        /// What is too long.
        what: &'static str,
        /// Its length in bytes.
        bytes: usize,
    },
    /// The logger was already finished.
    Finished,
    /// An earlier write failed; the file is not written further.
    Failed,
    /// A channel id that this logger did not hand out.
    UnknownChannel(ChannelId),
    /// `write` on an event channel, or `write_json` on a numeric one.
    WrongChannelKind {
        /// The channel's topic.
        topic: String,
    },
    /// A numeric message with a number of values other than its fields'.
    FieldCount {
        /// The channel's topic.
        topic: String,
        /// Declared fields.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A message time that is negative, NaN, infinite or beyond u64 ns.
    BadTime {
        /// The channel's topic.
        topic: String,
        /// The time given (s).
        t_s: f64,
    },
    /// A topic registered twice, or an empty topic.
    BadTopic(String),
    /// A field name that is empty, repeated, reserved (`t_s`) or not of the
    /// form `[A-Za-z_][A-Za-z0-9_]*`.
    BadField {
        /// The channel's topic.
        topic: String,
        /// The field name.
        field: String,
    },
    /// The signal handler could not be installed.
    Signal(String),
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LogError::Create { path, source } => {
                write!(f, "cannot create the log file {}: {source}", path.display())
            }
            LogError::Io(e) => write!(f, "writing the log file failed: {e}"),
            LogError::Mcap(e) => write!(f, "MCAP writer error: {e}"),
            LogError::Json(e) => write!(f, "cannot serialise a log message: {e}"),
            LogError::TooLong { what, bytes } => {
                write!(f, "{what} of {bytes} bytes does not fit an MCAP u32 length")
            }
            LogError::Finished => write!(f, "the log was already finished"),
            LogError::Failed => write!(f, "the log stopped after an earlier write error"),
            LogError::UnknownChannel(id) => write!(f, "unknown log channel {}", id.0),
            LogError::WrongChannelKind { topic } => {
                write!(
                    f,
                    "channel `{topic}` has the other kind (numeric vs JSON event)"
                )
            }
            LogError::FieldCount {
                topic,
                expected,
                got,
            } => write!(
                f,
                "channel `{topic}` has {expected} fields, got {got} values"
            ),
            LogError::BadTime { topic, t_s } => {
                write!(
                    f,
                    "message time {t_s} s on `{topic}` is not a finite time >= 0"
                )
            }
            LogError::BadTopic(t) => write!(f, "topic `{t}` is empty or registered twice"),
            LogError::BadField { topic, field } => write!(
                f,
                "field `{field}` of `{topic}` is empty, repeated, reserved (`{TIME_FIELD}`) \
                 or not of the form [A-Za-z_][A-Za-z0-9_]*"
            ),
            LogError::Signal(e) => write!(f, "cannot install the interrupt handler: {e}"),
        }
    }
}

impl std::error::Error for LogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            LogError::Create { source, .. } => Some(source),
            LogError::Io(e) => Some(e),
            LogError::Mcap(e) => Some(e),
            LogError::Json(e) => Some(e),
            _ => None,
        }
    }
}

impl From<mcap::McapError> for LogError {
    fn from(e: mcap::McapError) -> Self {
        match e {
            mcap::McapError::Io(io) => LogError::Io(io),
            other => LogError::Mcap(other),
        }
    }
}

/// Handle of a channel of one [`McapLogger`] (or of another
/// [`SignalSink`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelId(usize);

impl ChannelId {
    /// The id of the `i`-th channel registered on a sink (sinks hand out
    /// ids in registration order).
    pub(crate) fn from_index(i: usize) -> Self {
        Self(i)
    }

    /// The registration index of the channel.
    pub(crate) fn index(self) -> usize {
        self.0
    }
}

/// What the run loop ([`crate::scenario::Simulation::run`]) writes a run's
/// signals into: one metadata record, the channels, one numeric message per
/// channel per tick and the event messages, then `finish`.
///
/// Implemented by the MCAP file writer ([`McapLogger`]), by the in-memory
/// [`crate::record::Recorder`] (a column per signal, for the Python
/// bindings and tests) and by [`crate::record::Tee`] (both at once). The
/// methods mean what [`McapLogger`]'s methods of the same names document;
/// ids are handed out in registration order.
pub trait SignalSink {
    /// Records a metadata record (`name` and string pairs).
    fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError>;
    /// Registers a numeric channel with `fields` (besides the time).
    fn add_channel(&mut self, topic: &str, fields: &[&str]) -> Result<ChannelId, LogError>;
    /// Registers a numeric channel whose fields say which may be null; a
    /// sink without schemas registers the names.
    fn add_fields_channel(&mut self, topic: &str, fields: &[Field]) -> Result<ChannelId, LogError> {
        let names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        self.add_channel(topic, &names)
    }
    /// Registers an event channel with its JSON Schema.
    fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> Result<ChannelId, LogError>;
    /// One numeric message: `values[i]` is field `i` at time `t_s` (s).
    fn write(&mut self, ch: ChannelId, t_s: f64, values: &[f64]) -> Result<(), LogError>;
    /// One event message (any JSON value) at time `t_s` (s).
    fn write_json<T: Serialize + ?Sized>(
        &mut self,
        ch: ChannelId,
        t_s: f64,
        value: &T,
    ) -> Result<(), LogError>;
    /// Ends the recording; calling it again returns the same summary.
    fn finish(&mut self) -> Result<LogSummary, LogError>;
}

impl<W: Write> SignalSink for McapLogger<W> {
    /// Writes a metadata record (`name` and string pairs), for instance the
    /// scenario's TOML and the seed.
    fn write_metadata(
        &mut self,
        name: &str,
        entries: &BTreeMap<String, String>,
    ) -> Result<(), LogError> {
        self.open_writer()?;
        fits_u32(name.len(), "a metadata name")?;
        fits_u32(map_len(entries), "a metadata map")?;
        let metadata = Metadata {
            name: name.to_owned(),
            metadata: entries.clone(),
        };
        self.guarded(|w| Ok(w.write_metadata(&metadata)?))
    }

    /// Registers a numeric channel on `topic` with `fields` (besides the
    /// automatic `t_s`), schema from [`numeric_schema`] named
    /// `pneu.<topic without the leading slash>`, every field typed
    /// `["number", "null"]` (the logger cannot know which values may be NaN;
    /// [`add_fields_channel`](Self::add_fields_channel) says it). Field names
    /// must be unique and of the form `[A-Za-z_][A-Za-z0-9_]*` (simple
    /// Foxglove paths); `t_s` is reserved.
    fn add_channel(&mut self, topic: &str, fields: &[&str]) -> Result<ChannelId, LogError> {
        let fields: Vec<Field> = fields
            .iter()
            .map(|f| Field::nullable(*f, schema::UNKNOWN_NULL))
            .collect();
        self.add_fields_channel(topic, &fields)
    }

    /// Registers a numeric channel as [`add_channel`](Self::add_channel)
    /// does, its schema typing only the fields with a
    /// [`Field::null_when`] as nullable.
    fn add_fields_channel(&mut self, topic: &str, fields: &[Field]) -> Result<ChannelId, LogError> {
        let mut seen = std::collections::HashSet::with_capacity(fields.len());
        for f in fields {
            let name = f.name.as_str();
            if !valid_field(name) || name == TIME_FIELD || !seen.insert(name) {
                return Err(LogError::BadField {
                    topic: topic.to_owned(),
                    field: name.to_owned(),
                });
            }
        }
        let keys = fields.iter().map(|f| format!(",\"{}\":", f.name)).collect();
        let schema = numeric_schema(topic, fields);
        self.register(topic, &schema_name(topic), &schema, Kind::Numeric { keys })
    }

    /// Registers an event channel on `topic` whose messages are JSON values
    /// described by `schema` (a JSON Schema), under `schema_name`.
    fn add_json_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
    ) -> Result<ChannelId, LogError> {
        self.register(topic, schema_name, schema, Kind::Json)
    }

    /// Writes one numeric message on `ch` at simulated time `t_s` (s):
    /// `values[i]` is the value of the channel's field `i`; NaN and infinite
    /// values are written as `null`. No allocation once the text buffer has
    /// grown to the longest message.
    ///
    /// Errors: a wrong channel or number of values, a bad time (nothing is
    /// written, the logger stays usable); a write error (the logger is then
    /// failed); a finished logger.
    fn write(&mut self, ch: ChannelId, t_s: f64, values: &[f64]) -> Result<(), LogError> {
        self.open_writer()?;
        self.numeric_channel(ch, values.len())?;
        self.write_checked(ch.0, t_s, values.iter().copied())
    }

    /// Writes `value` as a JSON message on the event channel `ch` at
    /// simulated time `t_s` (s). Non-finite floats inside become `null`.
    fn write_json<T: Serialize + ?Sized>(
        &mut self,
        ch: ChannelId,
        t_s: f64,
        value: &T,
    ) -> Result<(), LogError> {
        self.open_writer()?;
        let c = self
            .channels
            .get(ch.0)
            .ok_or(LogError::UnknownChannel(ch))?;
        if !matches!(c.kind, Kind::Json) {
            return Err(LogError::WrongChannelKind {
                topic: c.topic.clone(),
            });
        }
        let log_time = time_ns(&c.topic, t_s)?;
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, value).map_err(LogError::Json)?;
        self.emit(ch.0, log_time)
    }

    /// Closes the last chunk, writes the summary (schemas, channels,
    /// statistics, chunk indexes) and the footer, and flushes the file.
    /// Calling it again returns the same summary. After a write error it
    /// returns [`LogError::Failed`] (the file is incomplete).
    fn finish(&mut self) -> Result<LogSummary, LogError> {
        match &self.state {
            State::Finished(s) => return Ok(s.clone()),
            State::Failed => return Err(LogError::Failed),
            State::Open => {}
        }
        let Some(mut writer) = self.writer.take() else {
            self.state = State::Failed;
            return Err(LogError::Failed);
        };
        if let Err(e) = writer.finish() {
            self.state = State::Failed;
            return Err(e.into());
        }
        let mut inner = writer.into_inner().into_inner();
        // Flushing the file buffer reports the error a full disk gives at
        // this point.
        if let Err(e) = inner.flush() {
            self.state = State::Failed;
            return Err(LogError::Io(e));
        }
        if let Some(output) = self.output.take() {
            if let Err(e) = output.persist() {
                self.state = State::Failed;
                return Err(LogError::Io(e));
            }
        }
        self.inner = Some(inner);
        let summary = LogSummary {
            path: self.path.clone(),
            messages: self
                .channels
                .iter()
                .map(|c| (c.topic.clone(), c.count))
                .collect(),
        };
        self.state = State::Finished(summary.clone());
        Ok(summary)
    }
}

/// Messages written per topic, returned by [`McapLogger::finish`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogSummary {
    /// The file written (`None` for a logger on a caller's writer).
    pub path: Option<PathBuf>,
    /// Message count per topic.
    pub messages: BTreeMap<String, u64>,
}

#[derive(Debug)]
enum Kind {
    /// Numeric: the pre-escaped `,"name":` prefixes of the fields.
    Numeric { keys: Vec<String> },
    /// JSON events with a caller-given schema.
    Json,
}

#[derive(Debug)]
struct Channel {
    topic: String,
    mcap_id: u16,
    kind: Kind,
    sequence: u32,
    count: u64,
}

enum State {
    Open,
    Failed,
    Finished(LogSummary),
}

/// A streaming MCAP writer for simulation signals (see the module doc).
///
/// `W` is the byte sink: a buffered file for [`McapLogger::create`], any
/// `Write` (an in-memory `Cursor<Vec<u8>>`) for
/// [`McapLogger::from_writer`].
pub struct McapLogger<W: Write = BufWriter<File>> {
    writer: Option<Writer<NoSeek<W>>>,
    /// The sink after a successful finish, for [`McapLogger::into_inner`].
    inner: Option<W>,
    path: Option<PathBuf>,
    channels: Vec<Channel>,
    buf: Vec<u8>,
    /// The last message time: its bits, its ns and its JSON text (every
    /// channel of a tick is written at the same time).
    last_time: Option<(u64, u64)>,
    time_text: NumberText,
    numbers: NumberCache,
    state: State,
    /// The file being written under a temporary name, renamed into place
    /// by a successful finish (dropped unfinished: removed).
    output: Option<crate::output::OutputFile>,
}

/// The JSON text of one finite `f64` (at most 24 bytes, zmij's buffer).
#[derive(Clone, Copy)]
struct NumberText {
    len: u8,
    bytes: [u8; 24],
}

impl NumberText {
    const EMPTY: Self = Self {
        len: 0,
        bytes: [0; 24],
    };

    /// `v` (finite) as serde_json writes it: the shortest text that reads
    /// back as `v` (zmij, the formatter serde_json calls).
    fn format(v: f64) -> Self {
        let mut b = zmij::Buffer::new();
        let s = b.format_finite(v).as_bytes();
        let mut t = Self::EMPTY;
        t.bytes[..s.len()].copy_from_slice(s);
        t.len = s.len() as u8;
        t
    }

    fn as_bytes(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }
}

/// A direct-mapped cache of number texts keyed by the `f64`'s bits: a run
/// writes many values twice in one tick (`/plant.x` and `/measurement.x`,
/// `/command.u` and `u_applied`) and some for many ticks (a held reference,
/// a clamped command), and formatting is most of a message's cost. Equal
/// bits give equal text, so the log is the same with or without it.
struct NumberCache {
    slots: Box<[(u64, NumberText); NumberCache::SLOTS]>,
}

impl NumberCache {
    const SLOTS: usize = 64;

    fn new() -> Self {
        Self {
            slots: Box::new([(0, NumberText::EMPTY); Self::SLOTS]),
        }
    }

    /// Appends `v`'s JSON text to `out`: `null` for NaN and infinities.
    fn push(&mut self, v: f64, out: &mut Vec<u8>) {
        if !v.is_finite() {
            out.extend_from_slice(b"null");
            return;
        }
        let bits = v.to_bits();
        // Fibonacci hashing: the top 6 bits of bits * 2^64 / phi.
        let i = (bits.wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 58) as usize;
        let slot = &mut self.slots[i % Self::SLOTS];
        if slot.1.len == 0 || slot.0 != bits {
            *slot = (bits, NumberText::format(v));
        }
        // A fixed-size copy (no call to memcpy) cut back to the text.
        let end = out.len() + usize::from(slot.1.len);
        out.extend_from_slice(&slot.1.bytes);
        out.truncate(end);
    }
}

impl<W: Write> fmt::Debug for McapLogger<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapLogger")
            .field("path", &self.path)
            .field("channels", &self.channels)
            .finish_non_exhaustive()
    }
}

fn valid_field(f: &str) -> bool {
    let mut chars = f.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn schema_name(topic: &str) -> String {
    let trimmed = topic.trim_start_matches('/').replace('/', ".");
    format!("pneu.{trimmed}")
}

fn time_ns(topic: &str, t_s: f64) -> Result<u64, LogError> {
    let ns = (t_s * 1e9).round();
    // u64::MAX as f64 rounds up to 2^64, which is out of range: use `<`.
    if t_s.is_finite() && ns >= 0.0 && ns < u64::MAX as f64 {
        Ok(ns as u64)
    } else {
        Err(LogError::BadTime {
            topic: topic.to_owned(),
            t_s,
        })
    }
}

/// Whether `e` is a refusal of an argument, checked before anything is
/// written (the logger stays usable), rather than a failed write.
fn is_refused_argument(e: &LogError) -> bool {
    use mcap::McapError as M;
    matches!(
        e,
        LogError::TooLong { .. }
            | LogError::Mcap(
                M::TooManyChannels
                    | M::TooManySchemas
                    | M::UnknownChannel(..)
                    | M::UnknownSchema(..)
            )
    )
}

/// The header record's library field.
const LIBRARY: &str = concat!("pneu-sim ", env!("CARGO_PKG_VERSION"));

/// The MCAP writer's settings for `options`: chunked, indexed, with the
/// summary section (statistics, chunk and metadata indexes).
fn write_options(options: LogOptions) -> WriteOptions {
    WriteOptions::new()
        .profile("")
        .library(LIBRARY)
        .compression(options.compression.mcap())
        .compression_level(COMPRESSION_LEVEL)
        .compression_threads(ZSTD_THREADS)
        .chunk_size(Some(options.chunk_size_bytes.max(1)))
        // The sink is any `Write`: chunks are assembled in memory and
        // written whole.
        .disable_seeking(true)
}

/// A length as an MCAP `u32` length field holds it, or an error naming
/// what is too long. The MCAP writer would cut such a length silently.
fn fits_u32(bytes: usize, what: &'static str) -> Result<(), LogError> {
    if u32::try_from(bytes).is_ok() {
        Ok(())
    } else {
        Err(LogError::TooLong { what, bytes })
    }
}

/// The byte length of a string map as MCAP writes it (a `u32` length and
/// the text of each key and value), saturating.
fn map_len(entries: &BTreeMap<String, String>) -> usize {
    entries.iter().fold(0usize, |n, (k, v)| {
        n.saturating_add(8)
            .saturating_add(k.len())
            .saturating_add(v.len())
    })
}

impl McapLogger {
    /// Creates (truncates) the file at `path` with default [`LogOptions`] and
    /// writes the MCAP header.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, LogError> {
        Self::create_with(path, LogOptions::default())
    }

    /// Creates the file at `path` with `options`. It is written under a
    /// temporary name in the same folder and renamed to `path` by
    /// [`finish`](McapLogger::finish) ([`crate::output`]): `path` is never a
    /// partial log, and a log that fails keeps the previous file.
    pub fn create_with(path: impl AsRef<Path>, options: LogOptions) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        let create = |source| LogError::Create {
            path: path.clone(),
            source,
        };
        let output = crate::output::OutputFile::reserve(&path).map_err(create)?;
        let file = output.open().map_err(create)?;
        let mut log = Self::from_writer(BufWriter::with_capacity(1 << 16, file), options)?;
        log.path = Some(path);
        log.output = Some(output);
        Ok(log)
    }
}

impl<W: Write> McapLogger<W> {
    /// A logger writing to `sink` (its start is the start of the file).
    pub fn from_writer(sink: W, options: LogOptions) -> Result<Self, LogError> {
        let writer = write_options(options).create(NoSeek::new(sink))?;
        Ok(Self {
            writer: Some(writer),
            inner: None,
            path: None,
            channels: Vec::new(),
            buf: Vec::with_capacity(1024),
            last_time: None,
            time_text: NumberText::EMPTY,
            numbers: NumberCache::new(),
            state: State::Open,
            output: None,
        })
    }

    /// The file's path (`None` for [`from_writer`](Self::from_writer)).
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    fn open_writer(&mut self) -> Result<&mut Writer<NoSeek<W>>, LogError> {
        match (&self.state, self.writer.as_mut()) {
            (State::Open, Some(w)) => Ok(w),
            (State::Finished(_), _) => Err(LogError::Finished),
            _ => Err(LogError::Failed),
        }
    }

    /// Runs a writer operation; an error marks the logger failed, except
    /// the checks of its arguments ([`LogError::TooLong`], an unknown id,
    /// too many channels), which come before anything is written.
    fn guarded<T>(
        &mut self,
        op: impl FnOnce(&mut Writer<NoSeek<W>>) -> Result<T, LogError>,
    ) -> Result<T, LogError> {
        let w = self.open_writer()?;
        op(w).inspect_err(|e| {
            if !is_refused_argument(e) {
                self.state = State::Failed;
            }
        })
    }

    fn register(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &serde_json::Value,
        kind: Kind,
    ) -> Result<ChannelId, LogError> {
        if topic.is_empty() || self.channels.iter().any(|c| c.topic == topic) {
            return Err(LogError::BadTopic(topic.to_owned()));
        }
        fits_u32(topic.len(), "a channel topic")?;
        fits_u32(schema_name.len(), "a schema name")?;
        let data = serde_json::to_vec(schema).map_err(LogError::Json)?;
        fits_u32(data.len(), "a schema")?;
        let mcap_id = self.guarded(|w| {
            let schema_id = w.add_schema(schema_name, "jsonschema", &data)?;
            Ok(w.add_channel(schema_id, topic, "json", &BTreeMap::new())?)
        })?;
        self.channels.push(Channel {
            topic: topic.to_owned(),
            mcap_id,
            kind,
            sequence: 0,
            count: 0,
        });
        Ok(ChannelId(self.channels.len() - 1))
    }

    fn emit(&mut self, ch: usize, log_time: u64) -> Result<(), LogError> {
        let (id, sequence) = (self.channels[ch].mcap_id, self.channels[ch].sequence);
        let data = std::mem::take(&mut self.buf);
        let header = MessageHeader {
            channel_id: id,
            sequence,
            log_time,
            publish_time: log_time,
        };
        let res = self.guarded(|w| Ok(w.write_to_known_channel(&header, &data)?));
        self.buf = data;
        res?;
        let c = &mut self.channels[ch];
        c.sequence = c.sequence.wrapping_add(1);
        c.count += 1;
        Ok(())
    }

    /// The topic and the `,"name":` keys of the numeric channel `ch`, which
    /// must have `n` fields.
    fn numeric_channel(&self, ch: ChannelId, n: usize) -> Result<(&str, &[String]), LogError> {
        let c = self
            .channels
            .get(ch.0)
            .ok_or(LogError::UnknownChannel(ch))?;
        let Kind::Numeric { keys } = &c.kind else {
            return Err(LogError::WrongChannelKind {
                topic: c.topic.clone(),
            });
        };
        if keys.len() != n {
            return Err(LogError::FieldCount {
                topic: c.topic.clone(),
                expected: keys.len(),
                got: n,
            });
        }
        Ok((&c.topic, keys))
    }

    /// Writes one numeric message on channel index `ch` (a numeric channel)
    /// with `values` (as many as its fields, checked by the caller).
    fn write_checked(
        &mut self,
        ch: usize,
        t_s: f64,
        values: impl Iterator<Item = f64>,
    ) -> Result<(), LogError> {
        let Some(Channel {
            topic,
            kind: Kind::Numeric { keys },
            ..
        }) = self.channels.get(ch)
        else {
            return Err(LogError::UnknownChannel(ChannelId(ch)));
        };
        let log_time = match self.last_time {
            Some((bits, ns)) if bits == t_s.to_bits() => ns,
            _ => {
                let ns = time_ns(topic, t_s)?;
                self.last_time = Some((t_s.to_bits(), ns));
                self.time_text = NumberText::format(t_s);
                ns
            }
        };
        self.buf.clear();
        self.buf.extend_from_slice(TIME_PREFIX);
        self.buf.extend_from_slice(self.time_text.as_bytes());
        for (k, v) in keys.iter().zip(values) {
            self.buf.extend_from_slice(k.as_bytes());
            self.numbers.push(v, &mut self.buf);
        }
        self.buf.push(b'}');
        self.emit(ch, log_time)
    }

    /// Writes one numeric message from `(field name, value)` pairs, which
    /// must name the channel's fields in their declared order (checked, so a
    /// signal list that changed shape is an error rather than a mislabelled
    /// log); otherwise as [`write`](Self::write).
    pub fn write_pairs(
        &mut self,
        ch: ChannelId,
        t_s: f64,
        pairs: &[(&str, f64)],
    ) -> Result<(), LogError> {
        self.open_writer()?;
        let (topic, keys) = self.numeric_channel(ch, pairs.len())?;
        // keys[i] is `,"name":`.
        for (k, (name, _)) in keys.iter().zip(pairs) {
            if k.get(2..k.len() - 2) != Some(*name) {
                return Err(LogError::BadField {
                    topic: topic.to_owned(),
                    field: (*name).to_owned(),
                });
            }
        }
        self.write_checked(ch.0, t_s, pairs.iter().map(|(_, v)| *v))
    }

    /// Messages written so far on `ch` (0 for an unknown id).
    pub fn message_count(&self, ch: ChannelId) -> u64 {
        self.channels.get(ch.0).map_or(0, |c| c.count)
    }

    /// The sink after a successful [`finish`](Self::finish) (`None` before,
    /// or after an error), for example the bytes of an in-memory log.
    pub fn into_inner(mut self) -> Option<W> {
        self.inner.take()
    }
}

impl<W: Write> Drop for McapLogger<W> {
    /// Finishes the file if [`McapLogger::finish`] was not called; errors
    /// cannot be reported here and are ignored (call `finish` to see them).
    fn drop(&mut self) {
        if matches!(self.state, State::Open) {
            let _ = self.finish();
        }
    }
}

/// A flag the simulation loop polls to stop early and finish its log.
///
/// Cloning shares the flag. [`install_interrupt_handler`] connects the
/// process-wide one to SIGINT and SIGTERM; tests and callers can also set it
/// themselves ([`StopFlag::request_stop`]).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

impl StopFlag {
    /// A new, cleared flag (not connected to any signal).
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the loop to stop.
    pub fn request_stop(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    pub fn is_stop_requested(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }

    /// Clears the request (to run again after an interrupted run).
    pub fn clear(&self) {
        self.0.store(false, Ordering::SeqCst);
    }
}

static INTERRUPT: Mutex<Option<StopFlag>> = Mutex::new(None);

/// Installs a SIGINT/SIGTERM/SIGHUP (Ctrl-C) handler that sets the
/// returned flag, once per process; later calls return the same flag. The
/// simulation loop polls [`StopFlag::is_stop_requested`] once per tick,
/// stops, finishes its log and reports the interruption. Further signals
/// only set the flag again: they never cut the finishing short (`timeout`
/// signals its child and then the child's process group, and a second
/// Ctrl-C is common), so the log is always finished and indexed.
///
/// It replaces the current SIGINT, SIGTERM and SIGHUP dispositions, including the
/// "ignored" that a non-interactive shell gives background jobs. Fails with
/// [`LogError::Signal`] if another handler was already installed through the
/// `ctrlc` crate.
pub fn install_interrupt_handler() -> Result<StopFlag, LogError> {
    let mut slot = INTERRUPT.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(flag) = slot.as_ref() {
        return Ok(flag.clone());
    }
    let flag = StopFlag::new();
    let in_handler = flag.clone();
    // `set_handler`, not `try_set_handler`: a shell starts background jobs
    // with SIGINT ignored, and the run should still close its log on it.
    ctrlc::set_handler(move || in_handler.request_stop())
        .map_err(|e| LogError::Signal(e.to_string()))?;
    *slot = Some(flag.clone());
    Ok(flag)
}

#[cfg(test)]
mod tests;
