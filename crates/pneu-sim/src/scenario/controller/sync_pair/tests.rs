use super::*;
use crate::scenario::ControllerConfig;

fn ctx_names() -> (Vec<String>, Vec<&'static str>) {
    let reference = ["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"]
        .iter()
        .map(|s| (*s).to_owned())
        .collect();
    (reference, COMMANDS.to_vec())
}

fn build(config: &SyncPairControllerConfig) -> Result<SyncPairController, SimConfigError> {
    let (reference, commands) = ctx_names();
    SyncPairController::new(
        config,
        &ControllerContext {
            control_period_s: 1e-3,
            reference_names: &reference,
            plant_signal_names: &[],
            command_names: &commands,
            seed: 0,
        },
    )
}

/// The SYNC section as parsed from TOML text.
fn section() -> toml::Table {
    let c = SyncPairControllerConfig::sync_paper();
    let mut t = toml::Table::try_from(&c).unwrap();
    t.insert("kind".into(), toml::Value::String("sync_pair".into()));
    toml::from_str(&toml::to_string(&t).unwrap()).unwrap()
}

#[test]
fn the_section_round_trips_and_unknown_keys_are_named() {
    let c: ControllerConfig = crate::config::deserialize(section()).unwrap();
    assert_eq!(
        c,
        ControllerConfig::SyncPair(Box::new(SyncPairControllerConfig::sync_paper()))
    );
    // A misspelt key deep inside pneu-core's config.
    let mut t = section();
    t["pair"]["cylinder2"]["motion"]["gains"]
        .as_table_mut()
        .unwrap()
        .insert("k9".into(), toml::Value::Float(1.0));
    let e = crate::config::deserialize::<ControllerConfig>(t).unwrap_err();
    assert_eq!(e.key, "pair.cylinder2.motion.gains.k9");
    assert!(
        e.reason.starts_with("is not a known key (expected one of "),
        "{e}"
    );
    assert!(e.reason.contains("`k1`"), "{e}");
    let mut t = section();
    t.insert("bogus".into(), toml::Value::Integer(1));
    let e = crate::config::deserialize::<ControllerConfig>(t).unwrap_err();
    assert_eq!(e.key, "bogus");
    // A wrong type names its path.
    let mut t = section();
    t["pair"]["sync"]["pid"]
        .as_table_mut()
        .unwrap()
        .insert("kp".into(), toml::Value::String("x".into()));
    let e = crate::config::deserialize::<ControllerConfig>(t).unwrap_err();
    assert_eq!(e.key, "pair.sync.pid.kp");
}

#[test]
fn validation_names_the_key() {
    let mut c = SyncPairControllerConfig::sync_paper();
    c.pair.cylinder2.motion.gains.k2 = -1.0;
    let e = build(&c).unwrap_err();
    assert_eq!(e.key, "pair.cylinder2.motion.gains.k2", "{e}");
    assert_eq!(e.reason, "must be greater than zero, got -1", "{e}");
    // pneu-core's "outside its allowed range" gets the range and value.
    let mut c = SyncPairControllerConfig::sync_paper();
    c.pair.cylinder1.pressure.valve.flow.b = 1.5;
    let e = build(&c).unwrap_err();
    assert_eq!(e.key, "pair.cylinder1.pressure.valve.flow.b", "{e}");
    assert_eq!(e.reason, "must be in (0, 1), got 1.5", "{e}");
    let mut c = SyncPairControllerConfig::sync_paper();
    c.pair.cylinder1.motion.c_q.rls.p0[0] = -2.0;
    let e = build(&c).unwrap_err();
    assert_eq!(e.key, "pair.cylinder1.motion.c_q.rls.p0", "{e}");
    assert_eq!(e.reason, "must be greater than zero, got [-2]", "{e}");
    let mut c = SyncPairControllerConfig::sync_paper();
    c.counter_pressure_gauge_pa = f64::NAN;
    assert_eq!(build(&c).unwrap_err().key, "counter_pressure_gauge_pa");
    // A plant with other commands, a reference without the jerk.
    let c = SyncPairControllerConfig::sync_paper();
    let (reference, _) = ctx_names();
    let ctx = ControllerContext {
        control_period_s: 1e-3,
        reference_names: &reference,
        plant_signal_names: &[],
        command_names: &["u_a", "u_b"],
        seed: 0,
    };
    let e = SyncPairController::new(&c, &ctx).unwrap_err();
    assert!(e.reason.starts_with("drives the commands"), "{e}");
    let ctx = ControllerContext {
        command_names: &COMMANDS,
        reference_names: &reference[..3],
        ..ctx
    };
    let e = SyncPairController::new(&c, &ctx).unwrap_err();
    assert!(e.reason.contains("x_ref_dddot"), "{e}");
}

/// The adapter maps the measurements, reference and commands exactly as
/// pneu-core's SyncPair takes and gives them, and stays finite on NaN.
#[test]
fn the_adapter_is_the_core_controller() {
    let cfg = SyncPairControllerConfig::sync_paper();
    let mut ctl = build(&cfg).unwrap();
    let mut core = SyncPair::new(cfg.pair).unwrap();
    let n_est = ctl.estimate_names().len();
    let n_diag = ctl.diagnostic_names().len();
    assert_eq!(ctl.measurement_names().len(), 2 * PER);
    assert_eq!((n_est, n_diag), (8, 2 * DIAG_PER + 3));
    let p_atm = cfg.pair.cylinder1.motion.p_atm;
    let counter = PressureReference::constant_gauge(2.0e5, p_atm);
    let (mut cmd, mut est, mut diag) = ([0.0; 4], vec![0.0; n_est], vec![0.0; n_diag]);
    for k in 0..50 {
        let t = k as f64 * 1e-3;
        let x1 = 0.1 + 1e-4 * k as f64;
        let meas = [
            Some(x1),
            Some(0.01),
            Some(3.2e5),
            Some(3.0e5),
            Some(6.0e5),
            Some(0.1),
            Some(0.0),
            Some(3.1e5),
            Some(3.01e5),
            Some(6.0e5),
        ];
        let reference = [0.1 + 1e-4 * k as f64 * 0.5, 0.05, 0.1, 0.0];
        ctl.update(
            &ControlInput {
                t,
                reference: &reference,
                measurements: &meas,
            },
            &mut ControlOutput {
                commands: &mut cmd,
                estimates: &mut est,
                diagnostics: &mut diag,
            },
        );
        let m = |o: usize| CylinderMeasurement {
            x: meas[o].unwrap(),
            v: meas[o + 1].unwrap(),
            p_a: meas[o + 2].unwrap(),
            p_b: meas[o + 3].unwrap(),
            p_s: meas[o + 4].unwrap(),
        };
        let r = SyncPairReference {
            motion: RefSample {
                pos: reference[0],
                vel: reference[1],
                acc: reference[2],
                jerk: reference[3],
            },
            counter,
        };
        let want = core.update(&[m(0), m(PER)], &r, 1e-3);
        assert_eq!(
            cmd,
            [
                want.commands[0][0],
                want.commands[0][1],
                want.commands[1][0],
                want.commands[1][1]
            ]
        );
        assert_eq!(est[2], want.motion[0].diag.c_q);
        assert_eq!(est[7], want.pressure[1].diag.d_p0);
        assert_eq!(diag[0], want.motion[0].diag.z1);
        assert_eq!(diag[5], cmd[0] - 5.0, "du_a from the 5 V neutral");
        assert_eq!(diag[2 * DIAG_PER], want.sync.error);
    }
    // Missing readings keep the last one: the same tick as with the
    // last values given again.
    let mut held = ctl.clone();
    let none = [None; 10];
    let reference = [0.1, 0.0, 0.0, 0.0];
    let mut cmd_held = [0.0; 4];
    held.update(
        &ControlInput {
            t: 0.05,
            reference: &reference,
            measurements: &none,
        },
        &mut ControlOutput {
            commands: &mut cmd_held,
            estimates: &mut est,
            diagnostics: &mut diag,
        },
    );
    let last: Vec<Option<f64>> = ctl.last.iter().map(|v| Some(v.get())).collect();
    ctl.update(
        &ControlInput {
            t: 0.05,
            reference: &reference,
            measurements: &last,
        },
        &mut ControlOutput {
            commands: &mut cmd,
            estimates: &mut est,
            diagnostics: &mut diag,
        },
    );
    assert_eq!(cmd, cmd_held);
    // NaN everywhere: finite commands inside the valve range, flags set.
    let nan = [Some(f64::NAN); 10];
    let bad_ref = [f64::NAN; 4];
    for _ in 0..5 {
        ctl.update(
            &ControlInput {
                t: f64::NAN,
                reference: &bad_ref,
                measurements: &nan,
            },
            &mut ControlOutput {
                commands: &mut cmd,
                estimates: &mut est,
                diagnostics: &mut diag,
            },
        );
        assert!(
            cmd.iter()
                .all(|c| c.is_finite() && (0.0..=10.0).contains(c)),
            "{cmd:?}"
        );
        assert!(diag[DIAG_PER - 1] > 0.0, "cylinder 1 flags");
    }
}
