//! Zero heap allocations per tick of the FSBASMC controller
//! acceptance), counted with a global allocator, over good ticks, bad ticks
//! (NaN, bad period), the recovery ramp, saturation, retuning and reset.
//! One test function only, so no other test thread allocates meanwhile.

use pneu::core::control::fsbasmc::{DerivativeSource, Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu::core::trajectory::{Poly5, Poly5Config, Trajectory};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Builds the controllers (allocation-free too, but outside the count),
/// then counts the allocations of 5000 mixed ticks.
fn one_run() -> stats_alloc::Stats {
    // Built (and validated) before counting.
    let cfg = FsbasmcConfig::<f64>::vert_paper();
    let retuned = FsbasmcConfig {
        rho: 0.3,
        derivatives: DerivativeSource::PositionVelocity,
        ..cfg
    };
    let mut c = Fsbasmc::<f64, 5>::new(cfg).unwrap();
    let mut c32 = Fsbasmc::<f32, 5>::new(FsbasmcConfig::<f32>::vert_paper()).unwrap();
    let traj = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let region = Region::new(GLOBAL);
    let mut sum = 0.0;
    for k in 0..5000 {
        let t = k as f64 * 1.0e-3;
        let r = traj.sample(t);
        // A lagging measurement, a NaN every 700 ticks, a bad period burst,
        // a far-off position that saturates.
        let pos = match k % 700 {
            0 => f64::NAN,
            350 => r.pos - 0.2,
            _ => r.pos - 1.0e-3 * (t * 7.0).sin(),
        };
        let dt = if (2000..2004).contains(&k) {
            0.0
        } else {
            1.0e-3
        };
        let m = FsbasmcMeasurement {
            pos,
            vel: r.vel,
            acc: r.acc,
        };
        sum += c
            .update(black_box(&m), black_box(&r), black_box(dt))
            .command;
        let m32 = FsbasmcMeasurement {
            pos: pos as f32,
            vel: r.vel as f32,
            acc: r.acc as f32,
        };
        let r32 = pneu::core::trajectory::RefSample {
            pos: r.pos as f32,
            vel: r.vel as f32,
            acc: r.acc as f32,
            jerk: r.jerk as f32,
        };
        sum += c32.update(&m32, &r32, 1.0e-3).command as f64;
        if k == 3000 {
            c.set_config(retuned).unwrap();
        }
        if k == 4000 {
            c.reset();
        }
    }
    let stats = region.change();
    black_box(sum);
    stats
}

#[test]
fn fsbasmc_ticks_do_not_allocate() {
    // The counters are process-wide and the test harness's main thread may
    // allocate now and then while the test runs: the quietest of three runs
    // must show zero (an allocation per tick would show in every run).
    let stats = (0..3)
        .map(|_| one_run())
        .min_by_key(|s| (s.allocations, s.reallocations, s.deallocations))
        .unwrap();
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
    assert_eq!(stats.deallocations, 0, "{stats:?}");
}
