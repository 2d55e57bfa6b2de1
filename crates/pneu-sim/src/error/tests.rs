use super::*;

#[test]
fn checks_quote_key_range_and_value() {
    let e = check_in_closed("delay_ticks", 2.0e4, 0.0, 1.0e4).unwrap_err();
    assert_eq!(e.key, "delay_ticks");
    assert_eq!(
        e.to_string(),
        "invalid `delay_ticks`: must be in [0, 10000], got 20000"
    );
    assert_eq!(
        check_positive("h", 0.0).unwrap_err().reason,
        "must be greater than 0, got 0"
    );
    assert_eq!(
        check_positive("h", f64::NAN).unwrap_err().reason,
        "must be a finite number, got NaN"
    );
    assert_eq!(
        check_non_negative("s", -1.5).unwrap_err().reason,
        "must be 0 or greater, got -1.5"
    );
    assert_eq!(check_in_closed("p", 1.0, 0.0, 1.0), Ok(1.0));
    assert_eq!(check_finite("x", f64::INFINITY).unwrap_err().key, "x");
}

#[test]
fn prefixes_join_keys_and_indices() {
    let e = SimConfigError::new("delay_ticks", "r");
    assert_eq!(
        e.clone().prefixed("sensors.tof").key,
        "sensors.tof.delay_ticks"
    );
    assert_eq!(e.clone().prefixed("").key, "delay_ticks");
    let i = SimConfigError::new("[2].end_s", "r").prefixed("faults");
    assert_eq!(i.key, "faults[2].end_s");
    assert_eq!(SimConfigError::new("", "r").prefixed("rk4").key, "rk4");
}

#[test]
fn converts_core_errors() {
    let core = pneu_core::ConfigError::new("b", pneu_core::ErrorKind::OutOfRange);
    let e: SimConfigError = core.into();
    assert_eq!(e.key, "b");
    assert_eq!(e.reason, "is outside its allowed range");
}

#[test]
fn numbers_print_short() {
    let cases = [
        (1e300, "1e300"),
        (1e-300, "1e-300"),
        (-1e300, "-1e300"),
        (5e-324, "5e-324"),
        (f64::MAX, "1.7976931348623157e308"),
        (0.1, "0.1"),
        (0.0001, "0.0001"),
        (1.5e-7, "1.5e-7"),
        (1e15, "1e15"),
        (2e6, "2e6"),
        (600000.0, "600000"),
        (20000.0, "20000"),
        (101325.0, "101325"),
        (-1.5, "-1.5"),
        (0.0, "0"),
        (-0.0, "-0"),
        (f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
    ];
    for (x, want) in cases {
        assert_eq!(Num(x).to_string(), want, "{x:e}");
    }
}

/// The significant digits of a decimal text (`-1.50e-7` -> `15`).
fn significant_digits(text: &str) -> String {
    let mantissa = text.split('e').next().unwrap();
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    digits
        .trim_start_matches('0')
        .trim_end_matches('0')
        .to_owned()
}

/// The fewest significant digits that read back as `x` (finite, non-zero),
/// found by trying every precision.
fn fewest_digits(x: f64) -> usize {
    (1..=17)
        .find(|p| format!("{:.*e}", p - 1, x).parse::<f64>() == Ok(x))
        .unwrap()
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(20_000))]

    /// Any f64 (NaN, infinities, subnormals, huge and tiny values): the text
    /// reads back as the same number, bit for bit; it has the fewest
    /// significant digits that do; and it is at most three characters longer
    /// than the shortest exponent form.
    #[test]
    fn printed_numbers_round_trip_and_are_shortest(x in proptest::num::f64::ANY) {
        let text = Num(x).to_string();
        let back: f64 = text.parse().unwrap();
        if x.is_nan() {
            proptest::prop_assert!(back.is_nan());
            proptest::prop_assert_eq!(text.as_str(), "NaN");
        } else {
            proptest::prop_assert_eq!(back.to_bits(), x.to_bits(), "{}", text);
        }
        if x.is_finite() && x != 0.0 {
            proptest::prop_assert_eq!(significant_digits(&text).len(), fewest_digits(x), "{}", text);
            let sci = format!("{:.*e}", fewest_digits(x) - 1, x);
            proptest::prop_assert!(text.len() <= sci.len() + 3, "{} vs {}", text, sci);
        }
    }
}
