extern crate std;
use super::*;
use nalgebra::{Matrix2, Vector2};
use pneu_testkit::XorShift64Star;
use proptest::prelude::*;
use std::vec::Vec;

const TAU: f64 = core::f64::consts::TAU;

fn preset() -> VolumeEstimatorConfig<f64> {
    VolumeEstimatorConfig::soft_paper()
}

/// A period of the estimators' property tests: plausible, NaN, negative
/// or huge, 4 : 1 : 1 : 1.
pub(crate) fn period() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => 1e-5f64..0.1,
        1 => Just(f64::NAN),
        1 => Just(-1.0),
        1 => 1.0f64..1e6,
    ]
}

/// A ToF sample of the estimators' property tests: missing, plausible,
/// NaN or wild, 2 : 6 : 1 : 1.
pub(crate) fn tof_sample() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        2 => Just(None),
        6 => (0.07f64..0.17).prop_map(Some),
        1 => Just(Some(f64::NAN)),
        1 => (-1e3f64..1e3).prop_map(Some),
    ]
}

/// A 2x2 covariance `[[p11, p12], [p12, p22]]` is finite, positive
/// semi-definite (to a relative 1e-12) and inside its caps `max`.
pub(crate) fn covariance_ok(p11: f64, p12: f64, p22: f64, max: (f64, f64)) -> bool {
    p11.is_finite()
        && p12.is_finite()
        && p22.is_finite()
        && p11 >= 0.0
        && p22 >= 0.0
        && p11 <= max.0
        && p22 <= max.1
        && p12 * p12 <= p11 * p22 * (1.0 + 1e-12)
}

fn psd_ok(e: &VolumeEstimator<f64>) -> bool {
    let max = (e.config.var_max_distance, e.config.var_max_rate);
    covariance_ok(e.p11, e.p12, e.p22, max)
}

#[test]
fn preset_reading_gives_tens_of_cm3() {
    let c = preset();
    c.validate().unwrap();
    let mut e = VolumeEstimator::new(c).unwrap();
    // SOFT eq. 10 with l in mm and V in 10^4 mm^3 = 1e-5 m^3.
    let paper = |l_mm: f64| (0.0362 * l_mm - 1.6307) * 1e-5;
    for l_mm in [80.0, 100.0, 120.0, 160.0] {
        e.reset_to(l_mm * 1e-3);
        let v = e.estimate().volume;
        assert!((v - paper(l_mm)).abs() < 1e-18, "{l_mm}: {v}");
    }
    let (v_lo, v_hi) = (paper(80.0), paper(160.0));
    assert!(v_lo > 10e-6 && v_hi < 100e-6, "{v_lo} {v_hi}");
    assert!(v_hi / v_lo - 1.0 > 0.2);
    // dV/dt = K_l1 dl/dt
    e.reset_to(0.1);
    e.v = 0.02;
    let est = e.estimate();
    assert_eq!(est.volume_rate, K_L1_SOFT * 0.02);
}

#[test]
fn config_errors_name_the_field() {
    let base = preset();
    let check = |f: &dyn Fn(&mut VolumeEstimatorConfig<f64>), field: &'static str, kind| {
        let mut c = base;
        f(&mut c);
        assert_eq!(
            VolumeEstimator::new(c).unwrap_err(),
            ConfigError::new(field, kind),
            "{field}"
        );
    };
    use ErrorKind::*;
    check(&|c| c.k_l1 = f64::NAN, "k_l1", NotFinite);
    check(&|c| c.k_l0 = f64::INFINITY, "k_l0", NotFinite);
    check(&|c| c.distance_min = -0.01, "distance_min", Negative);
    check(&|c| c.distance_max = 0.05, "distance_min", BoundsReversed);
    check(&|c| c.distance_max = 0.08, "distance_min", BoundsReversed);
    // V(0.04 m) = 3.62e-4 * 0.04 - 1.6307e-5 < 0
    check(&|c| c.distance_min = 0.04, "distance_min", OutOfRange);
    check(
        &|c| {
            c.k_l1 = -1e-4;
            c.k_l0 = 1.5e-5;
        },
        "distance_max",
        OutOfRange,
    );
    check(
        &|c| c.initial_distance = 0.2,
        "initial_distance",
        OutOfRange,
    );
    check(&|c| c.distance_std = 0.0, "distance_std", NotPositive);
    check(&|c| c.distance_std = 1e-200, "distance_std", NotPositive);
    check(&|c| c.accel_psd = -1.0, "accel_psd", Negative);
    check(
        &|c| c.initial_rate_std = f64::NAN,
        "initial_rate_std",
        NotFinite,
    );
    check(&|c| c.gate_nis = 0.0, "gate_nis", NotPositive);
    check(&|c| c.reacquire_after = 0, "reacquire_after", OutOfRange);
    check(
        &|c| c.reacquire_spread = -1e-3,
        "reacquire_spread",
        Negative,
    );
    check(
        &|c| c.var_max_distance = 0.0,
        "var_max_distance",
        NotPositive,
    );
    check(
        &|c| c.var_max_rate = f64::INFINITY,
        "var_max_rate",
        NotFinite,
    );
    // A refused retune leaves the estimator unchanged.
    let mut e = VolumeEstimator::new(base).unwrap();
    e.step(0.03, Some(0.1));
    let before = e;
    let mut bad = base;
    bad.gate_nis = -1.0;
    assert!(e.set_config(bad).is_err());
    assert_eq!(e, before);
}

#[test]
fn static_model_is_the_exact_recursive_mean() {
    // q = 0 and a known zero rate: the filter is the scalar estimator of
    // a constant, whose posterior after n samples is
    // l_n = (l0/p0 + sum z / r) / (1/p0 + n/r), P_n = 1 / (1/p0 + n/r).
    let mut c = preset();
    c.accel_psd = 0.0;
    c.initial_rate_std = 0.0;
    c.gate_nis = 1e30;
    let mut e = VolumeEstimator::new(c).unwrap();
    let (l0, p0, r) = (
        c.initial_distance,
        c.var_max_distance,
        c.distance_std.powi(2),
    );
    let mut rng = XorShift64Star(7);
    let mut sum = 0.0;
    for n in 1..=2000 {
        // predict-only ticks in between change nothing (v = 0, q = 0)
        for _ in 0..(n % 5) {
            e.predict(1e-3 + 1e-2 * rng.next_f64());
        }
        let z = 0.1 + 0.002 * rng.next_normal();
        sum += z;
        assert!(matches!(e.update(Some(z)), UpdateOutcome::Accepted { .. }));
        let info = 1.0 / p0 + n as f64 / r;
        let mean = (l0 / p0 + sum / r) / info;
        let est = e.estimate();
        assert!((est.distance - mean).abs() < 1e-13, "n {n}");
        assert!(
            (est.distance_var - 1.0 / info).abs() < 1e-12 / info,
            "n {n}"
        );
        assert_eq!(est.distance_rate, 0.0);
    }
    assert_eq!(e.counters().accepted, 2000);
}

#[test]
fn zero_process_noise_is_the_batch_line_fit() {
    // q = 0: the state is a line l(t) = l(0) + v t, and the filter must
    // give the batch MAP estimate of (l(0), v) from the prior and all
    // samples (information form, 2x2), propagated to the last sample.
    let mut c = preset();
    c.accel_psd = 0.0;
    c.initial_rate_std = 0.5;
    c.var_max_distance = 1.0;
    c.var_max_rate = 1.0;
    c.gate_nis = 1e30;
    let mut e = VolumeEstimator::new(c).unwrap();
    e.reset_to(0.1);
    let r = c.distance_std.powi(2);
    let mut lambda = Matrix2::new(1.0 / r, 0.0, 0.0, 1.0 / 0.25);
    let mut eta = Vector2::new(0.1 / r, 0.0);
    let mut rng = XorShift64Star(11);
    let mut t = 0.0;
    for k in 0..300 {
        let dt = 0.02 + 0.03 * rng.next_f64();
        t += dt;
        e.predict(dt);
        let z = 0.1 + 0.004 * t + 0.002 * rng.next_normal();
        assert!(matches!(e.update(Some(z)), UpdateOutcome::Accepted { .. }));
        let h = Vector2::new(1.0, t);
        lambda += h * h.transpose() / r;
        eta += h * z / r;
        if k % 30 == 29 {
            let cov0 = lambda.try_inverse().unwrap();
            let th = cov0 * eta;
            let f = Matrix2::new(1.0, t, 0.0, 1.0);
            let cov = f * cov0 * f.transpose();
            let est = e.estimate();
            assert!((est.distance - (th[0] + th[1] * t)).abs() < 1e-11, "k {k}");
            assert!((est.distance_rate - th[1]).abs() < 1e-10, "k {k}");
            assert!((est.distance_var - cov[(0, 0)]).abs() < 1e-9 * cov[(0, 0)]);
            assert!((est.rate_var - cov[(1, 1)]).abs() < 1e-9 * cov[(1, 1)]);
            assert!((e.p12 - cov[(0, 1)]).abs() < 1e-9 * cov[(0, 1)].abs());
        }
    }
    // The fit found the slope of the data.
    assert!((e.estimate().distance_rate - 0.004).abs() < 1e-3);
}

#[test]
fn matches_a_textbook_kalman_filter_with_process_noise() {
    // Independent reference: standard-form KF with nalgebra matrices,
    // P = F P F^T + Q, K = P H^T / S, P = (I - K H) P.
    let mut c = preset();
    c.gate_nis = 1e30;
    c.var_max_distance = 1.0;
    c.var_max_rate = 100.0;
    c.accel_psd = 0.05;
    let q = c.accel_psd;
    let r = c.distance_std.powi(2);
    let mut e = VolumeEstimator::new(c).unwrap();
    let mut x = Vector2::new(c.initial_distance, 0.0);
    let mut p = Matrix2::new(c.var_max_distance, 0.0, 0.0, c.initial_rate_std.powi(2));
    let mut rng = XorShift64Star(3);
    let mut t = 0.0;
    let mut last_k1 = 0.0;
    let mut k1 = 0.0;
    for k in 0..3000 {
        let dt = 1e-3 * (1.0 + 30.0 * rng.next_f64());
        t += dt;
        let f = Matrix2::new(1.0, dt, 0.0, 1.0);
        let qm = Matrix2::new(dt.powi(3) / 3.0, dt * dt / 2.0, dt * dt / 2.0, dt) * q;
        x = f * x;
        p = f * p * f.transpose() + qm;
        e.predict(dt);
        let z = 0.12 + 0.02 * (TAU * 0.1 * t).sin() + 0.002 * rng.next_normal();
        let s = p[(0, 0)] + r;
        let kg = Vector2::new(p[(0, 0)], p[(1, 0)]) / s;
        x += kg * (z - x[0]);
        p = (Matrix2::identity() - kg * Vector2::new(1.0, 0.0).transpose()) * p;
        e.update(Some(z));
        let est = e.estimate();
        assert!((est.distance - x[0]).abs() < 1e-12, "k {k}");
        assert!((est.distance_rate - x[1]).abs() < 1e-10, "k {k}");
        assert!(
            (est.distance_var - p[(0, 0)]).abs() < 1e-9 * p[(0, 0)],
            "k {k}"
        );
        assert!((est.rate_var - p[(1, 1)]).abs() < 1e-9 * p[(1, 1)], "k {k}");
        last_k1 = k1;
        k1 = kg[0];
    }
    // Random dt, so the gain fluctuates, but it stays a proper gain.
    assert!(k1 > 0.0 && k1 < 1.0 && last_k1 > 0.0 && last_k1 < 1.0);
}

/// Results of [`spike_scenario`].
struct SpikeRun<T> {
    spikes: u64,
    out_of_range_spikes: u64,
    spikes_used: u64,
    genuine: u64,
    genuine_rejected: u64,
    expect_missing: u64,
    samples: u64,
    rms: f64,
    max_err: f64,
    rms_rate: f64,
    est: VolumeEstimator<T>,
}

/// The spike scenario on T: 1 kHz prediction, ToF at 30.3 Hz (every 33
/// ticks), truth 0.12 + 0.02 sin(2 pi 0.1 t) m, 2 mm noise, dropouts
/// (`None` every 17th sample, NaN every 29th), in-range spikes (pairs
/// 25-35 mm off the truth, every 40 samples) and out-of-range spikes (a
/// hand on the sensor, 30 mm, or no target, 8.19 m). Errors are measured
/// after 2 s.
fn spike_scenario<T: Real>(seconds: f64) -> SpikeRun<T> {
    let mut e = VolumeEstimator::new(VolumeEstimatorConfig::<T>::soft_paper()).unwrap();
    let mut rng = XorShift64Star(42);
    let dt = 1e-3;
    let mut r = SpikeRun {
        spikes: 0,
        out_of_range_spikes: 0,
        spikes_used: 0,
        genuine: 0,
        genuine_rejected: 0,
        expect_missing: 0,
        samples: 0,
        rms: 0.0,
        max_err: 0.0,
        rms_rate: 0.0,
        est: e,
    };
    let (mut se, mut sv, mut n) = (0.0, 0.0, 0.0);
    let ticks = (seconds / dt) as u64;
    for tick in 1..=ticks {
        let t = tick as f64 * dt;
        let truth = 0.12 + 0.02 * (TAU * 0.1 * t).sin();
        let rate = 0.02 * TAU * 0.1 * (TAU * 0.1 * t).cos();
        e.predict(T::of(dt));
        if tick % 33 == 0 {
            r.samples += 1;
            let idx = r.samples;
            let phase = idx % 40;
            let (z, spike) = if idx % 17 == 0 {
                (None, false)
            } else if idx % 29 == 0 {
                (Some(f64::NAN), false)
            } else if phase == 20 || phase == 21 {
                let sign = if rng.next_f64() < 0.5 { -1.0 } else { 1.0 };
                (Some(truth + sign * (0.025 + 0.01 * rng.next_f64())), true)
            } else if phase == 30 {
                (Some(if idx % 80 == 30 { 0.03 } else { 8.19 }), true)
            } else {
                (Some(truth + 0.002 * rng.next_normal()), false)
            };
            let out = e.update(z.map(T::of));
            let used = matches!(
                out,
                UpdateOutcome::Accepted { .. } | UpdateOutcome::Reacquired
            );
            if spike {
                let zv = z.unwrap_or(0.0);
                r.out_of_range_spikes += u64::from(!(0.08..=0.16).contains(&zv));
                r.spikes += 1;
                r.spikes_used += u64::from(used);
            } else if z.is_some_and(f64::is_finite) {
                r.genuine += 1;
                r.genuine_rejected += u64::from(!used);
            } else {
                r.expect_missing += 1;
            }
        }
        if t > 2.0 {
            let est = e.estimate();
            let err = est.distance.to_f64() - truth;
            se += err * err;
            sv += (est.distance_rate.to_f64() - rate).powi(2);
            r.max_err = r.max_err.max(err.abs());
            n += 1.0;
        }
    }
    r.rms = (se / n).sqrt();
    r.rms_rate = (sv / n).sqrt();
    r.est = e;
    r
}

#[test]
fn rejects_injected_spikes_while_tracking_a_moving_target() {
    let r = spike_scenario::<f64>(60.0);
    let c = r.est.counters();
    std::println!(
        "spikes {} (used {}), genuine {} (rejected {}), rms {:.3e} m, max {:.3e} m, \
             rate rms {:.3e} m/s, {c:?}",
        r.spikes,
        r.spikes_used,
        r.genuine,
        r.genuine_rejected,
        r.rms,
        r.max_err,
        r.rms_rate
    );
    assert!(r.spikes > 100);
    assert_eq!(r.spikes_used, 0, "every spike is rejected");
    // Rejections are exactly the spikes plus rare genuine tail samples
    // (3-sigma gate: 0.27 % expected); no re-acquisition on spikes.
    assert_eq!(c.rejected, r.spikes + r.genuine_rejected);
    assert_eq!(c.out_of_range, r.out_of_range_spikes);
    assert!(r.genuine_rejected * 100 <= r.genuine);
    assert_eq!(c.reacquired, 0);
    assert_eq!(c.missing, r.expect_missing);
    assert_eq!(
        c.accepted + c.rejected + c.missing + c.reacquired,
        r.samples
    );
    // Tracking: the 2 mm noise is filtered down to the steady-state
    // 1.0 mm of the preset's doc plus its 0.3 mm lag (measured: rms
    // 1.02 mm, max 3.4 mm, rate rms 3.2 mm/s against a 12.6 mm/s rate
    // amplitude and a 5.2 mm/s steady-state rate std); the volume is
    // eq. 10.
    assert!(r.rms < 1.2e-3, "rms {}", r.rms);
    assert!(r.max_err < 4.0e-3, "max {}", r.max_err);
    assert!(r.rms_rate < 5.2e-3, "rate rms {}", r.rms_rate);
    let est = r.est.estimate();
    assert_eq!(est.volume, K_L1_SOFT * est.distance + K_L0_SOFT);
    assert!(psd_ok(&r.est));
}

#[test]
fn f32_estimator_tracks_and_rejects_spikes() {
    let r = spike_scenario::<f32>(30.0);
    std::println!(
        "f32: rms {:.3e} max {:.3e} genuine rejected {}/{}",
        r.rms,
        r.max_err,
        r.genuine_rejected,
        r.genuine
    );
    assert!(r.spikes > 50);
    assert_eq!(r.spikes_used, 0);
    assert!(r.genuine_rejected * 100 <= r.genuine);
    assert!(
        r.rms < 1.2e-3 && r.max_err < 4.0e-3,
        "{} {}",
        r.rms,
        r.max_err
    );
    let c = r.est.counters();
    assert_eq!(c.reacquired, 0);
    assert_eq!(
        c.accepted + c.rejected + c.missing + c.reacquired,
        r.samples
    );
}

/// Static target at 0.1 m, then a persistent jump to 0.13 m at sample
/// 150; q = 0 so P never grows back and the gate stays narrow.
fn jump_run(reacquire_after: u32) -> (Vec<UpdateOutcome<f64>>, VolumeEstimator<f64>) {
    let mut c = preset();
    c.accel_psd = 0.0;
    c.reacquire_after = reacquire_after;
    let mut e = VolumeEstimator::new(c).unwrap();
    let mut rng = XorShift64Star(5);
    let mut out = Vec::new();
    for k in 0..300 {
        let truth = if k < 150 { 0.10 } else { 0.13 };
        out.push(e.step(0.033, Some(truth + 0.002 * rng.next_normal())));
    }
    (out, e)
}

#[test]
fn reacquires_after_a_persistent_jump() {
    // Without the rule the filter locks out: every sample after the jump
    // is rejected.
    let (out, e) = jump_run(u32::MAX);
    assert!(out[150..]
        .iter()
        .all(|o| matches!(o, UpdateOutcome::Rejected { .. })));
    assert!((e.estimate().distance - 0.10).abs() < 1e-3);
    // With K = 10: re-acquired on the 10th consistent rejection, then
    // tracking the new level.
    let (out, e) = jump_run(10);
    let first = out
        .iter()
        .position(|o| matches!(o, UpdateOutcome::Reacquired))
        .unwrap();
    assert_eq!(first, 159, "{:?}", &out[150..170]);
    assert!(out[150..159]
        .iter()
        .all(|o| matches!(o, UpdateOutcome::Rejected { .. })));
    let c = e.counters();
    assert_eq!(c.reacquired, 1);
    assert_eq!(c.accepted + c.rejected + c.missing + c.reacquired, 300);
    assert!(
        (e.estimate().distance - 0.13).abs() < 1.5e-3,
        "{:?}",
        e.estimate()
    );
    let late_rejects = out[160..]
        .iter()
        .filter(|o| !matches!(o, UpdateOutcome::Accepted { .. }))
        .count();
    assert!(late_rejects <= 2, "{late_rejects}");
}

#[test]
fn scattered_rejections_never_reacquire() {
    // A hand in the beam: readings 25 mm either side of the truth,
    // alternating, so any two consecutive rejections are 50 mm apart.
    // Static model (q = 0, zero rate), so the gate stays narrow.
    let mut c = preset();
    c.accel_psd = 0.0;
    c.initial_rate_std = 0.0;
    let mut e = VolumeEstimator::new(c).unwrap();
    let mut rng = XorShift64Star(9);
    for _ in 0..100 {
        e.step(0.033, Some(0.11 + 0.002 * rng.next_normal()));
    }
    for k in 0..200 {
        let z = if k % 2 == 0 { 0.085 } else { 0.135 };
        assert!(matches!(
            e.step(0.033, Some(z)),
            UpdateOutcome::Rejected { .. }
        ));
    }
    assert_eq!(e.counters().reacquired, 0);
    assert!((e.estimate().distance - 0.11).abs() < 1e-3);
    // The truth is accepted again at once.
    assert!(matches!(
        e.step(0.033, Some(0.111)),
        UpdateOutcome::Accepted { .. }
    ));
}

#[test]
fn bad_inputs_leave_the_state_alone() {
    let mut e = VolumeEstimator::new(preset()).unwrap();
    for k in 0..30 {
        e.step(0.033, Some(0.1 + 1e-4 * k as f64));
    }
    let before = e;
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        e.predict(dt);
    }
    assert_eq!(e, before);
    for z in [
        None,
        Some(f64::NAN),
        Some(f64::INFINITY),
        Some(f64::NEG_INFINITY),
    ] {
        assert_eq!(e.update(z), UpdateOutcome::Missing);
    }
    assert_eq!(e.counters().missing, before.counters().missing + 4);
    let mut e2 = e;
    e2.counters = before.counters;
    assert_eq!(e2, before);
    // reset_to(NaN) is ignored; step = predict + update.
    e.reset_to(f64::NAN);
    let mut a = e;
    let mut b = e;
    assert_eq!(a.step(0.01, Some(0.103)), {
        b.predict(0.01);
        b.update(Some(0.103))
    });
    assert_eq!(a, b);
    // Retuning keeps the state.
    let mut c = preset();
    c.gate_nis = 16.0;
    let mut d = e;
    d.set_config(c).unwrap();
    assert_eq!(
        (d.l, d.v, d.p11, d.p12, d.p22),
        (e.l, e.v, e.p11, e.p12, e.p22)
    );
}

#[test]
fn covariance_stays_bounded_over_a_long_outage() {
    let mut e = VolumeEstimator::new(preset()).unwrap();
    e.step(0.033, Some(0.1));
    e.v = 0.01;
    for _ in 0..1_000_000 {
        e.predict(1e-3);
    }
    assert!(psd_ok(&e));
    assert_eq!(e.p11, preset().var_max_distance);
    // Drifted into the upper bound; an outward rate is stopped there.
    assert_eq!(e.estimate().distance, preset().distance_max);
    assert!(e.estimate().distance_rate <= 0.0);
    // No lockout: the caps cover the range, the next sample is accepted.
    assert!(matches!(
        e.update(Some(0.085)),
        UpdateOutcome::Accepted { .. }
    ));
    // An absurd step overflows P: caps, distance still in range.
    e.v = 0.3;
    e.predict(1e300);
    assert!(psd_ok(&e));
    let est = e.estimate();
    assert!(est.distance >= 0.08 && est.distance <= 0.16);
    assert!(est.volume > 0.0);
}

proptest! {
    #[test]
    fn invariants_hold_for_any_input_sequence(
        steps in proptest::collection::vec(
            // Infinite as often as NaN.
            (prop_oneof![7 => period(), 1 => Just(f64::INFINITY)], tof_sample()),
            1..400),
        q in 0.0f64..1.0,
        gate in 0.5f64..50.0,
        k in 1u32..20,
    ) {
        let mut c = preset();
        c.accel_psd = q;
        c.gate_nis = gate;
        c.reacquire_after = k;
        let mut e = VolumeEstimator::new(c).unwrap();
        let n = steps.len() as u64;
        for (dt, z) in steps {
            e.step(dt, z);
            let est = e.estimate();
            prop_assert!(psd_ok(&e));
            prop_assert!(est.distance >= c.distance_min && est.distance <= c.distance_max);
            prop_assert!(est.distance_rate.is_finite() && est.volume > 0.0);
            prop_assert!(est.volume_rate.is_finite());
        }
        let cn = e.counters();
        prop_assert_eq!(cn.accepted + cn.rejected + cn.missing + cn.reacquired, n);
        prop_assert!(cn.out_of_range <= cn.rejected);
    }
}

/// A positive scale spread log-uniformly over `10^lo .. 10^hi`.
pub(crate) fn log_uniform(lo: f64, hi: f64) -> impl Strategy<Value = f64> {
    (lo..hi).prop_map(|e| 10f64.powf(e))
}

/// The gate as it was decided with the division: `nu^2 (1 / s)` finite and
/// at most `gate_nis`.
fn divided_gate(nu2: f64, s: f64, gate_nis: f64) -> bool {
    let nis = nu2 * (1.0 / s);
    nis.is_finite() && nis <= gate_nis
}

proptest! {
    #[test]
    fn gate_without_division_decides_as_with_it(
        nu in prop_oneof![
            6 => (-1.0f64..1.0).prop_flat_map(|sign| log_uniform(-160.0, 160.0)
                .prop_map(move |m| if sign < 0.0 { -m } else { m })),
            1 => Just(0.0),
            1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        ],
        s in prop_oneof![
            8 => log_uniform(-300.0, 300.0),
            1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-1.0), Just(0.0),
                             Just(f64::MIN_POSITIVE / 8.0)],
        ],
        gate_nis in log_uniform(-6.0, 6.0),
        // Half the cases at `nu^2 = 10^e gate_nis s`: near the boundary
        // (within 10^-6 relative for a tenth of them) and either side.
        near in prop_oneof![
            1 => Just(None),
            8 => (-1.0f64..1.0).prop_map(Some),
            1 => (-1e-6f64..1e-6).prop_map(Some),
        ],
    ) {
        let nu = match near {
            Some(e) if s > 0.0 && s.is_finite() => (10f64.powf(e) * gate_nis * s).sqrt(),
            _ => nu,
        };
        let nu2 = nu * nu;
        let new = gate(nu2, s, gate_nis);
        let usable = s > 0.0 && (1.0 / s).is_finite() && (gate_nis * s).is_finite();
        if !usable {
            // NaN, negative, zero, infinite or subnormal variance, or a
            // bound that overflows: refused.
            prop_assert_eq!(new, None);
        } else {
            let nis = nu2 * (1.0 / s);
            // Away from the boundary, where the two roundings may differ.
            if !nis.is_finite() || (nis - gate_nis).abs() > 1e-12 * gate_nis {
                prop_assert_eq!(new.is_some(), divided_gate(nu2, s, gate_nis), "nis {} gate {}", nis, gate_nis);
            }
            // A pass hands back the same inverse the old gate computed.
            if let Some(inv_s) = new {
                prop_assert_eq!(inv_s, 1.0 / s);
            }
        }
    }

    #[test]
    fn accepted_updates_keep_the_covariance_psd_in_its_caps_and_optimal(
        steps in proptest::collection::vec((1e-4f64..0.2, 0.08f64..0.16), 1..300),
        q in log_uniform(-8.0, 1.0),
        std in log_uniform(-5.0, -1.0),
        var_max_distance in log_uniform(-8.0, 0.0),
        var_max_rate in log_uniform(-4.0, 2.0),
        rate_std in 0.0f64..1.0,
    ) {
        let mut c = preset();
        c.accel_psd = q;
        c.distance_std = std;
        c.var_max_distance = var_max_distance;
        c.var_max_rate = var_max_rate;
        c.initial_rate_std = rate_std;
        c.gate_nis = 1e6;
        let mut e = VolumeEstimator::new(c).unwrap();
        let r = std * std;
        for (dt, z) in steps {
            e.predict(dt);
            let (p11, p12, p22) = (e.p11, e.p12, e.p22);
            let out = e.update(Some(z));
            prop_assert!(psd_ok(&e));
            if let UpdateOutcome::Accepted { .. } = out {
                // Textbook optimal-gain update P - P H^T H P / s, H = [1, 0].
                let s = p11 + r;
                let want = [p11 - p11 * p11 / s, p12 - p11 * p12 / s, p22 - p12 * p12 / s];
                let scale = [p11, (p11 * p22).sqrt(), p22];
                for (k, (got, want)) in [e.p11, e.p12, e.p22].into_iter().zip(want).enumerate() {
                    prop_assert!((got - want).abs() <= 1e-10 * scale[k] + 1e-300,
                        "element {}: {} vs {}", k, got, want);
                }
                // An update only removes uncertainty.
                prop_assert!(e.p11 <= p11 && e.p22 <= p22 * (1.0 + 1e-12));
            }
        }
    }
}
