//! Per-tick cost of the FSBASMC + H-infinity controller (pneu-core
//! `control::fsbasmc`) with H = 5 harmonics, on seeded inputs: the VERT
//! preset (encoder-only derivatives through the state-variable filter)
//! tracking the 200 mm / 2 s path with a noisy, lagging measurement.
//!
//! `cargo bench --bench control_fsbasmc -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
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

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let data = inputs::<T>();
    let mut ctl = Fsbasmc::<T, 5>::new(FsbasmcConfig::<T>::vert_paper()).unwrap();
    let dt = T::of(1.0e-3);
    let mut i = 0;
    c.bench_function(&format!("fsbasmc_h5_tick_{name}"), |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            if i == 0 {
                ctl.reset();
            }
            let (m, r) = &data[i];
            black_box(ctl.update(black_box(m), black_box(r), black_box(dt)))
        })
    });
}

/// The same ticks through the commands-only `update_commands` (the same
/// commands and state as `update`, without the diagnostics), f64.
fn bench_commands(c: &mut Criterion) {
    let data = inputs::<f64>();
    let mut ctl = Fsbasmc::<f64, 5>::new(FsbasmcConfig::<f64>::vert_paper()).unwrap();
    let mut i = 0;
    c.bench_function("fsbasmc_h5_tick_commands_only_f64", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            if i == 0 {
                ctl.reset();
            }
            let (m, r) = &data[i];
            black_box(ctl.update_commands(black_box(m), black_box(r), black_box(1.0e-3)))
        })
    });
}

fn fsbasmc(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_commands(c);
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches, fsbasmc);
criterion_main!(benches);
