use super::*;
use proptest::prelude::*;

/// Largest absolute error of `sin_cos(x)` against `f64` (the exact value
/// to far below an `f32` ulp).
fn error(x: f32) -> f64 {
    let (s, c) = sin_cos(x);
    let (se, ce) = f64::from(x).sin_cos();
    (f64::from(s) - se).abs().max((f64::from(c) - ce).abs())
}

/// The promised bound: 2 ulp of 1.
const BOUND: f64 = 2.0 * f32::EPSILON as f64;

#[test]
fn error_within_two_ulp_of_one_on_a_dense_grid() {
    // Every 1/4096 rad over [-2 pi, 2 pi] and every 0.37 rad out to the
    // reduction limit.
    let dense = (-25_736..=25_736).map(|i| i as f32 / 4096.0);
    let wide = (-22_140..=22_140).map(|i| i as f32 * 0.37);
    let worst = dense.chain(wide).map(error).fold(0.0, f64::max);
    assert!(worst <= BOUND, "worst error {worst:e}");
}

#[test]
fn quadrant_boundaries_and_special_values() {
    for k in -8..=8 {
        let x = k as f32 * core::f32::consts::FRAC_PI_2;
        // x and its two neighbours (one ulp away; at 0, the subnormals).
        let b = x.to_bits();
        let around = if b == 0 {
            [x, f32::from_bits(1), -f32::from_bits(1)]
        } else {
            [x, f32::from_bits(b + 1), f32::from_bits(b - 1)]
        };
        for y in around {
            assert!(error(y) <= BOUND, "x = {y:e}: {:e}", error(y));
        }
    }
    assert_eq!(sin_cos(0.0), (0.0, 1.0));
    let (s, c) = sin_cos(f32::NAN);
    assert!(s.is_nan() && c.is_nan());
    let (s, c) = sin_cos(f32::INFINITY);
    assert!(s.is_nan() && c.is_nan());
    // Beyond the limit: the fallback's value.
    let big = 3.0e6f32;
    assert_eq!(sin_cos(big), nalgebra::ComplexField::sin_cos(big));
}

proptest! {
    #[test]
    fn error_within_two_ulp_of_one(x in -REDUCTION_LIMIT..=REDUCTION_LIMIT) {
        prop_assert!(error(x) <= BOUND, "x = {:e}: {:e}", x, error(x));
    }

    #[test]
    fn sine_and_cosine_stay_in_the_unit_interval(x in any::<f32>()) {
        let (s, c) = sin_cos(x);
        if x.is_finite() {
            prop_assert!(s.abs() <= 1.0 && c.abs() <= 1.0, "x = {:e}: {} {}", x, s, c);
        } else {
            prop_assert!(s.is_nan() && c.is_nan());
        }
    }
}
