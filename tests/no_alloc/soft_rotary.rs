//! The soft rotary ARC controller's per-tick path allocates nothing
//! (SOFT): good ticks with and without a ToF sample, rejected ToF
//! spikes, bad ticks, recovery, retuning and reset, in both volume modes,
//! f64 and f32, counted with an instrumented global allocator.
//!
//! The quietest of five repetitions must show zero allocations
//! ([`pneu_testkit::alloc::quietest`]).

use pneu::core::control::soft_rotary::{
    SoftRotary, SoftRotaryConfig, SoftRotaryMeasurement, SoftRotaryReference, VolumeMode,
};
use pneu::core::volume::FusedVolumeConfig;
use pneu::core::Real;
use pneu_testkit::alloc::quietest;
use std::hint::black_box;

/// Runs 600 ticks of a crude loop (a first-order pressure model is enough
/// to exercise both valves) plus the non-finite and retuning paths; returns
/// a checksum.
fn exercise<T: Real>(ctrl: &mut SoftRotary<T>, config: SoftRotaryConfig<T>) -> f64 {
    let mut p = 1.3e5f64;
    let mut sum = 0.0;
    for k in 0..600usize {
        let t = k as f64 * 1e-3;
        let th_d = 0.8 + 0.5 * (6.0 * t).sin();
        let tof = match k % 33 {
            0 => Some(T::of(0.10 + 0.02 * (6.0 * t).sin())),
            // A spike, gated out.
            16 if k > 300 => Some(T::of(0.082)),
            _ => None,
        };
        let mut meas = SoftRotaryMeasurement {
            theta_rad: T::of((p - 1.013e5) / 4.0e4),
            pressure: T::of(p),
            p_reg: T::of(2.0e5),
            tof_distance: tof,
        };
        let mut dt = T::of(1e-3);
        if k % 97 == 50 {
            meas.pressure = T::of(f64::NAN);
        }
        if k % 131 == 70 {
            dt = T::of(0.0);
        }
        let r = SoftRotaryReference {
            theta_rad: T::of(th_d),
            theta_rate_rad_s: T::of(3.0 * (6.0 * t).cos()),
            theta_accel_rad_s2: Default::default(),
        };
        let o = ctrl.update(black_box(&meas), black_box(&r), black_box(dt));
        let (u1, u2) = (o.u1.to_f64(), o.u2.to_f64());
        p += 1e-3 * (4.0e6 * u1 - 4.0e6 * u2);
        p = p.clamp(1.02e5, 1.99e5);
        sum += u1 - u2 + o.diag.s.to_f64() * 1e-9;
        if k == 400 {
            let mut c = config;
            c.k = T::of(20.0);
            ctrl.set_config(c).unwrap();
            ctrl.set_config(config).unwrap();
        }
    }
    black_box(ctrl.state());
    ctrl.reset();
    sum
}

/// Allocations and reallocations of the quietest of five runs.
fn allocations<T: Real>(config: SoftRotaryConfig<T>) -> usize {
    let stats = quietest(
        5,
        || SoftRotary::new(config).unwrap(),
        |ctrl| {
            black_box(exercise(ctrl, config));
        },
    );
    stats.allocations + stats.reallocations
}

#[test]
fn soft_rotary_ticks_do_not_allocate() {
    let variable64 = SoftRotaryConfig::<f64>::soft_paper();
    let fixed64 = variable64.with_volume_mode(VolumeMode::Fixed { volume: 2.3e-5 });
    let variable32 = SoftRotaryConfig::<f32>::soft_paper();
    let mut fused64 =
        variable64.with_volume_mode(VolumeMode::Fused(FusedVolumeConfig::soft_paper()));
    fused64.rotation_lag = 0.05;
    let fused32 = variable32.with_volume_mode(VolumeMode::Fused(FusedVolumeConfig::soft_paper()));
    let counts = [
        allocations(variable64),
        allocations(fixed64),
        allocations(variable32),
        allocations(fused64),
        allocations(fused32),
    ];
    assert_eq!(counts, [0; 5], "allocations (quietest repetition)");
}
