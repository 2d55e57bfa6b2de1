extern crate std;
use super::*;
use crate::consts::{RHO_REF, T_REF};
use pneu_testkit::approx::{rel, worst_rel};
use pneu_testkit::reference::iso6358_flow_function;
use pneu_testkit::{refusals, widen};
use proptest::prelude::*;

const PS: f64 = 6.0e5;
const PE: f64 = 1.013e5;

/// ISO 6358 (SOFT eq. 1, plus the laminar line) written out, signed by
/// the flow direction.
fn iso_ref(cfg: &Iso6358Config<f64>, c: f64, p1: f64, p2: f64, t: f64) -> f64 {
    let (up, down, s) = if p1 >= p2 {
        (p1, p2, 1.0)
    } else {
        (p2, p1, -1.0)
    };
    let f = iso6358_flow_function(down / up, cfg.b, cfg.m, cfg.laminar_ratio);
    s * cfg.rho_ref * c * (cfg.t_ref / t).sqrt() * up * f
}

fn hf() -> DirectionalValve<f64> {
    DirectionalValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap()
}

#[test]
fn presets_are_catalogue_class() {
    for (cfg, nominal_l_per_min) in [
        (ProportionalValveConfig::<f64>::mpye_5_1_8_hf(), 700.0),
        (ProportionalValveConfig::<f64>::mpye_5_m5(), 100.0),
    ] {
        let v = DirectionalValve::new(cfg).unwrap();
        // Nominal flow (ANR) at 6 bar gauge supply, 1 bar drop, full opening.
        let q = v
            .flows_command(10.0, 7.0e5, 1.0e5, 6.0e5, 1.0e5, T_REF)
            .supply_to_a;
        let anr = q / RHO_REF * 1.0e3 * 60.0;
        assert!(rel(anr, nominal_l_per_min) < 0.05, "{anr}");
        let c = cfg.flow.conductance / L_PER_S_BAR;
        assert!((0.3..=3.0).contains(&c) && (0.3..=0.45).contains(&cfg.flow.b));
        assert_eq!(v.spool(0.0), -cfg.x_max);
        assert_eq!(v.spool(10.0), cfg.x_max);
    }
}

#[test]
fn directional_reference_values() {
    let v = hf();
    let cfg = *v.config();
    let (c, leak) = (cfg.flow.conductance, cfg.leak_conductance);
    for &(u, pa, pb, t) in &[
        (7.5, 3.0e5, 2.0e5, 293.15),
        (2.0, 4.0e5, 1.5e5, 300.0),
        (10.0, 5.99e5, 1.02e5, 293.15),
        (5.0, 3.0e5, 3.0e5, 293.15),
        (6.0, 6.5e5, 0.9e5, 293.15), // back flows
    ] {
        let s = ((u - 5.0) / 5.0f64).clamp(-1.0, 1.0);
        let c_pos = leak + c * s.max(0.0);
        let c_neg = leak + c * (-s).max(0.0);
        let f = v.flows_command(u, PS, PE, pa, pb, t);
        let r = |a: f64, b: f64| assert!(rel(a, b) < 1e-12, "{u} {pa} {pb}: {a} {b}");
        r(f.supply_to_a, iso_ref(&cfg.flow, c_pos, PS, pa, t));
        r(f.a_to_exhaust, iso_ref(&cfg.flow, c_neg, pa, PE, t));
        r(f.supply_to_b, iso_ref(&cfg.flow, c_neg, PS, pb, t));
        r(f.b_to_exhaust, iso_ref(&cfg.flow, c_pos, pb, PE, t));
        assert!(rel(f.into_a(), f.inflow_a() - f.outflow_a()) < 1e-12);
        assert!(rel(f.into_b(), f.inflow_b() - f.outflow_b()) < 1e-12);
        assert!(f.inflow_a() >= 0.0 && f.outflow_a() >= 0.0);
    }
    // Back flow (p_a > p_s) is an outflow of A.
    let f = v.flows_command(6.0, PS, PE, 6.5e5, 0.9e5, 293.15);
    assert!(f.supply_to_a < 0.0 && f.outflow_a() > f.a_to_exhaust);
    assert!(f.b_to_exhaust < 0.0 && f.inflow_b() > f.supply_to_b);
}

#[test]
fn directional_neutral_leaks_and_zero_leak_seals() {
    let v = hf();
    let f = v.flows_command(5.0, PS, PE, 3.0e5, 3.0e5, 293.15);
    let leak = v.config().leak_conductance;
    assert!(
        rel(
            f.supply_to_a,
            iso_ref(&v.config().flow, leak, PS, 3e5, 293.15)
        ) < 1e-12
    );
    assert!(f.supply_to_a > 0.0 && f.a_to_exhaust > 0.0);
    let sealed = DirectionalValve::new(ProportionalValveConfig {
        leak_conductance: 0.0,
        ..ProportionalValveConfig::mpye_5_1_8_hf()
    })
    .unwrap();
    let f = sealed.flows_command(5.0, PS, PE, 3.0e5, 3.0e5, 293.15);
    assert_eq!((f.into_a(), f.into_b(), f.from_supply()), (0.0, 0.0, 0.0));
    // X > 0 opens P->A and B->R only.
    let f = sealed.flows_command(8.0, PS, PE, 3.0e5, 3.0e5, 293.15);
    assert!(f.supply_to_a > 0.0 && f.b_to_exhaust > 0.0);
    assert_eq!((f.a_to_exhaust, f.supply_to_b), (0.0, 0.0));
    // X < 0 opens A->R and P->B only.
    let f = sealed.flows_command(1.0, PS, PE, 3.0e5, 3.0e5, 293.15);
    assert!(f.a_to_exhaust > 0.0 && f.supply_to_b > 0.0);
    assert_eq!((f.supply_to_a, f.b_to_exhaust), (0.0, 0.0));
}

#[test]
fn directional_monotone_and_continuous_in_spool() {
    let v = hf();
    let xm = v.config().x_max;
    for &(pa, pb) in &[(3.0e5, 2.0e5), (5.9e5, 1.1e5), (1.013e5, 6.0e5), (4e5, 4e5)] {
        let mut last = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..=3000 {
            let x = xm * (-1.5 + 3.0 * i as f64 / 3000.0);
            let f = v.flows(x, PS, PE, pa, pb, 293.15);
            assert!(f.into_a() >= last.0 && f.into_b() <= last.1, "{x}");
            last = (f.into_a(), f.into_b());
        }
        // Into A is non-decreasing in the supply pressure for X > 0 and
        // does not depend on p_b.
        let mut last = f64::NEG_INFINITY;
        for i in 0..=400 {
            let ps = pa.max(pb) + 1.0e3 * i as f64;
            let q = v.flows(0.5 * xm, ps, PE, pa, pb, 293.15).into_a();
            assert!(q >= last);
            last = q;
        }
        assert_eq!(
            v.flows(0.5 * xm, PS, PE, pa, 2.0e5, 293.15).into_a(),
            v.flows(0.5 * xm, PS, PE, pa, 5.0e5, 293.15).into_a()
        );
        for &x0 in &[0.0, xm, -xm] {
            let eps = 1e-13 * xm;
            let (l, r) = (
                v.flows(x0 - eps, PS, PE, pa, pb, 293.15),
                v.flows(x0 + eps, PS, PE, pa, pb, 293.15),
            );
            let scale = v.flows(xm, PS, PE, pa, pb, 293.15).supply_to_a.abs();
            assert!((l.into_a() - r.into_a()).abs() <= 1e-9 * scale);
            assert!((l.into_b() - r.into_b()).abs() <= 1e-9 * scale);
        }
    }
}

#[test]
fn directional_saturation_zero_difference_and_nan() {
    let v = hf();
    let n = f64::NAN;
    assert_eq!(v.spool(12.0), v.spool(10.0));
    assert_eq!(v.spool(-3.0), v.spool(0.0));
    assert_eq!(v.spool(n), 0.0);
    assert_eq!(v.spool(f64::INFINITY), v.config().x_max);
    let at = |x| v.flows(x, PS, PE, 3e5, 2e5, 293.15);
    assert_eq!(at(n), at(0.0));
    assert_eq!(at(5.0), at(v.config().x_max));
    let f = v.flows(1e-4, n, PE, 3e5, 2e5, 293.15);
    assert!(f.supply_to_a.is_nan() && f.supply_to_b.is_nan() && !f.b_to_exhaust.is_nan());
    assert!(v.flows(1e-4, PS, PE, n, 2e5, 293.15).into_a().is_nan());
    let f = v.flows(1e-4, PS, PE, 3e5, 2e5, n);
    assert!(f.into_a().is_nan() && f.into_b().is_nan() && f.inflow_a().is_nan());
    // All pressures equal: no flow for any spool.
    for &u in &[0.0, 3.0, 5.0, 10.0] {
        let f = v.flows_command(u, 3e5, 3e5, 3e5, 3e5, 293.15);
        assert_eq!((f.into_a(), f.into_b()), (0.0, 0.0));
    }
}

#[test]
fn directional_inverse_round_trip_in_reachable_range() {
    let v = hf();
    let (u_min, u_max) = (0.0, 10.0);
    for &(pa, pb) in &[
        (3.0e5, 2.0e5),
        (1.2e5, 5.8e5),
        (5.99e5, 1.02e5),
        (2.5e5, 2.5e5),
    ] {
        for t in [260.0, 293.15, 340.0] {
            let qa_lo = v.flows_command(u_min, PS, PE, pa, pb, t).into_a();
            let qa_hi = v.flows_command(u_max, PS, PE, pa, pb, t).into_a();
            let qb_lo = v.flows_command(u_max, PS, PE, pa, pb, t).into_b();
            let qb_hi = v.flows_command(u_min, PS, PE, pa, pb, t).into_b();
            let scale = qa_hi.abs().max(qa_lo.abs());
            for i in 0..=200 {
                let w = i as f64 / 200.0;
                let qa = qa_lo + (qa_hi - qa_lo) * w;
                let inv = v.command_for_flow_a(qa, PS, PE, pa, t);
                assert!(!inv.saturated, "{pa} {qa}");
                assert!((u_min..=u_max).contains(&inv.command));
                let got = v.flows_command(inv.command, PS, PE, pa, pb, t).into_a();
                assert!((got - qa).abs() <= 1e-9 * scale, "{pa} {qa}: {got}");
                let qb = qb_lo + (qb_hi - qb_lo) * w;
                let inv = v.command_for_flow_b(qb, PS, PE, pb, t);
                assert!(!inv.saturated);
                let got = v.flows_command(inv.command, PS, PE, pa, pb, t).into_b();
                assert!((got - qb).abs() <= 1e-9 * scale, "{pb} {qb}: {got}");
            }
            // Beyond the range: saturated at the limit that comes closest.
            let inv = v.command_for_flow_a(2.0 * qa_hi + 1e-3, PS, PE, pa, t);
            assert_eq!((inv.command, inv.saturated), (u_max, true));
            let inv = v.command_for_flow_a(2.0 * qa_lo - 1e-3, PS, PE, pa, t);
            assert_eq!((inv.command, inv.saturated), (u_min, true));
            let inv = v.command_for_flow_b(2.0 * qb_hi + 1e-3, PS, PE, pb, t);
            assert_eq!((inv.command, inv.saturated), (u_min, true));
        }
    }
}

#[test]
fn directional_inverse_is_well_defined_at_degenerate_points() {
    let v = hf();
    let n = f64::NAN;
    // p_a == p_s: the P->A edge cannot push; a positive demand saturates at
    // full P->A opening (the limit as p_a -> p_s-), finite command.
    let inv = v.command_for_flow_a(1e-3, PS, PE, PS, 293.15);
    assert_eq!((inv.command, inv.saturated), (10.0, true));
    // Negative demand at p_a == p_s is still reachable through A->R.
    let q = -1e-3;
    let inv = v.command_for_flow_a(q, PS, PE, PS, 293.15);
    assert!(!inv.saturated && inv.command < 5.0);
    let got = v
        .flows_command(inv.command, PS, PE, PS, 2e5, 293.15)
        .into_a();
    assert!(rel(got, q) < 1e-9);
    // Everything at one pressure: zero demand is exact at neutral, any
    // other demand saturates towards it.
    let inv = v.command_for_flow_a(0.0, 3e5, 3e5, 3e5, 293.15);
    assert_eq!((inv.command, inv.saturated), (5.0, false));
    let inv = v.command_for_flow_a(1e-4, 3e5, 3e5, 3e5, 293.15);
    assert_eq!((inv.command, inv.saturated), (10.0, true));
    let inv = v.command_for_flow_a(-1e-4, 3e5, 3e5, 3e5, 293.15);
    assert_eq!((inv.command, inv.saturated), (0.0, true));
    // Infinite demand saturates; NaN anywhere gives neutral, saturated.
    let inv = v.command_for_flow_a(f64::INFINITY, PS, PE, 3e5, 293.15);
    assert_eq!((inv.command, inv.saturated), (10.0, true));
    for inv in [
        v.command_for_flow_a(n, PS, PE, 3e5, 293.15),
        v.command_for_flow_a(1e-3, n, PE, 3e5, 293.15),
        v.command_for_flow_a(1e-3, PS, PE, n, 293.15),
        v.command_for_flow_b(1e-3, PS, PE, 3e5, n),
        v.command_for_flow_b(1e-3, PS, f64::INFINITY, f64::INFINITY, 293.15),
    ] {
        assert_eq!((inv.command, inv.saturated), (5.0, true));
    }
}

#[test]
fn inverse_respects_a_narrow_command_range() {
    // Command range that does not reach full opening on the negative side.
    let cfg = ProportionalValveConfig {
        u_min: 3.0,
        ..ProportionalValveConfig::<f64>::mpye_5_m5()
    };
    let v = DirectionalValve::new(cfg).unwrap();
    let q_lo = v.flows_command(3.0, PS, PE, 3e5, 3e5, 293.15).into_a();
    let inv = v.command_for_flow_a(q_lo * 1.5, PS, PE, 3e5, 293.15);
    assert_eq!((inv.command, inv.saturated), (3.0, true));
    let inv = v.command_for_flow_a(q_lo * 0.5, PS, PE, 3e5, 293.15);
    assert!(!inv.saturated && inv.command > 3.0 && inv.command < 5.0);
}

#[test]
fn spool_lag_is_exact_stable_and_safe() {
    let v = hf();
    let mut lag = v.spool_lag();
    let tau = v.config().tau;
    let target = v.spool(8.0);
    // Exact exponential: matches the analytic response at every step.
    for k in 1..=10 {
        let x = lag.step(8.0, 1e-3);
        let exact = target * (1.0 - (-(k as f64) * 1e-3 / tau).exp());
        assert!(rel(x, exact) < 1e-12, "{k}: {x} {exact}");
    }
    // One step of 2h equals two steps of h (exactness of the ZOH map).
    let (mut a, mut b) = (lag, lag);
    a.step(2.0, 4e-3);
    b.step(2.0, 2e-3);
    b.step(2.0, 2e-3);
    assert!(rel(a.position(), b.position()) < 1e-12);
    // Any dt > 0 is stable: huge steps land on the target, never beyond.
    let mut c = lag;
    assert_eq!(c.step(0.0, 1e9), v.spool(0.0));
    assert_eq!(c.step(10.0, f64::INFINITY), v.spool(10.0));
    // At the end of the travel, a tiny step towards a target just inside
    // it: `target + (x - target) * 1` rounds one ulp past the end
    // (0.0010000000000000002 for the 1 mm travel) unless kept on the
    // segment from the position to the target.
    let end = c.position();
    let inward = c.step(0.003357381540876337, 5e-324);
    assert!(
        inward <= end && inward >= v.spool(0.003357381540876337),
        "{inward}"
    );
    // dt <= 0 or NaN holds; NaN command drives towards neutral.
    let x = c.position();
    assert_eq!(c.step(3.0, 0.0), x);
    assert_eq!(c.step(3.0, -1.0), x);
    assert_eq!(c.step(3.0, f64::NAN), x);
    let before = c.position();
    let after = c.step(f64::NAN, tau);
    assert!(rel(after, before * (-1.0f64).exp()) < 1e-12);
    // tau = 0 follows at once; saturated command.
    let mut d = DirectionalValve::new(ProportionalValveConfig {
        tau: 0.0,
        ..ProportionalValveConfig::mpye_5_1_8_hf()
    })
    .unwrap()
    .spool_lag();
    assert_eq!(d.step(42.0, 1e-6), v.spool(10.0));
    d.reset(f64::NAN);
    assert_eq!(d.position(), 0.0);
    // Retuning keeps the position.
    let mut e = lag;
    let x = e.position();
    e.retune(&ProportionalValveConfig::mpye_5_m5()).unwrap();
    assert_eq!(e.position(), x);
    let bad = ProportionalValveConfig {
        tau: -1.0,
        ..ProportionalValveConfig::mpye_5_m5()
    };
    assert_eq!(e.retune(&bad).unwrap_err().field, "tau");
}

#[test]
fn proportional_config_validation_names_fields() {
    let ok = ProportionalValveConfig::<f64>::mpye_5_1_8_hf();
    let e = |c: ProportionalValveConfig<f64>| DirectionalValve::new(c).unwrap_err();
    refusals! { ok, |c| (|c, want| assert_eq!(e(c), want));
        c.leak_conductance = -1e-10 => ConfigError::new("leak_conductance", ErrorKind::Negative);
        c.u_min = 11.0 => ConfigError::new("u_min", ErrorKind::BoundsReversed);
        c.u_neutral = 10.5 => ConfigError::new("u_neutral", ErrorKind::OutOfRange);
        c.flow.b = 1.5 => ConfigError::new("flow.b", ErrorKind::OutOfRange);
    }
    refusals! { ok, |c| (|c, field| assert_eq!(e(c).field, field));
        c.k_v = 0.0 => "k_v";
        c.u_max = f64::NAN => "u_max";
        c.x_max = 0.0 => "x_max";
        c.tau = -1e-3 => "tau";
        c.flow.conductance = -1.0 => "flow.conductance";
        c.flow.laminar_ratio = 0.2 => "flow.laminar_ratio";
    }
    assert!(ChamberValve::new(ProportionalValveConfig { k_v: -1.0, ..ok }).is_err());
}

// --- single-chamber valve ---------------------------------------------

#[test]
fn chamber_valve_reference_sign_and_inverse() {
    let v = ChamberValve::new(ProportionalValveConfig::<f64>::mpye_5_1_8_hf()).unwrap();
    let cfg = *v.config();
    let (c, leak) = (cfg.flow.conductance, cfg.leak_conductance);
    for &(u, p) in &[(7.0, 3e5), (1.5, 4e5), (5.0, 2e5), (10.0, 5.995e5)] {
        let s = ((u - 5.0) / 5.0f64).clamp(-1.0, 1.0);
        let f = v.flow_command(u, PS, PE, p, 293.15);
        let want_in = iso_ref(&cfg.flow, leak + c * s.max(0.0), PS, p, 293.15);
        let want_out = iso_ref(&cfg.flow, leak + c * (-s).max(0.0), p, PE, 293.15);
        assert!(rel(f.supply_to_chamber, want_in) < 1e-12);
        assert!(rel(f.chamber_to_exhaust, want_out) < 1e-12);
        assert!(rel(f.net(), f.inflow() - f.outflow()) < 1e-12);
    }
    // Meter-in for X > 0, meter-out for X < 0.
    assert!(v.flow_command(8.0, PS, PE, 3e5, 293.15).net() > 0.0);
    assert!(v.flow_command(2.0, PS, PE, 3e5, 293.15).net() < 0.0);
    // Round trip over the reachable range at several chamber pressures.
    for &p in &[1.1e5, 2e5, 3.5e5, 5.9e5, 5.999e5] {
        let lo = v.flow_command(0.0, PS, PE, p, 300.0).net();
        let hi = v.flow_command(10.0, PS, PE, p, 300.0).net();
        for i in 0..=100 {
            let q = lo + (hi - lo) * i as f64 / 100.0;
            let inv = v.command_for_flow(q, PS, PE, p, 300.0);
            assert!(!inv.saturated);
            let got = v.flow_command(inv.command, PS, PE, p, 300.0).net();
            assert!(
                (got - q).abs() <= 1e-9 * hi.abs().max(lo.abs()),
                "{p} {q} {got}"
            );
        }
        let inv = v.command_for_flow(hi + 0.01 * hi.abs() + 1e-9, PS, PE, p, 300.0);
        assert_eq!((inv.command, inv.saturated), (10.0, true));
    }
    let inv = v.command_for_flow(f64::NAN, PS, PE, 3e5, 300.0);
    assert_eq!((inv.command, inv.saturated), (5.0, true));
    // p == p_e: a negative demand cannot be met through the exhaust edge.
    let inv = v.command_for_flow(-1e-4, PS, PE, PE, 300.0);
    assert_eq!((inv.command, inv.saturated), (0.0, true));
    let f = v.flow(f64::NAN, PS, PE, 3e5, 300.0);
    assert_eq!(f, v.flow(0.0, PS, PE, 3e5, 300.0));
    let mut lag = v.spool_lag();
    assert!(lag.step(10.0, 1e-3) > 0.0);
}

// --- PWM valve ---------------------------------------------------------

fn pwm() -> PwmValve<f64> {
    PwmValve::new(PwmValveConfig::soft_paper()).unwrap()
}

#[test]
fn pwm_conductance_is_linear_and_clamped() {
    let v = pwm();
    let (k1, k0) = (v.config().k_c1, v.config().k_c0);
    assert!(rel(k1, 0.57055 * L_PER_S_BAR) < 1e-12);
    assert!(rel(k0, 0.03785 * L_PER_S_BAR) < 1e-12);
    assert!(rel(v.dead_duty(), 0.03785 / 0.57055) < 1e-12);
    for i in 0..=100 {
        let u = i as f64 / 100.0;
        assert!(rel(v.conductance(u), (k1 * u - k0).max(0.0)) < 1e-12 || u < v.dead_duty());
    }
    assert_eq!(v.conductance(0.5 * v.dead_duty()), 0.0);
    assert_eq!(v.conductance(-1.0), 0.0);
    assert_eq!(v.conductance(f64::NAN), 0.0);
    assert_eq!(v.conductance(7.0), v.conductance(1.0));
}

#[test]
fn pwm_flows_follow_soft_paper_eq_4() {
    let v = pwm();
    let cfg = v.config();
    let iso = Iso6358Config {
        conductance: 0.0,
        b: cfg.b,
        m: cfg.m,
        laminar_ratio: cfg.laminar_ratio,
        t_ref: cfg.t_ref,
        rho_ref: cfg.rho_ref,
    };
    let p_reg = 3.0e5;
    for &(u, p, t) in &[
        (0.5, 1.2e5, 293.15),
        (0.9, 2.5e5, 300.0),
        (0.3, 2.999e5, 293.15),
    ] {
        let c = cfg.k_c1 * u - cfg.k_c0;
        assert!(rel(v.charge_flow(u, p_reg, p, t), iso_ref(&iso, c, p_reg, p, t)) < 1e-12);
        assert!(rel(v.exhaust_flow(u, p, PE, t), iso_ref(&iso, c, p, PE, t)) < 1e-12);
    }
    assert_eq!(v.charge_flow(1.0, p_reg, p_reg, 293.15), 0.0);
    assert!(v.charge_flow(1.0, p_reg, 3.5e5, 293.15) < 0.0);
    assert!(v.exhaust_flow(1.0, 0.9e5, PE, 293.15) < 0.0);
    assert_eq!(v.charge_flow(f64::NAN, p_reg, 1e5, 293.15), 0.0);
    assert!(v.charge_flow(0.5, f64::NAN, 1e5, 293.15).is_nan());
    assert!(v.exhaust_flow(0.5, 2e5, PE, f64::NAN).is_nan());
    // Antisymmetric when up- and downstream swap; choked charging does not
    // depend on the chamber pressure; zero at equal pressures.
    for &(a, b) in &[(3e5, 1.2e5), (3e5, 2.99e5), (2e5, 1.9999e5)] {
        assert_eq!(
            v.charge_flow(0.7, a, b, 293.15),
            -v.charge_flow(0.7, b, a, 293.15)
        );
    }
    let q_choked = v.charge_flow(0.7, p_reg, 0.0, 293.15);
    for i in 0..=20 {
        let p = p_reg * cfg.b * i as f64 / 20.0;
        assert_eq!(v.charge_flow(0.7, p_reg, p, 293.15), q_choked);
    }
    assert_eq!(v.exhaust_flow(0.7, PE, PE, 293.15), 0.0);
    // Monotone in duty and in upstream pressure.
    let mut last = -1.0;
    for i in 0..=100 {
        let q = v.charge_flow(i as f64 / 100.0, p_reg, 1.5e5, 293.15);
        assert!(q >= last);
        last = q;
    }
    let mut last = -1.0;
    for i in 0..=400 {
        let q = v.charge_flow(0.8, 1.5e5 + 1.0e3 * i as f64, 1.5e5, 293.15);
        assert!(q >= last);
        last = q;
    }
    assert!(last > 0.0);
}

#[test]
fn pwm_inverse_round_trip_and_saturation() {
    let v = pwm();
    let p_reg = 3.0e5;
    for &p in &[1.1e5, 2.0e5, 2.95e5, 2.9995e5] {
        let q_max = v.charge_flow(1.0, p_reg, p, 293.15);
        let e_max = v.exhaust_flow(1.0, p, PE, 293.15);
        for i in 1..=100 {
            let q = q_max * i as f64 / 100.0;
            let inv = v.duty_for_charge(q, p_reg, p, 293.15);
            assert!(!inv.saturated && inv.command >= v.dead_duty() && inv.command <= 1.0);
            let got = v.charge_flow(inv.command, p_reg, p, 293.15);
            assert!(rel(got, q) < 1e-9, "{p} {q} {got}");
            let q = e_max * i as f64 / 100.0;
            let inv = v.duty_for_exhaust(q, p, PE, 293.15);
            assert!(!inv.saturated);
            assert!(rel(v.exhaust_flow(inv.command, p, PE, 293.15), q) < 1e-9);
        }
        let inv = v.duty_for_charge(1.5 * q_max, p_reg, p, 293.15);
        assert_eq!((inv.command, inv.saturated), (1.0, true));
        let inv = v.duty_for_charge(-q_max, p_reg, p, 293.15);
        assert_eq!((inv.command, inv.saturated), (0.0, true));
    }
    let ok = |inv: InverseCommand<f64>, u: f64, s: bool| {
        assert_eq!((inv.command, inv.saturated), (u, s));
    };
    ok(v.duty_for_charge(0.0, p_reg, 2e5, 293.15), 0.0, false);
    // No pressure difference: well defined, saturated.
    ok(v.duty_for_charge(1e-4, p_reg, p_reg, 293.15), 1.0, true);
    ok(v.duty_for_charge(-1e-4, p_reg, p_reg, 293.15), 0.0, true);
    ok(v.duty_for_exhaust(1e-4, PE, PE, 293.15), 1.0, true);
    // NaN: closed, saturated.
    ok(v.duty_for_charge(f64::NAN, p_reg, 2e5, 293.15), 0.0, true);
    ok(v.duty_for_exhaust(1e-4, f64::NAN, PE, 293.15), 0.0, true);
    ok(
        v.duty_for_charge(f64::INFINITY, p_reg, 2e5, 293.15),
        1.0,
        true,
    );
    // Back flow through the charging valve is reachable when p > p_reg.
    let q = v.charge_flow(0.6, p_reg, 3.5e5, 293.15);
    let inv = v.duty_for_charge(q, p_reg, 3.5e5, 293.15);
    assert!(!inv.saturated && (inv.command - 0.6).abs() < 1e-12);
}

#[test]
fn pwm_units_and_validation() {
    let c = PwmValveConfig::with_coefficients_l_per_s_bar(0.57f64, 0.04, 0.3);
    assert!(rel(c.k_c1, 0.57e-8) < 1e-12 && rel(c.k_c0, 0.04e-8) < 1e-12);
    assert_eq!(c.t_ref, T_REF);
    let e = |c: PwmValveConfig<f64>| PwmValve::new(c).unwrap_err();
    refusals! { c, |c| (|c, want| assert_eq!(e(c), want));
        c.k_c0 = 1e-8 => ConfigError::new("k_c0", ErrorKind::NotInvertible);
    }
    refusals! { c, |c| (|c, field| assert_eq!(e(c).field, field));
        c.k_c1 = 0.0 => "k_c1";
        c.k_c0 = -1e-9 => "k_c0";
        c.b = 0.0 => "b";
        c.m = -1.0 => "m";
        c.laminar_ratio = 0.1 => "laminar_ratio";
        c.t_ref = f64::NAN => "t_ref";
        c.rho_ref = 0.0 => "rho_ref";
    }
}

// --- f32 vs f64 ----------------------------------------------------------

#[test]
fn valves_f32_agree_with_f64() {
    let v32 = DirectionalValve::new(ProportionalValveConfig::<f32>::mpye_5_1_8_hf()).unwrap();
    let c = v32.config();
    let v64 = DirectionalValve::new(widen!(c => ProportionalValveConfig {
        leak_conductance, k_v, u_neutral, u_min, u_max, x_max, tau,
    } with {
        flow: widen!(c.flow => Iso6358Config { conductance, b, m, laminar_ratio, t_ref, rho_ref }),
    }))
    .unwrap();
    let mut worst = 0.0f64;
    for iu in 0..=40 {
        for ip in 0..=50 {
            let u = 0.25f32 * iu as f32;
            let pa = 1.1e5f32 + 9.5e3 * ip as f32;
            let pb = 5.9e5f32 - 9.5e3 * ip as f32;
            let f32_ = v32.flows_command(u, 6e5, 1.013e5, pa, pb, 293.15);
            let f64_ = v64.flows_command(
                u as f64,
                6e5,
                1.013e5f32 as f64,
                pa as f64,
                pb as f64,
                293.15f32 as f64,
            );
            for (a, b) in [
                (f32_.supply_to_a, f64_.supply_to_a),
                (f32_.a_to_exhaust, f64_.a_to_exhaust),
                (f32_.supply_to_b, f64_.supply_to_b),
                (f32_.b_to_exhaust, f64_.b_to_exhaust),
            ] {
                worst = worst.max(rel(a as f64, b));
            }
            // Inverse: the command agrees, scaled by the command range.
            let q = f64_.into_a();
            let i32_ = v32.command_for_flow_a(q as f32, 6e5, 1.013e5, pa, 293.15);
            let i64_ =
                v64.command_for_flow_a(q, 6e5, 1.013e5f32 as f64, pa as f64, 293.15f32 as f64);
            assert!(
                (i32_.command as f64 - i64_.command).abs() < 1e-4,
                "{u} {pa}"
            );
        }
    }
    assert!(worst < 1e-5, "{worst}");
    let p32 = PwmValve::new(PwmValveConfig::<f32>::soft_paper()).unwrap();
    let c = p32.config();
    let p64 = PwmValve::new(widen!(c => PwmValveConfig {
        k_c1, k_c0, b, m, laminar_ratio, t_ref, rho_ref,
    }))
    .unwrap();
    let duties = (1..=20).map(|iu| 0.05f32 * iu as f32);
    let grid = duties.flat_map(|u| (0..=50).map(move |ip| (u, 1.05e5f32 + 3.9e3 * ip as f32)));
    let worst = worst_rel(grid.filter_map(|(u, p)| {
        let b = p64.charge_flow(u as f64, 3e5, p as f64, 293.15f32 as f64);
        (b != 0.0).then(|| (p32.charge_flow(u, 3e5, p, 293.15) as f64, b))
    }));
    assert!(worst < 1e-5, "{worst}");
}

// --- property tests ----------------------------------------------------

fn p() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1.0e6..1.0e7f64,
        0.5e5..7.0e5f64,
        Just(1.013e5),
        Just(6.0e5)
    ]
}

proptest! {
    #[test]
    fn prop_directional_never_non_finite(
        x in -5e-3..5e-3f64, u in -100.0..100.0f64, ps in p(), pe in p(), pa in p(),
        pb in p(), t in -100.0..2000.0f64, q in -1.0..1.0f64,
    ) {
        let v = hf();
        let f = v.flows(x, ps, pe, pa, pb, t);
        for y in [f.supply_to_a, f.a_to_exhaust, f.supply_to_b, f.b_to_exhaust,
                  f.inflow_a(), f.outflow_b()] {
            prop_assert!(y.is_finite());
        }
        prop_assert!(f.inflow_a() >= 0.0 && f.outflow_a() >= 0.0);
        prop_assert!(v.flows_command(u, ps, pe, pa, pb, t).into_b().is_finite());
        for inv in [v.command_for_flow_a(q, ps, pe, pa, t),
                    v.command_for_flow_b(q, ps, pe, pb, t)] {
            prop_assert!(inv.command.is_finite());
            prop_assert!((0.0..=10.0).contains(&inv.command));
        }
        let inv = v.command_for_flow_a(q, ps, pe, pa, t);
        if !inv.saturated {
            let got = v.flows_command(inv.command, ps, pe, pa, pb, t).into_a();
            let scale = v.flows_command(10.0, ps, pe, pa, pb, t).into_a().abs()
                .max(v.flows_command(0.0, ps, pe, pa, pb, t).into_a().abs());
            prop_assert!((got - q).abs() <= 1e-9 * scale.max(q.abs()));
        }
        let v32 = DirectionalValve::new(ProportionalValveConfig::<f32>::mpye_5_m5()).unwrap();
        let f = v32.flows(x as f32, ps as f32, pe as f32, pa as f32, pb as f32, t as f32);
        prop_assert!(f.into_a().is_finite() && f.into_b().is_finite());
        let inv = v32.command_for_flow_b(q as f32, ps as f32, pe as f32, pb as f32, t as f32);
        prop_assert!(inv.command.is_finite() && (0.0..=10.0).contains(&inv.command));
    }

    #[test]
    fn prop_chamber_pwm_lag_never_non_finite(
        x in -5e-3..5e-3f64, u in -2.0..3.0f64, ps in p(), pe in p(), pc in p(),
        t in -100.0..2000.0f64, q in -1.0..1.0f64, dt in -1.0..10.0f64,
    ) {
        let v = ChamberValve::new(ProportionalValveConfig::<f64>::mpye_5_m5()).unwrap();
        let f = v.flow(x, ps, pe, pc, t);
        prop_assert!(f.net().is_finite() && f.inflow() >= 0.0 && f.outflow() >= 0.0);
        let inv = v.command_for_flow(q, ps, pe, pc, t);
        prop_assert!((0.0..=10.0).contains(&inv.command));
        let w = pwm();
        prop_assert!(w.charge_flow(u, ps, pc, t).is_finite());
        prop_assert!(w.exhaust_flow(u, pc, pe, t).is_finite());
        let inv = w.duty_for_charge(q, ps, pc, t);
        prop_assert!((0.0..=1.0).contains(&inv.command));
        if !inv.saturated && q != 0.0 {
            prop_assert!(rel(w.charge_flow(inv.command, ps, pc, t), q) < 1e-9);
        }
        let inv = w.duty_for_exhaust(q, pc, pe, t);
        prop_assert!((0.0..=1.0).contains(&inv.command));
        if !inv.saturated && q != 0.0 {
            prop_assert!(rel(w.exhaust_flow(inv.command, pc, pe, t), q) < 1e-9);
        }
        let mut lag = v.spool_lag();
        lag.step(u * 5.0, dt);
        let y = lag.step(u * 5.0 + 2.0, dt * 1e-3);
        prop_assert!(y.is_finite() && y.abs() <= v.config().x_max);
    }
}
