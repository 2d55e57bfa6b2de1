//! The trace format: what a host simulation recorded, one tick per record,
//! and what [`crate::Replay`] feeds to the controllers.
//!
//! Little-endian throughout. A 16-byte header
//!
//! ```text
//! offset 0  magic  b"PNTR"
//! offset 4  u32    format version (1)
//! offset 8  u32    number of ticks N
//! offset 12 f32    control period dt [s]
//! ```
//!
//! then N records of [`FIELDS`] `f32` each ([`Tick::to_words`] order): the
//! soft rotary actuator's measurements (`theta` [rad], chamber `P` and
//! regulator `P_reg` [Pa abs], ToF distance `l` [m], NaN on ticks without a
//! sample) and reference (`theta_d` [rad], `theta_d'` [rad/s]); the
//! cylinder's measurements (`x` [m], `x'` [m/s], `p_a`, `p_b`, `p_s` [Pa
//! abs]) and reference (`x_d`, `x_d'`, `x_d''`, `x_d'''` [m, m/s, m/s^2,
//! m/s^3], counter pressure `p_bd` [Pa abs] and `p_bd'` [Pa/s]).
//!
//! This file is shared: the firmware and its host build read traces with
//! it, and the root package's generator (`examples/firmware_trace.rs`)
//! writes them with it (`#[path]` include), so the layout exists once.

/// Magic bytes at the start of a trace.
pub const MAGIC: [u8; 4] = *b"PNTR";
/// Format version written in the header.
pub const VERSION: u32 = 1;
/// Header length [bytes].
pub const HEADER_BYTES: usize = 16;
/// `f32` fields per tick.
pub const FIELDS: usize = 17;
/// Record length [bytes].
pub const TICK_BYTES: usize = 4 * FIELDS;

/// Inputs of one tick (see the module doc for the units).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Tick {
    /// Soft rotary: measured rotation `theta` [rad].
    pub theta: f32,
    /// Soft rotary: chamber pressure `P` [Pa abs].
    pub pressure: f32,
    /// Soft rotary: regulator pressure `P_reg` [Pa abs].
    pub p_reg: f32,
    /// Soft rotary: ToF distance `l` [m] if a sample arrived this tick.
    pub tof: Option<f32>,
    /// Soft rotary: desired rotation `theta_d` [rad].
    pub theta_d: f32,
    /// Soft rotary: its rate `theta_d'` [rad/s].
    pub theta_d_rate: f32,
    /// Cylinder: position `x` [m].
    pub x: f32,
    /// Cylinder: velocity `x'` [m/s].
    pub v: f32,
    /// Cylinder: chamber-A pressure [Pa abs].
    pub p_a: f32,
    /// Cylinder: chamber-B pressure [Pa abs].
    pub p_b: f32,
    /// Cylinder: supply pressure [Pa abs].
    pub p_s: f32,
    /// Cylinder: `x_d, x_d', x_d'', x_d'''` [m, m/s, m/s^2, m/s^3].
    pub x_d: [f32; 4],
    /// Cylinder: counter pressure `p_bd` [Pa abs].
    pub p_bd: f32,
    /// Cylinder: its rate `p_bd'` [Pa/s].
    pub p_bd_rate: f32,
}

impl Tick {
    /// The record's words in file order (`tof: None` is written as NaN).
    pub fn to_words(self) -> [f32; FIELDS] {
        [
            self.theta,
            self.pressure,
            self.p_reg,
            self.tof.unwrap_or(f32::NAN),
            self.theta_d,
            self.theta_d_rate,
            self.x,
            self.v,
            self.p_a,
            self.p_b,
            self.p_s,
            self.x_d[0],
            self.x_d[1],
            self.x_d[2],
            self.x_d[3],
            self.p_bd,
            self.p_bd_rate,
        ]
    }

    /// The tick from its words (a NaN ToF word means no sample).
    pub fn from_words(w: &[f32; FIELDS]) -> Self {
        Self {
            theta: w[0],
            pressure: w[1],
            p_reg: w[2],
            tof: if w[3].is_nan() { None } else { Some(w[3]) },
            theta_d: w[4],
            theta_d_rate: w[5],
            x: w[6],
            v: w[7],
            p_a: w[8],
            p_b: w[9],
            p_s: w[10],
            x_d: [w[11], w[12], w[13], w[14]],
            p_bd: w[15],
            p_bd_rate: w[16],
        }
    }

    /// The record's bytes.
    pub fn to_bytes(self) -> [u8; TICK_BYTES] {
        let mut b = [0u8; TICK_BYTES];
        for (chunk, w) in b.chunks_exact_mut(4).zip(self.to_words()) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        b
    }

    /// The tick from a record's bytes.
    pub fn from_bytes(b: &[u8; TICK_BYTES]) -> Self {
        let mut w = [0f32; FIELDS];
        for (x, chunk) in w.iter_mut().zip(b.chunks_exact(4)) {
            *x = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
        }
        Self::from_words(&w)
    }
}

/// The header's bytes for `ticks` records of period `dt` [s].
pub fn header(ticks: u32, dt: f32) -> [u8; HEADER_BYTES] {
    let mut h = [0u8; HEADER_BYTES];
    h[0..4].copy_from_slice(&MAGIC);
    h[4..8].copy_from_slice(&VERSION.to_le_bytes());
    h[8..12].copy_from_slice(&ticks.to_le_bytes());
    h[12..16].copy_from_slice(&dt.to_le_bytes());
    h
}

/// Why a byte string is not a trace.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TraceError {
    /// Shorter than the header, or wrong magic.
    NotATrace,
    /// A version this code does not read.
    Version(u32),
    /// The length does not match the header's tick count.
    Length,
}

/// A parsed trace over borrowed bytes.
#[derive(Debug, Clone, Copy)]
pub struct Trace<'a> {
    /// Control period [s].
    pub dt: f32,
    records: &'a [u8],
}

impl<'a> Trace<'a> {
    /// Checks the header and the length.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, TraceError> {
        if bytes.len() < HEADER_BYTES || bytes[0..4] != MAGIC {
            return Err(TraceError::NotATrace);
        }
        let word = |i: usize| [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]];
        let version = u32::from_le_bytes(word(4));
        if version != VERSION {
            return Err(TraceError::Version(version));
        }
        let ticks = u32::from_le_bytes(word(8)) as usize;
        let dt = f32::from_le_bytes(word(12));
        let records = &bytes[HEADER_BYTES..];
        if ticks.checked_mul(TICK_BYTES) != Some(records.len()) {
            return Err(TraceError::Length);
        }
        Ok(Self { dt, records })
    }

    /// Number of ticks.
    pub fn len(&self) -> usize {
        self.records.len() / TICK_BYTES
    }

    /// True if the trace holds no tick.
    pub fn is_empty(&self) -> bool {
        self.records.is_empty()
    }

    /// The ticks in order.
    pub fn ticks(&self) -> impl Iterator<Item = Tick> + 'a {
        self.records.chunks_exact(TICK_BYTES).map(|c| {
            let mut b = [0u8; TICK_BYTES];
            b.copy_from_slice(c);
            Tick::from_bytes(&b)
        })
    }
}
