//! Counting heap allocations: [`counting_allocator!`](crate::counting_allocator)
//! installs the instrumented system allocator as a test binary's global
//! allocator, and [`quietest`] counts what a piece of work allocates.
//!
//! The counters are process-wide and the test harness's own threads
//! allocate now and then while a test runs (spawning the next test's
//! thread, printing), so the work is repeated and the quietest repetition
//! is the one reported: an allocation in the work itself shows in every
//! repetition. [`quietest`] also holds a lock, so two counting tests of one
//! binary never overlap.

pub use stats_alloc::{Stats, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::sync::Mutex;

/// Declares the counting global allocator of the test binary it is
/// invoked in (once per binary, at the crate root).
#[macro_export]
macro_rules! counting_allocator {
    () => {
        #[global_allocator]
        static COUNTING_ALLOCATOR: &$crate::alloc::StatsAlloc<::std::alloc::System> =
            &$crate::alloc::INSTRUMENTED_SYSTEM;
    };
}

/// Serialises the counting sections of one binary.
static COUNTING: Mutex<()> = Mutex::new(());

/// The allocator whose counters [`quietest`] reads.
fn counter() -> &'static StatsAlloc<System> {
    &INSTRUMENTED_SYSTEM
}

/// What `work` allocates, counted `reps` times: each repetition gets a
/// fresh state from `setup` (built and dropped outside the count) and the
/// counts of the repetition with the fewest allocations, then
/// reallocations, then deallocations, are returned.
///
/// Panics if the binary has no [`counting_allocator!`](crate::counting_allocator)
/// (a test would otherwise pass without counting anything).
pub fn quietest<S>(
    reps: usize,
    mut setup: impl FnMut() -> S,
    mut work: impl FnMut(&mut S),
) -> Stats {
    let _serial = COUNTING.lock().unwrap_or_else(|e| e.into_inner());
    assert_installed();
    (0..reps.max(1))
        .map(|_| {
            let mut state = setup();
            let region = stats_alloc::Region::new(counter());
            work(&mut state);
            let stats = region.change();
            drop(state);
            stats
        })
        .min_by_key(|s| (s.allocations, s.reallocations, s.deallocations))
        .unwrap_or_default()
}

/// What `work` allocates, counted once, on the state `setup` builds
/// (outside the count, under the same lock); returns the state with the
/// counts (for work whose allocations are bounded, not zero, and whose
/// state is checked afterwards).
pub fn count_once<S>(setup: impl FnOnce() -> S, work: impl FnOnce(&mut S)) -> (S, Stats) {
    let _serial = COUNTING.lock().unwrap_or_else(|e| e.into_inner());
    assert_installed();
    let mut state = setup();
    let region = stats_alloc::Region::new(counter());
    work(&mut state);
    let stats = region.change();
    (state, stats)
}

fn assert_installed() {
    let region = stats_alloc::Region::new(counter());
    drop(std::hint::black_box(Box::new(0u64)));
    assert!(
        region.change().allocations > 0,
        "the counting allocator is not installed: invoke pneu_testkit::counting_allocator!() in this test binary"
    );
}
