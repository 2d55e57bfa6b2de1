use super::*;

#[test]
fn checks_name_the_field_and_kind() {
    assert_eq!(
        positive("area", 0.0f64),
        Err(ConfigError::new("area", ErrorKind::NotPositive))
    );
    assert_eq!(
        positive("area", f64::NAN),
        Err(ConfigError::new("area", ErrorKind::NotFinite))
    );
    assert_eq!(
        non_negative("leak", -1.0f32),
        Err(ConfigError::new("leak", ErrorKind::Negative))
    );
    assert_eq!(
        in_open("b", 1.0f64, 0.0, 1.0),
        Err(ConfigError::new("b", ErrorKind::OutOfRange))
    );
    assert_eq!(in_closed("x", 1.0f64, 0.0, 1.0), Ok(1.0));
    assert_eq!(
        bounds("min", 2.0f64, "max", 1.0),
        Err(ConfigError::new("min", ErrorKind::BoundsReversed))
    );
    assert_eq!(
        bounds("min", 0.0f64, "max", f64::INFINITY),
        Err(ConfigError::new("max", ErrorKind::NotFinite))
    );
}

#[test]
fn display_names_the_field() {
    extern crate std;
    use std::string::ToString;
    let e = ConfigError::new("b", ErrorKind::OutOfRange);
    assert_eq!(e.to_string(), "invalid `b`: is outside its allowed range");
}

#[test]
fn nested_sections_give_the_full_path() {
    extern crate std;
    use std::string::ToString;
    let r: Result<(), ConfigError> = Err(ConfigError::new("lambda", ErrorKind::OutOfRange));
    let e = r.in_section("rls").in_section("motion").unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid `motion.rls.lambda`: is outside its allowed range"
    );
    assert!(e.is_at("motion.rls.lambda"));
    assert!(!e.is_at("rls.lambda"));
    assert!(!e.is_at("motion.rls.lambd"));
    assert_eq!(e.field, "lambda");
    // Depth is bounded: the outermost levels beyond the limit are dropped.
    let mut deep = ConfigError::new("x", ErrorKind::NotFinite);
    for s in ["a", "b", "c", "d", "e"] {
        deep = deep.in_section(s);
    }
    assert_eq!(
        deep.to_string(),
        "invalid `d.c.b.a.x`: must be finite (not NaN or infinite)"
    );
}
