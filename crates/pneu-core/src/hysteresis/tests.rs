extern crate std;
use super::*;
use proptest::prelude::*;
use std::vec::Vec;

/// The inputs of the two-lane-against-generic checks of the operators:
/// threshold increments and cumulative weights (1 to 9 each, with repeated
/// thresholds and unit weights) and a path of 1 to 119 inputs (with signed
/// zeros).
pub(crate) fn two_lane_inputs() -> impl Strategy<Value = (Vec<f64>, Vec<f64>, Vec<f64>)> {
    (
        proptest::collection::vec(prop_oneof![0.0f64..5.0, Just(0.0)], 1..10),
        proptest::collection::vec(prop_oneof![0.05f64..3.0, Just(1.0)], 1..10),
        proptest::collection::vec(prop_oneof![-40.0f64..40.0, Just(0.0), Just(-0.0)], 1..120),
    )
}

/// `$check::<N>(args)?` for 1, 2, 5, 10 and 11 operators: one lane, both
/// lanes, and odd and even counts.
macro_rules! at_operator_counts {
    ($check:ident($($arg:expr),*)) => {{
        $check::<1>($($arg),*)?;
        $check::<2>($($arg),*)?;
        $check::<5>($($arg),*)?;
        $check::<10>($($arg),*)?;
        $check::<11>($($arg),*)?;
    }};
}
pub(crate) use at_operator_counts;

#[test]
fn inverse_loading_curve_is_the_functional_inverse() {
    // phi(s) = sum_{t_j <= s} w_j (s - t_j); phi'(s) = sum over the inverse.
    let w = SVector::<f64, 4>::from([0.5, 1.0, -0.7, 2.0]);
    let t = SVector::<f64, 4>::from([0.0, 1.0, 1.0, 3.0]);
    check_weights("w", &w).unwrap();
    let (wi, ti) = invert_loading_curve(&w, &t);
    let phi = |w: &SVector<f64, 4>, t: &SVector<f64, 4>, s: f64| -> f64 {
        (0..4).map(|j| w[j] * (s - t[j]).max(0.0)).sum()
    };
    for k in 0..=100 {
        let s = k as f64 * 0.06;
        let back = phi(&wi, &ti, phi(&w, &t, s));
        assert!((back - s).abs() < 1e-12, "s = {s}: {back}");
    }
    // Equal thresholds give exactly equal inverse thresholds.
    assert_eq!(ti[1], ti[2]);
    // 25a, 25b reference values, recomputed from the printed formulas.
    assert_eq!(wi[0], 2.0);
    assert!((wi[1] - (-1.0 / (1.5 * 0.5))).abs() < 1e-15);
    assert!((wi[2] - (0.7 / (0.8 * 1.5))).abs() < 1e-15);
    // 25c printed form: r'_i = sum_{j<=i} w_j (r_i - r_j).
    for i in 0..4 {
        let direct: f64 = (0..=i).map(|j| w[j] * (t[i] - t[j])).sum();
        assert!((ti[i] - direct).abs() < 1e-14);
    }
}

#[test]
fn threshold_and_weight_checks_name_each_rule() {
    let ok = SVector::<f64, 3>::from([0.0, 1.0, 1.0]);
    assert!(check_thresholds("d", &ok).is_ok());
    let e = |f, k| Err(ConfigError::new(f, k));
    assert_eq!(
        check_thresholds("d", &SVector::<f64, 3>::from([0.1, 1.0, 2.0])),
        e("d", ErrorKind::OutOfRange)
    );
    assert_eq!(
        check_thresholds("d", &SVector::<f64, 3>::from([0.0, 2.0, 1.0])),
        e("d", ErrorKind::NotSorted)
    );
    assert_eq!(
        check_thresholds("d", &SVector::<f64, 3>::from([0.0, f64::NAN, 1.0])),
        e("d", ErrorKind::NotFinite)
    );
    assert_eq!(
        check_thresholds("d", &SVector::<f64, 0>::zeros()),
        e("d", ErrorKind::OutOfRange)
    );
    assert_eq!(
        check_weights("w", &SVector::<f64, 3>::from([0.0, 1.0, 1.0])),
        e("w", ErrorKind::NotPositive)
    );
    assert_eq!(
        check_weights("w", &SVector::<f64, 3>::from([1.0, -1.0, 1.0])),
        e("w", ErrorKind::NotInvertible)
    );
    assert_eq!(
        check_weights("w", &SVector::<f64, 3>::from([1.0, 1.0, f64::INFINITY])),
        e("w", ErrorKind::NotFinite)
    );
    assert!(check_weights("w", &SVector::<f64, 3>::from([1.0, -0.9, 5.0])).is_ok());
    let r = SVector::<f64, 3>::from([0.0, 1.0, 3.0]);
    assert!(check_play_state("y0", &SVector::from([0.0, 1.0, 3.0]), &r).is_ok());
    assert_eq!(
        check_play_state("y0", &SVector::from([0.0, 1.5, 1.5]), &r),
        e("y0", ErrorKind::OutOfRange)
    );
}
