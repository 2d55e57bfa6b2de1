use super::*;
use crate::error::ErrorKind;
use pneu_testkit::refusals;
use proptest::prelude::*;

fn cyl() -> Cylinder<f64> {
    Cylinder::new(CylinderConfig::dgpil_25_500()).unwrap()
}

fn poly() -> Polytropic<f64> {
    Polytropic::new(PolytropicConfig::richer_hurmuzlu()).unwrap()
}

fn adia() -> Adiabatic<f64> {
    Adiabatic::new(AdiabaticConfig::air()).unwrap()
}

fn err(field: &'static str, kind: ErrorKind) -> ConfigError {
    ConfigError::new(field, kind)
}

#[test]
fn cylinder_config_names_the_field() {
    let ok = CylinderConfig::<f64>::dgpil_25_500();
    assert!(ok.validate().is_ok());
    let c = CylinderConfig { area: 0.0, ..ok };
    assert_eq!(Cylinder::new(c), Err(err("area", ErrorKind::NotPositive)));
    let c = CylinderConfig { area: -1e-4, ..ok };
    assert_eq!(Cylinder::new(c), Err(err("area", ErrorKind::NotPositive)));
    let c = CylinderConfig {
        stroke: f64::NAN,
        ..ok
    };
    assert_eq!(Cylinder::new(c), Err(err("stroke", ErrorKind::NotFinite)));
    let c = CylinderConfig { stroke: 0.0, ..ok };
    assert_eq!(Cylinder::new(c), Err(err("stroke", ErrorKind::NotPositive)));
    let c = CylinderConfig {
        dead_length: -1e-3,
        ..ok
    };
    assert_eq!(
        Cylinder::new(c),
        Err(err("dead_length", ErrorKind::Negative))
    );
    let c = CylinderConfig {
        dead_length: f64::INFINITY,
        ..ok
    };
    assert_eq!(
        Cylinder::new(c),
        Err(err("dead_length", ErrorKind::NotFinite))
    );
    // Zero dead length is allowed.
    assert!(Cylinder::new(CylinderConfig {
        dead_length: 0.0,
        ..ok
    })
    .is_ok());
}

#[test]
fn from_dead_volume_matches_dead_length() {
    // The reference-cylinder benchmark (docs/reference-cylinder.md): V0 = 1e-5 m^3.
    let c = CylinderConfig::<f64>::from_dead_volume(4.91e-4, 0.2, 1e-5).unwrap();
    assert_eq!(c.dead_length, 1e-5 / 4.91e-4);
    let cy = Cylinder::new(c).unwrap();
    assert!((cy.dead_volume() - 1e-5).abs() < 1e-20);
    for x in [0.0, 0.05, 0.1, 0.2] {
        let va = 1e-5 + 4.91e-4 * x;
        let vb = 1e-5 + 4.91e-4 * (0.2 - x);
        assert!((cy.volume_a(x) - va).abs() <= 1e-15 * va);
        assert!((cy.volume_b(x) - vb).abs() <= 1e-15 * vb);
    }
    assert_eq!(
        CylinderConfig::from_dead_volume(4.91e-4, 0.2, -1e-6),
        Err(err("dead_volume", ErrorKind::Negative))
    );
    assert_eq!(
        CylinderConfig::from_dead_volume(4.91e-4, 0.2, f64::NAN),
        Err(err("dead_volume", ErrorKind::NotFinite))
    );
    assert_eq!(
        CylinderConfig::from_dead_volume(0.0, 0.2, 1e-6),
        Err(err("area", ErrorKind::NotPositive))
    );
    assert_eq!(
        CylinderConfig::from_dead_volume(1e-4, -0.2, 1e-6),
        Err(err("stroke", ErrorKind::NotPositive))
    );
}

#[test]
fn volumes_follow_vert_paper_eq_16_17() {
    let cy = cyl();
    let (a, l, d) = (4.909e-4, 0.5, 0.010);
    for x in [0.0, 0.01, 0.125, 0.25, 0.3333, 0.49, 0.5] {
        let va = a * (x + d);
        let vb = a * (l - x + d);
        assert!((cy.volume_a(x) - va).abs() <= 1e-15 * va, "x = {x}");
        assert!((cy.volume_b(x) - vb).abs() <= 1e-15 * vb, "x = {x}");
        // Total volume is constant.
        let tot = a * (l + 2.0 * d);
        assert!((cy.volume_a(x) + cy.volume_b(x) - tot).abs() <= 1e-15 * tot);
    }
    // Outside the stroke the volumes are held at the ends.
    assert_eq!(cy.volume_a(-0.1), cy.volume_a(0.0));
    assert_eq!(cy.volume_b(-0.1), cy.volume_b(0.0));
    assert_eq!(cy.volume_a(0.7), cy.volume_a(0.5));
    assert_eq!(cy.volume_b(0.7), cy.volume_b(0.5));
    assert_eq!(cy.volume_a(f64::NEG_INFINITY), cy.dead_volume());
    assert_eq!(cy.volume_b(f64::INFINITY), cy.dead_volume());
    assert!(cy.volume_a(f64::NAN).is_nan());
    assert!(cy.volume_b(f64::NAN).is_nan());
    assert!(cy.clamp_position(f64::NAN).is_nan());
    // Exactly the dead volume at the ends.
    assert_eq!(cy.volume_a(0.0), cy.dead_volume());
    assert_eq!(cy.volume_b(0.5), cy.dead_volume());
}

#[test]
fn volume_rates_are_the_derivatives_of_the_clamped_volumes() {
    let cy = cyl();
    let a = 4.909e-4;
    for (x, v) in [(0.1, 0.3), (0.25, -0.2), (0.49, 1.0), (0.01, -0.05)] {
        assert_eq!(cy.volume_rate_a(x, v), a * v);
        assert_eq!(cy.volume_rate_b(x, v), -a * v);
        // Central finite difference of the volume along the motion.
        let h = 1e-7;
        let fd_a = (cy.volume_a(x + v * h) - cy.volume_a(x - v * h)) / (2.0 * h);
        let fd_b = (cy.volume_b(x + v * h) - cy.volume_b(x - v * h)) / (2.0 * h);
        assert!((fd_a - a * v).abs() <= 1e-6 * (a * v).abs());
        assert!((fd_b + a * v).abs() <= 1e-6 * (a * v).abs());
    }
    // At the ends: only motion into the stroke changes the volumes.
    assert_eq!(cy.volume_rate_a(0.0, 0.2), a * 0.2);
    assert_eq!(cy.volume_rate_a(0.0, -0.2), 0.0);
    assert_eq!(cy.volume_rate_a(0.5, -0.2), -a * 0.2);
    assert_eq!(cy.volume_rate_a(0.5, 0.2), 0.0);
    // Outside: held.
    assert_eq!(cy.volume_rate_a(-0.01, 0.2), 0.0);
    assert_eq!(cy.volume_rate_b(0.51, -0.2), 0.0);
    // NaN propagates, infinity inside gives infinity.
    assert!(cy.volume_rate_a(f64::NAN, 0.1).is_nan());
    assert!(cy.volume_rate_a(0.1, f64::NAN).is_nan());
    assert!(cy.volume_rate_b(0.1, f64::NAN).is_nan());
    assert_eq!(cy.volume_rate_a(0.1, f64::INFINITY), f64::INFINITY);
    let all = cy.volumes(0.2, 0.1);
    assert_eq!(all.volume_a, cy.volume_a(0.2));
    assert_eq!(all.volume_b, cy.volume_b(0.2));
    assert_eq!(all.volume_rate_a, cy.volume_rate_a(0.2, 0.1));
    assert_eq!(all.volume_rate_b, cy.volume_rate_b(0.2, 0.1));
}

proptest! {
    #[test]
    fn volumes_never_below_the_dead_volume(
        x in proptest::num::f64::ANY,
        area in 1e-6f64..1e-2,
        stroke in 1e-3f64..2.0,
        dead in 0.0f64..0.05,
    ) {
        let cy = Cylinder::new(CylinderConfig { area, stroke, dead_length: dead }).unwrap();
        let v0 = cy.dead_volume();
        let vmax = area * (stroke + dead);
        if x.is_nan() {
            prop_assert!(cy.volume_a(x).is_nan() && cy.volume_b(x).is_nan());
        } else {
            let (va, vb) = (cy.volume_a(x), cy.volume_b(x));
            prop_assert!(va >= v0 && vb >= v0, "va {va} vb {vb} v0 {v0}");
            prop_assert!(va <= vmax * (1.0 + 1e-15) && vb <= vmax * (1.0 + 1e-15));
        }
    }

    #[test]
    fn volumes_never_below_the_dead_volume_f32(x in proptest::num::f32::ANY) {
        let cy = Cylinder::new(CylinderConfig::<f32>::dgpil_25_500()).unwrap();
        if !x.is_nan() {
            prop_assert!(cy.volume_a(x) >= cy.dead_volume());
            prop_assert!(cy.volume_b(x) >= cy.dead_volume());
        }
    }
}

#[test]
fn polytropic_config_names_the_field() {
    let ok = PolytropicConfig::<f64>::richer_hurmuzlu();
    refusals! { ok, |c| (|c, field, kind| assert_eq!(Polytropic::new(c), Err(err(field, kind))));
        c.alpha_in = 0.0 => "alpha_in", ErrorKind::NotPositive;
        c.alpha_out = -1.0 => "alpha_out", ErrorKind::NotPositive;
        c.alpha = f64::NAN => "alpha", ErrorKind::NotFinite;
        c.gas_constant = 0.0 => "gas_constant", ErrorKind::NotPositive;
        c.temperature = -293.0 => "temperature", ErrorKind::NotPositive;
        c.min_volume = 0.0 => "min_volume", ErrorKind::NotPositive;
        c.min_volume = f64::INFINITY => "min_volume", ErrorKind::NotFinite;
    }
    let ok = AdiabaticConfig::<f64>::air();
    assert_eq!(
        Adiabatic::new(AdiabaticConfig {
            heat_ratio: 0.0,
            ..ok
        }),
        Err(err("heat_ratio", ErrorKind::NotPositive))
    );
    assert_eq!(
        Adiabatic::new(AdiabaticConfig {
            gas_constant: f64::NAN,
            ..ok
        }),
        Err(err("gas_constant", ErrorKind::NotFinite))
    );
    assert_eq!(
        Adiabatic::new(AdiabaticConfig {
            min_volume: -1.0,
            ..ok
        }),
        Err(err("min_volume", ErrorKind::NotPositive))
    );
}

/// SYNC eq. 3 written out in the test.
fn eq3(p: f64, q_in: f64, q_out: f64, v: f64, dv: f64) -> f64 {
    let (r, ts) = (287.0, 293.15);
    r * ts / v * (1.4 * q_in - 1.0 * q_out) - 1.2 * p * dv / v
}

#[test]
fn polytropic_reference_values() {
    let m = poly();
    let cy = cyl();
    let a = 4.909e-4;
    // (p, q_in, q_out, x, xdot)
    let points = [
        (3.0e5, 1.0e-3, 0.0, 0.1, 0.0),
        (5.0e5, 0.0, 2.0e-3, 0.25, 0.3),
        (2.0e5, 5.0e-4, 1.0e-4, 0.4, -0.5),
        (1.2e5, 0.0, 0.0, 0.05, 0.2),
        (6.0e5, 3.0e-3, 0.0, 0.45, -1.0),
    ];
    for (p, qi, qo, x, xd) in points {
        // Chamber a: eq. 3 with A_a x'.
        let va = a * (x + 0.010);
        let want = eq3(p, qi, qo, va, a * xd);
        let got = m.pressure_rate(p, qi, qo, cy.volume_a(x), cy.volume_rate_a(x, xd));
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1.0),
            "{got} vs {want}"
        );
        // Chamber b: eq. 4, + alpha p_b A_b x' / V_b.
        let vb = a * (0.5 - x + 0.010);
        let want_b = 287.0 * 293.15 / vb * (1.4 * qi - qo) + 1.2 * p * a * xd / vb;
        let got_b = m.pressure_rate(p, qi, qo, cy.volume_b(x), cy.volume_rate_b(x, xd));
        assert!((got_b - want_b).abs() <= 1e-12 * want_b.abs().max(1.0));
    }
}

#[test]
fn pressure_rate_is_zero_without_flow_and_motion_and_has_the_sign_of_the_flow() {
    let m = poly();
    let ad = adia();
    for p in [1.0e5, 3.0e5, 7.0e5] {
        for v in [1e-6, 1e-5, 2.5e-4] {
            assert_eq!(m.pressure_rate(p, 0.0, 0.0, v, 0.0), 0.0);
            assert_eq!(m.pressure_rate_net(p, 0.0, v, 0.0), 0.0);
            let none = GasStream {
                mass_flow: 0.0,
                temperature: 293.15,
            };
            assert_eq!(ad.pressure_rate(p, none, none, v, 0.0), 0.0);
            assert_eq!(ad.pressure_rate_net(p, 0.0, 293.15, v, 0.0), 0.0);
            for q in [1e-6, 1e-4, 1e-2] {
                assert!(m.pressure_rate(p, q, 0.0, v, 0.0) > 0.0);
                assert!(m.pressure_rate(p, 0.0, q, v, 0.0) < 0.0);
                assert!(m.pressure_rate_net(p, q, v, 0.0) > 0.0);
                assert!(m.pressure_rate_net(p, -q, v, 0.0) < 0.0);
                assert!(ad.pressure_rate_net(p, q, 293.15, v, 0.0) > 0.0);
                assert!(ad.pressure_rate_net(p, -q, 293.15, v, 0.0) < 0.0);
            }
        }
    }
    // Compression raises, expansion lowers the pressure.
    assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, -1e-5) > 0.0);
    assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, 1e-5) < 0.0);
}

#[test]
fn net_flow_uses_alpha_in_for_charging_and_alpha_out_for_discharging() {
    let m = poly();
    let (p, v, dv) = (4e5, 1e-4, 2e-5);
    assert_eq!(
        m.pressure_rate_net(p, 2e-3, v, dv),
        m.pressure_rate(p, 2e-3, 0.0, v, dv)
    );
    assert_eq!(
        m.pressure_rate_net(p, -2e-3, v, dv),
        m.pressure_rate(p, 0.0, 2e-3, v, dv)
    );
    // Inverse round trip, both flow directions and with motion.
    for (p_rate, dv) in [
        (1e6, 0.0),
        (-1e6, 0.0),
        (2e5, 3e-5),
        (-3e5, -2e-5),
        (0.0, 1e-5),
    ] {
        let q = m.net_flow_for_rate(p, p_rate, v, dv);
        let back = m.pressure_rate_net(p, q, v, dv);
        assert!(
            (back - p_rate).abs() <= 1e-9 * p_rate.abs().max(1.0),
            "{back} vs {p_rate}"
        );
    }
    assert!(m.net_flow_for_rate(f64::NAN, 0.0, v, 0.0).is_nan());
    assert!(m.net_flow_for_rate(p, f64::NAN, v, 0.0).is_nan());
    assert!(m.net_flow_for_rate(p, 0.0, f64::NAN, 0.0).is_nan());
    assert!(m.net_flow_for_rate(p, 0.0, v, f64::NAN).is_nan());
    // Volume guard in the inverse too.
    assert_eq!(
        m.net_flow_for_rate(p, 1e5, -1.0, 0.0),
        m.net_flow_for_rate(p, 1e5, DEFAULT_MIN_VOLUME, 0.0)
    );
}

#[test]
fn nan_and_volume_guard() {
    let m = poly();
    let ad = adia();
    let s = GasStream {
        mass_flow: 1e-3,
        temperature: 293.15,
    };
    let nan = f64::NAN;
    assert!(m.pressure_rate(nan, 1e-3, 0.0, 1e-4, 0.0).is_nan());
    assert!(m.pressure_rate(3e5, nan, 0.0, 1e-4, 0.0).is_nan());
    assert!(m.pressure_rate(3e5, 0.0, nan, 1e-4, 0.0).is_nan());
    assert!(m.pressure_rate(3e5, 0.0, 0.0, nan, 0.0).is_nan());
    assert!(m.pressure_rate(3e5, 0.0, 0.0, 1e-4, nan).is_nan());
    assert!(m.pressure_rate_net(3e5, nan, 1e-4, 0.0).is_nan());
    assert!(ad.pressure_rate(nan, s, s, 1e-4, 0.0).is_nan());
    assert!(ad.pressure_rate(3e5, s, s, nan, 0.0).is_nan());
    let bad = GasStream {
        mass_flow: 1e-3,
        temperature: nan,
    };
    assert!(ad.pressure_rate(3e5, bad, s, 1e-4, 0.0).is_nan());
    assert!(ad.pressure_rate_net(3e5, nan, 293.0, 1e-4, 0.0).is_nan());
    assert!(ad.pressure_rate_net(3e5, 1e-3, 293.0, 1e-4, nan).is_nan());
    // V <= 0 and tiny V use the guard: finite, equal to the rate at min_volume.
    let at_min = m.pressure_rate(3e5, 1e-3, 0.0, DEFAULT_MIN_VOLUME, 0.0);
    assert!(at_min.is_finite() && at_min > 0.0);
    for v in [0.0, -0.0, -1.0, 1e-300, f64::NEG_INFINITY] {
        assert_eq!(m.pressure_rate(3e5, 1e-3, 0.0, v, 0.0), at_min);
        let ad_min = ad.pressure_rate_net(3e5, 1e-3, 293.15, DEFAULT_MIN_VOLUME, 0.0);
        assert_eq!(ad.pressure_rate_net(3e5, 1e-3, 293.15, v, 0.0), ad_min);
    }
    // Infinite volume: no rate.
    assert_eq!(m.pressure_rate(3e5, 1e-3, 0.0, f64::INFINITY, 1e-5), 0.0);
}

#[test]
fn adiabatic_reference_values_and_consistency() {
    let ad = adia();
    let (k, r) = (1.4, 287.0);
    for (p, q1, t1, q2, t2, v, dv) in [
        (2e5, 1e-4, 293.15, 0.0, 300.0, 3e-5, 0.0),
        (3e5, 0.0, 293.15, 2e-4, 310.0, 5e-5, 1e-5),
        (1.5e5, 5e-5, 280.0, 1e-5, 290.0, 4e-5, -2e-5),
    ] {
        // SOFT eq. 3.
        let want = k * r / v * (q1 * t1 - q2 * t2) - k * p * dv / v;
        let got = ad.pressure_rate(
            p,
            GasStream {
                mass_flow: q1,
                temperature: t1,
            },
            GasStream {
                mass_flow: q2,
                temperature: t2,
            },
            v,
            dv,
        );
        assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0));
        // VERT eq. 12 with the net flow at T_s = 293.
        let q = q1 - q2;
        let want = (k * r * 293.0 * q - k * p * dv) / v;
        let got = ad.pressure_rate_net(p, q, 293.0, v, dv);
        assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0));
    }
    // Polytropic with every coefficient equal to k is the adiabatic model.
    let pk = Polytropic::new(PolytropicConfig {
        alpha_in: 1.4,
        alpha_out: 1.4,
        alpha: 1.4,
        ..PolytropicConfig::richer_hurmuzlu()
    })
    .unwrap();
    for (p, q, v, dv) in [(3e5, 1e-3, 1e-4, 2e-5), (2e5, -4e-4, 6e-5, -1e-5)] {
        let a = ad.pressure_rate_net(p, q, 293.15, v, dv);
        let b = pk.pressure_rate_net(p, q, v, dv);
        assert!((a - b).abs() <= 1e-12 * a.abs());
    }
}

/// RK4 for a scalar ODE p' = f(t, p).
fn rk4(p0: f64, t0: f64, t1: f64, n: usize, f: impl Fn(f64, f64) -> f64) -> f64 {
    let h = (t1 - t0) / n as f64;
    let mut p = p0;
    for i in 0..n {
        let t = t0 + h * i as f64;
        let k1 = f(t, p);
        let k2 = f(t + 0.5 * h, p + 0.5 * h * k1);
        let k3 = f(t + 0.5 * h, p + 0.5 * h * k2);
        let k4 = f(t + h, p + h * k3);
        p += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    p
}

#[test]
fn closed_chamber_compression_follows_the_polytropic_law() {
    // Chamber a compressed: x from 0.4 to 0.02 m, x' = -0.38 m/s for 1 s
    // (V_a shrinks by a factor 13.7); chamber b expands at the same time.
    let m = poly();
    let cy = cyl();
    let (x0, xd) = (0.4, -0.38);
    let p0 = 3.0e5;
    let x_at = |t: f64| x0 + xd * t;
    let pa = rk4(p0, 0.0, 1.0, 20_000, |t, p| {
        let x = x_at(t);
        m.pressure_rate(p, 0.0, 0.0, cy.volume_a(x), cy.volume_rate_a(x, xd))
    });
    let pb = rk4(p0, 0.0, 1.0, 20_000, |t, p| {
        let x = x_at(t);
        m.pressure_rate(p, 0.0, 0.0, cy.volume_b(x), cy.volume_rate_b(x, xd))
    });
    let alpha = 1.2;
    let ca0 = p0 * cy.volume_a(x0).powf(alpha);
    let ca1 = pa * cy.volume_a(x_at(1.0)).powf(alpha);
    let cb0 = p0 * cy.volume_b(x0).powf(alpha);
    let cb1 = pb * cy.volume_b(x_at(1.0)).powf(alpha);
    assert!(pa > 10.0 * p0, "compressed: {pa}");
    assert!(pb < p0, "expanded: {pb}");
    assert!(
        ((ca1 - ca0) / ca0).abs() < 1e-10,
        "a: {}",
        (ca1 - ca0) / ca0
    );
    assert!(
        ((cb1 - cb0) / cb0).abs() < 1e-10,
        "b: {}",
        (cb1 - cb0) / cb0
    );

    // The adiabatic model with an isolated chamber follows p V^k, here
    // with a non-uniform V(t) as a soft actuator would have.
    let ad = adia();
    let vol = |t: f64| 4e-5 * (1.0 + 0.4 * (3.0 * t).sin());
    let dvol = |t: f64| 4e-5 * 1.2 * (3.0 * t).cos();
    let p1 = rk4(2e5, 0.0, 1.0, 20_000, |t, p| {
        ad.pressure_rate_net(p, 0.0, 293.15, vol(t), dvol(t))
    });
    let c0 = 2e5 * vol(0.0).powf(1.4);
    let c1 = p1 * vol(1.0).powf(1.4);
    assert!(
        ((c1 - c0) / c0).abs() < 1e-10,
        "adiabatic: {}",
        (c1 - c0) / c0
    );
}

#[test]
fn f32_and_f64_agree_over_the_operating_range() {
    let c64 = cyl();
    let c32 = Cylinder::new(CylinderConfig::<f32>::dgpil_25_500()).unwrap();
    let m64 = poly();
    let m32 = Polytropic::new(PolytropicConfig::<f32>::richer_hurmuzlu()).unwrap();
    let a64 = adia();
    let a32 = Adiabatic::new(AdiabaticConfig::<f32>::air()).unwrap();
    let rel = |a: f32, b: f64, scale: f64| (a as f64 - b).abs() / scale.max(f64::MIN_POSITIVE);
    let mut worst = 0.0f64;
    for i in 0..=20 {
        let x = 0.5 * i as f64 / 20.0;
        for xd in [-1.0, -0.1, 0.0, 0.05, 0.8] {
            for p in [1.0e5, 2.5e5, 4.0e5, 7.0e5] {
                for q in [-5e-3, -1e-4, 0.0, 2e-4, 4e-3] {
                    let va = c64.volume_a(x);
                    let dva = c64.volume_rate_a(x, xd);
                    let va32 = c32.volume_a(x as f32);
                    let dva32 = c32.volume_rate_a(x as f32, xd as f32);
                    worst = worst.max(rel(va32, va, va));
                    worst = worst.max(rel(
                        c32.volume_b(x as f32),
                        c64.volume_b(x),
                        c64.volume_b(x),
                    ));
                    let r64 = m64.pressure_rate_net(p, q, va, dva);
                    let r32 = m32.pressure_rate_net(p as f32, q as f32, va32, dva32);
                    // Scale: the larger of the two terms (their difference may cancel).
                    let scale = (287.0 * 293.15 * 1.4 * q.abs() + 1.2 * p * dva.abs()) / va;
                    worst = worst.max(rel(r32, r64, scale.max(r64.abs())));
                    let s64 = a64.pressure_rate_net(p, q, 293.15, va, dva);
                    let s32 = a32.pressure_rate_net(p as f32, q as f32, 293.15, va32, dva32);
                    let scale = 1.4 * (287.0 * 293.15 * q.abs() + p * dva.abs()) / va;
                    worst = worst.max(rel(s32, s64, scale.max(s64.abs())));
                }
            }
        }
    }
    assert!(worst < 1e-5, "worst relative difference {worst}");
}

proptest! {
    #[test]
    fn pressure_rates_are_finite_in_the_documented_range(
        p in 0.0f64..1e12,
        q_in in 0.0f64..1e6,
        q_out in 0.0f64..1e6,
        volume in -1.0f64..10.0,
        volume_rate in -1e3f64..1e3,
        t in 1.0f64..2000.0,
    ) {
        let m = poly();
        let ad = adia();
        prop_assert!(m.pressure_rate(p, q_in, q_out, volume, volume_rate).is_finite());
        prop_assert!(m.pressure_rate_net(p, q_in - q_out, volume, volume_rate).is_finite());
        prop_assert!(m.net_flow_for_rate(p, q_in, volume, volume_rate).is_finite());
        let i = GasStream { mass_flow: q_in, temperature: t };
        let o = GasStream { mass_flow: q_out, temperature: t };
        prop_assert!(ad.pressure_rate(p, i, o, volume, volume_rate).is_finite());
        prop_assert!(ad.pressure_rate_net(p, q_in, t, volume, volume_rate).is_finite());
    }

    #[test]
    fn pressure_rates_are_finite_in_the_documented_range_f32(
        p in 0.0f32..1e9,
        q in -1e3f32..1e3,
        volume in -1.0f32..10.0,
        volume_rate in -1.0f32..1.0,
    ) {
        let m = Polytropic::new(PolytropicConfig::<f32>::richer_hurmuzlu()).unwrap();
        prop_assert!(m.pressure_rate_net(p, q, volume, volume_rate).is_finite());
        prop_assert!(m.net_flow_for_rate(p, q, volume, volume_rate).is_finite());
    }
}
