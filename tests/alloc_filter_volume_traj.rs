//! Zero heap allocations in the per-sample paths of `filter`, `volume` and
//! `trajectory` (issue 3 acceptance), counted with a global allocator.
//! One test function only, so no other test thread allocates meanwhile.

use pneu::core::filter::*;
use pneu::core::trajectory::*;
use pneu::core::volume::{VolumeEstimator, VolumeEstimatorConfig};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn per_sample_paths_do_not_allocate() {
    // Built (and validated) before counting.
    let mut lp1 = LowPass1::new(LowPass1Config { cutoff_hz: 10.0 }).unwrap();
    let mut lp2 = LowPass2::new(LowPass2Config {
        natural_freq_hz: 10.0,
        damping: 0.7,
    })
    .unwrap();
    let mut svf = StateVariableFilter::new(StateVariableFilterConfig { pole_hz: 20.0 }).unwrap();
    let mut reg = RegressorFilter::<f64, 3>::new(RegressorFilterConfig { cutoff_hz: 5.0 }).unwrap();
    let mut vol = VolumeEstimator::new(VolumeEstimatorConfig::<f64>::seed001()).unwrap();
    let mut vol32 = VolumeEstimator::new(VolumeEstimatorConfig::<f32>::seed001()).unwrap();
    let poly = Poly5::new(Poly5Config::seed002()).unwrap();
    let step = SmoothStep::new(SmoothStepConfig::seed000()).unwrap();
    let seq = Piecewise::new(PiecewiseConfig {
        pieces: [
            PieceConfig {
                start_time: 0.0,
                segment: SegmentConfig::Poly5(Poly5Config::seed002()),
            },
            PieceConfig {
                start_time: 3.0,
                segment: SegmentConfig::Sine(SineConfig {
                    amplitude: 0.01,
                    frequency_hz: 1.0,
                    phase: 0.0,
                    offset: 0.2,
                }),
            },
        ],
    })
    .unwrap();

    let region = Region::new(GLOBAL);
    let mut acc = 0.0f64;
    for k in 0..20_000u32 {
        let t = f64::from(k) * 1e-3;
        // Changing and invalid periods too: coefficient recomputation and
        // the hold paths must not allocate either.
        let dt = match k % 7 {
            0 => 2e-3,
            1 => f64::NAN,
            2 => -1.0,
            _ => 1e-3,
        };
        let u = (t * 3.0).sin();
        acc += lp1.update(dt, u);
        acc += lp2.update(dt, u);
        acc += svf.update(dt, u).acc;
        let bad = if k % 5 == 0 { f64::NAN } else { u };
        acc += reg.update(dt, &[u, 2.0 * u, bad]).derivative[0];
        let z = if k % 33 == 0 {
            Some(0.12 + 0.01 * u)
        } else if k % 101 == 0 {
            Some(f64::NAN)
        } else {
            None
        };
        vol.step(1e-3, z);
        vol32.step(1e-3, z.map(|v| v as f32));
        acc += vol.estimate().volume + f64::from(vol32.estimate().volume);
        let s = poly.sample(t);
        acc += s.pos + step.sample(t).jerk + seq.sample(t).vel;
    }
    let stats = region.change();
    black_box(acc);
    assert_eq!(stats.allocations, 0, "{stats:?}");
    assert_eq!(stats.reallocations, 0, "{stats:?}");
    assert_eq!(stats.deallocations, 0, "{stats:?}");
}
