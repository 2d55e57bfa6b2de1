use super::*;

/// The benchmark's right-hand side written out, for a state and a command
/// in [-1, 1] (the states below meet no back flow).
fn formula(s: [f64; 4], u: f64) -> [f64; 4] {
    pneu_testkit::reference_cylinder::rhs(s, u, &mut || panic!("no back flow in these states"))
}

#[test]
fn derivative_matches_the_design_formula() {
    let model = ReferenceCylinder::new(&ReferenceCylinderConfig::design()).unwrap();
    let cases = [
        // (state, command): start state; subsonic a and b; reverse
        // valve; both edges choked; inside each end stop; closed valve.
        ([0.1, 0.0, 3.0e5, 3.0e5], 0.7),
        ([0.05, 0.3, 5.5e5, 1.2e5], 1.0),
        ([0.15, -0.2, 2.0e5, 4.0e5], -0.4),
        ([0.1, 0.05, 1.5e5, 5.5e5], 0.5),
        ([-0.001, 0.01, 1.5e5, 5.0e5], -1.0),
        ([0.2005, -0.004, 5.9e5, 1.05e5], 0.2),
        ([0.12, 0.001, 2.5e5, 3.5e5], 0.0),
    ];
    for (s, u) in cases {
        let got = model.derivative(0.0, &s, &model.input(u));
        let want = formula(s, u);
        for i in 0..4 {
            let scale = want[i].abs().max(1e-6);
            assert!(
                (got[i] - want[i]).abs() <= 1e-12 * scale,
                "state {s:?} u {u}: component {i}: {} vs {}",
                got[i],
                want[i]
            );
        }
    }
    // The command is clamped to [-1, 1]; NaN closes the valve.
    let s = [0.1, 0.02, 2.0e5, 4.0e5];
    assert_eq!(
        model.derivative(0.0, &s, &model.input(3.0)),
        model.derivative(0.0, &s, &model.input(1.0))
    );
    assert_eq!(
        model.derivative(0.0, &s, &model.input(f64::NAN)),
        model.derivative(0.0, &s, &model.input(0.0))
    );
    // End-stop force: a spring on each side, none inside.
    assert_eq!(model.end_stop_force(-0.001), 1000.0);
    assert_eq!(model.end_stop_force(0.1), 0.0);
    assert!((model.end_stop_force(0.201) + 1000.0).abs() < 1e-6);
}

/// The right-hand side as it was written before the valve direction
/// was fixed per period: [`ReferenceCylinder::chamber_flows`], the core
/// [`Polytropic::pressure_rate`] and `force / M`.
struct WrittenOut {
    model: ReferenceCylinder,
    chamber: Polytropic<f64>,
}

impl WrittenOut {
    fn new(config: &ReferenceCylinderConfig) -> Self {
        Self {
            model: ReferenceCylinder::new(config).unwrap(),
            chamber: Polytropic::new(chamber_config(config)).unwrap(),
        }
    }
}

impl System<STATES> for WrittenOut {
    type Input = ReferenceInput;
    fn derivative(&self, _t: f64, s: &[f64; STATES], u: &ReferenceInput) -> [f64; STATES] {
        let m = &self.model;
        let c = &m.config;
        let (x, v, pa, pb) = (s[X], s[V], s[PA], s[PB]);
        let [qa_in, qa_out, qb_in, qb_out] = m.chamber_flows(pa, pb, u);
        let av = c.area * v;
        let va = c.dead_volume + c.area * x;
        let vb = c.dead_volume + c.area * (c.stroke - x);
        let dpa = self.chamber.pressure_rate(pa, qa_in, qa_out, va, av);
        let dpb = self.chamber.pressure_rate(pb, qb_in, qb_out, vb, -av);
        let force = c.area * (pa - pb) - m.friction_force(v) + m.end_stop_force(x);
        [v, force / c.mass, dpa, dpb]
    }
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn directed_right_hand_side_is_the_written_out_law_bit_for_bit() {
    let design = ReferenceCylinderConfig::design();
    let mut configs = vec![design];
    for mass in [0.5, 1.5, 2.0, 1000.0, 0.125, 3.0e-3] {
        configs.push(ReferenceCylinderConfig { mass, ..design });
    }
    // Another exponent: the core flow function instead of the ellipse.
    configs.push(ReferenceCylinderConfig { m: 0.7, ..design });
    assert_eq!(
        ReferenceCylinder::new(&configs[1]).unwrap().inv_mass_exact,
        Some(2.0)
    );
    assert_eq!(
        ReferenceCylinder::new(&configs[2]).unwrap().inv_mass_exact,
        None
    );
    // Positions inside and beyond both stops, velocities through the
    // friction's branches, pressures below, at and above the exhaust and
    // the supply (back flow, zero flow, choked and subsonic edges).
    let xs = [-0.001, 0.0, 0.05, 0.1, 0.2, 0.2005, -1.0];
    let vs = [-0.5, -0.03, -1e-4, -0.0, 0.0, 1e-4, 0.01, 0.07, 0.5];
    let ps = [
        -1.0, 0.0, 0.9e5, 1.013e5, 1.2e5, 1.5e5, 3.0e5, 4.5e5, 5.99e5, 6.0e5, 6.5e5,
    ];
    let us = [-1.0, -0.3, -1e-9, -0.0, 0.0, 1e-9, 0.2, 1.0, f64::NAN, 7.0];
    let mut checked = 0u32;
    for cfg in &configs {
        let old = WrittenOut::new(cfg);
        let model = &old.model;
        let mut states = Vec::new();
        for &x in &xs {
            for &v in &vs {
                for &pa in &ps {
                    for &pb in &ps {
                        states.push([x, v, pa, pb]);
                    }
                }
            }
        }
        states.extend([
            [f64::NAN, 0.1, 3e5, 3e5],
            [0.1, f64::NAN, 3e5, 3e5],
            [0.1, 0.1, f64::NAN, 3e5],
            [0.1, 0.1, 3e5, f64::NAN],
            [0.1, f64::INFINITY, 3e5, 3e5],
            [0.1, 0.1, f64::INFINITY, 3e5],
            [0.1, 0.1, 3e5, f64::NEG_INFINITY],
        ]);
        for &u in &us {
            let input = model.input(u);
            for s in &states {
                let want = old.derivative(0.0, s, &input);
                let got = model.derivative(0.0, s, &input);
                let fixed = if input.u >= 0.0 {
                    Directed::<true>(model).derivative(0.0, s, &input)
                } else {
                    Directed::<false>(model).derivative(0.0, s, &input)
                };
                for i in 0..STATES {
                    assert!(
                        same_bits(got[i], want[i]) && same_bits(fixed[i], want[i]),
                        "m {} M {}: state {s:?} u {u}: component {i}: {} / {} vs {}",
                        cfg.m,
                        cfg.mass,
                        got[i],
                        fixed[i],
                        want[i]
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 50_000, "{checked}");
}

#[test]
fn a_whole_run_is_the_written_out_law_bit_for_bit() {
    // The benchmark's 1000 periods of 10 RK4 steps, PD as in the
    // scenario, through the plant's `advance` and through the written-out
    // law: the same state after every period.
    let cfg = ReferenceCylinderConfig::design();
    let rk = Rk4::new(crate::rk4::Rk4Config {
        control_rate_hz: 1000.0,
        substeps: 10,
    })
    .unwrap();
    let mut plant = ReferenceCylinderPlant::new(&cfg).unwrap();
    let mut old = WrittenOut::new(&cfg);
    let mut s = old.model.initial_state();
    let mut reversals = 0;
    let mut last_u = 0.0f64;
    for k in 0..1000u64 {
        let t = rk.tick_time(k);
        let x_ref = 0.1 + 0.05 * (2.0 * core::f64::consts::PI * t).sin();
        let u = (100.0 * (x_ref - s[X]) - 2.0 * s[V]).clamp(-1.0, 1.0);
        if u * last_u < 0.0 {
            reversals += 1;
        }
        last_u = u;
        plant.advance(&rk, t, &[u]).unwrap();
        let input = old.model.input(u);
        rk.advance(&mut old, t, &mut s, &input).unwrap();
        assert_eq!(
            plant.state().map(f64::to_bits),
            s.map(f64::to_bits),
            "tick {k}"
        );
    }
    assert!(reversals >= 2, "both valve directions are exercised");
}

#[test]
fn division_free_ellipse_equals_the_core_flow_law() {
    let model = ReferenceCylinder::new(&ReferenceCylinderConfig::design()).unwrap();
    assert!(model.ellipse_fast);
    let slow = ReferenceCylinder::new(&ReferenceCylinderConfig {
        m: 0.5 + 1e-15,
        ..ReferenceCylinderConfig::design()
    })
    .unwrap();
    assert!(!slow.ellipse_fast);
    let iso = model.iso;
    let t = model.config.temperature;
    let mut worst = 0.0f64;
    for i in 0..=2000 {
        let up = 1.0e5 + 5.0e5 * (i % 41) as f64 / 40.0;
        let ratio = i as f64 / 2000.0;
        let down = up * ratio;
        let k = model.input(1.0).flow_scale;
        let got = model.flow(k, up, down);
        let want = iso.flow_per_conductance(up, down, t) * 1e-8;
        assert!(
            (got - want).abs() <= 1e-13 * want.abs().max(1e-20),
            "ratio {ratio}: {got} vs {want}"
        );
        worst = worst.max((got - want).abs() / want.abs().max(1e-300));
        // Back flow is the exact negative; equal pressures give zero.
        assert_eq!(model.flow(k, down, up), -got);
        assert_eq!(slow.flow(k, up, up), 0.0);
    }
    assert_eq!(model.flow(1.0, 3e5, 3e5), 0.0);
    assert!(model.flow(1.0, f64::NAN, 3e5).is_nan());
    assert!(model.flow(1.0, 3e5, f64::NAN).is_nan());
    assert_eq!(model.flow(1.0, -1.0, -2.0), 0.0);
}

#[test]
fn friction_is_bit_for_bit_the_core_stribeck_law() {
    let design = ReferenceCylinderConfig::design();
    let mut variants = vec![design];
    for (f_d, f_s) in [(20.0, 20.0), (0.5, 300.0), (1e-3, 1e4), (40.0, 40.0001)] {
        let mut c = design;
        c.friction.f_d = f_d;
        c.friction.f_s = f_s;
        variants.push(c);
    }
    let mut c = design;
    c.friction.f_v = 0.0;
    variants.push(c);
    for cfg in variants {
        let model = ReferenceCylinder::new(&cfg).unwrap();
        let core = Stribeck::new(cfg.friction.to_core()).unwrap();
        let cut = model.stribeck_cutoff();
        // The velocity where the term is dropped, and its neighbours.
        let v_cut = cut.sqrt() * cfg.friction.v_s;
        let mut vs = vec![v_cut, -v_cut, v_cut * (1.0 + 1e-12), v_cut * (1.0 - 1e-12)];
        for i in -20_000..=20_000 {
            // -2 .. 2 m/s, dense near 0.
            let u = i as f64 / 20_000.0;
            vs.push(2.0 * u * u * u);
        }
        vs.extend([1e300, -1e300, f64::INFINITY, f64::NEG_INFINITY, 5e-324]);
        for v in vs {
            assert_eq!(
                model.friction_force(v).to_bits(),
                core.force(v).to_bits(),
                "f_d {} f_s {}: v = {v}",
                cfg.friction.f_d,
                cfg.friction.f_s
            );
        }
        assert!(model.friction_force(f64::NAN).is_nan());
    }
    // The benchmark's cutoff: ln(0.5) + 54 ln 2 + 1 = 37.74, |v| = 0.0614.
    let model = ReferenceCylinder::new(&design).unwrap();
    assert!((model.stribeck_cutoff() - 37.737).abs() < 1e-3);
    assert_eq!(stribeck_cutoff(0.0, 10.0), f64::INFINITY);
    assert_eq!(stribeck_cutoff(10.0, 10.0), 0.0);
}

#[test]
fn saturating_tanh_is_tanh_bit_for_bit() {
    // Around the cut (every double within 1e-12 relative of +-22 is too
    // many: a dense ladder through it), far out, and tiny arguments.
    let mut zs: Vec<f64> = (-40_000..=40_000).map(|i| f64::from(i) * 1e-3).collect();
    for base in [22.0_f64, 19.0, 18.0] {
        let mut z = base;
        for _ in 0..2000 {
            zs.extend([z, -z]);
            z = f64::from_bits(z.to_bits() - 1);
        }
    }
    zs.extend([
        1e300,
        -1e300,
        f64::INFINITY,
        f64::NEG_INFINITY,
        5e-324,
        -0.0,
        0.0,
    ]);
    for z in zs {
        assert_eq!(saturating_tanh(z).to_bits(), z.tanh().to_bits(), "z = {z}");
    }
    assert!(saturating_tanh(f64::NAN).is_nan());
}

#[test]
fn back_flow_counts_as_outflow() {
    // A chamber above the supply flows back through the open supply edge:
    // an outflow of that chamber.
    let model = ReferenceCylinder::new(&ReferenceCylinderConfig::design()).unwrap();
    let u = model.input(1.0);
    let [a_in, a_out, b_in, b_out] = model.chamber_flows(6.5e5, 0.9e5, &u);
    assert_eq!((a_in, b_out), (0.0, 0.0));
    assert!(a_out > 0.0 && b_in > 0.0, "{a_out} {b_in}");
}

#[test]
fn config_validation_names_the_key() {
    let ok = ReferenceCylinderConfig::design();
    ok.validate().unwrap();
    let e = ReferenceCylinderConfig { p_s: 1.0e5, ..ok }
        .validate()
        .unwrap_err();
    assert_eq!(e.key, "p_s");
    assert_eq!(e.reason, "must be in (101300, 2e6], got 100000");
    let mut bad = ok;
    bad.friction.eta = 0.0;
    assert_eq!(bad.validate().unwrap_err().key, "friction.eta");
    let mut bad = ok;
    bad.initial.p_b = 7e5;
    assert_eq!(bad.validate().unwrap_err().key, "initial.p_b");
    let bad = ReferenceCylinderConfig {
        conductance: f64::INFINITY,
        ..ok
    };
    assert_eq!(bad.validate().unwrap_err().key, "conductance");
}

/// `p_a` and `p_b` at or below 0 Pa absolute are outside the plant's
/// domain, positive pressures inside; NaN is left to the integrator.
#[test]
fn a_non_positive_pressure_is_outside_the_domain() {
    let mut plant = ReferenceCylinderPlant::new(&ReferenceCylinderConfig::design()).unwrap();
    let start = *plant.state();
    assert_eq!(plant.outside_domain(), None);
    for (i, p) in [(2, 0.0), (3, -1.0), (2, -1e26)] {
        plant.state = start;
        plant.state[i] = p;
        let o = plant.outside_domain().expect("outside");
        assert_eq!((o.component, o.value), (i, p));
        assert_eq!(o.domain, crate::plant::ABSOLUTE_PRESSURE);
    }
    plant.state = start;
    plant.state[2] = 1.0;
    plant.state[3] = f64::NAN;
    assert_eq!(plant.outside_domain(), None);
}
