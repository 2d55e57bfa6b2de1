//! The soft-rotary scenario (SOFT section IV, cases a1, a2, b1, b2): where
//! the variable-volume law with the encoder + ToF volume estimate beats the
//! fixed-volume law, where the ToF-only estimate does not, and why the
//! load step's margin is the thinnest (docs/soft-rotary-volume.md).

use pneu_sim::config::Override;
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{run_cases, RunOptions, RunSummary};

const CASES: [&str; 4] = ["a1", "a2", "b1", "b2"];

fn run(sets: &[&str]) -> RunSummary {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    run_cases(&load_builtin("soft-rotary", &o).unwrap(), |_, sim| {
        sim.run_unlogged(RunOptions::default())
    })
    .unwrap()
    .unwrap()
}

fn metric(s: &RunSummary, case: &str, model: &str, key: &str) -> f64 {
    s.metrics[&format!("{case}.{model}.{key}")]
}

/// `(fixed, variable)` rotation and pressure RMSE [deg, kPa] per case.
fn table(s: &RunSummary) -> Vec<(&'static str, [f64; 4])> {
    CASES
        .iter()
        .map(|&c| {
            let m = |model, key| metric(s, c, model, key);
            (
                c,
                [
                    m("fixed", "rotation_rmse_deg"),
                    m("variable", "rotation_rmse_deg"),
                    m("fixed", "pressure_rmse_kpa"),
                    m("variable", "pressure_rmse_kpa"),
                ],
            )
        })
        .collect()
}

#[test]
fn variable_volume_law_wins_every_case_at_the_papers_rate() {
    let s = run(&[]);
    for (c, [rf, rv, pf, pv]) in table(&s) {
        println!("0.25 Hz {c}: rotation {rf:.3} / {rv:.3} deg, pressure {pf:.3} / {pv:.3} kPa");
        assert!(rf <= 0.5 && rv <= 0.5, "{c}: {rf} {rv}");
        // The pressure error falls to a third or less in every case.
        assert!(pv < pf / 3.0, "{c}: {pf} {pv}");
        if c == "b2" {
            // The load step adds the same error to both laws (the outer
            // PI's, shared): the margin is the rest of the run's.
            assert!(rv < 0.99 * rf, "{c}: {rf} {rv}");
        } else {
            assert!(rv < 0.9 * rf, "{c}: {rf} {rv}");
        }
        // Smoother valve action: PWM total variation down by a third.
        let tv = |m| metric(&s, c, m, "pwm_total_variation");
        assert!(tv("variable") < 0.7 * tv("fixed"), "{c}");
        for model in ["fixed", "variable"] {
            let m = |k| metric(&s, c, model, k);
            // The chamber pressure stays in [atmosphere, regulator].
            assert!(m("pressure_min_abs_kpa") >= 101.325 * (1.0 - 1e-6));
            assert!(m("pressure_max_abs_kpa") <= 200.0 * (1.0 + 1e-6));
            // One valve at a time: the two duties add up to the PWM.
            assert!((m("u1_mean_abs") + m("u2_mean_abs") - m("pwm_ma")).abs() < 1e-12);
        }
    }
}

#[test]
fn variable_volume_law_wins_in_every_case_at_faster_references() {
    for (hz, margin) in [("0.5", 0.99), ("1.0", 0.5)] {
        let s = run(&[&format!("reference.frequency_hz={hz}"), "duration_s=8.0"]);
        for (c, [rf, rv, pf, pv]) in table(&s) {
            println!("{hz} Hz {c}: rotation {rf:.3} / {rv:.3} deg, pressure {pf:.3} / {pv:.3} kPa");
            assert!(rv < margin * rf, "{hz} Hz {c}: {rf} {rv}");
            assert!(pv < pf / 3.0, "{hz} Hz {c}: {pf} {pv}");
        }
    }
}

#[test]
fn tof_only_volume_rate_loses_to_the_fixed_volume_law() {
    // The 30 Hz, 2 mm ToF alone gives a volume rate too late and too
    // noisy for k P V'/V: worse rotation than the fixed-volume law at
    // 1 Hz in every case, and than the encoder + ToF estimate.
    let s = run(&[
        "controller.volume_source=tof",
        "reference.frequency_hz=1.0",
        "duration_s=8.0",
    ]);
    for (c, [rf, rv, _, _]) in table(&s) {
        println!("ToF only, 1 Hz {c}: rotation {rf:.3} / {rv:.3} deg");
        assert!(rv > rf, "{c}: {rf} {rv}");
    }
}
