//! The adapter of pneu-core's soft-rotary ARC
//! ([`pneu_core::control::soft_rotary`], seed 001 eq. 16-24) to the run
//! loop, as `[controller]` with `kind = "soft_rotary"`.
//!
//! Measurements (each through its `[sensors.NAME]`): `theta` (encoder,
//! rad), `pressure` and `p_reg` (pressure sensors, Pa abs), `tof` (ToF
//! distance, m; a slower sensor gives `None` between updates, which is the
//! controller's normal "no sample this tick"). A missing `theta`,
//! `pressure` or `p_reg` reading keeps the last one for up to
//! [`MAX_HOLD_S`](crate::scenario::controller::MAX_HOLD_S) (NaN before the
//! first and after that, which the controller's fault guard treats as a bad
//! tick). Reference:
//! `theta_ref`, `theta_ref_dot` (rad, rad/s). Commands: `u1` (charging
//! duty), `u2` (exhausting duty) of the plant.
//!
//! The TOML section carries the tuning keys; every other field of
//! [`SoftRotaryConfig`] is [`SoftRotaryConfig::seed001`] (Table II
//! hysteresis as the NOMINAL model, valve bounds, fault policy, plausible
//! ranges, volume-estimator preset with `tof_std_m` as its noise).
//!
//! Metrics (seed 001 Table I columns, the keys of issue 5 item 7 without the
//! `CASE.MODEL.` prefix, which the case runner adds): `rotation_mae_deg`,
//! `rotation_rmse_deg`, `rotation_max_abs_deg` (true `theta - theta_ref`),
//! `pressure_mae_kpa`, `pressure_rmse_kpa` (true `P - P_d`, `P_d` the
//! controller's desired pressure, diagnostic `p_d`), `pwm_ma`, `pwm_rms`,
//! `pwm_total_variation` of `u1 + u2` (only one valve is open at a time, so
//! this is the duty of the active valve, what Table I's single "PWM input"
//! column can mean for two valves); `u1_rms`, `u1_mean_abs`,
//! `u1_total_variation` and the same for `u2`, each valve on its own.

use crate::config::{check_pos_max, check_range};
use crate::error::SimConfigError;
use crate::metrics::Stat;
use crate::scenario::controller::HeldReading;
use crate::scenario::{
    ControlInput, ControlOutput, Controller, ControllerContext, MetricSignal, MetricSpec, Sampling,
    Source,
};
use pneu_core::consts::L_PER_S_BAR;
use pneu_core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, Valve, VolumeMode,
};
use pneu_core::volume::{UpdateOutcome, VolumeEstimatorConfig};
use serde::{Deserialize, Serialize};

/// Which chamber model the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VolumeModeKind {
    /// Constant volume `fixed_volume_m3`, `V' = 0` (the seed's baseline).
    Fixed,
    /// `V`, `V'` from the ToF volume estimator (seed 001 eq. 10-11).
    Variable,
}

/// `[controller]` with `kind = "soft_rotary"`; every key is required.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SoftRotaryControllerConfig {
    /// `"fixed"` or `"variable"`.
    pub volume_mode: VolumeModeKind,
    /// Volume of the fixed-volume model [m^3], in (0, 1e-3].
    pub fixed_volume_m3: f64,
    /// PI gain `K_p` [Pa/rad], in [0, 1e8] (seed: 1.5 kPa/deg = 85 943.7).
    pub k_p: f64,
    /// PI gain `K_i` [Pa/(rad s)], in [0, 1e8].
    pub k_i: f64,
    /// Bound of the integral term \[Pa\], in [0, 1e6].
    pub integral_limit_pa: f64,
    /// Pole of the rotation-rate filter \[Hz\], in (0, 1e3].
    pub rate_filter_hz: f64,
    /// ARC gain `K` [1/s], in (0, 1e4] (seed: 15).
    pub k: f64,
    /// Robust-term `eps` [Pa^2/s], in (0, 1e15].
    pub epsilon: f64,
    /// Adaptation gain (both diagonal entries of `Gamma`), SI
    /// [(m^3/(s Pa))^2/Pa^2], in (0, 1e-20] (seed's 10: 1e-27).
    pub adaptation_gain: f64,
    /// Initial estimate of `K_c1` [l/(s bar)], inside the seed's bounds
    /// [0.5661, 0.5750].
    pub k_c1_l_per_s_bar: f64,
    /// Initial estimate of `K_c0` [l/(s bar)], inside [0.0073, 0.0684].
    pub k_c0_l_per_s_bar: f64,
    /// Bound of the volume-rate error [m^3/s], in [0, 1e-3].
    pub delta_v_max_m3_s: f64,
    /// Hysteresis band of the valve selection [Pa/s], in [0, 1e8].
    pub switch_band_pa_s: f64,
    /// Largest duty, in (0, 1].
    pub duty_max: f64,
    /// Lowest desired pressure [Pa abs], in (0, 1e6].
    pub p_d_min_abs_pa: f64,
    /// Highest desired pressure [Pa abs], in [p_d_min_abs_pa, 1e6].
    pub p_d_max_abs_pa: f64,
    /// ToF noise the volume estimator assumes \[m\], in (0, 0.1].
    pub tof_std_m: f64,
}

impl SoftRotaryControllerConfig {
    /// The seed's controller ([`SoftRotaryConfig::seed001`]) in `mode`, the
    /// fixed volume at mid stroke (23.5 cm^3, the soft chamber at 50 deg).
    pub fn seed001(mode: VolumeModeKind) -> Self {
        let c = SoftRotaryConfig::<f64>::seed001();
        let tof_std = match c.volume {
            VolumeMode::Variable(v) => v.distance_std,
            VolumeMode::Fixed { .. } => 0.002,
        };
        Self {
            volume_mode: mode,
            fixed_volume_m3: 2.35e-5,
            k_p: c.k_p,
            k_i: c.k_i,
            integral_limit_pa: c.integral_limit,
            rate_filter_hz: c.rate_filter_hz,
            k: c.k,
            epsilon: c.epsilon,
            adaptation_gain: c.adaptation_gain[0],
            k_c1_l_per_s_bar: c.valve.k_c1 / L_PER_S_BAR,
            k_c0_l_per_s_bar: c.valve.k_c0 / L_PER_S_BAR,
            delta_v_max_m3_s: c.delta_v_max,
            switch_band_pa_s: c.switch_band,
            duty_max: c.duty_max,
            p_d_min_abs_pa: c.p_d_min,
            p_d_max_abs_pa: c.p_d_max,
            tof_std_m: tof_std,
        }
    }

    /// Checks every key (ranges in the field docs) and builds the core
    /// config; the core's own checks (bounds of the initial estimate, ...)
    /// give their field name.
    pub fn core_config(&self) -> Result<SoftRotaryConfig<f64>, SimConfigError> {
        check_pos_max("fixed_volume_m3", self.fixed_volume_m3, 1e-3)?;
        check_range("k_p", self.k_p, 0.0, true, 1e8, true)?;
        check_range("k_i", self.k_i, 0.0, true, 1e8, true)?;
        check_range(
            "integral_limit_pa",
            self.integral_limit_pa,
            0.0,
            true,
            1e6,
            true,
        )?;
        check_pos_max("rate_filter_hz", self.rate_filter_hz, 1e3)?;
        check_pos_max("k", self.k, 1e4)?;
        check_pos_max("epsilon", self.epsilon, 1e15)?;
        check_pos_max("adaptation_gain", self.adaptation_gain, 1e-20)?;
        check_range(
            "k_c1_l_per_s_bar",
            self.k_c1_l_per_s_bar,
            0.5661,
            true,
            0.5750,
            true,
        )?;
        check_range(
            "k_c0_l_per_s_bar",
            self.k_c0_l_per_s_bar,
            0.0073,
            true,
            0.0684,
            true,
        )?;
        check_range(
            "delta_v_max_m3_s",
            self.delta_v_max_m3_s,
            0.0,
            true,
            1e-3,
            true,
        )?;
        check_range(
            "switch_band_pa_s",
            self.switch_band_pa_s,
            0.0,
            true,
            1e8,
            true,
        )?;
        check_pos_max("duty_max", self.duty_max, 1.0)?;
        let lo = check_pos_max("p_d_min_abs_pa", self.p_d_min_abs_pa, 1e6)?;
        check_range("p_d_max_abs_pa", self.p_d_max_abs_pa, lo, true, 1e6, true)?;
        check_pos_max("tof_std_m", self.tof_std_m, 0.1)?;
        let mut c = SoftRotaryConfig::<f64>::seed001();
        c.k_p = self.k_p;
        c.k_i = self.k_i;
        c.integral_limit = self.integral_limit_pa;
        c.rate_filter_hz = self.rate_filter_hz;
        c.k = self.k;
        c.epsilon = self.epsilon;
        c.adaptation_gain = [self.adaptation_gain; 2];
        c.valve.k_c1 = self.k_c1_l_per_s_bar * L_PER_S_BAR;
        c.valve.k_c0 = self.k_c0_l_per_s_bar * L_PER_S_BAR;
        c.delta_v_max = self.delta_v_max_m3_s;
        c.switch_band = self.switch_band_pa_s;
        c.duty_max = self.duty_max;
        c.p_d_min = self.p_d_min_abs_pa;
        c.p_d_max = self.p_d_max_abs_pa;
        c.volume = match self.volume_mode {
            VolumeModeKind::Fixed => VolumeMode::Fixed {
                volume: self.fixed_volume_m3,
            },
            VolumeModeKind::Variable => VolumeMode::Variable(VolumeEstimatorConfig {
                distance_std: self.tof_std_m,
                ..VolumeEstimatorConfig::seed001()
            }),
        };
        c.validate()?;
        Ok(c)
    }
}

const MEASUREMENTS: [&str; 4] = ["theta", "pressure", "p_reg", "tof"];
const DIAGNOSTICS: [&str; 23] = [
    "p_d",
    "p_d_rate",
    "p_ff",
    "p_ff_rate",
    "p_prop",
    "p_int",
    "p_d_limited",
    "theta_rate",
    "s",
    "k_u1",
    "k_u2",
    "k_v",
    "volume_term",
    "required_rate",
    "valve",
    "u_raw",
    "h",
    "adapting",
    "volume",
    "volume_rate",
    "tof_outcome",
    "flags",
    "pwm",
];

/// The adapter (module doc).
#[derive(Debug, Clone)]
pub struct SoftRotaryController {
    ctrl: SoftRotary<f64>,
    dt: f64,
    theta_ref: usize,
    theta_ref_dot: usize,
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
        DIAGNOSTICS.iter().map(|s| (*s).to_owned()).collect()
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
mod tests {
    use super::*;
    use crate::config::Override;
    use crate::scenario::builtin::load_builtin;
    use crate::scenario::{deep_merge, run_cases, RunOptions, ScenarioConfig, Simulation};

    const CASES: [&str; 4] = ["a1", "a2", "b1", "b2"];
    const MODELS: [&str; 2] = ["fixed", "variable"];
    const KEYS: [&str; 6] = [
        "rotation_mae_deg",
        "rotation_rmse_deg",
        "pressure_mae_kpa",
        "pressure_rmse_kpa",
        "pwm_ma",
        "pwm_rms",
    ];

    fn scenario(sets: &[&str]) -> ScenarioConfig {
        let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
        load_builtin("soft-rotary", &o).unwrap()
    }

    fn run_all(c: &ScenarioConfig) -> crate::scenario::RunSummary {
        run_cases(c, |_, sim| sim.run_unlogged(RunOptions::default()))
            .unwrap()
            .unwrap()
    }

    #[test]
    fn cases_expand_into_the_eight_runs_with_their_patches() {
        let c = scenario(&[]);
        let runs = c.expand_cases().unwrap();
        let names: Vec<&str> = runs.iter().map(|r| r.0.as_str()).collect();
        let mut want = Vec::new();
        for case in CASES {
            for model in MODELS {
                want.push(format!("{case}.{model}"));
            }
        }
        assert_eq!(names, want);
        for (name, r) in &runs {
            assert!(r.cases.is_empty());
            let crate::scenario::ControllerConfig::SoftRotary(ctrl) = &r.controller else {
                panic!("{name}: not the soft-rotary controller");
            };
            let fixed = name.ends_with("fixed");
            assert_eq!(
                ctrl.volume_mode,
                if fixed {
                    VolumeModeKind::Fixed
                } else {
                    VolumeModeKind::Variable
                }
            );
            let crate::scenario::PlantConfig::SoftRotary(p) = &r.plant else {
                panic!("{name}: not the soft-rotary plant");
            };
            let loaded = name.starts_with('b');
            assert_eq!(p.load_nm, if loaded { 0.5 } else { 0.0 }, "{name}");
            let kinds: Vec<String> = r.faults.iter().map(|f| format!("{:?}", f.kind)).collect();
            let expected = match &name[..2] {
                "a2" | "b2" => 1,
                _ => 0,
            };
            assert_eq!(r.faults.len(), expected, "{name}: {kinds:?}");
            // Everything not patched is the base file's.
            assert_eq!(r.reference, c.reference);
            assert_eq!(r.sensors, c.sensors);
            assert_eq!(ctrl.k_p, 1.5e3 * 180.0 / std::f64::consts::PI);
        }
    }

    #[test]
    fn deep_merge_merges_tables_and_replaces_the_rest() {
        let mut base: toml::Table =
            toml::from_str("a = 1\nl = [1, 2]\n[t]\nx = 1\ny = 2\n[t.u]\nz = 3\n").unwrap();
        let patch: toml::Table = toml::from_str("l = [3]\n[t]\ny = 5\n[t.u]\nw = 4\n").unwrap();
        deep_merge(&mut base, &patch);
        let want: toml::Table =
            toml::from_str("a = 1\nl = [3]\n[t]\nx = 1\ny = 5\n[t.u]\nz = 3\nw = 4\n").unwrap();
        assert_eq!(base, want);
    }

    #[test]
    fn a_bad_case_patch_names_its_key() {
        let mut c = scenario(&[]);
        let patch: toml::Table = toml::from_str("controller = { k = -1.0 }").unwrap();
        c.cases.insert("a1.fixed".into(), patch);
        let cfg = c.expand_cases().unwrap();
        let (_, a1) = cfg.iter().find(|x| x.0 == "a1.fixed").unwrap();
        let e = Simulation::new(a1).unwrap_err();
        assert_eq!(e.key, "controller.k");
        let e = run_cases(&c, |_, s| s.run_unlogged(RunOptions::default())).unwrap_err();
        assert_eq!(e.key, "cases.a1.fixed.controller.k");
        let patch: toml::Table =
            toml::from_str("controller = { volume_mode = \"rigid\" }").unwrap();
        c.cases.insert("a1.fixed".into(), patch);
        let e = c.expand_cases().unwrap_err();
        assert!(
            e.key.starts_with("cases.a1.fixed.controller"),
            "{}: {}",
            e.key,
            e.reason
        );
        c.cases.remove("a1.fixed");
        c.cases.insert("bad name".into(), toml::Table::new());
        assert_eq!(c.expand_cases().unwrap_err().key, "cases");
    }

    /// Short runs (4.5 s per case: the a2 disturbance from 2 s, the b2 load step at 4 s) end to end: all 48 Table I keys, finite
    /// and in plausible ranges; the fixed-volume model ignores the ToF, so
    /// its a1 and a2 runs are identical, while the variable-volume a2 run
    /// sees the disturbance; the b2 load step is recorded.
    #[test]
    fn short_scenario_gives_every_metric_key() {
        let c = scenario(&["duration_s=4.5"]);
        let s = run_all(&c);
        for case in CASES {
            for model in MODELS {
                for k in KEYS {
                    let key = format!("{case}.{model}.{k}");
                    let v = s.metrics.get(&key).copied().unwrap_or(f64::NAN);
                    assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
                }
                let pwm = s.metrics[&format!("{case}.{model}.pwm_rms")];
                assert!(pwm > 0.0 && pwm <= 1.0, "{case}.{model}: {pwm}");
            }
        }
        let m = |k: &str| s.metrics[k];
        assert_eq!(m("a1.fixed.pwm_rms"), m("a2.fixed.pwm_rms"));
        assert_ne!(m("a1.variable.pwm_rms"), m("a2.variable.pwm_rms"));
        assert_eq!(s.ticks, 8 * 4500);
        assert!(s
            .faults
            .iter()
            .any(|f| format!("{f:?}").contains("load_step")));
    }

    /// Acceptance of issue 5: rotation RMSE <= 1.4 deg in all eight full
    /// runs (12 s, 3 cycles each), with noise and model mismatch on. Prints
    /// the Table I comparison.
    #[test]
    fn full_scenario_meets_the_rotation_rmse_target() {
        let s = run_all(&scenario(&[]));
        println!("run     model    rot MAE  rot RMSE  P MAE  P RMSE  u MA   u RMS");
        for case in CASES {
            for model in MODELS {
                let m = |k: &str| s.metrics[&format!("{case}.{model}.{k}")];
                println!(
                    "{case}      {model:8} {:.3}    {:.3}     {:.3}  {:.3}   {:.3}  {:.3}",
                    m("rotation_mae_deg"),
                    m("rotation_rmse_deg"),
                    m("pressure_mae_kpa"),
                    m("pressure_rmse_kpa"),
                    m("pwm_ma"),
                    m("pwm_rms")
                );
                assert!(
                    m("rotation_rmse_deg") <= 1.4,
                    "{case}.{model}: {}",
                    m("rotation_rmse_deg")
                );
                // The chamber pressure stays in [atmosphere, regulator].
                assert!(m("pressure_min_abs_kpa") >= 101.325 * (1.0 - 1e-6));
                assert!(m("pressure_max_abs_kpa") <= 200.0 * (1.0 + 1e-6));
                // One valve at a time: the two duties add up to the PWM.
                assert!((m("u1_mean_abs") + m("u2_mean_abs") - m("pwm_ma")).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn config_validation_names_the_key() {
        let ok = SoftRotaryControllerConfig::seed001(VolumeModeKind::Fixed);
        assert!(ok.core_config().is_ok());
        let e = SoftRotaryControllerConfig {
            k_c1_l_per_s_bar: 0.6,
            ..ok
        }
        .core_config()
        .unwrap_err();
        assert_eq!(e.key, "k_c1_l_per_s_bar");
        let e = SoftRotaryControllerConfig {
            p_d_max_abs_pa: 1.0e4,
            ..ok
        }
        .core_config()
        .unwrap_err();
        assert_eq!(e.key, "p_d_max_abs_pa");
        let e = SoftRotaryControllerConfig {
            epsilon: f64::NAN,
            ..ok
        }
        .core_config()
        .unwrap_err();
        assert_eq!(e.key, "epsilon");
        // The file's controller is the seed's preset.
        let c = scenario(&[]);
        let crate::scenario::ControllerConfig::SoftRotary(f) = c.controller else {
            panic!()
        };
        let preset = SoftRotaryControllerConfig::seed001(VolumeModeKind::Variable);
        assert!((f.k_p - preset.k_p).abs() < 1e-9);
        assert!((f.k_c1_l_per_s_bar - preset.k_c1_l_per_s_bar).abs() < 1e-12);
        assert!((f.k_c0_l_per_s_bar - preset.k_c0_l_per_s_bar).abs() < 1e-12);
        assert!((f.delta_v_max_m3_s - preset.delta_v_max_m3_s).abs() < 1e-18);
        assert_eq!(f.adaptation_gain, preset.adaptation_gain);
    }

    /// The adapter on its own: measurements are held across `None` (the
    /// ToF's `None` goes through as "no sample"), the duties go to `u1`,
    /// `u2` (at most one open), `pwm` is their sum, the estimates are the
    /// core's `^gamma`, and the fixed-volume mode reports its constant
    /// volume.
    #[test]
    fn adapter_maps_measurements_commands_and_diagnostics() {
        let names = ["theta_ref".to_owned(), "theta_ref_dot".to_owned()];
        let plant = ["pressure", "theta", "tof", "p_reg"];
        let ctx = ControllerContext {
            control_period_s: 1e-3,
            reference_names: &names,
            plant_signal_names: &plant,
            command_names: &["u1", "u2"],
            seed: 0,
        };
        for mode in [VolumeModeKind::Fixed, VolumeModeKind::Variable] {
            let cfg = SoftRotaryControllerConfig::seed001(mode);
            let mut c = SoftRotaryController::new(&cfg, &ctx).unwrap();
            let mut core = SoftRotary::new(cfg.core_config().unwrap()).unwrap();
            assert_eq!(c.measurement_names(), ["theta", "pressure", "p_reg", "tof"]);
            let diag = c.diagnostic_names();
            let at = |n: &str| diag.iter().position(|d| d == n).unwrap();
            let (mut cmd, mut est, mut dg) = ([0.0; 2], [0.0; 2], vec![0.0; diag.len()]);
            let p0 = 1.3e5;
            for k in 0..200 {
                let t = k as f64 * 1e-3;
                // theta and pressure arrive on even ticks only, ToF every 33.
                let th = 0.4 + 0.1 * t;
                let p = p0 + 1e4 * t;
                let fresh = k % 2 == 0;
                let meas = [
                    fresh.then_some(th),
                    fresh.then_some(p),
                    Some(2.0e5),
                    (k % 33 == 0).then_some(0.1),
                ];
                let reference = [0.5, 0.2];
                c.update(
                    &ControlInput {
                        t,
                        reference: &reference,
                        measurements: &meas,
                    },
                    &mut ControlOutput {
                        commands: &mut cmd,
                        estimates: &mut est,
                        diagnostics: &mut dg,
                    },
                );
                // The same tick by hand on the core controller.
                let held = if fresh { k } else { k - 1 } as f64 * 1e-3;
                let o = core.update(
                    &SoftRotaryMeasurement {
                        theta_rad: 0.4 + 0.1 * held,
                        pressure: p0 + 1e4 * held,
                        p_reg: 2.0e5,
                        tof_distance: (k % 33 == 0).then_some(0.1),
                    },
                    &SoftRotaryReference {
                        theta_rad: 0.5,
                        theta_rate_rad_s: 0.2,
                    },
                    1e-3,
                );
                assert_eq!(cmd, [o.u1, o.u2], "tick {k}");
                assert!(cmd[0] == 0.0 || cmd[1] == 0.0);
                assert_eq!(dg[at("pwm")], o.u1 + o.u2);
                assert_eq!(dg[at("p_d")], o.diag.p_d);
                assert_eq!(dg[at("s")], o.diag.s);
                assert_eq!(est, o.diag.gamma_hat);
                if mode == VolumeModeKind::Fixed {
                    assert_eq!(dg[at("volume")], cfg.fixed_volume_m3);
                    assert_eq!(dg[at("tof_outcome")], 0.0);
                } else if k % 33 == 0 {
                    assert_ne!(dg[at("tof_outcome")], 0.0);
                }
            }
        }
    }
}
