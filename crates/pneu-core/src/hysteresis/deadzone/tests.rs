use super::*;
use crate::error::ErrorKind;
use crate::hysteresis::tests::{at_operator_counts, two_lane_inputs};
use proptest::prelude::*;

#[test]
fn deadzone_follows_eq7() {
    assert_eq!(deadzone(-3.0, 0.0), -3.0);
    assert_eq!(deadzone(-3.0, 1.0), 0.0);
    assert_eq!(deadzone(0.5, 1.0), 0.0);
    assert_eq!(deadzone(2.5, 1.0), 1.5);
    assert!(deadzone(f64::NAN, 1.0).is_nan());
    assert!(deadzone(1.0, f64::NAN).is_nan());
    assert_eq!(deadzone(-2.0, -1.0), -2.0);
}

#[test]
fn sum_matches_operator_definition_and_inverts() {
    let d = [0.0, 1.0, 1.0, 2.5];
    let w = [0.5, 0.3, -0.2, 1.0];
    let dz = Deadzone::new(DeadzoneParams {
        d: SVector::from(d),
        w: SVector::from(w),
    })
    .unwrap();
    let inv = dz.inverse();
    for k in -50..=100 {
        let y = k as f64 * 0.07;
        let want: f64 = (0..4).map(|i| w[i] * deadzone(y, d[i])).sum();
        let z = dz.apply(y);
        assert!((z - want).abs() < 1e-14);
        assert!((inv.apply(z) - y).abs() < 1e-12);
    }
    assert!(dz.apply(f64::NAN).is_nan());
    assert!(dz.apply(f64::INFINITY).is_nan());
    assert!(dz.apply(f64::NEG_INFINITY).is_nan());
}

#[test]
fn validation_names_fields() {
    let p = DeadzoneParams {
        d: SVector::from([0.0, 1.0]),
        w: SVector::from([1.0, -1.0]),
    };
    assert_eq!(
        Deadzone::new(p).unwrap_err(),
        ConfigError::new("w", ErrorKind::NotInvertible)
    );
    let p = DeadzoneParams {
        d: SVector::from([0.0, -1.0]),
        w: SVector::from([1.0, 1.0]),
    };
    assert_eq!(
        Deadzone::new(p).unwrap_err(),
        ConfigError::new("d", ErrorKind::NotSorted)
    );
}

/// `apply` against `apply_generic` for `M` operators built from `inc`
/// (threshold steps, zeros give ties and identity operators) and
/// `cum` (cumulative weights), forward and inverse.
fn two_lane_sum_matches_generic<const M: usize>(
    inc: &[f64],
    cum: &[f64],
    ys: &[f64],
) -> Result<(), TestCaseError> {
    let (d, w) = super::super::test_operators::<M>(inc, cum);
    let forward = Deadzone::new(DeadzoneParams {
        d: SVector::from(d),
        w: SVector::from(w),
    })
    .unwrap();
    for dz in [forward, forward.inverse()] {
        for &y in ys {
            let (a, b) = (dz.apply(y), dz.apply_generic(y));
            prop_assert_eq!(a.to_bits(), b.to_bits(), "y = {}", y);
        }
    }
    Ok(())
}

proptest! {
    /// [`Deadzone::apply`] (two lanes for `f64` on x86-64) gives what
    /// the generic sum gives, bit for bit, for even and odd `M`, with
    /// identity operators, repeated thresholds, falling cumulative
    /// weights and signed zeros.
    #[test]
    fn apply_is_the_generic_sum_bit_for_bit((inc, cum, ys) in two_lane_inputs()) {
        at_operator_counts!(two_lane_sum_matches_generic(&inc, &cum, &ys));
    }

    /// The sum is strictly increasing (slope W_i > 0 on every segment),
    /// and the inverse inverts it, for random valid parameters with ties.
    #[test]
    fn increasing_and_invertible(
        inc in proptest::collection::vec(prop_oneof![Just(0.0f64), 0.0f64..5.0], 4),
        cum in proptest::collection::vec(0.05f64..3.0, 5),
        ys in proptest::collection::vec(-30.0f64..30.0, 2..40),
    ) {
        let mut d = [0.0; 5];
        for i in 1..5 { d[i] = d[i - 1] + inc[i - 1]; }
        let mut w = [cum[0]; 5];
        for i in 1..5 { w[i] = cum[i] - cum[i - 1]; }
        let dz = Deadzone::new(DeadzoneParams { d: SVector::from(d), w: SVector::from(w) }).unwrap();
        let inv = dz.inverse();
        let mut ys = ys;
        ys.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let mut last = f64::NEG_INFINITY;
        for y in ys {
            let z = dz.apply(y);
            // eq. 8 recomputed from the scalar operator of eq. 7.
            let want: f64 = (0..5).map(|i| w[i] * deadzone(y, d[i])).sum();
            prop_assert!((z - want).abs() < 1e-12 * (1.0 + want.abs()), "{} vs {}", z, want);
            prop_assert!(z >= last);
            last = z;
            prop_assert!((inv.apply(z) - y).abs() < 1e-9 * (1.0 + y.abs()));
        }
    }
}
