extern crate std;
use super::*;
use crate::friction::Stribeck;
use pneu_testkit::XorShift64Star;
use std::vec::Vec;

/// Velocities of both signs from 0.5 mm/s to 0.5 m/s, log-spaced.
fn velocities() -> Vec<f64> {
    let mut v = Vec::new();
    for i in 0..40 {
        let s = 5e-4 * (1000f64).powf(i as f64 / 39.0);
        v.push(s);
        v.push(-s);
    }
    v
}

fn forces(cfg: StribeckConfig<f64>, v: &[f64]) -> Vec<f64> {
    let s = Stribeck::new(cfg).unwrap();
    v.iter().map(|&x| s.force(x)).collect()
}

#[test]
fn exact_data_recover_the_parameters() {
    let v = velocities();
    for truth in [
        StribeckConfig::<f64>::reference_cylinder(),
        // SYNC cylinder 2 of the sync-step scenario
        StribeckConfig {
            f_d: 48.0,
            f_s: 72.0,
            v_s: 0.015,
            eta: 1e-3,
            f_v: 80.0,
        },
    ] {
        let f = forces(truth, &v);
        let fit = fit_stribeck(&v, &f, &StribeckFitOptions::default()).unwrap();
        let c = fit.config;
        assert!((c.f_d - truth.f_d).abs() < 1e-6 * truth.f_d, "{c:?}");
        assert!((c.f_s - truth.f_s).abs() < 1e-6 * truth.f_s, "{c:?}");
        assert!((c.v_s - truth.v_s).abs() < 1e-6 * truth.v_s, "{c:?}");
        assert!((c.f_v - truth.f_v).abs() < 1e-6 * truth.f_v, "{c:?}");
        assert_eq!(c.eta, truth.eta);
        assert!(fit.rmse < 1e-6, "rmse {}", fit.rmse);
        assert_eq!(fit.samples, v.len());
    }
}

#[test]
fn noisy_data_recover_the_parameters() {
    let truth = StribeckConfig::<f64>::reference_cylinder();
    // Five repeats of the velocity set, 0.5 N Gaussian force noise
    // (deterministic xorshift + Box-Muller).
    let mut v = Vec::new();
    for _ in 0..5 {
        v.extend(velocities());
    }
    let mut rng = XorShift64Star(0x9e37_79b9_7f4a_7c15);
    let f: Vec<f64> = forces(truth, &v)
        .into_iter()
        .map(|x| x + 0.5 * rng.next_normal())
        .collect();
    let fit = fit_stribeck(&v, &f, &StribeckFitOptions::default()).unwrap();
    let c = fit.config;
    // Tolerances: a few standard errors for 400 samples at 0.5 N noise.
    assert!((c.f_d - 20.0).abs() < 0.5, "{c:?}");
    assert!((c.f_s - 30.0).abs() < 1.0, "{c:?}");
    assert!((c.v_s - 0.01).abs() < 1e-3, "{c:?}");
    assert!((c.f_v - 50.0).abs() < 2.0, "{c:?}");
    // The RMSE estimates the noise level.
    assert!(fit.rmse > 0.4 && fit.rmse < 0.6, "rmse {}", fit.rmse);
}

#[test]
fn constraints_hold_on_data_outside_the_model() {
    // Friction that falls with speed beyond the peak (negative viscous
    // coefficient): the fit keeps f_v >= 0 and F_s >= F_d.
    let v = velocities();
    let f: Vec<f64> = v
        .iter()
        .map(|&x| (30.0 - 10.0 * x.abs()) * x.signum())
        .collect();
    let fit = fit_stribeck(&v, &f, &StribeckFitOptions::default()).unwrap();
    assert!(fit.config.f_v >= 0.0 && fit.config.f_s >= fit.config.f_d);
    assert!(fit.config.validate().is_ok());
}

#[test]
fn bad_input_names_the_argument() {
    let v = velocities();
    let f = forces(StribeckConfig::reference_cylinder(), &v);
    let o = StribeckFitOptions::default();
    assert_eq!(
        fit_stribeck(&v, &f[1..], &o).unwrap_err(),
        IdentifyError::LengthMismatch {
            arg: "force",
            len: 79,
            expected: 80
        }
    );
    let mut bad = v.clone();
    bad[3] = f64::NAN;
    assert_eq!(
        fit_stribeck(&bad, &f, &o).unwrap_err(),
        IdentifyError::NotFinite { arg: "v", index: 3 }
    );
    let mut bad = f.clone();
    bad[9] = f64::INFINITY;
    assert_eq!(
        fit_stribeck(&v, &bad, &o).unwrap_err(),
        IdentifyError::NotFinite {
            arg: "force",
            index: 9
        }
    );
    assert_eq!(
        fit_stribeck(&v[..4], &f[..4], &o).unwrap_err(),
        IdentifyError::TooFewPoints {
            arg: "v",
            found: 4,
            needed: 5
        }
    );
    // Two speeds only (both signs), and all zero.
    let two = [0.1, -0.1, 0.2, -0.2, 0.1, 0.0];
    let ft = forces(StribeckConfig::reference_cylinder(), &two);
    assert_eq!(
        fit_stribeck(&two, &ft, &o).unwrap_err(),
        IdentifyError::Degenerate { arg: "v" }
    );
    let zero = [0.0; 6];
    assert_eq!(
        fit_stribeck(&zero, &zero, &o).unwrap_err(),
        IdentifyError::Degenerate { arg: "v" }
    );
    for (opts, field) in [
        (StribeckFitOptions { eta: 0.0, ..o }, "eta"),
        (StribeckFitOptions { v_s_min: 1.0, ..o }, "v_s_min"),
        (
            StribeckFitOptions {
                v_s_max: f64::NAN,
                ..o
            },
            "v_s_max",
        ),
        (StribeckFitOptions { grid: 2, ..o }, "grid"),
    ] {
        assert_eq!(fit_stribeck(&v, &f, &opts).unwrap_err().arg(), field);
    }
}
