//! Zero heap allocations while evaluating every pneu-core model in a loop.
//!
//! One test per binary on purpose: the counting allocator is global, and a
//! second test running on another thread would add its own allocations.

use pneu::core::chamber::{
    Adiabatic, AdiabaticConfig, Cylinder, CylinderConfig, GasStream, Polytropic, PolytropicConfig,
};
use pneu::core::consts::{P_ATM, T_REF};
use pneu::core::flow::{
    Isentropic, IsentropicConfig, Iso6358, Iso6358Config, Orifice, OrificeConfig,
};
use pneu::core::friction::{
    Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig,
};
use pneu::core::valve::{
    ChamberValve, DirectionalValve, ProportionalValveConfig, PwmValve, PwmValveConfig,
};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Deterministic inputs covering normal, extreme and non-finite values.
fn inputs() -> [f64; 12] {
    [
        0.0,
        1.0e5,
        2.5e5,
        4.0e5,
        6.0e5,
        -1.0,
        1.0e-3,
        0.3,
        f64::NAN,
        f64::INFINITY,
        -f64::INFINITY,
        5.0e-324,
    ]
}

/// Evaluates each model over every input combination; returns a checksum so
/// the optimiser cannot drop the work.
fn evaluate_models() -> f64 {
    let iso = Iso6358::new(Iso6358Config::with_conductance(1.0e-8, 0.3).with_laminar_ratio(0.99))
        .unwrap();
    let orifice = Orifice::new(OrificeConfig::air(1.0e-5, 0.8, 0.3)).unwrap();
    let isen = Isentropic::new(IsentropicConfig::seed_002(1.0e-3)).unwrap();
    let dir = DirectionalValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap();
    let single = ChamberValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap();
    let pwm = PwmValve::new(PwmValveConfig::seed_001()).unwrap();
    let mut lag = dir.spool_lag();
    let cyl = Cylinder::new(CylinderConfig::dgpil_25_500()).unwrap();
    let poly = Polytropic::new(PolytropicConfig::richer_hurmuzlu()).unwrap();
    let adia = Adiabatic::new(AdiabaticConfig::air()).unwrap();
    let stribeck = Stribeck::new(StribeckConfig::reference_cylinder()).unwrap();
    let karnopp = Karnopp::new(KarnoppConfig {
        deadband: 1.0e-4,
        viscous: 50.0,
        static_levels: [(0.0, 40.0), (0.5, 30.0)],
        coulomb_levels: [(0.0, 25.0), (0.5, 20.0)],
    })
    .unwrap();
    let piston = Piston::new(PistonConfig::rodless(4.909e-4, 2.0, 9.81)).unwrap();

    let mut acc = 0.0;
    let mut add = |x: f64| {
        if x.is_finite() {
            acc += x;
        }
    };
    let xs = inputs();
    for &a in &xs {
        for &b in &xs {
            add(iso.mass_flow_bidir(a, b, T_REF));
            add(iso.flow_function(b / (a + 1.0)));
            add(orifice.mass_flow_bidir(a, b, T_REF));
            add(isen.mass_flow_bidir(1.0e-4, a, b, T_REF));
            let f = dir.flows_command(a, 6.0e5, P_ATM, b, a, T_REF);
            add(f.into_a() + f.into_b());
            add(dir
                .command_for_flow_a(a * 1e-8, 6.0e5, P_ATM, b, T_REF)
                .command);
            add(dir
                .command_for_flow_b(b * 1e-8, 6.0e5, P_ATM, a, T_REF)
                .command);
            add(single.flow_command(a, 6.0e5, P_ATM, b, T_REF).net());
            add(single
                .command_for_flow(b * 1e-8, 6.0e5, P_ATM, a, T_REF)
                .command);
            add(pwm.charge_flow(a, 4.0e5, b, T_REF) + pwm.exhaust_flow(a, b, P_ATM, T_REF));
            add(pwm.duty_for_charge(a * 1e-8, 4.0e5, b, T_REF).command);
            add(lag.step(a, b));
            let v = cyl.volumes(a, b);
            add(v.volume_a + v.volume_b + v.volume_rate_a + v.volume_rate_b);
            add(poly.pressure_rate(a, b * 1e-8, 1e-3, v.volume_a, v.volume_rate_a));
            let inflow = GasStream {
                mass_flow: b * 1e-8,
                temperature: T_REF,
            };
            let outflow = GasStream {
                mass_flow: 1e-3,
                temperature: T_REF,
            };
            add(adia.pressure_rate(a, inflow, outflow, 2.0e-5, b));
            add(stribeck.force(a));
            add(karnopp.friction(a, b, a).force);
            add(piston.motion(&stribeck, a, b, a, b, 1.0).acceleration);
            add(piston.motion(&karnopp, b, a, b, a, 1.0).acceleration);
        }
    }
    acc
}

#[test]
fn model_evaluation_allocates_nothing() {
    // Warm up once outside the measured region (lazy statics of the test
    // harness, stdout buffers).
    black_box(evaluate_models());
    let region = Region::new(GLOBAL);
    let mut sum = 0.0;
    for _ in 0..100 {
        sum += black_box(evaluate_models());
    }
    let stats = region.change();
    black_box(sum);
    assert_eq!(stats.allocations, 0, "allocations: {stats:?}");
    assert_eq!(stats.reallocations, 0, "reallocations: {stats:?}");
}
