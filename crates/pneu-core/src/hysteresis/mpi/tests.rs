use super::*;
use crate::error::ErrorKind;
use crate::hysteresis::{deadzone, play};
use pneu_testkit::Lcg64;
use proptest::prelude::*;
use std::vec::Vec;

type P10 = MpiParams<f64, 10, 10>;

/// A seeded random walk in [lo, hi] starting at 0 (the rest input).
fn walk(seed: u64, n: usize, lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let mut rng = Lcg64::mmix(seed);
    // The seed is mixed once before the walk starts.
    rng.next_u64();
    rng.walk(n, lo, hi, step)
}

/// Reference forward model written straight from eq. 5-9 with the
/// scalar operators.
fn reference_forward(p: &P10, xs: &[f64]) -> Vec<f64> {
    let mut state: [f64; 10] = p.y0.into();
    xs.iter()
        .map(|&x| {
            let mut y = 0.0;
            for (i, s) in state.iter_mut().enumerate() {
                *s = play(x, *s, p.r_h[i]);
                y += p.w_h[i] * *s;
            }
            (0..10).map(|i| p.w_d[i] * deadzone(y, p.d[i])).sum()
        })
        .collect()
}

#[test]
fn table2_matches_reference_and_loading_curve() {
    let p = P10::soft_table2_kpa_deg();
    let mut m = Mpi::new(p).unwrap();
    let xs = walk(7, 2000, 0.0, 70.0, 4.0);
    let want = reference_forward(&p, &xs);
    for (x, w) in xs.iter().zip(&want) {
        assert!((m.forward(*x) - w).abs() < 1e-12);
    }
    // Loading curve from rest at a few pressures (kPa -> deg), the
    // figures quoted in the preset's doc.
    let mut m = Mpi::new(p).unwrap();
    let mut at = [(10.0, 0.0), (20.0, 0.0), (35.0, 0.0), (60.0, 0.0)];
    let mut k = 0;
    for i in 0..=600 {
        let x = i as f64 * 0.1;
        let z = m.forward(x);
        if k < at.len() && (x - at[k].0).abs() < 1e-9 {
            at[k].1 = z;
            k += 1;
        }
    }
    let expect = [2.4, 15.6, 49.8, 110.2];
    for (i, (x, z)) in at.iter().enumerate() {
        assert!(
            (z - expect[i]).abs() < 0.01 * expect[i],
            "z({x} kPa) = {z} deg, doc says {}",
            expect[i]
        );
    }
}

#[test]
fn table2_inverse_parameters_by_eq25() {
    let p = P10::soft_table2_kpa_deg();
    let ip = p.inverse_params().unwrap();
    // Recompute each printed formula directly.
    let cum = |w: &SVector<f64, 10>, i: usize| -> f64 { (0..=i).map(|j| w[j]).sum() };
    assert_eq!(ip.w_h[0], 1.0 / p.w_h[0]);
    assert_eq!(ip.w_d[0], 1.0 / p.w_d[0]);
    for i in 1..10 {
        let wh = -p.w_h[i] / (cum(&p.w_h, i) * cum(&p.w_h, i - 1));
        let wd = -p.w_d[i] / (cum(&p.w_d, i) * cum(&p.w_d, i - 1));
        assert!((ip.w_h[i] - wh).abs() < 1e-12 * wh.abs().max(1.0));
        assert!((ip.w_d[i] - wd).abs() < 1e-12 * wd.abs().max(1.0));
    }
    for i in 0..10 {
        let r: f64 = (0..=i).map(|j| p.w_h[j] * (p.r_h[i] - p.r_h[j])).sum();
        let d: f64 = (0..=i).map(|j| p.w_d[j] * (p.d[i] - p.d[j])).sum();
        assert!((ip.r_h[i] - r).abs() < 1e-12 * r.max(1.0));
        assert!((ip.d[i] - d).abs() < 1e-12 * d.max(1.0));
        assert_eq!(ip.y0[i], 0.0);
    }
    // Equal forward thresholds -> equal inverse thresholds.
    assert_eq!(p.d[7], p.d[8]);
    assert_eq!(ip.d[7], ip.d[8]);
    // Inverse cumulative weights are the reciprocals 1/W_i.
    for i in 0..10 {
        assert!((cum(&ip.w_h, i) - 1.0 / cum(&p.w_h, i)).abs() < 1e-9);
        assert!((cum(&ip.w_d, i) - 1.0 / cum(&p.w_d, i)).abs() < 1e-9);
    }
}

fn round_trip_error(p: &P10, xs: &[f64]) -> f64 {
    let mut f = Mpi::new(*p).unwrap();
    let mut g = MpiInverse::new(*p).unwrap();
    xs.iter()
        .map(|&x| (g.inverse(f.forward(x)) - x).abs())
        .fold(0.0, f64::max)
}

#[test]
fn table2_round_trip_from_rest() {
    let p = P10::soft_table2_kpa_deg();
    for seed in 0..20 {
        let xs = walk(seed, 5000, -10.0, 80.0, 6.0);
        let e = round_trip_error(&p, &xs);
        assert!(e < 1e-9, "seed {seed}: {e}");
    }
    // Large jumps, including crossing every threshold in one sample.
    let xs = [60.0, -5.0, 70.0, 0.0, 33.3, 33.2, 0.0, 80.0];
    assert!(round_trip_error(&p, &xs) < 1e-9);
}

#[test]
fn table2_round_trip_si_and_scaling() {
    let si = P10::soft_table2_si();
    let kpa = P10::soft_table2_kpa_deg();
    let scaled = kpa.scaled(1000.0, core::f64::consts::PI / 180.0).unwrap();
    let mut a = Mpi::new(si).unwrap();
    let mut b = Mpi::new(scaled).unwrap();
    let mut c = Mpi::new(kpa).unwrap();
    let mut inv = MpiInverse::new(si).unwrap();
    for x in walk(3, 3000, 0.0, 70.0, 5.0) {
        let za = a.forward(x * 1000.0);
        let zb = b.forward(x * 1000.0);
        let zc = c.forward(x).to_radians();
        assert!((za - zb).abs() < 1e-12);
        assert!((za - zc).abs() < 1e-9);
        assert!((inv.inverse(za) - x * 1000.0).abs() < 1e-6);
    }
    assert_eq!(
        kpa.scaled(0.0, 1.0).unwrap_err(),
        ConfigError::new("input_scale", ErrorKind::NotPositive)
    );
    assert_eq!(
        kpa.scaled(1.0, f64::NAN).unwrap_err(),
        ConfigError::new("output_scale", ErrorKind::NotFinite)
    );
}

#[test]
fn inverse_started_mid_run_continues_exactly() {
    let p = P10::soft_table2_kpa_deg();
    let mut f = Mpi::new(p).unwrap();
    let xs = walk(11, 4000, 0.0, 70.0, 5.0);
    for x in &xs[..1234] {
        f.forward(*x);
    }
    let mut g = f.inverse();
    for x in &xs[1234..] {
        let back = g.inverse(f.forward(*x));
        assert!((back - x).abs() < 1e-9);
    }
    // reset() goes back to the state at creation.
    let state_at_start = f.inverse().state();
    let mut g2 = f.inverse();
    g2.inverse(3.0);
    g2.reset();
    assert_eq!(g2.state(), state_at_start);
}

#[test]
fn slopes_match_finite_differences_and_are_reciprocal() {
    // Table II in kPa -> deg. Along a seeded walk with small steps:
    // (1) the one-sided slope at the state before a step predicts the
    //     step exactly when no corner lies inside it (the slope after
    //     the step, in the same direction, is the same), for the
    //     forward and the inverse model;
    // (2) forward and inverse slopes at matching states are reciprocal.
    let p = P10::soft_table2_kpa_deg();
    let mut f = Mpi::new(p).unwrap();
    let mut g = MpiInverse::new(p).unwrap();
    let xs = walk(21, 20000, 0.0, 75.0, 0.05);
    let (mut checked_f, mut checked_g) = (0usize, 0usize);
    let mut x_prev = 0.0;
    let mut z_prev = f.output();
    for &x in &xs {
        let dx = x - x_prev;
        let rising = dx >= 0.0;
        let sf = f.slope(rising);
        let sg = g.slope(rising);
        assert!(sf > 0.0 && sg > 0.0);
        assert!((sf * sg - 1.0).abs() < 1e-9, "x = {x}: {sf} * {sg}");
        let z = f.forward(x);
        let xb = g.inverse(z);
        assert!((xb - x).abs() < 1e-9);
        if dx != 0.0 && f.slope(rising) == sf {
            assert!(
                (z - z_prev - sf * dx).abs() < 1e-9 * (1.0 + z.abs()),
                "forward step {dx} at {x}"
            );
            checked_f += 1;
        }
        let dz = z - z_prev;
        if dz != 0.0 && g.slope(dz >= 0.0) == sg && (dz >= 0.0) == rising {
            assert!((xb - x_prev - sg * dz).abs() < 1e-8, "inverse step at {x}");
            checked_g += 1;
        }
        x_prev = x;
        z_prev = z;
    }
    // Corners are rare with small steps: nearly every step is checked.
    assert!(
        checked_f > 19000 && checked_g > 19000,
        "{checked_f} {checked_g}"
    );
    // From rest the inverse of the virgin loading curve: at z = 0 rising
    // only play 0 and deadzone 0 pass, slope 1/(w_h0 w_d0).
    let g0 = MpiInverse::new(p).unwrap();
    assert!((g0.slope(true) - 1.0 / (0.05 * 0.062)).abs() < 1e-9);
    // ... and after a long rise every play below y is dragged.
    let mut f1 = Mpi::new(p).unwrap();
    f1.forward(40.0);
    let y = f1.play_output();
    let wh: f64 = (0..10)
        .filter(|&i| p.r_h[i] <= 40.0)
        .map(|i| p.w_h[i])
        .sum();
    let wd: f64 = (0..10).filter(|&i| p.d[i] <= y).map(|i| p.w_d[i]).sum();
    assert!((f1.slope(true) - wh * wd).abs() < 1e-12);
    // Reversing: only play 0 moves.
    assert!((f1.slope(false) - p.w_h[0] * wd).abs() < 1e-12);
    // reset restores the initial input and slope.
    let mut g1 = MpiInverse::new(p).unwrap();
    let s0 = (g1.input(), g1.slope(true));
    g1.inverse(30.0);
    g1.reset();
    assert_eq!((g1.input(), g1.slope(true)), s0);
    // Non-finite input changes nothing.
    g1.inverse(30.0);
    let before = (g1.input(), g1.slope(true), g1.slope(false));
    assert!(g1.inverse(f64::NAN).is_nan());
    assert_eq!((g1.input(), g1.slope(true), g1.slope(false)), before);
}

#[test]
fn nan_and_inf_keep_state() {
    let p = P10::soft_table2_kpa_deg();
    let mut f = Mpi::new(p).unwrap();
    let mut g = MpiInverse::new(p).unwrap();
    let z = f.forward(40.0);
    let x = g.inverse(z);
    let (sf, sg) = (f.state(), g.state());
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(f.forward(bad).is_nan());
        assert!(g.inverse(bad).is_nan());
    }
    assert_eq!(f.state(), sf);
    assert_eq!(g.state(), sg);
    assert_eq!(f.output(), z);
    assert_eq!(g.output(), x);
    // The next good sample continues as if the bad ones never came.
    let mut f2 = Mpi::new(p).unwrap();
    f2.forward(40.0);
    assert_eq!(f.forward(35.0), f2.forward(35.0));
}

#[test]
fn reset_and_retune() {
    let p = P10::soft_table2_kpa_deg();
    let mut f = Mpi::new(p).unwrap();
    let first: Vec<f64> = [10.0, 30.0, 20.0].iter().map(|&x| f.forward(x)).collect();
    f.reset();
    let again: Vec<f64> = [10.0, 30.0, 20.0].iter().map(|&x| f.forward(x)).collect();
    assert_eq!(first, again);
    let s = f.state();
    let mut q = p;
    q.w_d[0] = 0.1;
    f.retune(q).unwrap();
    assert_eq!(f.state(), s);
    assert_eq!(f.params().w_d[0], 0.1);
    let mut bad = p;
    bad.w_h[0] = 0.0;
    assert!(f.retune(bad).is_err());
    assert_eq!(f.params().w_d[0], 0.1);
}

#[test]
fn slices_process_the_shorter_length() {
    let p = P10::soft_table2_kpa_deg();
    let xs = [1.0, 5.0, 20.0, 40.0, 10.0];
    let mut zs = [0.0; 4];
    let mut f = Mpi::new(p).unwrap();
    f.forward_slice(&xs, &mut zs);
    let mut back = [f64::NAN; 6];
    let mut g = MpiInverse::new(p).unwrap();
    g.inverse_slice(&zs, &mut back);
    for i in 0..4 {
        assert!((back[i] - xs[i]).abs() < 1e-9);
    }
    assert!(back[4].is_nan() && back[5].is_nan());
}

#[test]
fn every_rule_is_refused_with_its_field() {
    use ErrorKind::*;
    let good = P10::soft_table2_kpa_deg();
    type Case = (fn(&mut P10), &'static str, ErrorKind);
    let cases: [Case; 14] = [
        (|p| p.r_h[0] = 0.1, "r_h", OutOfRange),
        (|p| p.r_h[3] = 0.1, "r_h", NotSorted),
        (|p| p.r_h[9] = f64::INFINITY, "r_h", NotFinite),
        (|p| p.d[0] = 1.0, "d", OutOfRange),
        (|p| p.d[5] = 1.0, "d", NotSorted),
        (|p| p.d[2] = f64::NAN, "d", NotFinite),
        (|p| p.w_h[0] = 0.0, "w_h", NotPositive),
        (|p| p.w_h[1] = -0.05, "w_h", NotInvertible),
        (|p| p.w_h[4] = f64::NAN, "w_h", NotFinite),
        (|p| p.w_d[0] = -0.1, "w_d", NotPositive),
        (|p| p.w_d[3] = -0.7, "w_d", NotInvertible),
        (|p| p.w_d[9] = f64::NEG_INFINITY, "w_d", NotFinite),
        (|p| p.y0[0] = f64::NAN, "y0", NotFinite),
        (|p| p.y0[9] = 40.0, "y0", OutOfRange),
    ];
    for (edit, field, kind) in cases {
        let mut p = good;
        edit(&mut p);
        let want = ConfigError::new(field, kind);
        assert_eq!(Mpi::new(p).unwrap_err(), want);
        assert_eq!(MpiInverse::new(p).unwrap_err(), want);
        assert_eq!(p.inverse_params().unwrap_err(), want);
    }
    // A negative weight with positive cumulative sums is valid.
    let mut p = good;
    p.w_h[3] = -0.5;
    assert!(Mpi::new(p).is_ok());
    // Zero-size models are refused.
    let z = MpiParams::<f64, 0, 1> {
        r_h: SVector::zeros(),
        w_h: SVector::zeros(),
        y0: SVector::zeros(),
        d: SVector::zeros(),
        w_d: SVector::from([1.0]),
    };
    assert_eq!(
        Mpi::new(z).unwrap_err(),
        ConfigError::new("r_h", OutOfRange)
    );
}

#[test]
fn equal_deadzone_thresholds_work() {
    // Table II has d[7] == d[8]; also test ties at zero and a triple tie,
    // and compare with the same model with the tied operators merged.
    let base = P10::soft_table2_kpa_deg();
    let mut p = base;
    p.d = SVector::from([0.0, 0.0, 14.0, 30.0, 30.0, 30.0, 40.0, 45.17, 45.17, 46.0]);
    for q in [base, p] {
        let xs = walk(5, 3000, -10.0, 80.0, 6.0);
        assert!(round_trip_error(&q, &xs) < 1e-9);
    }
    // Merging d[7] == d[8] (weights added) gives the same forward output.
    let mut merged = MpiParams::<f64, 10, 9> {
        r_h: base.r_h,
        w_h: base.w_h,
        y0: base.y0,
        d: SVector::zeros(),
        w_d: SVector::zeros(),
    };
    for i in 0..8 {
        merged.d[i] = base.d[i];
        merged.w_d[i] = base.w_d[i];
    }
    merged.w_d[7] += base.w_d[8];
    merged.d[8] = base.d[9];
    merged.w_d[8] = base.w_d[9];
    let mut a = Mpi::new(base).unwrap();
    let mut b = Mpi::new(merged).unwrap();
    for x in walk(9, 2000, 0.0, 80.0, 5.0) {
        assert!((a.forward(x) - b.forward(x)).abs() < 1e-12);
    }
}

#[test]
fn f32_round_trip() {
    // f32 is limited by conditioning: near a reversal only the first
    // play and (at small y) the first deadzone move, so the inverse slope
    // reaches 1/(w_h0 w_d0) = 323 for Table II. With the cancellation-free
    // evaluation (Abel sums, segment tables) the measured worst case over
    // these seeds is 8e-6 of the input range; we ask for 1e-4.
    let p = MpiParams::<f32, 10, 10>::soft_table2_kpa_deg();
    let mut worst = 0.0f64;
    for seed in 0..10 {
        let xs = walk(seed, 5000, 0.0, 70.0, 5.0);
        let mut f = Mpi::new(p).unwrap();
        let mut g = MpiInverse::new(p).unwrap();
        let scale = xs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for x in xs {
            let x = x as f32;
            let back = g.inverse(f.forward(x));
            worst = worst.max(((back - x) as f64).abs() / scale);
        }
    }
    assert!(worst <= 1e-4, "{worst}");
}

/// Random valid parameters: thresholds with ties, weights through
/// positive cumulative sums (so single weights can be negative).
fn params_strategy() -> impl Strategy<Value = MpiParams<f64, 6, 5>> {
    let inc = prop_oneof![1 => Just(0.0f64), 3 => 0.0f64..8.0];
    (
        proptest::collection::vec(inc.clone(), 5),
        proptest::collection::vec(0.05f64..3.0, 6),
        proptest::collection::vec(inc, 4),
        proptest::collection::vec(0.05f64..3.0, 5),
    )
        .prop_map(|(ri, wc, di, dc)| {
            let mut p = MpiParams::<f64, 6, 5> {
                r_h: SVector::zeros(),
                w_h: SVector::zeros(),
                y0: SVector::zeros(),
                d: SVector::zeros(),
                w_d: SVector::zeros(),
            };
            for i in 0..6 {
                if i > 0 {
                    p.r_h[i] = p.r_h[i - 1] + ri[i - 1];
                }
                p.w_h[i] = wc[i] - if i > 0 { wc[i - 1] } else { 0.0 };
            }
            for i in 0..5 {
                if i > 0 {
                    p.d[i] = p.d[i - 1] + di[i - 1];
                }
                p.w_d[i] = dc[i] - if i > 0 { dc[i - 1] } else { 0.0 };
            }
            p
        })
}

proptest! {
    #[test]
    fn random_params_round_trip(
        p in params_strategy(),
        steps in proptest::collection::vec(-25.0f64..25.0, 1..300),
    ) {
        prop_assert!(p.validate().is_ok());
        let mut f = Mpi::new(p).unwrap();
        let mut g = MpiInverse::new(p).unwrap();
        let mut x = 0.0;
        for s in steps {
            x += s;
            let back = g.inverse(f.forward(x));
            prop_assert!((back - x).abs() < 1e-9 * (1.0 + x.abs()), "{} vs {}", back, x);
        }
    }

    /// Monotone inputs give monotone outputs (forward and inverse), from
    /// any state reached by a random prefix.
    #[test]
    fn monotone_along_monotone_inputs(
        p in params_strategy(),
        prefix in proptest::collection::vec(-25.0f64..25.0, 0..50),
        incs in proptest::collection::vec(0.0f64..5.0, 1..100),
        up in any::<bool>(),
    ) {
        let mut f = Mpi::new(p).unwrap();
        let mut g = MpiInverse::new(p).unwrap();
        let mut x = 0.0;
        for s in prefix {
            x += s;
            g.inverse(f.forward(x));
        }
        let sgn = if up { 1.0 } else { -1.0 };
        let mut lastz = f.output();
        let mut lastx = g.output();
        let mut zc = lastz;
        for dx in incs {
            x += sgn * dx;
            let z = f.forward(x);
            prop_assert!(sgn * (z - lastz) >= -1e-12 * (1.0 + z.abs()));
            lastz = z;
            zc += sgn * dx;
            let xi = g.inverse(zc);
            prop_assert!(sgn * (xi - lastx) >= -1e-12 * (1.0 + xi.abs()));
            lastx = xi;
        }
    }
}
