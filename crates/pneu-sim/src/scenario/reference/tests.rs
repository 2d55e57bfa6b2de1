use super::*;

/// The signals of a reference for `x` with its first three derivatives.
const WITH_JERK: [&str; 4] = ["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"];

fn sine(f: f64) -> Sine {
    Sine::new(&SineConfig {
        output: "x".into(),
        offset: 0.1,
        amplitude: 0.05,
        frequency_hz: f,
        phase: 0.0,
    })
    .unwrap()
}

#[test]
fn sine_values_and_derivatives() {
    let s = sine(1.0);
    assert_eq!(s.names(), ["x_ref", "x_ref_dot", "x_ref_ddot"]);
    let mut out = [0.0; 3];
    for &t in &[0.0, 0.125, 0.25, 0.6] {
        s.eval(t, &mut out);
        let w = 2.0 * PI;
        assert!((out[0] - (0.1 + 0.05 * (w * t).sin())).abs() < 1e-15);
        // Derivatives against central differences.
        let mut a = [0.0; 3];
        let mut b = [0.0; 3];
        let d = 1e-6;
        s.eval(t + d, &mut a);
        s.eval(t - d, &mut b);
        assert!((out[1] - (a[0] - b[0]) / (2.0 * d)).abs() < 1e-8);
        assert!((out[2] - (a[1] - b[1]) / (2.0 * d)).abs() < 1e-6);
    }
    s.eval(0.25, &mut out);
    assert!((out[0] - 0.15).abs() < 1e-15);
    s.eval(f64::NAN, &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
    // Constant reference at frequency 0.
    let c = sine(0.0);
    c.eval(3.0, &mut out);
    assert_eq!(out, [0.1, 0.0, -0.0]);
}

#[test]
fn smooth_step_is_the_third_order_initialiser() {
    let s = SmoothStepRef::new(&SmoothStepRefConfig {
        output: "x".into(),
        start: 0.0,
        end: 0.3,
        pole_rad_s: 4.0,
    })
    .unwrap();
    assert_eq!(s.names(), WITH_JERK);
    let mut out = [0.0; 4];
    for &t in &[0.1, 0.5, 1.0, 2.0, 3.5] {
        s.eval(t, &mut out);
        // Step response of w^3/(s+w)^3: 1 - e^(-a)(1 + a + a^2/2), a = w t.
        let a = 4.0 * t;
        let want = 0.3 * (1.0 - (-a).exp() * (1.0 + a + a * a / 2.0));
        assert!((out[0] - want).abs() < 1e-12, "t {t}");
        let mut p = [0.0; 4];
        let mut m = [0.0; 4];
        let d = 1e-6;
        s.eval(t + d, &mut p);
        s.eval(t - d, &mut m);
        for k in 0..3 {
            let fd = (p[k] - m[k]) / (2.0 * d);
            assert!((out[k + 1] - fd).abs() < 1e-6, "t {t} derivative {k}");
        }
    }
    s.eval(-1.0, &mut out);
    assert_eq!(out, [0.0; 4]);
    s.eval(100.0, &mut out);
    assert_eq!(out, [0.3, 0.0, 0.0, 0.0]);
    let e = SmoothStepRef::new(&SmoothStepRefConfig {
        output: "x".into(),
        start: 0.0,
        end: 0.3,
        pole_rad_s: 0.0,
    })
    .unwrap_err();
    assert_eq!(
        (e.key.as_str(), e.reason.as_str()),
        ("pole_rad_s", "must be in (0, 10000], got 0")
    );
}

#[test]
fn sine_validation_names_the_key() {
    let ok = SineConfig {
        output: "x".into(),
        offset: 0.1,
        amplitude: 0.05,
        frequency_hz: 1.0,
        phase: 0.0,
    };
    let e = Sine::new(&SineConfig {
        frequency_hz: -1.0,
        ..ok.clone()
    })
    .unwrap_err();
    assert_eq!(e.key, "frequency_hz");
    assert_eq!(e.reason, "must be in [0, 10000], got -1");
    let e = Sine::new(&SineConfig {
        output: "p.a".into(),
        ..ok.clone()
    })
    .unwrap_err();
    assert_eq!(e.key, "output");
    let e = Sine::new(&SineConfig {
        amplitude: f64::INFINITY,
        ..ok
    })
    .unwrap_err();
    assert_eq!(e.key, "amplitude");
}

fn poly5_config() -> Poly5RefConfig {
    Poly5RefConfig {
        output: "x".into(),
        start: 0.1,
        end: 0.3,
        t0_s: 0.5,
        duration_s: 2.0,
    }
}

/// VERT's path: the minimum-jerk polynomial recomputed here, its
/// derivatives against central differences, rest before and after.
#[test]
fn poly5_values_derivatives_and_holds() {
    let p = Poly5Ref::new(&poly5_config()).unwrap();
    assert_eq!(p.names(), WITH_JERK);
    let mut out = [0.0; 4];
    for &t in &[0.6, 1.0, 1.5, 2.2, 2.45] {
        p.eval(t, &mut out);
        let tau = (t - 0.5) / 2.0;
        let want = 0.1 + 0.2 * (10.0 * tau.powi(3) - 15.0 * tau.powi(4) + 6.0 * tau.powi(5));
        assert!((out[0] - want).abs() < 1e-15, "{t}");
        let d = 1e-6;
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        p.eval(t + d, &mut a);
        p.eval(t - d, &mut b);
        for i in 0..3 {
            let fd = (a[i] - b[i]) / (2.0 * d);
            assert!((out[i + 1] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "{t} {i}");
        }
    }
    // Mid-move: peak velocity 15 D / (8 T), zero acceleration.
    p.eval(1.5, &mut out);
    assert!((out[0] - 0.2).abs() < 1e-15);
    assert!((out[1] - 15.0 * 0.2 / 16.0).abs() < 1e-12);
    assert!(out[2].abs() < 1e-12);
    p.eval(0.0, &mut out);
    assert_eq!(out, [0.1, 0.0, 0.0, 0.0]);
    p.eval(3.0, &mut out);
    assert_eq!(out, [0.3, 0.0, 0.0, 0.0]);
    p.eval(f64::NAN, &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
}

#[test]
fn poly5_validation_names_the_key() {
    let ok = poly5_config();
    for (c, key) in [
        (
            Poly5RefConfig {
                duration_s: 0.0,
                ..ok.clone()
            },
            "duration_s",
        ),
        (
            Poly5RefConfig {
                t0_s: -1.0,
                ..ok.clone()
            },
            "t0_s",
        ),
        (
            Poly5RefConfig {
                end: f64::NAN,
                ..ok.clone()
            },
            "end",
        ),
        (
            Poly5RefConfig {
                start: 1e7,
                ..ok.clone()
            },
            "start",
        ),
        (
            Poly5RefConfig {
                output: "1x".into(),
                ..ok.clone()
            },
            "output",
        ),
    ] {
        assert_eq!(Poly5Ref::new(&c).unwrap_err().key, key);
    }
    // Through the tagged section: kind = "poly5", unknown keys rejected.
    let cfg: ReferenceConfig = toml::from_str(
        "kind = \"poly5\"\noutput = \"x\"\nstart = 0.1\nend = 0.3\nt0_s = 0.5\nduration_s = 2.0\n",
    )
    .unwrap();
    assert_eq!(cfg, ReferenceConfig::Poly5(ok));
    assert!(toml::from_str::<ReferenceConfig>(
            "kind = \"poly5\"\noutput = \"x\"\nstart = 0.1\nend = 0.3\nt0_s = 0.5\nduration_s = 2.0\nx = 1\n",
        )
        .is_err());
}
