//! One simulated second of the reference-cylinder benchmark (docs/reference-cylinder.md),
//! without logging: the whole run loop (sensors, controller, metrics, 1000
//! ticks of 10 RK4 substeps each). The setup (reading and validating the
//! scenario, building the simulation) is not timed. The target is
//! at most 1.4 ms per simulated second (700x real time).
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use pneu::sim::scenario::builtin::load_builtin;
use pneu::sim::scenario::{RunOptions, Simulation};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let config = load_builtin("reference-cylinder", &[]).unwrap();
    c.bench_function("sim/reference-cylinder 1 s, no log", |b| {
        b.iter_batched(
            || Simulation::new(&config).unwrap(),
            |sim| black_box(sim.run_unlogged(RunOptions::default()).unwrap()),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
