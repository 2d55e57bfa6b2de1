//! Records the input trace that the firmware example replays
//! (`firmware/trace.bin`): 2000 ticks at 1 kHz of two closed loops run on
//! the host in f64, pneu-sim's plants under pneu-core's controllers:
//!
//! - the soft rotary actuator (`pneu_sim::plant::soft_rotary`, the
//!   soft-rotary scenario's true plant) under [`SoftRotary`] (SOFT
//!   preset, variable volume), tracking `theta_d = 50 deg - 30 deg cos(2 pi
//!   0.5 t)` (one full 20 -> 80 -> 20 deg cycle in the 2 s, so both valves
//!   and both branches of the hysteresis act); encoder quantised to 1e-3
//!   rad, pressures with 200 Pa noise, ToF at 30 Hz with 2 mm noise;
//! - one DGPIL-25-500 class cylinder (`pneu_sim::plant::cylinder`, SYNC
//!   preset with two valves, from rest at x = 0, both chambers at 0.2
//!   MPa gauge) under [`ArcMotion`] on chamber A and [`ArcPressure`] on
//!   chamber B (SYNC presets, `C_q^` shared as in `SyncPair`), tracking
//!   SYNC's smooth step to 0.3 m with the 0.2 MPa gauge counter
//!   pressure; position quantised to 5 um, velocity with 1 mm/s noise,
//!   pressures with 300 Pa noise.
//!
//! Noise is a seeded SplitMix64 (uniform, same amplitude as the standard
//! deviations above), so the trace is reproducible bit for bit. The trace
//! holds what the controllers were given (measurements and references,
//! rounded to f32); the firmware replays them open loop in f32.
//!
//! Regenerate (from the repository root):
//! `cargo run --release --example firmware_trace -- firmware/trace.bin`

#[path = "../firmware/replay/src/trace.rs"]
#[allow(dead_code)]
mod trace;

use pneu::core::consts::P_ATM;
use pneu::core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu::core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu::core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu::core::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};
use pneu::sim::plant::cylinder::{CylinderPlant, CylinderPlantConfig, InitialState};
use pneu::sim::plant::soft_rotary::{SoftRotaryPlant, SoftRotaryPlantConfig};
use pneu::sim::plant::PlantModel;
use pneu::sim::rk4::{Rk4, Rk4Config};
use pneu_testkit::SplitMix64;
use std::f64::consts::PI;
use trace::Tick;

const TICKS: usize = 2000;
const RATE_HZ: f64 = 1000.0;

/// A plant's signals by name.
struct Signals<'a> {
    names: &'a [&'static str],
    values: Vec<f64>,
}
impl Signals<'_> {
    fn get(&self, name: &str) -> f64 {
        let i = self
            .names
            .iter()
            .position(|n| *n == name)
            .unwrap_or_else(|| panic!("plant has no signal {name}"));
        self.values[i]
    }
}

fn read(plant: &dyn PlantModel) -> Signals<'_> {
    let names = plant.signal_names();
    let mut values = vec![0.0; names.len()];
    plant.read_signals(&mut values);
    Signals { names, values }
}

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "firmware/trace.bin".to_owned());
    let dt = 1.0 / RATE_HZ;
    let rk = Rk4::new(Rk4Config {
        control_rate_hz: RATE_HZ,
        substeps: 10,
    })
    .expect("rk4 config");
    let mut rng = SplitMix64(0x5eed_f1a6);

    // Soft rotary loop.
    let mut rotary = SoftRotaryPlant::new(&SoftRotaryPlantConfig::default_true()).expect("plant");
    let mut soft = SoftRotary::new(SoftRotaryConfig::<f64>::soft_paper()).expect("controller");
    // Cylinder loop.
    let mut cyl_config = CylinderPlantConfig::dgpil_25_500();
    cyl_config.initial = InitialState {
        x: 0.0,
        v: 0.0,
        p_a: P_ATM + 2.0e5,
        p_b: P_ATM + 2.0e5,
    };
    let mut cylinder = CylinderPlant::new(&cyl_config).expect("plant");
    let mut motion = ArcMotion::new(ArcMotionConfig::<f64>::sync_paper()).expect("controller");
    let mut pressure =
        ArcPressure::new(ArcPressureConfig::<f64>::sync_paper()).expect("controller");
    let step = SmoothStep::new(SmoothStepConfig::<f64>::sync_paper()).expect("trajectory");
    let counter = PressureReference::constant_gauge(2.0e5, P_ATM);

    let mut bytes = Vec::with_capacity(trace::HEADER_BYTES + TICKS * trace::TICK_BYTES);
    bytes.extend_from_slice(&trace::header(TICKS as u32, dt as f32));
    let mut tof_slot = -1i64;
    for k in 0..TICKS {
        let t = k as f64 * dt;

        let s = read(&rotary);
        let slot = (t * 30.0).floor() as i64;
        let tof = if slot != tof_slot {
            tof_slot = slot;
            Some(s.get("tof") + 2.0e-3 * rng.next_signed())
        } else {
            None
        };
        let rot_meas = SoftRotaryMeasurement {
            theta_rad: (s.get("theta") / 1.0e-3).round() * 1.0e-3,
            pressure: s.get("pressure") + 200.0 * rng.next_signed(),
            p_reg: s.get("p_reg") + 200.0 * rng.next_signed(),
            tof_distance: tof,
        };
        let w = 2.0 * PI * 0.5;
        let rot_ref = SoftRotaryReference {
            theta_rad: (50.0 - 30.0 * (w * t).cos()) * PI / 180.0,
            theta_rate_rad_s: 30.0 * w * (w * t).sin() * PI / 180.0,
            theta_accel_rad_s2: Default::default(),
        };
        let o = soft.update_commands(&rot_meas, &rot_ref, dt);
        rotary
            .advance(&rk, t, &o.command)
            .expect("soft rotary plant");

        let c = read(&cylinder);
        let cyl_meas = CylinderMeasurement {
            x: (c.get("x") / 5.0e-6).round() * 5.0e-6,
            v: c.get("v") + 1.0e-3 * rng.next_signed(),
            p_a: c.get("p_a") + 300.0 * rng.next_signed(),
            p_b: c.get("p_b") + 300.0 * rng.next_signed(),
            p_s: c.get("p_s") + 300.0 * rng.next_signed(),
        };
        let x_d = step.sample(t);
        let m = motion.update_commands(
            &cyl_meas,
            &ArcMotionReference {
                motion: x_d,
                counter,
            },
            dt,
        );
        pressure.set_flow_coefficient(motion.flow_coefficient());
        let p = pressure.update_commands(&cyl_meas, &counter, dt);
        cylinder
            .advance(&rk, t, &[m.command[0], p.command[0]])
            .expect("cylinder plant");

        let f = |x: f64| x as f32;
        let tick = Tick {
            theta: f(rot_meas.theta_rad),
            pressure: f(rot_meas.pressure),
            p_reg: f(rot_meas.p_reg),
            tof: rot_meas.tof_distance.map(f),
            theta_d: f(rot_ref.theta_rad),
            theta_d_rate: f(rot_ref.theta_rate_rad_s),
            x: f(cyl_meas.x),
            v: f(cyl_meas.v),
            p_a: f(cyl_meas.p_a),
            p_b: f(cyl_meas.p_b),
            p_s: f(cyl_meas.p_s),
            x_d: [f(x_d.pos), f(x_d.vel), f(x_d.acc), f(x_d.jerk)],
            p_bd: f(counter.p),
            p_bd_rate: f(counter.rate),
        };
        bytes.extend_from_slice(&tick.to_bytes());
    }
    let end_rot = read(&rotary);
    let end_cyl = read(&cylinder);
    std::fs::write(&path, &bytes).unwrap_or_else(|e| panic!("write {path}: {e}"));
    println!(
        "wrote {path}: {TICKS} ticks, {} bytes; host f64 loop at the end: theta {:.2} deg (ref {:.2}), x {:.4} m (ref {:.4})",
        bytes.len(),
        end_rot.get("theta") * 180.0 / PI,
        50.0 - 30.0 * (2.0 * PI * 0.5 * (TICKS as f64 * dt)).cos(),
        end_cyl.get("x"),
        step.sample(TICKS as f64 * dt).pos,
    );
}
