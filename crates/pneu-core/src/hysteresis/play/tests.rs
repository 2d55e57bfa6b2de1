use super::*;
use crate::hysteresis::tests::{at_operator_counts, two_lane_inputs};
use proptest::prelude::*;

fn v<const N: usize>(a: [f64; N]) -> SVector<f64, N> {
    SVector::from(a)
}

#[test]
fn play_follows_eq5() {
    // Reference recomputed by hand: r = 1, start 0.
    let mut p = Play::new(1.0, 0.0).unwrap();
    let xs = [0.5, 2.0, 3.0, 2.5, 1.0, -1.0, 0.0];
    let want = [0.0, 1.0, 2.0, 2.0, 2.0, 0.0, 0.0];
    for (x, w) in xs.iter().zip(want) {
        assert_eq!(p.update(*x), w);
    }
    // Eq. 5b: the initial state is clamped into [x0 - r, x0 + r].
    let mut p = Play::new(1.0, 5.0).unwrap();
    assert_eq!(p.update(0.0), 1.0);
    p.reset();
    assert_eq!(p.output(), 5.0);
    assert_eq!(play(0.0, -5.0, 1.0), -1.0);
    assert!(play(f64::NAN, 0.0, 1.0).is_nan());
    assert!(Play::new(-1.0, 0.0).is_err());
    assert!(Play::new(1.0, f64::NAN).is_err());
}

#[test]
fn non_finite_input_keeps_state_and_returns_nan() {
    let mut p = Play::new(0.5, 0.0).unwrap();
    p.update(2.0);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(p.update(bad).is_nan());
        assert_eq!(p.output(), 1.5);
    }
    let mut pi = Pi::new(PiParams::at_rest(v([0.0, 1.0]), v([1.0, 0.5]))).unwrap();
    pi.update(3.0);
    let s = pi.state();
    let y = pi.output();
    assert!(pi.update(f64::NAN).is_nan());
    assert!(pi.update(f64::INFINITY).is_nan());
    assert_eq!(pi.state(), s);
    assert_eq!(pi.output(), y);
}

#[test]
fn pi_sum_is_weighted_sum_of_plays() {
    let r = [0.0, 0.4, 1.3];
    let w = [0.7, -0.2, 1.1];
    let mut pi = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
    let mut plays = [0, 1, 2].map(|i| Play::new(r[i], 0.0).unwrap());
    for k in 0..200 {
        let x = 3.0 * (k as f64 * 0.13).sin() * (1.0 - k as f64 / 250.0);
        let want: f64 = (0..3).map(|i| w[i] * plays[i].update(x)).sum();
        assert!((pi.update(x) - want).abs() < 1e-14);
    }
}

#[test]
fn pi_validation_names_fields() {
    use crate::error::ErrorKind::*;
    let good = PiParams::at_rest(v([0.0, 1.0]), v([1.0, 0.5]));
    assert!(Pi::new(good).is_ok());
    let mut p = good;
    p.r[0] = 0.5;
    assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("r", OutOfRange));
    let mut p = good;
    p.w[0] = -1.0;
    assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("w", NotPositive));
    let mut p = good;
    p.y0 = v([0.0, 2.0]);
    assert_eq!(Pi::new(p).unwrap_err(), ConfigError::new("y0", OutOfRange));
}

#[test]
fn inverse_of_inverse_is_identity_on_parameters() {
    let p = PiParams {
        r: v([0.0, 0.5, 0.5, 2.0]),
        w: v([0.3, 1.0, -0.6, 0.2]),
        y0: v([1.0, 0.8, 0.8, -0.2]),
    };
    let ii = p.inverse().unwrap().inverse().unwrap();
    for i in 0..4 {
        assert!((ii.r[i] - p.r[i]).abs() < 1e-12);
        assert!((ii.w[i] - p.w[i]).abs() < 1e-12);
        assert!((ii.y0[i] - p.y0[i]).abs() < 1e-12);
    }
}

/// A piecewise-linear path through `corners`, sampled with `sub`
/// intermediate points per segment (the corners are always samples).
fn densify(corners: &[f64], sub: usize) -> std::vec::Vec<f64> {
    let mut out = std::vec![corners[0]];
    for w in corners.windows(2) {
        for k in 1..=sub {
            out.push(w[0] + (w[1] - w[0]) * k as f64 / sub as f64);
        }
    }
    out
}

/// A PI of `N` plays from increments of `r` and cumulative weights
/// (some weights negative), then its inverse; runs both over `xs`
/// through [`Pi::update`] and [`Pi::update_generic`] and checks every
/// output and state bit for bit.
fn two_lane_step_matches_generic<const N: usize>(
    inc: &[f64],
    cum: &[f64],
    xs: &[f64],
) -> Result<(), TestCaseError> {
    let (r, w) = super::super::test_operators::<N>(inc, cum);
    let forward = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
    // A falling cumulative weight makes the forward sum the Abel form;
    // the inverse of a rising one is the Abel form too.
    let inverse = forward.inverse();
    for pi in [forward, inverse] {
        let (mut a, mut b) = (pi, pi);
        for &x in xs {
            let (ya, yb) = (a.update(x), b.update_generic(x));
            prop_assert_eq!(ya.to_bits(), yb.to_bits(), "x = {}", x);
            prop_assert_eq!(a.p.0.map(f64::to_bits), b.p.0.map(f64::to_bits));
        }
    }
    Ok(())
}

/// The zero-started two-accumulator loop `pairwise_sum` replaces.
fn zero_started<const N: usize>(t: &[f64; N]) -> f64 {
    let (mut even, mut odd) = (0.0, 0.0);
    for (i, &x) in t.iter().enumerate() {
        if i % 2 == 0 {
            even += x;
        } else {
            odd += x;
        }
    }
    even + odd
}

fn pairwise_sum_against_zero_started<const N: usize>(pool: &[f64]) -> Result<(), TestCaseError> {
    let t: [f64; N] = core::array::from_fn(|i| pool[i % pool.len()]);
    let (got, want) = (pairwise_sum(&t), zero_started(&t));
    if N >= 2 && t.iter().all(|x| x.to_bits() == (-0.0f64).to_bits()) {
        prop_assert_eq!(got.to_bits(), (-0.0f64).to_bits());
        prop_assert_eq!(want.to_bits(), 0.0f64.to_bits());
    } else {
        prop_assert_eq!(got.to_bits(), want.to_bits(), "{:?}", t);
    }
    Ok(())
}

#[test]
fn pairwise_sum_keeps_the_sign_of_an_all_negative_zero_sum_only() {
    assert_eq!(pairwise_sum(&[-0.0f64; 4]).to_bits(), (-0.0f64).to_bits());
    assert_eq!(pairwise_sum(&[-0.0f64; 1]).to_bits(), 0.0f64.to_bits());
    assert_eq!(pairwise_sum::<f64, 0>(&[]).to_bits(), 0.0f64.to_bits());
    assert_eq!(
        pairwise_sum(&[-0.0f64, 0.0, -0.0]).to_bits(),
        0.0f64.to_bits()
    );
}

proptest! {
    /// `pairwise_sum` is the zero-started loop's sum bit for bit, but
    /// for the one documented case (every term `-0.0`).
    #[test]
    fn pairwise_sum_is_the_zero_started_sum(
        pool in proptest::collection::vec(
            prop_oneof![-1e3f64..1e3, Just(0.0), Just(-0.0), Just(1e300), Just(-1e300)],
            1..12),
    ) {
        pairwise_sum_against_zero_started::<1>(&pool)?;
        pairwise_sum_against_zero_started::<2>(&pool)?;
        pairwise_sum_against_zero_started::<3>(&pool)?;
        pairwise_sum_against_zero_started::<10>(&pool)?;
        pairwise_sum_against_zero_started::<11>(&pool)?;
    }

    /// [`Pi::update`] (two lanes for `f64` on x86-64) gives what the
    /// generic loop gives, bit for bit, for even and odd `N`, the direct
    /// sum (non-negative weights) and the Abel form (an inverse, or
    /// negative weights), signed zeros and repeated thresholds included.
    #[test]
    fn pi_update_is_the_generic_loop_bit_for_bit((inc, cum, xs) in two_lane_inputs()) {
        at_operator_counts!(two_lane_step_matches_generic(&inc, &cum, &xs));
    }

    /// Rate independence: the same input path sampled at different rates
    /// gives the same output at the turning points and at every common
    /// sample (the coarse samples are a subset of the fine ones).
    #[test]
    fn play_and_pi_are_rate_independent(
        corners in proptest::collection::vec(-10.0f64..10.0, 2..12),
        r in proptest::collection::vec(0.0f64..4.0, 3),
        w in proptest::collection::vec(0.1f64..2.0, 3),
        sub in 2usize..9,
    ) {
        let mut r = [r[0], r[1], r[2]];
        r.sort_by(|a, b| a.partial_cmp(b).unwrap());
        r[0] = 0.0;
        let params = PiParams::at_rest(v(r), v([w[0], w[1], w[2]]));
        let coarse = densify(&corners, 1);
        let fine = densify(&corners, sub);
        let mut a = Pi::new(params).unwrap();
        let mut b = Pi::new(params).unwrap();
        let mut pa = Play::new(r[2], 0.0).unwrap();
        let mut pb = Play::new(r[2], 0.0).unwrap();
        let mut fine_iter = fine.iter();
        for (k, x) in coarse.iter().enumerate() {
            let ya = a.update(*x);
            let qa = pa.update(*x);
            // Advance the fine sampling to the same corner.
            let steps = if k == 0 { 1 } else { sub };
            let mut yb = 0.0;
            let mut qb = 0.0;
            for _ in 0..steps {
                let xf = *fine_iter.next().unwrap();
                yb = b.update(xf);
                qb = pb.update(xf);
            }
            prop_assert!((ya - yb).abs() <= 1e-12 * (1.0 + ya.abs()), "{} vs {}", ya, yb);
            prop_assert!((qa - qb).abs() <= 1e-12 * (1.0 + qa.abs()));
        }
    }

    /// The inverse PI started at a running state inverts from there on,
    /// and its state stays the image `q_i = W_i p_i + sum_{j>i} w_j p_j`
    /// of the forward state (the identity behind corrected eq. 25d).
    #[test]
    fn pi_inverse_from_running_state(
        xs in proptest::collection::vec(-20.0f64..20.0, 1..80),
        split in 0usize..80,
        inc in proptest::collection::vec(0.0f64..3.0, 3),
        cum in proptest::collection::vec(0.05f64..3.0, 4),
    ) {
        let r = [0.0, inc[0], inc[0] + inc[1], inc[0] + inc[1] + inc[2]];
        let w = [cum[0], cum[1] - cum[0], cum[2] - cum[1], cum[3] - cum[2]];
        let mut fwd = Pi::new(PiParams::at_rest(v(r), v(w))).unwrap();
        let split = split.min(xs.len());
        for x in &xs[..split] {
            fwd.update(*x);
        }
        let mut inv = fwd.inverse();
        for x in &xs[split..] {
            let y = fwd.update(*x);
            let back = inv.update(y);
            prop_assert!((back - x).abs() < 1e-9, "{} vs {}", back, x);
            let q = inverse_state(&v(w), &fwd.state());
            for i in 0..4 {
                prop_assert!((inv.state()[i] - q[i]).abs() < 1e-9);
            }
        }
    }
}
