//! The scenario run loop allocates nothing per tick: a run of 2000 ticks
//! makes exactly as many heap allocations as a run of 200 (setup and the
//! summary allocate, the ticks do not). One test function: the allocation
//! counters are process-wide.

use pneu_sim::config::Override;
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, Simulation};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System as SystemAlloc;

#[global_allocator]
static GLOBAL: &StatsAlloc<SystemAlloc> = &INSTRUMENTED_SYSTEM;

fn allocations(scenario: &str, duration: &str) -> (usize, u64) {
    // Noisy, quantised and delayed sensors exercise the sensor path too.
    let sets: Vec<String> = if scenario == "reference-cylinder" {
        vec![
            format!("duration_s={duration}"),
            "sensors.x.noise_std=1e-5".into(),
            "sensors.x.resolution=1e-6".into(),
            "sensors.v.delay_ticks=3".into(),
            "sensors.p_a.update_rate_hz=100".into(),
        ]
    } else {
        // The other built-ins already have noisy, quantised (and, for the
        // ToF, slower) sensors in their files.
        vec![format!("duration_s={duration}")]
    };
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    let sim = Simulation::new(&load_builtin(scenario, &o).unwrap()).unwrap();
    let region = Region::new(GLOBAL);
    let s = sim.run_unlogged(RunOptions::default()).unwrap();
    let stats = region.change();
    (stats.allocations + stats.reallocations, s.ticks)
}

/// The fewest allocations over three runs: the counters are process-wide,
/// and the test harness's own thread may allocate now and then (it added 4
/// once on a loaded machine); it can only add.
fn fewest(scenario: &str, duration: &str) -> (usize, u64) {
    (0..3)
        .map(|_| allocations(scenario, duration))
        .min()
        .unwrap()
}

#[test]
fn run_loop_allocations_do_not_grow_with_the_tick_count() {
    for scenario in [
        "reference-cylinder",
        "soft-rotary",
        "sync-step",
        "vertical-poly",
    ] {
        let (short, n_short) = fewest(scenario, "0.2");
        let (long, n_long) = fewest(scenario, "2.0");
        assert_eq!((n_short, n_long), (200, 2000));
        assert_eq!(
            short, long,
            "{scenario} allocations: {short} for 200 ticks, {long} for 2000"
        );
    }
}
