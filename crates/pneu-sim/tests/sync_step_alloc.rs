//! The sync-step run (two cylinder plants, the SyncPair adapter, the smooth
//! step, noisy sensors) allocates nothing per tick: a run of 2000 ticks
//! makes exactly as many heap allocations as a run of 200. One test
//! function: the allocation counters are process-wide.

use pneu_sim::config::Override;
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, Simulation};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System as SystemAlloc;

#[global_allocator]
static GLOBAL: &StatsAlloc<SystemAlloc> = &INSTRUMENTED_SYSTEM;

fn allocations(duration: &str) -> (usize, u64) {
    let o = [Override::parse(&format!("duration_s={duration}")).unwrap()];
    let sim = Simulation::new(&load_builtin("sync-step", &o).unwrap()).unwrap();
    let region = Region::new(GLOBAL);
    let s = sim.run_unlogged(RunOptions::default()).unwrap();
    let stats = region.change();
    (stats.allocations + stats.reallocations, s.ticks)
}

/// The fewest allocations over three runs (the test harness's own thread
/// may allocate now and then; it can only add).
fn fewest(duration: &str) -> (usize, u64) {
    (0..3).map(|_| allocations(duration)).min().unwrap()
}

#[test]
fn sync_step_allocations_do_not_grow_with_the_tick_count() {
    let (short, n_short) = fewest("0.2");
    let (long, n_long) = fewest("2.0");
    assert_eq!((n_short, n_long), (200, 2000));
    assert_eq!(
        short, long,
        "allocations: {short} for 200 ticks, {long} for 2000"
    );
}
