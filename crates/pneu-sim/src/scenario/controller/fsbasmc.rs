//! The adapter of pneu-core's FSBASMC + H-infinity law
//! ([`pneu_core::control::fsbasmc`], VERT section 3.5) to the run loop, as
//! `[controller]` with `kind = "fsbasmc"`.

use crate::config;
use crate::error::SimConfigError;
use crate::metrics::{MetricSpec, Source};
use crate::scenario::controller::{
    ControlInput, ControlOutput, Controller, ControllerContext, OutputLimits,
};
use pneu_core::control::fault::FaultFlags;
use pneu_core::control::fsbasmc::{
    DerivativeSource, Fsbasmc, FsbasmcConfig, FsbasmcMeasurement, FsbasmcReference,
};
use serde::{Deserialize, Serialize};

/// Harmonics of the Fourier basis of the FSBASMC adapter (`H`, basis size
/// `2 H + 1 = 11`).
pub const FSBASMC_HARMONICS: usize = 5;

/// The FSBASMC + H-infinity controller of VERT section 3.5
/// ([`pneu_core::control::fsbasmc`]), as `[controller]` with
/// `kind = "fsbasmc"`: the law's config in `[controller.law]` (pneu-core's
/// [`FsbasmcConfig`], every field, VERT names, SI units, commands in V,
/// validated by [`FsbasmcConfig::validate`]), plus what the adapter
/// measures. `law.derivatives` is `"position"` or `"position_velocity"`
/// (`"measured"` needs an acceleration measurement, which the cylinder
/// plant does not provide).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FsbasmcControllerConfig {
    /// Also measure the chamber pressures `p_a`, `p_b` (logged on
    /// `/measurement`; the law itself is model-free and does not use them).
    pub measure_pressures: bool,
    /// The law (pneu-core's [`FsbasmcConfig`]).
    pub law: FsbasmcConfig<f64>,
}

impl FsbasmcControllerConfig {
    /// pneu-core's [`FsbasmcConfig::vert_paper`], the pressures not measured.
    pub fn vert_paper() -> Self {
        Self {
            measure_pressures: false,
            law: FsbasmcConfig::vert_paper(),
        }
    }

    /// Deserialises the section (without `kind`), rejecting unknown keys
    /// ([`config::core_section`]).
    pub fn from_table(table: toml::Table) -> Result<Self, SimConfigError> {
        config::core_section(table)
    }
}

/// The diagnostics the adapter logs, in [`FsbasmcController::diagnostic_names`]
/// order (the terms of [`pneu_core::control::fsbasmc::FsbasmcDiagnostics`];
/// booleans and flags as 0/1 and the flag bits as a number).
const FSBASMC_DIAGNOSTICS: [(&str, &str); 24] = [
    ("s", "m/s^2 (sliding variable s = e'' + a_2 e' + a_1 e)"),
    ("e", "m (error e = y - y_m)"),
    ("e_dot", "m/s (error rate estimate)"),
    ("e_ddot", "m/s^2 (error acceleration estimate)"),
    ("f_hat", "m/s^3 (f_hat = W_F^T q)"),
    ("g_hat", "m/s^3/V (g_hat = W_G^T q)"),
    ("g_used", "m/s^3/V (the divisor used, max(g_hat, g_min))"),
    ("u_f", "V (-f_hat / g)"),
    ("u_e_dot", "V (-a_1 e' / g)"),
    ("u_e_ddot", "V (-a_2 e'' / g)"),
    ("u_jerk", "V (y_m''' / g)"),
    ("u_robust", "V (robust H-infinity term -s / (2 rho^2 g))"),
    ("u_law", "V relative to neutral (the law u, sum of the five terms)"),
    ("u_applied", "V relative to neutral (the command applied, after saturation and the fault guard)"),
    ("w_f_norm", "m/s^3 (|W_F|)"),
    ("w_g_norm", "m/s^3/V (|W_G|)"),
    ("phase", "rad (phase w t of the Fourier basis, in [0, 2 pi))"),
    ("gain_guard", "1 if the gain guard acted (the floor g_min used, or the lower bound of W_G,0 stopped the adaptation), else 0"),
    ("w_f_projection", "1 if a bound of the W_F box acted in this tick's adaptation step, else 0"),
    ("w_g_projection", "1 if a bound of the W_G box acted in this tick's adaptation step, else 0"),
    ("adaptation_frozen", "1 if the adaptation was paused (a saturating law), else 0"),
    ("saturated", "1 if the SATURATED fault flag is set (the command was clipped), else 0"),
    ("bad_input", "1 if the BAD_INPUT fault flag is set, else 0"),
    ("flags", "the fault flag bits of the tick (pneu-core FaultFlags)"),
];

/// The FSBASMC + H-infinity law of pneu-core driving a 5/3 valve.
///
/// Reads the reference `x_ref`, `x_ref_dot`, `x_ref_ddot`, `x_ref_dddot`
/// (a `poly5` reference) and the measurements `x` (the encoder), `v` with
/// `law.derivatives = "position_velocity"`, and `p_a`, `p_b` with
/// `measure_pressures` (logged only); writes the command `u` (V).
///
/// Per tick, `dt` is the time since the last tick on which the law ran (so
/// the Fourier phase keeps time across bad ticks). A missing measurement
/// (`None`: dropout, a slower sensor) is passed as NaN, a bad tick for the
/// law: it holds its last command and, after `law.fault.latch_after` such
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
        if config.law.derivatives == DerivativeSource::Measured {
            return Err(SimConfigError::new(
                "law.derivatives",
                "must be \"position\" or \"position_velocity\" (the plant measures no acceleration)",
            ));
        }
        let law =
            Fsbasmc::new(config.law).map_err(|e| config::core_error("law", &e, &config.law))?;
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
            measure_v: config.law.derivatives == DerivativeSource::PositionVelocity,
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

    /// The weights (m/s^3 for `W_F`, m/s^3/V for `W_G`) and the
    /// diagnostics' units (pneu-core's `FsbasmcDiagnostics`).
    fn signal_description(&self, name: &str) -> Option<String> {
        for (w, unit, what) in [("w_f", "m/s^3", "W_F"), ("w_g", "m/s^3/V", "W_G")] {
            if let Some(term) = name.strip_prefix(w).and_then(|t| t.strip_prefix('_')) {
                let part = if term == "c0" {
                    "constant term".to_owned()
                } else if let Some(k) = term.strip_prefix("cos") {
                    format!("cos coefficient of harmonic {k}")
                } else if let Some(k) = term.strip_prefix("sin") {
                    format!("sin coefficient of harmonic {k}")
                } else {
                    continue;
                };
                return Some(format!("{unit} (weight of {what}: {part})"));
            }
        }
        FSBASMC_DIAGNOSTICS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, d)| (*d).to_owned())
    }

    fn diagnostic_names(&self) -> Vec<String> {
        FSBASMC_DIAGNOSTICS
            .iter()
            .map(|(n, _)| (*n).to_owned())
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
        // After the terms: the weight norms, the phase, the guards, the flags.
        let rest = [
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
        let values = d.terms().into_iter().chain(rest);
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

    /// `u` within the law's `[u_min, u_max]`.
    fn output_limits(&self) -> Vec<OutputLimits> {
        let c = self.law.config();
        vec![OutputLimits {
            command: 0,
            min: c.u_min,
            max: c.u_max,
            min_key: "law.u_min",
            max_key: "law.u_max",
        }]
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
