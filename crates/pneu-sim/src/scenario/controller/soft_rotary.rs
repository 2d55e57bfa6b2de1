//! The adapter of pneu-core's soft-rotary ARC
//! ([`pneu_core::control::soft_rotary`], SOFT eq. 16-24) to the run
//! loop, as `[controller]` with `kind = "soft_rotary"`.
//!
//! Measurements (each through its `[sensors.NAME]`): `theta` (encoder,
//! rad), `pressure` and `p_reg` (pressure sensors, Pa abs), `tof` (ToF
//! distance, m; a slower sensor gives `None` between updates, which is the
//! controller's normal "no sample this tick"). A missing `theta`,
//! `pressure` or `p_reg` reading keeps the last one for up to
//! [`MAX_HOLD_S`](crate::scenario::controller::MAX_HOLD_S) (NaN before the
//! first and after that, which the controller's fault guard treats as a bad
//! tick). Reference: `theta_ref`, `theta_ref_dot` (rad, rad/s) and, if
//! offered, `theta_ref_ddot` (rad/s^2, else 0; the feedforward uses it
//! only with `law.rotation_lag` > 0). Commands: `u1` (charging duty), `u2`
//! (exhausting duty) of the plant.
//!
//! `[controller.law]` is pneu-core's [`SoftRotaryConfig`] (SI, the core's
//! field names): the keys it gives, over [`SoftRotaryConfig::soft_paper`]
//! for the rest (Table II hysteresis as the NOMINAL model, valve bounds,
//! fault policy, plausible ranges). Its `volume` comes from `volume_mode`
//! and `volume_source`: `fixed_volume`, or a volume-estimator preset
//! (ToF-only or encoder + ToF) with `tof_std` as its ToF noise.
//!
//! Metrics (SOFT Table I columns, the summary keys without the
//! `CASE.MODEL.` prefix, which the case runner adds): `rotation_mae_deg`,
//! `rotation_rmse_deg`, `rotation_max_abs_deg` (true `theta - theta_ref`),
//! `pressure_mae_kpa`, `pressure_rmse_kpa` (true `P - P_d`, `P_d` the
//! controller's desired pressure, diagnostic `p_d`), `pwm_ma`, `pwm_rms`,
//! `pwm_total_variation` of `u1 + u2` (only one valve is open at a time, so
//! this is the duty of the active valve, what Table I's single "PWM input"
//! column can mean for two valves); `u1_rms`, `u1_mean_abs`,
//! `u1_total_variation` and the same for `u2`, each valve on its own.

use crate::config::{self, check_pos_max};
use crate::error::SimConfigError;
use crate::metrics::{MetricSignal, MetricSpec, Sampling, Source, Stat};
use crate::scenario::controller::{
    ControlInput, ControlOutput, Controller, ControllerContext, HeldReading, OutputLimits,
};
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, Valve, VolumeMode,
};
use pneu_core::volume::{FusedVolumeConfig, UpdateOutcome, VolumeEstimatorConfig};
use serde::{Deserialize, Serialize};

/// Which chamber model the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeModeKind {
    /// Constant volume `fixed_volume`, `V' = 0` (the paper's baseline).
    Fixed,
    /// `V`, `V'` from the ToF volume estimator (SOFT eq. 10-11).
    Variable,
}

/// Where the variable-volume model takes the volume from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeSourceKind {
    /// The ToF-only Kalman filter (SOFT eq. 10-11).
    Tof,
    /// The encoder + ToF estimator ([`pneu_core::volume::fused`]).
    #[default]
    Fused,
}

/// `[controller]` with `kind = "soft_rotary"`: the chamber model
/// (`volume_mode`, `volume_source`, `fixed_volume`, `tof_std`) and
/// the law in
/// `[controller.law]`, pneu-core's [`SoftRotaryConfig`] with the keys given
/// there over [`SoftRotaryConfig::soft_paper`] (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftRotaryControllerConfig {
    /// `"fixed"` or `"variable"`.
    pub volume_mode: VolumeModeKind,
    /// Volume of the fixed-volume model [m^3], in (0, 1e-3].
    pub fixed_volume: f64,
    /// ToF noise the volume estimator assumes \[m\], in (0, 0.1].
    pub tof_std: f64,
    /// `"tof"` or `"fused"` (default): the variable-volume model's
    /// estimator (unused with `volume_mode = "fixed"`).
    #[serde(default)]
    pub volume_source: VolumeSourceKind,
    /// The law; its `volume` is the preset's and is set from the three
    /// keys above when the controller is built.
    pub law: SoftRotaryConfig<f64>,
}

impl SoftRotaryControllerConfig {
    /// The paper's controller ([`SoftRotaryConfig::soft_paper`]) in `mode`, the
    /// fixed volume at mid stroke (23.5 cm^3, the soft chamber at 50 deg).
    pub fn soft_paper(mode: VolumeModeKind) -> Self {
        let law = SoftRotaryConfig::<f64>::soft_paper();
        let tof_std = match law.volume {
            VolumeMode::Variable(v) => v.distance_std,
            VolumeMode::Fused(v) => v.tof.distance_std,
            VolumeMode::Fixed { .. } => 0.002,
        };
        Self {
            volume_mode: mode,
            fixed_volume: 2.35e-5,
            tof_std,
            volume_source: VolumeSourceKind::default(),
            law,
        }
    }

    /// Deserialises the section (without `kind`): `law` is the preset with
    /// the given keys merged in ([`config::deep_merge`]), unknown keys rejected
    /// ([`config::core_section`]).
    pub fn from_table(mut table: toml::Table) -> Result<Self, SimConfigError> {
        let mut law = toml::Table::try_from(SoftRotaryConfig::<f64>::soft_paper())
            .map_err(|e| SimConfigError::new("law", format!("not serialisable: {e}")))?;
        match table.remove("law") {
            Some(toml::Value::Table(patch)) => config::deep_merge(&mut law, &patch),
            Some(other) => {
                return Err(SimConfigError::new(
                    "law",
                    format!("must be a table, got {}", config::value_text(&other)),
                ))
            }
            None => {}
        }
        table.insert("law".into(), toml::Value::Table(law));
        config::core_section(table)
    }

    /// Checks the chamber-model keys and builds the core config: `law` with
    /// its `volume` from `volume_mode`, validated by
    /// [`SoftRotaryConfig::validate`] (errors at `law.KEY`).
    pub fn core_config(&self) -> Result<SoftRotaryConfig<f64>, SimConfigError> {
        check_pos_max("fixed_volume", self.fixed_volume, 1e-3)?;
        check_pos_max("tof_std", self.tof_std, 0.1)?;
        if self.law.volume != SoftRotaryConfig::<f64>::soft_paper().volume {
            return Err(SimConfigError::new(
                "law.volume",
                "is set by volume_mode, volume_source, fixed_volume and tof_std",
            ));
        }
        let mut c = self.law;
        c.volume = match self.volume_mode {
            VolumeModeKind::Fixed => VolumeMode::Fixed {
                volume: self.fixed_volume,
            },
            VolumeModeKind::Variable => {
                let tof = VolumeEstimatorConfig {
                    distance_std: self.tof_std,
                    ..VolumeEstimatorConfig::soft_paper()
                };
                match self.volume_source {
                    VolumeSourceKind::Tof => VolumeMode::Variable(tof),
                    VolumeSourceKind::Fused => VolumeMode::Fused(FusedVolumeConfig {
                        tof,
                        ..FusedVolumeConfig::soft_paper()
                    }),
                }
            }
        };
        c.validate()
            .map_err(|e| config::core_error("law", &e, &self.law))?;
        Ok(c)
    }
}

const MEASUREMENTS: [&str; 4] = ["theta", "pressure", "p_reg", "tof"];
/// The diagnostics in [`SoftRotaryController::diagnostic_names`] order and
/// what each is, with its unit.
const DIAGNOSTICS: [(&str, &str); 23] = [
    ("p_d", "Pa absolute (desired pressure P_d, after the clip)"),
    ("p_d_rate", "Pa/s (rate of P_d)"),
    ("p_ff", "Pa gauge (feedforward: the inverse hysteresis model of theta_ref)"),
    ("p_ff_rate", "Pa/s (rate of the feedforward)"),
    ("p_prop", "Pa (proportional term K_p (theta_d - theta))"),
    ("p_int", "Pa (integral term K_i int (theta_d - theta) dt)"),
    ("p_d_limited", "1 if P_d was clipped to [p_d_min, p_d_max], else 0"),
    ("theta_rate", "rad/s (filtered rotation rate)"),
    ("s", "Pa (pressure error S = P - P_d)"),
    ("k_u1", "Pa/s per m^3/(s Pa) (gain K_u1)"),
    ("k_u2", "Pa/s per m^3/(s Pa) (gain K_u2)"),
    ("k_v", "Pa/m^3 (k_v = k P / V)"),
    ("volume_term", "Pa/s (volume term k_v V')"),
    ("required_rate", "Pa/s (required valve pressure rate D = P_d' + k_v V' - K S)"),
    ("valve", "the valve the law drives: 0 charging, 1 exhausting"),
    ("u_raw", "duty u_f + u_s1 + u_s2 before the clip"),
    ("h", "Pa/s (robustness function h of the active valve)"),
    ("adapting", "1 if the estimates were adapted this tick, else 0"),
    ("volume", "m^3 (chamber volume the law uses)"),
    ("volume_rate", "m^3/s (volume rate the law uses)"),
    ("tof_outcome", "what the volume estimator did with this tick's ToF sample: 0 none (fixed-volume mode or a bad tick), 1 accepted, 2 rejected, 3 out of range, 4 re-acquired, 5 missing"),
    ("flags", "the fault flag bits of the tick (pneu-core FaultFlags)"),
    ("pwm", "duty of the active valve, u1 + u2, in [0, 1]"),
];

/// The adapter (module doc).
#[derive(Debug, Clone)]
pub struct SoftRotaryController {
    ctrl: SoftRotary<f64>,
    dt: f64,
    theta_ref: usize,
    theta_ref_dot: usize,
    theta_ref_ddot: Option<usize>,
    last: [HeldReading; 3],
}

impl SoftRotaryController {
    /// Validates `config` and resolves the reference signals; the plant
    /// must take exactly the commands `u1`, `u2`.
    pub fn new(
        config: &SoftRotaryControllerConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        let core = config.core_config()?;
        ctx.expect_commands("kind", &["u1", "u2"])?;
        Ok(Self {
            ctrl: SoftRotary::new(core)?,
            dt: ctx.control_period_s,
            theta_ref: ctx.reference_index("kind", "theta_ref")?,
            theta_ref_dot: ctx.reference_index("kind", "theta_ref_dot")?,
            theta_ref_ddot: ctx.reference_index("kind", "theta_ref_ddot").ok(),
            last: [HeldReading::new(ctx.control_period_s); 3],
        })
    }
}

fn outcome_code(o: Option<UpdateOutcome<f64>>) -> f64 {
    match o {
        None => 0.0,
        Some(UpdateOutcome::Accepted { .. }) => 1.0,
        Some(UpdateOutcome::Rejected { .. }) => 2.0,
        Some(UpdateOutcome::OutOfRange) => 3.0,
        Some(UpdateOutcome::Reacquired) => 4.0,
        Some(UpdateOutcome::Missing) => 5.0,
    }
}

/// The summary keys of the six columns of SOFT Table I, per run (without
/// the `CASE.MODEL.` prefix): MAE and RMSE of the rotation \[deg\] and of the
/// pressure \[kPa\], MA and RMS of the PWM duty.
pub const TABLE_I_METRICS: [&str; 6] = [
    "rotation_mae_deg",
    "rotation_rmse_deg",
    "pressure_mae_kpa",
    "pressure_rmse_kpa",
    "pwm_ma",
    "pwm_rms",
];

impl Controller for SoftRotaryController {
    fn measurement_names(&self) -> Vec<String> {
        MEASUREMENTS.iter().map(|s| (*s).to_owned()).collect()
    }

    fn estimate_names(&self) -> Vec<String> {
        vec!["k_c1_hat".into(), "k_c0_hat".into()]
    }

    /// The law's terms ([`pneu_core::control::soft_rotary::SoftRotaryDiagnostics`]):
    /// booleans as 0/1, `valve` 0 charging / 1 exhausting, `tof_outcome` 0
    /// none, 1 accepted, 2 rejected, 3 out of range, 4 re-acquired, 5
    /// missing, `flags` the fault-flag bits, `pwm = u1 + u2`.
    fn diagnostic_names(&self) -> Vec<String> {
        DIAGNOSTICS.iter().map(|(n, _)| (*n).to_owned()).collect()
    }

    fn signal_description(&self, name: &str) -> Option<String> {
        if name == "k_c1_hat" || name == "k_c0_hat" {
            return Some("m^3/(s Pa) (estimate of the valve coefficient K_c1 or K_c0)".into());
        }
        DIAGNOSTICS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, d)| (*d).to_owned())
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        let mut held = [f64::NAN; 3];
        for (i, (h, l)) in held.iter_mut().zip(self.last.iter_mut()).enumerate() {
            *h = l.update(input.measurements.get(i).copied().flatten());
        }
        let tof = input.measurements.get(3).copied().flatten();
        let r = |i: usize| input.reference.get(i).copied().unwrap_or(f64::NAN);
        let o = self.ctrl.update(
            &SoftRotaryMeasurement {
                theta_rad: held[0],
                pressure: held[1],
                p_reg: held[2],
                tof_distance: tof,
            },
            &SoftRotaryReference {
                theta_rad: r(self.theta_ref),
                theta_rate_rad_s: r(self.theta_ref_dot),
                theta_accel_rad_s2: self.theta_ref_ddot.map_or(0.0, r),
            },
            self.dt,
        );
        for (c, v) in output.commands.iter_mut().zip([o.u1, o.u2]) {
            *c = v;
        }
        let d = &o.diag;
        for (e, v) in output.estimates.iter_mut().zip(d.gamma_hat) {
            *e = v;
        }
        let b = |x: bool| if x { 1.0 } else { 0.0 };
        let values = [
            d.p_d,
            d.p_d_rate,
            d.p_ff,
            d.p_ff_rate,
            d.p_prop,
            d.p_int,
            b(d.p_d_limited),
            d.theta_rate,
            d.s,
            d.k_u1,
            d.k_u2,
            d.k_v,
            d.volume_term,
            d.required_rate,
            b(d.valve == Valve::Exhausting),
            d.u_raw,
            d.h,
            b(d.adapting),
            d.volume,
            d.volume_rate,
            outcome_code(d.tof),
            f64::from(d.flags.0),
            o.u1 + o.u2,
        ];
        for (x, v) in output.diagnostics.iter_mut().zip(values) {
            *x = v;
        }
    }

    /// Both duties within `[0, duty_max]`.
    fn output_limits(&self) -> Vec<OutputLimits> {
        let max = self.ctrl.config().duty_max;
        (0..2)
            .map(|command| OutputLimits {
                command,
                min: 0.0,
                max,
                min_key: "law.duty_max",
                max_key: "law.duty_max",
            })
            .collect()
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        let spec = |signal, outputs: &[(Stat, &str)], scale| MetricSpec {
            signal,
            sampling: Sampling::EveryTick,
            outputs: outputs.iter().map(|(s, k)| (*s, (*k).to_owned())).collect(),
            scale,
        };
        vec![
            spec(
                MetricSignal::Difference(
                    Source::Plant("theta".into()),
                    Source::Reference("theta_ref".into()),
                ),
                &[
                    (Stat::MeanAbs, "rotation_mae_deg"),
                    (Stat::Rms, "rotation_rmse_deg"),
                    (Stat::MaxAbs, "rotation_max_abs_deg"),
                ],
                180.0 / std::f64::consts::PI,
            ),
            spec(
                MetricSignal::Difference(
                    Source::Plant("pressure".into()),
                    Source::Diagnostic("p_d".into()),
                ),
                &[
                    (Stat::MeanAbs, "pressure_mae_kpa"),
                    (Stat::Rms, "pressure_rmse_kpa"),
                ],
                1e-3,
            ),
            spec(
                MetricSignal::Value(Source::Diagnostic("pwm".into())),
                &[
                    (Stat::MeanAbs, "pwm_ma"),
                    (Stat::Rms, "pwm_rms"),
                    (Stat::TotalVariation, "pwm_total_variation"),
                ],
                1.0,
            ),
            MetricSpec::control_input("", "u1", Source::Command("u1".into())),
            MetricSpec::control_input("", "u2", Source::Command("u2".into())),
        ]
    }
}

#[cfg(test)]
mod tests;
