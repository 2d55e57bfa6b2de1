//! Per-tick cost of the FSBASMC + H-infinity controller (pneu-core
//! `control::fsbasmc`) with H = 5 harmonics, on seeded inputs: the VERT
//! preset (encoder-only derivatives through the state-variable filter)
//! tracking the 200 mm / 2 s path with a noisy, lagging measurement.
//!
//! `cargo bench --bench control_fsbasmc -- --warm-up-time 1 --measurement-time 3`

mod support;

use criterion::Criterion;
use pneu::core::control::fsbasmc::{Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu::core::trajectory::{Poly5, Poly5Config, RefSample, Trajectory};
use pneu::core::Real;
use pneu_testkit::SplitMix64;
use std::hint::black_box;

/// Seeded inputs cycled through by every benchmark.
const SAMPLES: usize = 2048;

/// Measurement and reference samples along the path, 1 ms apart: the
/// position lags by a few mm with 10 um of noise.
fn inputs<T: Real>() -> Vec<(FsbasmcMeasurement<T>, RefSample<T>)> {
    let traj = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let mut rng = SplitMix64(2);
    (0..SAMPLES)
        .map(|k| {
            let t = k as f64 * 1.0e-3;
            let r = traj.sample(t);
            let y = r.pos - 2.0e-3 * (3.0 * t).sin() + 1.0e-5 * rng.next_signed();
            (FsbasmcMeasurement::position(T::of(y)), RefSample::of(r))
        })
        .collect()
}

/// The controller starts from rest at every pass over the inputs.
fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let mut ctl = Fsbasmc::<T, 5>::new(FsbasmcConfig::<T>::vert_paper()).unwrap();
    let dt = T::of(1.0e-3);
    let id = format!("fsbasmc_h5_tick_{name}");
    support::cycled(c, &id, &inputs::<T>(), |k, (m, r)| {
        if k == 0 {
            ctl.reset();
        }
        black_box(ctl.update(black_box(m), black_box(r), black_box(dt)))
    });
}

/// The same ticks through the commands-only `update_commands` (the same
/// commands and state as `update`, without the diagnostics), f64.
fn bench_commands(c: &mut Criterion) {
    let mut ctl = Fsbasmc::<f64, 5>::new(FsbasmcConfig::vert_paper()).unwrap();
    support::cycled(
        c,
        "fsbasmc_h5_tick_commands_only_f64",
        &inputs(),
        |k, (m, r)| {
            if k == 0 {
                ctl.reset();
            }
            black_box(ctl.update_commands(black_box(m), black_box(r), black_box(1.0e-3)))
        },
    );
}

support::full_and_commands_main!(bench_type, bench_commands);
