//! Simulated seconds per wall second of every built-in scenario (issue 5,
//! "Benchmarks"): one benchmark per scenario, the whole run at its built-in
//! duration without logging (sensors, faults, controller, metrics, RK4),
//! plus the reference-cylinder run with its MCAP log written (to memory, so
//! that the disk does not enter the timing) against the same run unlogged.
//! Setup (reading and validating the scenario, building the simulation, the
//! logger) is not timed.
//!
//! Each benchmark declares `Throughput::Elements(n)` with `n` the simulated
//! time in microseconds; `scripts/bench_table.py` turns that into the
//! "sim-s per wall-s" column (`n * 1e-6 s / median`). The target:
//! reference-cylinder at least 700x real time.
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use pneu::sim::log::{LogOptions, McapLogger};
use pneu::sim::scenario::builtin::{load_builtin, BUILTIN};
use pneu::sim::scenario::{RunOptions, Simulation};
use std::hint::black_box;
use std::io::Cursor;

/// Simulated time of one run of `name` [us], from an untimed run.
fn simulated_us(name: &str) -> u64 {
    let config = load_builtin(name, &[]).unwrap();
    let s = Simulation::new(&config)
        .unwrap()
        .run_unlogged(RunOptions::default())
        .unwrap();
    assert!(!s.interrupted && s.duration_s > 0.0, "{name}");
    (s.duration_s * 1e6).round() as u64
}

fn scenarios(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_scenarios");
    // soft-rotary is 96 simulated seconds (about a second of wall time):
    // criterion's minimum of 10 samples keeps the group short.
    g.sample_size(10);
    for b in BUILTIN {
        let config = load_builtin(b.name, &[]).unwrap();
        g.throughput(Throughput::Elements(simulated_us(b.name)));
        g.bench_function(format!("{} no log", b.name), |bench| {
            bench.iter_batched(
                || Simulation::new(&config).unwrap(),
                |sim| black_box(sim.run_unlogged(RunOptions::default()).unwrap()),
                BatchSize::SmallInput,
            )
        });
    }
    let config = load_builtin("reference-cylinder", &[]).unwrap();
    g.throughput(Throughput::Elements(simulated_us("reference-cylinder")));
    g.bench_function("reference-cylinder logged", |bench| {
        bench.iter_batched(
            || {
                let log = McapLogger::from_writer(
                    Cursor::new(Vec::with_capacity(1 << 20)),
                    LogOptions::default(),
                )
                .unwrap();
                (Simulation::new(&config).unwrap(), log)
            },
            |(sim, mut log)| {
                let s = sim.run(Some(&mut log), RunOptions::default()).unwrap();
                black_box((s, log.into_inner().unwrap()))
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, scenarios);
criterion_main!(benches);
