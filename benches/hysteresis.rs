//! MPI hysteresis per-sample cost (SOFT Table II, 10 play + 10 deadzone
//! operators): forward + inverse per sample (and each alone), f64 and f32, on
//! a seeded random walk of pressures (kPa). Goal for f64 forward + inverse:
//! docs/performance.md. Run with
//! `cargo bench --bench hysteresis -- --warm-up-time 1 --measurement-time 3`.

use criterion::{criterion_group, criterion_main, Criterion};
use pneu::core::hysteresis::{Mpi, MpiInverse, MpiParams};
use pneu::core::Real;
use pneu_testkit::Lcg64;
use std::hint::black_box;

const LEN: usize = 4096;

/// Seeded random walk in [0, 70] kPa (LCG, no extra dependency).
fn inputs<T: Real>() -> Vec<T> {
    Lcg64::mmix(0x5eed_0001)
        .walk(LEN, 0.0, 70.0, 6.0)
        .into_iter()
        .map(T::of)
        .collect()
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let params = MpiParams::<T, 10, 10>::soft_table2_kpa_deg();
    let xs = inputs::<T>();
    let mut group = c.benchmark_group("mpi_10x10");

    let mut fwd = Mpi::new(params).unwrap();
    let mut inv = MpiInverse::new(params).unwrap();
    let mut i = 0usize;
    group.bench_function(format!("forward_inverse/{name}"), |b| {
        b.iter(|| {
            let x = xs[i & (LEN - 1)];
            i += 1;
            inv.inverse(fwd.forward(black_box(x)))
        })
    });

    let mut fwd = Mpi::new(params).unwrap();
    let mut i = 0usize;
    group.bench_function(format!("forward/{name}"), |b| {
        b.iter(|| {
            let x = xs[i & (LEN - 1)];
            i += 1;
            fwd.forward(black_box(x))
        })
    });

    let mut inv = MpiInverse::new(params).unwrap();
    let mut f = Mpi::new(params).unwrap();
    let zs: Vec<T> = xs.iter().map(|&x| f.forward(x)).collect();
    let mut i = 0usize;
    group.bench_function(format!("inverse/{name}"), |b| {
        b.iter(|| {
            let z = zs[i & (LEN - 1)];
            i += 1;
            inv.inverse(black_box(z))
        })
    });
    group.finish();
}

fn mpi(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches, mpi);
criterion_main!(benches);
