//! Reliability properties of the physical models of pneu-core (RELIABILITY.md,
//! "Core"): flow laws, valve maps and their inverses, chambers, friction.
//! Over the whole float domain nothing panics and each function gives what
//! its documentation promises: NaN in gives NaN out (flows, chambers,
//! friction) or the safe value (commands, inverses); physical inputs give
//! finite results with the documented sign; inverse maps always give a
//! finite command inside the valve's range.

mod rel_common;

use pneu_core::chamber::{
    Adiabatic, AdiabaticConfig, Cylinder, CylinderConfig, Polytropic, PolytropicConfig,
};
use pneu_core::flow::{
    Isentropic, IsentropicConfig, Iso6358, Iso6358Config, Orifice, OrificeConfig,
};
use pneu_core::friction::{Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig};
use pneu_core::valve::{
    ChamberValve, DirectionalValve, ProportionalValveConfig, PwmValve, PwmValveConfig,
};
use proptest::prelude::*;
use rel_common::{any_f64, config, inside, wild};

fn pressure() -> BoxedStrategy<f64> {
    wild(0.0, 1.0e6)
}

fn temp() -> BoxedStrategy<f64> {
    wild(200.0, 400.0)
}

fn physical(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite() && *v >= 0.0 && *v <= 1.0e7)
}

/// Karnopp friction with two position levels (static 30-40 N, Coulomb
/// 20-25 N over 0.5 m), deadband 0.1 mm/s, viscous 20 N s/m.
fn karnopp() -> Karnopp<f64, 2> {
    Karnopp::new(KarnoppConfig {
        deadband: 1e-4,
        viscous: 20.0,
        static_levels: [(0.0, 30.0), (0.5, 40.0)],
        coulomb_levels: [(0.0, 20.0), (0.5, 25.0)],
    })
    .unwrap()
}

proptest! {
    #![proptest_config(config("reliability_models", 256))]

    #[test]
    fn flow_laws_nan_in_nan_out_finite_otherwise(
        p1 in pressure(), p2 in pressure(), t in temp(), x in wild(-1e-3, 1e-3),
    ) {
        let iso = Iso6358::new(Iso6358Config::with_conductance_l_per_s_bar(2.6, 0.4)).unwrap();
        let ori = Orifice::new(OrificeConfig::air(1.0e-6, 0.8, 0.3)).unwrap();
        let ise = Isentropic::new(IsentropicConfig::vert_paper(2.0e-3)).unwrap();
        let q = [
            iso.mass_flow_bidir(p1, p2, t),
            ori.mass_flow_bidir(p1, p2, t),
            ise.mass_flow_bidir(x, p1, p2, t),
        ];
        let one = [iso.mass_flow(p1, p2, t), ori.mass_flow(p1, p2, t), ise.mass_flow(x, p1, p2, t)];
        let nan_p = p1.is_nan() || p2.is_nan() || t.is_nan();
        if nan_p {
            prop_assert!(q[..2].iter().all(|v| v.is_nan()), "NaN in, {q:?} out");
        }
        if nan_p || x.is_nan() {
            prop_assert!(q[2].is_nan(), "NaN in, isentropic {} out", q[2]);
        }
        if nan_p || x.is_nan() {
        } else if physical(&[p1, p2, t]) && x.abs() <= 1.0 {
            // (An opening of 1e308 m overflows the product, as documented.)
            for (qb, qo) in q.iter().zip(one) {
                prop_assert!(qb.is_finite() && qo.is_finite(), "{q:?} {one:?}");
                // Flow goes from high to low pressure; one-directional form
                // is never negative.
                prop_assert!(*qb * (p1 - p2) >= 0.0, "sign: {qb} for {p1} -> {p2}");
                prop_assert!(qo >= 0.0);
            }
        }
    }

    /// The documented NaN rule holds at the corner `p1 == p2` too (no
    /// pressure difference, where the law short-cuts to 0).
    #[test]
    fn flow_laws_nan_temperature_at_equal_pressures(p in wild(0.0, 1.0e6), x in wild(0.0, 1e-3)) {
        let iso = Iso6358::new(Iso6358Config::with_conductance_l_per_s_bar(2.6, 0.4)).unwrap();
        let ori = Orifice::new(OrificeConfig::air(1.0e-6, 0.8, 0.3)).unwrap();
        let ise = Isentropic::new(IsentropicConfig::vert_paper(2.0e-3)).unwrap();
        let t = f64::NAN;
        prop_assert!(iso.mass_flow_bidir(p, p, t).is_nan());
        prop_assert!(ori.mass_flow_bidir(p, p, t).is_nan());
        prop_assert!(ise.mass_flow_bidir(x, p, p, t).is_nan());
        prop_assert!(iso.mass_flow(p, p, t).is_nan() && ori.mass_flow(p, p, t).is_nan() && ise.mass_flow(x, p, p, t).is_nan());
    }

    #[test]
    fn proportional_valve_forward_and_inverse(
        u in any_f64(), q in wild(-0.02, 0.02), ps in pressure(), pa in pressure(), pb in pressure(), t in temp(),
    ) {
        let cfg = ProportionalValveConfig::<f64>::mpye_5_1_8_hf();
        let pe = 101_325.0;
        let dv = DirectionalValve::new(cfg).unwrap();
        let cv = ChamberValve::new(cfg).unwrap();
        let x = dv.spool(u);
        prop_assert!(x.is_finite());
        let f = dv.flows_command(u, ps, pe, pa, pb, t);
        let c = cv.flow_command(u, ps, pe, pa, t);
        if physical(&[ps, pa, pb, t]) {
            prop_assert!(f.into_a().is_finite() && f.into_b().is_finite() && c.net().is_finite());
        }
        for (inv, p) in [
            (dv.command_for_flow_a(q, ps, pe, pa, t), pa),
            (dv.command_for_flow_b(q, ps, pe, pb, t), pb),
            (cv.command_for_flow(q, ps, pe, pa, t), pa),
        ] {
            prop_assert!(inside(inv.command, cfg.u_min, cfg.u_max), "inverse command {}", inv.command);
            if q.is_nan() || ps.is_nan() || p.is_nan() || t.is_nan() {
                prop_assert!(inv.saturated && inv.command == cfg.u_neutral, "NaN: {inv:?}");
            }
        }
        // Exactness where reachable: the forward map at the inverse command
        // gives the demand back.
        if physical(&[ps, pa, t]) && ps > 2.0e5 && pa > 1.2e5 && pa < ps - 1.0e4 && q.is_finite() {
            let inv = cv.command_for_flow(q, ps, pe, pa, t);
            if !inv.saturated {
                let back = cv.flow_command(inv.command, ps, pe, pa, t).net();
                prop_assert!((back - q).abs() <= 1e-9 + 1e-6 * q.abs(), "{back} vs {q}");
            }
        }
    }

    #[test]
    fn pwm_valve_forward_and_inverse(
        u in any_f64(), q in wild(-1e-3, 1e-3), ps in pressure(), p in pressure(), t in temp(),
    ) {
        let v = PwmValve::new(PwmValveConfig::<f64>::soft_paper()).unwrap();
        let g = v.conductance(u);
        prop_assert!(g.is_finite() && g >= 0.0, "conductance {g}");
        let pa = 101_325.0;
        if physical(&[ps, p, t]) {
            prop_assert!(v.charge_flow(u, ps, p, t).is_finite());
            prop_assert!(v.exhaust_flow(u, p, pa, t).is_finite());
        }
        for inv in [v.duty_for_charge(q, ps, p, t), v.duty_for_exhaust(q, p, pa, t)] {
            prop_assert!(inside(inv.command, 0.0, 1.0), "duty {}", inv.command);
        }
    }

    #[test]
    fn chamber_models(
        x in any_f64(), vel in any_f64(), p in pressure(), q in wild(-0.01, 0.01), t in temp(),
        vol in wild(0.0, 1e-3), vr in wild(-1e-3, 1e-3),
    ) {
        let cyl = Cylinder::new(CylinderConfig::<f64>::dgpil_25_500()).unwrap();
        let cfg = *cyl.config();
        let v_max = cfg.area * (cfg.stroke + cfg.dead_length) * (1.0 + 1e-12);
        let (va, vb) = (cyl.volume_a(x), cyl.volume_b(x));
        if x.is_nan() {
            prop_assert!(va.is_nan() && vb.is_nan());
        } else {
            prop_assert!(inside(va, cyl.dead_volume(), v_max), "V_a({x}) = {va}");
            prop_assert!(inside(vb, cyl.dead_volume(), v_max), "V_b({x}) = {vb}");
            let cx = cyl.clamp_position(x);
            prop_assert!(inside(cx, 0.0, cfg.stroke));
        }
        let ra = cyl.volume_rate_a(x, vel);
        prop_assert!(ra == -cyl.volume_rate_b(x, vel) || ra.is_nan());
        let poly = Polytropic::new(PolytropicConfig::<f64>::richer_hurmuzlu()).unwrap();
        let adi = Adiabatic::new(AdiabaticConfig::<f64>::air()).unwrap();
        let r1 = poly.pressure_rate_net(p, q, vol, vr);
        let r2 = adi.pressure_rate_net(p, q, t, vol, vr);
        if [p, q, vol, vr, t].iter().any(|v| v.is_nan()) {
            prop_assert!(r1.is_nan() || r2.is_nan());
        } else if physical(&[p, t, vol]) && q.abs() <= 1.0 && vr.abs() <= 1.0 {
            // A zero volume is replaced by the guard minimum: still finite.
            prop_assert!(r1.is_finite() && r2.is_finite(), "{r1} {r2}");
            let back = poly.net_flow_for_rate(p, r1, vol, vr);
            prop_assert!(back.is_finite());
        }
    }

    #[test]
    fn friction_models(x in any_f64(), v in any_f64(), f in any_f64(), v0 in any_f64()) {
        let s = Stribeck::new(StribeckConfig::<f64>::reference_cylinder()).unwrap();
        let fs = s.force(v);
        if v.is_nan() {
            prop_assert!(fs.is_nan());
        } else {
            prop_assert!(fs.is_finite(), "Stribeck({v}) = {fs}");
            prop_assert!(fs * v >= 0.0, "friction opposes motion: {fs} at {v}");
        }
        let k = karnopp();
        let r = k.friction(x, v, f);
        if x.is_nan() || v.is_nan() || f.is_nan() {
            prop_assert!(r.force.is_nan() && !r.stuck);
        } else {
            prop_assert!(!r.force.is_nan(), "Karnopp({x}, {v}, {f}) = {r:?}");
            let m = k.friction(x, -v, -f);
            prop_assert_eq!(m.force, -r.force);
        }
        let settled = k.settle(x, v0, v, f);
        prop_assert!(!(v.is_finite() && settled.is_nan()), "settle gave NaN");
        let _ = k.sticks_after_step(x, v0, v, f);
    }

    #[test]
    fn spool_lag_stays_in_its_range(
        x0 in any_f64(),
        s in prop::collection::vec((any_f64(), rel_common::period()), 1..100),
    ) {
        let cfg = ProportionalValveConfig::<f64>::mpye_5_1_8_hf();
        let mut lag = DirectionalValve::new(cfg).unwrap().spool_lag();
        let (lo, hi) = (lag.target(cfg.u_min), lag.target(cfg.u_max));
        lag.reset(x0);
        for (u, dt) in s {
            let before = lag.position();
            let x = lag.step(u, dt);
            prop_assert!(!x.is_nan(), "spool position NaN after reset({x0}), step({u}, {dt})");
            if dt.is_nan() || dt <= 0.0 {
                prop_assert_eq!(x.to_bits(), before.to_bits());
            }
            // reset() clamps into the travel, and each step is a convex
            // combination of the position and a target inside it.
            prop_assert!(inside(x, lo, hi), "spool {x} outside [{lo}, {hi}]");
        }
    }

    #[test]
    fn piston_motion_and_friction_in_step(
        x in any_f64(), v in any_f64(), pa in pressure(), pb in pressure(), load in wild(-1e3, 1e3), v0 in any_f64(),
    ) {
        let piston = Piston::new(PistonConfig::rodless(4.909e-4, 1.0, 9.81)).unwrap();
        let k = karnopp();
        let m = piston.motion(&k, x, v, pa, pb, load);
        let any_nan = [x, v, pa, pb, load].iter().any(|a| a.is_nan());
        if any_nan {
            prop_assert!(m.acceleration.is_nan());
        } else if [x, v, pa, pb, load].iter().all(|a| a.abs() <= 1e300) {
            prop_assert!(!m.acceleration.is_nan(), "{m:?}");
            if m.stuck {
                prop_assert_eq!(m.acceleration, 0.0);
            }
        }
        let f = k.friction_in_step(x, v, load, v0);
        if x.is_nan() || v.is_nan() || load.is_nan() || v0.is_nan() {
            prop_assert!(f.force.is_nan() && !f.stuck);
        } else {
            prop_assert!(!f.force.is_nan());
            let g = k.friction_in_step(x, -v, -load, -v0);
            prop_assert_eq!(g.force, -f.force);
            prop_assert_eq!(g.stuck, f.stuck);
        }
    }
}
