use super::*;

fn guard(latch_after: u32, recovery_ticks: u32) -> FaultGuard<f64, 2> {
    FaultGuard::new(
        FaultConfig {
            latch_after,
            recovery_ticks,
        },
        [0.0, 5.0],
    )
    .unwrap()
}

#[test]
fn config_is_validated() {
    let cfg = FaultConfig {
        latch_after: 0,
        recovery_ticks: 1,
    };
    assert_eq!(
        FaultGuard::<f64, 1>::new(cfg, [0.0]).unwrap_err(),
        ConfigError::new("fault.latch_after", ErrorKind::NotPositive)
    );
    assert_eq!(
        FaultGuard::<f64, 1>::new(FaultConfig::default(), [f64::NAN]).unwrap_err(),
        ConfigError::new("safe_command", ErrorKind::NotFinite)
    );
}

#[test]
fn holds_then_latches_to_safe_command() {
    let mut g = guard(3, 0);
    assert_eq!(
        g.good_tick([1.0, 2.0], FaultFlags::NONE).command,
        [1.0, 2.0]
    );
    let b1 = g.bad_tick(FaultFlags::BAD_MEASUREMENT);
    assert_eq!(b1.command, [1.0, 2.0]);
    assert!(b1
        .flags
        .contains(FaultFlags::BAD_INPUT | FaultFlags::BAD_MEASUREMENT));
    assert!(!b1.flags.contains(FaultFlags::LATCHED));
    assert_eq!(g.bad_tick(FaultFlags::BAD_PERIOD).command, [1.0, 2.0]);
    let b3 = g.bad_tick(FaultFlags::BAD_PERIOD);
    assert_eq!(b3.command, [0.0, 5.0]);
    assert!(b3.flags.contains(FaultFlags::LATCHED));
    assert!(g.is_latched());
    assert_eq!(g.total_bad(), 3);
}

#[test]
fn recovery_ramps_without_a_jump() {
    let mut g = guard(1, 4);
    g.good_tick([1.0, 1.0], FaultFlags::NONE);
    assert_eq!(g.bad_tick(FaultFlags::BAD_MEASUREMENT).command, [0.0, 5.0]);
    let mut prev = [0.0, 5.0];
    for k in 1..=4 {
        let out = g.good_tick([1.0, 1.0], FaultFlags::NONE);
        assert!(out.flags.contains(FaultFlags::RECOVERING));
        let s = k as f64 / 4.0;
        assert!((out.command[0] - s).abs() < 1e-15);
        assert!((out.command[1] - (5.0 - 4.0 * s)).abs() < 1e-15);
        // Each step moves at most 1/4 of the gap.
        assert!((out.command[1] - prev[1]).abs() <= 1.0 + 1e-12);
        prev = out.command;
    }
    let out = g.good_tick([1.0, 1.0], FaultFlags::NONE);
    assert!(!out.flags.contains(FaultFlags::RECOVERING));
    assert_eq!(out.command, [1.0, 1.0]);
}

#[test]
fn nonfinite_law_output_is_never_passed_on() {
    let mut g = guard(1, 0);
    let out = g.good_tick([f64::NAN, 1.0], FaultFlags::NONE);
    assert_eq!(out.command, [0.0, 5.0]);
    assert!(out
        .flags
        .contains(FaultFlags::NONFINITE_COMMAND | FaultFlags::LATCHED));
}

#[test]
fn period_and_finiteness_checks() {
    assert!(period_ok(1e-3f64));
    assert!(!period_ok(0.0f64));
    assert!(!period_ok(-1e-3f32));
    assert!(!period_ok(f64::NAN));
    assert!(!period_ok(f64::INFINITY));
    assert!(all_finite(&[1.0f64, 2.0]));
    assert!(!all_finite(&[1.0f64, f64::INFINITY]));
}

#[test]
fn retune_clamps_the_held_command_and_the_ramp_start_into_new_limits() {
    let mut g = FaultGuard::<f64, 2>::new(FaultConfig::default(), [5.0, 5.0]).unwrap();
    g.good_tick([0.0, 10.0], FaultFlags::NONE);
    g.retune(FaultConfig::default(), [5.0, 5.0], [2.0, 2.0], [8.0, 8.0])
        .unwrap();
    assert_eq!(g.last_command(), [2.0, 8.0]);
    // A bad tick holds the clamped command; the ramp starts from it.
    assert_eq!(g.bad_tick(FaultFlags::BAD_MEASUREMENT).command, [2.0, 8.0]);
    let ramp = g.good_tick([5.0, 5.0], FaultFlags::NONE).command;
    assert!(ramp.iter().all(|&u| (2.0..=8.0).contains(&u)), "{ramp:?}");
}

#[test]
fn retune_refuses_bad_limits_and_changes_nothing() {
    let mut g = FaultGuard::<f64, 1>::new(FaultConfig::default(), [5.0]).unwrap();
    g.good_tick([1.0], FaultFlags::NONE);
    let before = (g.last_command(), g.safe_command());
    let cfg = FaultConfig::default();
    let err = g.retune(cfg, [5.0], [f64::NAN], [8.0]).unwrap_err();
    assert_eq!(err.field, "limits");
    let err = g.retune(cfg, [5.0], [8.0], [2.0]).unwrap_err();
    assert_eq!(err.field, "limits");
    let err = g.retune(cfg, [9.0], [2.0], [8.0]).unwrap_err();
    assert_eq!(err.field, "safe_command");
    let err = g.retune(cfg, [f64::INFINITY], [2.0], [8.0]).unwrap_err();
    assert_eq!(err.field, "safe_command");
    let bad = FaultConfig {
        latch_after: 0,
        ..cfg
    };
    assert!(g.retune(bad, [5.0], [2.0], [8.0]).is_err());
    assert_eq!((g.last_command(), g.safe_command()), before);
}

#[test]
fn a_shorter_recovery_during_a_ramp_shortens_the_ramp() {
    let mut g = guard(1, 20);
    g.bad_tick(FaultFlags::BAD_MEASUREMENT);
    g.good_tick([1.0, 1.0], FaultFlags::NONE);
    let short = FaultConfig {
        latch_after: 1,
        recovery_ticks: 3,
    };
    g.set_config(short).unwrap();
    let mut ramping = 0;
    for _ in 0..10 {
        let out = g.good_tick([1.0, 1.0], FaultFlags::NONE);
        assert!(out.command.iter().all(|u| u.is_finite()));
        if out.flags.contains(FaultFlags::RECOVERING) {
            ramping += 1;
        }
    }
    assert!(ramping <= 3, "{ramping} ramp ticks after the retune");
    assert_eq!(g.last_command(), [1.0, 1.0]);
}
