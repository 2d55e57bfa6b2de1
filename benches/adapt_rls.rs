//! Per-tick cost of the projection adaptation law and of recursive least
//! squares (pneu-core `adapt`, `rls`), on seeded inputs.
//!
//! `cargo bench --bench adapt_rls -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use pneu::core::adapt::{Projection, ProjectionConfig, SMatrix, SVector};
use pneu::core::rls::{Rls, RlsConfig};
use pneu::core::Real;
use pneu_testkit::SplitMix64;
use std::hint::black_box;

/// Seeded inputs cycled through by every benchmark.
const SAMPLES: usize = 1024;

fn projection(c: &mut Criterion) {
    let mut rng = SplitMix64(1);
    let taus: Vec<SVector<f64, 2>> = (0..SAMPLES)
        .map(|_| SVector::from([rng.next_signed() * 50.0, rng.next_signed() * 50.0]))
        .collect();
    // SOFT's bounds on (K_c1, K_c0) and Gamma = 10 (appendix D); the
    // random push keeps the estimate on and off the bounds.
    let diag = ProjectionConfig::diagonal(
        [10.0, 10.0],
        [0.5661, 0.0073],
        [0.5750, 0.0684],
        [0.57, 0.03],
    );
    let mut p = Projection::new(diag).unwrap();
    let mut i = 0;
    c.bench_function("projection_update_n2_diag_f64", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(p.update(black_box(&taus[i]), black_box(1e-3)))
        })
    });
    let full = ProjectionConfig {
        gamma: SMatrix::<f64, 2, 2>::new(10.0, 4.0, 4.0, 5.0),
        ..diag
    };
    let mut p = Projection::new(full).unwrap();
    c.bench_function("projection_update_n2_full_f64", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            black_box(p.update(black_box(&taus[i]), black_box(1e-3)))
        })
    });
}

fn rls_inputs<T: Real, const N: usize>(seed: u64) -> Vec<(SVector<T, N>, T)> {
    let mut rng = SplitMix64(seed);
    let theta: SVector<f64, N> = SVector::from_fn(|_, _| rng.next_signed());
    (0..SAMPLES)
        .map(|_| {
            let phi: SVector<f64, N> = SVector::from_fn(|_, _| rng.next_signed());
            let y = phi.dot(&theta) + 0.01 * rng.next_signed();
            (phi.map(T::of), T::of(y))
        })
        .collect()
}

fn rls_config<T: Real, const N: usize>() -> RlsConfig<T, N> {
    RlsConfig {
        lambda: T::of(0.99),
        alpha: T::of(10.0),
        nu: T::of(0.1),
        p0: SVector::repeat(T::of(10.0)),
        p_max: T::of(1e3),
        q: T::zero(),
        theta_min: SVector::repeat(T::of(-10.0)),
        theta_max: SVector::repeat(T::of(10.0)),
        theta0: SVector::zeros(),
    }
}

fn bench_rls<T: Real, const N: usize>(c: &mut Criterion, name: &str) {
    let data = rls_inputs::<T, N>(N as u64);
    let mut rls = Rls::new(rls_config::<T, N>()).unwrap();
    let mut i = 0;
    c.bench_function(name, |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            let (phi, y) = &data[i];
            black_box(rls.update(black_box(phi), black_box(*y)))
        })
    });
}

fn rls(c: &mut Criterion) {
    bench_rls::<f64, 1>(c, "rls_update_n1_f64");
    bench_rls::<f64, 2>(c, "rls_update_n2_f64");
    bench_rls::<f64, 4>(c, "rls_update_n4_f64");
    bench_rls::<f32, 1>(c, "rls_update_n1_f32");
    bench_rls::<f32, 2>(c, "rls_update_n2_f32");
    bench_rls::<f32, 4>(c, "rls_update_n4_f32");

    let data = rls_inputs::<f64, 4>(4);
    let mut rls = Rls::new(rls_config::<f64, 4>()).unwrap();
    let mut i = 0;
    c.bench_function("rls_update_continuous_n4_f64", |b| {
        b.iter(|| {
            i = (i + 1) % SAMPLES;
            let (phi, y) = &data[i];
            black_box(rls.update_continuous(black_box(phi), black_box(*y), black_box(1e-3)))
        })
    });
}

criterion_group!(benches, projection, rls);
criterion_main!(benches);
