//! Per-tick latency of the soft rotary ARC controller (SOFT Fig. 3,
//! eq. 16-24): one `update` including the MPI inverse (Table II, 10 + 10
//! operators) and its slope, the rotation-rate filter, the ToF volume
//! estimator (predict every tick, a sample every 33rd tick), the ARC law
//! and the projection step; variable-volume mode, f64 and f32. Goal:
//! docs/performance.md.
//!
//! Inputs are seeded: a 0.25 Hz rotation between 20 and 80 deg with a lag
//! and xorshift noise on the rotation (0.05 deg), the pressure (200 Pa) and
//! the ToF distance (2 mm), so that both valves and the adaptation run.
//!
//! `cargo bench --bench control_soft_rotary -- --warm-up-time 1 --measurement-time 3`

mod support;

use criterion::Criterion;
use pneu::core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference,
};
use pneu::core::Real;
use pneu_testkit::XorShift64Star;
use std::hint::black_box;

const N: usize = 4096;
const DEG: f64 = std::f64::consts::PI / 180.0;

fn inputs<T: Real>() -> Vec<(SoftRotaryMeasurement<T>, SoftRotaryReference<T>)> {
    let mut rng = XorShift64Star(0x9E37_79B9_7F4A_7C15);
    let mut noise = move || rng.next_gauss4();
    let w = std::f64::consts::TAU * 0.25;
    let mut ticks = Vec::with_capacity(N);
    for k in 0..N {
        let t = k as f64 * 1e-3;
        let th_d = (50.0 - 30.0 * (w * t).cos()) * DEG;
        let th = (50.0 - 30.0 * (w * (t - 0.02)).cos()) * DEG + 0.05 * DEG * noise();
        let p = 1.2e5 + 0.3e5 * (1.0 - (w * (t - 0.02)).cos()) + 200.0 * noise();
        let tof = (k % 33 == 0).then(|| T::of(0.085 + 0.0286 * th + 0.002 * noise()));
        let meas = SoftRotaryMeasurement {
            theta_rad: T::of(th),
            pressure: T::of(p),
            p_reg: T::of(2.0e5),
            tof_distance: tof,
        };
        let reference = SoftRotaryReference {
            theta_rad: T::of(th_d),
            theta_rate_rad_s: T::of(30.0 * DEG * w * (w * t).sin()),
            theta_accel_rad_s2: Default::default(),
        };
        ticks.push((meas, reference));
    }
    ticks
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let mut ctrl = SoftRotary::new(SoftRotaryConfig::<T>::soft_paper()).unwrap();
    let dt = T::of(1e-3);
    let id = format!("soft_rotary tick {name}");
    support::cycled(c, &id, &inputs::<T>(), |_, (meas, reference)| {
        let o = ctrl.update(black_box(meas), black_box(reference), black_box(dt));
        black_box((o.u1, o.u2))
    });
}

/// The same ticks through the commands-only `update_commands` (the same
/// commands and state as `update`, without the diagnostics), f64.
fn bench_commands(c: &mut Criterion) {
    let mut ctrl = SoftRotary::new(SoftRotaryConfig::soft_paper()).unwrap();
    let id = "soft_rotary tick commands-only f64";
    support::cycled(c, id, &inputs(), |_, (meas, reference)| {
        black_box(ctrl.update_commands(black_box(meas), black_box(reference), black_box(1e-3)))
    });
}

support::full_and_commands_main!(bench_type, bench_commands);
