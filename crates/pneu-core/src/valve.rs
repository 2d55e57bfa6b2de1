//! Valves: the proportional 5/3 directional valve (VERT eq. 1), the
//! single-chamber proportional valve of separate meter-in/meter-out control
//! (SYNC: one valve per chamber) and the on/off valve driven by PWM
//! (SOFT eq. 2, 4a-4b). Every valve meters through the ISO 6358 law of
//! [`crate::flow::Iso6358`] and offers the inverse map a controller needs:
//! desired mass flow -> command, reported as an [`InverseCommand`].
//!
//! Units: Pa **absolute**, K, kg/s, m (spool), V (or any command unit) for
//! proportional commands, duty in [0, 1] for PWM; conductances in
//! m^3/(s Pa) (constructors taking l/(s bar) say so in their names).
//!
//! NaN policy, common to all valves: a NaN **command** (voltage, spool
//! position, duty) is replaced by the safe command (neutral spool, closed
//! PWM valve); a NaN **pressure or temperature** propagates into the flows
//! (NaN out); the inverse maps never return NaN: a NaN demand, pressure or
//! temperature gives the safe command with `saturated = true`.

use crate::consts::L_PER_S_BAR;
use crate::error::{check_clauses, Checks, ConfigError, ErrorKind};
use crate::flow::{Iso6358, Iso6358Config};
use crate::num::{clamp_or, Real};

/// The answer of an inverse map (desired mass flow -> command).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseCommand<T> {
    /// The command (V for proportional valves, duty in [0, 1] for PWM),
    /// always finite and inside the valve's command range.
    pub command: T,
    /// `true` when the demand cannot be met exactly: out of reach at the
    /// present pressures (the command is the limit that comes closest), no
    /// pressure difference to drive a flow, or a NaN input (the command is
    /// then the safe one).
    pub saturated: bool,
}

/// `x` if `x > 0`, NaN if NaN, else 0 (unlike `max`, keeps a NaN visible).
#[inline]
fn pos<T: Real>(x: T) -> T {
    if x > T::zero() || x.is_nan() {
        x
    } else {
        T::zero()
    }
}

// ---------------------------------------------------------------------------
// Proportional valves (5/3 and single-chamber)
// ---------------------------------------------------------------------------

/// Configuration of a proportional spool valve (VERT eq. 1 for the
/// spool, ISO 6358 for each metering edge).
///
/// The spool position is `X = k_v (u - u_neutral)` with the command `u`
/// saturated to `[u_min, u_max]`. Each metering edge opened by the spool has
/// the sonic conductance `flow.conductance * min(|X| / x_max, 1) +
/// leak_conductance`; an edge closed by the spool keeps `leak_conductance`.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProportionalValveConfig<T> {
    /// ISO 6358 law of one metering edge; `flow.conductance` is the edge's
    /// conductance at full opening [m^3/(s Pa)].
    pub flow: Iso6358Config<T>,
    /// Conductance of every edge when closed (leakage) [m^3/(s Pa)], >= 0.
    pub leak_conductance: T,
    /// Spool displacement per command unit K_v [m/V], > 0.
    pub k_v: T,
    /// Neutral command u_n \[V\], in [u_min, u_max].
    pub u_neutral: T,
    /// Lowest command \[V\].
    pub u_min: T,
    /// Highest command \[V\], >= u_min.
    pub u_max: T,
    /// Spool displacement at full opening \[m\], > 0.
    pub x_max: T,
    /// Time constant of the first-order spool lag \[s\], >= 0 (0 = no lag);
    /// used by [`SpoolLag`].
    pub tau: T,
}

impl<T: Real> ProportionalValveConfig<T> {
    /// Catalogue-class values for a Festo MPYE-5-1/8-HF (700 l/min nominal):
    /// sonic conductance 2.6 l/(s bar) per edge fully open and b = 0.4
    /// (the catalogue class, docs/parameters.md, gives 2.5-3 l/(s bar) and b 0.3-0.45; these two values give
    /// about 700 l/min (ANR) at 7 -> 6 bar abs), m = 0.5, 0-10 V with neutral
    /// at 5 V, spool lag 3 ms ("a few ms").
    ///
    /// Not catalogue values but assumptions: the laminar region above ratio
    /// 0.995 (numerical conditioning), the leakage (1 % of the full
    /// conductance per edge) and the spool stroke (full opening at 0 V and
    /// 10 V, x_max = 1 mm, so k_v = 0.2 mm/V; only X / x_max matters for the
    /// flow).
    pub fn mpye_5_1_8_hf() -> Self {
        Self::mpye(2.6, 0.4)
    }

    /// Catalogue-class values for a Festo MPYE-5-M5 (100 l/min nominal):
    /// 0.4 l/(s bar) per edge fully open and b = 0.3 (about 100 l/min ANR at
    /// 7 -> 6 bar abs); everything else as in
    /// [`mpye_5_1_8_hf`](Self::mpye_5_1_8_hf), with the same assumptions.
    pub fn mpye_5_m5() -> Self {
        Self::mpye(0.4, 0.3)
    }

    fn mpye(c_l_per_s_bar: f64, b: f64) -> Self {
        Self {
            flow: Iso6358Config::with_conductance_l_per_s_bar(T::of(c_l_per_s_bar), T::of(b))
                .with_laminar_ratio(T::of(0.995)),
            leak_conductance: T::of(0.01 * c_l_per_s_bar * L_PER_S_BAR),
            k_v: T::of(2.0e-4),
            u_neutral: T::of(5.0),
            u_min: T::zero(),
            u_max: T::of(10.0),
            x_max: T::of(1.0e-3),
            tau: T::of(3.0e-3),
        }
    }

    /// Checks every field; the error names the first offending field
    /// (`"flow.b"` for a field of the nested ISO 6358 config).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        c.record(
            self.flow
                .validate()
                .map_err(|e| nest_flow(e, "flow.conductance")),
        );
        check_clauses!(c, self;
            non_negative: leak_conductance;
            positive: k_v;
            bounds: u_min..u_max;
            in_closed: u_neutral in [u_min, u_max];
            positive: x_max;
            non_negative: tau;
        );
        c.done()
    }
}

/// Renames an [`Iso6358Config`] error to the field path in the valve config.
fn nest_flow(e: ConfigError, conductance: &'static str) -> ConfigError {
    let field = match e.field {
        "conductance" => conductance,
        "b" => "flow.b",
        "m" => "flow.m",
        "laminar_ratio" => "flow.laminar_ratio",
        "t_ref" => "flow.t_ref",
        "rho_ref" => "flow.rho_ref",
        other => other,
    };
    ConfigError::new(field, e.kind)
}

/// Precomputed metering shared by the 5/3 and the single-chamber valve.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Metering<T> {
    config: ProportionalValveConfig<T>,
    iso: Iso6358<T>,
    inv_x_max: T,
    /// Command per unit opening, `x_max / k_v` [V].
    u_per_s: T,
    /// Reachable opening range `[s_lo, s_hi]`, `-1 <= s_lo <= 0 <= s_hi <= 1`.
    s_lo: T,
    s_hi: T,
}

impl<T: Real> Metering<T> {
    fn new(config: ProportionalValveConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self::from_validated(config))
    }

    /// The constants of a config that has passed `validate` (which checks
    /// `flow` too).
    fn from_validated(config: ProportionalValveConfig<T>) -> Self {
        debug_assert!(config.validate().is_ok());
        let iso = Iso6358::from_validated(config.flow);
        let inv_x_max = T::one() / config.x_max;
        let s_of = |u: T| config.k_v * (u - config.u_neutral) * inv_x_max;
        let one = T::one();
        let s_hi = s_of(config.u_max);
        let s_lo = s_of(config.u_min);
        Self {
            config,
            iso,
            inv_x_max,
            u_per_s: config.x_max / config.k_v,
            s_lo: if s_lo < -one { -one } else { s_lo },
            s_hi: if s_hi > one { one } else { s_hi },
        }
    }

    /// VERT eq. 1 with the command saturated; NaN gives the neutral spool.
    #[inline]
    fn spool(&self, u: T) -> T {
        let c = &self.config;
        c.k_v * (clamp_or(u, c.u_min, c.u_max, c.u_neutral) - c.u_neutral)
    }

    /// Signed opening `X / x_max` clamped to [-1, 1]; NaN gives 0.
    #[inline]
    fn opening(&self, x: T) -> T {
        clamp_or(x * self.inv_x_max, -T::one(), T::one(), T::zero())
    }

    /// Conductances of the edges opened by positive and by negative X.
    #[inline]
    fn edges(&self, s: T) -> (T, T) {
        let (c, leak) = (self.config.flow.conductance, self.config.leak_conductance);
        if s >= T::zero() {
            (leak + c * s, leak)
        } else {
            (leak, leak - c * s)
        }
    }

    /// Command that gives the opening `s` (within the reachable range).
    #[inline]
    fn command(&self, s: T) -> T {
        let c = &self.config;
        clamp_or(
            c.u_neutral + s * self.u_per_s,
            c.u_min,
            c.u_max,
            c.u_neutral,
        )
    }

    /// Inverts `q(s) = q0 + k_pos s` (s >= 0), `q0 + k_neg s` (s < 0) over
    /// the reachable openings, then maps to the command.
    fn invert(&self, q: T, q0: T, k_pos: T, k_neg: T) -> InverseCommand<T> {
        let (s, saturated) = invert_two_slopes(q, q0, k_pos, k_neg, self.s_lo, self.s_hi);
        InverseCommand {
            command: self.command(s),
            saturated,
        }
    }

    /// Per-unit-conductance flows from the supply into the chamber and from
    /// the chamber to the exhaust (signed), at temperature `temp`.
    #[inline]
    fn drives(&self, p_s: T, p_e: T, p: T, temp: T) -> (T, T) {
        self.drives_at(p_s, p_e, p, self.iso.temperature_factor(temp))
    }

    /// [`drives`](Self::drives) with the temperature factor `tf =
    /// rho0 sqrt(T0 / T)` given (precomputed by a caller whose temperature
    /// is a constant); the same operations, so the same bits.
    #[inline]
    fn drives_at(&self, p_s: T, p_e: T, p: T, tf: T) -> (T, T) {
        (
            self.iso.pressure_term(p_s, p) * tf,
            self.iso.pressure_term(p, p_e) * tf,
        )
    }
}

/// The pressure-dependent part of a [`ChamberValve`]'s flows at one set of
/// pressures: the mass flow per unit conductance supply -> chamber and
/// chamber -> exhaust [kg/s per m^3/(s Pa)], signed. Every flow of the
/// valve at these pressures is a conductance times one of them, so a
/// controller that needs both the forward flows and the inverse map at the
/// same pressures evaluates the ISO 6358 law once per tick
/// ([`ChamberValve::drives_at`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ChamberDrives<T> {
    g_s: T,
    g_e: T,
}

/// Solves `q(s) = q_des` for the two-slope piecewise-linear `q(s) = q0 +
/// k_pos s` (s >= 0) and `q0 + k_neg s` (s < 0) on `[s_lo, s_hi]`
/// (`s_lo <= 0 <= s_hi`). Returns the opening and whether it is saturated.
///
/// An exact solution with the smallest |s| wins. Without one (out of reach,
/// or zero slopes because the pressure difference vanishes) the end of the
/// range that comes closest to the demand is returned, ties going first to
/// the end in the direction of the demand (the limit of the exact solution
/// as the pressure difference goes to zero), then to neutral; it counts as
/// saturated unless it misses the demand by no more than rounding (8
/// machine epsilons of the flows involved), which keeps a demand computed
/// by the forward map at a limit exact. NaN anywhere gives the neutral
/// opening, saturated.
fn invert_two_slopes<T: Real>(q_des: T, q0: T, k_pos: T, k_neg: T, s_lo: T, s_hi: T) -> (T, bool) {
    let zero = T::zero();
    if q_des.is_nan() || q0.is_nan() || k_pos.is_nan() || k_neg.is_nan() {
        return (zero, true);
    }
    let dq = q_des - q0;
    if dq == zero {
        return (zero, false);
    }
    let mut best: Option<T> = None;
    if k_pos != zero {
        let s = dq / k_pos;
        if s >= zero && s <= s_hi {
            best = Some(s);
        }
    }
    if k_neg != zero {
        let s = dq / k_neg;
        if s < zero && s >= s_lo {
            best = match best {
                Some(b) if b <= -s => Some(b),
                _ => Some(s),
            };
        }
    }
    if let Some(s) = best {
        return (s, false);
    }
    let (q_hi, q_lo) = (q0 + k_pos * s_hi, q0 + k_neg * s_lo);
    let (err_hi, err_lo) = ((q_des - q_hi).abs(), (q_des - q_lo).abs());
    // Rounding scale of the flows: a demand computed at a limit by the
    // forward map may miss the exact solution by a few ulps of it.
    let tol = T::default_epsilon() * T::of(8.0) * (q0.abs() + q_hi.abs() + q_lo.abs());
    let err_0 = dq.abs();
    let (first, e_first, second, e_second) = if dq > zero {
        (s_hi, err_hi, s_lo, err_lo)
    } else {
        (s_lo, err_lo, s_hi, err_hi)
    };
    // Candidates in order of preference; a later one must be strictly better.
    let (mut s, mut e) = (first, e_first);
    if err_0 < e {
        s = zero;
        e = err_0;
    }
    if e_second < e {
        s = second;
        e = e_second;
    }
    (s, e > tol)
}

/// Mass flow entering a chamber through its two edges from the edge flows
/// `supply_to` (supply -> chamber) and `to_exhaust` (chamber -> exhaust):
/// the positive part of `supply_to` plus that of `-to_exhaust` [kg/s].
#[inline]
fn entering<T: Real>(supply_to: T, to_exhaust: T) -> T {
    pos(supply_to) + pos(-to_exhaust)
}

/// Mass flow leaving a chamber through its two edges: the positive part of
/// `-supply_to` plus that of `to_exhaust` [kg/s].
#[inline]
fn leaving<T: Real>(supply_to: T, to_exhaust: T) -> T {
    pos(-supply_to) + pos(to_exhaust)
}

/// Mass flows through a 5/3 valve, per metering edge, each signed in the
/// direction of its name [kg/s] (a negative value is a back flow).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValveFlows<T> {
    /// Supply port P -> chamber port A.
    pub supply_to_a: T,
    /// Chamber port A -> exhaust R.
    pub a_to_exhaust: T,
    /// Supply port P -> chamber port B.
    pub supply_to_b: T,
    /// Chamber port B -> exhaust R.
    pub b_to_exhaust: T,
}

impl<T: Real> ValveFlows<T> {
    /// Net mass flow into chamber A [kg/s].
    pub fn into_a(&self) -> T {
        self.supply_to_a - self.a_to_exhaust
    }
    /// Net mass flow into chamber B [kg/s].
    pub fn into_b(&self) -> T {
        self.supply_to_b - self.b_to_exhaust
    }
    /// Mass flow entering chamber A (sum of the positive parts), `q_ain` of
    /// SYNC eq. 3 [kg/s].
    pub fn inflow_a(&self) -> T {
        entering(self.supply_to_a, self.a_to_exhaust)
    }
    /// Mass flow leaving chamber A, `q_aout` of SYNC eq. 3 [kg/s].
    pub fn outflow_a(&self) -> T {
        leaving(self.supply_to_a, self.a_to_exhaust)
    }
    /// Mass flow entering chamber B, `q_bin` of SYNC eq. 4 [kg/s].
    pub fn inflow_b(&self) -> T {
        entering(self.supply_to_b, self.b_to_exhaust)
    }
    /// Mass flow leaving chamber B, `q_bout` of SYNC eq. 4 [kg/s].
    pub fn outflow_b(&self) -> T {
        leaving(self.supply_to_b, self.b_to_exhaust)
    }
    /// Net mass flow drawn from the supply [kg/s].
    pub fn from_supply(&self) -> T {
        self.supply_to_a + self.supply_to_b
    }
}

/// The constructor and the spool accessors of a valve built on
/// `Metering` (field `m`), written into its `impl<T: Real>` block.
macro_rules! metered_valve {
    () => {
        /// Validates `config` and precomputes the metering constants.
        pub fn new(config: ProportionalValveConfig<T>) -> Result<Self, ConfigError> {
            Ok(Self {
                m: Metering::new(config)?,
            })
        }

        /// The validated configuration.
        pub fn config(&self) -> &ProportionalValveConfig<T> {
            &self.m.config
        }

        /// Spool position X \[m\] for command `u` (VERT eq. 1, `u`
        /// saturated to `[u_min, u_max]`); NaN gives the neutral spool (0).
        pub fn spool(&self, u: T) -> T {
            self.m.spool(u)
        }

        /// A spool lag state at the neutral position, using the config's
        /// `tau`.
        pub fn spool_lag(&self) -> SpoolLag<T> {
            SpoolLag::from_config(&self.m.config)
        }
    };
}

/// Proportional 5/3 directional valve (VERT eq. 1-2, with the ISO 6358
/// law of SOFT eq. 1 on each metering edge).
///
/// Spool `X = k_v (u - u_n)`; for `X > 0` the edges P->A and B->R open with
/// conductance `C min(X/x_max, 1) + C_leak`, for `X < 0` the edges A->R and
/// P->B open with `C min(-X/x_max, 1) + C_leak`; closed edges keep
/// `C_leak`. Each edge flow is the bidirectional ISO 6358 flow (back flow
/// when, e.g., `p_a > p_s`). The flows are continuous and piecewise linear in
/// X: into A non-decreasing and into B non-increasing in X whenever
/// `p_e <= p_a, p_b <= p_s`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionalValve<T> {
    m: Metering<T>,
}

impl<T: Real> DirectionalValve<T> {
    metered_valve!();

    /// Edge mass flows [kg/s] at spool position `x` \[m\] (e.g. from
    /// [`SpoolLag`]), supply `p_s`, exhaust `p_e`, chamber pressures `p_a`,
    /// `p_b` [Pa abs] and gas temperature `temp` \[K\]. `|x| > x_max` is full
    /// opening; a NaN spool counts as neutral; a NaN pressure or temperature
    /// gives NaN flows (only in the edges it touches; the temperature touches
    /// all).
    pub fn flows(&self, x: T, p_s: T, p_e: T, p_a: T, p_b: T, temp: T) -> ValveFlows<T> {
        let (c_pos, c_neg) = self.m.edges(self.m.opening(x));
        let (g_sa, g_ae) = self.m.drives(p_s, p_e, p_a, temp);
        let (g_sb, g_be) = self.m.drives(p_s, p_e, p_b, temp);
        ValveFlows {
            supply_to_a: c_pos * g_sa,
            a_to_exhaust: c_neg * g_ae,
            supply_to_b: c_neg * g_sb,
            b_to_exhaust: c_pos * g_be,
        }
    }

    /// [`flows`](Self::flows) at the spool position of command `u` (no lag).
    pub fn flows_command(&self, u: T, p_s: T, p_e: T, p_a: T, p_b: T, temp: T) -> ValveFlows<T> {
        self.flows(self.m.spool(u), p_s, p_e, p_a, p_b, temp)
    }

    /// Command that makes the net flow into chamber A equal `q_a` [kg/s]
    /// (the flow into B then follows from the same spool).
    ///
    /// Exact (`saturated = false`, `into_a(flows_command(command)) == q_a` up
    /// to rounding) whenever `q_a` is reachable with the command range;
    /// otherwise the command that comes closest (full opening towards the
    /// demand in the normal case), `saturated = true`. A vanishing pressure
    /// difference (`p_a == p_s` or `p_a == p_e`) is handled without division
    /// by zero: a demand the remaining edge cannot meet saturates. A NaN
    /// argument gives the neutral command, `saturated = true`.
    pub fn command_for_flow_a(&self, q_a: T, p_s: T, p_e: T, p_a: T, temp: T) -> InverseCommand<T> {
        let (g_s, g_e) = self.m.drives(p_s, p_e, p_a, temp);
        let c = self.m.config.flow.conductance;
        let leak = self.m.config.leak_conductance;
        // q_a(s) = leak (g_s - g_e) + C s g_s (s >= 0), + C s g_e (s < 0).
        self.m.invert(q_a, leak * (g_s - g_e), c * g_s, c * g_e)
    }

    /// Command that makes the net flow into chamber B equal `q_b` [kg/s];
    /// the same guarantees as [`command_for_flow_a`](Self::command_for_flow_a).
    pub fn command_for_flow_b(&self, q_b: T, p_s: T, p_e: T, p_b: T, temp: T) -> InverseCommand<T> {
        let (g_s, g_e) = self.m.drives(p_s, p_e, p_b, temp);
        let c = self.m.config.flow.conductance;
        let leak = self.m.config.leak_conductance;
        // q_b(s) = leak (g_s - g_e) - C s g_e (s >= 0), - C s g_s (s < 0).
        self.m.invert(q_b, leak * (g_s - g_e), -c * g_e, -c * g_s)
    }
}

/// Mass flows through a single-chamber proportional valve, per edge, each
/// signed in the direction of its name [kg/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberFlow<T> {
    /// Supply -> chamber.
    pub supply_to_chamber: T,
    /// Chamber -> exhaust.
    pub chamber_to_exhaust: T,
}

impl<T: Real> ChamberFlow<T> {
    /// Net mass flow into the chamber [kg/s].
    pub fn net(&self) -> T {
        self.supply_to_chamber - self.chamber_to_exhaust
    }
    /// Mass flow entering the chamber (positive parts) [kg/s].
    pub fn inflow(&self) -> T {
        entering(self.supply_to_chamber, self.chamber_to_exhaust)
    }
    /// Mass flow leaving the chamber (positive parts) [kg/s].
    pub fn outflow(&self) -> T {
        leaving(self.supply_to_chamber, self.chamber_to_exhaust)
    }
}

/// Single-chamber proportional valve of separate meter-in/meter-out control
/// (SYNC, section II: one MPYE per chamber, the second chamber port
/// plugged). One port to the chamber: `X > 0` connects supply -> chamber
/// with conductance `C min(X/x_max, 1) + C_leak`, `X < 0` connects chamber ->
/// exhaust with `C min(-X/x_max, 1) + C_leak`; the closed edge leaks with
/// `C_leak`. Spool as in VERT eq. 1; the metering is the ISO 6358 law
/// of SOFT eq. 1 in place of SYNC eq. 5, which is the same law (see
/// [`crate::flow::Orifice`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberValve<T> {
    m: Metering<T>,
}

impl<T: Real> ChamberValve<T> {
    metered_valve!();

    /// Builds from a config that has passed `validate` (its owner's
    /// `validate` checked it as one of its sections), without checking it
    /// again.
    pub(crate) fn from_validated(config: ProportionalValveConfig<T>) -> Self {
        Self {
            m: Metering::from_validated(config),
        }
    }

    /// Edge mass flows [kg/s] at spool position `x` \[m\], supply `p_s`,
    /// exhaust `p_e`, chamber pressure `p` [Pa abs], temperature `temp` \[K\].
    /// A NaN spool counts as neutral; a NaN pressure or temperature gives
    /// NaN flows.
    pub fn flow(&self, x: T, p_s: T, p_e: T, p: T, temp: T) -> ChamberFlow<T> {
        let (g_s, g_e) = self.m.drives(p_s, p_e, p, temp);
        self.flow_with(x, &ChamberDrives { g_s, g_e })
    }

    /// `rho0 sqrt(T0 / T)` [kg/m^3] of the valve's flow law at temperature
    /// `temp` [K] (see [`Iso6358::temperature_factor`]), for
    /// [`drives_at`](Self::drives_at).
    pub(crate) fn temperature_factor(&self, temp: T) -> T {
        self.m.iso.temperature_factor(temp)
    }

    /// The drives at supply `p_s`, exhaust `p_e`, chamber `p` [Pa abs] and
    /// the temperature factor `tf` of
    /// [`temperature_factor`](Self::temperature_factor): with them,
    /// [`flow_with`](Self::flow_with) and
    /// [`command_for_flow_with`](Self::command_for_flow_with) give exactly
    /// what [`flow`](Self::flow) and
    /// [`command_for_flow`](Self::command_for_flow) give at these pressures.
    #[inline]
    pub(crate) fn drives_at(&self, p_s: T, p_e: T, p: T, tf: T) -> ChamberDrives<T> {
        let (g_s, g_e) = self.m.drives_at(p_s, p_e, p, tf);
        ChamberDrives { g_s, g_e }
    }

    /// [`flow`](Self::flow) at spool position `x` [m] from precomputed
    /// drives.
    #[inline]
    pub(crate) fn flow_with(&self, x: T, d: &ChamberDrives<T>) -> ChamberFlow<T> {
        let (c_pos, c_neg) = self.m.edges(self.m.opening(x));
        ChamberFlow {
            supply_to_chamber: c_pos * d.g_s,
            chamber_to_exhaust: c_neg * d.g_e,
        }
    }

    /// [`flow`](Self::flow) at the spool position of command `u` (no lag).
    pub fn flow_command(&self, u: T, p_s: T, p_e: T, p: T, temp: T) -> ChamberFlow<T> {
        self.flow(self.m.spool(u), p_s, p_e, p, temp)
    }

    /// Command that makes the net flow into the chamber equal `q` [kg/s]
    /// (SYNC section III: the valve input from the desired mass flow).
    /// Exact whenever reachable; otherwise the closest limit with
    /// `saturated = true`; no division by zero when the pressure difference
    /// vanishes; NaN gives the neutral command, `saturated = true`.
    pub fn command_for_flow(&self, q: T, p_s: T, p_e: T, p: T, temp: T) -> InverseCommand<T> {
        let (g_s, g_e) = self.m.drives(p_s, p_e, p, temp);
        self.command_for_flow_with(q, &ChamberDrives { g_s, g_e })
    }

    /// [`command_for_flow`](Self::command_for_flow) from precomputed drives.
    #[inline]
    pub(crate) fn command_for_flow_with(&self, q: T, d: &ChamberDrives<T>) -> InverseCommand<T> {
        let c = self.m.config.flow.conductance;
        let leak = self.m.config.leak_conductance;
        self.m
            .invert(q, leak * (d.g_s - d.g_e), c * d.g_s, c * d.g_e)
    }
}

/// First-order spool lag `tau X' + X = k_v (u - u_n)` (command saturated),
/// discretised exactly for a command held over each step (zero-order hold):
/// `X <- X* + (X - X*) exp(-dt / tau)`. Stable for every `dt > 0` (the
/// factor is in [0, 1)); `tau = 0` follows the command at once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpoolLag<T> {
    tau: T,
    k_v: T,
    u_neutral: T,
    u_min: T,
    u_max: T,
    x: T,
}

impl<T: Real> SpoolLag<T> {
    fn from_config(c: &ProportionalValveConfig<T>) -> Self {
        Self {
            tau: c.tau,
            k_v: c.k_v,
            u_neutral: c.u_neutral,
            u_min: c.u_min,
            u_max: c.u_max,
            x: T::zero(),
        }
    }

    /// Replaces the parameters by those of `config` (validated), keeping the
    /// spool position (bumpless retuning).
    pub fn retune(&mut self, config: &ProportionalValveConfig<T>) -> Result<(), ConfigError> {
        config.validate()?;
        let x = self.x;
        *self = Self::from_config(config);
        self.x = x;
        Ok(())
    }

    /// The spool position the lag tends to for command `u` \[m\]; NaN gives
    /// the neutral position 0.
    pub fn target(&self, u: T) -> T {
        self.k_v * (clamp_or(u, self.u_min, self.u_max, self.u_neutral) - self.u_neutral)
    }

    /// Present spool position X \[m\].
    pub fn position(&self) -> T {
        self.x
    }

    /// Sets the spool position \[m\], clamped to the travel
    /// `[target(u_min), target(u_max)]` (an infinite position would make
    /// the next step NaN); NaN sets the neutral position.
    pub fn reset(&mut self, x: T) {
        let (lo, hi) = (self.target(self.u_min), self.target(self.u_max));
        self.x = clamp_or(x, lo, hi, T::zero());
    }

    /// Advances the lag by `dt` \[s\] with command `u_cmd` held, and returns
    /// the new spool position \[m\]. A NaN command drives towards neutral; a
    /// `dt` that is NaN, zero or negative leaves the position unchanged;
    /// `dt = +inf` reaches the target.
    pub fn step(&mut self, u_cmd: T, dt: T) -> T {
        let target = self.target(u_cmd);
        if dt.is_nan() || dt <= T::zero() {
            return self.x;
        }
        if self.tau <= T::zero() {
            self.x = target;
        } else {
            let a = (-dt / self.tau).exp();
            let next = target + (self.x - target) * a;
            // The exact value lies between the position and the target, but
            // the rounded sum can land an ulp beyond (a tiny `dt` next to a
            // position at the end of the travel): keep it on the segment.
            let (lo, hi) = if self.x <= target {
                (self.x, target)
            } else {
                (target, self.x)
            };
            self.x = next.max(lo).min(hi);
        }
        self.x
    }
}

// ---------------------------------------------------------------------------
// On/off valve with PWM (SOFT)
// ---------------------------------------------------------------------------

/// Configuration of an on/off valve driven by a PWM duty `u` in [0, 1],
/// averaged over a period (SOFT eq. 2): `C(u) = max(k_c1 u - k_c0, 0)`.
///
/// `k_c1`, `k_c0` are in SI, m^3/(s Pa); SOFT's values read naturally as
/// l/(s bar) (docs/parameters.md), see
/// [`with_coefficients_l_per_s_bar`](Self::with_coefficients_l_per_s_bar).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmValveConfig<T> {
    /// Conductance slope K_c1 [m^3/(s Pa) per unit duty], > 0.
    pub k_c1: T,
    /// Conductance offset K_c0 [m^3/(s Pa)], in [0, k_c1) (dead zone
    /// `u < k_c0 / k_c1`).
    pub k_c0: T,
    /// Critical pressure ratio b, in (0, 1).
    pub b: T,
    /// Subsonic exponent m, > 0.
    pub m: T,
    /// Start of the laminar region, in (b, 1) or exactly 1 (none).
    pub laminar_ratio: T,
    /// Reference temperature T0 \[K\], > 0.
    pub t_ref: T,
    /// Reference density rho0 [kg/m^3], > 0.
    pub rho_ref: T,
}

impl<T: Real> PwmValveConfig<T> {
    /// `K_c1`, `K_c0` given in **l/(s bar)** (converted to m^3/(s Pa)),
    /// critical ratio `b`, `m = 0.5`, no laminar region, ISO 8778 reference.
    pub fn with_coefficients_l_per_s_bar(k_c1_l_per_s_bar: T, k_c0_l_per_s_bar: T, b: T) -> Self {
        let iso = Iso6358Config::with_conductance_l_per_s_bar(k_c1_l_per_s_bar, b);
        Self {
            k_c1: iso.conductance,
            k_c0: k_c0_l_per_s_bar * T::of(L_PER_S_BAR),
            b,
            m: iso.m,
            laminar_ratio: iso.laminar_ratio,
            t_ref: iso.t_ref,
            rho_ref: iso.rho_ref,
        }
    }

    /// SOFT's MHJ10 valve: `K_c1`, `K_c0` at the midpoints of the bounds
    /// of SOFT eq. 12 read as l/(s bar) (correction C16; K_c1 in
    /// [0.5661, 0.5750], K_c0 in [0.0073, 0.0684]), so `C(1)` is about 0.53 l/(s bar). Assumptions
    /// (SOFT gives no value): b = 0.35, m = 0.5, laminar region above
    /// ratio 0.995.
    pub fn soft_paper() -> Self {
        Self::with_coefficients_l_per_s_bar(
            T::of(0.5 * (0.5661 + 0.5750)),
            T::of(0.5 * (0.0073 + 0.0684)),
            T::of(0.35),
        )
        .with_laminar_ratio(T::of(0.995))
    }

    /// The same config with the laminar region starting at `laminar_ratio`.
    pub fn with_laminar_ratio(mut self, laminar_ratio: T) -> Self {
        self.laminar_ratio = laminar_ratio;
        self
    }

    fn iso(&self) -> Iso6358Config<T> {
        Iso6358Config {
            conductance: self.k_c1,
            b: self.b,
            m: self.m,
            laminar_ratio: self.laminar_ratio,
            t_ref: self.t_ref,
            rho_ref: self.rho_ref,
        }
    }

    /// Checks every field; the error names the first offending field. A
    /// `k_c0 >= k_c1` (a valve that never opens) is `NotInvertible`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        c.positive("k_c1", self.k_c1);
        c.non_negative("k_c0", self.k_c0);
        c.refuse(self.k_c0 >= self.k_c1, "k_c0", ErrorKind::NotInvertible);
        c.record(self.iso().validate().map_err(|e| {
            let field = if e.field == "conductance" {
                "k_c1"
            } else {
                e.field
            };
            ConfigError::new(field, e.kind)
        }));
        c.done()
    }
}

/// On/off valve with PWM duty `u` in [0, 1] (SOFT eq. 2, 4a-4b): average
/// conductance `C(u) = max(K_c1 u - K_c0, 0)` and the ISO 6358 law (SOFT
/// eq. 1a-1b, temperature correction `sqrt(T0/T)` included; SOFT eq. 4
/// drops it, i.e. assumes `T = T0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PwmValve<T> {
    config: PwmValveConfig<T>,
    iso: Iso6358<T>,
    /// `C(1) = k_c1 - k_c0`.
    c_full: T,
}

impl<T: Real> PwmValve<T> {
    /// Validates `config` and precomputes the constants.
    pub fn new(config: PwmValveConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        // `validate` checks `iso()` too.
        let iso = Iso6358::from_validated(config.iso());
        Ok(Self {
            config,
            iso,
            c_full: config.k_c1 - config.k_c0,
        })
    }

    /// The validated configuration.
    pub fn config(&self) -> &PwmValveConfig<T> {
        &self.config
    }

    /// The duty below which the valve passes nothing, `K_c0 / K_c1`.
    pub fn dead_duty(&self) -> T {
        self.config.k_c0 / self.config.k_c1
    }

    /// Average conductance `C(u) = max(K_c1 u - K_c0, 0)` [m^3/(s Pa)]
    /// (SOFT eq. 2) with `u` clamped to [0, 1]; NaN gives 0 (closed).
    pub fn conductance(&self, u: T) -> T {
        let u = clamp_or(u, T::zero(), T::one(), T::zero());
        let c = self.config.k_c1 * u - self.config.k_c0;
        if c > T::zero() {
            c
        } else {
            T::zero()
        }
    }

    /// Charging flow [kg/s] from the regulated supply `p_supply` into the
    /// chamber at `p` (SOFT eq. 4a), signed: negative when `p >
    /// p_supply` (back flow). NaN duty counts as closed; NaN pressure or
    /// temperature gives NaN.
    pub fn charge_flow(&self, u: T, p_supply: T, p: T, temp: T) -> T {
        self.conductance(u) * self.iso.flow_per_conductance(p_supply, p, temp)
    }

    /// Exhausting flow [kg/s] out of the chamber at `p` to the atmosphere at
    /// `p_atm` (SOFT eq. 4b), signed: positive out of the chamber,
    /// negative when `p < p_atm`. NaN duty counts as closed; NaN pressure or
    /// temperature gives NaN.
    pub fn exhaust_flow(&self, u: T, p: T, p_atm: T, temp: T) -> T {
        self.conductance(u) * self.iso.flow_per_conductance(p, p_atm, temp)
    }

    /// Duty that makes [`charge_flow`](Self::charge_flow) equal `q` [kg/s]:
    /// `u = (q / g + K_c0) / K_c1` with `g` the flow per unit conductance.
    /// `q = 0` gives `u = 0` (closed, not the dead-zone edge). Out of reach
    /// (more than `C(1) g`, the wrong sign for the present pressures, or no
    /// pressure difference) saturates at 1 or 0 with `saturated = true`.
    /// NaN input gives `u = 0`, `saturated = true`.
    pub fn duty_for_charge(&self, q: T, p_supply: T, p: T, temp: T) -> InverseCommand<T> {
        self.duty_for(q, self.iso.flow_per_conductance(p_supply, p, temp))
    }

    /// Duty that makes [`exhaust_flow`](Self::exhaust_flow) equal `q`
    /// [kg/s] (positive out of the chamber); the same rules as
    /// [`duty_for_charge`](Self::duty_for_charge).
    pub fn duty_for_exhaust(&self, q: T, p: T, p_atm: T, temp: T) -> InverseCommand<T> {
        self.duty_for(q, self.iso.flow_per_conductance(p, p_atm, temp))
    }

    fn duty_for(&self, q: T, g: T) -> InverseCommand<T> {
        let zero = T::zero();
        let closed = |saturated| InverseCommand {
            command: zero,
            saturated,
        };
        if q.is_nan() || g.is_nan() {
            return closed(true);
        }
        if q == zero {
            return closed(false);
        }
        if g == zero {
            // No pressure difference: nothing flows whatever the duty; open
            // fully towards a positive demand (the limit as g -> 0+).
            return InverseCommand {
                command: if q > zero { T::one() } else { zero },
                saturated: true,
            };
        }
        let c = q / g;
        if c < zero {
            closed(true)
        } else if c == zero {
            // |q| underflows against g: closed is exact to rounding.
            closed(false)
        } else if c > self.c_full {
            InverseCommand {
                command: T::one(),
                saturated: true,
            }
        } else {
            let u = (c + self.config.k_c0) / self.config.k_c1;
            InverseCommand {
                command: clamp_or(u, zero, T::one(), zero),
                saturated: false,
            }
        }
    }
}

#[cfg(test)]
mod tests;
