//! The hysteresis per-sample paths (MPI forward, inverse, slices, fitting
//! accumulation) and the weight solvers allocate nothing: counted with an
//! instrumented global allocator. (pneu-core links no `alloc` crate, so this
//! holds by construction; the test guards the facade and the inlined
//! generics.)
//!
//! The counter is process-wide and the test harness's main thread allocates
//! now and then while a test runs, so the work is repeated and the quietest
//! repetition must show zero allocations; an allocation in our code would
//! show in every repetition.

use pneu::core::hysteresis::{
    DeadzoneWeightFit, FitOptions, Mpi, MpiInverse, MpiParams, Pi, PiParams, PlayWeightFit,
};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

#[test]
fn per_sample_paths_do_not_allocate() {
    let p = MpiParams::<f64, 10, 10>::soft_table2_kpa_deg();
    let xs: [f64; 64] = core::array::from_fn(|k| 30.0 + 25.0 * (k as f64 * 0.3).sin());
    let mut counts = [usize::MAX; 5];
    for count in counts.iter_mut() {
        // Construction is outside the measured region only to keep it short;
        // it allocates nothing either.
        let mut fwd = Mpi::new(p).unwrap();
        let mut inv = MpiInverse::new(p).unwrap();
        let mut pi = Pi::new(PiParams {
            r: p.r_h,
            w: p.w_h,
            y0: p.y0,
        })
        .unwrap();
        let mut pf = PlayWeightFit::at_rest(p.r_h).unwrap();
        let mut df = DeadzoneWeightFit::new(p.d).unwrap();
        let mut zs = [0.0; 64];
        let mut back = [0.0; 64];

        let region = Region::new(GLOBAL);
        for (k, &x) in xs.iter().enumerate() {
            let z = fwd.forward(black_box(x));
            black_box(inv.inverse(z));
            let y = pi.update(x);
            pf.push(x, y);
            df.push(y, z);
            if k % 16 == 0 {
                black_box(fwd.forward(f64::NAN));
                black_box(inv.inverse(f64::INFINITY));
            }
        }
        fwd.reset();
        inv.reset();
        fwd.forward_slice(&xs, &mut zs);
        inv.inverse_slice(&zs, &mut back);
        black_box(fwd.inverse());
        black_box(pf.solve(&FitOptions::default()).unwrap());
        black_box(df.solve(&FitOptions::default()).unwrap());
        let stats = region.change();
        *count = stats.allocations + stats.reallocations;

        for (x, b) in xs.iter().zip(&back) {
            assert!((x - b).abs() < 1e-9);
        }
    }
    assert_eq!(
        counts.iter().min(),
        Some(&0),
        "allocations per repetition: {counts:?}"
    );
}
