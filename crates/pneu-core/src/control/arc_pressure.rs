//! Adaptive robust (ARC) pressure controller for one chamber of a cylinder
//! driven through its own single-chamber proportional valve (SYNC
//! section III-A: chamber B is held near a pressure trajectory `p_bd(t)`,
//! 0.2 MPa in the paper, while chamber A does the motion control). SYNC
//! defers the design to its ref. \[12\]; the law here is derived in the style
//! of its section III-B. Written for chamber B; chamber A (config
//! [`Chamber::A`]) is the same law with `V_a`, `V_a'`, `p_a`.
//!
//! Model (SYNC eq. 4): `p_b' = (R T_s / V_b) q_mb - alpha p_b V_b' / V_b + d_pb0 + d_pb~(t)`
//! with `V_b' = -A_b x'` ([`Cylinder::volume_rate_b`]). With `z = p_b - p_bd`:
//!
//! ```text
//! q_mbd   = q_mbda + q_mbds1 + q_mbds2                              [kg/s]
//! q_mbda  = (alpha p_b V_b' + V_b p_bd' - V_b d_pb0^) / (R T_s)      model compensation
//! q_mbds1 = -k z V_b / (R T_s)                                      linear feedback
//! q_mbds2 = -(h^2 / (4 eps)) z V_b / (R T_s)                        smooth robust term
//! d_pb0^' = Proj(Gamma z)  into [d_min, d_max]                      adaptation
//! ```
//!
//! `h` [Pa/s] bounds `|-d_pb0~ + d_pb~|`; then
//! `z(t)^2 <= z(0)^2 e^(-2 k t) + (eps / k) (1 - e^(-2 k t))` whatever the
//! adaptation does, and `z -> 0` for a constant disturbance. The virtual flow
//! is divided by the flow coefficient `C_q^`
//! ([`ArcPressure::set_flow_coefficient`]), split by its sign into inflow or
//! outflow with the valve's leakage accounted for
//! ([`ValveCommand::q_m_closed`]) and inverted by
//! [`ChamberValve::command_for_flow`]; a command correction (e.g. a
//! synchronisation term) is added by [`ArcPressure::update_with_correction`]
//! before the actuator limits.
//!
//! Per tick the estimate is updated first (explicit Euler of
//! [`crate::adapt::Projection::update`]) and used in `q_mbda`; with
//! `freeze_adaptation_on_saturation` it is not adapted after a saturated
//! command.
//!
//! Derivation (the ARC conditions, the Lyapunov argument, the leak-aware
//! split, what the tests measure): docs/derivations.md, section
//! "SYNC: ARC pressure controller".
//!
//! # Faults
//!
//! See [`crate::control::fault`]. A tick is bad (nothing updated; last
//! command held, then [`ArcPressureConfig::safe_command`] once latched) when
//! `dt` is not finite and positive, a used measurement is not finite or out
//! of range ([`MeasurementLimits`]: position outside the stroke plus a
//! margin, `|v| > v_max`, chamber or supply pressure not in `(0, p_max]`;
//! the other chamber's pressure is not used and not checked), or the
//! reference pressure is not in `(0, p_max]` or its rate beyond
//! `p_rate_max`, or the command correction is not finite (a finite one is
//! clamped to `+-(u_max - u_min)`, which changes no command).
//!
//! Units: Pa absolute, Pa/s, m, m/s, m^3, m^3/s, kg/s, V (valve command), s.

use crate::adapt::{Projection, ProjectionConfig};
use crate::chamber::{Cylinder, CylinderConfig, PolytropicConfig};
use crate::control::entry::CorrectedLaw;
use crate::control::fault::{period_ok, FaultConfig, FaultFlags, FaultGuard, Guarded};
use crate::error::{check_clauses, check_fields, finite, Checks, ConfigError, InSection};
use crate::num::{clamp_or, Real};
use crate::valve::{ChamberDrives, ChamberFlow, ChamberValve, ProportionalValveConfig};

// ---------------------------------------------------------------------------
// Types shared with the motion controller
// ---------------------------------------------------------------------------

/// Which chamber of the cylinder a controller acts on.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Chamber {
    /// Chamber A: volume `A (x + dead)`, pressure pushes +x.
    A,
    /// Chamber B: volume `A (L - x + dead)` (SYNC: the pressure-controlled
    /// counter chamber).
    #[default]
    B,
}

/// The measurements of one cylinder, shared by the motion and the pressure
/// controller (SYNC Fig. 1: position and velocity transducer, pressure
/// transducers on both chambers and the supply). Each controller checks only
/// the fields it uses.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CylinderMeasurement<T> {
    /// Piston position x \[m\], 0 at the chamber-A end.
    pub x: T,
    /// Piston velocity x' [m/s].
    pub v: T,
    /// Chamber-A pressure [Pa abs].
    pub p_a: T,
    /// Chamber-B pressure [Pa abs].
    pub p_b: T,
    /// Supply pressure [Pa abs].
    pub p_s: T,
}

/// A pressure trajectory sample: the desired pressure and its rate.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PressureReference<T> {
    /// Desired pressure [Pa abs].
    pub p: T,
    /// Its time derivative [Pa/s].
    pub rate: T,
}

impl<T: Real> PressureReference<T> {
    /// A constant absolute pressure `p` [Pa abs] (zero rate).
    pub fn constant(p: T) -> Self {
        Self { p, rate: T::zero() }
    }

    /// A constant gauge pressure `p_gauge` \[Pa\] over the atmosphere `p_atm`
    /// [Pa abs]; SYNC's 0.2 MPa counter pressure is
    /// `constant_gauge(2e5, P_ATM)` (the paper does not say gauge or
    /// absolute; Festo practice, and docs/parameters.md, is gauge).
    pub fn constant_gauge(p_gauge: T, p_atm: T) -> Self {
        Self::constant(p_gauge + p_atm)
    }
}

/// A scalar adaptation law `theta^' = Proj(gamma tau)` with bounds
/// (SYNC eq. 20, 31), run by [`crate::adapt::Projection`].
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarAdaptationConfig<T> {
    /// False: the estimate stays at `initial` (adaptation off).
    pub enabled: bool,
    /// Adaptation rate `Gamma` > 0 (units of theta^2 per unit of tau and s);
    /// validated also when disabled.
    pub gamma: T,
    /// Lower bound of the estimate, finite.
    pub min: T,
    /// Upper bound, finite, `>= min`.
    pub max: T,
    /// Initial estimate, finite (clamped into the bounds).
    pub initial: T,
}

impl<T: Real> ScalarAdaptationConfig<T> {
    /// An enabled law of rate `gamma` with the estimate in `[-bound, bound]`,
    /// starting at zero.
    pub fn symmetric(gamma: T, bound: T) -> Self {
        Self {
            enabled: true,
            gamma,
            min: -bound,
            max: bound,
            initial: T::zero(),
        }
    }

    /// Checks every field (`"gamma"`, `"min"`, `"max"`, `"initial"`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: gamma; bounds: min..max; finite: initial);
        Ok(())
    }

    /// The adaptation law of a config that has passed `validate` (its
    /// owner's `validate` checks it as one of its sections); the error is
    /// [`Projection::new`]'s.
    pub(crate) fn projection(&self) -> Result<Projection<T, 1>, ConfigError> {
        Projection::new(self.projection_config())
    }

    pub(crate) fn projection_config(&self) -> ProjectionConfig<T, 1> {
        ProjectionConfig::diagonal([self.gamma], [self.min], [self.max], [self.initial])
    }
}

/// Plausibility limits of the measurements; a sample outside them is a bad
/// tick (see [`crate::control::fault`]).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementLimits<T> {
    /// Margin beyond both ends of the stroke \[m\], >= 0: positions in
    /// `[-margin, L + margin]` are accepted.
    pub position_margin: T,
    /// Largest plausible speed |x'| [m/s], > 0.
    pub v_max: T,
    /// Largest plausible pressure [Pa abs], > 0; pressures must be in
    /// `(0, p_max]`.
    pub p_max: T,
    /// Largest accepted reference acceleration |x_d''| [m/s^2], > 0.
    pub a_max: T,
    /// Largest accepted reference jerk |x_d'''| [m/s^3], > 0.
    pub j_max: T,
    /// Largest accepted pressure-reference rate |p_d'| [Pa/s], > 0.
    pub p_rate_max: T,
}

impl<T: Real> MeasurementLimits<T> {
    /// 20 mm margin, 5 m/s, 1.2 MPa abs (a 0.5-0.6 MPa gauge supply with a
    /// transducer range to 1 MPa gauge); references up to 100 m/s^2,
    /// 1e5 m/s^3 and 1e8 Pa/s (far beyond what a pneumatic cylinder follows).
    pub fn sync_paper() -> Self {
        Self {
            position_margin: T::of(0.02),
            v_max: T::of(5.0),
            p_max: T::of(1.2e6),
            a_max: T::of(100.0),
            j_max: T::of(1.0e5),
            p_rate_max: T::of(1.0e8),
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self;
            non_negative: position_margin;
            positive: v_max, p_max, a_max, j_max, p_rate_max;
        );
        Ok(())
    }

    /// True if a pressure reference is plausible: pressure in `(0, p_max]`,
    /// `|rate| <= p_rate_max`.
    #[inline]
    pub(crate) fn pressure_reference_ok(&self, r: &PressureReference<T>) -> bool {
        self.pressure_ok(r.p) && r.rate.abs() <= self.p_rate_max
    }

    /// True if `p` is a plausible pressure (finite, in `(0, p_max]`).
    #[inline]
    pub(crate) fn pressure_ok(&self, p: T) -> bool {
        p > T::zero() && p <= self.p_max
    }

    /// True if position and velocity are plausible for a stroke `stroke`.
    #[inline]
    pub(crate) fn motion_ok(&self, x: T, v: T, stroke: T) -> bool {
        x >= -self.position_margin && x <= stroke + self.position_margin && v.abs() <= self.v_max
    }
}

/// Which actuator limit the valve command sits on (for the anti-windup of
/// an outer loop that adds a correction, e.g. SYNC's synchronisation).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Saturation {
    /// Inside the limits.
    #[default]
    None,
    /// At `u_min`, and more negative was asked for.
    Low,
    /// At `u_max`, and more positive was asked for.
    High,
}

/// The output of an ARC controller's commands-only tick
/// (`update_commands_with_correction`): the command and flags, as every
/// controller's `update_commands` returns them, and the limit the law's
/// command sits on (for an outer loop's anti-windup).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcCommand<T> {
    /// Valve command \[V\] and fault flags.
    pub guarded: Guarded<T, 1>,
    /// Limit the law's command sits on (`None` on a bad tick).
    pub saturation: Saturation,
}

/// Step 4 of the law: from the desired virtual flow to the valve command.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ValveCommand<T> {
    /// Virtual flow of the closed (neutral) valve, `alpha_in in0 -
    /// alpha_out out0` from its leakage, at unit flow coefficient [kg/s].
    pub q_m_closed: T,
    /// Net mass flow asked of the nominal valve model [kg/s]: the
    /// leak-aware split of `q_md / C_q^` (without leakage `q_md / (C_q^
    /// alpha_in)` for `q_md >= 0`, `q_md / (C_q^ alpha_out)` otherwise).
    pub q_net: T,
    /// Command of the valve's inverse map [`ChamberValve::command_for_flow`]
    /// \[V\], inside `[u_min, u_max]`.
    pub inverse: T,
    /// The inverse could not meet the demand (out of reach at the present
    /// pressures).
    pub inverse_saturated: bool,
    /// Additive command correction of this tick \[V\] (0 for `update`).
    pub correction: T,
    /// `inverse + correction` before the limits \[V\].
    pub pre_saturation: T,
    /// `pre_saturation` clipped to `[u_min, u_max]` \[V\]: the law's command
    /// (before the fault guard's hold/ramp).
    pub command: T,
    /// Limit reached: the clip acted, or the inverse saturated at that limit
    /// and the correction did not move the command off it.
    pub saturation: Saturation,
}

/// SYNC step 4 for one chamber valve: the net flow that gives the
/// virtual flow `q_m` (divided by the flow coefficient `c_q` > 0), the valve
/// inverse, and the additive `correction` before the limits. `drives` are
/// the valve's drives at the supply, exhaust and chamber pressures of the
/// tick (`ChamberValve::drives_at`: the controllers evaluate the flow law
/// once per tick and share it between `closed` and this inverse), `alpha =
/// [alpha_in, alpha_out, 1/alpha_in, 1/alpha_out]`, `closed` the valve's
/// flows at the neutral spool and these pressures.
///
/// Leak-aware split (docs/derivations.md, section "SYNC: ARC pressure
/// controller"): with the closed valve's inflow `in0` and
/// outflow `out0` (leakage) and `q_m0 = alpha_in in0 - alpha_out out0`,
/// opening towards the supply raises only the inflow and opening towards the
/// exhaust only the outflow, so `q_m >= q_m0` needs the net flow
/// `(q_m + alpha_out out0) / alpha_in - out0` and `q_m < q_m0` the net flow
/// `in0 - (alpha_in in0 - q_m) / alpha_out`. Without leakage this is the
/// plain split `q_m / alpha_in`, `q_m / alpha_out`; the map is continuous
/// and increasing.
#[inline]
pub(crate) fn invert_virtual_flow_with<T: Real>(
    valve: &ChamberValve<T>,
    q_m: T,
    alpha: [T; 4],
    c_q: T,
    closed: &ChamberFlow<T>,
    drives: &ChamberDrives<T>,
    correction: T,
) -> ValveCommand<T> {
    let vc = valve.config();
    let [a_in, a_out, inv_a_in, inv_a_out] = alpha;
    let q_model = q_m / c_q;
    let (in0, out0) = (closed.inflow(), closed.outflow());
    let q_m_closed = a_in * in0 - a_out * out0;
    let q_net = if q_model >= q_m_closed {
        (q_model + a_out * out0) * inv_a_in - out0
    } else {
        in0 - (a_in * in0 - q_model) * inv_a_out
    };
    let inv = valve.command_for_flow_with(q_net, drives);
    let pre = inv.command + correction;
    let command = clamp_or(pre, vc.u_min, vc.u_max, vc.u_neutral);
    let saturation = if command >= vc.u_max
        && (pre > vc.u_max || (inv.saturated && inv.command >= vc.u_max))
    {
        Saturation::High
    } else if command <= vc.u_min && (pre < vc.u_min || (inv.saturated && inv.command <= vc.u_min))
    {
        Saturation::Low
    } else {
        Saturation::None
    };
    ValveCommand {
        q_m_closed,
        q_net,
        inverse: inv.command,
        inverse_saturated: inv.saturated,
        correction,
        pre_saturation: pre,
        command,
        saturation,
    }
}

// ---------------------------------------------------------------------------
// ARC pressure controller
// ---------------------------------------------------------------------------

/// Gains of the ARC pressure law (module docs).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcPressureGains<T> {
    /// Linear feedback gain k [1/s], > 0: the guaranteed decay rate of `z`.
    pub k: T,
    /// Bound h on the lumped uncertainty `|-d_p0~ + d_p~(t)|` [Pa/s], >= 0
    /// (0: no robust term).
    pub h: T,
    /// Attenuation level eps [Pa^2/s], > 0: `z` converges to the ball
    /// `z^2 <= eps / k`.
    pub eps: T,
}

impl<T: Real> ArcPressureGains<T> {
    /// Checks every field (`"k"`, `"h"`, `"eps"`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_fields!(self; positive: k; non_negative: h; positive: eps);
        // The robust gain h^2 / (4 eps) must be finite.
        finite("h", self.h * self.h / (T::of(4.0) * self.eps))?;
        Ok(())
    }
}

/// Configuration of [`ArcPressure`]. Physical units; validated by
/// [`ArcPressure::new`] (nested fields are named `"gains.k"`,
/// `"valve.flow.b"`, ...).
///
/// Safe command: `safe_command`, output once a fault latches (see
/// [`crate::control::fault`]); for an MPYE the neutral 5 V (spool centred,
/// the chamber sealed up to the leakage). Before the first good tick the
/// safe command is also what is held.
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArcPressureConfig<T> {
    /// The controlled chamber (SYNC: B).
    pub chamber: Chamber,
    /// Nominal cylinder geometry (volumes and their rates).
    pub cylinder: CylinderConfig<T>,
    /// Nominal polytropic coefficients, R and the supply temperature T_s
    /// (SYNC eq. 3-4); `gas.min_volume` guards the volume.
    pub gas: PolytropicConfig<T>,
    /// Nominal model of the chamber's valve (its inverse map is used).
    pub valve: ProportionalValveConfig<T>,
    /// Atmospheric (= exhaust) pressure [Pa abs], > 0.
    pub p_atm: T,
    /// Gains `k`, `h`, `eps`.
    pub gains: ArcPressureGains<T>,
    /// Adaptation of the constant disturbance `d_p0` [Pa/s] with
    /// `tau = z` \[Pa\], so `gamma` is in 1/s^2.
    pub adaptation: ScalarAdaptationConfig<T>,
    /// Lowest accepted flow coefficient (ratio to the nominal valve), > 0.
    pub c_q_min: T,
    /// Highest accepted flow coefficient, >= `c_q_min`.
    pub c_q_max: T,
    /// Flow coefficient at construction and after `reset`, in
    /// `[c_q_min, c_q_max]` (1: the nominal valve).
    pub c_q_initial: T,
    /// Skip the adaptation on ticks whose previous command was saturated.
    pub freeze_adaptation_on_saturation: bool,
    /// Measurement plausibility limits.
    pub limits: MeasurementLimits<T>,
    /// Command output once a fault latches \[V\], in `[valve.u_min,
    /// valve.u_max]` (e.g. `valve.u_neutral`).
    pub safe_command: T,
    /// Fault policy.
    pub fault: FaultConfig,
}

impl<T: Real> ArcPressureConfig<T> {
    /// SYNC's counter-chamber loop: chamber B of a DGPIL-25-500 with an
    /// MPYE-5-1/8-HF, Richer-Hurmuzlu coefficients, `k = 60 1/s`,
    /// `h = 2e5 Pa/s`, `eps = 2e8 Pa^2/s` (robust gain `h^2/(4 eps)` = 50
    /// 1/s, ball `sqrt(eps/k)` = 1.8 kPa), `d_p0` adapted in
    /// `[-1e5, 1e5] Pa/s` with `Gamma = 500`, `C_q` in `[0.5, 2]`, the
    /// safe command at the neutral 5 V. These are the values the tests of
    /// this module run.
    pub fn sync_paper() -> Self {
        let valve = ProportionalValveConfig::mpye_5_1_8_hf();
        Self {
            chamber: Chamber::B,
            cylinder: CylinderConfig::dgpil_25_500(),
            gas: PolytropicConfig::richer_hurmuzlu(),
            valve,
            p_atm: T::of(crate::consts::P_ATM),
            gains: ArcPressureGains {
                k: T::of(60.0),
                h: T::of(2.0e5),
                eps: T::of(2.0e8),
            },
            adaptation: ScalarAdaptationConfig::symmetric(T::of(500.0), T::of(1.0e5)),
            c_q_min: T::of(0.5),
            c_q_max: T::of(2.0),
            c_q_initial: T::one(),
            freeze_adaptation_on_saturation: true,
            limits: MeasurementLimits::sync_paper(),
            safe_command: valve.u_neutral,
            fault: FaultConfig::default(),
        }
    }

    /// Checks every field; the error names it (dotted for nested configs).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut c = Checks::new();
        check_clauses!(c, self;
            sections: cylinder, gas, valve;
            positive: p_atm;
            sections: gains, adaptation;
            positive: c_q_min;
            bounds: c_q_min..c_q_max;
            in_closed: c_q_initial in [c_q_min, c_q_max];
            sections: limits;
            in_closed: safe_command in [valve.u_min, valve.u_max];
        );
        c.record(self.fault.validate());
        c.done()
    }
}

/// Diagnostics of one [`ArcPressure`] tick (all terms of the law; zero on a
/// bad tick except the estimates and flags).
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcPressureDiagnostics<T> {
    /// Pressure error z = p - p_d \[Pa\].
    pub z: T,
    /// Chamber volume used (guarded) [m^3].
    pub volume: T,
    /// Its rate [m^3/s].
    pub volume_rate: T,
    /// Model compensation q_mda [kg/s] (all three parts below summed).
    pub q_mda: T,
    /// Part of q_mda compensating the volume change, `alpha p V' / (R T)`.
    pub q_mda_volume: T,
    /// Part of q_mda following the reference rate, `V p_d' / (R T)`.
    pub q_mda_reference: T,
    /// Part of q_mda compensating the adapted disturbance, `-V d_p0^ / (R T)`.
    pub q_mda_disturbance: T,
    /// Linear feedback q_mds1 = -k z V / (R T) [kg/s].
    pub q_mds1: T,
    /// Robust term q_mds2 = -(h^2/(4 eps)) z V / (R T) [kg/s].
    pub q_mds2: T,
    /// Desired virtual flow q_md [kg/s].
    pub q_md: T,
    /// Estimate d_p0^ [Pa/s] (after this tick's update).
    pub d_p0: T,
    /// The projection (or the clamp at a bound) acted on d_p0^ this tick.
    pub d_p0_projection_active: bool,
    /// The adaptation was skipped because the previous command saturated.
    pub adaptation_frozen: bool,
    /// Flow coefficient C_q^ used in the inversion.
    pub c_q: T,
    /// Step 4: the flow inversion.
    pub valve: ValveCommand<T>,
    /// Fault flags of this tick.
    pub flags: FaultFlags,
}

/// Output of one [`ArcPressure`] tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArcPressureOutput<T> {
    /// Valve command to apply \[V\]: finite, inside `[u_min, u_max]` (the
    /// law's command, or the held/safe/ramped command of the fault policy).
    pub command: T,
    /// Limit the law's command sits on (`Saturation::None` on a bad tick).
    pub saturation: Saturation,
    /// Every term of the law.
    pub diag: ArcPressureDiagnostics<T>,
}

/// Constants derived from a validated config.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PressureConstants<T> {
    inv_rt: T,
    /// The valve law's `rho0 sqrt(T0 / T_s)` at the supply temperature.
    temp_factor: T,
    alpha: [T; 4],
    kappa: T,
}

/// The ARC pressure controller (module docs).
#[derive(Debug, Clone, Copy)]
pub struct ArcPressure<T: Real> {
    config: ArcPressureConfig<T>,
    cyl: Cylinder<T>,
    valve: ChamberValve<T>,
    k: PressureConstants<T>,
    adapt: Projection<T, 1>,
    c_q: T,
    saturated: bool,
    guard: FaultGuard<T, 1>,
}

impl<T: Real> ArcPressure<T> {
    /// Validates `config` and builds the controller at rest (estimate at
    /// `adaptation.initial`, `C_q = c_q_initial`, safe command held).
    pub fn new(config: ArcPressureConfig<T>) -> Result<Self, ConfigError> {
        config.validate()?;
        // `validate` checks the cylinder and valve sections.
        let cyl = Cylinder::from_validated(config.cylinder);
        let valve = ChamberValve::from_validated(config.valve);
        let adapt = config.adaptation.projection().in_section("adaptation")?;
        let guard = FaultGuard::from_validated(config.fault, [config.safe_command])?;
        Ok(Self {
            config,
            cyl,
            valve,
            k: Self::constants(&config, &valve),
            adapt,
            c_q: config.c_q_initial,
            saturated: false,
            guard,
        })
    }

    fn constants(c: &ArcPressureConfig<T>, valve: &ChamberValve<T>) -> PressureConstants<T> {
        let g = &c.gas;
        PressureConstants {
            inv_rt: T::one() / (g.gas_constant * g.temperature),
            temp_factor: valve.temperature_factor(g.temperature),
            alpha: [
                g.alpha_in,
                g.alpha_out,
                T::one() / g.alpha_in,
                T::one() / g.alpha_out,
            ],
            kappa: c.gains.h * c.gains.h / (T::of(4.0) * c.gains.eps),
        }
    }

    /// The configuration in use.
    pub fn config(&self) -> &ArcPressureConfig<T> {
        &self.config
    }

    /// Retunes (gains, bounds, models, limits) without resetting the state
    /// (bumpless): the estimate is kept (clamped into the new bounds), as are
    /// `C_q^` (clamped), the fault state and the last command. On error
    /// nothing changes.
    pub fn set_config(&mut self, config: ArcPressureConfig<T>) -> Result<(), ConfigError> {
        let fresh = Self::new(config)?;
        let mut adapt = self.adapt;
        adapt
            .set_config(config.adaptation.projection_config())
            .in_section("adaptation")?;
        let mut guard = self.guard;
        guard.retune(
            config.fault,
            [config.safe_command],
            [config.valve.u_min],
            [config.valve.u_max],
        )?;
        *self = Self {
            adapt,
            guard,
            c_q: clamp_or(self.c_q, config.c_q_min, config.c_q_max, config.c_q_initial),
            saturated: self.saturated,
            ..fresh
        };
        Ok(())
    }

    /// Back to the state after construction.
    pub fn reset(&mut self) {
        self.adapt.reset();
        self.c_q = self.config.c_q_initial;
        self.saturated = false;
        self.guard.reset();
    }

    /// Sets the flow coefficient `C_q^` used by the inversion (ratio of the
    /// valve's true to nominal conductance), clamped into
    /// `[c_q_min, c_q_max]`; NaN is ignored. Share the motion controller's
    /// on-line estimate here when both valves are alike.
    pub fn set_flow_coefficient(&mut self, c_q: T) {
        if !c_q.is_nan() {
            self.c_q = clamp_or(c_q, self.config.c_q_min, self.config.c_q_max, self.c_q);
        }
    }

    /// The flow coefficient in use.
    pub fn flow_coefficient(&self) -> T {
        self.c_q
    }

    /// The disturbance estimate `d_p0^` [Pa/s].
    pub fn disturbance_estimate(&self) -> T {
        self.adapt.estimate()[0]
    }

    /// The command output on the previous tick \[V\].
    pub fn last_command(&self) -> T {
        self.guard.last_command()[0]
    }

    /// True while a fault is latched.
    pub fn is_latched(&self) -> bool {
        self.guard.is_latched()
    }

    crate::control::entry::corrected_entry_points! {
        measurement: CylinderMeasurement<T>,
        reference: PressureReference<T>,
        output: ArcPressureOutput<T>,
        /// One tick of period `dt` \[s\] with an additive valve-command
        /// `correction` \[V\] applied after the flow inversion and before the
        /// actuator limits (clamped to `+-(u_max - u_min)`, which changes no
        /// command).
        ///
        /// Uses `meas.x`, `meas.v`, `meas.p_s` and the controlled chamber's
        /// pressure. Bad input (module docs; includes a non-finite `correction`)
        /// updates nothing and gives the held or safe command with
        /// `FaultFlags::BAD_INPUT` and the cause. The returned command is always
        /// finite and inside `[valve.u_min, valve.u_max]`.
    }

    /// The controlled chamber's pressure.
    #[inline(always)]
    fn chamber_pressure(&self, meas: &CylinderMeasurement<T>) -> T {
        match self.config.chamber {
            Chamber::A => meas.p_a,
            Chamber::B => meas.p_b,
        }
    }
}

impl<T: Real> CorrectedLaw<T> for ArcPressure<T> {
    type Measurement = CylinderMeasurement<T>;
    type Reference = PressureReference<T>;
    type Output = ArcPressureOutput<T>;

    #[inline(always)]
    fn check(
        &self,
        meas: &CylinderMeasurement<T>,
        reference: &PressureReference<T>,
        dt: T,
        correction: T,
    ) -> FaultFlags {
        let c = &self.config;
        let p = self.chamber_pressure(meas);
        let mut cause = FaultFlags::NONE;
        if !period_ok(dt) {
            cause |= FaultFlags::BAD_PERIOD;
        }
        let lim = &c.limits;
        if !(lim.motion_ok(meas.x, meas.v, c.cylinder.stroke)
            && lim.pressure_ok(p)
            && lim.pressure_ok(meas.p_s))
        {
            cause |= FaultFlags::BAD_MEASUREMENT;
        }
        if !(lim.pressure_reference_ok(reference) && correction.is_finite()) {
            cause |= FaultFlags::BAD_REFERENCE;
        }
        cause
    }

    #[inline(always)]
    fn command_span(&self) -> T {
        self.config.valve.u_max - self.config.valve.u_min
    }

    #[inline(always)]
    fn law(
        &mut self,
        meas: &CylinderMeasurement<T>,
        reference: &PressureReference<T>,
        dt: T,
        correction: T,
    ) -> ArcPressureOutput<T> {
        let p = self.chamber_pressure(meas);
        let c = &self.config;

        let k = &self.k;
        let g = &c.gas;
        let (volume, volume_rate) = match c.chamber {
            Chamber::A => (
                self.cyl.volume_a(meas.x),
                self.cyl.volume_rate_a(meas.x, meas.v),
            ),
            Chamber::B => (
                self.cyl.volume_b(meas.x),
                self.cyl.volume_rate_b(meas.x, meas.v),
            ),
        };
        let volume = volume.max(g.min_volume);
        let z = p - reference.p;

        // Adaptation first (SYNC eq. 31 form), then the law with the
        // updated estimate.
        // The estimate before this tick, put back if the tick goes bad.
        let d_p0_old = *self.adapt.estimate();
        let frozen = c.freeze_adaptation_on_saturation && self.saturated;
        let mut active = false;
        if c.adaptation.enabled && !frozen {
            let step = self.adapt.update(&[z].into(), dt);
            active = step.active[0];
        }
        let d_p0 = self.adapt.estimate()[0];

        let v_rt = volume * k.inv_rt;
        let q_mda_volume = g.alpha * p * volume_rate * k.inv_rt;
        let q_mda_reference = v_rt * reference.rate;
        let q_mda_disturbance = -v_rt * d_p0;
        let q_mda = q_mda_volume + q_mda_reference + q_mda_disturbance;
        let q_mds1 = -c.gains.k * z * v_rt;
        let q_mds2 = -k.kappa * z * v_rt;
        let q_md = q_mda + q_mds1 + q_mds2;
        // One evaluation of the flow law serves the closed flows and the
        // inverse (the same pressures).
        let drives = self.valve.drives_at(meas.p_s, c.p_atm, p, k.temp_factor);
        let closed = self.valve.flow_with(T::zero(), &drives);
        let valve = invert_virtual_flow_with(
            &self.valve,
            q_md,
            k.alpha,
            self.c_q,
            &closed,
            &drives,
            correction,
        );
        if !(q_md.is_finite() && valve.command.is_finite() && d_p0.is_finite()) {
            // Overflow somewhere: commit nothing (the old estimate is inside
            // the bounds, so it is put back exactly).
            self.adapt.set_estimate(&d_p0_old);
            return self.bad(FaultFlags::NONFINITE_COMMAND, dt);
        }
        let mut flags = FaultFlags::NONE;
        if valve.saturation != Saturation::None || valve.inverse_saturated {
            flags |= FaultFlags::SATURATED;
        }
        self.saturated = valve.saturation != Saturation::None;
        let guarded = self.guard.good_tick([valve.command], flags);
        ArcPressureOutput {
            command: guarded.command[0],
            saturation: valve.saturation,
            diag: ArcPressureDiagnostics {
                z,
                volume,
                volume_rate,
                q_mda,
                q_mda_volume,
                q_mda_reference,
                q_mda_disturbance,
                q_mds1,
                q_mds2,
                q_md,
                d_p0,
                d_p0_projection_active: active,
                adaptation_frozen: frozen && c.adaptation.enabled,
                c_q: self.c_q,
                valve,
                flags: guarded.flags,
            },
        }
    }

    #[inline(always)]
    fn bad(&mut self, cause: FaultFlags, _dt: T) -> ArcPressureOutput<T> {
        let g = self.guard.bad_tick(cause);
        ArcPressureOutput {
            command: g.command[0],
            saturation: Saturation::None,
            diag: ArcPressureDiagnostics {
                d_p0: self.adapt.estimate()[0],
                c_q: self.c_q,
                flags: g.flags,
                ..Default::default()
            },
        }
    }
}

#[cfg(test)]
mod tests;
