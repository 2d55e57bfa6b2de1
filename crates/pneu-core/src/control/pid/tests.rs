use super::*;
use crate::error::ErrorKind;
use proptest::prelude::*;

fn cfg(kp: f64, ki: f64, kd: f64) -> PidConfig<f64> {
    PidConfig {
        kp,
        ki,
        kd,
        derivative_cutoff_hz: 1.0e9,
        out_min: -10.0,
        out_max: 10.0,
    }
}

#[test]
fn validation_names_the_field() {
    let mut c = cfg(1.0, 1.0, 1.0);
    c.kd = -1.0;
    assert_eq!(
        Pid::new(c).unwrap_err(),
        ConfigError::new("kd", ErrorKind::Negative)
    );
    let mut c = cfg(1.0, 1.0, 1.0);
    c.out_min = 11.0;
    assert_eq!(
        Pid::new(c).unwrap_err(),
        ConfigError::new("out_min", ErrorKind::BoundsReversed)
    );
    let mut p = position_config();
    p.pid.ki = f64::NAN;
    let e = PidPosition::new(p).unwrap_err();
    assert!(e.is_at("pid.ki"), "{e}");
    let mut p = position_config();
    p.offset = 11.0;
    assert!(PidPosition::new(p).unwrap_err().is_at("offset"));
}

/// With an unfiltered derivative the law equals SYNC eq. 39 with
/// ki' = ki T (the sequence starts at e(0) = 0, where eq. 39's sum,
/// which omits e(0), and this law agree).
#[test]
fn matches_sync_paper_eq_39() {
    let (kp, ki, kd, t) = (2.0, 30.0, 0.05, 1.0e-3);
    let mut pid = Pid::new(cfg(kp, ki, kd)).unwrap();
    let e: [f64; 8] = [0.0, 0.01, 0.03, 0.02, -0.01, -0.02, 0.005, 0.0];
    for k in 0..e.len() {
        let out = pid.update(e[k], t);
        let sum: f64 = (0..k).map(|i| e[k - i]).sum();
        let prev = if k == 0 { e[0] } else { e[k - 1] };
        let eq39 = kp * e[k] + ki * t * sum + kd * (e[k] - prev) / t;
        assert!(
            (out.output - eq39).abs() < 1e-12,
            "k = {k}: {} vs {eq39}",
            out.output
        );
    }
}

#[test]
fn integral_accumulates_ki_e_dt() {
    let mut pid = Pid::new(cfg(0.0, 4.0, 0.0)).unwrap();
    let mut out = PidTerms::default();
    for _ in 0..100 {
        out = pid.update(0.5, 1.0e-2);
    }
    assert!((out.i - 4.0 * 0.5 * 1.0).abs() < 1e-12);
}

#[test]
fn derivative_filter_is_first_order() {
    // A ramp e = r t has de/dt = r; through the 10 Hz low-pass the
    // derivative term approaches kd r like 1 - exp(-w t).
    let mut c = cfg(0.0, 0.0, 1.0);
    c.derivative_cutoff_hz = 10.0;
    let mut pid = Pid::new(c).unwrap();
    let (r, dt) = (3.0, 1.0e-3);
    let w = 2.0 * core::f64::consts::PI * 10.0;
    let mut out = PidTerms::default();
    for k in 0..=200 {
        out = pid.update(r * k as f64 * dt, dt);
    }
    // 200 filtered samples of the constant rate r (the first tick has no rate).
    let expected = r * (1.0 - (-w * dt * 200.0).exp());
    assert!((out.d - expected).abs() < 1e-9, "{} vs {expected}", out.d);
}

#[test]
fn anti_windup_stops_the_integral_in_saturation() {
    let mut pid = Pid::new(cfg(1.0, 100.0, 0.0)).unwrap();
    for _ in 0..1000 {
        let out = pid.update(20.0, 1.0e-3);
        assert_eq!(out.output, 10.0);
        assert!(out.saturated);
    }
    // The integral did not run away: it is inside the output limits, so
    // the output leaves saturation as soon as the error turns.
    assert!(pid.integral() <= 10.0);
    let out = pid.update(-15.0, 1.0e-3);
    assert!(out.output < 10.0, "{}", out.output);
}

#[test]
fn retuning_is_bumpless() {
    let mut pid = Pid::new(cfg(1.0, 10.0, 0.0)).unwrap();
    for _ in 0..50 {
        pid.update(0.2, 1.0e-3);
    }
    let before = pid.update(0.0, 1.0e-3).output;
    pid.set_config(cfg(1.0, 40.0, 0.0)).unwrap();
    let after = pid.update(0.0, 1.0e-3).output;
    assert_eq!(before, after);
    assert!(pid.set_config(cfg(-1.0, 1.0, 0.0)).is_err());
    assert_eq!(pid.config().ki, 40.0);
}

#[test]
fn bad_input_leaves_the_state_alone() {
    let mut pid = Pid::new(cfg(1.0, 10.0, 1.0)).unwrap();
    pid.update(0.3, 1.0e-3);
    let i = pid.integral();
    for (e, dt) in [
        (f64::NAN, 1e-3),
        (0.3, 0.0),
        (0.3, -1.0),
        (0.3, f64::NAN),
        (f64::INFINITY, 1e-3),
    ] {
        let out = pid.update(e, dt);
        assert_eq!(pid.integral(), i);
        assert!(out.output.is_finite());
    }
}

fn position_config<T: Real>() -> PidPositionConfig<T> {
    PidPositionConfig::mpye_dgpil_25_500(T::of(60.0), T::of(120.0), T::of(8.0), T::of(100.0))
}

/// Plant x'' = g (u - 5) - c v - d with a constant disturbance d: the
/// integral removes the steady-state error; commands stay in [0, 10].
fn run_closed_loop<T: Real>() -> (T, T) {
    let mut c = PidPosition::new(position_config::<T>()).unwrap();
    let (g, damp, d) = (T::of(2.0), T::of(5.0), T::of(0.3));
    let dt = T::of(1.0e-3);
    let (mut x, mut v) = (T::of(0.1), T::zero());
    let target = T::of(0.2);
    let mut max_u_dev = T::zero();
    for _ in 0..8000 {
        let out = c.update(
            &PositionMeasurement { x, v },
            &PositionReference {
                x: target,
                v: T::zero(),
            },
            dt,
        );
        assert!(out.command >= T::zero() && out.command <= T::of(10.0));
        max_u_dev = max_u_dev.max((out.command - T::of(5.0)).abs());
        // 10 explicit Euler substeps per tick, command held.
        let h = dt / T::of(10.0);
        for _ in 0..10 {
            let a = g * (out.command - T::of(5.0)) - damp * v - d;
            x += v * h;
            v += a * h;
        }
    }
    (x - target, max_u_dev)
}

#[test]
fn closed_loop_reaches_the_target_despite_a_constant_disturbance() {
    let (e64, u64_) = run_closed_loop::<f64>();
    assert!(e64.abs() < 1e-5, "f64 error {e64}");
    assert!(u64_ > 0.0);
    let (e32, _) = run_closed_loop::<f32>();
    assert!(e32.abs() < 1e-4, "f32 error {e32}");
}

#[test]
fn faults_hold_the_integral_and_recover_without_a_jump() {
    let mut c = PidPosition::new(position_config()).unwrap();
    let r = PositionReference { x: 0.2, v: 0.0 };
    let m = PositionMeasurement { x: 0.19, v: 0.0 };
    let mut last = 0.0;
    for _ in 0..10 {
        last = c.update(&m, &r, 1e-3).command;
    }
    let i = c.pid.integral();
    let bad = c.update(
        &PositionMeasurement {
            x: f64::NAN,
            v: 0.0,
        },
        &r,
        1e-3,
    );
    assert_eq!(bad.command, last);
    assert!(bad.flags.contains(FaultFlags::BAD_MEASUREMENT));
    assert!(c.update(&m, &r, 0.0).flags.contains(FaultFlags::BAD_PERIOD));
    let latched = c.update(&PositionMeasurement { x: 9.0, v: 0.0 }, &r, 1e-3);
    assert!(latched.flags.contains(FaultFlags::LATCHED));
    assert_eq!(latched.command, 5.0);
    assert_eq!(c.pid.integral(), i);
    let back = c.update(&m, &r, 1e-3);
    assert!(back.flags.contains(FaultFlags::RECOVERING));
    // First of 20 ramp steps from the safe command towards the law (which
    // has integrated one more tick, ki e dt = 1.2e-3, since `last`).
    let law = last + 120.0 * 0.01 * 1e-3;
    assert!(
        ((back.command - 5.0) - (law - 5.0) / 20.0).abs() < 1e-9,
        "{}",
        back.command
    );
}

proptest! {
    #[test]
    fn commands_are_finite_and_inside_limits(
        xs in proptest::collection::vec((prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY, prop::num::f64::ANY), 1..40)
    ) {
        let mut c = PidPosition::new(position_config()).unwrap();
        for (x, v, r, dt) in xs {
            let out = c.update(&PositionMeasurement { x, v }, &PositionReference { x: r, v: 0.0 }, dt);
            prop_assert!(out.command.is_finite());
            prop_assert!((0.0..=10.0).contains(&out.command));
            prop_assert!(c.pid.integral().is_finite());
        }
    }
}
