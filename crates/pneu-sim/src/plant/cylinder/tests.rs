use super::*;
use crate::rk4::Rk4Config;
use pneu_core::consts::{G, R_AIR};
use pneu_testkit::Lcg64;

fn rk(rate: f64, substeps: u32) -> Rk4 {
    Rk4::new(Rk4Config {
        control_rate_hz: rate,
        substeps,
    })
    .unwrap()
}

/// Runs `ticks` control periods with the commands `u` held over each;
/// calls `each(state)` after every period.
fn hold(
    plant: &mut CylinderPlant,
    r: &Rk4,
    ticks: u64,
    u: &[f64],
    mut each: impl FnMut(&[f64; STATES]),
) {
    for k in 0..ticks {
        plant.advance(r, r.tick_time(k), u).unwrap();
        each(plant.state());
    }
}

/// A seeded sequence in [0, 1).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut rng = Lcg64::mmix(seed);
    move || rng.next_f64()
}

/// The convergence setup: separate valves at constant partial openings
/// (a charging, b exhausting), Stribeck friction, the piston already
/// moving at 0.2 m/s in mid-stroke; every flow stays subsonic and away
/// from the laminar region (checked), so the right-hand side is smooth
/// along the trajectory.
fn smooth_run(substeps: u32) -> [f64; STATES] {
    let mut cfg = CylinderPlantConfig::dgpil_25_500();
    cfg.initial = InitialState {
        x: 0.2,
        v: 0.2,
        p_a: 3.5e5,
        p_b: 2.0e5,
    };
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let (ps, pe) = (cfg.supply_abs_pa(), cfg.p_atm);
    let b = cfg.valve.b;
    let r = rk(1000.0, substeps);
    hold(&mut p, &r, 40, &[7.0, 3.0], |s| {
        // Subsonic, not laminar, piston moving forward, in mid-stroke.
        for ratio in [s[PA] / ps, pe / s[PB]] {
            assert!(ratio > b + 0.02 && ratio < 0.99, "ratio {ratio}");
        }
        // The closed (leaking) edges stay choked.
        assert!(pe / s[PA] < b && s[PB] / ps < b);
        assert!(s[V] > 0.05 && s[X] > 0.1 && s[X] < 0.4);
    });
    *p.state()
}

#[test]
fn rk4_converges_at_fourth_order_on_a_smooth_trajectory() {
    let fine = smooth_run(256);
    let errs: Vec<[f64; 3]> = [1, 2, 4]
        .iter()
        .map(|&n| {
            let s = smooth_run(n);
            [
                (s[X] - fine[X]).abs(),
                (s[PA] - fine[PA]).abs(),
                (s[PB] - fine[PB]).abs(),
            ]
        })
        .collect();
    // Measured (h = 1e-3, 5e-4, 2.5e-4 s against h = 3.9e-6 s): x errors
    // 8.3e-9, 4.7e-10, 2.7e-11 m; p_a errors 2.5e-2, 1.4e-3, 8.3e-5 Pa;
    // ratios 17.9 then 16.9 for every component.
    for c in 0..3 {
        for w in errs.windows(2) {
            let ratio = w[0][c] / w[1][c];
            assert!(
                (12.0..=20.0).contains(&ratio),
                "component {c}: ratio {ratio}, errors {errs:?}"
            );
        }
    }
}

fn sealed(mut cfg: CylinderPlantConfig) -> CylinderPlantConfig {
    cfg.valve.leak_conductance_l_per_s_bar = 0.0;
    cfg
}

/// Neutral commands for either topology.
fn neutral(cfg: &CylinderPlantConfig) -> Vec<f64> {
    vec![cfg.valve.u_neutral; 2]
}

#[test]
fn closed_valves_conserve_the_chamber_air_mass_over_a_motion() {
    // Isothermal chambers: the air mass is p V / (R T) per chamber, and
    // with the valves closed (neutral, no leakage) nothing enters or
    // leaves while the piston oscillates on its two air springs.
    let mut cfg = sealed(CylinderPlantConfig::dgpil_25_500());
    cfg.chamber = ChamberParams::ISOTHERMAL;
    // Little friction, so that the air springs swing the piston far.
    cfg.friction = FrictionParams::Stribeck(StribeckParams {
        f_d: 2.0,
        f_s: 3.0,
        v_s: 0.01,
        eta: 1e-3,
        f_v: 1.0,
    });
    cfg.initial = InitialState {
        x: 0.25,
        v: 2.0,
        p_a: 3.0e5,
        p_b: 3.0e5,
    };
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let geometry = *p.model().geometry.config();
    let rt = R_AIR * cfg.temperature;
    let mass = |s: &[f64; STATES]| {
        let va = geometry.area * (s[X] + geometry.dead_length);
        let vb = geometry.area * (geometry.stroke - s[X] + geometry.dead_length);
        (s[PA] * va + s[PB] * vb) / rt
    };
    let m0 = mass(p.state());
    let r = rk(1000.0, 10);
    let (mut worst, mut x_min, mut x_max) = (0.0f64, f64::MAX, f64::MIN);
    let c = neutral(&cfg);
    hold(&mut p, &r, 1000, &c, |s| {
        worst = worst.max((mass(s) - m0).abs() / m0);
        x_min = x_min.min(s[X]);
        x_max = x_max.max(s[X]);
        assert_eq!(s[M_SUPPLY], 0.0, "nothing drawn from the supply");
    });
    // It moved: an oscillation of several cm around the middle.
    assert!(x_max - x_min > 0.05, "{x_min} {x_max}");
    // Measured: 8.6e-14 over a swing from x = 0.18 to 0.33 m.
    assert!(worst < 1e-12, "relative mass drift {worst}");
    // Polytropic chambers (SYNC, alpha = 1.2): with no flow
    // p V^alpha is the invariant of each chamber instead.
    cfg.chamber = ChamberParams::SYNC_PAPER;
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let alpha = cfg.chamber.alpha;
    let inv = |s: &[f64; STATES]| {
        let va = geometry.area * (s[X] + geometry.dead_length);
        let vb = geometry.area * (geometry.stroke - s[X] + geometry.dead_length);
        [s[PA] * va.powf(alpha), s[PB] * vb.powf(alpha)]
    };
    let i0 = inv(p.state());
    let mut worst = 0.0f64;
    hold(&mut p, &r, 1000, &c, |s| {
        let i = inv(s);
        for c in 0..2 {
            worst = worst.max((i[c] - i0[c]).abs() / i0[c]);
        }
    });
    // Measured: 1.6e-13 (RK4 keeps the nonlinear invariant to O(h^4)).
    assert!(worst < 1e-9, "relative drift of p V^alpha {worst}");
}

#[test]
fn supply_air_mass_equals_the_mass_the_chambers_gain() {
    // Isothermal, sealed: chamber a charges through valve a (its exhaust
    // edge closed, no leakage), chamber b is sealed, so the mass drawn
    // from the supply is the mass gained in a.
    let mut cfg = sealed(CylinderPlantConfig::dgpil_25_500());
    cfg.chamber = ChamberParams::ISOTHERMAL;
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let geometry = *p.model().geometry.config();
    let rt = R_AIR * cfg.temperature;
    let m_a = |s: &[f64; STATES]| s[PA] * geometry.area * (s[X] + geometry.dead_length) / rt;
    let m0 = m_a(p.state());
    let r = rk(1000.0, 10);
    let mut worst = 0.0f64;
    hold(&mut p, &r, 300, &[7.5, 5.0], |s| {
        let gained = m_a(s) - m0;
        worst = worst.max((s[M_SUPPLY] - gained).abs());
    });
    let s = *p.state();
    assert!(s[M_SUPPLY] > 1e-4, "it charged: {} kg", s[M_SUPPLY]);
    assert!(s[X] > 0.15, "and pushed the piston: x = {}", s[X]);
    // Measured: 1.8e-16 kg against 8.4e-4 kg drawn.
    assert!(worst < 1e-12 * s[M_SUPPLY].max(1e-3), "{worst}");
}

/// A config whose piston cannot move (static friction far above any
/// pressure force).
fn held(mut cfg: CylinderPlantConfig) -> CylinderPlantConfig {
    cfg.friction = FrictionParams::Karnopp(KarnoppParams {
        deadband: 1e-4,
        viscous: 0.0,
        static_levels: vec![(0.0, 1e4)],
        coulomb_levels: vec![(0.0, 1e4)],
    });
    cfg
}

/// Random full-range commands held 20 ms each, observed after every RK4
/// step (10 kHz, one substep per period); returns the largest excursion
/// above the supply and below the exhaust, relative to each.
fn band(cfg: &CylinderPlantConfig, steps_per_100us: u32) -> (f64, f64, f64, f64) {
    let mut p = CylinderPlant::new(cfg).unwrap();
    let (ps, pe) = (cfg.supply_abs_pa(), cfg.p_atm);
    let n = u64::from(steps_per_100us);
    let r = rk(10_000.0 * n as f64, 1);
    let mut next = lcg(7);
    let mut c = neutral(cfg);
    let (mut above, mut below) = (f64::MIN, f64::MIN);
    let (mut x_min, mut x_max) = (f64::MAX, f64::MIN);
    for k in 0..40_000 * n {
        if k % (200 * n) == 0 {
            c = vec![10.0 * (next() > 0.5) as u8 as f64, 10.0 * next()];
        }
        p.advance(&r, r.tick_time(k), &c).unwrap();
        let s = p.state();
        for q in [s[PA], s[PB]] {
            assert!(q.is_finite());
            above = above.max((q - ps) / ps);
            below = below.max((pe - q) / pe);
        }
        x_min = x_min.min(s[X]);
        x_max = x_max.max(s[X]);
    }
    (above, below, x_min, x_max)
}

#[test]
fn pressures_stay_between_exhaust_and_supply_under_aggressive_commands() {
    // Piston held: only the valves act, and the bidirectional ISO 6358
    // edges keep every pressure between exhaust and supply up to the
    // integration error.
    for cfg in [
        CylinderPlantConfig::dgpil_25_500(),
        CylinderPlantConfig::dgc_25_500_vertical(),
    ] {
        let (above, below, x_min, x_max) = band(&held(cfg), 1);
        assert_eq!(x_min, x_max, "held");
        // Measured: the pressures approach the band's ends without
        // crossing them (closest: 2.7e-4 of the supply below it, 3.2e-3
        // of the exhaust above it).
        assert!(above <= 1e-9 && below <= 1e-9, "{above} {below}");
    }
    // Moving piston: volume work can compress a chamber above the supply
    // (an air cushion as the piston runs into a chamber that is being
    // charged or closes on its end) or expand one below the exhaust, as
    // in a real cylinder. That excursion is physics, not integration
    // error: it is the same at a 4x smaller step, and it stays small.
    for cfg in [
        CylinderPlantConfig::dgpil_25_500(),
        CylinderPlantConfig::dgc_25_500_vertical(),
    ] {
        let (above, below, x_min, x_max) = band(&cfg, 1);
        let (above4, below4, _, _) = band(&cfg, 4);
        assert!(x_max - x_min > 0.05, "it moved: {x_min}..{x_max}");
        assert!(
            (above - above4).abs() < 0.05 * above.abs().max(1e-3),
            "{above} {above4}"
        );
        assert!(
            (below - below4).abs() < 0.05 * below.abs().max(1e-3),
            "{below} {below4}"
        );
        // Measured: 6.9 % above the supply and 1.7e-5 below the exhaust
        // (SYNC plant), 2.8 % above and never below (VERT); at
        // the 4x smaller step 6.9 % and 2.8 % again.
        assert!(above < 0.1 && below < 0.01, "{above} {below}");
    }
}

#[test]
fn end_stops_hold_at_full_command_without_blowing_up() {
    let r = rk(1000.0, 10);
    for cfg in [
        CylinderPlantConfig::dgpil_25_500(),
        CylinderPlantConfig::dgc_25_500_vertical(),
    ] {
        let l = cfg.stroke;
        let five_three = cfg.valve.topology == ValveTopology::FiveThree;
        let (up, down) = if five_three {
            (vec![10.0], vec![0.0])
        } else {
            (vec![10.0, 0.0], vec![0.0, 10.0])
        };
        let mut p = CylinderPlant::new(&cfg).unwrap();
        let mut at_end = 0;
        hold(&mut p, &r, 2000, &up, |s| {
            assert!(s.iter().all(|v| v.is_finite()));
            assert!((0.0..=l).contains(&s[X]), "x = {}", s[X]);
            if s[X] == l {
                assert_eq!(s[V], 0.0, "resting on the end");
                at_end += 1;
            }
        });
        // It reached the end within 1 s and stayed there.
        assert!(at_end > 1000, "{at_end}");
        assert_eq!(p.state()[X], l);
        let mut at_start = 0;
        hold(&mut p, &r, 2000, &down, |s| {
            assert!(s.iter().all(|v| v.is_finite()));
            assert!((0.0..=l).contains(&s[X]));
            if s[X] == 0.0 {
                assert_eq!(s[V], 0.0);
                at_start += 1;
            }
        });
        assert!(at_start > 1000, "{at_start}");
        // Pushed against the end by the full pressure difference.
        let s = p.state();
        let ps = cfg.supply_abs_pa();
        assert!(s[PB] > 0.95 * ps && s[PA] < 1.05 * cfg.p_atm, "{s:?}");
    }
}

#[test]
fn karnopp_friction_holds_the_vertical_piston_under_rk4() {
    // VERT's vertical axis, valves sealed at neutral: the pressures
    // carry the weight and static friction holds the rest, so the piston
    // must stay exactly where it is, at exactly zero velocity.
    let cfg = sealed(CylinderPlantConfig::dgc_25_500_vertical());
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let r = rk(1000.0, 10);
    let x0 = p.state()[X];
    let c = neutral(&cfg);
    hold(&mut p, &r, 1000, &c, |s| {
        assert_eq!((s[X], s[V]), (x0, 0.0));
    });
    // A load just below the static level at x0 (39.2 N at x = 0.1:
    // 42 - 7 * 0.1 / 0.25): still held.
    let f_s = 42.0 - 7.0 * x0 / 0.25;
    p.model.set_boundary(cfg.supply_abs_pa(), f_s - 0.5);
    hold(&mut p, &r, 500, &c, |s| {
        assert_eq!((s[X], s[V]), (x0, 0.0));
    });
    // Just above it: it breaks free and slides down.
    p.model.set_boundary(cfg.supply_abs_pa(), f_s + 0.5);
    hold(&mut p, &r, 200, &c, |_| {});
    assert!(p.state()[X] < x0 - 1e-3, "{:?}", p.state());
    // Weight alone (24.5 N) is below the static level everywhere: with
    // both chambers vented the piston still hangs where it stopped,
    // after the sliding has been stopped by the Coulomb friction.
    let mut cfg = sealed(CylinderPlantConfig::dgc_25_500_vertical());
    cfg.initial.p_a = cfg.p_atm;
    cfg.initial.p_b = cfg.p_atm;
    let mut p = CylinderPlant::new(&cfg).unwrap();
    hold(&mut p, &r, 300, &c, |s| {
        assert_eq!(s[V], 0.0);
        assert_eq!(s[X], x0);
    });
}

#[test]
fn nan_commands_close_the_valves_and_nan_states_are_reported() {
    let cfg = CylinderPlantConfig::dgpil_25_500();
    let mut p = CylinderPlant::new(&cfg).unwrap();
    let mut q = CylinderPlant::new(&cfg).unwrap();
    let r = rk(1000.0, 10);
    for k in 0..50 {
        p.advance(&r, r.tick_time(k), &[f64::NAN, f64::NAN])
            .unwrap();
        q.advance(&r, r.tick_time(k), &[5.0, 5.0]).unwrap();
    }
    assert_eq!(p.state(), q.state(), "NaN is the neutral command");
    // Too few commands: the missing ones are NaN, i.e. neutral.
    let mut s = CylinderPlant::new(&cfg).unwrap();
    for k in 0..50 {
        s.advance(&r, r.tick_time(k), &[]).unwrap();
    }
    assert_eq!(s.state(), q.state());
    // A NaN supply makes the state non-finite: the integrator says so.
    p.model.set_boundary(f64::NAN, 0.0);
    let e = p.advance(&r, 0.05, &[7.0, 3.0]).unwrap_err();
    assert!(e.component < STATES);
    assert!(
        p.state().iter().all(|v| v.is_finite()),
        "last finite state kept"
    );
}

#[test]
fn presets_are_inside_design_ranges_and_round_trip_through_toml() {
    let h = CylinderPlantConfig::dgpil_25_500();
    let v = CylinderPlantConfig::dgc_25_500_vertical();
    for c in [&h, &v] {
        c.validate().unwrap();
        assert!((c.area - 4.909e-4).abs() < 1e-12 && c.stroke == 0.5);
        assert!((0.005..=0.020).contains(&c.dead_length));
        assert!((1.5..=3.0).contains(&c.mass));
        assert_eq!(c.supply_gauge_pa, 5.0e5, "0.5 MPa gauge in both papers");
        // Round trip through the TOML of a [plant] section.
        let text = toml::to_string(c).unwrap();
        let back: CylinderPlantConfig =
            crate::config::deserialize(toml::from_str(&text).unwrap()).unwrap();
        assert_eq!(&back, c, "{text}");
    }
    let FrictionParams::Stribeck(s) = h.friction else {
        panic!("SYNC uses Stribeck")
    };
    assert!((20.0..=40.0).contains(&s.f_d));
    assert!((1.3..=1.8).contains(&(s.f_s / s.f_d)));
    assert!((0.01..=0.02).contains(&s.v_s));
    assert!((20.0..=100.0).contains(&s.f_v));
    assert_eq!(h.valve.topology, ValveTopology::Separate);
    assert!((2.5..=3.0).contains(&h.valve.conductance_l_per_s_bar));
    assert!((0.3..=0.45).contains(&h.valve.b));
    let FrictionParams::Karnopp(k) = &v.friction else {
        panic!("VERT uses Karnopp")
    };
    for (&(xs, fs), &(xc, fc)) in k.static_levels.iter().zip(&k.coulomb_levels) {
        assert_eq!(xs, xc);
        assert!((20.0..=40.0).contains(&fc));
        assert!((1.3..=1.8).contains(&(fs / fc)), "{fs} {fc}");
    }
    assert!((20.0..=100.0).contains(&k.viscous));
    assert_eq!(v.valve.topology, ValveTopology::FiveThree);
    assert!((v.valve.conductance_l_per_s_bar - 0.4).abs() < 1e-12);
    assert_eq!(v.gravity, G);
    // The vertical preset's pressures carry the weight.
    let lift = v.area * (v.initial.p_a - v.initial.p_b);
    assert!((lift - v.mass * G).abs() < 1e-9);
}

#[test]
fn validation_names_the_key_and_the_range() {
    let ok = CylinderPlantConfig::dgpil_25_500();
    let err = |f: &dyn Fn(&mut CylinderPlantConfig)| {
        let mut c = ok.clone();
        f(&mut c);
        c.validate().unwrap_err()
    };
    let e = err(&|c| c.mass = 0.0);
    assert_eq!(
        (e.key.as_str(), e.reason.as_str()),
        ("mass", "must be in (0, 1000], got 0")
    );
    assert_eq!(err(&|c| c.area = f64::NAN).key, "area");
    assert_eq!(err(&|c| c.supply_gauge_pa = -1.0).key, "supply_gauge_pa");
    assert_eq!(
        err(&|c| c.temperature = 500.0).reason,
        "must be in [200, 400], got 500"
    );
    assert_eq!(err(&|c| c.chamber.alpha = 0.9).key, "chamber.alpha");
    assert_eq!(err(&|c| c.valve.b = 1.0).key, "valve.b");
    let e = err(&|c| c.valve.laminar_ratio = 0.2);
    assert_eq!(e.key, "valve.laminar_ratio");
    assert!(e.reason.contains("or exactly 1"), "{e}");
    assert_eq!(err(&|c| c.valve.u_neutral = 10.0).key, "valve.u_neutral");
    assert_eq!(err(&|c| c.valve.u_max = -1.0).key, "valve.u_max");
    assert_eq!(
        err(&|c| c.valve.leak_conductance_l_per_s_bar = 3.0).key,
        "valve.leak_conductance_l_per_s_bar"
    );
    let e = err(&|c| c.initial.p_a = 1e6);
    assert_eq!(e.key, "initial.p_a");
    assert!(
        e.reason.contains("between the exhaust and the supply"),
        "{e}"
    );
    assert_eq!(
        err(&|c| c.initial.x = 0.6).reason,
        "must be in [0, 0.5], got 0.6"
    );
    let e = err(&|c| {
        c.friction = FrictionParams::Stribeck(StribeckParams {
            f_d: 30.0,
            f_s: 20.0,
            v_s: 0.01,
            eta: 1e-3,
            f_v: 50.0,
        })
    });
    assert_eq!(
        (e.key.as_str(), e.reason.as_str()),
        ("friction.f_s", "must be in [30, 10000], got 20")
    );
    let karnopp = |s: Vec<(f64, f64)>, c: Vec<(f64, f64)>| {
        move |cfg: &mut CylinderPlantConfig| {
            cfg.friction = FrictionParams::Karnopp(KarnoppParams {
                deadband: 1e-4,
                viscous: 50.0,
                static_levels: s.clone(),
                coulomb_levels: c.clone(),
            })
        }
    };
    let e = err(&karnopp(vec![(0.0, 30.0)], vec![(0.0, 35.0)]));
    assert_eq!(e.key, "friction.static_levels");
    let e = err(&karnopp(vec![], vec![(0.0, 35.0)]));
    assert_eq!(e.reason, "must have 1 to 8 [x, force] pairs (m, N), got 0");
    let e = err(&karnopp(vec![(0.2, 40.0), (0.1, 40.0)], vec![(0.0, 35.0)]));
    assert_eq!(e.key, "friction.static_levels[1][0]");
    let e = err(&karnopp(vec![(0.0, 40.0)], vec![(0.0, -1.0)]));
    assert_eq!(e.key, "friction.coulomb_levels[0][1]");
    // The spool lag must not be shorter than the RK4 step.
    let p = CylinderPlant::new(&ok).unwrap();
    assert!(p.check_step(1e-4).is_ok());
    let e = p.check_step(1e-2).unwrap_err();
    assert_eq!(e.key, "valve.tau");
    // Unknown keys and wrong types, with their paths.
    let mut t: toml::Table = toml::from_str(&toml::to_string(&ok).unwrap()).unwrap();
    t["friction"]
        .as_table_mut()
        .unwrap()
        .insert("f_x".into(), toml::Value::Float(1.0));
    let e = crate::config::deserialize::<CylinderPlantConfig>(t).unwrap_err();
    assert_eq!(e.key, "friction.f_x");
    let mut t: toml::Table = toml::from_str(&toml::to_string(&ok).unwrap()).unwrap();
    t["valve"]
        .as_table_mut()
        .unwrap()
        .insert("topology".into(), toml::Value::String("four_two".into()));
    let e = crate::config::deserialize::<CylinderPlantConfig>(t).unwrap_err();
    assert_eq!(e.key, "valve.topology");
    assert!(e.reason.contains("unknown variant `four_two`"), "{e}");
}
