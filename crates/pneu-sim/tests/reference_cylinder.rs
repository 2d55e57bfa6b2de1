//! The reference-cylinder benchmark: the built-in scenario repeats bit for
//! bit, and an independent implementation of the benchmark model
//! (docs/reference-cylinder.md: the right-hand side of
//! `pneu_testkit::reference_cylinder`, std math, and plain RK4 written out
//! here) gives the same final state and RMS tracking error to 1e-9
//! relative.

use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, RunSummary, Simulation};
use pneu_testkit::reference_cylinder as benchmark;

/// Measured with the built-in scenario (and matched by `independent` to
/// 1e-9): the final state at t = 1 s and the RMS tracking error over the
/// 1000 control ticks. Other tools reproducing the benchmark compare with
/// these to 1e-6 relative.
const GOLDEN_X: f64 = 0.091_700_962_556_875_49;
const GOLDEN_V: f64 = 0.343_364_065_128_247_46;
const GOLDEN_PA: f64 = 534_072.990_455_121_5;
const GOLDEN_PB: f64 = 450_581.579_380_290_35;
const GOLDEN_RMS: f64 = 0.005_566_253_031_958_398;

fn run_builtin() -> RunSummary {
    let config = load_builtin("reference-cylinder", &[]).unwrap();
    Simulation::new(&config)
        .unwrap()
        .run_unlogged(RunOptions::default())
        .unwrap()
}

/// The benchmark written out: returns the final state, the RMS
/// error and the number of derivative evaluations that met a back flow
/// (downstream above upstream on an open connection).
fn independent() -> ([f64; 4], f64, u64) {
    let mut back_flows = 0u64;
    let mut rhs = |s: [f64; 4], u: f64| benchmark::rhs(s, u, &mut || back_flows += 1);
    let h = 1.0e-4;
    let mut s = [0.1, 0.0, 3.0e5, 3.0e5];
    let mut sum_sq = 0.0;
    for k in 0..1000 {
        let t = k as f64 * 1.0e-3;
        let x_ref = 0.1 + 0.05 * (2.0 * std::f64::consts::PI * t).sin();
        let e = x_ref - s[0];
        sum_sq += e * e;
        let u = (100.0 * e - 2.0 * s[1]).clamp(-1.0, 1.0);
        for _ in 0..10 {
            let k1 = rhs(s, u);
            let s2: [f64; 4] = std::array::from_fn(|i| s[i] + 0.5 * h * k1[i]);
            let k2 = rhs(s2, u);
            let s3: [f64; 4] = std::array::from_fn(|i| s[i] + 0.5 * h * k2[i]);
            let k3 = rhs(s3, u);
            let s4: [f64; 4] = std::array::from_fn(|i| s[i] + h * k3[i]);
            let k4 = rhs(s4, u);
            s = std::array::from_fn(|i| {
                s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
        }
    }
    (s, (sum_sq / 1000.0).sqrt(), back_flows)
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn reproducible_bit_for_bit() {
    let a = run_builtin();
    let b = run_builtin();
    assert_eq!(a.ticks, 1000);
    assert_eq!(a.duration_s, 1.0);
    assert!(!a.interrupted);
    for (k, v) in &a.final_state {
        assert_eq!(v.to_bits(), b.final_state[k].to_bits(), "{k}");
    }
    for (k, v) in &a.metrics {
        assert_eq!(v.to_bits(), b.metrics[k].to_bits(), "{k}");
    }
}

#[test]
fn matches_an_independent_implementation_and_the_golden_values() {
    let s = run_builtin();
    let (state, rms, back_flows) = independent();
    assert_eq!(
        back_flows, 0,
        "the benchmark never meets a back flow, so that choice does not matter"
    );
    let got = [
        s.final_state["x"],
        s.final_state["v"],
        s.final_state["p_a"],
        s.final_state["p_b"],
    ];
    for i in 0..4 {
        assert!(
            rel(got[i], state[i]) < 1e-9,
            "component {i}: {} vs {}",
            got[i],
            state[i]
        );
    }
    assert!(
        rel(s.metrics["rms_error_m"], rms) < 1e-9,
        "{} vs {rms}",
        s.metrics["rms_error_m"]
    );
    let golden = [GOLDEN_X, GOLDEN_V, GOLDEN_PA, GOLDEN_PB];
    for i in 0..4 {
        assert!(rel(got[i], golden[i]) < 1e-9, "component {i}: {}", got[i]);
    }
    assert!(rel(s.metrics["rms_error_m"], GOLDEN_RMS) < 1e-9);
}
