//! Zero heap allocations in every per-tick path of pneu-core (models,
//! estimators, controllers), counted with a global allocator.

use pneu::core::adapt::{Projection, ProjectionConfig, SVector};
use pneu::core::chamber::{
    Adiabatic, AdiabaticConfig, Cylinder, CylinderConfig, GasStream, Polytropic, PolytropicConfig,
};
use pneu::core::consts::{P_ATM, T_REF};
use pneu::core::control::arc_pressure::{CylinderMeasurement, PressureReference};
use pneu::core::control::fault::FaultConfig;
use pneu::core::control::pid::{
    PidConfig, PidPosition, PidPositionConfig, PositionMeasurement, PositionReference,
};
use pneu::core::control::sync_pair::{SyncPair, SyncPairConfig, SyncPairReference};
use pneu::core::filter::*;
use pneu::core::flow::{
    Isentropic, IsentropicConfig, Iso6358, Iso6358Config, Orifice, OrificeConfig,
};
use pneu::core::friction::{
    Karnopp, KarnoppConfig, Piston, PistonConfig, Stribeck, StribeckConfig,
};
use pneu::core::rls::{Rls, RlsConfig};
use pneu::core::trajectory::*;
use pneu::core::valve::{
    ChamberValve, DirectionalValve, ProportionalValveConfig, PwmValve, PwmValveConfig,
};
use pneu::core::volume::{VolumeEstimator, VolumeEstimatorConfig};
use pneu_testkit::alloc::quietest;
use std::hint::black_box;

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
    let isen = Isentropic::new(IsentropicConfig::vert_paper(1.0e-3)).unwrap();
    let dir = DirectionalValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap();
    let single = ChamberValve::new(ProportionalValveConfig::mpye_5_1_8_hf()).unwrap();
    let pwm = PwmValve::new(PwmValveConfig::soft_paper()).unwrap();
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

/// Filters, the volume estimator and the trajectories, with changing and
/// invalid periods and missing samples.
fn estimation_paths() -> f64 {
    // Built (and validated) before counting.
    let mut lp1 = LowPass1::new(LowPass1Config { cutoff_hz: 10.0 }).unwrap();
    let mut lp2 = LowPass2::new(LowPass2Config {
        natural_freq_hz: 10.0,
        damping: 0.7,
    })
    .unwrap();
    let mut svf = StateVariableFilter::new(StateVariableFilterConfig { pole_hz: 20.0 }).unwrap();
    let mut reg = RegressorFilter::<f64, 3>::new(RegressorFilterConfig { cutoff_hz: 5.0 }).unwrap();
    let mut vol = VolumeEstimator::new(VolumeEstimatorConfig::<f64>::soft_paper()).unwrap();
    let mut vol32 = VolumeEstimator::new(VolumeEstimatorConfig::<f32>::soft_paper()).unwrap();
    let poly = Poly5::new(Poly5Config::vert_paper()).unwrap();
    let step = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let seq = Piecewise::new(PiecewiseConfig {
        pieces: [
            PieceConfig {
                start_time: 0.0,
                segment: SegmentConfig::Poly5(Poly5Config::vert_paper()),
            },
            PieceConfig {
                start_time: 3.0,
                segment: SegmentConfig::Sine(SineConfig {
                    amplitude: 0.01,
                    frequency_hz: 1.0,
                    phase: 0.0,
                    offset: 0.2,
                }),
            },
        ],
    })
    .unwrap();

    let mut acc = 0.0f64;
    for k in 0..20_000u32 {
        let t = f64::from(k) * 1e-3;
        // Changing and invalid periods too: coefficient recomputation and
        // the hold paths must not allocate either.
        let dt = match k % 7 {
            0 => 2e-3,
            1 => f64::NAN,
            2 => -1.0,
            _ => 1e-3,
        };
        let u = (t * 3.0).sin();
        acc += lp1.update(dt, u);
        acc += lp2.update(dt, u);
        acc += svf.update(dt, u).acc;
        let bad = if k % 5 == 0 { f64::NAN } else { u };
        acc += reg.update(dt, &[u, 2.0 * u, bad]).derivative[0];
        let z = if k % 33 == 0 {
            Some(0.12 + 0.01 * u)
        } else if k % 101 == 0 {
            Some(f64::NAN)
        } else {
            None
        };
        vol.step(1e-3, z);
        vol32.step(1e-3, z.map(|v| v as f32));
        acc += vol.estimate().volume + f64::from(vol32.estimate().volume);
        let s = poly.sample(t);
        acc += s.pos + step.sample(t).jerk + seq.sample(t).vel;
    }
    acc
}

/// Projection adaptation and least squares, including rejected inputs.
fn adaptation_paths() -> f64 {
    let mut proj = Projection::new(ProjectionConfig::diagonal(
        [10.0, 5.0],
        [0.5661, 0.0073],
        [0.575, 0.0684],
        [0.57, 0.03],
    ))
    .unwrap();
    let mut rls = Rls::<f64, 4>::new(RlsConfig {
        lambda: 0.99,
        alpha: 0.5,
        nu: 0.1,
        p0: SVector::from([100.0; 4]),
        p_max: 1.0e3,
        q: 0.0,
        theta_min: SVector::from([-10.0; 4]),
        theta_max: SVector::from([10.0; 4]),
        theta0: SVector::zeros(),
    })
    .unwrap();
    let mut acc = 0.0;
    for k in 0..5_000u32 {
        let t = f64::from(k) * 1e-3;
        let bad = if k % 11 == 0 { f64::NAN } else { 1.0 };
        let tau = SVector::from([t.sin() * bad, (2.0 * t).cos()]);
        acc += proj.update(&tau, 1e-3).estimate[0];
        let phi = SVector::from([1.0, t.sin(), (3.0 * t).cos(), bad]);
        acc += rls.update(&phi, 0.5 * t.sin()).error.abs();
        acc += rls
            .update_continuous(&phi, 0.25, if k % 13 == 0 { -1.0 } else { 1e-3 })
            .error
            .abs();
    }
    acc
}

/// The controllers, with bad measurements and periods mixed in.
fn controller_paths() -> f64 {
    let mut pid = PidPosition::new(PidPositionConfig {
        pid: PidConfig {
            kp: 60.0,
            ki: 100.0,
            kd: 5.0,
            derivative_cutoff_hz: 100.0,
            out_min: 0.0,
            out_max: 10.0,
        },
        offset: 5.0,
        x_min: -0.01,
        x_max: 0.51,
        safe_command: 5.0,
        fault: FaultConfig::default(),
    })
    .unwrap();
    let mut pair = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
    let counter = PressureReference::constant_gauge(2.0e5, 101_325.0);
    let mut acc = 0.0;
    for k in 0..5_000u32 {
        let t = f64::from(k) * 1e-3;
        let m = CylinderMeasurement {
            x: 0.1 + 0.01 * t.sin(),
            v: 0.01 * t.cos(),
            p_a: 3.0e5,
            p_b: counter.p,
            p_s: 6.0e5,
        };
        let mut m2 = m;
        if k % 23 == 0 {
            m2.p_a = f64::NAN;
        }
        let r = SyncPairReference {
            motion: RefSample {
                pos: 0.1,
                vel: 0.0,
                acc: 0.0,
                jerk: 0.0,
            },
            counter,
        };
        let out = pair.update(&[m, m2], &r, 1e-3);
        acc += out.commands[0][0] + out.commands[1][1];
        let x = if k % 17 == 0 {
            f64::NAN
        } else {
            0.2 + 0.01 * t.sin()
        };
        let dt = if k % 19 == 0 { 0.0 } else { 1e-3 };
        acc += pid
            .update(
                &PositionMeasurement { x, v: 0.0 },
                &PositionReference { x: 0.2, v: 0.0 },
                dt,
            )
            .command;
    }
    acc
}

#[test]
fn core_paths_do_not_allocate() {
    // Warm up once outside the measured region (lazy statics of the test
    // harness, stdout buffers).
    // Constructors run inside the measured region too: none of them may
    // allocate either. The quietest of three repetitions must show zero: an
    // allocation in pneu's code would show in every repetition.
    black_box(evaluate_models());
    let stats = quietest(
        3,
        || (),
        |_| {
            let mut sum = 0.0;
            for _ in 0..100 {
                sum += black_box(evaluate_models());
            }
            sum += black_box(estimation_paths());
            sum += black_box(adaptation_paths());
            sum += black_box(controller_paths());
            black_box(sum);
        },
    );
    assert_eq!(
        stats.allocations + stats.reallocations,
        0,
        "allocations in the quietest repetition: {stats:?}"
    );
}
