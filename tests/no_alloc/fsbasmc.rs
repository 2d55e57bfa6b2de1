//! Zero heap allocations per tick of the FSBASMC controller (VERT), counted with a global allocator, over good ticks, bad ticks
//! (NaN, bad period), the recovery ramp, saturation, retuning and reset.

use pneu::core::control::fsbasmc::{DerivativeSource, Fsbasmc, FsbasmcConfig, FsbasmcMeasurement};
use pneu::core::trajectory::{Poly5, Poly5Config, Trajectory};
use pneu_testkit::alloc::quietest;
use std::hint::black_box;

/// The controllers and the trajectory, built (allocation-free too, but
/// outside the count).
struct Setup {
    c: Fsbasmc<f64, 5>,
    c32: Fsbasmc<f32, 5>,
    traj: Poly5<f64>,
    retuned: FsbasmcConfig<f64>,
}

fn setup() -> Setup {
    let cfg = FsbasmcConfig::<f64>::vert_paper();
    Setup {
        c: Fsbasmc::new(cfg).unwrap(),
        c32: Fsbasmc::new(FsbasmcConfig::<f32>::vert_paper()).unwrap(),
        traj: Poly5::new(Poly5Config::vert_paper()).unwrap(),
        retuned: FsbasmcConfig {
            rho: 0.3,
            derivatives: DerivativeSource::PositionVelocity,
            ..cfg
        },
    }
}

/// 5000 mixed ticks.
fn one_run(s: &mut Setup) {
    let Setup {
        c,
        c32,
        traj,
        retuned,
    } = s;
    let retuned = *retuned;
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
    black_box(sum);
}

#[test]
fn fsbasmc_ticks_do_not_allocate() {
    // The quietest of three runs must show zero (an allocation per tick
    // would show in every run).
    let stats = quietest(3, setup, one_run);
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
    assert_eq!(stats.deallocations, 0, "{stats:?}");
}
