//! Valves: the proportional 5/3 directional valve (seed 002 eq. 1), the
//! single-chamber proportional valve of separate meter-in/meter-out control
//! (seed 000: one valve per chamber) and the on/off valve driven by PWM
//! (seed 001 eq. 2, 4a-4b). Every valve meters through the ISO 6358 law of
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
use crate::error::{bounds, in_closed, non_negative, positive, ConfigError, ErrorKind};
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

/// Configuration of a proportional spool valve (seed 002 eq. 1 for the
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
    /// (DESIGN.md gives 2.5-3 l/(s bar) and b 0.3-0.45; these two values give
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
        self.flow
            .validate()
            .map_err(|e| nest_flow(e, "flow.conductance"))?;
        non_negative("leak_conductance", self.leak_conductance)?;
        positive("k_v", self.k_v)?;
        bounds("u_min", self.u_min, "u_max", self.u_max)?;
        in_closed("u_neutral", self.u_neutral, self.u_min, self.u_max)?;
        positive("x_max", self.x_max)?;
        non_negative("tau", self.tau)?;
        Ok(())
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
        let iso = Iso6358::new(config.flow).map_err(|e| nest_flow(e, "flow.conductance"))?;
        let inv_x_max = T::one() / config.x_max;
        let s_of = |u: T| config.k_v * (u - config.u_neutral) * inv_x_max;
        let one = T::one();
        let s_hi = s_of(config.u_max);
        let s_lo = s_of(config.u_min);
        Ok(Self {
            config,
            iso,
            inv_x_max,
            u_per_s: config.x_max / config.k_v,
            s_lo: if s_lo < -one { -one } else { s_lo },
            s_hi: if s_hi > one { one } else { s_hi },
        })
    }

    /// Seed 002 eq. 1 with the command saturated; NaN gives the neutral spool.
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
    /// seed 000 eq. 3 [kg/s].
    pub fn inflow_a(&self) -> T {
        pos(self.supply_to_a) + pos(-self.a_to_exhaust)
    }
    /// Mass flow leaving chamber A, `q_aout` of seed 000 eq. 3 [kg/s].
    pub fn outflow_a(&self) -> T {
        pos(-self.supply_to_a) + pos(self.a_to_exhaust)
    }
    /// Mass flow entering chamber B, `q_bin` of seed 000 eq. 4 [kg/s].
    pub fn inflow_b(&self) -> T {
        pos(self.supply_to_b) + pos(-self.b_to_exhaust)
    }
    /// Mass flow leaving chamber B, `q_bout` of seed 000 eq. 4 [kg/s].
    pub fn outflow_b(&self) -> T {
        pos(-self.supply_to_b) + pos(self.b_to_exhaust)
    }
    /// Net mass flow drawn from the supply [kg/s].
    pub fn from_supply(&self) -> T {
        self.supply_to_a + self.supply_to_b
    }
}

/// Proportional 5/3 directional valve (seed 002 eq. 1-2, with the ISO 6358
/// law of seed 001 eq. 1 on each metering edge).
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

    /// Spool position X \[m\] for command `u` (seed 002 eq. 1, `u` saturated
    /// to `[u_min, u_max]`); NaN gives the neutral spool (0).
    pub fn spool(&self, u: T) -> T {
        self.m.spool(u)
    }

    /// A spool lag state at the neutral position, using the config's `tau`.
    pub fn spool_lag(&self) -> SpoolLag<T> {
        SpoolLag::from_config(&self.m.config)
    }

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
        pos(self.supply_to_chamber) + pos(-self.chamber_to_exhaust)
    }
    /// Mass flow leaving the chamber (positive parts) [kg/s].
    pub fn outflow(&self) -> T {
        pos(-self.supply_to_chamber) + pos(self.chamber_to_exhaust)
    }
}

/// Single-chamber proportional valve of separate meter-in/meter-out control
/// (seed 000, section II: one MPYE per chamber, the second chamber port
/// plugged). One port to the chamber: `X > 0` connects supply -> chamber
/// with conductance `C min(X/x_max, 1) + C_leak`, `X < 0` connects chamber ->
/// exhaust with `C min(-X/x_max, 1) + C_leak`; the closed edge leaks with
/// `C_leak`. Spool as in seed 002 eq. 1; the metering is the ISO 6358 law
/// of seed 001 eq. 1 in place of seed 000 eq. 5, which is the same law (see
/// [`crate::flow::Orifice`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChamberValve<T> {
    m: Metering<T>,
}

impl<T: Real> ChamberValve<T> {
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

    /// Spool position X \[m\] for command `u` (saturated); NaN gives 0.
    pub fn spool(&self, u: T) -> T {
        self.m.spool(u)
    }

    /// A spool lag state at the neutral position, using the config's `tau`.
    pub fn spool_lag(&self) -> SpoolLag<T> {
        SpoolLag::from_config(&self.m.config)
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
    /// (seed 000 section III: the valve input from the desired mass flow).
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
// On/off valve with PWM (seed 001)
// ---------------------------------------------------------------------------

/// Configuration of an on/off valve driven by a PWM duty `u` in [0, 1],
/// averaged over a period (seed 001 eq. 2): `C(u) = max(k_c1 u - k_c0, 0)`.
///
/// `k_c1`, `k_c0` are in SI, m^3/(s Pa); seed 001's values read naturally as
/// l/(s bar) (DESIGN.md), see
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

    /// Seed 001's MHJ10 valve: `K_c1`, `K_c0` at the midpoints of the bounds
    /// of seed 001 eq. 12 read as l/(s bar) (K_c1 in [0.5661, 0.5750], K_c0
    /// in [0.0073, 0.0684]), so `C(1)` is about 0.53 l/(s bar). Assumptions
    /// (seed 001 gives no value): b = 0.35, m = 0.5, laminar region above
    /// ratio 0.995.
    pub fn seed_001() -> Self {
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
        positive("k_c1", self.k_c1)?;
        non_negative("k_c0", self.k_c0)?;
        if self.k_c0 >= self.k_c1 {
            return Err(ConfigError::new("k_c0", ErrorKind::NotInvertible));
        }
        self.iso().validate().map_err(|e| {
            let field = if e.field == "conductance" {
                "k_c1"
            } else {
                e.field
            };
            ConfigError::new(field, e.kind)
        })
    }
}

/// On/off valve with PWM duty `u` in [0, 1] (seed 001 eq. 2, 4a-4b): average
/// conductance `C(u) = max(K_c1 u - K_c0, 0)` and the ISO 6358 law (seed 001
/// eq. 1a-1b, temperature correction `sqrt(T0/T)` included; seed 001 eq. 4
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
        let iso = Iso6358::new(config.iso())?;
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
    /// (seed 001 eq. 2) with `u` clamped to [0, 1]; NaN gives 0 (closed).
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
    /// chamber at `p` (seed 001 eq. 4a), signed: negative when `p >
    /// p_supply` (back flow). NaN duty counts as closed; NaN pressure or
    /// temperature gives NaN.
    pub fn charge_flow(&self, u: T, p_supply: T, p: T, temp: T) -> T {
        self.conductance(u) * self.iso.flow_per_conductance(p_supply, p, temp)
    }

    /// Exhausting flow [kg/s] out of the chamber at `p` to the atmosphere at
    /// `p_atm` (seed 001 eq. 4b), signed: positive out of the chamber,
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
mod tests {
    extern crate std;
    use super::*;
    use crate::consts::{RHO_REF, T_REF};
    use proptest::prelude::*;

    const PS: f64 = 6.0e5;
    const PE: f64 = 1.013e5;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
    }

    /// ISO 6358 (seed 001 eq. 1, plus the laminar line) written out.
    fn iso_ref(cfg: &Iso6358Config<f64>, c: f64, p1: f64, p2: f64, t: f64) -> f64 {
        let (up, down, s) = if p1 >= p2 {
            (p1, p2, 1.0)
        } else {
            (p2, p1, -1.0)
        };
        let (b, m, l) = (cfg.b, cfg.m, cfg.laminar_ratio);
        let ell = |r: f64| (1.0 - ((r - b) / (1.0 - b)).powi(2)).powf(m);
        let r = down / up;
        let f = if r <= b {
            1.0
        } else if r <= l {
            ell(r)
        } else if r < 1.0 {
            ell(l) * (1.0 - r) / (1.0 - l)
        } else {
            0.0
        };
        s * cfg.rho_ref * c * (cfg.t_ref / t).sqrt() * up * f
    }

    fn hf() -> DirectionalValve<f64> {
        DirectionalValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap()
    }

    #[test]
    fn presets_are_catalogue_class() {
        for (cfg, nominal_l_per_min) in [
            (ProportionalValveConfig::<f64>::mpye_5_1_8_hf(), 700.0),
            (ProportionalValveConfig::<f64>::mpye_5_m5(), 100.0),
        ] {
            let v = DirectionalValve::new(cfg).unwrap();
            // Nominal flow (ANR) at 6 bar gauge supply, 1 bar drop, full opening.
            let q = v
                .flows_command(10.0, 7.0e5, 1.0e5, 6.0e5, 1.0e5, T_REF)
                .supply_to_a;
            let anr = q / RHO_REF * 1.0e3 * 60.0;
            assert!(rel(anr, nominal_l_per_min) < 0.05, "{anr}");
            let c = cfg.flow.conductance / L_PER_S_BAR;
            assert!((0.3..=3.0).contains(&c) && (0.3..=0.45).contains(&cfg.flow.b));
            assert_eq!(v.spool(0.0), -cfg.x_max);
            assert_eq!(v.spool(10.0), cfg.x_max);
        }
    }

    #[test]
    fn directional_reference_values() {
        let v = hf();
        let cfg = *v.config();
        let (c, leak) = (cfg.flow.conductance, cfg.leak_conductance);
        for &(u, pa, pb, t) in &[
            (7.5, 3.0e5, 2.0e5, 293.15),
            (2.0, 4.0e5, 1.5e5, 300.0),
            (10.0, 5.99e5, 1.02e5, 293.15),
            (5.0, 3.0e5, 3.0e5, 293.15),
            (6.0, 6.5e5, 0.9e5, 293.15), // back flows
        ] {
            let s = ((u - 5.0) / 5.0f64).clamp(-1.0, 1.0);
            let c_pos = leak + c * s.max(0.0);
            let c_neg = leak + c * (-s).max(0.0);
            let f = v.flows_command(u, PS, PE, pa, pb, t);
            let r = |a: f64, b: f64| assert!(rel(a, b) < 1e-12, "{u} {pa} {pb}: {a} {b}");
            r(f.supply_to_a, iso_ref(&cfg.flow, c_pos, PS, pa, t));
            r(f.a_to_exhaust, iso_ref(&cfg.flow, c_neg, pa, PE, t));
            r(f.supply_to_b, iso_ref(&cfg.flow, c_neg, PS, pb, t));
            r(f.b_to_exhaust, iso_ref(&cfg.flow, c_pos, pb, PE, t));
            assert!(rel(f.into_a(), f.inflow_a() - f.outflow_a()) < 1e-12);
            assert!(rel(f.into_b(), f.inflow_b() - f.outflow_b()) < 1e-12);
            assert!(f.inflow_a() >= 0.0 && f.outflow_a() >= 0.0);
        }
        // Back flow (p_a > p_s) is an outflow of A.
        let f = v.flows_command(6.0, PS, PE, 6.5e5, 0.9e5, 293.15);
        assert!(f.supply_to_a < 0.0 && f.outflow_a() > f.a_to_exhaust);
        assert!(f.b_to_exhaust < 0.0 && f.inflow_b() > f.supply_to_b);
    }

    #[test]
    fn directional_neutral_leaks_and_zero_leak_seals() {
        let v = hf();
        let f = v.flows_command(5.0, PS, PE, 3.0e5, 3.0e5, 293.15);
        let leak = v.config().leak_conductance;
        assert!(
            rel(
                f.supply_to_a,
                iso_ref(&v.config().flow, leak, PS, 3e5, 293.15)
            ) < 1e-12
        );
        assert!(f.supply_to_a > 0.0 && f.a_to_exhaust > 0.0);
        let sealed = DirectionalValve::new(ProportionalValveConfig {
            leak_conductance: 0.0,
            ..ProportionalValveConfig::mpye_5_1_8_hf()
        })
        .unwrap();
        let f = sealed.flows_command(5.0, PS, PE, 3.0e5, 3.0e5, 293.15);
        assert_eq!((f.into_a(), f.into_b(), f.from_supply()), (0.0, 0.0, 0.0));
        // X > 0 opens P->A and B->R only.
        let f = sealed.flows_command(8.0, PS, PE, 3.0e5, 3.0e5, 293.15);
        assert!(f.supply_to_a > 0.0 && f.b_to_exhaust > 0.0);
        assert_eq!((f.a_to_exhaust, f.supply_to_b), (0.0, 0.0));
        // X < 0 opens A->R and P->B only.
        let f = sealed.flows_command(1.0, PS, PE, 3.0e5, 3.0e5, 293.15);
        assert!(f.a_to_exhaust > 0.0 && f.supply_to_b > 0.0);
        assert_eq!((f.supply_to_a, f.b_to_exhaust), (0.0, 0.0));
    }

    #[test]
    fn directional_monotone_and_continuous_in_spool() {
        let v = hf();
        let xm = v.config().x_max;
        for &(pa, pb) in &[(3.0e5, 2.0e5), (5.9e5, 1.1e5), (1.013e5, 6.0e5), (4e5, 4e5)] {
            let mut last = (f64::NEG_INFINITY, f64::INFINITY);
            for i in 0..=3000 {
                let x = xm * (-1.5 + 3.0 * i as f64 / 3000.0);
                let f = v.flows(x, PS, PE, pa, pb, 293.15);
                assert!(f.into_a() >= last.0 && f.into_b() <= last.1, "{x}");
                last = (f.into_a(), f.into_b());
            }
            // Into A is non-decreasing in the supply pressure for X > 0 and
            // does not depend on p_b.
            let mut last = f64::NEG_INFINITY;
            for i in 0..=400 {
                let ps = pa.max(pb) + 1.0e3 * i as f64;
                let q = v.flows(0.5 * xm, ps, PE, pa, pb, 293.15).into_a();
                assert!(q >= last);
                last = q;
            }
            assert_eq!(
                v.flows(0.5 * xm, PS, PE, pa, 2.0e5, 293.15).into_a(),
                v.flows(0.5 * xm, PS, PE, pa, 5.0e5, 293.15).into_a()
            );
            for &x0 in &[0.0, xm, -xm] {
                let eps = 1e-13 * xm;
                let (l, r) = (
                    v.flows(x0 - eps, PS, PE, pa, pb, 293.15),
                    v.flows(x0 + eps, PS, PE, pa, pb, 293.15),
                );
                let scale = v.flows(xm, PS, PE, pa, pb, 293.15).supply_to_a.abs();
                assert!((l.into_a() - r.into_a()).abs() <= 1e-9 * scale);
                assert!((l.into_b() - r.into_b()).abs() <= 1e-9 * scale);
            }
        }
    }

    #[test]
    fn directional_saturation_zero_difference_and_nan() {
        let v = hf();
        let n = f64::NAN;
        assert_eq!(v.spool(12.0), v.spool(10.0));
        assert_eq!(v.spool(-3.0), v.spool(0.0));
        assert_eq!(v.spool(n), 0.0);
        assert_eq!(v.spool(f64::INFINITY), v.config().x_max);
        let at = |x| v.flows(x, PS, PE, 3e5, 2e5, 293.15);
        assert_eq!(at(n), at(0.0));
        assert_eq!(at(5.0), at(v.config().x_max));
        let f = v.flows(1e-4, n, PE, 3e5, 2e5, 293.15);
        assert!(f.supply_to_a.is_nan() && f.supply_to_b.is_nan() && !f.b_to_exhaust.is_nan());
        assert!(v.flows(1e-4, PS, PE, n, 2e5, 293.15).into_a().is_nan());
        let f = v.flows(1e-4, PS, PE, 3e5, 2e5, n);
        assert!(f.into_a().is_nan() && f.into_b().is_nan() && f.inflow_a().is_nan());
        // All pressures equal: no flow for any spool.
        for &u in &[0.0, 3.0, 5.0, 10.0] {
            let f = v.flows_command(u, 3e5, 3e5, 3e5, 3e5, 293.15);
            assert_eq!((f.into_a(), f.into_b()), (0.0, 0.0));
        }
    }

    #[test]
    fn directional_inverse_round_trip_in_reachable_range() {
        let v = hf();
        let (u_min, u_max) = (0.0, 10.0);
        for &(pa, pb) in &[
            (3.0e5, 2.0e5),
            (1.2e5, 5.8e5),
            (5.99e5, 1.02e5),
            (2.5e5, 2.5e5),
        ] {
            for t in [260.0, 293.15, 340.0] {
                let qa_lo = v.flows_command(u_min, PS, PE, pa, pb, t).into_a();
                let qa_hi = v.flows_command(u_max, PS, PE, pa, pb, t).into_a();
                let qb_lo = v.flows_command(u_max, PS, PE, pa, pb, t).into_b();
                let qb_hi = v.flows_command(u_min, PS, PE, pa, pb, t).into_b();
                let scale = qa_hi.abs().max(qa_lo.abs());
                for i in 0..=200 {
                    let w = i as f64 / 200.0;
                    let qa = qa_lo + (qa_hi - qa_lo) * w;
                    let inv = v.command_for_flow_a(qa, PS, PE, pa, t);
                    assert!(!inv.saturated, "{pa} {qa}");
                    assert!((u_min..=u_max).contains(&inv.command));
                    let got = v.flows_command(inv.command, PS, PE, pa, pb, t).into_a();
                    assert!((got - qa).abs() <= 1e-9 * scale, "{pa} {qa}: {got}");
                    let qb = qb_lo + (qb_hi - qb_lo) * w;
                    let inv = v.command_for_flow_b(qb, PS, PE, pb, t);
                    assert!(!inv.saturated);
                    let got = v.flows_command(inv.command, PS, PE, pa, pb, t).into_b();
                    assert!((got - qb).abs() <= 1e-9 * scale, "{pb} {qb}: {got}");
                }
                // Beyond the range: saturated at the limit that comes closest.
                let inv = v.command_for_flow_a(2.0 * qa_hi + 1e-3, PS, PE, pa, t);
                assert_eq!((inv.command, inv.saturated), (u_max, true));
                let inv = v.command_for_flow_a(2.0 * qa_lo - 1e-3, PS, PE, pa, t);
                assert_eq!((inv.command, inv.saturated), (u_min, true));
                let inv = v.command_for_flow_b(2.0 * qb_hi + 1e-3, PS, PE, pb, t);
                assert_eq!((inv.command, inv.saturated), (u_min, true));
            }
        }
    }

    #[test]
    fn directional_inverse_is_well_defined_at_degenerate_points() {
        let v = hf();
        let n = f64::NAN;
        // p_a == p_s: the P->A edge cannot push; a positive demand saturates at
        // full P->A opening (the limit as p_a -> p_s-), finite command.
        let inv = v.command_for_flow_a(1e-3, PS, PE, PS, 293.15);
        assert_eq!((inv.command, inv.saturated), (10.0, true));
        // Negative demand at p_a == p_s is still reachable through A->R.
        let q = -1e-3;
        let inv = v.command_for_flow_a(q, PS, PE, PS, 293.15);
        assert!(!inv.saturated && inv.command < 5.0);
        let got = v
            .flows_command(inv.command, PS, PE, PS, 2e5, 293.15)
            .into_a();
        assert!(rel(got, q) < 1e-9);
        // Everything at one pressure: zero demand is exact at neutral, any
        // other demand saturates towards it.
        let inv = v.command_for_flow_a(0.0, 3e5, 3e5, 3e5, 293.15);
        assert_eq!((inv.command, inv.saturated), (5.0, false));
        let inv = v.command_for_flow_a(1e-4, 3e5, 3e5, 3e5, 293.15);
        assert_eq!((inv.command, inv.saturated), (10.0, true));
        let inv = v.command_for_flow_a(-1e-4, 3e5, 3e5, 3e5, 293.15);
        assert_eq!((inv.command, inv.saturated), (0.0, true));
        // Infinite demand saturates; NaN anywhere gives neutral, saturated.
        let inv = v.command_for_flow_a(f64::INFINITY, PS, PE, 3e5, 293.15);
        assert_eq!((inv.command, inv.saturated), (10.0, true));
        for inv in [
            v.command_for_flow_a(n, PS, PE, 3e5, 293.15),
            v.command_for_flow_a(1e-3, n, PE, 3e5, 293.15),
            v.command_for_flow_a(1e-3, PS, PE, n, 293.15),
            v.command_for_flow_b(1e-3, PS, PE, 3e5, n),
            v.command_for_flow_b(1e-3, PS, f64::INFINITY, f64::INFINITY, 293.15),
        ] {
            assert_eq!((inv.command, inv.saturated), (5.0, true));
        }
    }

    #[test]
    fn inverse_respects_a_narrow_command_range() {
        // Command range that does not reach full opening on the negative side.
        let cfg = ProportionalValveConfig {
            u_min: 3.0,
            ..ProportionalValveConfig::<f64>::mpye_5_m5()
        };
        let v = DirectionalValve::new(cfg).unwrap();
        let q_lo = v.flows_command(3.0, PS, PE, 3e5, 3e5, 293.15).into_a();
        let inv = v.command_for_flow_a(q_lo * 1.5, PS, PE, 3e5, 293.15);
        assert_eq!((inv.command, inv.saturated), (3.0, true));
        let inv = v.command_for_flow_a(q_lo * 0.5, PS, PE, 3e5, 293.15);
        assert!(!inv.saturated && inv.command > 3.0 && inv.command < 5.0);
    }

    #[test]
    fn spool_lag_is_exact_stable_and_safe() {
        let v = hf();
        let mut lag = v.spool_lag();
        let tau = v.config().tau;
        let target = v.spool(8.0);
        // Exact exponential: matches the analytic response at every step.
        for k in 1..=10 {
            let x = lag.step(8.0, 1e-3);
            let exact = target * (1.0 - (-(k as f64) * 1e-3 / tau).exp());
            assert!(rel(x, exact) < 1e-12, "{k}: {x} {exact}");
        }
        // One step of 2h equals two steps of h (exactness of the ZOH map).
        let (mut a, mut b) = (lag, lag);
        a.step(2.0, 4e-3);
        b.step(2.0, 2e-3);
        b.step(2.0, 2e-3);
        assert!(rel(a.position(), b.position()) < 1e-12);
        // Any dt > 0 is stable: huge steps land on the target, never beyond.
        let mut c = lag;
        assert_eq!(c.step(0.0, 1e9), v.spool(0.0));
        assert_eq!(c.step(10.0, f64::INFINITY), v.spool(10.0));
        // At the end of the travel, a tiny step towards a target just inside
        // it: `target + (x - target) * 1` rounds one ulp past the end
        // (0.0010000000000000002 for the 1 mm travel) unless kept on the
        // segment from the position to the target.
        let end = c.position();
        let inward = c.step(0.003357381540876337, 5e-324);
        assert!(
            inward <= end && inward >= v.spool(0.003357381540876337),
            "{inward}"
        );
        // dt <= 0 or NaN holds; NaN command drives towards neutral.
        let x = c.position();
        assert_eq!(c.step(3.0, 0.0), x);
        assert_eq!(c.step(3.0, -1.0), x);
        assert_eq!(c.step(3.0, f64::NAN), x);
        let before = c.position();
        let after = c.step(f64::NAN, tau);
        assert!(rel(after, before * (-1.0f64).exp()) < 1e-12);
        // tau = 0 follows at once; saturated command.
        let mut d = DirectionalValve::new(ProportionalValveConfig {
            tau: 0.0,
            ..ProportionalValveConfig::mpye_5_1_8_hf()
        })
        .unwrap()
        .spool_lag();
        assert_eq!(d.step(42.0, 1e-6), v.spool(10.0));
        d.reset(f64::NAN);
        assert_eq!(d.position(), 0.0);
        // Retuning keeps the position.
        let mut e = lag;
        let x = e.position();
        e.retune(&ProportionalValveConfig::mpye_5_m5()).unwrap();
        assert_eq!(e.position(), x);
        let bad = ProportionalValveConfig {
            tau: -1.0,
            ..ProportionalValveConfig::mpye_5_m5()
        };
        assert_eq!(e.retune(&bad).unwrap_err().field, "tau");
    }

    #[test]
    fn proportional_config_validation_names_fields() {
        let ok = ProportionalValveConfig::<f64>::mpye_5_1_8_hf();
        let e = |c: ProportionalValveConfig<f64>| DirectionalValve::new(c).unwrap_err();
        let mut flow = ok.flow;
        flow.b = 1.5;
        assert_eq!(
            e(ProportionalValveConfig { flow, ..ok }),
            ConfigError::new("flow.b", ErrorKind::OutOfRange)
        );
        flow = ok.flow;
        flow.conductance = -1.0;
        assert_eq!(
            e(ProportionalValveConfig { flow, ..ok }).field,
            "flow.conductance"
        );
        flow = ok.flow;
        flow.laminar_ratio = 0.2;
        assert_eq!(
            e(ProportionalValveConfig { flow, ..ok }).field,
            "flow.laminar_ratio"
        );
        assert_eq!(
            e(ProportionalValveConfig {
                leak_conductance: -1e-10,
                ..ok
            }),
            ConfigError::new("leak_conductance", ErrorKind::Negative)
        );
        assert_eq!(e(ProportionalValveConfig { k_v: 0.0, ..ok }).field, "k_v");
        assert_eq!(
            e(ProportionalValveConfig { u_min: 11.0, ..ok }),
            ConfigError::new("u_min", ErrorKind::BoundsReversed)
        );
        assert_eq!(
            e(ProportionalValveConfig {
                u_max: f64::NAN,
                ..ok
            })
            .field,
            "u_max"
        );
        assert_eq!(
            e(ProportionalValveConfig {
                u_neutral: 10.5,
                ..ok
            }),
            ConfigError::new("u_neutral", ErrorKind::OutOfRange)
        );
        assert_eq!(
            e(ProportionalValveConfig { x_max: 0.0, ..ok }).field,
            "x_max"
        );
        assert_eq!(e(ProportionalValveConfig { tau: -1e-3, ..ok }).field, "tau");
        assert!(ChamberValve::new(ProportionalValveConfig { k_v: -1.0, ..ok }).is_err());
    }

    // --- single-chamber valve ---------------------------------------------

    #[test]
    fn chamber_valve_reference_sign_and_inverse() {
        let v = ChamberValve::new(ProportionalValveConfig::<f64>::mpye_5_1_8_hf()).unwrap();
        let cfg = *v.config();
        let (c, leak) = (cfg.flow.conductance, cfg.leak_conductance);
        for &(u, p) in &[(7.0, 3e5), (1.5, 4e5), (5.0, 2e5), (10.0, 5.995e5)] {
            let s = ((u - 5.0) / 5.0f64).clamp(-1.0, 1.0);
            let f = v.flow_command(u, PS, PE, p, 293.15);
            let want_in = iso_ref(&cfg.flow, leak + c * s.max(0.0), PS, p, 293.15);
            let want_out = iso_ref(&cfg.flow, leak + c * (-s).max(0.0), p, PE, 293.15);
            assert!(rel(f.supply_to_chamber, want_in) < 1e-12);
            assert!(rel(f.chamber_to_exhaust, want_out) < 1e-12);
            assert!(rel(f.net(), f.inflow() - f.outflow()) < 1e-12);
        }
        // Meter-in for X > 0, meter-out for X < 0.
        assert!(v.flow_command(8.0, PS, PE, 3e5, 293.15).net() > 0.0);
        assert!(v.flow_command(2.0, PS, PE, 3e5, 293.15).net() < 0.0);
        // Round trip over the reachable range at several chamber pressures.
        for &p in &[1.1e5, 2e5, 3.5e5, 5.9e5, 5.999e5] {
            let lo = v.flow_command(0.0, PS, PE, p, 300.0).net();
            let hi = v.flow_command(10.0, PS, PE, p, 300.0).net();
            for i in 0..=100 {
                let q = lo + (hi - lo) * i as f64 / 100.0;
                let inv = v.command_for_flow(q, PS, PE, p, 300.0);
                assert!(!inv.saturated);
                let got = v.flow_command(inv.command, PS, PE, p, 300.0).net();
                assert!(
                    (got - q).abs() <= 1e-9 * hi.abs().max(lo.abs()),
                    "{p} {q} {got}"
                );
            }
            let inv = v.command_for_flow(hi + 0.01 * hi.abs() + 1e-9, PS, PE, p, 300.0);
            assert_eq!((inv.command, inv.saturated), (10.0, true));
        }
        let inv = v.command_for_flow(f64::NAN, PS, PE, 3e5, 300.0);
        assert_eq!((inv.command, inv.saturated), (5.0, true));
        // p == p_e: a negative demand cannot be met through the exhaust edge.
        let inv = v.command_for_flow(-1e-4, PS, PE, PE, 300.0);
        assert_eq!((inv.command, inv.saturated), (0.0, true));
        let f = v.flow(f64::NAN, PS, PE, 3e5, 300.0);
        assert_eq!(f, v.flow(0.0, PS, PE, 3e5, 300.0));
        let mut lag = v.spool_lag();
        assert!(lag.step(10.0, 1e-3) > 0.0);
    }

    // --- PWM valve ---------------------------------------------------------

    fn pwm() -> PwmValve<f64> {
        PwmValve::new(PwmValveConfig::seed_001()).unwrap()
    }

    #[test]
    fn pwm_conductance_is_linear_and_clamped() {
        let v = pwm();
        let (k1, k0) = (v.config().k_c1, v.config().k_c0);
        assert!(rel(k1, 0.57055 * L_PER_S_BAR) < 1e-12);
        assert!(rel(k0, 0.03785 * L_PER_S_BAR) < 1e-12);
        assert!(rel(v.dead_duty(), 0.03785 / 0.57055) < 1e-12);
        for i in 0..=100 {
            let u = i as f64 / 100.0;
            assert!(rel(v.conductance(u), (k1 * u - k0).max(0.0)) < 1e-12 || u < v.dead_duty());
        }
        assert_eq!(v.conductance(0.5 * v.dead_duty()), 0.0);
        assert_eq!(v.conductance(-1.0), 0.0);
        assert_eq!(v.conductance(f64::NAN), 0.0);
        assert_eq!(v.conductance(7.0), v.conductance(1.0));
    }

    #[test]
    fn pwm_flows_follow_seed_001_eq_4() {
        let v = pwm();
        let cfg = v.config();
        let iso = Iso6358Config {
            conductance: 0.0,
            b: cfg.b,
            m: cfg.m,
            laminar_ratio: cfg.laminar_ratio,
            t_ref: cfg.t_ref,
            rho_ref: cfg.rho_ref,
        };
        let p_reg = 3.0e5;
        for &(u, p, t) in &[
            (0.5, 1.2e5, 293.15),
            (0.9, 2.5e5, 300.0),
            (0.3, 2.999e5, 293.15),
        ] {
            let c = cfg.k_c1 * u - cfg.k_c0;
            assert!(rel(v.charge_flow(u, p_reg, p, t), iso_ref(&iso, c, p_reg, p, t)) < 1e-12);
            assert!(rel(v.exhaust_flow(u, p, PE, t), iso_ref(&iso, c, p, PE, t)) < 1e-12);
        }
        assert_eq!(v.charge_flow(1.0, p_reg, p_reg, 293.15), 0.0);
        assert!(v.charge_flow(1.0, p_reg, 3.5e5, 293.15) < 0.0);
        assert!(v.exhaust_flow(1.0, 0.9e5, PE, 293.15) < 0.0);
        assert_eq!(v.charge_flow(f64::NAN, p_reg, 1e5, 293.15), 0.0);
        assert!(v.charge_flow(0.5, f64::NAN, 1e5, 293.15).is_nan());
        assert!(v.exhaust_flow(0.5, 2e5, PE, f64::NAN).is_nan());
        // Antisymmetric when up- and downstream swap; choked charging does not
        // depend on the chamber pressure; zero at equal pressures.
        for &(a, b) in &[(3e5, 1.2e5), (3e5, 2.99e5), (2e5, 1.9999e5)] {
            assert_eq!(
                v.charge_flow(0.7, a, b, 293.15),
                -v.charge_flow(0.7, b, a, 293.15)
            );
        }
        let q_choked = v.charge_flow(0.7, p_reg, 0.0, 293.15);
        for i in 0..=20 {
            let p = p_reg * cfg.b * i as f64 / 20.0;
            assert_eq!(v.charge_flow(0.7, p_reg, p, 293.15), q_choked);
        }
        assert_eq!(v.exhaust_flow(0.7, PE, PE, 293.15), 0.0);
        // Monotone in duty and in upstream pressure.
        let mut last = -1.0;
        for i in 0..=100 {
            let q = v.charge_flow(i as f64 / 100.0, p_reg, 1.5e5, 293.15);
            assert!(q >= last);
            last = q;
        }
        let mut last = -1.0;
        for i in 0..=400 {
            let q = v.charge_flow(0.8, 1.5e5 + 1.0e3 * i as f64, 1.5e5, 293.15);
            assert!(q >= last);
            last = q;
        }
        assert!(last > 0.0);
    }

    #[test]
    fn pwm_inverse_round_trip_and_saturation() {
        let v = pwm();
        let p_reg = 3.0e5;
        for &p in &[1.1e5, 2.0e5, 2.95e5, 2.9995e5] {
            let q_max = v.charge_flow(1.0, p_reg, p, 293.15);
            let e_max = v.exhaust_flow(1.0, p, PE, 293.15);
            for i in 1..=100 {
                let q = q_max * i as f64 / 100.0;
                let inv = v.duty_for_charge(q, p_reg, p, 293.15);
                assert!(!inv.saturated && inv.command >= v.dead_duty() && inv.command <= 1.0);
                let got = v.charge_flow(inv.command, p_reg, p, 293.15);
                assert!(rel(got, q) < 1e-9, "{p} {q} {got}");
                let q = e_max * i as f64 / 100.0;
                let inv = v.duty_for_exhaust(q, p, PE, 293.15);
                assert!(!inv.saturated);
                assert!(rel(v.exhaust_flow(inv.command, p, PE, 293.15), q) < 1e-9);
            }
            let inv = v.duty_for_charge(1.5 * q_max, p_reg, p, 293.15);
            assert_eq!((inv.command, inv.saturated), (1.0, true));
            let inv = v.duty_for_charge(-q_max, p_reg, p, 293.15);
            assert_eq!((inv.command, inv.saturated), (0.0, true));
        }
        let ok = |inv: InverseCommand<f64>, u: f64, s: bool| {
            assert_eq!((inv.command, inv.saturated), (u, s));
        };
        ok(v.duty_for_charge(0.0, p_reg, 2e5, 293.15), 0.0, false);
        // No pressure difference: well defined, saturated.
        ok(v.duty_for_charge(1e-4, p_reg, p_reg, 293.15), 1.0, true);
        ok(v.duty_for_charge(-1e-4, p_reg, p_reg, 293.15), 0.0, true);
        ok(v.duty_for_exhaust(1e-4, PE, PE, 293.15), 1.0, true);
        // NaN: closed, saturated.
        ok(v.duty_for_charge(f64::NAN, p_reg, 2e5, 293.15), 0.0, true);
        ok(v.duty_for_exhaust(1e-4, f64::NAN, PE, 293.15), 0.0, true);
        ok(
            v.duty_for_charge(f64::INFINITY, p_reg, 2e5, 293.15),
            1.0,
            true,
        );
        // Back flow through the charging valve is reachable when p > p_reg.
        let q = v.charge_flow(0.6, p_reg, 3.5e5, 293.15);
        let inv = v.duty_for_charge(q, p_reg, 3.5e5, 293.15);
        assert!(!inv.saturated && (inv.command - 0.6).abs() < 1e-12);
    }

    #[test]
    fn pwm_units_and_validation() {
        let c = PwmValveConfig::with_coefficients_l_per_s_bar(0.57f64, 0.04, 0.3);
        assert!(rel(c.k_c1, 0.57e-8) < 1e-12 && rel(c.k_c0, 0.04e-8) < 1e-12);
        assert_eq!(c.t_ref, T_REF);
        let e = |c: PwmValveConfig<f64>| PwmValve::new(c).unwrap_err();
        assert_eq!(e(PwmValveConfig { k_c1: 0.0, ..c }).field, "k_c1");
        assert_eq!(e(PwmValveConfig { k_c0: -1e-9, ..c }).field, "k_c0");
        assert_eq!(
            e(PwmValveConfig { k_c0: 1e-8, ..c }),
            ConfigError::new("k_c0", ErrorKind::NotInvertible)
        );
        assert_eq!(e(PwmValveConfig { b: 0.0, ..c }).field, "b");
        assert_eq!(e(PwmValveConfig { m: -1.0, ..c }).field, "m");
        assert_eq!(
            e(PwmValveConfig {
                laminar_ratio: 0.1,
                ..c
            })
            .field,
            "laminar_ratio"
        );
        assert_eq!(
            e(PwmValveConfig {
                t_ref: f64::NAN,
                ..c
            })
            .field,
            "t_ref"
        );
        assert_eq!(e(PwmValveConfig { rho_ref: 0.0, ..c }).field, "rho_ref");
    }

    // --- f32 vs f64 ----------------------------------------------------------

    #[test]
    fn valves_f32_agree_with_f64() {
        let v32 = DirectionalValve::new(ProportionalValveConfig::<f32>::mpye_5_1_8_hf()).unwrap();
        let c = v32.config();
        let widen = |f: Iso6358Config<f32>| Iso6358Config {
            conductance: f.conductance as f64,
            b: f.b as f64,
            m: f.m as f64,
            laminar_ratio: f.laminar_ratio as f64,
            t_ref: f.t_ref as f64,
            rho_ref: f.rho_ref as f64,
        };
        let v64 = DirectionalValve::new(ProportionalValveConfig {
            flow: widen(c.flow),
            leak_conductance: c.leak_conductance as f64,
            k_v: c.k_v as f64,
            u_neutral: c.u_neutral as f64,
            u_min: c.u_min as f64,
            u_max: c.u_max as f64,
            x_max: c.x_max as f64,
            tau: c.tau as f64,
        })
        .unwrap();
        let mut worst = 0.0f64;
        for iu in 0..=40 {
            for ip in 0..=50 {
                let u = 0.25f32 * iu as f32;
                let pa = 1.1e5f32 + 9.5e3 * ip as f32;
                let pb = 5.9e5f32 - 9.5e3 * ip as f32;
                let f32_ = v32.flows_command(u, 6e5, 1.013e5, pa, pb, 293.15);
                let f64_ = v64.flows_command(
                    u as f64,
                    6e5,
                    1.013e5f32 as f64,
                    pa as f64,
                    pb as f64,
                    293.15f32 as f64,
                );
                for (a, b) in [
                    (f32_.supply_to_a, f64_.supply_to_a),
                    (f32_.a_to_exhaust, f64_.a_to_exhaust),
                    (f32_.supply_to_b, f64_.supply_to_b),
                    (f32_.b_to_exhaust, f64_.b_to_exhaust),
                ] {
                    worst = worst.max(rel(a as f64, b));
                }
                // Inverse: the command agrees, scaled by the command range.
                let q = f64_.into_a();
                let i32_ = v32.command_for_flow_a(q as f32, 6e5, 1.013e5, pa, 293.15);
                let i64_ =
                    v64.command_for_flow_a(q, 6e5, 1.013e5f32 as f64, pa as f64, 293.15f32 as f64);
                assert!(
                    (i32_.command as f64 - i64_.command).abs() < 1e-4,
                    "{u} {pa}"
                );
            }
        }
        assert!(worst < 1e-5, "{worst}");
        let p32 = PwmValve::new(PwmValveConfig::<f32>::seed_001()).unwrap();
        let c = p32.config();
        let p64 = PwmValve::new(PwmValveConfig {
            k_c1: c.k_c1 as f64,
            k_c0: c.k_c0 as f64,
            b: c.b as f64,
            m: c.m as f64,
            laminar_ratio: c.laminar_ratio as f64,
            t_ref: c.t_ref as f64,
            rho_ref: c.rho_ref as f64,
        })
        .unwrap();
        let mut worst = 0.0f64;
        for iu in 1..=20 {
            for ip in 0..=50 {
                let u = 0.05f32 * iu as f32;
                let p = 1.05e5f32 + 3.9e3 * ip as f32;
                let a = p32.charge_flow(u, 3e5, p, 293.15) as f64;
                let b = p64.charge_flow(u as f64, 3e5, p as f64, 293.15f32 as f64);
                if b != 0.0 {
                    worst = worst.max(rel(a, b));
                }
            }
        }
        assert!(worst < 1e-5, "{worst}");
    }

    // --- property tests ----------------------------------------------------

    fn p() -> impl Strategy<Value = f64> {
        prop_oneof![
            -1.0e6..1.0e7f64,
            0.5e5..7.0e5f64,
            Just(1.013e5),
            Just(6.0e5)
        ]
    }

    proptest! {
        #[test]
        fn prop_directional_never_non_finite(
            x in -5e-3..5e-3f64, u in -100.0..100.0f64, ps in p(), pe in p(), pa in p(),
            pb in p(), t in -100.0..2000.0f64, q in -1.0..1.0f64,
        ) {
            let v = hf();
            let f = v.flows(x, ps, pe, pa, pb, t);
            for y in [f.supply_to_a, f.a_to_exhaust, f.supply_to_b, f.b_to_exhaust,
                      f.inflow_a(), f.outflow_b()] {
                prop_assert!(y.is_finite());
            }
            prop_assert!(f.inflow_a() >= 0.0 && f.outflow_a() >= 0.0);
            prop_assert!(v.flows_command(u, ps, pe, pa, pb, t).into_b().is_finite());
            for inv in [v.command_for_flow_a(q, ps, pe, pa, t),
                        v.command_for_flow_b(q, ps, pe, pb, t)] {
                prop_assert!(inv.command.is_finite());
                prop_assert!((0.0..=10.0).contains(&inv.command));
            }
            let inv = v.command_for_flow_a(q, ps, pe, pa, t);
            if !inv.saturated {
                let got = v.flows_command(inv.command, ps, pe, pa, pb, t).into_a();
                let scale = v.flows_command(10.0, ps, pe, pa, pb, t).into_a().abs()
                    .max(v.flows_command(0.0, ps, pe, pa, pb, t).into_a().abs());
                prop_assert!((got - q).abs() <= 1e-9 * scale.max(q.abs()));
            }
            let v32 = DirectionalValve::new(ProportionalValveConfig::<f32>::mpye_5_m5()).unwrap();
            let f = v32.flows(x as f32, ps as f32, pe as f32, pa as f32, pb as f32, t as f32);
            prop_assert!(f.into_a().is_finite() && f.into_b().is_finite());
            let inv = v32.command_for_flow_b(q as f32, ps as f32, pe as f32, pb as f32, t as f32);
            prop_assert!(inv.command.is_finite() && (0.0..=10.0).contains(&inv.command));
        }

        #[test]
        fn prop_chamber_pwm_lag_never_non_finite(
            x in -5e-3..5e-3f64, u in -2.0..3.0f64, ps in p(), pe in p(), pc in p(),
            t in -100.0..2000.0f64, q in -1.0..1.0f64, dt in -1.0..10.0f64,
        ) {
            let v = ChamberValve::new(ProportionalValveConfig::<f64>::mpye_5_m5()).unwrap();
            let f = v.flow(x, ps, pe, pc, t);
            prop_assert!(f.net().is_finite() && f.inflow() >= 0.0 && f.outflow() >= 0.0);
            let inv = v.command_for_flow(q, ps, pe, pc, t);
            prop_assert!((0.0..=10.0).contains(&inv.command));
            let w = pwm();
            prop_assert!(w.charge_flow(u, ps, pc, t).is_finite());
            prop_assert!(w.exhaust_flow(u, pc, pe, t).is_finite());
            let inv = w.duty_for_charge(q, ps, pc, t);
            prop_assert!((0.0..=1.0).contains(&inv.command));
            if !inv.saturated && q != 0.0 {
                prop_assert!(rel(w.charge_flow(inv.command, ps, pc, t), q) < 1e-9);
            }
            let inv = w.duty_for_exhaust(q, pc, pe, t);
            prop_assert!((0.0..=1.0).contains(&inv.command));
            if !inv.saturated && q != 0.0 {
                prop_assert!(rel(w.exhaust_flow(inv.command, pc, pe, t), q) < 1e-9);
            }
            let mut lag = v.spool_lag();
            lag.step(u * 5.0, dt);
            let y = lag.step(u * 5.0 + 2.0, dt * 1e-3);
            prop_assert!(y.is_finite() && y.abs() <= v.config().x_max);
        }
    }
}
