//! The hysteresis per-sample paths (MPI forward, inverse, slices, fitting
//! accumulation) and the weight solvers allocate nothing: counted with an
//! instrumented global allocator.
//!
//! The quietest of five repetitions must show zero allocations
//! ([`pneu_testkit::alloc::quietest`]).

use pneu::core::hysteresis::{
    DeadzoneWeightFit, FitOptions, Mpi, MpiInverse, MpiParams, Pi, PiParams, PlayWeightFit,
};
use pneu_testkit::alloc::quietest;
use std::hint::black_box;

#[test]
fn hysteresis_samples_do_not_allocate() {
    let p = MpiParams::<f64, 10, 10>::soft_table2_kpa_deg();
    let xs: [f64; 64] = core::array::from_fn(|k| 30.0 + 25.0 * (k as f64 * 0.3).sin());
    // Construction is outside the measured region only to keep it short;
    // it allocates nothing either.
    let setup = || {
        let pi = Pi::new(PiParams {
            r: p.r_h,
            w: p.w_h,
            y0: p.y0,
        })
        .unwrap();
        (
            Mpi::new(p).unwrap(),
            MpiInverse::new(p).unwrap(),
            pi,
            PlayWeightFit::at_rest(p.r_h).unwrap(),
            DeadzoneWeightFit::new(p.d).unwrap(),
        )
    };
    let stats = quietest(5, setup, |(fwd, inv, pi, pf, df)| {
        let mut zs = [0.0; 64];
        let mut back = [0.0; 64];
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
        for (x, b) in xs.iter().zip(&back) {
            assert!((x - b).abs() < 1e-9);
        }
    });
    assert_eq!(
        stats.allocations + stats.reallocations,
        0,
        "allocations in the quietest repetition: {stats:?}"
    );
}
