//! Per-tick cost of the two-cylinder `SyncPair` (two ARC motion, two ARC
//! pressure controllers and the synchronisation PID), f64 and f32, through
//! `update` (output returned by value) and `update_into` (one output
//! reused in place, as a firmware loop would).
//!
//! Inputs: 1024 ticks of measurements along a 1 Hz sine reference, the two
//! cylinders offset from each other and from the reference by a few tenths
//! of a millimetre, with seeded noise, so every branch of the law runs.
//!
//! `cargo bench --bench control_sync_pair -- --warm-up-time 1 --measurement-time 3`

mod support;

use criterion::Criterion;
use pneu::core::consts::P_ATM;
use pneu::core::control::arc_pressure::{CylinderMeasurement, PressureReference};
use pneu::core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairOutput, SyncPairReference};
use pneu::core::trajectory::{Sine, SineConfig, Trajectory};
use pneu::core::Real;
use pneu_testkit::XorShift64;
use std::hint::black_box;

const SAMPLES: usize = 1024;

type Tick<T> = ([CylinderMeasurement<T>; 2], SyncPairReference<T>);

fn inputs<T: Real>() -> Vec<Tick<T>> {
    let sine = Sine::new(SineConfig {
        amplitude: T::of(0.05),
        frequency_hz: T::of(1.0),
        phase: T::zero(),
        offset: T::of(0.25),
    })
    .unwrap();
    let counter = PressureReference::constant_gauge(T::of(2.0e5), T::of(P_ATM));
    let mut rng = XorShift64(0x2545_f491_4f6c_dd1d);
    let mut noise = move || rng.next_centred();
    (0..SAMPLES)
        .map(|k| {
            let t = T::of(k as f64 * 1e-3);
            let r = sine.sample(t);
            let m = |offset: f64, n: f64| CylinderMeasurement {
                x: r.pos + T::of(offset + 1e-5 * n),
                v: r.vel,
                p_a: T::of(3.2e5 + 2.0e4 * n),
                p_b: counter.p + T::of(500.0 * n),
                p_s: T::of(5.0e5 + P_ATM),
            };
            (
                [m(3e-4, noise()), m(-2e-4, noise())],
                SyncPairReference { motion: r, counter },
            )
        })
        .collect()
}

fn bench_one<T: Real>(c: &mut Criterion, name: &str) {
    let ticks = inputs::<T>();
    let mut pair = SyncPair::new(SyncPairConfig::<T>::sync_paper()).unwrap();
    let dt = T::of(1e-3);
    support::cycled(
        c,
        &format!("sync_pair_tick_{name}"),
        &ticks,
        |_, (meas, r)| {
            black_box(&pair.update(black_box(meas), black_box(r), dt));
        },
    );
    // The same ticks through `update_into`, one output reused in place.
    let mut pair = SyncPair::new(SyncPairConfig::<T>::sync_paper()).unwrap();
    let mut out = SyncPairOutput::default();
    support::cycled(
        c,
        &format!("sync_pair_tick_into_{name}"),
        &ticks,
        |_, (meas, r)| {
            pair.update_into(black_box(meas), black_box(r), dt, &mut out);
            black_box(&out);
        },
    );
}

/// The same ticks through the commands-only `update_commands` (the same
/// commands and state as `update`, without the diagnostics), f64.
fn bench_commands(c: &mut Criterion) {
    let mut pair = SyncPair::new(SyncPairConfig::sync_paper()).unwrap();
    let id = "sync_pair_tick_commands_only_f64";
    support::cycled(c, id, &inputs(), |_, (meas, r)| {
        black_box(pair.update_commands(black_box(meas), black_box(r), 1e-3));
    });
}

support::full_and_commands_main!(bench_one, bench_commands);
