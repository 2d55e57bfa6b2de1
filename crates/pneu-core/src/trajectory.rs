//! Reference trajectories: position, velocity, acceleration and jerk for the
//! motion controllers (the ARC laws need `x_d`, `x_d'`, `x_d''` and, through
//! the backstepping derivative, `x_d'''`; seed 002's sliding surface needs
//! `y_m'''`).
//!
//! - [`Poly5`]: 5th-order polynomial point-to-point with zero velocity and
//!   acceleration at both ends (seed 002 section 4: 200 mm in 2 s,
//!   [`Poly5Config::seed002`]).
//! - [`SmoothStep`]: a step passed through seed 000's trajectory initialiser,
//!   the critically damped third-order prefilter `x_d = w^3 / (s + w)^3 r`,
//!   evaluated in closed form (seed 000 section IV: step to 0.3 m,
//!   [`SmoothStepConfig::seed000`]). For an arbitrary setpoint signal, run
//!   it through `filter::StateVariableFilter` instead (the same prefilter,
//!   discretised exactly).
//! - [`Sine`]: `offset + amplitude sin(2 pi f t + phase)`.
//! - [`Piecewise`]: a const-generic sequence of the above (and holds), each
//!   evaluated in its local time from its start time.
//!
//! Every trajectory is plain data built once from a validated config, and
//! [`Trajectory::sample`] is a pure function of `t` that never panics.
//! Time `t` is in s, local to the trajectory (0 at its start). Before the
//! start (`t < 0`) and for a NaN `t` the sample is the initial point at rest
//! (zero derivatives); after the end, the end point at rest. SI units
//! (positions in m or rad, whichever the controller uses).

use crate::error::{finite, positive, ConfigError, ErrorKind};
use crate::num::Real;

/// One reference sample: position and its first three derivatives.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefSample<T> {
    /// Position \[m\].
    pub pos: T,
    /// Velocity [m/s].
    pub vel: T,
    /// Acceleration [m/s^2].
    pub acc: T,
    /// Jerk [m/s^3].
    pub jerk: T,
}

impl<T: Real> RefSample<T> {
    /// `pos` with zero derivatives.
    pub fn at_rest(pos: T) -> Self {
        Self {
            pos,
            vel: T::zero(),
            acc: T::zero(),
            jerk: T::zero(),
        }
    }
}

/// A reference trajectory.
pub trait Trajectory<T: Real> {
    /// The reference at local time `t` \[s\]. Never panics; `t < 0` or NaN
    /// gives the initial point at rest, `t` past the end the end point at
    /// rest (see each implementation for trajectories without an end).
    fn sample(&self, t: T) -> RefSample<T>;

    /// The initial point at rest (the sample for `t < 0`).
    fn initial(&self) -> RefSample<T>;
}

/// True when `t` is before the start or NaN.
#[inline]
fn before_start<T: Real>(t: T) -> bool {
    t.is_nan() || t < T::zero()
}

// ---------------------------------------------------------------------------
// 5th-order polynomial
// ---------------------------------------------------------------------------

/// Configuration of [`Poly5`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly5Config<T> {
    /// Start position \[m\], finite.
    pub start: T,
    /// End position \[m\], finite (`end - start` finite too).
    pub end: T,
    /// Duration \[s\], > 0 and finite.
    pub duration: T,
}

impl<T: Real> Poly5Config<T> {
    /// Seed 002 section 4: a 200 mm stroke in 2 s, from 0.
    pub fn seed002() -> Self {
        Self {
            start: T::zero(),
            end: T::of(0.2),
            duration: T::of(2.0),
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite("start", self.start)?;
        finite("end", self.end)?;
        finite("end", self.end - self.start)?;
        positive("duration", self.duration)?;
        // 1/T^3 must stay finite for the jerk.
        let inv = T::one() / self.duration;
        finite("duration", inv * inv * inv)?;
        Ok(())
    }
}

/// Minimum-jerk 5th-order point-to-point (seed 002 section 4):
/// `x(tau) = x0 + D (10 tau^3 - 15 tau^4 + 6 tau^5)`, `tau = t / T`,
/// `D = x1 - x0`; velocity and acceleration are zero at both ends, the jerk
/// `60 D / T^3` there. Peak velocity `15 D / (8 T)` at `T/2`, peak
/// acceleration `10 D / (sqrt(3) T^2)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly5<T> {
    config: Poly5Config<T>,
    delta: T,
    inv_t: T,
}

impl<T: Real> Poly5<T> {
    /// Builds the trajectory.
    pub fn new(config: Poly5Config<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            delta: config.end - config.start,
            inv_t: T::one() / config.duration,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &Poly5Config<T> {
        &self.config
    }

    /// The duration T \[s\].
    pub fn duration(&self) -> T {
        self.config.duration
    }
}

impl<T: Real> Trajectory<T> for Poly5<T> {
    /// `t < 0` or NaN: start at rest; `t >= T` (and `+inf`): end at rest
    /// (exactly `end`); in between the polynomial.
    fn sample(&self, t: T) -> RefSample<T> {
        if before_start(t) {
            return self.initial();
        }
        if t >= self.config.duration {
            return RefSample::at_rest(self.config.end);
        }
        let tau = t * self.inv_t;
        let one = T::one();
        let u = one - tau;
        let d = self.delta;
        let inv = self.inv_t;
        RefSample {
            pos: self.config.start
                + d * tau * tau * tau * (T::of(10.0) + tau * (T::of(-15.0) + T::of(6.0) * tau)),
            vel: d * inv * T::of(30.0) * tau * tau * u * u,
            acc: d * inv * inv * T::of(60.0) * tau * u * (one - tau - tau),
            jerk: d
                * inv
                * inv
                * inv
                * T::of(60.0)
                * (one + tau * (T::of(-6.0) + T::of(6.0) * tau)),
        }
    }

    fn initial(&self) -> RefSample<T> {
        RefSample::at_rest(self.config.start)
    }
}

// ---------------------------------------------------------------------------
// Smooth step (third-order trajectory initialiser)
// ---------------------------------------------------------------------------

/// Configuration of [`SmoothStep`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothStepConfig<T> {
    /// Position before the step \[m\], finite.
    pub start: T,
    /// Step target \[m\], finite (`end - start` finite too).
    pub end: T,
    /// Triple pole `w` of the prefilter `w^3 / (s + w)^3` [rad/s], > 0 and
    /// finite (`w^3` finite too).
    pub pole_rad_s: T,
}

impl<T: Real> SmoothStepConfig<T> {
    /// Seed 000 section IV: a step to 0.3 m through the trajectory
    /// initialiser. The seed does not give the initialiser; we use
    /// `w = 4 rad/s`: 2 % settling in 1.88 s, peak velocity 0.325 m/s, peak
    /// acceleration 1.1 m/s^2, which a 25 mm rodless cylinder at 0.5 MPa
    /// follows.
    pub fn seed000() -> Self {
        Self {
            start: T::zero(),
            end: T::of(0.3),
            pole_rad_s: T::of(4.0),
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite("start", self.start)?;
        finite("end", self.end)?;
        finite("end", self.end - self.start)?;
        positive("pole_rad_s", self.pole_rad_s)?;
        let w = self.pole_rad_s;
        finite("pole_rad_s", (self.end - self.start) * w * w * w)?;
        Ok(())
    }
}

/// A step from `start` to `end` at `t = 0` through the critically damped
/// third-order initialiser `x_d = w^3 / (s + w)^3 r` (seed 000's
/// "trajectory initialization"), in closed form with `a = w t`, `D = end -
/// start`:
/// `x = end - D e^{-a} (1 + a + a^2/2)`, `x' = D w (a^2/2) e^{-a}`,
/// `x'' = D w^2 e^{-a} (a - a^2/2)`, `x''' = D w^3 e^{-a} (1 - 2a + a^2/2)`.
/// Position, velocity and acceleration are continuous (zero at `t = 0`),
/// the jerk jumps to `D w^3`; no overshoot (`x` is monotone). The step has no
/// finite end: for `a >= 60` (remainder `e^{-a}(1 + a + a^2/2) < 2e-23`) the
/// sample is exactly `end` at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothStep<T> {
    config: SmoothStepConfig<T>,
    delta: T,
}

impl<T: Real> SmoothStep<T> {
    /// Builds the trajectory.
    pub fn new(config: SmoothStepConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            delta: config.end - config.start,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SmoothStepConfig<T> {
        &self.config
    }
}

impl<T: Real> Trajectory<T> for SmoothStep<T> {
    /// `t < 0` or NaN: start at rest; `w t >= 60` (and `+inf`): end at rest.
    fn sample(&self, t: T) -> RefSample<T> {
        if before_start(t) {
            return self.initial();
        }
        let w = self.config.pole_rad_s;
        let a = w * t;
        // a is never NaN here (t not NaN, w finite); +inf lands here too.
        if a >= T::of(60.0) {
            return RefSample::at_rest(self.config.end);
        }
        let e = (-a).exp();
        let half_a2 = a * a * T::of(0.5);
        let dw = self.delta * w;
        // e^-a (1 + a + a^2/2) lies in (0, 1], but rounds above 1 for tiny
        // a (t = 5.7e-8 s gave pos = -5.6e-17 for a step from 0): capped,
        // so that pos stays between start and end.
        let remaining = (e * (T::one() + a + half_a2)).min(T::one());
        RefSample {
            pos: self.config.end - self.delta * remaining,
            vel: dw * half_a2 * e,
            acc: dw * w * e * (a - half_a2),
            jerk: dw * w * w * e * (T::one() - a - a + half_a2),
        }
    }

    fn initial(&self) -> RefSample<T> {
        RefSample::at_rest(self.config.start)
    }
}

// ---------------------------------------------------------------------------
// Sinusoid
// ---------------------------------------------------------------------------

/// Configuration of [`Sine`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SineConfig<T> {
    /// Amplitude \[m\], finite (may be negative or zero).
    pub amplitude: T,
    /// Frequency \[Hz\], > 0 and finite (`amplitude (2 pi f)^3` finite too).
    pub frequency_hz: T,
    /// Phase at `t = 0` \[rad\], finite.
    pub phase: T,
    /// Offset \[m\], finite.
    pub offset: T,
}

impl<T: Real> SineConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        finite("amplitude", self.amplitude)?;
        positive("frequency_hz", self.frequency_hz)?;
        let w = self.frequency_hz * T::two_pi();
        finite("frequency_hz", self.amplitude * w * w * w)?;
        finite("phase", self.phase)?;
        finite("offset", self.offset)?;
        Ok(())
    }
}

/// `x = offset + A sin(2 pi f t + phase)` and its derivatives. The phase is
/// reduced through the fractional number of cycles `f t - floor(f t)`, so a
/// long run keeps the accuracy of `f t` (in `f32`, `f t` itself loses
/// resolution past about 1e5 cycles). A sine has no end: `+-inf`, NaN and
/// `t < 0` give the initial point `offset + A sin(phase)` at rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sine<T> {
    config: SineConfig<T>,
    w: T,
}

impl<T: Real> Sine<T> {
    /// Builds the trajectory.
    pub fn new(config: SineConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            w: config.frequency_hz * T::two_pi(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SineConfig<T> {
        &self.config
    }
}

impl<T: Real> Trajectory<T> for Sine<T> {
    fn sample(&self, t: T) -> RefSample<T> {
        if before_start(t) || !t.is_finite() {
            return self.initial();
        }
        let c = &self.config;
        let cycles = c.frequency_hz * t;
        let frac = cycles - cycles.floor();
        let (s, co) = (frac * T::two_pi() + c.phase).sin_cos();
        let a = c.amplitude;
        let w = self.w;
        RefSample {
            pos: c.offset + a * s,
            vel: a * w * co,
            acc: -a * w * w * s,
            jerk: -a * w * w * w * co,
        }
    }

    fn initial(&self) -> RefSample<T> {
        RefSample::at_rest(self.config.offset + self.config.amplitude * self.config.phase.sin())
    }
}

// ---------------------------------------------------------------------------
// Piecewise sequences
// ---------------------------------------------------------------------------

/// One segment of a [`PiecewiseConfig`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentConfig<T> {
    /// A [`Poly5`].
    Poly5(Poly5Config<T>),
    /// A [`SmoothStep`].
    SmoothStep(SmoothStepConfig<T>),
    /// A [`Sine`].
    Sine(SineConfig<T>),
    /// A constant position \[m\], finite.
    Hold(T),
}

impl<T: Default> Default for SegmentConfig<T> {
    /// A hold at 0 (`T::default()`).
    fn default() -> Self {
        SegmentConfig::Hold(T::default())
    }
}

/// A segment and the time it starts at.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PieceConfig<T> {
    /// Start time \[s\], finite; strictly increasing along the sequence.
    pub start_time: T,
    /// The segment, evaluated at `t - start_time`.
    pub segment: SegmentConfig<T>,
}

/// Configuration of [`Piecewise`]: `N >= 1` pieces.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: serde::Serialize",
        deserialize = "T: serde::Deserialize<'de> + Real"
    ))
)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiecewiseConfig<T, const N: usize> {
    /// The pieces in order of start time.
    #[cfg_attr(feature = "serde", serde(with = "serde_array"))]
    pub pieces: [PieceConfig<T>; N],
}

/// Maps a segment's field name to its path inside [`PiecewiseConfig`].
fn nest(e: ConfigError) -> ConfigError {
    let field = match e.field {
        "start" => "pieces.segment.start",
        "end" => "pieces.segment.end",
        "duration" => "pieces.segment.duration",
        "pole_rad_s" => "pieces.segment.pole_rad_s",
        "amplitude" => "pieces.segment.amplitude",
        "frequency_hz" => "pieces.segment.frequency_hz",
        "phase" => "pieces.segment.phase",
        "offset" => "pieces.segment.offset",
        _ => "pieces.segment",
    };
    ConfigError::new(field, e.kind)
}

impl<T: Real, const N: usize> PiecewiseConfig<T, N> {
    /// Checks every piece: `N >= 1` (`"pieces"`, `OutOfRange`), finite and
    /// strictly increasing start times (`"pieces.start_time"`, `NotFinite` /
    /// `NotSorted`), valid segments (`"pieces.segment.<field>"`, a hold's
    /// value as `"pieces.segment"`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if N == 0 {
            return Err(ConfigError::new("pieces", ErrorKind::OutOfRange));
        }
        let mut prev: Option<T> = None;
        for p in &self.pieces {
            finite("pieces.start_time", p.start_time)?;
            if let Some(prev) = prev {
                if p.start_time <= prev {
                    return Err(ConfigError::new("pieces.start_time", ErrorKind::NotSorted));
                }
            }
            prev = Some(p.start_time);
            match p.segment {
                SegmentConfig::Poly5(c) => c.validate().map_err(nest)?,
                SegmentConfig::SmoothStep(c) => c.validate().map_err(nest)?,
                SegmentConfig::Sine(c) => c.validate().map_err(nest)?,
                SegmentConfig::Hold(x) => {
                    finite("pieces.segment", x)?;
                }
            }
        }
        Ok(())
    }
}

/// A built segment of a [`Piecewise`] trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment<T> {
    /// See [`Poly5`].
    Poly5(Poly5<T>),
    /// See [`SmoothStep`].
    SmoothStep(SmoothStep<T>),
    /// See [`Sine`].
    Sine(Sine<T>),
    /// A constant position.
    Hold(T),
}

impl<T: Real> Segment<T> {
    /// Builds a segment from its config.
    pub fn new(config: SegmentConfig<T>) -> Result<Self, ConfigError> {
        Ok(match config {
            SegmentConfig::Poly5(c) => Segment::Poly5(Poly5::new(c)?),
            SegmentConfig::SmoothStep(c) => Segment::SmoothStep(SmoothStep::new(c)?),
            SegmentConfig::Sine(c) => Segment::Sine(Sine::new(c)?),
            SegmentConfig::Hold(x) => Segment::Hold(finite("pos", x)?),
        })
    }
}

impl<T: Real> Trajectory<T> for Segment<T> {
    fn sample(&self, t: T) -> RefSample<T> {
        match self {
            Segment::Poly5(s) => s.sample(t),
            Segment::SmoothStep(s) => s.sample(t),
            Segment::Sine(s) => s.sample(t),
            Segment::Hold(x) => RefSample::at_rest(*x),
        }
    }

    fn initial(&self) -> RefSample<T> {
        match self {
            Segment::Poly5(s) => s.initial(),
            Segment::SmoothStep(s) => s.initial(),
            Segment::Sine(s) => s.initial(),
            Segment::Hold(x) => RefSample::at_rest(*x),
        }
    }
}

/// A sequence of `N` segments: at time `t` the last piece whose start time
/// is `<= t` is evaluated at `t - start_time`. A segment that ends before
/// the next one starts holds its end point; the sequence does not enforce
/// continuity between pieces (design the pieces to join). Here `t` is
/// absolute: before the first start time, or NaN, the first segment's
/// initial point at rest; `+inf`, the last segment's limit (its end point,
/// or for a sine its initial point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piecewise<T, const N: usize> {
    config: PiecewiseConfig<T, N>,
    starts: [T; N],
    segments: [Segment<T>; N],
}

impl<T: Real, const N: usize> Piecewise<T, N> {
    /// Builds the sequence (see [`PiecewiseConfig::validate`]).
    pub fn new(config: PiecewiseConfig<T, N>) -> Result<Self, ConfigError> {
        config.validate()?;
        let mut starts = [T::zero(); N];
        let mut segments = [Segment::Hold(T::zero()); N];
        for ((s, seg), p) in starts
            .iter_mut()
            .zip(segments.iter_mut())
            .zip(&config.pieces)
        {
            *s = p.start_time;
            *seg = Segment::new(p.segment).map_err(nest)?;
        }
        Ok(Self {
            config,
            starts,
            segments,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PiecewiseConfig<T, N> {
        &self.config
    }
}

impl<T: Real, const N: usize> Trajectory<T> for Piecewise<T, N> {
    fn sample(&self, t: T) -> RefSample<T> {
        // N >= 1 is guaranteed by the constructor; the `get`s keep this
        // panic-free all the same.
        if t.is_nan() || self.starts.first().is_none_or(|&s0| t < s0) {
            return self.initial();
        }
        for (s, seg) in self.starts.iter().zip(&self.segments).rev() {
            if t >= *s {
                return seg.sample(t - *s);
            }
        }
        self.initial()
    }

    fn initial(&self) -> RefSample<T> {
        self.segments
            .first()
            .map_or(RefSample::at_rest(T::zero()), |s| s.initial())
    }
}

/// Serde for `[E; N]` with a const-generic `N` (serde's own impls stop at
/// 32 and are not generic), as a tuple (an array in JSON or TOML).
#[cfg(feature = "serde")]
mod serde_array {
    use core::fmt;
    use core::marker::PhantomData;
    use serde::de::{Deserialize, Deserializer, Error, IgnoredAny, SeqAccess, Visitor};
    use serde::ser::{Serialize, SerializeTuple, Serializer};

    pub fn serialize<S: Serializer, E: Serialize, const N: usize>(
        a: &[E; N],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for e in a {
            t.serialize_element(e)?;
        }
        t.end()
    }

    struct ArrayVisitor<E, const N: usize>(PhantomData<E>);

    impl<'de, E: Deserialize<'de> + Copy + Default, const N: usize> Visitor<'de>
        for ArrayVisitor<E, N>
    {
        type Value = [E; N];

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "an array of {N} elements")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<[E; N], A::Error> {
            let mut out = [E::default(); N];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(i, &self))?;
            }
            if seq.next_element::<IgnoredAny>()?.is_some() {
                return Err(A::Error::invalid_length(N + 1, &self));
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D, E, const N: usize>(d: D) -> Result<[E; N], D::Error>
    where
        D: Deserializer<'de>,
        E: Deserialize<'de> + Copy + Default,
    {
        d.deserialize_tuple(N, ArrayVisitor::<E, N>(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::filter::{StateVariableFilter, StateVariableFilterConfig};
    use proptest::prelude::*;

    const TAU: f64 = core::f64::consts::TAU;

    /// Largest central-difference mismatch of each derivative over
    /// `t in [t0, t1]`, relative to the largest magnitude of that derivative:
    /// [vel vs d pos, acc vs d vel, jerk vs d acc].
    fn fd_errors<Tr: Trajectory<f64>>(tr: &Tr, t0: f64, t1: f64, h: f64) -> [f64; 3] {
        let n = 4000;
        let mut err = [0.0f64; 3];
        let mut scale = [0.0f64; 3];
        for k in 0..=n {
            let t = t0 + (t1 - t0) * k as f64 / n as f64;
            let (a, b, c) = (tr.sample(t - h), tr.sample(t), tr.sample(t + h));
            let fd = [
                (c.pos - a.pos) / (2.0 * h),
                (c.vel - a.vel) / (2.0 * h),
                (c.acc - a.acc) / (2.0 * h),
            ];
            let an = [b.vel, b.acc, b.jerk];
            for i in 0..3 {
                err[i] = err[i].max((fd[i] - an[i]).abs());
                scale[i] = scale[i].max(an[i].abs());
            }
        }
        [err[0] / scale[0], err[1] / scale[1], err[2] / scale[2]]
    }

    #[test]
    fn poly5_seed002_hits_its_end_point_at_rest() {
        let p = Poly5::new(Poly5Config::seed002()).unwrap();
        let (d, t_end): (f64, f64) = (0.2, 2.0);
        let s0 = p.sample(0.0);
        assert_eq!((s0.pos, s0.vel, s0.acc), (0.0, 0.0, 0.0));
        assert!((s0.jerk - 60.0 * d / 8.0).abs() < 1e-15);
        // Exactly the end point, at rest, from T on.
        for t in [t_end, 2.5, 1e9, f64::INFINITY] {
            assert_eq!(p.sample(t), RefSample::at_rest(0.2), "{t}");
        }
        // And the polynomial approaches it continuously (no jump at T).
        let s = p.sample(t_end * (1.0 - 1e-9));
        assert!((s.pos - 0.2).abs() < 1e-15 && s.vel.abs() < 1e-15 && s.acc.abs() < 1e-8);
        // Before the start and NaN: start at rest.
        for t in [-1e-9, -5.0, f64::NEG_INFINITY, f64::NAN] {
            assert_eq!(p.sample(t), RefSample::at_rest(0.0), "{t}");
        }
        // Midpoint: half the stroke, peak velocity 15 D / (8 T), zero acc.
        let m = p.sample(1.0);
        assert!((m.pos - 0.1).abs() < 1e-16);
        assert!((m.vel - 15.0 * d / (8.0 * t_end)).abs() < 1e-15);
        assert!(m.acc.abs() < 1e-16);
        assert!((m.jerk + 30.0 * d / 8.0).abs() < 1e-15);
        // Peak acceleration 10 D / (sqrt 3 T^2) at tau = (3 - sqrt 3)/6.
        let tau = (3.0 - 3f64.sqrt()) / 6.0;
        let pk = p.sample(tau * t_end);
        assert!((pk.acc - 10.0 * d / (3f64.sqrt() * 4.0)).abs() < 1e-14);
        assert!(pk.jerk.abs() < 1e-13);
    }

    #[test]
    fn poly5_derivatives_agree_with_central_differences() {
        // h = 1e-5 s: truncation h^2/6 max|x^(k+3)| (at most 360 D/T^4, or
        // 720 D/T^5 for the jerk) plus rounding 1e-16 |x|/h, far below the
        // stated 1e-7 relative tolerance (measured: 2.6e-10, 2.6e-10, 5.8e-11).
        let p = Poly5::new(Poly5Config::seed002()).unwrap();
        let e = fd_errors(&p, 1e-4, 2.0 - 1e-4, 1e-5);
        std::println!("poly5 fd {e:?}");
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
        // A downward move with another duration.
        let p = Poly5::new(Poly5Config {
            start: 0.35,
            end: -0.05,
            duration: 0.7,
        })
        .unwrap();
        let e = fd_errors(&p, 1e-4, 0.7 - 1e-4, 1e-5);
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
        assert_eq!(p.sample(0.7), RefSample::at_rest(-0.05));
    }

    #[test]
    fn smooth_step_seed000_is_a_monotone_step_to_0_3() {
        let s = SmoothStep::new(SmoothStepConfig::seed000()).unwrap();
        let (d, w): (f64, f64) = (0.3, 4.0);
        let s0 = s.sample(0.0);
        assert_eq!((s0.pos, s0.vel, s0.acc), (0.0, 0.0, 0.0));
        assert!((s0.jerk - d * w * w * w).abs() < 1e-13);
        let mut prev = 0.0;
        let (mut peak_v, mut peak_a): (f64, f64) = (0.0, 0.0);
        for k in 1..=20_000 {
            let x = s.sample(k as f64 * 1e-3);
            assert!(x.pos >= prev && x.pos <= 0.3 && x.vel >= 0.0, "{k}");
            prev = x.pos;
            peak_v = peak_v.max(x.vel);
            peak_a = peak_a.max(x.acc);
        }
        // Peak velocity D w 2 e^-2 at a = 2; peak acceleration at
        // a = 2 - sqrt 2, as the preset's doc says (0.325 m/s, 1.1 m/s^2).
        assert!((peak_v - d * w * 2.0 * (-2.0f64).exp()).abs() < 1e-9);
        let a = 2.0 - 2f64.sqrt();
        let acc_pk = d * w * w * (-a).exp() * (a - a * a / 2.0);
        // (t = 0.1464 s is between grid points: a 1 ms grid misses the
        // quadratic top by 6e-6)
        assert!((peak_a - acc_pk).abs() < 1e-5, "{peak_a} {acc_pk}");
        assert!((peak_v - 0.325).abs() < 1e-3 && (peak_a - 1.107).abs() < 1e-3);
        // 2 % settling: 1 - e^-a (1 + a + a^2/2) = 0.98 at a = 7.52 -> 1.88 s.
        assert!(s.sample(1.87).pos < 0.98 * d && s.sample(1.89).pos > 0.98 * d);
        // Exactly at the end, at rest, from w t = 60 on; before: start.
        for t in [15.0, 1e6, f64::INFINITY] {
            assert_eq!(s.sample(t), RefSample::at_rest(0.3));
        }
        let near = s.sample(59.999 / w);
        assert!((near.pos - 0.3).abs() < 1e-16 && near.vel.abs() < 1e-20);
        for t in [-1.0, f64::NAN] {
            assert_eq!(s.sample(t), RefSample::at_rest(0.0));
        }
    }

    #[test]
    fn smooth_step_does_not_start_below_its_start() {
        // e^-a (1 + a + a^2/2) rounded above 1 here before it was capped.
        let s = SmoothStep::new(SmoothStepConfig::<f64>::seed000()).unwrap();
        for t in [5.6635708100893295e-8, 1e-9, 1e-12, 1e-300, 0.0] {
            let x = s.sample(t);
            assert!(x.pos >= 0.0 && x.pos <= 0.3, "t = {t}: {x:?}");
        }
    }

    #[test]
    fn smooth_step_derivatives_agree_with_central_differences() {
        let s = SmoothStep::new(SmoothStepConfig::seed000()).unwrap();
        // Away from t = 0, where the jerk jumps; h = 1e-5 s, tolerance 1e-7
        // relative (measured: 9.6e-10, 3.4e-9, 1.6e-9).
        let e = fd_errors(&s, 1e-3, 10.0, 1e-5);
        std::println!("smooth step fd {e:?}");
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
        // Position, velocity, acceleration continuous through t = 0.
        let (a, b) = (s.sample(-1e-12), s.sample(1e-9));
        assert!((a.pos - b.pos).abs() < 1e-15 && (a.vel - b.vel).abs() < 1e-15);
        assert!((a.acc - b.acc).abs() < 1e-7);
    }

    #[test]
    fn smooth_step_is_the_prefilter_response() {
        // Cross-check against the discretised prefilter: the exact FOH state
        // variable filter with the same pole, fed a ramp r t, has
        // x_f' = r s(t) and x_f'' = r s'(t), s the unit step response.
        let w = 4.0;
        let step = SmoothStep::new(SmoothStepConfig {
            start: 0.0,
            end: 1.0,
            pole_rad_s: w,
        })
        .unwrap();
        let mut f =
            StateVariableFilter::new(StateVariableFilterConfig { pole_hz: w / TAU }).unwrap();
        let (r, dt) = (0.7, 1e-3);
        for k in 1..=8000 {
            let t = k as f64 * dt;
            let d = f.update(dt, r * t);
            let s = step.sample(t);
            assert!((d.vel - r * s.pos).abs() < 1e-11, "{t}");
            assert!((d.acc - r * s.vel).abs() < 1e-10, "{t}");
        }
    }

    #[test]
    fn sine_values_derivatives_and_long_times() {
        let c = SineConfig {
            amplitude: 0.05,
            frequency_hz: 0.5,
            phase: 0.3,
            offset: 0.1,
        };
        let s = Sine::new(c).unwrap();
        let w = TAU * 0.5;
        let x0 = s.sample(0.0);
        assert!((x0.pos - (0.1 + 0.05 * 0.3f64.sin())).abs() < 1e-16);
        assert!((x0.vel - 0.05 * w * 0.3f64.cos()).abs() < 1e-15);
        assert!((x0.acc + 0.05 * w * w * 0.3f64.sin()).abs() < 1e-15);
        assert!((x0.jerk + 0.05 * w * w * w * 0.3f64.cos()).abs() < 1e-14);
        // h = 1e-5 s, tolerance 1e-7 relative (measured: 1.8e-10 each).
        let e = fd_errors(&s, 1e-4, 4.0, 1e-5);
        std::println!("sine fd {e:?}");
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
        // Long run: f t = 500000.25 exactly, the phase reduction keeps it.
        let far = s.sample(1_000_000.5);
        let q = s.sample(0.5);
        assert!((far.pos - q.pos).abs() < 1e-12 && (far.vel - q.vel).abs() < 1e-11);
        // No end: before the start, +-inf and NaN give the initial point.
        let init = RefSample::at_rest(0.1 + 0.05 * 0.3f64.sin());
        for t in [-1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(s.sample(t), init, "{t}");
        }
    }

    #[test]
    fn config_errors_name_the_field() {
        use ErrorKind::*;
        let e = Poly5::new(Poly5Config {
            start: 0.0,
            end: 1.0,
            duration: 0.0,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("duration", NotPositive));
        let e = Poly5::new(Poly5Config {
            start: f64::NAN,
            end: 1.0,
            duration: 1.0,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("start", NotFinite));
        let e = Poly5::new(Poly5Config {
            start: -1e308,
            end: 1e308,
            duration: 1.0,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("end", NotFinite));
        let e = Poly5::<f32>::new(Poly5Config {
            start: 0.0,
            end: 1.0,
            duration: 1e-20,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("duration", NotFinite));
        let e = SmoothStep::new(SmoothStepConfig {
            start: 0.0,
            end: 0.3,
            pole_rad_s: -4.0,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("pole_rad_s", NotPositive));
        let e = Sine::new(SineConfig {
            amplitude: 1.0,
            frequency_hz: 0.0,
            phase: 0.0,
            offset: 0.0,
        });
        assert_eq!(
            e.unwrap_err(),
            ConfigError::new("frequency_hz", NotPositive)
        );
        let e = Sine::new(SineConfig {
            amplitude: 1.0,
            frequency_hz: 1.0,
            phase: f64::INFINITY,
            offset: 0.0,
        });
        assert_eq!(e.unwrap_err(), ConfigError::new("phase", NotFinite));
    }

    fn sequence() -> PiecewiseConfig<f64, 4> {
        PiecewiseConfig {
            pieces: [
                PieceConfig {
                    start_time: 1.0,
                    segment: SegmentConfig::Poly5(Poly5Config::seed002()),
                },
                PieceConfig {
                    start_time: 4.0,
                    segment: SegmentConfig::Sine(SineConfig {
                        amplitude: 0.01,
                        frequency_hz: 1.0,
                        phase: 0.0,
                        offset: 0.2,
                    }),
                },
                PieceConfig {
                    start_time: 7.0,
                    segment: SegmentConfig::Hold(0.2),
                },
                PieceConfig {
                    start_time: 8.0,
                    segment: SegmentConfig::SmoothStep(SmoothStepConfig {
                        start: 0.2,
                        end: 0.05,
                        pole_rad_s: 5.0,
                    }),
                },
            ],
        }
    }

    #[test]
    fn piecewise_evaluates_each_piece_in_its_local_time() {
        let c = sequence();
        let p = Piecewise::new(c).unwrap();
        let poly = Poly5::new(Poly5Config::seed002()).unwrap();
        let SegmentConfig::Sine(sc) = c.pieces[1].segment else {
            unreachable!()
        };
        let sine = Sine::new(sc).unwrap();
        let SegmentConfig::SmoothStep(stc) = c.pieces[3].segment else {
            unreachable!()
        };
        let step = SmoothStep::new(stc).unwrap();
        // Before the first start and NaN: first segment's initial point.
        for t in [0.0, 0.999, -1e9, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(p.sample(t), RefSample::at_rest(0.0), "{t}");
        }
        assert_eq!(p.sample(1.0), poly.sample(0.0));
        assert_eq!(p.sample(2.3), poly.sample(2.3 - 1.0));
        // The polynomial ended at 3 s and holds its end until the sine.
        assert_eq!(p.sample(3.5), RefSample::at_rest(0.2));
        assert_eq!(p.sample(4.0), sine.sample(0.0));
        assert_eq!(p.sample(5.3), sine.sample(5.3 - 4.0));
        assert_eq!(p.sample(7.5), RefSample::at_rest(0.2));
        assert_eq!(p.sample(8.4), step.sample(8.4 - 8.0));
        // After the end: the last segment's end point at rest.
        for t in [30.0, 1e12, f64::INFINITY] {
            assert_eq!(p.sample(t), RefSample::at_rest(0.05), "{t}");
        }
        // Designed joins are continuous: the poly ends where the hold is.
        let (a, b) = (p.sample(3.0 - 1e-9), p.sample(3.0 + 1e-9));
        assert!((a.pos - b.pos).abs() < 1e-15 && a.vel.abs() < 1e-15);
    }

    #[test]
    fn piecewise_validation_names_the_pieces() {
        use ErrorKind::*;
        let mut c = sequence();
        c.pieces[2].start_time = 4.0;
        assert_eq!(
            Piecewise::new(c).unwrap_err(),
            ConfigError::new("pieces.start_time", NotSorted)
        );
        let mut c = sequence();
        c.pieces[0].start_time = f64::NAN;
        assert_eq!(
            Piecewise::new(c).unwrap_err(),
            ConfigError::new("pieces.start_time", NotFinite)
        );
        let mut c = sequence();
        c.pieces[0].segment = SegmentConfig::Poly5(Poly5Config {
            start: 0.0,
            end: 0.2,
            duration: -2.0,
        });
        assert_eq!(
            Piecewise::new(c).unwrap_err(),
            ConfigError::new("pieces.segment.duration", NotPositive)
        );
        let mut c = sequence();
        c.pieces[2].segment = SegmentConfig::Hold(f64::INFINITY);
        assert_eq!(
            Piecewise::new(c).unwrap_err(),
            ConfigError::new("pieces.segment", NotFinite)
        );
        let empty: PiecewiseConfig<f64, 0> = PiecewiseConfig { pieces: [] };
        assert_eq!(
            Piecewise::new(empty).unwrap_err(),
            ConfigError::new("pieces", OutOfRange)
        );
        // Strictly increasing start times can be negative.
        let mut c = sequence();
        c.pieces[0].start_time = -3.0;
        assert!(Piecewise::new(c).is_ok());
    }

    #[test]
    fn f32_trajectories_hit_their_ends() {
        let p = Poly5::<f32>::new(Poly5Config::seed002()).unwrap();
        assert_eq!(p.sample(2.0), RefSample::at_rest(0.2f32));
        let m = p.sample(1.0);
        assert!((m.pos - 0.1).abs() < 1e-7 && (m.vel - 0.1875).abs() < 1e-7);
        let s = SmoothStep::<f32>::new(SmoothStepConfig::seed000()).unwrap();
        assert_eq!(s.sample(20.0), RefSample::at_rest(0.3f32));
        assert!(s.sample(f32::NAN) == RefSample::at_rest(0.0));
        // Central differences in f32 with h = 1e-2 s: 1e-3 relative.
        let h = 1e-2f32;
        for k in 1..100 {
            let t = k as f32 * 0.019;
            let fd = (p.sample(t + h).pos - p.sample(t - h).pos) / (2.0 * h);
            assert!((fd - p.sample(t).vel).abs() < 1e-3 * 0.1875, "{t}");
        }
    }

    proptest! {
        #[test]
        fn poly5_is_monotone_and_bounded(
            start in -1.0f64..1.0, stroke in -1.0f64..1.0, dur in 0.01f64..10.0,
            ts in proptest::collection::vec(-1.0f64..12.0, 1..50),
        ) {
            let p = Poly5::new(Poly5Config { start, end: start + stroke, duration: dur }).unwrap();
            let (lo, hi) = (start.min(start + stroke), start.max(start + stroke));
            let vmax = 15.0 * stroke.abs() / (8.0 * dur);
            let mut ts = ts;
            ts.sort_by(f64::total_cmp);
            let mut prev = p.sample(ts[0]).pos;
            for t in ts {
                let x = p.sample(t);
                prop_assert!(x.pos >= lo - 1e-15 && x.pos <= hi + 1e-15);
                prop_assert!(x.vel.abs() <= vmax * (1.0 + 1e-12));
                prop_assert!(x.vel * stroke >= 0.0);
                prop_assert!((x.pos - prev) * stroke >= -1e-15);
                prev = x.pos;
            }
            let end = p.sample(dur);
            prop_assert_eq!(end, RefSample::at_rest(start + stroke));
        }

        #[test]
        fn smooth_step_never_overshoots(
            start in -1.0f64..1.0, stroke in -1.0f64..1.0, w in 0.1f64..100.0,
            t in -1.0f64..100.0,
        ) {
            let s = SmoothStep::new(SmoothStepConfig { start, end: start + stroke, pole_rad_s: w }).unwrap();
            let x = s.sample(t);
            let (lo, hi) = (start.min(start + stroke), start.max(start + stroke));
            prop_assert!(x.pos >= lo - 1e-15 && x.pos <= hi + 1e-15);
            prop_assert!(x.vel * stroke >= 0.0);
            prop_assert!(x.jerk.is_finite() && x.acc.is_finite());
        }
    }
}
