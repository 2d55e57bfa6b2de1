use super::*;
use proptest::prelude::*;
use std::f64::consts::PI;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn hand_computed_sequence() {
    let mut a = Accumulator::new();
    for x in [3.0, -4.0, 1.0, 0.0] {
        a.push(x);
    }
    assert_eq!(a.count(), 4);
    assert_eq!(a.max_abs(), 4.0);
    assert_eq!(a.mean_abs(), 2.0); // (3 + 4 + 1 + 0) / 4
    assert_eq!(a.rms(), (26.0f64 / 4.0).sqrt()); // 9 + 16 + 1 + 0
    assert_eq!(a.mean(), 0.0);
    assert_eq!(a.min(), -4.0);
    assert_eq!(a.max(), 3.0);
    assert_eq!(a.total_variation(), 13.0); // 7 + 5 + 1
    assert_eq!(a.last(), 0.0);
    assert_eq!(a.non_finite_count(), 0);
}

#[test]
fn sinusoid_rms_over_whole_periods() {
    // A sin(2 pi k / N) sampled over whole periods: the mean square is
    // exactly A^2 / 2 (N >= 3), the mean |x| is (2 / N) cot(pi / N) A
    // (sum of sin(2 pi k / N) over a half period is cot(pi / N)), which
    // tends to 2A / pi, and with N divisible by 4 the peaks are sampled,
    // so the total variation is 4A per period minus the final step
    // A sin(2 pi / N) back to zero that is not taken.
    let amp = 0.05;
    let n_per = 1000;
    let mut a = Accumulator::new();
    for k in 0..7 * n_per {
        a.push(amp * (2.0 * PI * k as f64 / n_per as f64).sin());
    }
    let n = n_per as f64;
    assert!(close(a.rms(), amp / 2f64.sqrt(), 1e-12), "{}", a.rms());
    let mae = 2.0 / n / (PI / n).tan() * amp;
    assert!(close(a.mean_abs(), mae, 1e-12), "{} {mae}", a.mean_abs());
    assert!(close(a.mean_abs(), 2.0 * amp / PI, 1e-5));
    assert!(close(a.max_abs(), amp, 1e-12));
    assert!(a.mean().abs() < 1e-15);
    let tv = 28.0 * amp - amp * (2.0 * PI / n).sin();
    assert!(
        close(a.total_variation(), tv, 1e-12),
        "{} {tv}",
        a.total_variation()
    );
}

#[test]
fn integral_of_a_held_flow() {
    // 2e-4 kg/s for 0.5 s then 1e-4 kg/s for 1 s at dt = 1 ms: 2e-4 kg.
    let mut a = Accumulator::new();
    for k in 0..1500 {
        a.push_dt(if k < 500 { 2e-4 } else { 1e-4 }, 1e-3);
    }
    assert!(close(a.integral(), 2e-4, 1e-12), "{}", a.integral());
    let mut b = Accumulator::new();
    b.push_dt(1.0, -1e-3);
    assert!(b.integral().is_nan());
}

#[test]
fn non_finite_samples_poison_the_statistics() {
    let mut a = Accumulator::new();
    assert!(a.rms().is_nan() && a.max_abs().is_nan() && a.last().is_nan());
    a.push(1.0);
    a.push(f64::NAN);
    a.push(2.0);
    assert_eq!(a.non_finite_count(), 1);
    for s in [
        Stat::MaxAbs,
        Stat::Rms,
        Stat::MeanAbs,
        Stat::TotalVariation,
        Stat::Max,
    ] {
        assert!(a.stat(s).is_nan(), "{s:?}");
    }
    assert_eq!(a.stat(Stat::Count), 3.0);
    assert_eq!(a.last(), 2.0);
    let mut b = Accumulator::new();
    b.push(f64::INFINITY);
    assert!(b.max_abs().is_nan());
    b.reset();
    b.push(1.0);
    assert_eq!(b.max_abs(), 1.0);
}

#[test]
fn compensated_sums_stay_exact_over_long_runs() {
    // 1e7 samples of 0.1: a naive sum drifts by ~1e-9 relative.
    let mut a = Accumulator::new();
    for _ in 0..10_000_000 {
        a.push(0.1);
    }
    assert!(
        (a.mean() - 0.1).abs() <= 2.0 * f64::EPSILON * 0.1,
        "{}",
        a.mean()
    );
    assert!(
        (a.rms() - 0.1).abs() <= 2.0 * f64::EPSILON * 0.1,
        "{}",
        a.rms()
    );
}

proptest! {
    #[test]
    fn streaming_matches_batch_formulas(xs in proptest::collection::vec(-1e3f64..1e3, 1..200)) {
        let mut a = Accumulator::new();
        for &x in &xs { a.push(x); }
        let n = xs.len() as f64;
        let rms = (xs.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
        let mae = xs.iter().map(|x| x.abs()).sum::<f64>() / n;
        let max = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let tv: f64 = xs.windows(2).map(|w| (w[1] - w[0]).abs()).sum();
        prop_assert!(close(a.rms(), rms, 1e-12));
        prop_assert!(close(a.mean_abs(), mae, 1e-12));
        prop_assert_eq!(a.max_abs(), max);
        prop_assert!(close(a.total_variation(), tv, 1e-12));
        // Invariants: mean |x| <= rms <= max |x|.
        prop_assert!(a.mean_abs() <= a.rms() * (1.0 + 1e-12));
        prop_assert!(a.rms() <= a.max_abs() * (1.0 + 1e-12));
    }
}

#[test]
fn collection_produces_dotted_scaled_keys() {
    let mut m = Metrics::new();
    let e1 = m.tracking_error("cyl1", "m", 1.0).unwrap();
    let u1 = m.control_input("cyl1", "u").unwrap();
    let top = m.tracking_error("", "m", 1.0).unwrap();
    let rot = m
        .add(
            &[
                (Stat::MeanAbs, "a1.fixed.rotation_mae_deg"),
                (Stat::Rms, "a1.fixed.rotation_rmse_deg"),
            ],
            180.0 / PI,
        )
        .unwrap();
    let air = m
        .add(
            &[(Stat::Integral, "air_mass_kg"), (Stat::Count, "ticks")],
            1.0,
        )
        .unwrap();
    for k in 0..4 {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        m.push(e1, 1e-3 * s);
        m.push(u1, 2.0 * s);
        m.push(top, 3e-3);
        m.push(rot, PI / 180.0 * s);
        m.push_dt(air, 1e-4, 1e-3);
    }
    let s = m.summary();
    let keys: Vec<&str> = s.keys().map(|k| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "a1.fixed.rotation_mae_deg",
            "a1.fixed.rotation_rmse_deg",
            "air_mass_kg",
            "cyl1.max_abs_error_m",
            "cyl1.mean_abs_error_m",
            "cyl1.rms_error_m",
            "cyl1.u_mean_abs",
            "cyl1.u_rms",
            "cyl1.u_total_variation",
            "max_abs_error_m",
            "mean_abs_error_m",
            "rms_error_m",
            "ticks",
        ]
    );
    assert_eq!(s["cyl1.max_abs_error_m"], 1e-3);
    assert_eq!(s["cyl1.u_rms"], 2.0);
    assert_eq!(s["cyl1.u_total_variation"], 12.0);
    assert!(close(s["a1.fixed.rotation_rmse_deg"], 1.0, 1e-12));
    assert!(close(s["air_mass_kg"], 4e-7, 1e-12));
    assert_eq!(s["ticks"], 4.0);
    assert_eq!(s["rms_error_m"], 3e-3);
    assert_eq!(m.get(u1).unwrap().count(), 4);
    m.reset();
    assert!(m.summary()["cyl1.u_rms"].is_nan());
    // NaN serialises as null in summary.json.
    assert!(serde_json::to_string(&m.summary())
        .unwrap()
        .contains("\"cyl1.u_rms\":null"));
}

#[test]
fn collection_rejects_bad_keys_and_scales() {
    let mut m = Metrics::new();
    m.tracking_error("cyl1", "m", 1.0).unwrap();
    assert_eq!(
        m.tracking_error("cyl1", "m", 1.0).unwrap_err(),
        MetricsError::DuplicateKey("cyl1.max_abs_error_m".into())
    );
    assert_eq!(
        m.add(&[(Stat::Rms, "a"), (Stat::Max, "a")], 1.0)
            .unwrap_err(),
        MetricsError::DuplicateKey("a".into())
    );
    assert!(matches!(
        m.add(&[(Stat::Rms, "a..b")], 1.0),
        Err(MetricsError::BadKey(_))
    ));
    assert!(matches!(
        m.add(&[(Stat::Rms, "")], 1.0),
        Err(MetricsError::BadKey(_))
    ));
    assert!(matches!(
        m.add(&[(Stat::Rms, "z")], f64::NAN),
        Err(MetricsError::BadScale(_))
    ));
    assert!(matches!(
        m.add(&[(Stat::Rms, "z")], 0.0),
        Err(MetricsError::BadScale(_))
    ));
    assert!(m.add(&[(Stat::Rms, "z")], -1.0).is_ok());
}
