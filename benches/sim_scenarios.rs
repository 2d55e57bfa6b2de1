//! Simulated seconds per wall second of every built-in scenario (README,
//! "Benchmarks"): one benchmark per scenario, the whole run at its built-in
//! duration without logging (sensors, faults, controller, metrics, RK4),
//! every case of it one after the other (soft-rotary: its eight cases, as
//! `pneu-sim run` does),
//! plus the reference-cylinder run with its MCAP log written (to memory, so
//! that the disk does not enter the timing) against the same run unlogged,
//! once per chunk compression (zstd, the default; lz4; none).
//! Setup (reading and validating the scenario, building the simulation, the
//! logger) is not timed.
//!
//! Each benchmark declares `Throughput::Elements(n)` with `n` the simulated
//! time in microseconds; `scripts/bench_table.py` turns that into the
//! "sim-s per wall-s" column (`n * 1e-6 s / median`). The target:
//! reference-cylinder at least 700x real time.
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use pneu::sim::log::{LogCompression, LogOptions, McapLogger};
use pneu::sim::scenario::builtin::{load_builtin, BUILTIN};
use pneu::sim::scenario::{RunOptions, ScenarioConfig, Simulation};
use std::hint::black_box;
use std::io::Cursor;

/// One simulation per case of `config` (built, not run).
fn simulations(config: &ScenarioConfig) -> Vec<Simulation> {
    config
        .expand_cases()
        .unwrap()
        .iter()
        .map(|(_, c)| Simulation::new(c).unwrap())
        .collect()
}

/// Runs every case, unlogged; returns the simulated time [s].
fn run_all(sims: Vec<Simulation>) -> f64 {
    sims.into_iter()
        .map(|sim| {
            let s = sim.run_unlogged(RunOptions::default()).unwrap();
            assert!(!s.interrupted);
            s.duration_s
        })
        .sum()
}

/// Simulated time of one run of every case of `config` [us], from an
/// untimed run.
fn simulated_us(config: &ScenarioConfig) -> u64 {
    let t = run_all(simulations(config));
    assert!(t > 0.0);
    (t * 1e6).round() as u64
}

fn scenarios(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim_scenarios");
    // soft-rotary is 8 x 12 simulated seconds (most of a second of wall
    // time): criterion's minimum of 10 samples keeps the group short.
    g.sample_size(10);
    for b in BUILTIN {
        let config = load_builtin(b.name, &[]).unwrap();
        g.throughput(Throughput::Elements(simulated_us(&config)));
        g.bench_function(format!("{} no log", b.name), |bench| {
            bench.iter_batched(
                || simulations(&config),
                |sims| black_box(run_all(sims)),
                BatchSize::SmallInput,
            )
        });
    }
    let config = load_builtin("reference-cylinder", &[]).unwrap();
    g.throughput(Throughput::Elements(simulated_us(&config)));
    // The log with each chunk compression (the default is zstd).
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let name = format!("reference-cylinder logged, {compression}");
        let options = LogOptions {
            compression,
            ..LogOptions::default()
        };
        g.bench_function(name, |bench| {
            bench.iter_batched(
                || {
                    let log =
                        McapLogger::from_writer(Cursor::new(Vec::with_capacity(1 << 20)), options)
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
    }
    g.finish();
}

criterion_group!(benches, scenarios);
criterion_main!(benches);
