//! Per-call latency of the friction laws and the piston equation of motion
//! (one evaluation per iteration, on a seeded sweep of states).
use criterion::{criterion_group, criterion_main, Criterion};
use pneu_core::consts::{G, P_ATM};
use pneu_core::friction::{
    FrictionModel, Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig,
};
use pneu_testkit::Lcg64;
use std::hint::black_box;

fn states() -> Vec<(f64, f64, f64)> {
    // (x, v, p_a) from a fixed linear congruential sequence; v is dense near 0.
    let mut rng = Lcg64::plus_one(0x9E37_79B9_7F4A_7C15);
    let mut next = || rng.next_f64();
    (0..1024)
        .map(|_| {
            let u = 2.0 * next() - 1.0;
            (0.5 * next(), 0.5 * u * u * u, P_ATM + 5e5 * next())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let s = Stribeck::new(StribeckConfig::<f64>::reference_cylinder()).unwrap();
    let k = Karnopp::new(KarnoppConfig::<f64, 4> {
        deadband: 1e-4,
        viscous: 50.0,
        static_levels: [(0.0, 40.0), (0.15, 34.0), (0.35, 31.0), (0.5, 38.0)],
        coulomb_levels: [(0.0, 25.0), (0.15, 24.0), (0.35, 22.0), (0.5, 23.0)],
    })
    .unwrap();
    let piston = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, G)).unwrap();
    let st = states();
    let mut i = 0;
    c.bench_function("friction/stribeck force f64", |b| {
        b.iter(|| {
            let (_, v, _) = st[i & 1023];
            i += 1;
            black_box(s.force(black_box(v)))
        })
    });
    let mut i = 0;
    c.bench_function("friction/karnopp friction (4-point tables) f64", |b| {
        b.iter(|| {
            let (x, v, p) = st[i & 1023];
            i += 1;
            black_box(k.friction(black_box(x), black_box(v), black_box((p - 3e5) * 1e-4)))
        })
    });
    let mut i = 0;
    c.bench_function(
        "friction/piston motion + karnopp in_step + settle f64",
        |b| {
            b.iter(|| {
                let (x, v, p) = st[i & 1023];
                i += 1;
                let m = piston.motion(
                    &k.in_step(v),
                    black_box(x),
                    black_box(v),
                    black_box(p),
                    2e5,
                    0.0,
                );
                black_box(k.settle(x, v, v + 1e-4 * m.acceleration, m.applied))
            })
        },
    );
    let mut i = 0;
    c.bench_function("friction/piston motion + stribeck f64", |b| {
        b.iter(|| {
            let (x, v, p) = st[i & 1023];
            i += 1;
            black_box(piston.motion(&s, black_box(x), black_box(v), black_box(p), 2e5, 0.0))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
