extern crate std;
use super::*;
use crate::volume::tests::{covariance_ok, log_uniform, period, tof_sample};
use crate::volume::K_L1_SOFT;
use pneu_testkit::XorShift64Star;
use proptest::prelude::*;

const DEG: f64 = core::f64::consts::PI / 180.0;
const TAU: f64 = core::f64::consts::TAU;

fn preset() -> FusedVolumeConfig<f64> {
    FusedVolumeConfig::soft_paper()
}

fn psd_ok(e: &FusedVolumeEstimator<f64>) -> bool {
    let max = (e.config.var_max_offset, e.config.var_max_gain);
    covariance_ok(e.p11, e.p12, e.p22, max)
}

/// A 0.25 Hz, 20..80 deg rotation at 1 kHz and a 30 Hz ToF that sees
/// `l = o + g (theta - 50 deg) + b sin(...)`, noise `std`; returns the
/// estimator after `seconds` and the largest volume-rate error [m^3/s]
/// over the last half (the true rate from the true map).
fn track(o: f64, g: f64, std: f64, seconds: f64, spikes: bool) -> (FusedVolumeEstimator<f64>, f64) {
    let mut e = FusedVolumeEstimator::new(preset()).unwrap();
    let mut rng = XorShift64Star(0x9E37_79B9_7F4A_7C15);
    let dt = 1e-3;
    let n = (seconds / dt) as usize;
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let t = i as f64 * dt;
        let w = TAU * 0.25;
        let theta = 50.0 * DEG - 30.0 * DEG * (w * t).cos();
        let rate = 30.0 * DEG * w * (w * t).sin();
        let z = (i % 33 == 0).then(|| {
            let mut z = o + g * (theta - 50.0 * DEG) + std * rng.next_normal();
            if spikes && rng.next_f64() < 0.3 {
                z += 0.03 * rng.next_signed();
            }
            z
        });
        e.step(dt, theta, rate, z);
        if t > seconds / 2.0 {
            let err = e.estimate().volume_rate - K_L1_SOFT * g * rate;
            worst = worst.max(err.abs());
        }
    }
    (e, worst)
}

#[test]
fn learns_a_map_other_than_its_prior() {
    // Offset 5 mm and gain 20 % off the prior (what ballooning and a load
    // do to the map).
    let (o, g) = (preset().offset + 0.005, preset().gain * 1.2);
    let (e, worst) = track(o, g, 2e-3, 24.0, false);
    let (oh, gh) = e.map();
    assert!((oh - o).abs() < 1e-3, "offset {oh} vs {o}");
    // The gain's random walk lets it wander by some % under 2 mm noise.
    assert!((gh - g).abs() < 0.1 * g, "gain {gh} vs {g}");
    // The rate follows the encoder: its error is the gain's, about 10 % of
    // the peak rate K_l1 g 30 deg w (about 8.5e-6 m^3/s) at most.
    assert!(
        worst < 0.12 * K_L1_SOFT * g * 30.0 * DEG * TAU * 0.25,
        "{worst}"
    );
    assert!(psd_ok(&e));
}

#[test]
fn volume_rate_is_k_l1_gain_times_the_rotation_rate() {
    let mut e = FusedVolumeEstimator::new(preset()).unwrap();
    e.step(1e-3, 60.0 * DEG, 0.5, None);
    let est = e.estimate();
    let (o, g) = e.map();
    assert_eq!(est.volume_rate, K_L1_SOFT * g * 0.5);
    let l = o + g * 10.0 * DEG;
    assert!((est.distance - l).abs() < 1e-15);
    assert!((est.volume - (K_L1_SOFT * l + preset().tof.k_l0)).abs() < 1e-18);
}

#[test]
fn gated_spikes_do_not_move_the_map() {
    // SOFT case a2: 30 % of the readings off by up to 30 mm.
    let (o, g) = (preset().offset + 0.003, preset().gain);
    let (clean, _) = track(o, g, 2e-3, 24.0, false);
    let (spiky, worst) = track(o, g, 2e-3, 24.0, true);
    assert!(spiky.counters().rejected > 100, "{:?}", spiky.counters());
    assert!((spiky.map().0 - clean.map().0).abs() < 1.5e-3);
    assert!(
        worst < 0.1 * K_L1_SOFT * g * 30.0 * DEG * TAU * 0.25,
        "{worst}"
    );
}

#[test]
fn stuck_tof_is_refused_while_the_encoder_moves() {
    let c = preset();
    let mut e = FusedVolumeEstimator::new(c).unwrap();
    let z = c.offset;
    let mut stuck = 0;
    for i in 0..200 {
        let theta = 50.0 * DEG + i as f64 * 0.2 * DEG;
        if matches!(
            e.step(1e-3, theta, 0.2, Some(z)),
            UpdateOutcome::Rejected { .. }
        ) {
            stuck += 1;
        }
    }
    assert!(e.counters().stuck > 100, "{:?}", e.counters());
    assert!(stuck > 100);
    // The gain was not pulled to 0 by the frozen reading.
    assert!(e.map().1 > 0.5 * c.gain, "{:?}", e.map());
    // A stuck reading while the encoder stands still is a valid reading.
    let mut still = FusedVolumeEstimator::new(c).unwrap();
    for _ in 0..200 {
        still.step(1e-3, 50.0 * DEG, 0.0, Some(z));
    }
    assert_eq!(still.counters().stuck, 0);
}

#[test]
fn stuck_encoder_follows_the_tof_through_the_offset() {
    // The encoder reads 50 deg while the ToF moves 10 mm away: the gate
    // refuses, then re-acquisition moves the offset; the rate is 0.
    let c = preset();
    let mut e = FusedVolumeEstimator::new(c).unwrap();
    for _ in 0..40 {
        e.step(1.0 / 30.0, 50.0 * DEG, 0.0, Some(c.offset + 0.010));
    }
    assert!(e.counters().reacquired >= 1 || e.counters().accepted > 0);
    assert!((e.estimate().distance - (c.offset + 0.010)).abs() < 2e-3);
    assert_eq!(e.estimate().volume_rate, 0.0);
}

#[test]
fn bad_encoder_or_tof_samples_leave_the_map_alone() {
    let c = preset();
    let mut e = FusedVolumeEstimator::new(c).unwrap();
    e.step(1e-3, 60.0 * DEG, 0.3, None);
    let before = e;
    for (theta, rate, z) in [
        (f64::NAN, 0.3, Some(0.1)),
        (60.0 * DEG, f64::INFINITY, Some(0.1)),
        (60.0 * DEG, 0.3, Some(f64::NAN)),
        (60.0 * DEG, 0.3, None),
    ] {
        let out = e.update(theta, rate, z);
        assert_eq!(out, UpdateOutcome::Missing);
        assert_eq!(e.map(), before.map());
        assert_eq!((e.p11, e.p12, e.p22), (before.p11, before.p12, before.p22));
    }
    // A bad encoder reading keeps the rotation, with zero rate.
    e.update(f64::NAN, 0.3, None);
    assert_eq!(e.theta, 60.0 * DEG);
    assert_eq!(e.estimate().volume_rate, 0.0);
    let cn = e.counters();
    assert_eq!(cn.encoder_missing, 3);
    assert_eq!(cn.missing, 6);
    // dt <= 0 or NaN: predict does nothing.
    let p = e.p11;
    for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        e.predict(dt);
        assert_eq!(e.p11, p);
    }
}

#[test]
fn config_errors_name_the_field() {
    let check = |f: &dyn Fn(&mut FusedVolumeConfig<f64>), field: &'static str| {
        let mut c = preset();
        f(&mut c);
        let err = FusedVolumeEstimator::new(c).unwrap_err();
        assert_eq!(err.field, field, "{err:?}");
    };
    check(&|c| c.theta_center = f64::NAN, "theta_center");
    check(&|c| c.offset = f64::INFINITY, "offset");
    check(&|c| c.gain = f64::NAN, "gain");
    check(&|c| c.offset_std = -1.0, "offset_std");
    check(&|c| c.gain_std = 1e200, "gain_std");
    check(&|c| c.offset_psd = f64::NAN, "offset_psd");
    check(&|c| c.gain_psd = -1e-9, "gain_psd");
    check(&|c| c.var_max_offset = 0.0, "var_max_offset");
    check(&|c| c.var_max_gain = f64::NAN, "var_max_gain");
    check(&|c| c.stuck_after = 1, "stuck_after");
    check(&|c| c.stuck_motion = -0.1, "stuck_motion");
    check(&|c| c.tof.distance_std = 0.0, "distance_std");
    // An invalid retune changes nothing.
    let mut e = FusedVolumeEstimator::new(preset()).unwrap();
    let mut bad = preset();
    bad.gain_psd = f64::NAN;
    assert!(e.set_config(bad).is_err());
    assert_eq!(*e.config(), preset());
}

#[test]
fn f32_estimator_learns_the_map() {
    let c = FusedVolumeConfig::<f32>::soft_paper();
    let mut e = FusedVolumeEstimator::new(c).unwrap();
    let g = c.gain * 1.2;
    for i in 0..24_000 {
        let t = i as f32 * 1e-3;
        let w = (TAU * 0.25) as f32;
        let theta = (50.0 * DEG) as f32 - (30.0 * DEG) as f32 * (w * t).cos();
        let z = (i % 33 == 0).then_some(c.offset + g * (theta - c.theta_center));
        e.step(1e-3, theta, 0.0, z);
    }
    assert!((e.map().1 - g).abs() < 0.02 * g, "{:?}", e.map());
}

proptest! {
    #[test]
    fn invariants_hold_for_any_input_sequence(
        steps in proptest::collection::vec(
            (period(),
            prop_oneof![
                6 => -1.0f64..3.0,
                1 => Just(f64::NAN),
                1 => -1e6f64..1e6,
            ],
            prop_oneof![
                6 => -10.0f64..10.0,
                1 => Just(f64::INFINITY),
                1 => -1e9f64..1e9,
            ],
            // As often stuck at 0.1 m as missing.
            prop_oneof![10 => tof_sample(), 2 => Just(Some(0.1))]),
            1..400),
        q in 0.0f64..1.0,
        gate in 0.5f64..50.0,
        k in 2u32..20,
    ) {
        let mut c = preset();
        c.offset_psd = q * 1e-3;
        c.gain_psd = q;
        c.tof.gate_nis = gate;
        c.stuck_after = k;
        let mut e = FusedVolumeEstimator::new(c).unwrap();
        let n = steps.len() as u64;
        for (dt, theta, rate, z) in steps {
            e.step(dt, theta, rate, z);
            let est = e.estimate();
            prop_assert!(psd_ok(&e));
            prop_assert!(est.distance >= c.tof.distance_min && est.distance <= c.tof.distance_max);
            prop_assert!(est.volume > 0.0 && est.volume.is_finite());
            prop_assert!(est.volume_rate.is_finite() && est.distance_var.is_finite());
        }
        let cn = e.counters();
        prop_assert_eq!(cn.accepted + cn.rejected + cn.missing + cn.reacquired, n);
        prop_assert!(cn.out_of_range + cn.stuck <= cn.rejected);
        prop_assert!(cn.encoder_missing <= cn.missing);
    }
}

proptest! {
    #[test]
    fn accepted_updates_keep_the_covariance_psd_in_its_caps_and_optimal(
        steps in proptest::collection::vec(
            (1e-4f64..0.2, -1.0f64..3.0, 0.08f64..0.16), 1..300),
        q in log_uniform(-8.0, 0.0),
        std in log_uniform(-5.0, -1.0),
        var_max_offset in log_uniform(-8.0, 0.0),
        var_max_gain in log_uniform(-8.0, 0.0),
        offset_std in 0.0f64..0.05,
        gain_std in 0.0f64..0.05,
    ) {
        let mut c = preset();
        c.offset_psd = q * 1e-2;
        c.gain_psd = q;
        c.tof.distance_std = std;
        c.tof.gate_nis = 1e6;
        c.var_max_offset = var_max_offset;
        c.var_max_gain = var_max_gain;
        c.offset_std = offset_std;
        c.gain_std = gain_std;
        let mut e = FusedVolumeEstimator::new(c).unwrap();
        let r = std * std;
        for (dt, theta, z) in steps {
            e.predict(dt);
            let (p11, p12, p22) = (e.p11, e.p12, e.p22);
            let out = e.update(theta, 0.0, Some(z));
            prop_assert!(psd_ok(&e));
            if let UpdateOutcome::Accepted { .. } = out {
                // Textbook optimal-gain update P - P H^T H P / s, H = [1, d].
                let d = theta - c.theta_center;
                let (ph1, ph2) = (p11 + p12 * d, p12 + p22 * d);
                let s = ph1 + ph2 * d + r;
                let want = [p11 - ph1 * ph1 / s, p12 - ph1 * ph2 / s, p22 - ph2 * ph2 / s];
                let scale = [p11, (p11 * p22).sqrt(), p22];
                for (k, (got, want)) in [e.p11, e.p12, e.p22].into_iter().zip(want).enumerate() {
                    prop_assert!((got - want).abs() <= 1e-9 * scale[k] + 1e-300,
                        "element {}: {} vs {}", k, got, want);
                }
                // An update only removes uncertainty.
                prop_assert!(e.p11 <= p11 * (1.0 + 1e-12) && e.p22 <= p22 * (1.0 + 1e-12));
            }
        }
    }
}
