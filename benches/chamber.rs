//! Per-call latency of the chamber models (one evaluation per iteration, on
//! a seeded sweep of operating points so the branch predictor sees variety).
use criterion::{criterion_group, criterion_main, Criterion};
use pneu_core::chamber::{Cylinder, CylinderConfig, Polytropic, PolytropicConfig};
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

fn bench(c: &mut Criterion) {
    let cy = Cylinder::new(CylinderConfig::<f64>::dgpil_25_500()).unwrap();
    let m = Polytropic::new(PolytropicConfig::<f64>::richer_hurmuzlu()).unwrap();
    let cy32 = Cylinder::new(CylinderConfig::<f32>::dgpil_25_500()).unwrap();
    let m32 = Polytropic::new(PolytropicConfig::<f32>::richer_hurmuzlu()).unwrap();
    let pts = points();
    let mut i = 0;
    c.bench_function("chamber/volumes+pressure_rate_net a,b f64", |b| {
        b.iter(|| {
            let (x, v, p, q) = pts[i & 1023];
            i += 1;
            let w = cy.volumes(black_box(x), black_box(v));
            let ra = m.pressure_rate_net(black_box(p), black_box(q), w.volume_a, w.volume_rate_a);
            let rb = m.pressure_rate_net(black_box(p), black_box(-q), w.volume_b, w.volume_rate_b);
            black_box((ra, rb))
        })
    });
    let pts32: Vec<(f32, f32, f32, f32)> = pts
        .iter()
        .map(|&(x, v, p, q)| (x as f32, v as f32, p as f32, q as f32))
        .collect();
    let mut j = 0;
    c.bench_function("chamber/volumes+pressure_rate_net a,b f32", |b| {
        b.iter(|| {
            let (x, v, p, q) = pts32[j & 1023];
            j += 1;
            let w = cy32.volumes(black_box(x), black_box(v));
            let ra = m32.pressure_rate_net(black_box(p), black_box(q), w.volume_a, w.volume_rate_a);
            let rb =
                m32.pressure_rate_net(black_box(p), black_box(-q), w.volume_b, w.volume_rate_b);
            black_box((ra, rb))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
