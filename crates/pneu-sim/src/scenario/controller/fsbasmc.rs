//! The adapter of pneu-core's FSBASMC + H-infinity law
//! ([`pneu_core::control::fsbasmc`], VERT section 3.5) to the run loop, as
//! `[controller]` with `kind = "fsbasmc"`.

use crate::config::check_range;
use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::scenario::controller::{ControlInput, ControlOutput, Controller, ControllerContext};
use pneu_core::control::fault::{FaultConfig, FaultFlags};
use pneu_core::control::fsbasmc::{
    DerivativeSource, Fsbasmc, FsbasmcConfig, FsbasmcMeasurement, FsbasmcReference,
};
use pneu_core::filter::StateVariableFilterConfig;
use serde::{Deserialize, Serialize};

/// Where the FSBASMC adapter's law takes `e'` and `e''` from
/// ([`DerivativeSource`]; its `Measured` needs an acceleration measurement,
/// which the cylinder plant does not provide, so it is not offered).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FsbasmcDerivatives {
    /// The state-variable filter on the position error (encoder only).
    Position,
    /// The filter on the velocity error (also measures `v`).
    PositionVelocity,
}

/// Harmonics of the Fourier basis of the FSBASMC adapter (`H`, basis size
/// `2 H + 1 = 11`).
pub const FSBASMC_HARMONICS: usize = 5;

/// The FSBASMC + H-infinity controller of VERT section 3.5
/// ([`pneu_core::control::fsbasmc`]), as `[controller]` with
/// `kind = "fsbasmc"`: the law's config, every key of
/// [`FsbasmcConfig`] (VERT names, SI units, commands in V) flat in the
/// section, plus what the adapter measures. [`FsbasmcControllerConfig::vert_paper`]
/// gives pneu-core's preset [`FsbasmcConfig::vert_paper`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FsbasmcControllerConfig {
    /// Surface coefficient a_1 of `e` [1/s^2] (VERT: 40).
    pub a1: f64,
    /// Surface coefficient a_2 of `e'` [1/s] (VERT: 5).
    pub a2: f64,
    /// H-infinity attenuation level rho (VERT: 0.2).
    pub rho: f64,
    /// Period of the Fourier basis (s).
    pub period_s: f64,
    /// Adaptation rate eta_F of `W_F` [1/s^2].
    pub eta_f: f64,
    /// Adaptation rate eta_G of `W_G` [1/(s^2 V^2)].
    pub eta_g: f64,
    /// Leakage sigma [1/s].
    pub leakage: f64,
    /// Constant term of `W_F(0)` [m/s^3] (VERT: 0).
    pub w_f_initial: f64,
    /// Bound on every component of `W_F` [m/s^3].
    pub w_f_max: f64,
    /// Constant term of `W_G(0)` [m/s^3/V] (VERT: 20000 read in mm,
    /// i.e. 20): the law's only model knowledge, the nominal input gain.
    pub w_g_initial: f64,
    /// Lower bound of `g_hat` [m/s^3/V].
    pub g_min: f64,
    /// Upper bound of the constant term of `W_G` [m/s^3/V].
    pub g_max: f64,
    /// Bound on every harmonic coefficient of `W_G` [m/s^3/V].
    pub w_g_harmonic_max: f64,
    /// Pause the adaptation on saturating ticks.
    pub freeze_when_saturated: bool,
    /// Where `e'`, `e''` come from: `"position"` or `"position_velocity"`.
    pub derivatives: FsbasmcDerivatives,
    /// Pole of the state-variable derivative filter (Hz).
    pub filter_pole_hz: f64,
    /// Valve neutral (V), also the safe command.
    pub u_neutral_v: f64,
    /// Lowest valve command (V).
    pub u_min_v: f64,
    /// Highest valve command (V).
    pub u_max_v: f64,
    /// Lowest plausible position measurement, plant frame (m).
    pub pos_min_m: f64,
    /// Highest plausible position measurement (m).
    pub pos_max_m: f64,
    /// Largest plausible |velocity| (m/s).
    pub vel_max_m_s: f64,
    /// Largest plausible |acceleration| (m/s^2).
    pub acc_max_m_s2: f64,
    /// Bad ticks in a row before the neutral command latches (>= 1).
    pub fault_latch_after: u32,
    /// Ticks of the ramp back after a fault.
    pub fault_recovery_ticks: u32,
    /// Also measure the chamber pressures `p_a`, `p_b` (logged on
    /// `/measurement`; the law itself is model-free and does not use them).
    pub measure_pressures: bool,
}

impl FsbasmcControllerConfig {
    /// pneu-core's [`FsbasmcConfig::vert_paper`], the pressures not measured.
    pub fn vert_paper() -> Self {
        Self::from_core(&FsbasmcConfig::vert_paper(), false)
    }

    /// The section for a core config.
    pub fn from_core(c: &FsbasmcConfig<f64>, measure_pressures: bool) -> Self {
        Self {
            a1: c.a1,
            a2: c.a2,
            rho: c.rho,
            period_s: c.period,
            eta_f: c.eta_f,
            eta_g: c.eta_g,
            leakage: c.leakage,
            w_f_initial: c.w_f_initial,
            w_f_max: c.w_f_max,
            w_g_initial: c.w_g_initial,
            g_min: c.g_min,
            g_max: c.g_max,
            w_g_harmonic_max: c.w_g_harmonic_max,
            freeze_when_saturated: c.freeze_when_saturated,
            derivatives: match c.derivatives {
                DerivativeSource::PositionVelocity => FsbasmcDerivatives::PositionVelocity,
                _ => FsbasmcDerivatives::Position,
            },
            filter_pole_hz: c.filter.pole_hz,
            u_neutral_v: c.u_neutral,
            u_min_v: c.u_min,
            u_max_v: c.u_max,
            pos_min_m: c.pos_min,
            pos_max_m: c.pos_max,
            vel_max_m_s: c.vel_max,
            acc_max_m_s2: c.acc_max,
            fault_latch_after: c.fault.latch_after,
            fault_recovery_ticks: c.fault.recovery_ticks,
            measure_pressures,
        }
    }

    /// Checks every key against its allowed range, named in the error
    /// (the core's [`FsbasmcConfig::validate`] then runs as well):
    /// `a1`, `a2`, `rho`, `period_s` in (0, 1e6]; `eta_f`, `eta_g` in
    /// [0, 1e9]; `leakage` in [0, 1e6]; `w_f_max` in [0, 1e12],
    /// `w_f_initial` in [-w_f_max, w_f_max]; `g_min` in (0, 1e9],
    /// `w_g_harmonic_max` in [0, 1e9], `g_max` in [floor, 1e12] and
    /// `w_g_initial` in [floor, g_max] with `floor = g_min + sqrt(2) 5
    /// w_g_harmonic_max`; `filter_pole_hz` in (0, 1e5]; `u_min_v` in
    /// [-1e3, 1e3], `u_max_v` in (u_min_v, 1e3], `u_neutral_v` in [u_min_v,
    /// u_max_v]; `pos_min_m` in [-1e3, 1e3], `pos_max_m` in (pos_min_m,
    /// 1e3] (empty ranges would make the law a constant command, or every
    /// position out of range); `vel_max_m_s`, `acc_max_m_s2` in (0, 1e6];
    /// `fault_latch_after` >= 1.
    pub fn check_ranges(&self) -> Result<(), SimConfigError> {
        for (key, x) in [
            ("a1", self.a1),
            ("a2", self.a2),
            ("rho", self.rho),
            ("period_s", self.period_s),
            ("vel_max_m_s", self.vel_max_m_s),
            ("acc_max_m_s2", self.acc_max_m_s2),
        ] {
            check_range(key, x, 0.0, false, 1e6, true)?;
        }
        check_range("eta_f", self.eta_f, 0.0, true, 1e9, true)?;
        check_range("eta_g", self.eta_g, 0.0, true, 1e9, true)?;
        check_range("leakage", self.leakage, 0.0, true, 1e6, true)?;
        let wf = check_range("w_f_max", self.w_f_max, 0.0, true, 1e12, true)?;
        check_range("w_f_initial", self.w_f_initial, -wf, true, wf, true)?;
        let g_min = check_range("g_min", self.g_min, 0.0, false, 1e9, true)?;
        let b_g = check_range(
            "w_g_harmonic_max",
            self.w_g_harmonic_max,
            0.0,
            true,
            1e9,
            true,
        )?;
        let floor = g_min + 2f64.sqrt() * FSBASMC_HARMONICS as f64 * b_g;
        let g_max = check_range("g_max", self.g_max, floor, true, 1e12, true)?;
        check_range("w_g_initial", self.w_g_initial, floor, true, g_max, true)?;
        check_range("filter_pole_hz", self.filter_pole_hz, 0.0, false, 1e5, true)?;
        let lo = check_range("u_min_v", self.u_min_v, -1e3, true, 1e3, true)?;
        let hi = check_range("u_max_v", self.u_max_v, lo, false, 1e3, true)?;
        check_range("u_neutral_v", self.u_neutral_v, lo, true, hi, true)?;
        let p = check_range("pos_min_m", self.pos_min_m, -1e3, true, 1e3, true)?;
        check_range("pos_max_m", self.pos_max_m, p, false, 1e3, true)?;
        if self.fault_latch_after == 0 {
            return Err(SimConfigError::new(
                "fault_latch_after",
                "must be at least 1, got 0",
            ));
        }
        Ok(())
    }

    /// The core config.
    pub fn to_core(&self) -> FsbasmcConfig<f64> {
        FsbasmcConfig {
            a1: self.a1,
            a2: self.a2,
            rho: self.rho,
            period: self.period_s,
            eta_f: self.eta_f,
            eta_g: self.eta_g,
            leakage: self.leakage,
            w_f_initial: self.w_f_initial,
            w_f_max: self.w_f_max,
            w_g_initial: self.w_g_initial,
            g_min: self.g_min,
            g_max: self.g_max,
            w_g_harmonic_max: self.w_g_harmonic_max,
            freeze_when_saturated: self.freeze_when_saturated,
            derivatives: match self.derivatives {
                FsbasmcDerivatives::Position => DerivativeSource::Position,
                FsbasmcDerivatives::PositionVelocity => DerivativeSource::PositionVelocity,
            },
            filter: StateVariableFilterConfig {
                pole_hz: self.filter_pole_hz,
            },
            u_neutral: self.u_neutral_v,
            u_min: self.u_min_v,
            u_max: self.u_max_v,
            pos_min: self.pos_min_m,
            pos_max: self.pos_max_m,
            vel_max: self.vel_max_m_s,
            acc_max: self.acc_max_m_s2,
            fault: FaultConfig {
                latch_after: self.fault_latch_after,
                recovery_ticks: self.fault_recovery_ticks,
            },
        }
    }
}

/// Maps a core field name to the section's key.
fn fsbasmc_key(field: &str) -> &str {
    match field {
        "period" => "period_s",
        "filter.pole_hz" | "pole_hz" => "filter_pole_hz",
        "u_neutral" => "u_neutral_v",
        "u_min" => "u_min_v",
        "u_max" => "u_max_v",
        "pos_min" => "pos_min_m",
        "pos_max" => "pos_max_m",
        "vel_max" => "vel_max_m_s",
        "acc_max" => "acc_max_m_s2",
        "fault.latch_after" => "fault_latch_after",
        other => other,
    }
}

/// The diagnostics the adapter logs, in [`FsbasmcController::diagnostic_names`]
/// order (the terms of [`pneu_core::control::fsbasmc::FsbasmcDiagnostics`];
/// booleans and flags as 0/1 and the flag bits as a number).
const FSBASMC_DIAGNOSTICS: [&str; 24] = [
    "s",
    "e",
    "e_dot",
    "e_ddot",
    "f_hat",
    "g_hat",
    "g_used",
    "u_f",
    "u_e_dot",
    "u_e_ddot",
    "u_jerk",
    "u_robust",
    "u_law",
    "u_applied",
    "w_f_norm",
    "w_g_norm",
    "phase",
    "gain_guard",
    "w_f_projection",
    "w_g_projection",
    "adaptation_frozen",
    "saturated",
    "bad_input",
    "flags",
];

/// The FSBASMC + H-infinity law of pneu-core driving a 5/3 valve.
///
/// Reads the reference `x_ref`, `x_ref_dot`, `x_ref_ddot`, `x_ref_dddot`
/// (a `poly5` reference) and the measurements `x` (the encoder), `v` with
/// `derivatives = "position_velocity"`, and `p_a`, `p_b` with
/// `measure_pressures` (logged only); writes the command `u` (V).
///
/// Per tick, `dt` is the time since the last tick on which the law ran (so
/// the Fourier phase keeps time across bad ticks). A missing measurement
/// (`None`: dropout, a slower sensor) is passed as NaN, a bad tick for the
/// law: it holds its last command and, after `fault_latch_after` such
/// ticks, sends the valve neutral (pneu-core's fault policy).
///
/// Estimates: the weights `w_f_c0`, `w_f_cos1..5`, `w_f_sin1..5` [m/s^3]
/// and the same for `w_g` [m/s^3/V]. Diagnostics: `FSBASMC_DIAGNOSTICS`
/// (the law's terms, in V relative to neutral, and its flags).
///
/// Metrics: the tracking error `x - x_ref` (`max_abs_error_m`,
/// `rms_error_m`, `mean_abs_error_m`) and the control input `u` relative
/// to the valve neutral, as applied (`u_rms`, `u_mean_abs`,
/// `u_total_variation`, in V): VERT's `u` is the law's output around
/// neutral (eq. 1, 20), and the RMS of the raw 0-10 V command would be
/// dominated by the 5 V neutral.
#[derive(Debug, Clone)]
pub struct FsbasmcController {
    law: Fsbasmc<f64, FSBASMC_HARMONICS>,
    measure_v: bool,
    measure_pressures: bool,
    refs: [usize; 4],
    period: f64,
    /// Time since the last tick the law ran (s); the control period on
    /// the first tick (where the law starts its clock and ignores it for
    /// the phase).
    dt: f64,
}

impl FsbasmcController {
    /// Validates `config` (errors name the section's key), resolves the
    /// reference signals; the plant must take exactly one command `u`.
    pub fn new(
        config: &FsbasmcControllerConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        config.check_ranges()?;
        let law = Fsbasmc::new(config.to_core()).map_err(|e| {
            let key = fsbasmc_key(e.field);
            SimConfigError::new(key, e.kind.describe())
        })?;
        ctx.expect_commands("kind", &["u"])?;
        let mut refs = [0; 4];
        for (r, name) in refs
            .iter_mut()
            .zip(["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"])
        {
            *r = ctx.reference_index("kind", name)?;
        }
        Ok(Self {
            law,
            measure_v: config.derivatives == FsbasmcDerivatives::PositionVelocity,
            measure_pressures: config.measure_pressures,
            refs,
            period: ctx.control_period_s,
            dt: ctx.control_period_s,
        })
    }

    /// The law (weights, phase, fault guard).
    pub fn law(&self) -> &Fsbasmc<f64, FSBASMC_HARMONICS> {
        &self.law
    }
}

impl Controller for FsbasmcController {
    fn measurement_names(&self) -> Vec<String> {
        let mut v = vec!["x".to_owned()];
        if self.measure_v {
            v.push("v".into());
        }
        if self.measure_pressures {
            v.push("p_a".into());
            v.push("p_b".into());
        }
        v
    }

    fn estimate_names(&self) -> Vec<String> {
        let mut v = Vec::with_capacity(4 * FSBASMC_HARMONICS + 2);
        for w in ["w_f", "w_g"] {
            v.push(format!("{w}_c0"));
            for k in 1..=FSBASMC_HARMONICS {
                v.push(format!("{w}_cos{k}"));
            }
            for k in 1..=FSBASMC_HARMONICS {
                v.push(format!("{w}_sin{k}"));
            }
        }
        v
    }

    fn diagnostic_names(&self) -> Vec<String> {
        FSBASMC_DIAGNOSTICS
            .iter()
            .map(|s| (*s).to_owned())
            .collect()
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        let m = |i: usize| {
            input
                .measurements
                .get(i)
                .copied()
                .flatten()
                .unwrap_or(f64::NAN)
        };
        let meas = FsbasmcMeasurement {
            pos: m(0),
            vel: if self.measure_v { m(1) } else { f64::NAN },
            acc: f64::NAN,
        };
        let r = |i: usize| input.reference.get(i).copied().unwrap_or(f64::NAN);
        let reference = FsbasmcReference {
            pos: r(self.refs[0]),
            vel: r(self.refs[1]),
            acc: r(self.refs[2]),
            jerk: r(self.refs[3]),
        };
        let out = self.law.update(&meas, &reference, self.dt);
        let ran = !out.diag.flags.contains(FaultFlags::BAD_INPUT);
        self.dt = if ran {
            self.period
        } else {
            self.dt + self.period
        };
        if let Some(u) = output.commands.first_mut() {
            *u = out.command;
        }
        let d = &out.diag;
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        let values: [f64; 24] = [
            d.s,
            d.e,
            d.e_dot,
            d.e_ddot,
            d.f_hat,
            d.g_hat,
            d.g_used,
            d.u_f,
            d.u_e_dot,
            d.u_e_ddot,
            d.u_jerk,
            d.u_robust,
            d.u_law,
            d.u_applied,
            d.w_f_norm,
            d.w_g_norm,
            d.phase,
            b(d.gain_guard),
            b(d.w_f_projection),
            b(d.w_g_projection),
            b(d.adaptation_frozen),
            b(d.flags.contains(FaultFlags::SATURATED)),
            b(!ran),
            f64::from(d.flags.0),
        ];
        for (o, v) in output.diagnostics.iter_mut().zip(values) {
            *o = v;
        }
        let (wf, wg) = (self.law.weights_f(), self.law.weights_g());
        let est = core::iter::once(wf.c0)
            .chain(wf.cos.iter().copied())
            .chain(wf.sin.iter().copied())
            .chain(core::iter::once(wg.c0))
            .chain(wg.cos.iter().copied())
            .chain(wg.sin.iter().copied());
        for (o, v) in output.estimates.iter_mut().zip(est) {
            *o = v;
        }
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        vec![
            MetricSpec::tracking(
                "",
                "m",
                1.0,
                Source::Plant("x".into()),
                Source::Reference("x_ref".into()),
            ),
            MetricSpec::control_input("", "u", Source::Diagnostic("u_applied".into())),
        ]
    }
}

#[cfg(test)]
mod tests;
