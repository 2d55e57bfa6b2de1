//! Per-call latency of the ToF volume estimator (SOFT eq. 10-11): one
//! Kalman `predict` + `update` (what a control tick costs when a ToF sample
//! arrives) and a `predict` alone (the ticks in between), in f64 and f32;
//! and of the encoder + ToF estimator (correction C18), `predict` +
//! `update` with a ToF sample and with none.
//!
//! Inputs are seeded: a 0.1 Hz motion of the preset actuator sampled with
//! 2 mm pseudo-random noise, one sample in 32 replaced by a spike so the
//! rejection branch runs too.
//!
//! `cargo bench --bench volume -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use pneu::core::volume::{
    FusedVolumeConfig, FusedVolumeEstimator, VolumeEstimator, VolumeEstimatorConfig,
};
use pneu::core::Real;
use pneu_testkit::XorShift64Star;
use std::hint::black_box;

const N: usize = 1024;

/// Seeded measurements [m]: xorshift64* noise (sum of 4 uniforms, about
/// gaussian) on 0.12 + 0.02 sin(2 pi 0.1 t), 30 Hz; every 32nd a spike.
fn inputs() -> [f64; N] {
    let mut rng = XorShift64Star(0x9E37_79B9_7F4A_7C15);
    let mut uniform = move || rng.next_f64();
    let mut z = [0.0; N];
    for (k, zk) in z.iter_mut().enumerate() {
        let t = k as f64 / 30.0;
        let noise = (uniform() + uniform() + uniform() + uniform() - 2.0) * 0.002 * 3f64.sqrt();
        *zk = 0.12 + 0.02 * (core::f64::consts::TAU * 0.1 * t).sin() + noise;
        if k % 32 == 31 {
            *zk += 0.03;
        }
    }
    z
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let zs: [T; N] = inputs().map(T::of);
    let dt = T::of(1.0 / 30.0);
    let tick = T::of(1e-3);
    let mut est = VolumeEstimator::new(VolumeEstimatorConfig::<T>::soft_paper()).unwrap();
    let mut i = 0usize;
    c.bench_function(&format!("volume kalman predict+update {name}"), |b| {
        b.iter(|| {
            i = (i + 1) % N;
            black_box(est.step(black_box(dt), Some(black_box(zs[i]))))
        })
    });
    c.bench_function(&format!("volume kalman predict {name}"), |b| {
        b.iter(|| {
            est.predict(black_box(tick));
            black_box(est.estimate().volume)
        })
    });
    // The encoder + ToF estimator: rotations on the preset's map (the ToF
    // inputs read as distances), a sample with each call or none.
    let thetas: [T; N] = inputs().map(|z| T::of(0.87 + (z - 0.12) * 30.0));
    let mut fused = FusedVolumeEstimator::new(FusedVolumeConfig::<T>::soft_paper()).unwrap();
    let rate = T::of(0.3);
    c.bench_function(&format!("volume fused predict+update {name}"), |b| {
        b.iter(|| {
            i = (i + 1) % N;
            black_box(fused.step(
                black_box(tick),
                black_box(thetas[i]),
                black_box(rate),
                Some(black_box(zs[i])),
            ));
            black_box(fused.estimate().volume_rate)
        })
    });
    c.bench_function(
        &format!("volume fused predict+update no sample {name}"),
        |b| {
            b.iter(|| {
                i = (i + 1) % N;
                black_box(fused.step(black_box(tick), black_box(thetas[i]), black_box(rate), None));
                black_box(fused.estimate().volume_rate)
            })
        },
    );
}

fn volume(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches, volume);
criterion_main!(benches);
