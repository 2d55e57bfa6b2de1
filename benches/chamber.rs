//! Per-call latency of the chamber models (one evaluation per iteration, on
//! a seeded sweep of operating points so the branch predictor sees variety).
use criterion::{criterion_group, criterion_main, Criterion};
use pneu_core::chamber::{Cylinder, CylinderConfig, Polytropic, PolytropicConfig};
use pneu_core::num::Real;
use pneu_testkit::Lcg64;
use std::hint::black_box;

fn points() -> Vec<(f64, f64, f64, f64)> {
    // (x, v, p, q) from a fixed linear congruential sequence.
    let mut rng = Lcg64::plus_one(0x2545_F491_4F6C_DD1D);
    let mut next = || rng.next_f64();
    (0..1024)
        .map(|_| {
            (
                0.5 * next(),
                2.0 * next() - 1.0,
                1e5 + 6e5 * next(),
                4e-3 * (next() - 0.5),
            )
        })
        .collect()
}

fn bench_type<T: Real>(c: &mut Criterion, name: &str) {
    let cy = Cylinder::new(CylinderConfig::<T>::dgpil_25_500()).unwrap();
    let m = Polytropic::new(PolytropicConfig::<T>::richer_hurmuzlu()).unwrap();
    let pts: Vec<(T, T, T, T)> = points()
        .iter()
        .map(|&(x, v, p, q)| (T::of(x), T::of(v), T::of(p), T::of(q)))
        .collect();
    let mut i = 0;
    c.bench_function(
        &format!("chamber/volumes+pressure_rate_net a,b {name}"),
        |b| {
            b.iter(|| {
                let (x, v, p, q) = pts[i & 1023];
                i += 1;
                let w = cy.volumes(black_box(x), black_box(v));
                let ra =
                    m.pressure_rate_net(black_box(p), black_box(q), w.volume_a, w.volume_rate_a);
                let rb =
                    m.pressure_rate_net(black_box(p), black_box(-q), w.volume_b, w.volume_rate_b);
                black_box((ra, rb))
            })
        },
    );
}

fn bench(c: &mut Criterion) {
    bench_type::<f64>(c, "f64");
    bench_type::<f32>(c, "f32");
}

criterion_group!(benches, bench);
criterion_main!(benches);
