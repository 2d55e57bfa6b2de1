use super::*;
use crate::consts::{G, P_ATM};
use pneu_testkit::refusals;
use proptest::prelude::*;

fn err(field: &'static str, kind: ErrorKind) -> ConfigError {
    ConfigError::new(field, kind)
}

fn stribeck() -> Stribeck<f64> {
    Stribeck::new(StribeckConfig::reference_cylinder()).unwrap()
}

/// F_s(x): 40 N at the ends, 30 N in the middle; F_c(x): 25 N, with its
/// own breakpoints.
fn karnopp_config() -> KarnoppConfig<f64, 3> {
    KarnoppConfig {
        deadband: 1e-4,
        viscous: 50.0,
        static_levels: [(0.0, 40.0), (0.25, 30.0), (0.5, 40.0)],
        coulomb_levels: [(0.0, 25.0), (0.1, 25.0), (0.5, 22.0)],
    }
}

fn karnopp() -> Karnopp<f64, 3> {
    Karnopp::new(karnopp_config()).unwrap()
}

#[test]
fn stribeck_config_names_the_field() {
    let ok = StribeckConfig::<f64>::reference_cylinder();
    refusals! { ok, |c| (|c, field, kind| assert_eq!(Stribeck::new(c), Err(err(field, kind))));
        c.f_d = -1.0 => "f_d", ErrorKind::Negative;
        c.f_d = f64::NAN => "f_d", ErrorKind::NotFinite;
        c.f_s = 10.0 => "f_s", ErrorKind::BoundsReversed;
        c.f_s = f64::INFINITY => "f_s", ErrorKind::NotFinite;
        c.v_s = 0.0 => "v_s", ErrorKind::NotPositive;
        c.eta = -1e-3 => "eta", ErrorKind::NotPositive;
        c.f_v = -0.1 => "f_v", ErrorKind::Negative;
    }
    // f_s == f_d (no Stribeck peak) and f_v == 0 are allowed.
    assert!(Stribeck::new(StribeckConfig {
        f_s: 20.0,
        f_v: 0.0,
        ..ok
    })
    .is_ok());
}

#[test]
fn stribeck_reference_values() {
    let s = stribeck();
    for v in [
        -0.5, -0.02, -0.01, -1e-3, -1e-5, 0.0, 2e-4, 1e-3, 5e-3, 0.01, 0.1, 1.0,
    ] {
        let v: f64 = v;
        let want = (20.0 + 10.0 * (-(v / 0.01).powi(2)).exp()) * (v / 1e-3).tanh() + 50.0 * v;
        let got = s.force(v);
        assert!(
            (got - want).abs() <= 1e-13 * want.abs().max(1e-12),
            "v {v}: {got} vs {want}"
        );
    }
    // The Stribeck peak approaches F_s for eta << v << v_s.
    let peak = Stribeck::<f64>::new(StribeckConfig {
        eta: 1e-7,
        f_v: 0.0,
        ..StribeckConfig::reference_cylinder()
    })
    .unwrap();
    assert!((peak.force(1e-5) - 30.0).abs() < 1e-4);
    // Far beyond v_s: Coulomb + viscous.
    assert!((s.force(1.0) - 70.0).abs() < 1e-9);
}

#[test]
fn stribeck_nan_and_infinities() {
    let s = stribeck();
    assert!(s.force(f64::NAN).is_nan());
    assert_eq!(s.force(f64::INFINITY), f64::MAX);
    assert_eq!(s.force(f64::NEG_INFINITY), -f64::MAX);
    assert_eq!(s.force(1e307), f64::MAX);
    assert_eq!(s.force(-1e307), -f64::MAX);
    let dry = Stribeck::new(StribeckConfig {
        f_v: 0.0,
        ..StribeckConfig::reference_cylinder()
    })
    .unwrap();
    assert_eq!(dry.force(f64::INFINITY), 20.0);
    assert_eq!(dry.force(f64::NEG_INFINITY), -20.0);
    assert_eq!(s.force(0.0), 0.0);
    let s32 = Stribeck::new(StribeckConfig::<f32>::reference_cylinder()).unwrap();
    assert_eq!(s32.force(f32::INFINITY), f32::MAX);
    assert!(s32.force(f32::NAN).is_nan());
    let fm = s.friction(1.0, 0.1, 1e9);
    assert_eq!(fm.force, s.force(0.1));
    assert!(!fm.stuck);
    assert_eq!(FrictionModel::settle(&s, 0.0, 0.1, -0.1, 0.0), -0.1);
}

/// Every finite value of either sign (proptest's float classes default
/// to positive only).
fn finite_f64() -> impl Strategy<Value = f64> {
    use proptest::num::f64::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn finite_f32() -> impl Strategy<Value = f32> {
    use proptest::num::f32::*;
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

fn stribeck_config() -> impl Strategy<Value = StribeckConfig<f64>> {
    (
        0.0f64..100.0,
        0.0f64..100.0,
        1e-4f64..0.1,
        1e-5f64..1e-2,
        0.0f64..500.0,
    )
        .prop_map(|(f_d, extra, v_s, eta, f_v)| StribeckConfig {
            f_d,
            f_s: f_d + extra,
            v_s,
            eta,
            f_v,
        })
}

proptest! {
    #[test]
    fn stribeck_is_odd_and_finite_for_all_finite_velocities(
        c in stribeck_config(),
        v in finite_f64(),
    ) {
        let s = Stribeck::new(c).unwrap();
        let f = s.force(v);
        prop_assert!(f.is_finite());
        prop_assert_eq!(s.force(-v), -f);
        // Opposes motion and bounded by F_s + f_v |v|.
        prop_assert!(f * v >= 0.0);
        if (c.f_v * v).is_finite() {
            prop_assert!(f.abs() <= c.f_s + c.f_v * v.abs() + 1e-9 * c.f_s);
        }
    }

    #[test]
    fn stribeck_is_odd_and_finite_f32(v in finite_f32()) {
        let s = Stribeck::new(StribeckConfig::<f32>::reference_cylinder()).unwrap();
        let f = s.force(v);
        prop_assert!(f.is_finite());
        prop_assert_eq!(s.force(-v), -f);
    }

    /// Lipschitz continuity: |F'| <= F_s/eta + (F_s - F_d) sqrt(2/e)/v_s + f_v.
    #[test]
    fn stribeck_is_continuous(c in stribeck_config(), v in -1.0f64..1.0, dv in 1e-9f64..1e-6) {
        let s = Stribeck::new(c).unwrap();
        let lip = c.f_s / c.eta + (c.f_s - c.f_d) * (2.0 / core::f64::consts::E).sqrt() / c.v_s + c.f_v;
        let jump = (s.force(v + dv) - s.force(v)).abs();
        prop_assert!(jump <= lip * dv * (1.0 + 1e-6) + 1e-12 * c.f_s.max(1.0), "jump {jump} bound {}", lip * dv);
    }
}

#[test]
fn stribeck_is_continuous_at_zero() {
    let s = stribeck();
    // |F(h)| <= (F_s / eta + f_v) |h| since tanh(u) <= u.
    let slope = 30.0 / 1e-3 + 50.0;
    for h in [1e-6, 1e-9, 1e-12, 1e-15] {
        assert!(s.force(h) > 0.0 && s.force(h) <= slope * h * (1.0 + 1e-12));
        assert!(s.force(-h) < 0.0 && s.force(-h) >= -slope * h * (1.0 + 1e-12));
    }
}

#[test]
fn karnopp_config_names_the_field() {
    let ok = karnopp_config();
    assert!(ok.validate().is_ok());
    let cases = [
        (
            KarnoppConfig {
                deadband: 0.0,
                ..ok
            },
            "deadband",
            ErrorKind::NotPositive,
        ),
        (
            KarnoppConfig {
                viscous: -1.0,
                ..ok
            },
            "viscous",
            ErrorKind::Negative,
        ),
        (
            KarnoppConfig {
                static_levels: [(0.0, 40.0), (0.3, 30.0), (0.2, 40.0)],
                ..ok
            },
            "static_levels",
            ErrorKind::NotSorted,
        ),
        (
            KarnoppConfig {
                coulomb_levels: [(0.0, 25.0), (0.1, -1.0), (0.5, 22.0)],
                ..ok
            },
            "coulomb_levels",
            ErrorKind::Negative,
        ),
        (
            KarnoppConfig {
                static_levels: [(0.0, 40.0), (f64::NAN, 30.0), (0.5, 40.0)],
                ..ok
            },
            "static_levels",
            ErrorKind::NotFinite,
        ),
        // F_s < F_c at a breakpoint of the Coulomb table only (x = 0.1:
        // F_s = 40 - 10 * 0.4 = 36 < 37; at x = 0.25 F_c = 26.9 < 30).
        (
            KarnoppConfig {
                coulomb_levels: [(0.0, 25.0), (0.1, 37.0), (0.5, 10.0)],
                ..ok
            },
            "static_levels",
            ErrorKind::BoundsReversed,
        ),
        // F_s < F_c at a static breakpoint only (x = 0.25: F_s = 30 <
        // F_c = 30.33; at the Coulomb breakpoint x = 0.2 both are 32).
        (
            KarnoppConfig {
                coulomb_levels: [(0.0, 25.0), (0.2, 32.0), (0.5, 22.0)],
                ..ok
            },
            "static_levels",
            ErrorKind::BoundsReversed,
        ),
    ];
    for (c, field, kind) in cases {
        assert_eq!(Karnopp::new(c), Err(err(field, kind)), "{c:?}");
    }
    // A Coulomb step at x = 0.2 whose left side (45 N) exceeds F_s:
    // the values at the breakpoints (right side, 20 N) alone would pass.
    let stepped = KarnoppConfig::<f64, 4> {
        deadband: 1e-4,
        viscous: 0.0,
        static_levels: [(0.0, 40.0), (0.1, 40.0), (0.3, 40.0), (0.5, 40.0)],
        coulomb_levels: [(0.0, 25.0), (0.2, 45.0), (0.2, 20.0), (0.5, 20.0)],
    };
    assert_eq!(
        Karnopp::new(stepped),
        Err(err("static_levels", ErrorKind::BoundsReversed))
    );
    let ok_step = KarnoppConfig::<f64, 4> {
        coulomb_levels: [(0.0, 25.0), (0.2, 39.0), (0.2, 20.0), (0.5, 20.0)],
        ..stepped
    };
    assert!(Karnopp::new(ok_step).is_ok());
    // A static step down whose right side is below F_c.
    let static_step = KarnoppConfig::<f64, 4> {
        static_levels: [(0.0, 40.0), (0.2, 40.0), (0.2, 24.0), (0.5, 40.0)],
        coulomb_levels: [(0.0, 25.0), (0.1, 25.0), (0.3, 25.0), (0.5, 25.0)],
        ..stepped
    };
    assert_eq!(
        Karnopp::new(static_step),
        Err(err("static_levels", ErrorKind::BoundsReversed))
    );
    let empty: KarnoppConfig<f64, 0> = KarnoppConfig {
        deadband: 1e-4,
        viscous: 0.0,
        static_levels: [],
        coulomb_levels: [],
    };
    assert_eq!(
        Karnopp::new(empty),
        Err(err("static_levels", ErrorKind::OutOfRange))
    );
}

#[test]
fn level_tables_interpolate_and_hold_outside() {
    let t: [(f64, f64); 3] = [(0.0, 40.0), (0.25, 30.0), (0.5, 40.0)];
    for (x, want) in [
        (-1.0, 40.0),
        (0.0, 40.0),
        (0.1, 40.0 - 10.0 * 0.4),
        (0.25, 30.0),
        (0.4, 30.0 + 10.0 * 0.6),
        (0.5, 40.0),
        (3.0, 40.0),
    ] {
        let got = table_level(&t, x);
        assert!((got - want).abs() < 1e-12, "x {x}: {got} vs {want}");
    }
    assert_eq!(table_level(&t, f64::NEG_INFINITY), 40.0);
    assert_eq!(table_level(&t, f64::INFINITY), 40.0);
    assert!(table_level(&t, f64::NAN).is_nan());
    // Duplicate breakpoint: a step, right value from the breakpoint on.
    let step = [(0.0, 10.0), (0.2, 10.0), (0.2, 20.0), (0.4, 20.0)];
    assert_eq!(table_level(&step, 0.199_999), 10.0);
    assert_eq!(table_level(&step, 0.2), 20.0);
    assert_eq!(table_level(&step, 0.3), 20.0);
    // One breakpoint: constant.
    assert_eq!(table_level(&[(0.3, 7.0)], -5.0), 7.0);
    assert_eq!(table_level(&[(0.3, 7.0)], 5.0), 7.0);
    let none: [(f64, f64); 0] = [];
    assert!(table_level(&none, 0.0).is_nan());
    let k = karnopp();
    assert_eq!(k.static_level(0.25), 30.0);
    assert!((k.coulomb_level(0.3) - (25.0 - 3.0 * 0.5)).abs() < 1e-12);
}

#[test]
fn karnopp_sticks_below_the_static_level_and_slips_otherwise() {
    let k = karnopp();
    for x in [0.0, 0.1, 0.25, 0.45] {
        let f_s = k.static_level(x);
        for v in [0.0, 5e-5, -1e-4, 1e-4] {
            for frac in [-1.0, -0.7, 0.0, 0.3, 0.999, 1.0] {
                let applied = frac * f_s;
                let r = k.friction(x, v, applied);
                assert!(r.stuck, "x {x} v {v} F {applied}");
                assert_eq!(r.force, applied);
            }
            for frac in [1.001, 1.5, 10.0] {
                for s in [-1.0, 1.0] {
                    let applied = s * frac * f_s;
                    let r = k.friction(x, v, applied);
                    assert!(!r.stuck);
                    assert_eq!(r.force, s * f_s);
                }
            }
        }
        // Slip: F_c(x) sgn(v) + K_f v, whatever the applied force.
        for v in [1.0001e-4f64, 0.01, -0.3, 2.0] {
            let want = k.coulomb_level(x) * v.signum() + 50.0 * v;
            for applied in [-1e3, 0.0, 35.0] {
                let r = k.friction(x, v, applied);
                assert!(!r.stuck);
                assert!((r.force - want).abs() < 1e-12);
            }
        }
    }
    // The same push sticks where F_s is high and slips where it is low.
    assert!(k.friction(0.0, 0.0, 35.0).stuck);
    assert!(!k.friction(0.25, 0.0, 35.0).stuck);
}

#[test]
fn karnopp_nan_and_infinities() {
    let k = karnopp();
    for (x, v, f) in [
        (f64::NAN, 0.0, 1.0),
        (0.1, f64::NAN, 1.0),
        (0.1, 0.0, f64::NAN),
    ] {
        let r = k.friction(x, v, f);
        assert!(r.force.is_nan());
        assert!(!r.stuck);
    }
    let r = k.friction(0.1, 0.0, f64::INFINITY);
    assert_eq!(r.force, k.static_level(0.1));
    assert!(!r.stuck);
    assert_eq!(k.friction(0.1, f64::INFINITY, 0.0).force, f64::MAX);
    assert_eq!(k.friction(0.1, f64::NEG_INFINITY, 0.0).force, -f64::MAX);
    assert_eq!(k.friction(f64::INFINITY, 0.0, 1.0).force, 1.0);
    let dry = Karnopp::new(KarnoppConfig {
        viscous: 0.0,
        ..karnopp_config()
    })
    .unwrap();
    assert_eq!(dry.friction(0.0, f64::INFINITY, 0.0).force, 25.0);
    // settle
    assert!(k.settle(0.1, 0.1, f64::NAN, 0.0).is_nan());
    assert_eq!(k.settle(f64::NAN, 0.1, 5e-5, 0.0), 5e-5);
    assert_eq!(k.settle(0.1, 0.1, 5e-5, f64::NAN), 5e-5);
    assert_eq!(k.settle(0.1, f64::NAN, 0.05, 0.0), 0.05);
}

#[test]
fn settle_zeroes_the_velocity_only_when_the_piston_must_stick() {
    let k = karnopp();
    // In the deadband with a sub-static force: stuck.
    assert_eq!(k.settle(0.1, 0.01, 5e-5, 10.0), 0.0);
    assert_eq!(k.settle(0.1, 0.0, 0.0, -30.0), 0.0);
    // Crossed zero during the step (jumped over the deadband): stuck.
    assert_eq!(k.settle(0.1, 0.003, -0.004, 10.0), 0.0);
    // Crossed zero but the force exceeds F_s: keeps moving.
    assert_eq!(k.settle(0.25, 0.003, -0.004, -31.0), -0.004);
    // Breaking free from rest (v_prev = 0 is no crossing).
    assert_eq!(k.settle(0.25, 0.0, 5e-5, 31.0), 5e-5);
    assert_eq!(k.settle(0.25, 0.0, 0.01, 10.0), 0.01);
    // Sliding outside the band, same sign: untouched.
    assert_eq!(k.settle(0.1, 0.02, 0.019, 0.0), 0.019);
}

fn karnopp_config_strategy() -> impl Strategy<Value = KarnoppConfig<f64, 2>> {
    (
        1e-6f64..1e-2,
        0.0f64..500.0,
        (0.0f64..100.0, 0.0f64..100.0, 0.0f64..50.0, 0.0f64..50.0),
        -1.0f64..1.0,
        0.0f64..1.0,
    )
        .prop_map(
            |(deadband, viscous, (c0, c1, e0, e1), x0, len)| KarnoppConfig {
                deadband,
                viscous,
                static_levels: [(x0, c0 + e0), (x0 + len, c1 + e1)],
                coulomb_levels: [(x0, c0), (x0 + len, c1)],
            },
        )
}

proptest! {
    #[test]
    fn karnopp_is_odd_and_finite_for_all_finite_inputs(
        c in karnopp_config_strategy(),
        x in finite_f64(),
        v in finite_f64(),
        applied in finite_f64(),
    ) {
        let k = Karnopp::new(c).unwrap();
        let r = k.friction(x, v, applied);
        let m = k.friction(x, -v, -applied);
        prop_assert!(r.force.is_finite());
        prop_assert_eq!(m.force, -r.force);
        prop_assert_eq!(m.stuck, r.stuck);
        // Never more than the static level in the stick zone.
        if v.abs() <= c.deadband {
            prop_assert!(r.force.abs() <= k.static_level(x));
        } else {
            prop_assert!(r.force == 0.0 || r.force.signum() == v.signum());
        }
        if r.stuck {
            prop_assert_eq!(r.force, applied);
        }
    }

    #[test]
    fn karnopp_in_step_is_odd_and_finite(
        c in karnopp_config_strategy(),
        x in finite_f64(),
        v in finite_f64(),
        applied in finite_f64(),
        v_start in finite_f64(),
    ) {
        let k = Karnopp::new(c).unwrap();
        let r = k.friction_in_step(x, v, applied, v_start);
        let m = k.friction_in_step(x, -v, -applied, -v_start);
        prop_assert!(r.force.is_finite());
        prop_assert_eq!(m.force, -r.force);
        prop_assert_eq!(m.stuck, r.stuck);
        let s = k.settle(x, v_start, v, applied);
        prop_assert!(s == 0.0 || s == v);
        prop_assert_eq!(k.settle(x, -v_start, -v, -applied), -s);
    }
}

/// Explicit Euler with a friction law and `settle` after every step
/// (for Euler the single stage is the step start, so the locked and the
/// instantaneous law coincide).
struct Sim {
    x: f64,
    v: f64,
}

impl Sim {
    fn step<F: FrictionModel<f64>>(
        &mut self,
        piston: &Piston<f64>,
        fr: &F,
        push: f64,
        h: f64,
    ) -> Motion<f64> {
        // Chamber pressures equal: the push is the external (negative) load.
        let m = piston.motion(fr, self.x, self.v, P_ATM, P_ATM, -push);
        let v_new = self.v + h * m.acceleration;
        self.x += h * self.v;
        let applied_end = piston.applied_force(P_ATM, P_ATM, -push);
        self.v = fr.settle(self.x, self.v, v_new, applied_end);
        m
    }
}

#[test]
fn euler_integration_sticks_below_the_static_force_and_breaks_free_above() {
    let k = karnopp();
    let piston = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, 0.0)).unwrap();
    let h = 1e-3;
    // At x = 0 the static level is 40 N.
    let mut s = Sim { x: 0.0, v: 0.0 };
    // Ramp the push from 0 to 39.9 N over 2 s: stays stuck, exactly still.
    for i in 0..2000 {
        let push = 39.9 * i as f64 / 1999.0;
        let m = s.step(&piston, &k, push, h);
        assert!(m.stuck, "step {i}");
        assert_eq!(m.friction, push);
        assert_eq!(m.acceleration, 0.0);
    }
    assert_eq!((s.x, s.v), (0.0, 0.0));
    // Pull the other way below the level: still stuck.
    for _ in 0..500 {
        assert!(s.step(&piston, &k, -39.0, h).stuck);
    }
    assert_eq!((s.x, s.v), (0.0, 0.0));
    // 41 N > F_s: breaks free at once and slides; after 25 time
    // constants M / K_f it runs at the terminal velocity
    // (41 - F_c(x)) / K_f of the slip law.
    let m = s.step(&piston, &k, 41.0, h);
    assert!(!m.stuck && m.friction == 40.0 && s.v > 0.0);
    for _ in 0..999 {
        s.step(&piston, &k, 41.0, h);
    }
    let v_term = (41.0 - k.coulomb_level(s.x)) / 50.0;
    assert!(
        (s.v - v_term).abs() < 0.02 * v_term,
        "sliding at {} vs {v_term}",
        s.v
    );
    assert!(s.x > 0.2, "moved to {}", s.x);
    // Drop the push to 10 N (< F_c): it decelerates at about 7.5 m/s^2,
    // i.e. ~7.5e-3 m/s per step, 75 times the deadband, and must still
    // stop and stay stopped without chatter.
    let mut stopped_at = None;
    for i in 0..3000 {
        let m = s.step(&piston, &k, 10.0, h);
        if stopped_at.is_none() && s.v == 0.0 {
            stopped_at = Some(i);
        }
        if let Some(i0) = stopped_at {
            if i > i0 {
                assert!(m.stuck, "step {i}");
                assert_eq!(m.friction, 10.0);
                assert_eq!(s.v, 0.0);
            }
        }
    }
    assert!(stopped_at.is_some());
    let x_stop = s.x;
    for _ in 0..1000 {
        s.step(&piston, &k, 10.0, h);
    }
    assert_eq!(s.x, x_stop);
}

/// One RK4 step of (x, v) on a vertical axis (M = 2 kg) with chamber
/// pressures `P_ATM + dp` / `P_ATM`; `locked` applies the module's
/// protocol (mode locked to the start velocity), otherwise every stage
/// uses the instantaneous law. `settle` follows the step in both cases.
fn rk4_vertical(k: &Karnopp<f64, 3>, locked: bool, x: f64, v: f64, dp: f64) -> (f64, f64) {
    let piston = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, G)).unwrap();
    let h = 5e-4;
    let pa = P_ATM + dp;
    let fr = k.in_step(v);
    let acc = |x: f64, vs: f64| {
        if locked {
            piston.motion(&fr, x, vs, pa, P_ATM, 0.0).acceleration
        } else {
            piston.motion(k, x, vs, pa, P_ATM, 0.0).acceleration
        }
    };
    let (k1x, k1v) = (v, acc(x, v));
    let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
    let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
    let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
    let x1 = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
    let v1 = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    let applied = piston.applied_force(pa, P_ATM, 0.0);
    (x1, fr.settle(x1, v, v1, applied))
}

#[test]
fn rk4_integration_with_position_dependent_levels() {
    // Vertical axis: weight 2 kg * g plus a push; the piston is held
    // where F_s is high (x = 0, 40 N) and slips where it is low
    // (x = 0.25, 30 N).
    let k = karnopp();
    let weight = 2.0 * G;
    let rk4 = |x: f64, v: f64, dp: f64| rk4_vertical(&k, true, x, v, dp);
    // Net upward force 35 N: held at x = 0 (F_s = 40) ...
    let dp = (35.0 + weight) / 4.909e-4;
    let (mut x, mut v) = (0.0, 0.0);
    for _ in 0..4000 {
        (x, v) = rk4(x, v, dp);
    }
    assert_eq!((x, v), (0.0, 0.0));
    // ... but slips at x = 0.25 (F_s = 30) and slides up towards
    // v = (35 - F_c(x)) / K_f (35 N > F_c, so it does not stop where
    // F_s rises again).
    let (mut x, mut v) = (0.25, 0.0);
    for _ in 0..400 {
        (x, v) = rk4(x, v, dp);
    }
    assert!(x > 0.25 && v > 0.1, "x {x} v {v}");
    let v_term = (35.0 - k.coulomb_level(x)) / 50.0;
    assert!((v - v_term).abs() < 0.02 * v_term, "v {v} vs {v_term}");
    // Remove the extra push (net force 0 against gravity, |0| < F_s):
    // it stops and stays.
    let dp0 = weight / 4.909e-4;
    for _ in 0..2000 {
        (x, v) = rk4(x, v, dp0);
    }
    assert_eq!(v, 0.0);
    let x_stop = x;
    for _ in 0..2000 {
        (x, v) = rk4(x, v, dp0);
    }
    assert_eq!((x, v), (x_stop, 0.0));
    // No pressure at all: gravity (19.6 N) < F_s, it hangs there.
    for _ in 0..2000 {
        (x, v) = rk4(x, v, 0.0);
    }
    assert_eq!((x, v), (x_stop, 0.0));
}

#[test]
fn rk4_without_the_step_lock_creeps_at_a_spurious_velocity() {
    // Sliding up with no net push (|applied| = 0 < F_s): it must stop.
    // With the instantaneous law the RK4 stages straddle v = 0 and
    // average the forward and backward Coulomb forces to about zero, so
    // every step leaves v at a spurious 9.8e-4 m/s, outside the deadband
    // and without a sign change, so `settle` cannot catch it; the locked
    // law stops it.
    let k = karnopp();
    let dp0 = 2.0 * G / 4.909e-4;
    let (mut xl, mut vl) = (0.3, 0.2);
    let (mut xu, mut vu) = (0.3, 0.2);
    for _ in 0..2000 {
        (xl, vl) = rk4_vertical(&k, true, xl, vl, dp0);
        (xu, vu) = rk4_vertical(&k, false, xu, vu, dp0);
    }
    assert_eq!(vl, 0.0);
    assert!(vu.abs() > 5.0 * 1e-4, "unlocked v {vu}");
    let (xl0, xu0) = (xl, xu);
    for _ in 0..2000 {
        (xl, vl) = rk4_vertical(&k, true, xl, vl, dp0);
        (xu, vu) = rk4_vertical(&k, false, xu, vu, dp0);
    }
    assert_eq!((xl, vl), (xl0, 0.0));
    // The unlocked velocity state never settles (the stage average
    // leaves the position nearly still, but the false v would feed
    // V' = A v into the chamber pressure rates).
    assert!(vu.abs() > 5.0 * 1e-4, "unlocked v {vu}");
    assert!((xu - xu0).abs() < 1e-6, "unlocked drift {}", xu - xu0);
}

#[test]
fn in_step_locks_the_zone_and_the_coulomb_sign() {
    let k = karnopp();
    // Started at rest: stage velocities outside the band still use the
    // force balance.
    let r = k.friction_in_step(0.1, 0.01, 20.0, 0.0);
    assert!(r.stuck && r.force == 20.0);
    let r = k.friction_in_step(0.1, 0.01, 50.0, 0.0);
    assert!(!r.stuck && r.force == k.static_level(0.1));
    // Started sliding forward: a stage at negative velocity keeps the
    // forward Coulomb force; the viscous term uses the stage velocity.
    let r = k.friction_in_step(0.1, -0.002, 0.0, 0.01);
    assert!(!r.stuck);
    assert!((r.force - (25.0 + 50.0 * -0.002)).abs() < 1e-12);
    // The wrapper and the plain law agree when v == v_start.
    for (x, v, f) in [(0.1, 0.0, 10.0), (0.3, 0.2, -5.0), (0.4, -1e-5, 60.0)] {
        assert_eq!(k.in_step(v).friction(x, v, f), k.friction(x, v, f));
        assert_eq!(
            FrictionModel::friction(&k.in_step(v), x, v, f),
            k.friction(x, v, f)
        );
    }
    assert_eq!(k.in_step(0.1).settle(0.1, 0.1, -0.01, 5.0), 0.0);
    let r = k.friction_in_step(0.1, 0.0, 1.0, f64::NAN);
    assert!(r.force.is_nan() && !r.stuck);
    // Stribeck ignores the lock.
    let s = stribeck();
    assert_eq!(
        s.friction_in_step(0.0, 0.05, 0.0, -1.0).force,
        s.force(0.05)
    );
}

/// Explicit Euler without `settle`; returns (final v, friction sign
/// flips, |v| over the last 1000 steps).
fn euler_without_settle(deadband: f64) -> (f64, usize, f64) {
    let k = Karnopp::new(KarnoppConfig {
        deadband,
        ..karnopp_config()
    })
    .unwrap();
    let piston = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, 0.0)).unwrap();
    let (mut x, mut v, h) = (0.1, 0.2, 1e-3);
    let (mut flips, mut last, mut late_max) = (0, 0.0f64, 0.0f64);
    for i in 0..5000 {
        let m = piston.motion(&k, x, v, P_ATM, P_ATM, -10.0);
        if m.friction * last < 0.0 {
            flips += 1;
        }
        last = m.friction;
        x += h * v;
        v += h * m.acceleration;
        if i >= 4000 {
            late_max = late_max.max(v.abs());
        }
    }
    (v, flips, late_max)
}

#[test]
fn deadband_alone_holds_when_it_exceeds_the_step_change_and_chatters_otherwise() {
    // Decelerating under 10 N < F_c the velocity changes by about
    // 1.3e-2 m/s per Euler step. Classic Karnopp: with a deadband wider
    // than half that change the piston that enters the band stays in it
    // (net force zero), with no sign chatter, only a constant residual
    // creep |v| <= dv (which `settle` removes).
    let (v, flips, late) = euler_without_settle(0.01);
    assert_eq!(flips, 0);
    assert!(
        v.abs() <= 0.01 && late == v.abs(),
        "residual {v}, late {late}"
    );
    // A narrow deadband without `settle` is jumped across: the friction
    // flips sign back and forth (20 flips measured) until the velocity
    // happens to land in the band (the chatter `settle` prevents; the
    // Euler test above has none).
    let (_, flips, _) = euler_without_settle(1e-4);
    assert!(flips >= 10, "flips {flips}");
}

#[test]
fn piston_config_names_the_field() {
    let ok = PistonConfig::<f64>::rodless(4.909e-4, 2.0, G);
    refusals! { ok, |c| (|c, field, kind| assert_eq!(Piston::new(c), Err(err(field, kind))));
        c.area_a = 0.0 => "area_a", ErrorKind::NotPositive;
        c.area_b = -1.0 => "area_b", ErrorKind::NotPositive;
        c.mass = 0.0 => "mass", ErrorKind::NotPositive;
        c.p_atm = -1.0 => "p_atm", ErrorKind::Negative;
        c.gravity = f64::NAN => "gravity", ErrorKind::NotFinite;
    }
}

#[test]
fn net_force_follows_sync_paper_eq_1() {
    // Unequal areas to exercise the atmospheric term.
    let piston = Piston::new(PistonConfig {
        area_a: 4.909e-4,
        area_b: 4.1e-4,
        mass: 2.5,
        p_atm: P_ATM,
        gravity: 0.0,
    })
    .unwrap();
    let s = stribeck();
    for (pa, pb, v, fw) in [
        (5e5, 2e5, 0.1, 0.0),
        (2e5, 4e5, -0.05, 10.0),
        (3e5, 3e5, 0.0, -5.0),
        (P_ATM, P_ATM, 0.5, 0.0),
    ] {
        let force = pa * 4.909e-4 - pb * 4.1e-4 + (4.1e-4 - 4.909e-4) * P_ATM;
        let scale = pa * 4.909e-4 + pb * 4.1e-4;
        assert!((piston.pressure_force(pa, pb) - force).abs() <= 1e-13 * scale);
        let ff = (20.0 + 10.0 * (-(v / 0.01f64).powi(2)).exp()) * (v / 1e-3f64).tanh() + 50.0 * v;
        let want = (force - ff - fw) / 2.5;
        let m = piston.motion(&s, 0.2, v, pa, pb, fw);
        assert!(
            (m.acceleration - want).abs() <= 1e-12 * (scale / 2.5),
            "{m:?} vs {want}"
        );
        assert_eq!(m.applied, piston.applied_force(pa, pb, fw));
        assert!(!m.stuck);
    }
    // Atmosphere on both sides: no pressure force, even with unequal areas.
    assert_eq!(piston.pressure_force(P_ATM, P_ATM), 0.0);
    assert!(piston.pressure_force(f64::NAN, P_ATM).is_nan());
    assert!(piston
        .motion(&s, 0.0, 0.0, 3e5, f64::NAN, 0.0)
        .acceleration
        .is_nan());
    assert!(piston
        .motion(&s, 0.0, f64::NAN, 3e5, 3e5, 0.0)
        .acceleration
        .is_nan());
    assert!(piston
        .motion(&s, 0.0, 0.0, 3e5, 3e5, f64::NAN)
        .acceleration
        .is_nan());
    assert!(piston.acceleration(f64::NAN, 0.0).is_nan());
}

#[test]
fn vertical_form_of_vert_paper_eq_14_without_sgn_x() {
    let a = 4.909e-4;
    let mass = 3.0;
    let piston = Piston::new(PistonConfig::rodless(a, mass, G)).unwrap();
    let k = karnopp();
    // Slipping states, positions on both sides of x = 0 (the paper's
    // sgn(x) factor would flip the pressure force for x < 0).
    for (x, v, pa, pb) in [
        (0.1, 0.2, 4e5, 2e5),
        (-0.01, 0.2, 4e5, 2e5),
        (0.3, -0.1, 2e5, 3e5),
        (-0.02, -0.1, 2e5, 3e5),
    ] {
        let f_sc = k.coulomb_level(x) * f64::signum(v);
        let want = (a * (pa - pb) - 50.0 * v - f_sc - mass * G) / mass;
        let m = piston.motion(&k, x, v, pa, pb, 0.0);
        assert!(
            (m.acceleration - want).abs() <= 1e-12 * (a * pa / mass),
            "x {x}"
        );
    }
    // Stuck: net force exactly zero.
    let hold = (mass * G + 12.0) / a;
    let m = piston.motion(&k, 0.2, 0.0, P_ATM + hold, P_ATM, 0.0);
    assert!(m.stuck);
    assert_eq!(m.acceleration, 0.0);
    assert!((m.friction - 12.0).abs() < 1e-9);
}

#[test]
fn f32_and_f64_agree_over_the_operating_range() {
    let s64 = stribeck();
    let s32 = Stribeck::new(StribeckConfig::<f32>::reference_cylinder()).unwrap();
    let k64 = karnopp();
    let k32 = Karnopp::new(KarnoppConfig::<f32, 3> {
        deadband: 1e-4,
        viscous: 50.0,
        static_levels: [(0.0, 40.0), (0.25, 30.0), (0.5, 40.0)],
        coulomb_levels: [(0.0, 25.0), (0.1, 25.0), (0.5, 22.0)],
    })
    .unwrap();
    let p64 = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, G)).unwrap();
    let p32 = Piston::new(PistonConfig::<f32>::rodless(4.909e-4, 2.0, G as f32)).unwrap();
    let mut worst = 0.0f64;
    let mut rel = |a: f32, b: f64, scale: f64| {
        worst = worst.max((a as f64 - b).abs() / scale);
    };
    for i in -200..=200 {
        // Velocities from -2 to 2 m/s, dense near zero.
        let u = i as f64 / 200.0;
        let v = 2.0 * u * u * u;
        let f = s64.force(v);
        rel(s32.force(v as f32), f, f.abs().max(1e-3));
        for x in [0.0, 0.1, 0.3, 0.5] {
            for applied in [-50.0, -20.0, 0.0, 15.0, 45.0] {
                let r = k64.friction(x, v, applied);
                let r32 = k32.friction(x as f32, v as f32, applied as f32);
                assert_eq!(r.stuck, r32.stuck);
                rel(r32.force, r.force, r.force.abs().max(1e-3));
            }
            for (pa, pb) in [(6e5, 1.2e5), (3e5, 3e5), (1.5e5, 4e5)] {
                let m = p64.motion(&s64, x, v, pa, pb, 5.0);
                let m32 = p32.motion(&s32, x as f32, v as f32, pa as f32, pb as f32, 5.0);
                // Scale of the terms that cancel: the pressure forces.
                let scale = 4.909e-4 * (pa + pb) / 2.0 / 2.0;
                rel(
                    m32.acceleration,
                    m.acceleration,
                    scale.max(m.acceleration.abs()),
                );
            }
        }
    }
    assert!(worst < 1e-5, "worst relative difference {worst}");
}
