//! The SYNC controller in a scenario: pneu-core's
//! [`SyncPair`] (two ARC motion controllers on the chamber-A valves, two ARC
//! pressure controllers on the chamber-B valves, the synchronisation PID;
//! SYNC Fig. 2 and section III), run unchanged, as `[controller]` with
//! `kind = "sync_pair"`.
//!
//! ```toml
//! [controller]
//! kind = "sync_pair"
//! counter_pressure_gauge_pa = 2.0e5   # p_bd, gauge (SYNC: 0.2 MPa)
//! [controller.pair]                   # pneu_core SyncPairConfig, every field
//! share_flow_coefficient = true
//! [controller.pair.sync.pid]
//! ...
//! [controller.pair.cylinder1.motion]  # ArcMotionConfig: the NOMINAL model
//! ...
//! ```
//!
//! The adapter, per tick:
//!
//! - measurements (plant [`crate::plant::pair`]): `cyl{i}_x`, `cyl{i}_v`,
//!   `cyl{i}_p_a`, `cyl{i}_p_b`, `cyl{i}_p_s` for i = 1, 2 (SI, Pa abs) into
//!   `[CylinderMeasurement; 2]`; a tick without a reading keeps the last
//!   one for up to [`MAX_HOLD_S`](crate::scenario::controller::MAX_HOLD_S)
//!   (NaN before the first and after that, which the controllers treat as
//!   a bad sample: held command, then the safe command);
//! - reference: `x_ref`, `x_ref_dot`, `x_ref_ddot`, `x_ref_dddot` (the
//!   `smooth_step` reference) for both cylinders, and the constant counter
//!   pressure `p_atm + counter_pressure_gauge_pa` (p_atm of cylinder 1's
//!   motion config);
//! - commands `cyl1_valve_a`, `cyl1_valve_b`, `cyl2_valve_a`,
//!   `cyl2_valve_b` \[V\] (the pair's `commands[i] = [chamber A, chamber B]`);
//! - estimates `cyl{i}_d_f0` \[N\], `cyl{i}_d_pa0` [Pa/s], `cyl{i}_c_q` (-,
//!   the flow coefficient ratio), `cyl{i}_d_p0` [Pa/s] (the pressure
//!   controller's disturbance);
//! - diagnostics `cyl{i}_z1` \[m\], `cyl{i}_z2` [m/s], `cyl{i}_z3` \[Pa\],
//!   `cyl{i}_p_ad` [Pa abs], `cyl{i}_z_b` \[Pa\] (`p_b - p_bd`),
//!   `cyl{i}_du_a`, `cyl{i}_du_b` \[V\] (commands minus the valve's neutral
//!   voltage: the control input the metrics use), `cyl{i}_flags` (the fault
//!   flag bits of the cylinder's two controllers), `e_s` \[m\], `u_s` \[V\],
//!   `sync_held` (1 when the synchronisation integral was held).
//!
//! Metrics: `cyl{i}.max_abs_error_m`, `cyl{i}.rms_error_m`,
//! `cyl{i}.mean_abs_error_m` (true `x_i - x_d`); `sync.max_abs_error_m`,
//! `sync.rms_error_m`, `sync.mean_abs_error_m` (true `x_1 - x_2`);
//! `cyl{i}.u_rms`, `cyl{i}.u_mean_abs`, `cyl{i}.u_total_variation` (the
//! chamber-A (motion) valve input from neutral, V), the same with `u_b` for
//! the chamber-B valve; `cyl{i}.counter_pressure_max_abs_error_pa`,
//! `cyl{i}.counter_pressure_rms_error_pa` (measured `p_b - p_bd`).
//!
//! Unknown keys and errors: as every section holding a pneu-core config
//! ([`crate::config::core_section`], [`crate::config::core_error`]).

use crate::config;
use crate::error::SimConfigError;
use crate::metrics::{MetricSignal, MetricSpec, Sampling, Source, Stat};
use crate::scenario::controller::{
    ControlInput, ControlOutput, Controller, ControllerContext, HeldReading,
};
use pneu_core::control::arc_pressure::{CylinderMeasurement, PressureReference};
use pneu_core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu_core::trajectory::RefSample;
use serde::{Deserialize, Serialize};

/// The commands the plant must take, in this order.
pub const COMMANDS: [&str; 4] = [
    "cyl1_valve_a",
    "cyl1_valve_b",
    "cyl2_valve_a",
    "cyl2_valve_b",
];

/// Measurements per cylinder (`x`, `v`, `p_a`, `p_b`, `p_s`).
const PER: usize = 5;
/// Diagnostics per cylinder.
const DIAG_PER: usize = 8;

/// `[controller]` with `kind = "sync_pair"` (module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyncPairControllerConfig {
    /// Counter pressure p_bd of both chambers B, gauge \[Pa\], in (0, 1e6]
    /// (SYNC: 0.2 MPa).
    pub counter_pressure_gauge_pa: f64,
    /// The four controllers and the synchronisation PID, with their
    /// nominal plant models (pneu-core's [`SyncPairConfig`]).
    pub pair: SyncPairConfig<f64>,
}

impl SyncPairControllerConfig {
    /// SYNC's presets ([`SyncPairConfig::sync_paper`]) with a 0.2 MPa
    /// counter pressure.
    pub fn sync_paper() -> Self {
        Self {
            counter_pressure_gauge_pa: 2.0e5,
            pair: SyncPairConfig::sync_paper(),
        }
    }

    /// Deserialises the section (without `kind`), rejecting unknown keys
    /// ([`config::core_section`]).
    pub fn from_table(table: toml::Table) -> Result<Self, SimConfigError> {
        config::core_section(table)
    }
}

/// The adapter around [`SyncPair`] (module doc).
#[derive(Debug, Clone)]
pub struct SyncPairController {
    pair: SyncPair<f64>,
    dt: f64,
    counter: PressureReference<f64>,
    /// Indices of `x_ref` and its three derivatives in the reference.
    reference: [usize; 4],
    /// Last reading of each measurement (module doc order), held over
    /// missing ticks for at most `MAX_HOLD_S`.
    last: [HeldReading; 2 * PER],
    /// The valves' neutral voltages `[cyl1 a, cyl1 b, cyl2 a, cyl2 b]`.
    neutral: [f64; 4],
}

impl SyncPairController {
    /// Validates the config (errors `pair.cylinder2.motion.gains.k2`,
    /// `counter_pressure_gauge_pa`), resolves the reference signals and
    /// checks that the plant takes [`COMMANDS`].
    pub fn new(
        config: &SyncPairControllerConfig,
        ctx: &ControllerContext<'_>,
    ) -> Result<Self, SimConfigError> {
        let p = config::check_pos_max(
            "counter_pressure_gauge_pa",
            config.counter_pressure_gauge_pa,
            1e6,
        )?;
        let pair =
            SyncPair::new(config.pair).map_err(|e| config::core_error("pair", &e, &config.pair))?;
        ctx.expect_commands("kind", &COMMANDS)?;
        let c = &config.pair;
        let reference = [
            ctx.reference_index("kind", "x_ref")?,
            ctx.reference_index("kind", "x_ref_dot")?,
            ctx.reference_index("kind", "x_ref_ddot")?,
            ctx.reference_index("kind", "x_ref_dddot")?,
        ];
        Ok(Self {
            pair,
            dt: ctx.control_period_s,
            counter: PressureReference::constant_gauge(p, c.cylinder1.motion.p_atm),
            reference,
            last: [HeldReading::new(ctx.control_period_s); 2 * PER],
            neutral: [
                c.cylinder1.motion.valve.u_neutral,
                c.cylinder1.pressure.valve.u_neutral,
                c.cylinder2.motion.valve.u_neutral,
                c.cylinder2.pressure.valve.u_neutral,
            ],
        })
    }
}

impl Controller for SyncPairController {
    fn measurement_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for i in 1..=2 {
            for s in ["x", "v", "p_a", "p_b", "p_s"] {
                v.push(format!("cyl{i}_{s}"));
            }
        }
        v
    }

    fn estimate_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for i in 1..=2 {
            for s in ["d_f0", "d_pa0", "c_q", "d_p0"] {
                v.push(format!("cyl{i}_{s}"));
            }
        }
        v
    }

    fn diagnostic_names(&self) -> Vec<String> {
        let mut v = Vec::new();
        for i in 1..=2 {
            for s in ["z1", "z2", "z3", "p_ad", "z_b", "du_a", "du_b", "flags"] {
                v.push(format!("cyl{i}_{s}"));
            }
        }
        v.extend(["e_s".into(), "u_s".into(), "sync_held".into()]);
        v
    }

    /// The units of the module doc, per cylinder (`cyl{i}_` prefix) and for
    /// the pair.
    fn signal_description(&self, name: &str) -> Option<String> {
        let per_cylinder = |s: &str| -> Option<&'static str> {
            Some(match s {
                "d_f0" => "N (force disturbance estimate)",
                "d_pa0" => "Pa/s (chamber A pressure-rate disturbance estimate)",
                "c_q" => "flow coefficient ratio estimate (dimensionless)",
                "d_p0" => "Pa/s (the pressure controller's disturbance estimate)",
                "z1" => "m (z1 = x - x_d)",
                "z2" => "m/s (z2 = x' - x_r')",
                "z3" => "Pa (z3 = p_a - p_ad)",
                "p_ad" => "Pa absolute (desired chamber A pressure)",
                "z_b" => "Pa (p_b - p_bd)",
                "du_a" | "du_b" => "V (command minus the valve's neutral voltage)",
                "flags" => "the fault flag bits of the cylinder's two controllers",
                _ => return None,
            })
        };
        let pair = match name {
            "e_s" => Some("m (synchronisation error x_1 - x_2)"),
            "u_s" => Some("V (synchronisation correction)"),
            "sync_held" => Some("1 when the synchronisation integral was held, else 0"),
            _ => name
                .strip_prefix("cyl1_")
                .or_else(|| name.strip_prefix("cyl2_"))
                .and_then(per_cylinder),
        };
        pair.map(str::to_owned)
    }

    /// The synchronisation error `x_1 - x_2`, computed from both held
    /// positions.
    fn lost_reading_diagnostics(&self) -> Vec<String> {
        vec!["e_s".into()]
    }

    fn update(&mut self, input: &ControlInput<'_>, output: &mut ControlOutput<'_>) {
        let mut l = [f64::NAN; 2 * PER];
        for (i, held) in self.last.iter_mut().enumerate() {
            l[i] = held.update(input.measurements.get(i).copied().flatten());
        }
        let meas = |i: usize| CylinderMeasurement {
            x: l[PER * i],
            v: l[PER * i + 1],
            p_a: l[PER * i + 2],
            p_b: l[PER * i + 3],
            p_s: l[PER * i + 4],
        };
        let r = |k: usize| {
            input
                .reference
                .get(self.reference[k])
                .copied()
                .unwrap_or(f64::NAN)
        };
        let reference = SyncPairReference {
            motion: RefSample {
                pos: r(0),
                vel: r(1),
                acc: r(2),
                jerk: r(3),
            },
            counter: self.counter,
        };
        let out = self.pair.update(&[meas(0), meas(1)], &reference, self.dt);
        let cmds = [
            out.commands[0][0],
            out.commands[0][1],
            out.commands[1][0],
            out.commands[1][1],
        ];
        for (o, c) in output.commands.iter_mut().zip(cmds) {
            *o = c;
        }
        let mut est = [0.0; 8];
        let mut diag = [0.0; 2 * DIAG_PER + 3];
        for i in 0..2 {
            let m = &out.motion[i].diag;
            let p = &out.pressure[i].diag;
            est[4 * i..4 * i + 4].copy_from_slice(&[m.d_f0, m.d_pa0, m.c_q, p.d_p0]);
            diag[DIAG_PER * i..DIAG_PER * (i + 1)].copy_from_slice(&[
                m.z1,
                m.z2,
                m.z3,
                m.p_ad,
                p.z,
                cmds[2 * i] - self.neutral[2 * i],
                cmds[2 * i + 1] - self.neutral[2 * i + 1],
                f64::from((m.flags | p.flags).0),
            ]);
        }
        diag[2 * DIAG_PER..].copy_from_slice(&[
            out.sync.error,
            out.sync.correction,
            f64::from(u8::from(out.sync_held)),
        ]);
        for (o, v) in output.estimates.iter_mut().zip(est) {
            *o = v;
        }
        for (o, v) in output.diagnostics.iter_mut().zip(diag) {
            *o = v;
        }
    }

    fn metrics(&self) -> Vec<MetricSpec> {
        let mut v = Vec::new();
        for i in 1..=2 {
            let c = format!("cyl{i}");
            v.push(MetricSpec::tracking(
                &c,
                "m",
                1.0,
                Source::Plant(format!("cyl{i}_x")),
                Source::Reference("x_ref".into()),
            ));
        }
        v.push(MetricSpec {
            signal: MetricSignal::Difference(
                Source::Plant("cyl1_x".into()),
                Source::Plant("cyl2_x".into()),
            ),
            sampling: Sampling::EveryTick,
            outputs: vec![
                (Stat::MaxAbs, "sync.max_abs_error_m".into()),
                (Stat::Rms, "sync.rms_error_m".into()),
                (Stat::MeanAbs, "sync.mean_abs_error_m".into()),
            ],
            scale: 1.0,
        });
        for i in 1..=2 {
            let c = format!("cyl{i}");
            v.push(MetricSpec::control_input(
                &c,
                "u",
                Source::Diagnostic(format!("cyl{i}_du_a")),
            ));
            v.push(MetricSpec::control_input(
                &c,
                "u_b",
                Source::Diagnostic(format!("cyl{i}_du_b")),
            ));
            v.push(MetricSpec {
                signal: MetricSignal::Value(Source::Diagnostic(format!("cyl{i}_z_b"))),
                sampling: Sampling::EveryTick,
                outputs: vec![
                    (
                        Stat::MaxAbs,
                        format!("{c}.counter_pressure_max_abs_error_pa"),
                    ),
                    (Stat::Rms, format!("{c}.counter_pressure_rms_error_pa")),
                ],
                scale: 1.0,
            });
        }
        v
    }
}

#[cfg(test)]
mod tests;
