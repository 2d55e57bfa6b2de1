//! Reference trajectories: position, velocity, acceleration and jerk for the
//! motion controllers (the ARC laws need `x_d`, `x_d'`, `x_d''` and, through
//! the backstepping derivative, `x_d'''`; VERT's sliding surface needs
//! `y_m'''`).
//!
//! - [`Poly5`]: 5th-order polynomial point-to-point with zero velocity and
//!   acceleration at both ends (VERT section 4: 200 mm in 2 s,
//!   [`Poly5Config::vert_paper`]).
//! - [`SmoothStep`]: a step passed through SYNC's trajectory initialiser,
//!   the critically damped third-order prefilter `x_d = w^3 / (s + w)^3 r`,
//!   evaluated in closed form (SYNC section IV: step to 0.3 m,
//!   [`SmoothStepConfig::sync_paper`]). For an arbitrary setpoint signal, run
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

use crate::error::{check_fields, finite, positive, ConfigError, ErrorKind};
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

    /// The `f64` sample `r` in the precision `T` (each field by
    /// [`Real::of`]).
    pub fn of(r: RefSample<f64>) -> Self {
        Self {
            pos: T::of(r.pos),
            vel: T::of(r.vel),
            acc: T::of(r.acc),
            jerk: T::of(r.jerk),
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
    /// VERT section 4: a 200 mm stroke in 2 s, from 0.
    pub fn vert_paper() -> Self {
        Self {
            start: T::zero(),
            end: T::of(0.2),
            duration: T::of(2.0),
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; finite: start, end);
        finite("end", self.end - self.start)?;
        positive("duration", self.duration)?;
        // 1/T^3 must stay finite for the jerk.
        let inv = T::one() / self.duration;
        finite("duration", inv * inv * inv)?;
        Ok(())
    }
}

/// Minimum-jerk 5th-order point-to-point (VERT section 4):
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
    /// SYNC section IV: a step to 0.3 m through the trajectory
    /// initialiser. The paper does not give the initialiser; we use
    /// `w = 4 rad/s`: 2 % settling in 1.88 s, peak velocity 0.325 m/s, peak
    /// acceleration 1.1 m/s^2, which a 25 mm rodless cylinder at 0.5 MPa
    /// follows.
    pub fn sync_paper() -> Self {
        Self {
            start: T::zero(),
            end: T::of(0.3),
            pole_rad_s: T::of(4.0),
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; finite: start, end);
        finite("end", self.end - self.start)?;
        positive("pole_rad_s", self.pole_rad_s)?;
        let w = self.pole_rad_s;
        finite("pole_rad_s", (self.end - self.start) * w * w * w)?;
        Ok(())
    }
}

/// A step from `start` to `end` at `t = 0` through the critically damped
/// third-order initialiser `x_d = w^3 / (s + w)^3 r` (SYNC's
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
        check_fields!(self; finite: amplitude; positive: frequency_hz);
        let w = self.frequency_hz * T::two_pi();
        finite("frequency_hz", self.amplitude * w * w * w)?;
        check_fields!(self; finite: phase, offset);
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
mod tests;
