extern crate std;
use super::*;
use crate::consts::P_ATM;
use crate::control::arc_motion::test_plant::{Plant, PlantConfig};
use crate::error::ErrorKind;
use crate::trajectory::{SmoothStep, SmoothStepConfig, Trajectory};

fn counter() -> PressureReference<f64> {
    PressureReference::constant_gauge(2.0e5, P_ATM)
}

/// Two cylinders with clearly different friction and mass run SYNC's
/// step; returns (max |e_x1|, max |e_x2|, max |e_s|) after checking the
/// command limits at every tick. The plants are f64 (the physics); the
/// controllers run in `T`, seeing the measurements rounded to `T` (for
/// `T = f64` the conversions are the identity).
fn run<T: Real>(config: SyncPairConfig<T>, duration: f64) -> (f64, f64, f64) {
    let mut pair = SyncPair::new(config).unwrap();
    let traj = SmoothStep::new(SmoothStepConfig::sync_paper()).unwrap();
    let pb = counter();
    let mut c1 = PlantConfig::sync_paper();
    let mut c2 = PlantConfig::sync_paper();
    // Cylinder 2: 60 % more Coulomb and static friction, 30 % more mass,
    // 15 % weaker valves (the paper saw clearly different friction).
    c2.friction.f_d *= 1.6;
    c2.friction.f_s *= 1.6;
    c2.mass *= 1.3;
    c2 = c2.scale_conductance(0.85);
    c1.friction.f_v *= 0.8;
    let mut plants = [
        Plant::new(c1, [0.0, 0.0, pb.p, pb.p]),
        Plant::new(c2, [0.0, 0.0, pb.p, pb.p]),
    ];
    let to_t = |m: CylinderMeasurement<f64>| CylinderMeasurement {
        x: T::of(m.x),
        v: T::of(m.v),
        p_a: T::of(m.p_a),
        p_b: T::of(m.p_b),
        p_s: T::of(m.p_s),
    };
    let reference_at = |t: f64| {
        let r = traj.sample(t);
        SyncPairReference {
            motion: RefSample::of(r),
            counter: PressureReference {
                p: T::of(pb.p),
                rate: T::of(pb.rate),
            },
        }
    };
    let measure = |plants: &[Plant<f64>; 2]| [to_t(plants[0].measure()), to_t(plants[1].measure())];
    // Start chamber A at the virtual pressure of the first tick.
    let probe = { pair }.update(&measure(&plants), &reference_at(0.0), T::of(1e-3));
    plants[0].state[2] = probe.motion[0].diag.p_ad.to_f64();
    plants[1].state[2] = probe.motion[1].diag.p_ad.to_f64();
    let n = (duration / 1e-3) as usize;
    let (mut e1, mut e2, mut es) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..n {
        let t = i as f64 * 1e-3;
        let r = reference_at(t);
        let out = pair.update(&measure(&plants), &r, T::of(1e-3));
        let u = out.commands.map(|c| c.map(|u| u.to_f64()));
        for cmd in u.iter().flatten() {
            assert!(
                cmd.is_finite() && (0.0..=10.0).contains(cmd),
                "t {t}: {cmd}"
            );
        }
        let x_d = traj.sample(t).pos;
        let (x1, x2) = (plants[0].state[0], plants[1].state[0]);
        e1 = e1.max((x1 - x_d).abs());
        e2 = e2.max((x2 - x_d).abs());
        es = es.max((x1 - x2).abs());
        plants[0].advance(u[0][0], u[0][1], 1e-3, 10);
        plants[1].advance(u[1][0], u[1][1], 1e-3, 10);
    }
    (e1, e2, es)
}

/// The paper's pair in `T` for 3 s with and without the synchronising
/// PID: the synchronisation error falls to under 0.7 times the one without,
/// and the paper's experimental figures hold (3.2 mm tracking, 3.3 mm
/// synchronisation). Returns the maxima `(e1, e2, e_s)` with the PID.
fn synchronisation_helps<T: Real>(label: &str) -> (f64, f64, f64) {
    let with = SyncPairConfig::<T>::sync_paper();
    let mut without = with;
    without.sync.pid.kp = T::zero();
    without.sync.pid.ki = T::zero();
    let (a1, a2, a_s) = run(with, 3.0);
    let (b1, b2, b_s) = run(without, 3.0);
    std::println!("{label} with sync: e1 {a1:.3e} e2 {a2:.3e} es {a_s:.3e}; without: e1 {b1:.3e} e2 {b2:.3e} es {b_s:.3e}");
    assert!(a_s < 0.7 * b_s, "sync error with {a_s}, without {b_s}");
    assert!(a1 < 3.2e-3 && a2 < 3.2e-3 && a_s < 3.3e-3);
    (a1, a2, a_s)
}

#[test]
fn synchronisation_reduces_the_synchronisation_error() {
    // Measured: 0.71 mm with, 1.47 mm without.
    synchronisation_helps::<f64>("f64");
}

/// The f32 build of the pair on the same plants for the same 3 s: the
/// f64 test's bounds hold (the only tolerance is that f32 rounding of
/// the measurements, about 1e-7 relative, may move the maxima; the
/// bounds are far from them, see the measured values below).
#[test]
fn f32_synchronisation_reduces_the_synchronisation_error() {
    let (a1, a2, a_s) = synchronisation_helps::<f32>("f32");
    // And the f32 pair tracks like the f64 one: the maxima agree within
    // 1 % of the f64 values (plus 1 um for the rounding of x in f32).
    let (c1, c2, c_s) = run(SyncPairConfig::<f64>::sync_paper(), 3.0);
    for (f32_max, f64_max) in [(a1, c1), (a2, c2), (a_s, c_s)] {
        assert!(
            (f32_max - f64_max).abs() <= 0.01 * f64_max + 1e-6,
            "f32 {f32_max} vs f64 {f64_max}"
        );
    }
}

/// The in-place entry points give exactly what the by-value ones give,
/// whatever the output held before (every field is overwritten), on
/// good ticks, a bad sample and a bad period.
#[test]
fn update_into_equals_update() {
    let pb = counter();
    let garbage = {
        let mut o = SyncPair::new(SyncPairConfig::<f64>::sync_paper())
            .unwrap()
            .update(
                &[CylinderMeasurement::default(); 2],
                &SyncPairReference::default(),
                0.0,
            );
        o.commands = [[f64::NAN; 2]; 2];
        o.motion[0].diag.q_md = 1e30;
        o.pressure[1].diag.z = -7.0;
        o.sync_held = true;
        o
    };
    let mut by_value = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
    let mut in_place = by_value;
    let mut motion = by_value.motion;
    let mut motion_in_place = motion;
    let mut pressure = by_value.pressure;
    let mut pressure_in_place = pressure;
    for k in 0..400u32 {
        let t = f64::from(k) * 1e-3;
        let r = SyncPairReference {
            motion: RefSample {
                pos: 0.1 + 0.02 * (6.0 * t).sin(),
                vel: 0.12 * (6.0 * t).cos(),
                acc: -0.72 * (6.0 * t).sin(),
                jerk: -4.32 * (6.0 * t).cos(),
            },
            counter: pb,
        };
        let m = |dx: f64, dp: f64| CylinderMeasurement {
            x: r.motion.pos + dx,
            v: r.motion.vel,
            p_a: 3.0e5 + dp,
            p_b: pb.p - dp,
            p_s: 6.0e5 + P_ATM,
        };
        let mut meas = [
            m(1e-4 * (37.0 * t).sin(), 2e4 * (11.0 * t).sin()),
            m(-2e-4, 1e4 * (5.0 * t).cos()),
        ];
        if k == 150 {
            meas[1].p_a = f64::NAN;
        }
        let dt = if k == 250 { 0.0 } else { 1e-3 };
        let expected = by_value.update(&meas, &r, dt);
        let mut out = garbage;
        in_place.update_into(&meas, &r, dt, &mut out);
        assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");

        let rm = ArcMotionReference {
            motion: r.motion,
            counter: r.counter,
        };
        let u = 0.3 * (9.0 * t).sin();
        let expected = motion[0].update_with_correction(&meas[0], &rm, dt, u);
        let mut out = garbage.motion[0];
        motion_in_place[0].update_with_correction_into(&meas[0], &rm, dt, u, &mut out);
        assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");
        let expected = pressure[1].update_with_correction(&meas[1], &pb, dt, u);
        let mut out = garbage.pressure[1];
        pressure_in_place[1].update_with_correction_into(&meas[1], &pb, dt, u, &mut out);
        assert_eq!(format!("{out:?}"), format!("{expected:?}"), "tick {k}");
    }
}

#[test]
fn validation_names_the_full_path() {
    let mut c = SyncPairConfig::<f64>::sync_paper();
    c.cylinder2.motion.gains.k2 = -1.0;
    let e = SyncPair::new(c).unwrap_err();
    assert!(e.is_at("cylinder2.motion.gains.k2"), "{e}");
    let mut c = SyncPairConfig::<f64>::sync_paper();
    c.sync.pid.out_min = 2.0;
    let e = SyncPair::new(c).unwrap_err();
    assert!(e.is_at("sync.pid.out_min"), "{e}");
    assert_eq!(e.kind, ErrorKind::BoundsReversed);
    // A rejected retune changes nothing.
    let mut pair = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
    assert!(pair.set_config(c).is_err());
    assert_eq!(pair.config().sync.pid.out_min, -1.0);
}

#[test]
fn a_bad_sample_holds_the_synchronisation_integral() {
    let mut pair = SyncPair::new(SyncPairConfig::<f64>::sync_paper()).unwrap();
    let pb = counter();
    let m = CylinderMeasurement {
        x: 0.1,
        v: 0.0,
        p_a: 3.0e5,
        p_b: pb.p,
        p_s: 6.0e5 + P_ATM,
    };
    let r = SyncPairReference {
        motion: RefSample::at_rest(0.1),
        counter: pb,
    };
    let mut ahead = m;
    ahead.x = 0.102;
    pair.update(&[ahead, m], &r, 1e-3);
    let i = pair.sync.integral();
    assert!(i > 0.0);
    let mut bad = m;
    bad.x = f64::NAN;
    let out = pair.update(&[ahead, bad], &r, 1e-3);
    assert!(out.sync_held);
    assert!(out.flags.contains(FaultFlags::BAD_MEASUREMENT));
    assert_eq!(pair.sync.integral(), i);
    for cmd in out.commands.iter().flatten() {
        assert!(cmd.is_finite());
    }
    let out = pair.update(&[ahead, m], &r, 0.0);
    assert!(out.sync_held);
    assert_eq!(pair.sync.integral(), i);
}

#[test]
fn f32_instantiates_and_runs() {
    let mut pair = SyncPair::new(SyncPairConfig::<f32>::sync_paper()).unwrap();
    let pb = PressureReference::constant_gauge(2.0e5f32, P_ATM as f32);
    let m = CylinderMeasurement {
        x: 0.1f32,
        v: 0.0,
        p_a: 3.0e5,
        p_b: pb.p,
        p_s: 6.0e5 + P_ATM as f32,
    };
    let r = SyncPairReference {
        motion: RefSample {
            pos: 0.1f32,
            vel: 0.0,
            acc: 0.0,
            jerk: 0.0,
        },
        counter: pb,
    };
    let out = pair.update(&[m, m], &r, 1e-3);
    for cmd in out.commands.iter().flatten() {
        assert!(cmd.is_finite() && (0.0..=10.0).contains(cmd));
    }
}
