//! The ARC pressure and motion controllers (SYNC) allocate nothing per
//! tick: counted with an instrumented global allocator over good ticks,
//! bad ticks (NaN, out-of-range, bad periods), recovery, command
//! corrections, retuning and reset.
//!
//! The quietest of three repetitions must show zero allocations
//! ([`pneu_testkit::alloc::quietest`]).

use pneu::core::consts::P_ATM;
use pneu::core::control::arc_motion::{ArcMotion, ArcMotionConfig, ArcMotionReference};
use pneu::core::control::arc_pressure::{
    ArcPressure, ArcPressureConfig, CylinderMeasurement, PressureReference,
};
use pneu::core::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};
use pneu_testkit::alloc::quietest;
use std::hint::black_box;

#[test]
fn arc_ticks_do_not_allocate() {
    let mc = ArcMotionConfig::<f64>::sync_paper();
    let pc = ArcPressureConfig::<f64>::sync_paper();
    let traj = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let counter = PressureReference::constant_gauge(2.0e5, P_ATM);
    let setup = || (ArcMotion::new(mc).unwrap(), ArcPressure::new(pc).unwrap());
    let stats = quietest(3, setup, |(motion, pressure)| {
        for k in 0..2000 {
            let t = k as f64 * 1e-3;
            let r = ArcMotionReference {
                motion: traj.sample(t),
                counter,
            };
            // A plausible state near the reference, with bad samples now and then.
            let mut meas = CylinderMeasurement {
                x: r.motion.pos + 1e-4 * (0.3 * k as f64).sin(),
                v: r.motion.vel,
                p_a: counter.p + 6.0e4 + 1.0e4 * (0.01 * k as f64).sin(),
                p_b: counter.p + 500.0 * (0.02 * k as f64).cos(),
                p_s: P_ATM + 5.0e5,
            };
            let mut dt = 1e-3;
            match k % 97 {
                10 => meas.p_a = f64::NAN,
                11 => dt = 0.0,
                12 => dt = f64::NAN,
                13 => meas.x = 2.0,
                _ => {}
            }
            let corr = if k % 5 == 0 { 0.3 } else { 0.0 };
            let m = motion.update_with_correction(&meas, &r, dt, corr);
            let p = pressure.update(&meas, &counter, dt);
            pressure.set_flow_coefficient(m.diag.c_q);
            black_box((m.command, p.command, &m.diag, &p.diag));
            if k == 1000 {
                motion.set_config(mc).unwrap();
                pressure.set_config(pc).unwrap();
            }
        }
        motion.reset();
        pressure.reset();
    });
    assert_eq!(
        stats.allocations + stats.reallocations,
        0,
        "allocations in the quietest repetition: {stats:?}"
    );
}
