//! Firmware-in-the-loop replay, shared by the Cortex-M4 firmware
//! (`firmware/src/main.rs`) and its host reference build
//! (`src/bin/replay_host.rs`): the same code, in f32, over the same trace,
//! must print the same bytes on both.
//!
//! Per tick of a recorded [`trace`] it runs, in `f32`:
//! - pneu-core's soft rotary ARC ([`SoftRotary`], SOFT: inverse MPI
//!   feedforward, PI, ARC pressure law with projection adaptation of the
//!   valve conductance, ToF volume estimator), preset
//!   [`SoftRotaryConfig::soft_paper`] (variable volume);
//! - one cylinder's ARC motion controller on chamber A ([`ArcMotion`],
//!   SYNC: backstepping, `d_F0` / `d_pa0` adaptation, `C_q` RLS) and ARC
//!   pressure controller on chamber B ([`ArcPressure`]), presets
//!   `sync_paper`, with the motion controller's `C_q` estimate passed to the
//!   pressure controller each tick (as `SyncPair` does with
//!   `share_flow_coefficient`).
//!
//! [`run`] writes one text line per tick (tick index, the four commands as
//! `f32` bit patterns and the three fault-flag words, all hex), then the
//! final estimates (bit patterns), the tick count and an FNV-1a 64 hash of
//! every tick line. No allocation, no `std`, no panic on any trace (a
//! malformed one is refused by [`trace::Trace::parse`]).
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod cost;
pub mod trace;

use pneu_core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu_core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, SoftRotaryState,
};
use pneu_core::error::ConfigError;
use pneu_core::trajectory::RefSample;
use trace::{Tick, Trace, TraceError};

/// The commands and fault flags of one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Commands {
    /// Soft rotary charging duty `u_1`.
    pub u1: f32,
    /// Soft rotary exhausting duty `u_2`.
    pub u2: f32,
    /// Cylinder chamber-A valve command [V] (ARC motion).
    pub u_a: f32,
    /// Cylinder chamber-B valve command [V] (ARC pressure).
    pub u_b: f32,
    /// Fault flags of the soft rotary, motion and pressure controllers.
    pub flags: [u16; 3],
}

/// The three controllers, in f32.
#[derive(Debug, Clone, Copy)]
pub struct Replay {
    soft: SoftRotary<f32>,
    motion: ArcMotion<f32>,
    pressure: ArcPressure<f32>,
}

impl Replay {
    /// The controllers at rest with their seed presets (module doc).
    ///
    /// Each controller is built in its own never-inlined function, compiled
    /// in this crate (opt-level "z", see `firmware/Cargo.toml`): built side
    /// by side in one function, the three `Result`s and their configs share
    /// one stack frame of over 12 KB whose moves (`add.w` to reach the far
    /// offsets, `ldm`/`stm` copies) took 4 KB more `.text`.
    #[inline(never)]
    pub fn new() -> Result<Self, ConfigError> {
        Ok(Self {
            soft: new_soft()?,
            motion: new_motion()?,
            pressure: new_pressure()?,
        })
    }

    /// One tick of period `dt` [s], through the controllers' commands-only
    /// entry points (`update_commands`: the same commands and state as
    /// `update`, without the diagnostics). Never inlined: the controllers'
    /// updates are compiled once, in this crate, at its opt-level.
    #[inline(never)]
    pub fn step(&mut self, t: &Tick, dt: f32) -> Commands {
        let s = self.soft.update_commands(
            &SoftRotaryMeasurement {
                theta_rad: t.theta,
                pressure: t.pressure,
                p_reg: t.p_reg,
                tof_distance: t.tof,
            },
            &SoftRotaryReference {
                theta_rad: t.theta_d,
                theta_rate_rad_s: t.theta_d_rate,
                theta_accel_rad_s2: Default::default(),
            },
            dt,
        );
        let meas = CylinderMeasurement {
            x: t.x,
            v: t.v,
            p_a: t.p_a,
            p_b: t.p_b,
            p_s: t.p_s,
        };
        let counter = PressureReference {
            p: t.p_bd,
            rate: t.p_bd_rate,
        };
        let m = self.motion.update_commands(
            &meas,
            &ArcMotionReference {
                motion: RefSample {
                    pos: t.x_d[0],
                    vel: t.x_d[1],
                    acc: t.x_d[2],
                    jerk: t.x_d[3],
                },
                counter,
            },
            dt,
        );
        self.pressure
            .set_flow_coefficient(self.motion.flow_coefficient());
        let p = self.pressure.update_commands(&meas, &counter, dt);
        Commands {
            u1: s.command[0],
            u2: s.command[1],
            u_a: m.command[0],
            u_b: p.command[0],
            flags: [s.flags.0, m.flags.0, p.flags.0],
        }
    }

    /// The adapted estimates: soft rotary `^gamma = [K_c1, K_c0]`
    /// [m^3/(s Pa)], `d_F0^` [N], `d_pa0^` [Pa/s], `C_q^`, and the pressure
    /// controller's disturbance estimate `d_p0^` [Pa/s].
    pub fn estimates(&self) -> [f32; 6] {
        let g = self.soft.gamma_hat();
        [
            g[0],
            g[1],
            self.motion.d_f0(),
            self.motion.d_pa0(),
            self.motion.flow_coefficient(),
            self.pressure.disturbance_estimate(),
        ]
    }
}

/// The soft rotary ARC with [`SoftRotaryConfig::soft_paper`] (see
/// [`Replay::new`] for why it is not inlined).
#[inline(never)]
fn new_soft() -> Result<SoftRotary<f32>, ConfigError> {
    SoftRotary::new(SoftRotaryConfig::soft_paper())
}

/// The ARC motion controller with [`ArcMotionConfig::sync_paper`].
#[inline(never)]
fn new_motion() -> Result<ArcMotion<f32>, ConfigError> {
    ArcMotion::new(ArcMotionConfig::sync_paper())
}

/// The ARC pressure controller with [`ArcPressureConfig::sync_paper`].
#[inline(never)]
fn new_pressure() -> Result<ArcPressure<f32>, ConfigError> {
    ArcPressure::new(ArcPressureConfig::sync_paper())
}

/// `core::mem::size_of` of the controllers and their configs in f32 on the
/// target this is built for, as `(name, bytes)`.
pub fn sizes() -> [(&'static str, usize); 8] {
    use core::mem::size_of;
    [
        ("SoftRotary<f32>", size_of::<SoftRotary<f32>>()),
        ("SoftRotaryConfig<f32>", size_of::<SoftRotaryConfig<f32>>()),
        (
            "SoftRotaryState<f32,10>",
            size_of::<SoftRotaryState<f32, 10>>(),
        ),
        ("ArcMotion<f32>", size_of::<ArcMotion<f32>>()),
        ("ArcMotionConfig<f32>", size_of::<ArcMotionConfig<f32>>()),
        ("ArcPressure<f32>", size_of::<ArcPressure<f32>>()),
        (
            "ArcPressureConfig<f32>",
            size_of::<ArcPressureConfig<f32>>(),
        ),
        ("Replay", size_of::<Replay>()),
    ]
}

/// Why [`run`] did not replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunError {
    /// The bytes are not a trace.
    Trace(TraceError),
    /// A preset was refused (a pneu-core bug).
    Config(ConfigError),
}

/// What [`run`] replayed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Ticks replayed.
    pub ticks: usize,
    /// FNV-1a 64 hash of every tick line.
    pub hash: u64,
}

/// FNV-1a 64: offset basis and prime.
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

/// A line being formatted (fixed capacity, no allocation).
pub(crate) struct Line {
    buf: [u8; 96],
    len: usize,
}

impl Line {
    pub(crate) fn new() -> Self {
        Self {
            buf: [0; 96],
            len: 0,
        }
    }

    pub(crate) fn push(&mut self, b: u8) {
        if self.len < self.buf.len() {
            self.buf[self.len] = b;
            self.len += 1;
        }
    }

    pub(crate) fn text(&mut self, s: &str) {
        for b in s.bytes() {
            self.push(b);
        }
    }

    /// `digits` lowercase hex digits of `v`.
    fn hex(&mut self, v: u64, digits: u32) {
        for i in (0..digits).rev() {
            let d = ((v >> (4 * i)) & 0xf) as u8;
            self.push(if d < 10 { b'0' + d } else { b'a' + d - 10 });
        }
    }

    pub(crate) fn dec(&mut self, mut v: usize) {
        let mut tmp = [0u8; 20];
        let mut n = 0;
        loop {
            tmp[n] = b'0' + (v % 10) as u8;
            n += 1;
            v /= 10;
            if v == 0 {
                break;
            }
        }
        for i in (0..n).rev() {
            self.push(tmp[i]);
        }
    }

    pub(crate) fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }
}

/// Writes `size NAME BYTES` lines for [`sizes`] (target dependent, so kept
/// apart from [`run`]'s output, which must not be). Never inlined: it is
/// called once, and inlined its loop over the sizes is unrolled.
#[inline(never)]
pub fn write_sizes(out: &mut dyn FnMut(&[u8])) {
    for (name, bytes) in sizes() {
        let mut l = Line::new();
        l.text("size ");
        l.text(name);
        l.push(b' ');
        l.dec(bytes);
        l.push(b'\n');
        out(l.bytes());
    }
}

/// Replays `trace` (bytes of a [`trace`] file) and writes the lines
/// (module doc) to `out`:
///
/// ```text
/// TTTT U1U1U1U1 U2U2U2U2 UAUAUAUA UBUBUBUB SSSS MMMM PPPP   one per tick (hex)
/// est G1G1G1G1 G2G2G2G2 DFDFDFDF DADADADA CQCQCQCQ DPDPDPDP
/// ticks N
/// hash HHHHHHHHHHHHHHHH
/// ```
///
/// Never inlined: the trace parsing, the construction ([`Replay::new`]) and
/// the tick loop are compiled in this crate, at its opt-level.
#[inline(never)]
pub fn run(trace: &[u8], out: &mut dyn FnMut(&[u8])) -> Result<Summary, RunError> {
    let trace = Trace::parse(trace).map_err(RunError::Trace)?;
    let mut replay = Replay::new().map_err(RunError::Config)?;
    Ok(replay_ticks(&trace, &mut replay, out))
}

/// [`run`]'s tick loop and output lines, from the controllers at rest.
#[inline(never)]
fn replay_ticks(trace: &Trace, replay: &mut Replay, out: &mut dyn FnMut(&[u8])) -> Summary {
    let mut hash = FNV_OFFSET;
    let mut ticks = 0usize;
    for (i, tick) in trace.ticks().enumerate() {
        let c = replay.step(&tick, trace.dt);
        let mut l = Line::new();
        l.hex(i as u64, 4);
        for u in [c.u1, c.u2, c.u_a, c.u_b] {
            l.push(b' ');
            l.hex(u64::from(u.to_bits()), 8);
        }
        for f in c.flags {
            l.push(b' ');
            l.hex(u64::from(f), 4);
        }
        l.push(b'\n');
        for &b in l.bytes() {
            hash = (hash ^ u64::from(b)).wrapping_mul(FNV_PRIME);
        }
        out(l.bytes());
        ticks += 1;
    }
    let mut l = Line::new();
    l.text("est");
    for e in replay.estimates() {
        l.push(b' ');
        l.hex(u64::from(e.to_bits()), 8);
    }
    l.push(b'\n');
    out(l.bytes());
    let mut l = Line::new();
    l.text("ticks ");
    l.dec(ticks);
    l.text("\nhash ");
    l.hex(hash, 16);
    l.push(b'\n');
    out(l.bytes());
    Summary { ticks, hash }
}
