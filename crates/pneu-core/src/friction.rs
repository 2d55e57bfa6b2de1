//! Friction models and the net piston force.
//!
//! - [`Stribeck`]: smooth Stribeck + tanh friction, SYNC eq. 2 (with the
//!   exponent made even in velocity, correction C2).
//! - [`Karnopp`]: viscous + Coulomb + static stick-slip friction with
//!   position-dependent levels, VERT eq. 14-15, in Karnopp's
//!   velocity-deadband form so that a fixed-step integrator can hold the
//!   piston stuck.
//! - [`Piston`]: the net force and acceleration of the moving mass, SYNC
//!   eq. 1 and VERT eq. 14 (gravity load, correction C8).
//!
//! Both friction models implement [`FrictionModel`], which is what
//! [`Piston::motion`] and a simulator use.
//!
//! Sign convention: the friction force `F_f` is the force the guide exerts
//! *against* positive motion, so it enters the equation of motion as
//! `M x'' = F_applied - F_f`, like `F_f` in SYNC eq. 1 and
//! `K_f x' + K_s-c S` in VERT eq. 14.
//!
//! # Integrating the Karnopp model with a fixed step
//!
//! The Karnopp law is discontinuous in velocity (the Coulomb term flips with
//! `sgn(v)`, the stick zone switches to a force balance), and a fixed-step
//! integrator that evaluates it at intermediate states misbehaves: explicit
//! Euler jumps across a narrow deadband and chatters, and RK4 stages that
//! straddle `v = 0` average a forward and a backward Coulomb force into a
//! spurious equilibrium: the velocity state stays at a small non-zero value
//! (a fraction of `h |a|`: 9.8e-4 m/s measured with h = 0.5 ms,
//! |a| = 11.6 m/s^2; see the tests) that never settles and would feed
//! `V' = A v` into the chamber pressure rates. The protocol below avoids both, for any step
//! size and deadband:
//!
//! 1. **Lock the mode for the step.** Let `v0` be the velocity at the start
//!    of the step. Evaluate every stage (the single Euler evaluation, or the
//!    four RK4 stages) with the law locked to `v0`:
//!    [`FrictionModel::friction_in_step`], or hand [`FrictionModel::in_step`]`(v0)`
//!    to [`Piston::motion`]. The lock keeps the stick/slip choice and the sign
//!    of the Coulomb force of the step start, and evaluates the rest
//!    (position-dependent levels, viscous term, force balance) at the stage
//!    state, so the right-hand side is smooth inside the step. When the
//!    model reports `stuck`, the friction force equals the applied force and
//!    the acceleration is exactly zero.
//! 2. **Settle after the step.** Call [`FrictionModel::settle`] with the
//!    position and applied force at the end of the step, `v0` and the new
//!    velocity, and store the velocity it returns. It returns exactly zero
//!    when the piston must stick: the new velocity lies in the deadband or
//!    has the opposite sign to `v0` (the piston stopped inside the step), and
//!    the applied force does not exceed the static level. Otherwise it
//!    returns the new velocity (sliding on, breaking free, or reversing
//!    because the force exceeds the static level).
//! 3. Position needs no correction: with `v = 0` and zero acceleration it
//!    stays put.
//!
//! The deadband then only defines "at rest" and need not scale with the step;
//! 1e-4 - 1e-3 m/s suits the cylinders here. [`Stribeck`] needs none of this
//! (its lock and `settle` are no-ops): it is smooth, and a small `eta` only
//! asks for a small step.

use crate::error::{check_clauses, check_fields, non_negative, Checks, ConfigError, ErrorKind};
use crate::num::At;
use crate::num::{clamp_or, sign, Real};

/// The largest finite value of `T`, the saturation level of every friction
/// force (see [`Stribeck::force`]).
#[inline]
fn max_finite<T: Real>() -> T {
    T::max_value().unwrap_or(T::of(f32::MAX as f64))
}

/// Saturates +-inf to the largest finite value of `T`; NaN stays NaN.
#[inline]
fn saturate<T: Real>(x: T) -> T {
    let m = max_finite::<T>();
    if x.is_nan() {
        x
    } else {
        clamp_or(x, -m, m, x)
    }
}

/// A friction force and whether the contact is stuck.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionForce<T> {
    /// Friction force F_f \[N\], positive against positive motion.
    pub force: T,
    /// True when static friction holds the piston: `force` then equals the
    /// applied force and the net force is exactly zero.
    pub stuck: bool,
}

/// A friction law usable by [`Piston::motion`] and by a fixed-step plant
/// (see the module docs for the integration protocol).
pub trait FrictionModel<T: Real> {
    /// Friction at position `x` \[m\], velocity `v` [m/s] and applied
    /// (non-friction) force `applied` \[N\]: the net force that would act on
    /// the mass without friction.
    fn friction(&self, x: T, v: T, applied: T) -> FrictionForce<T>;

    /// Friction at a stage `(x, v, applied)` of a fixed step that started at
    /// velocity `v_start`, with the discontinuous choices locked to
    /// `v_start` (module docs). The default ignores `v_start`, which is right
    /// for a law continuous in `v`.
    fn friction_in_step(&self, x: T, v: T, applied: T, v_start: T) -> FrictionForce<T> {
        let _ = v_start;
        self.friction(x, v, applied)
    }

    /// Velocity to store after a fixed step that went from `v_start` to
    /// `v_new` and ended at position `x` with applied force `applied`.
    /// The default returns `v_new` (no sticking).
    fn settle(&self, x: T, v_start: T, v_new: T, applied: T) -> T {
        let _ = (x, v_start, applied);
        v_new
    }

    /// This law locked to a step that starts at velocity `v_start`: a
    /// [`FrictionModel`] whose `friction` is
    /// [`friction_in_step`](Self::friction_in_step), for [`Piston::motion`].
    fn in_step(&self, v_start: T) -> InStep<'_, Self, T>
    where
        Self: Sized,
    {
        InStep {
            model: self,
            v_start,
        }
    }
}

/// A friction law locked to the start velocity of one fixed step (see
/// [`FrictionModel::in_step`]).
#[derive(Debug, Clone, Copy)]
pub struct InStep<'a, F, T> {
    /// The underlying law.
    pub model: &'a F,
    /// Velocity at the start of the step [m/s].
    pub v_start: T,
}

impl<T: Real, F: FrictionModel<T>> FrictionModel<T> for InStep<'_, F, T> {
    /// [`FrictionModel::friction_in_step`] of the model with the stored
    /// start velocity.
    fn friction(&self, x: T, v: T, applied: T) -> FrictionForce<T> {
        self.model.friction_in_step(x, v, applied, self.v_start)
    }

    /// Forwards to the model.
    fn settle(&self, x: T, v_start: T, v_new: T, applied: T) -> T {
        self.model.settle(x, v_start, v_new, applied)
    }
}

/// Parameters of the Stribeck + tanh friction of SYNC eq. 2.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StribeckConfig<T> {
    /// Coulomb (dynamic) friction F_d \[N\], >= 0.
    pub f_d: T,
    /// Maximum static friction F_s \[N\], >= `f_d`.
    pub f_s: T,
    /// Stribeck velocity x'_s [m/s], > 0.
    pub v_s: T,
    /// Smoothing velocity eta of the tanh [m/s], > 0.
    pub eta: T,
    /// Viscous coefficient f_v [N s/m], >= 0.
    pub f_v: T,
}

impl<T: Real> StribeckConfig<T> {
    /// The friction of the reference-cylinder benchmark (docs/reference-cylinder.md):
    /// `(20 + 10 exp(-(v/0.01)^2)) tanh(v/1e-3) + 50 v`.
    pub fn reference_cylinder() -> Self {
        Self {
            f_d: T::of(20.0),
            f_s: T::of(30.0),
            v_s: T::of(0.01),
            eta: T::of(1e-3),
            f_v: T::of(50.0),
        }
    }

    /// Checks every field: finite, `f_d >= 0`, `f_s >= f_d` (else `"f_s"`,
    /// [`ErrorKind::BoundsReversed`]), `v_s > 0`, `eta > 0`, `f_v >= 0`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        check_clauses!(c, self; non_negative: f_d, f_s);
        c.refuse(self.f_s < self.f_d, "f_s", ErrorKind::BoundsReversed);
        check_clauses!(c, self; positive: v_s, eta; non_negative: f_v);
        c.done()
    }
}

/// Stribeck + tanh friction, SYNC eq. 2 with correction C2 fixed:
///
/// `F_f = [F_d + (F_s - F_d) exp(-(x'/x'_s)^2)] tanh(x'/eta) + f_v x'`
///
/// The paper prints `exp(-(x'/x'_s))`, which is not even in velocity and grows
/// without bound for negative velocity; squaring the ratio makes the bracket
/// even, so `F_f` is odd in `x'`, continuous, and bounded by
/// `F_s + f_v |x'|`. Units: N, m/s, N s/m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stribeck<T> {
    config: StribeckConfig<T>,
    inv_v_s: T,
    inv_eta: T,
    excess: T,
}

impl<T: Real> Stribeck<T> {
    /// Validates `config` (see [`StribeckConfig::validate`]).
    pub fn new(config: StribeckConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: StribeckConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        Self {
            config,
            inv_v_s: T::one() / config.v_s,
            inv_eta: T::one() / config.eta,
            excess: config.f_s - config.f_d,
        }
    }

    /// The validated configuration.
    pub fn config(&self) -> &StribeckConfig<T> {
        &self.config
    }

    /// Friction force F_f(v) \[N\] at velocity `v` [m/s].
    ///
    /// Odd in `v` (exactly: `force(-v) == -force(v)`), continuous, zero at
    /// `v = 0`. NaN gives NaN. Every other input, infinities included, gives
    /// a finite value: a force that would overflow (|f_v v| beyond the
    /// largest finite value) saturates at `+-T::MAX`, and `v = +-inf` gives
    /// `+-T::MAX` if `f_v > 0`, else `+-F_d`.
    pub fn force(&self, v: T) -> T {
        if v.is_nan() {
            return v;
        }
        let c = &self.config;
        let viscous = if c.f_v == T::zero() {
            T::zero()
        } else {
            c.f_v * v
        };
        let r = v * self.inv_v_s;
        let level = c.f_d + self.excess * (-(r * r)).exp();
        saturate(level * (v * self.inv_eta).tanh() + viscous)
    }
}

impl<T: Real> FrictionModel<T> for Stribeck<T> {
    /// [`Stribeck::force`] at `v`; never stuck; `x` and `applied` unused.
    fn friction(&self, _x: T, v: T, _applied: T) -> FrictionForce<T> {
        FrictionForce {
            force: self.force(v),
            stuck: false,
        }
    }
}

/// A piecewise-linear level table `[(x_i, F_i); N]` [m, N] evaluated at `x`:
/// linear between breakpoints, constant (first / last value) outside.
/// Equal breakpoints give a step (the right value holds from that point).
/// NaN `x` gives NaN; `+-inf` give the end values. `N = 0` gives NaN
/// (rejected by [`KarnoppConfig::validate`]).
pub fn table_level<T: Real, const N: usize>(table: &[(T, T); N], x: T) -> T {
    if N == 0 || x.is_nan() {
        return T::zero() / T::zero();
    }
    let (x0, f0) = table[0];
    if x < x0 {
        return f0;
    }
    let (xn, fn_) = table.at(N - 1);
    if x >= xn {
        return fn_;
    }
    // x0 <= x < xn: find the segment with x_i <= x < x_{i+1} (strictly
    // increasing there, so the division is safe).
    for i in 0..N - 1 {
        let (xa, fa) = table.at(i);
        let (xb, fb) = table.at(i + 1);
        if x >= xa && x < xb {
            return fa + (fb - fa) * ((x - xa) / (xb - xa));
        }
    }
    // Unreachable for a validated (sorted, finite) table; an unsorted one
    // falls back to the last value.
    fn_
}

/// Limit of [`table_level`] as `x` approaches `b` from below (differs from
/// the value at `b` only at a step, i.e. repeated breakpoints). `b` finite.
fn table_left_limit<T: Real, const N: usize>(table: &[(T, T); N], b: T) -> T {
    if N == 0 {
        return T::zero() / T::zero();
    }
    match table.iter().position(|&(x, _)| x >= b) {
        // The first entry at or beyond b: if it sits at b, the segment that
        // ends there ends at its value; if beyond, the table is continuous
        // at b (or b is left of the table: constant F_0).
        Some(i) if table.at(i).0 == b || i == 0 => table.at(i).1,
        Some(_) => table_level(table, b),
        None => table.at(N - 1).1,
    }
}

/// Checks one level table: `N >= 1`, finite entries, non-decreasing
/// breakpoints, non-negative levels.
fn validate_table<T: Real, const N: usize>(
    field: &'static str,
    table: &[(T, T); N],
) -> Result<(), ConfigError> {
    if N == 0 {
        return Err(ConfigError::new(field, ErrorKind::OutOfRange));
    }
    for (i, &(x, f)) in table.iter().enumerate() {
        crate::error::finite(field, x)?;
        non_negative(field, f)?;
        if i > 0 && x < table.at(i - 1).0 {
            return Err(ConfigError::new(field, ErrorKind::NotSorted));
        }
    }
    Ok(())
}

/// Parameters of the Karnopp stick-slip friction (VERT eq. 14-15).
///
/// The static level F_s(x) (`K_s(x)` of the paper) and the Coulomb level
/// F_c(x) (`K_c(x)`) are piecewise-linear tables of `N` `(x_i [m], F_i [N])`
/// pairs each, evaluated by [`table_level`]. The tables may use different
/// breakpoints; `F_s(x) >= F_c(x)` is checked at every breakpoint of both,
/// on both sides (value and limit from below, which differ at a step), which
/// (both being piecewise linear between breakpoints and constant outside)
/// makes it hold for every `x`. Use `N = 1` for constant levels.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: serde::Serialize",
        deserialize = "T: serde::Deserialize<'de> + Copy + Default"
    ))
)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KarnoppConfig<T, const N: usize> {
    /// Velocity deadband dv [m/s], > 0: |v| <= dv counts as zero velocity.
    pub deadband: T,
    /// Viscous coefficient K_f [N s/m], >= 0.
    pub viscous: T,
    /// Static friction table F_s(x): `(position [m], force [N])`, breakpoints
    /// non-decreasing, forces >= 0 and >= the Coulomb level.
    #[cfg_attr(feature = "serde", serde(with = "serde_pairs"))]
    pub static_levels: [(T, T); N],
    /// Coulomb friction table F_c(x): `(position [m], force [N])`, breakpoints
    /// non-decreasing, forces >= 0.
    #[cfg_attr(feature = "serde", serde(with = "serde_pairs"))]
    pub coulomb_levels: [(T, T); N],
}

impl<T: Real, const N: usize> KarnoppConfig<T, N> {
    /// Checks every field: `deadband > 0`, `viscous >= 0`; each table
    /// non-empty (`N >= 1`, else [`ErrorKind::OutOfRange`]), finite, sorted
    /// ([`ErrorKind::NotSorted`]), non-negative ([`ErrorKind::Negative`]);
    /// and `F_s >= F_c` at every breakpoint of both tables (else
    /// `"static_levels"`, [`ErrorKind::BoundsReversed`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: deadband; non_negative: viscous);
        validate_table("static_levels", &self.static_levels)?;
        validate_table("coulomb_levels", &self.coulomb_levels)?;
        let breakpoints = self
            .static_levels
            .iter()
            .chain(self.coulomb_levels.iter())
            .map(|&(x, _)| x);
        for x in breakpoints {
            let (s, c) = (&self.static_levels, &self.coulomb_levels);
            if table_level(s, x) < table_level(c, x)
                || table_left_limit(s, x) < table_left_limit(c, x)
            {
                return Err(ConfigError::new("static_levels", ErrorKind::BoundsReversed));
            }
        }
        Ok(())
    }
}

/// Viscous + Coulomb + static friction with position-dependent levels,
/// VERT eq. 14-15, in Karnopp's velocity-deadband form.
///
/// With `F` the applied (non-friction) force:
/// - `|v| <= dv` (stick zone): `F_f = clamp(F, -F_s(x), F_s(x))`; stuck when
///   `|F| <= F_s(x)` (then `F_f = F` and the net force is exactly zero),
///   otherwise the piston breaks free against `F_s(x)`.
/// - `|v| > dv` (slip): `F_f = F_c(x) sgn(v) + K_f v`.
///
/// VERT eq. 15 tests `x' = 0` exactly, which a fixed-step integrator
/// never hits; the deadband replaces it. Eq. 15 also compares only the
/// pressure force `A (P_a - P_b)` with `K_s`: the static friction must
/// balance the whole non-friction force, gravity `M g` included, so `F` here
/// is that whole force (see [`Piston::applied_force`]). Eq. 14 keeps the
/// viscous term `K_f x'` outside `K_s-c`; here it is part of the slip force
/// (and, as in Karnopp's model, not applied inside the deadband).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Karnopp<T, const N: usize> {
    config: KarnoppConfig<T, N>,
}

impl<T: Real, const N: usize> Karnopp<T, N> {
    /// Validates `config` (see [`KarnoppConfig::validate`]).
    pub fn new(config: KarnoppConfig<T, N>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The validated configuration.
    pub fn config(&self) -> &KarnoppConfig<T, N> {
        &self.config
    }

    /// Static level F_s(x) \[N\]. NaN x gives NaN; outside the table the end
    /// value.
    pub fn static_level(&self, x: T) -> T {
        table_level(&self.config.static_levels, x)
    }

    /// Coulomb level F_c(x) \[N\]. NaN x gives NaN; outside the table the end
    /// value.
    pub fn coulomb_level(&self, x: T) -> T {
        table_level(&self.config.coulomb_levels, x)
    }

    /// Friction at position `x` \[m\], velocity `v` [m/s] and applied force
    /// `applied` \[N\] (rules in the type docs).
    ///
    /// Odd: `friction(x, -v, -F) == -friction(x, v, F)`. NaN in any argument
    /// gives a NaN force and `stuck == false`. Every other input gives a
    /// finite force: infinite `applied` in the stick zone gives `+-F_s(x)`
    /// (not stuck); a slip force that would overflow (huge or infinite `v`
    /// with `K_f > 0`) saturates at `+-T::MAX`; infinite `v` with `K_f = 0`
    /// gives `+-F_c(x)`.
    pub fn friction(&self, x: T, v: T, applied: T) -> FrictionForce<T> {
        self.friction_in_step(x, v, applied, v)
    }

    /// Friction at a stage `(x, v, applied)` of a fixed step that started at
    /// `v_start` (module docs): the zone (stick if `|v_start| <= dv`, else
    /// slip) and the sign of the Coulomb term come from `v_start`; the
    /// levels F_s(x), F_c(x), the viscous term `K_f v` and the force balance
    /// from the stage. `friction(x, v, F) == friction_in_step(x, v, F, v)`.
    /// Same oddness (in `(v, applied, v_start)` together), NaN and
    /// saturation rules as [`friction`](Self::friction); NaN `v_start` gives
    /// NaN.
    pub fn friction_in_step(&self, x: T, v: T, applied: T, v_start: T) -> FrictionForce<T> {
        if x.is_nan() || v.is_nan() || applied.is_nan() || v_start.is_nan() {
            return FrictionForce {
                force: x + v + applied + v_start,
                stuck: false,
            };
        }
        let c = &self.config;
        if v_start.abs() <= c.deadband {
            let f_s = self.static_level(x);
            FrictionForce {
                force: clamp_or(applied, -f_s, f_s, T::zero()),
                stuck: applied.abs() <= f_s,
            }
        } else {
            let viscous = if c.viscous == T::zero() {
                T::zero()
            } else {
                c.viscous * v
            };
            FrictionForce {
                force: saturate(self.coulomb_level(x) * sign(v_start) + viscous),
                stuck: false,
            }
        }
    }

    /// True when a step that went from `v_start` to `v_new` and ended at
    /// `x` with applied force `applied` must leave the piston stuck: `v_new`
    /// in the deadband or of the opposite sign to `v_start`, and
    /// `|applied| <= F_s(x)`. Any NaN argument gives false.
    pub fn sticks_after_step(&self, x: T, v_start: T, v_new: T, applied: T) -> bool {
        let stopped = v_new.abs() <= self.config.deadband || v_start * v_new < T::zero();
        stopped && applied.abs() <= self.static_level(x)
    }

    /// The velocity to store after a fixed step: exactly `0` when
    /// [`sticks_after_step`](Self::sticks_after_step) holds, else `v_new`.
    /// NaN `v_new` gives NaN; NaN `x`, `v_start` or `applied` never stick
    /// (return `v_new`).
    pub fn settle(&self, x: T, v_start: T, v_new: T, applied: T) -> T {
        if v_new.is_nan() || !self.sticks_after_step(x, v_start, v_new, applied) {
            v_new
        } else {
            T::zero()
        }
    }
}

impl<T: Real, const N: usize> FrictionModel<T> for Karnopp<T, N> {
    /// [`Karnopp::friction`].
    fn friction(&self, x: T, v: T, applied: T) -> FrictionForce<T> {
        Karnopp::friction(self, x, v, applied)
    }

    /// [`Karnopp::friction_in_step`].
    fn friction_in_step(&self, x: T, v: T, applied: T, v_start: T) -> FrictionForce<T> {
        Karnopp::friction_in_step(self, x, v, applied, v_start)
    }

    /// [`Karnopp::settle`].
    fn settle(&self, x: T, v_start: T, v_new: T, applied: T) -> T {
        Karnopp::settle(self, x, v_start, v_new, applied)
    }
}

/// Serde for `[(T, T); N]` with any `N` (serde's own array impls stop at
/// 32 and are not const-generic): a tuple of `N` pairs, no allocation.
#[cfg(feature = "serde")]
mod serde_pairs {
    use core::fmt;
    use core::marker::PhantomData;
    use serde::de::{Error, SeqAccess, Visitor};
    use serde::ser::SerializeTuple;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S, T, const N: usize>(pairs: &[(T, T); N], s: S) -> Result<S::Ok, S::Error>
    where
        S: Serializer,
        T: Serialize,
    {
        let mut tup = s.serialize_tuple(N)?;
        for pair in pairs {
            tup.serialize_element(pair)?;
        }
        tup.end()
    }

    struct PairsVisitor<T, const N: usize>(PhantomData<T>);

    impl<'de, T, const N: usize> Visitor<'de> for PairsVisitor<T, N>
    where
        T: Deserialize<'de> + Copy + Default,
    {
        type Value = [(T, T); N];

        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "an array of {N} (position, force) pairs")
        }

        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
            let mut out = [(T::default(), T::default()); N];
            for (i, slot) in out.iter_mut().enumerate() {
                *slot = seq
                    .next_element()?
                    .ok_or_else(|| A::Error::invalid_length(i, &self))?;
            }
            if seq.next_element::<(T, T)>()?.is_some() {
                return Err(A::Error::invalid_length(N + 1, &self));
            }
            Ok(out)
        }
    }

    pub fn deserialize<'de, D, T, const N: usize>(d: D) -> Result<[(T, T); N], D::Error>
    where
        D: Deserializer<'de>,
        T: Deserialize<'de> + Copy + Default,
    {
        d.deserialize_tuple(N, PairsVisitor::<T, N>(PhantomData))
    }

    #[cfg(test)]
    mod tests {
        use serde::de::value::{Error, F64Deserializer, SeqDeserializer};
        use serde::de::IntoDeserializer;

        type Pair = SeqDeserializer<core::array::IntoIter<F64Deserializer<Error>, 2>, Error>;

        fn pair(x: f64, f: f64) -> Pair {
            SeqDeserializer::new([x.into_deserializer(), f.into_deserializer()].into_iter())
        }

        #[test]
        fn pairs_deserialize_with_exact_length() {
            let de = SeqDeserializer::<_, Error>::new(
                [pair(0.0, 30.0), pair(0.25, 35.0), pair(0.5, 32.0)].into_iter(),
            );
            let got: [(f64, f64); 3] = super::deserialize(de).unwrap();
            assert_eq!(got, [(0.0, 30.0), (0.25, 35.0), (0.5, 32.0)]);
            let short = SeqDeserializer::<_, Error>::new([pair(0.0, 30.0)].into_iter());
            assert!(super::deserialize::<_, f64, 3>(short).is_err());
            let long =
                SeqDeserializer::<_, Error>::new([pair(0.0, 1.0), pair(1.0, 2.0)].into_iter());
            assert!(super::deserialize::<_, f64, 1>(long).is_err());
        }
    }
}

/// Parameters of the moving mass and its piston areas (SYNC eq. 1,
/// VERT eq. 14).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PistonConfig<T> {
    /// Area on the chamber-a side A_a [m^2], > 0 (pressure in a pushes +x).
    pub area_a: T,
    /// Area on the chamber-b side A_b [m^2], > 0.
    pub area_b: T,
    /// Moving mass M \[kg\] (piston, slide, payload), > 0.
    pub mass: T,
    /// Atmospheric pressure p_atm [Pa abs], >= 0, acting on the area
    /// difference (SYNC eq. 1).
    pub p_atm: T,
    /// Component of gravitational acceleration opposing +x [m/s^2], finite:
    /// 0 for a horizontal axis, `consts::G` for a vertical axis with +x up
    /// (VERT), `G sin(angle)` for an inclined one.
    pub gravity: T,
}

impl<T: Real> PistonConfig<T> {
    /// Equal areas `area` on both sides (rodless cylinder), atmosphere
    /// `consts::P_ATM`.
    pub fn rodless(area: T, mass: T, gravity: T) -> Self {
        Self {
            area_a: area,
            area_b: area,
            mass,
            p_atm: T::of(crate::consts::P_ATM),
            gravity,
        }
    }

    /// Checks every field: `area_a`, `area_b`, `mass` > 0, `p_atm >= 0`,
    /// `gravity` finite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: area_a, area_b, mass; non_negative: p_atm; finite: gravity);
        Ok(())
    }
}

/// The terms of the equation of motion at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion<T> {
    /// Acceleration x'' [m/s^2].
    pub acceleration: T,
    /// Applied (non-friction) force \[N\].
    pub applied: T,
    /// Friction force F_f \[N\] (against +x).
    pub friction: T,
    /// True when static friction holds the piston (acceleration exactly 0).
    pub stuck: bool,
}

/// Net force and acceleration of the moving mass:
///
/// `M x'' = p_a A_a - p_b A_b + (A_b - A_a) p_atm - M g - F_w - F_f`
///
/// which is SYNC eq. 1 (with `g = 0`; its `d_F` enters as `-F_w`) and
/// VERT eq. 14 (with `A_a = A_b = A`, `F_w = 0`) with correction C8
/// fixed: the paper multiplies the pressure force by `sgn(x)`, which would
/// reverse the force whenever the piston crosses the origin of the position
/// axis; it has no physical basis and is dropped, giving
/// `A (P_a - P_b) - K_f x' - F_sc - M g = M x''`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piston<T> {
    config: PistonConfig<T>,
    inv_mass: T,
    weight: T,
}

impl<T: Real> Piston<T> {
    /// Validates `config` (see [`PistonConfig::validate`]).
    pub fn new(config: PistonConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            inv_mass: T::one() / config.mass,
            weight: config.mass * config.gravity,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &PistonConfig<T> {
        &self.config
    }

    /// Pressure force `p_a A_a - p_b A_b + (A_b - A_a) p_atm` \[N\] for
    /// absolute pressures \[Pa\], computed as the algebraically equal
    /// `A_a (p_a - p_atm) - A_b (p_b - p_atm)` (gauge pressures, less
    /// cancellation). NaN gives NaN; infinities give infinities (or NaN for
    /// `inf - inf`).
    pub fn pressure_force(&self, p_a: T, p_b: T) -> T {
        let c = &self.config;
        c.area_a * (p_a - c.p_atm) - c.area_b * (p_b - c.p_atm)
    }

    /// Applied (non-friction) force \[N\]: pressure force minus the weight
    /// component `M g` minus the external load `load` = F_w \[N\] (positive
    /// against +x; pass `F_w - d_F` to include SYNC's disturbance).
    /// This is the force to hand to [`FrictionModel::friction`]. NaN gives
    /// NaN.
    pub fn applied_force(&self, p_a: T, p_b: T, load: T) -> T {
        self.pressure_force(p_a, p_b) - self.weight - load
    }

    /// Acceleration `(applied - friction) / M` [m/s^2]. NaN gives NaN.
    pub fn acceleration(&self, applied: T, friction: T) -> T {
        (applied - friction) * self.inv_mass
    }

    /// Every term of the equation of motion at position `x` \[m\], velocity
    /// `v` [m/s], chamber pressures `p_a`, `p_b` [Pa abs] and load `load` \[N\]
    /// with the friction law `friction`. When the law reports `stuck`, the
    /// acceleration is exactly zero. NaN in any argument gives NaN
    /// acceleration (the friction law's NaN rules apply to `friction`).
    pub fn motion<F: FrictionModel<T>>(
        &self,
        friction: &F,
        x: T,
        v: T,
        p_a: T,
        p_b: T,
        load: T,
    ) -> Motion<T> {
        let applied = self.applied_force(p_a, p_b, load);
        let f = friction.friction(x, v, applied);
        let acceleration = if f.stuck {
            T::zero()
        } else {
            self.acceleration(applied, f.force)
        };
        Motion {
            acceleration,
            applied,
            friction: f.force,
            stuck: f.stuck,
        }
    }
}

#[cfg(test)]
mod tests;
