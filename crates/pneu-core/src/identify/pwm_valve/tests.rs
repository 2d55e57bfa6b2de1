extern crate std;
use super::*;
use crate::consts::L_PER_S_BAR;
use crate::error::{ConfigError, ErrorKind};
use pneu_testkit::{refusals, XorShift64Star};
use std::vec::Vec;

const TEMP: f64 = 293.15;
const P_ATM: f64 = 101_325.0;

struct Data {
    duty: Vec<f64>,
    p_up: Vec<f64>,
    p_down: Vec<f64>,
    q: Vec<f64>,
    lens: Vec<usize>,
}

impl Data {
    fn view(&self) -> PwmFlowData<'_, f64> {
        PwmFlowData {
            duty: &self.duty,
            p_up: &self.p_up,
            p_down: &self.p_down,
            mass_flow: &self.q,
        }
    }
}

/// Flow data from the forward model of eq. 2 + eq. 4a, one line per
/// supply pressure (`lines[i] = (K_c1, K_c0)` in l/(s bar)), duties
/// 0, 0.05, ..., 1, relative flow noise `noise` (of the full flow).
fn synth(lines: &[(f64, f64)], supplies: &[f64], noise: f64, seed: u64) -> Data {
    let law = PwmValveConfig::<f64>::soft_paper();
    let mut rng = XorShift64Star(seed);
    let mut d = Data {
        duty: Vec::new(),
        p_up: Vec::new(),
        p_down: Vec::new(),
        q: Vec::new(),
        lens: Vec::new(),
    };
    for (&(k1, k0), &ps) in lines.iter().zip(supplies) {
        let cfg = PwmValveConfig {
            k_c1: k1 * L_PER_S_BAR,
            k_c0: k0 * L_PER_S_BAR,
            ..law
        };
        let valve = crate::valve::PwmValve::new(cfg).unwrap();
        let full = valve.charge_flow(1.0, ps, P_ATM, TEMP);
        for i in 0..=20 {
            let u = i as f64 * 0.05;
            d.duty.push(u);
            d.p_up.push(ps);
            d.p_down.push(P_ATM);
            d.q.push(valve.charge_flow(u, ps, P_ATM, TEMP) + noise * full * rng.next_normal());
        }
        d.lens.push(21);
    }
    d
}

#[test]
fn exact_data_recovers_the_line_and_bounds() {
    let law = PwmValveConfig::<f64>::soft_paper();
    // SOFT's bounds: K_c1 in [0.5661, 0.5750], K_c0 in [0.0073, 0.0684].
    let lines = [(0.5661, 0.0684), (0.5700, 0.0300), (0.5750, 0.0073)];
    let supplies = [2.0e5, 3.0e5, 4.0e5];
    let d = synth(&lines, &supplies, 0.0, 1);
    let fit = fit_pwm_conductance(d.view(), &d.lens, TEMP, &law).unwrap();
    let close = |a: f64, b: f64| (a / L_PER_S_BAR - b).abs() < 1e-9;
    assert!(close(fit.gamma_min[0], 0.5661), "{fit:?}");
    assert!(close(fit.gamma_max[0], 0.5750), "{fit:?}");
    assert!(close(fit.gamma_min[1], 0.0073), "{fit:?}");
    assert!(close(fit.gamma_max[1], 0.0684), "{fit:?}");
    assert_eq!((fit.sets, fit.samples), (3, 63));
    // The law's other fields pass through.
    assert_eq!(fit.config.b, law.b);
    assert_eq!(fit.config.laminar_ratio, law.laminar_ratio);
    // Each set alone gives its own line exactly, with zero residual.
    let mut start = 0;
    for (i, &len) in d.lens.iter().enumerate() {
        let view = PwmFlowData {
            duty: &d.duty[start..start + len],
            p_up: &d.p_up[start..start + len],
            p_down: &d.p_down[start..start + len],
            mass_flow: &d.q[start..start + len],
        };
        let one = fit_pwm_conductance_set(view, TEMP, &law).unwrap();
        assert!(close(one.config.k_c1, lines[i].0));
        assert!(close(one.config.k_c0, lines[i].1));
        assert!(one.rmse < 1e-12 * L_PER_S_BAR, "{}", one.rmse);
        assert!(one.rmse_flow < 1e-15, "{}", one.rmse_flow);
        start += len;
    }
    // The pooled line lies inside the bounds and its RMSE is the RMS
    // of the residuals recomputed here.
    assert!(fit.config.k_c1 >= fit.gamma_min[0] && fit.config.k_c1 <= fit.gamma_max[0]);
    let valve = crate::valve::PwmValve::new(fit.config).unwrap();
    let mut se = 0.0;
    for k in 0..d.duty.len() {
        let r = d.q[k] - valve.charge_flow(d.duty[k], d.p_up[k], P_ATM, TEMP);
        se += r * r;
    }
    let rmse_flow = (se / d.duty.len() as f64).sqrt();
    assert!(
        (fit.rmse_flow - rmse_flow).abs() <= 1e-9 * rmse_flow,
        "{fit:?}"
    );
    assert!(fit.rmse > 0.0);
}

#[test]
fn noisy_data_recovers_the_line() {
    let law = PwmValveConfig::<f64>::soft_paper();
    // One line at one pressure, 1 % flow noise, 10 repeats of the grid.
    let mut all = synth(&[(0.572, 0.056)], &[3.0e5], 0.01, 7);
    for rep in 1..10 {
        let d = synth(&[(0.572, 0.056)], &[3.0e5], 0.01, 7 + rep);
        all.duty.extend(d.duty);
        all.p_up.extend(d.p_up);
        all.p_down.extend(d.p_down);
        all.q.extend(d.q);
    }
    let fit = fit_pwm_conductance_set(all.view(), TEMP, &law).unwrap();
    let k1 = fit.config.k_c1 / L_PER_S_BAR;
    let k0 = fit.config.k_c0 / L_PER_S_BAR;
    // Tolerance: a few standard errors of the 210-sample fit (noise
    // 1 % of C(1) = 0.005 l/(s bar) per sample).
    assert!((k1 - 0.572).abs() < 3e-3, "K_c1 {k1}");
    assert!((k0 - 0.056).abs() < 2e-3, "K_c0 {k0}");
    // The RMSE estimates the noise: 1 % of the full flow.
    let full = crate::valve::PwmValve::new(PwmValveConfig {
        k_c1: 0.572 * L_PER_S_BAR,
        k_c0: 0.056 * L_PER_S_BAR,
        ..law
    })
    .unwrap()
    .charge_flow(1.0, 3.0e5, P_ATM, TEMP);
    let ratio = fit.rmse_flow / (0.01 * full);
    assert!(ratio > 0.8 && ratio < 1.2, "rmse/noise {ratio}");
}

#[test]
fn knot_inside_an_interval_and_at_zero() {
    let law = PwmValveConfig::<f64>::soft_paper();
    // Knot 0.023/0.5 = 0.046 lies strictly between the duties 0 and 0.05;
    // K_c0 = 0 puts the knot at 0 (no dead zone).
    for (k1, k0) in [(0.5, 0.023), (0.5, 0.0), (0.6, 0.3)] {
        let d = synth(&[(k1, k0)], &[2.5e5], 0.0, 3);
        let fit = fit_pwm_conductance_set(d.view(), TEMP, &law).unwrap();
        assert!((fit.config.k_c1 / L_PER_S_BAR - k1).abs() < 1e-9, "{fit:?}");
        assert!((fit.config.k_c0 / L_PER_S_BAR - k0).abs() < 1e-9, "{fit:?}");
    }
}

#[test]
fn bad_input_names_the_argument() {
    let law = PwmValveConfig::<f64>::soft_paper();
    let d = synth(&[(0.57, 0.03), (0.57, 0.04)], &[2e5, 3e5], 0.0, 1);
    let fit = |d: &Data, lens: &[usize]| fit_pwm_conductance(d.view(), lens, TEMP, &law);
    let arg = |r: Result<PwmValveFit<f64>, IdentifyError>| r.unwrap_err();

    let mut short = synth(&[(0.57, 0.03), (0.57, 0.04)], &[2e5, 3e5], 0.0, 1);
    short.p_down.pop();
    assert_eq!(
        arg(fit(&short, &d.lens)),
        IdentifyError::LengthMismatch {
            arg: "p_down",
            len: 41,
            expected: 42
        }
    );
    assert_eq!(
        arg(fit(&d, &[21, 20])),
        IdentifyError::LengthMismatch {
            arg: "set_lengths",
            len: 41,
            expected: 42
        }
    );
    assert_eq!(arg(fit(&d, &[40, 2])).arg(), "set_lengths");
    assert_eq!(arg(fit(&d, &[])).arg(), "set_lengths");
    for (field, idx) in [("duty", 3), ("p_up", 5), ("p_down", 0), ("mass_flow", 41)] {
        let mut bad = synth(&[(0.57, 0.03), (0.57, 0.04)], &[2e5, 3e5], 0.0, 1);
        let v = match field {
            "duty" => &mut bad.duty,
            "p_up" => &mut bad.p_up,
            "p_down" => &mut bad.p_down,
            _ => &mut bad.q,
        };
        v[idx] = f64::NAN;
        assert_eq!(
            arg(fit(&bad, &d.lens)),
            IdentifyError::NotFinite {
                arg: field,
                index: idx
            }
        );
    }
    let out_of_range = |bad: Data, field, index| {
        let want = IdentifyError::OutOfRange { arg: field, index };
        assert_eq!(arg(fit(&bad, &d.lens)), want);
    };
    refusals! { synth(&[(0.57, 0.03), (0.57, 0.04)], &[2e5, 3e5], 0.0, 1), |bad| out_of_range;
        bad.duty[4] = 1.5 => "duty", 4;
        bad.p_down[7] = bad.p_up[7] => "p_down", 7;
        bad.p_up[2] = -1.0 => "p_up", 2;
    }
    // Degenerate: all flows zero; a single duty; only back flows.
    let mut bad = synth(&[(0.57, 0.03)], &[2e5], 0.0, 1);
    bad.q.iter_mut().for_each(|q| *q = 0.0);
    let one = |d: &Data| fit_pwm_conductance_set(d.view(), TEMP, &law);
    assert_eq!(
        arg(one(&bad)),
        IdentifyError::Degenerate { arg: "mass_flow" }
    );
    let mut bad = synth(&[(0.57, 0.03)], &[2e5], 0.0, 1);
    bad.duty.iter_mut().for_each(|u| *u = 0.5);
    assert_eq!(arg(one(&bad)), IdentifyError::Degenerate { arg: "duty" });
    let mut bad = synth(&[(0.57, 0.03)], &[2e5], 0.0, 1);
    bad.q.iter_mut().for_each(|q| *q = -*q);
    assert_eq!(
        arg(one(&bad)),
        IdentifyError::Degenerate { arg: "mass_flow" }
    );
    let tiny = PwmFlowData {
        duty: &d.duty[..2],
        p_up: &d.p_up[..2],
        p_down: &d.p_down[..2],
        mass_flow: &d.q[..2],
    };
    assert_eq!(
        fit_pwm_conductance_set(tiny, TEMP, &law).unwrap_err(),
        IdentifyError::TooFewPoints {
            arg: "duty",
            found: 2,
            needed: 3
        }
    );
    // Config: the temperature and the law's fields.
    assert_eq!(
        fit_pwm_conductance(d.view(), &d.lens, 0.0, &law).unwrap_err(),
        IdentifyError::Config(ConfigError::new("temp", ErrorKind::NotPositive))
    );
    let bad_law = PwmValveConfig { b: 1.5, ..law };
    assert_eq!(
        fit_pwm_conductance(d.view(), &d.lens, TEMP, &bad_law)
            .unwrap_err()
            .arg(),
        "b"
    );
}
