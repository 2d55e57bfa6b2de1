use super::*;
use proptest::prelude::*;

#[test]
fn quantize_rounds_to_the_nearest_multiple() {
    let q = 1e-7; // the 0.1 um encoder of VERT
    assert_eq!(quantize(0.0, q), 0.0);
    let x = 0.123_456_789_f64;
    let y = quantize(x, q);
    assert!((y - 0.123_456_8).abs() < 1e-15);
    assert!((y / q - (y / q).round()).abs() < 1e-6);
    assert_eq!(quantize(0.25, 0.5), 0.5, "ties away from zero");
    assert_eq!(quantize(-0.25, 0.5), -0.5);
    assert_eq!(quantize(0.24, 0.5), 0.0);
    assert_eq!(quantize(1.3, 0.0), 1.3, "step 0: no quantisation");
    assert_eq!(quantize(1.3, f64::NAN), 1.3);
    assert!(quantize(f64::NAN, q).is_nan());
    assert_eq!(quantize(f64::INFINITY, q), f64::INFINITY);
}

proptest! {
    #[test]
    fn quantize_error_is_at_most_half_a_step_and_monotone(
        x in -1.0f64..1.0, d in 0.0f64..1e-3, q in 1e-9f64..1e-2
    ) {
        let y = quantize(x, q);
        prop_assert!((y - x).abs() <= 0.5 * q * (1.0 + 1e-9) + 1e-15);
        prop_assert!(quantize(x + d, q) >= y);
    }
}

#[test]
fn noise_is_reproducible_and_has_the_requested_statistics() {
    let mut a = GaussianNoise::new(250.0, 42).unwrap();
    let mut b = GaussianNoise::new(250.0, 42).unwrap();
    let mut c = GaussianNoise::new(250.0, 43).unwrap();
    let n = 200_000;
    let (mut sum, mut sum_sq, mut same_as_c) = (0.0, 0.0, 0);
    for _ in 0..n {
        let x = a.sample();
        assert_eq!(x.to_bits(), b.sample().to_bits());
        if x.to_bits() == c.sample().to_bits() {
            same_as_c += 1;
        }
        sum += x;
        sum_sq += x * x;
    }
    assert_eq!(same_as_c, 0, "another seed gives another stream");
    let mean = sum / n as f64;
    let std = (sum_sq / n as f64 - mean * mean).sqrt();
    // Mean within 4 standard errors, std within 1 % (its standard error
    // is 1/sqrt(2n) = 0.16 %).
    assert!(mean.abs() < 4.0 * 250.0 / (n as f64).sqrt(), "mean {mean}");
    assert!((std / 250.0 - 1.0).abs() < 0.01, "std {std}");
    a.reset();
    b.reset();
    assert_eq!(a.sample().to_bits(), b.sample().to_bits());
    let mut z = GaussianNoise::new(0.0, 1).unwrap();
    assert_eq!(z.sample(), 0.0);
    assert_eq!(GaussianNoise::new(-1.0, 1).unwrap_err().key, "noise_std");
}

#[test]
fn noise_stream_matches_golden_values() {
    // Measured once with rand 0.10.5 (ChaCha8Rng::seed_from_u64) and
    // rand_distr 0.6.0 (StandardNormal): -0.6944943615633552,
    // 1.3842309356194527, 0.4394312270914235, 1.5123619710948333. A
    // change means seeded runs no longer repeat across versions: update
    // deliberately, with a note.
    let mut n = GaussianNoise::new(1.0, 2024).unwrap();
    let got: Vec<u64> = (0..4).map(|_| n.sample().to_bits()).collect();
    assert_eq!(got, GOLDEN);
    assert_eq!(derive_seed(2024, "sensor.tof"), GOLDEN_SEED);
}
const GOLDEN: [u64; 4] = [
    13_827_802_705_495_947_498,
    4_608_912_841_098_497_392,
    4_601_587_709_160_241_499,
    4_609_489_891_982_118_912,
];
const GOLDEN_SEED: u64 = 617_796_494_198_800_925;

#[test]
fn derived_seeds_differ_per_name_and_master() {
    let names = ["sensor.tof", "sensor.pa", "sensor.pb", "fault.0", ""];
    let mut seen = std::collections::BTreeSet::new();
    for m in [0u64, 1, 2024] {
        for n in names {
            assert!(seen.insert(derive_seed(m, n)), "collision {m} {n}");
            assert_eq!(derive_seed(m, n), derive_seed(m, n));
        }
    }
}

#[test]
fn delay_line_returns_the_value_pushed_k_calls_ago() {
    let mut d = DelayLine::new(3, -1i32);
    let out: Vec<i32> = (0..8).map(|k| d.push(k)).collect();
    assert_eq!(out, [-1, -1, -1, 0, 1, 2, 3, 4]);
    d.reset();
    assert_eq!(d.push(9), -1);
    let mut z = DelayLine::new(0, 0u8);
    assert_eq!(z.push(5), 5);
    assert_eq!(z.delay(), 0);
}

#[test]
fn rate_gate_gives_exact_long_run_rates() {
    // 30 Hz at 1 kHz: p = 33.33 ticks, intervals of 33 or 34.
    let mut g = RateGate::new(1000.0 / 30.0);
    let ticks: Vec<u64> = (0..10_000u64).filter(|_| g.tick()).collect();
    assert_eq!(ticks.len(), 300);
    assert_eq!(ticks[0], 0);
    for w in ticks.windows(2) {
        assert!(matches!(w[1] - w[0], 33 | 34), "{w:?}");
    }
    for (n, &k) in ticks.iter().enumerate() {
        assert_eq!(k, (n as f64 * 1000.0 / 30.0).ceil() as u64);
    }
    // An integer period computed in floating point: exactly every 10.
    let p = 1.0 / (100.0 * 1e-3);
    let mut g = RateGate::new(p);
    let ticks: Vec<u64> = (0..100_000u64).filter(|_| g.tick()).collect();
    assert_eq!(ticks.len(), 10_000);
    assert!(ticks.iter().enumerate().all(|(n, &k)| k == 10 * n as u64));
    // Bad periods mean every tick.
    for bad in [0.5, f64::NAN, f64::INFINITY] {
        let mut g = RateGate::new(bad);
        assert!((0..10).all(|_| g.tick()));
    }
}

#[test]
fn ideal_sensor_passes_values_through() {
    let mut s = Sensor::new(&SensorConfig::default(), 1e-3, 7).unwrap();
    for k in 0..100 {
        let x = 0.01 * k as f64;
        assert_eq!(s.sample(x), Some(x));
    }
    assert!(s.sample(f64::NAN).unwrap().is_nan());
    assert_eq!(s.sample(f64::NEG_INFINITY), Some(f64::NEG_INFINITY));
}

#[test]
fn slow_delayed_noisy_quantised_sensor() {
    // A ToF-like sensor: 50 Hz at 1 kHz (every 20 ticks), 3 ticks late,
    // 1 mm noise, 0.5 mm resolution.
    let cfg = SensorConfig {
        resolution: 5e-4,
        noise_std: 1e-3,
        delay_ticks: 3,
        update_rate_hz: Some(50.0),
    };
    let mut s = Sensor::new(&cfg, 1e-3, 11).unwrap();
    let mut noise = GaussianNoise::new(1e-3, 11).unwrap();
    let truth = |k: usize| 0.05 + 0.01 * (k as f64 * 1e-3).sin();
    let out: Vec<Option<f64>> = (0..200).map(|k| s.sample(truth(k))).collect();
    for (k, y) in out.iter().enumerate() {
        if k >= 3 && (k - 3) % 20 == 0 {
            // Recompute the documented pipeline for the sample at k - 3.
            let expect = quantize(truth(k - 3) + noise.sample(), 5e-4);
            assert_eq!(y.unwrap().to_bits(), expect.to_bits(), "tick {k}");
        } else {
            assert_eq!(*y, None, "tick {k}");
        }
    }
    // reset: the same inputs give the same readings again.
    s.reset();
    let again: Vec<Option<f64>> = (0..200).map(|k| s.sample(truth(k))).collect();
    assert_eq!(out, again);
}

#[test]
fn config_validation_names_the_key_and_range() {
    let ok = SensorConfig::default();
    let with = |f: fn(&mut SensorConfig)| {
        let mut c = ok;
        f(&mut c);
        Sensor::new(&c, 1e-3, 0).unwrap_err()
    };
    assert_eq!(with(|c| c.resolution = -1e-7).key, "resolution");
    assert_eq!(with(|c| c.noise_std = f64::NAN).key, "noise_std");
    let e = with(|c| c.delay_ticks = 100_001);
    assert_eq!(
        e.to_string(),
        "invalid `delay_ticks`: must be in [0, 100000], got 100001"
    );
    let e = with(|c| c.update_rate_hz = Some(2000.0));
    assert_eq!(e.key, "update_rate_hz");
    assert!(e.reason.contains("(0, 1000]"), "{}", e.reason);
    assert_eq!(with(|c| c.update_rate_hz = Some(0.0)).key, "update_rate_hz");
    assert_eq!(
        Sensor::new(&ok, 0.0, 0).unwrap_err().key,
        "control_period_s"
    );
    // The control rate itself is accepted (every tick).
    let c = SensorConfig {
        update_rate_hz: Some(1000.0),
        ..ok
    };
    let mut s = Sensor::new(&c, 1e-3, 0).unwrap();
    assert!((0..50).all(|k| s.sample(k as f64).is_some()));
}

#[test]
fn config_reads_from_toml_with_defaults_and_rejects_unknown_keys() {
    let c: SensorConfig = toml::from_str("noise_std = 300.0\nupdate_rate_hz = 30.0").unwrap();
    assert_eq!(
        c,
        SensorConfig {
            resolution: 0.0,
            noise_std: 300.0,
            delay_ticks: 0,
            update_rate_hz: Some(30.0),
        }
    );
    let e = toml::from_str::<SensorConfig>("noise = 1.0").unwrap_err();
    assert!(e.to_string().contains("unknown field `noise`"), "{e}");
    let e = toml::from_str::<SensorConfig>("delay_ticks = -1").unwrap_err();
    assert!(e.to_string().contains("delay_ticks"), "{e}");
    let back: SensorConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
}
