use super::*;
use crate::config::Override;
use crate::scenario::builtin::load_builtin;
use crate::scenario::controller::tests::tick_into;
use crate::scenario::{deep_merge, run_cases, RunOptions, ScenarioConfig, Simulation};

const CASES: [&str; 4] = ["a1", "a2", "b1", "b2"];
const MODELS: [&str; 2] = ["fixed", "variable"];

fn scenario(sets: &[&str]) -> ScenarioConfig {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    load_builtin("soft-rotary", &o).unwrap()
}

fn run_all(c: &ScenarioConfig) -> crate::scenario::RunSummary {
    run_cases(c, |_, sim| sim.run_unlogged(RunOptions::default()))
        .unwrap()
        .unwrap()
}

#[test]
fn cases_expand_into_the_eight_runs_with_their_patches() {
    let c = scenario(&[]);
    let runs = c.expand_cases().unwrap();
    let names: Vec<&str> = runs.iter().map(|r| r.0.as_str()).collect();
    let mut want = Vec::new();
    for case in CASES {
        for model in MODELS {
            want.push(format!("{case}.{model}"));
        }
    }
    assert_eq!(names, want);
    for (name, r) in &runs {
        assert!(r.cases.is_empty());
        let crate::scenario::ControllerConfig::SoftRotary(ctrl) = &r.controller else {
            panic!("{name}: not the soft-rotary controller");
        };
        let fixed = name.ends_with("fixed");
        assert_eq!(
            ctrl.volume_mode,
            if fixed {
                VolumeModeKind::Fixed
            } else {
                VolumeModeKind::Variable
            }
        );
        let crate::scenario::PlantConfig::SoftRotary(p) = &r.plant else {
            panic!("{name}: not the soft-rotary plant");
        };
        let loaded = name.starts_with('b');
        assert_eq!(p.load, if loaded { 0.5 } else { 0.0 }, "{name}");
        let kinds: Vec<String> = r.faults.iter().map(|f| format!("{:?}", f.kind)).collect();
        let expected = match &name[..2] {
            "a2" | "b2" => 1,
            _ => 0,
        };
        assert_eq!(r.faults.len(), expected, "{name}: {kinds:?}");
        // Everything not patched is the base file's.
        assert_eq!(r.reference, c.reference);
        assert_eq!(r.sensors, c.sensors);
        assert_eq!(ctrl.law.k_p, 1.5e3 * 180.0 / std::f64::consts::PI);
    }
}

#[test]
fn deep_merge_merges_tables_and_replaces_the_rest() {
    let mut base: toml::Table =
        toml::from_str("a = 1\nl = [1, 2]\n[t]\nx = 1\ny = 2\n[t.u]\nz = 3\n").unwrap();
    let patch: toml::Table = toml::from_str("l = [3]\n[t]\ny = 5\n[t.u]\nw = 4\n").unwrap();
    deep_merge(&mut base, &patch);
    let want: toml::Table =
        toml::from_str("a = 1\nl = [3]\n[t]\nx = 1\ny = 5\n[t.u]\nz = 3\nw = 4\n").unwrap();
    assert_eq!(base, want);
}

#[test]
fn a_bad_case_patch_names_its_key() {
    let mut c = scenario(&[]);
    let patch: toml::Table = toml::from_str("controller = { law = { k = -1.0 } }").unwrap();
    c.cases.insert("a1.fixed".into(), patch);
    let cfg = c.expand_cases().unwrap();
    let (_, a1) = cfg.iter().find(|x| x.0 == "a1.fixed").unwrap();
    let e = Simulation::new(a1).unwrap_err();
    assert_eq!(e.key, "controller.law.k");
    let e = run_cases(&c, |_, s| s.run_unlogged(RunOptions::default())).unwrap_err();
    assert_eq!(e.key, "cases.a1.fixed.controller.law.k");
    let patch: toml::Table = toml::from_str("controller = { volume_mode = \"rigid\" }").unwrap();
    c.cases.insert("a1.fixed".into(), patch);
    let e = c.expand_cases().unwrap_err();
    assert!(
        e.key.starts_with("cases.a1.fixed.controller"),
        "{}: {}",
        e.key,
        e.reason
    );
    c.cases.remove("a1.fixed");
    c.cases.insert("bad name".into(), toml::Table::new());
    assert_eq!(c.expand_cases().unwrap_err().key, "cases");
}

/// Short runs (4.5 s per case: the a2 disturbance from 2 s, the b2 load step at 4 s) end to end: all 48 Table I keys, finite
/// and in plausible ranges; the fixed-volume model ignores the ToF, so
/// its a1 and a2 runs are identical, while the variable-volume a2 run
/// sees the disturbance; the b2 load step is recorded.
#[test]
fn short_scenario_gives_every_metric_key() {
    let c = scenario(&["duration_s=4.5"]);
    let s = run_all(&c);
    for case in CASES {
        for model in MODELS {
            for k in TABLE_I_METRICS {
                let key = format!("{case}.{model}.{k}");
                let v = s.metrics.get(&key).copied().unwrap_or(f64::NAN);
                assert!(v.is_finite() && v >= 0.0, "{key} = {v}");
            }
            let pwm = s.metrics[&format!("{case}.{model}.pwm_rms")];
            assert!(pwm > 0.0 && pwm <= 1.0, "{case}.{model}: {pwm}");
        }
    }
    let m = |k: &str| s.metrics[k];
    assert_eq!(m("a1.fixed.pwm_rms"), m("a2.fixed.pwm_rms"));
    assert_ne!(m("a1.variable.pwm_rms"), m("a2.variable.pwm_rms"));
    assert_eq!(s.ticks, 8 * 4500);
    assert!(s
        .faults
        .iter()
        .any(|f| format!("{f:?}").contains("load_step")));
}

#[test]
fn config_validation_names_the_key() {
    let ok = SoftRotaryControllerConfig::soft_paper(VolumeModeKind::Fixed);
    assert!(ok.core_config().is_ok());
    let with = |f: &dyn Fn(&mut SoftRotaryControllerConfig)| {
        let mut c = ok;
        f(&mut c);
        c.core_config().unwrap_err()
    };
    let e = with(&|c| c.law.valve.k_c1 = 0.6 * pneu_core::consts::L_PER_S_BAR);
    assert_eq!(e.key, "law.valve.k_c1");
    assert!(e
        .reason
        .starts_with("must be in [gamma_min[0], gamma_max[0]]"));
    assert_eq!(with(&|c| c.law.p_d_max = 1.0e4).key, "law.p_d_min");
    assert_eq!(with(&|c| c.law.epsilon = f64::NAN).key, "law.epsilon");
    assert_eq!(with(&|c| c.tof_std = 0.0).key, "tof_std");
    let e = with(&|c| c.law.volume = VolumeMode::Fixed { volume: 1e-5 });
    assert_eq!(e.key, "law.volume");
    // The file's controller is the paper's preset but for the fixed volume,
    // the rotation lag and the integral gain the scenario states.
    let c = scenario(&[]);
    let crate::scenario::ControllerConfig::SoftRotary(f) = c.controller else {
        panic!()
    };
    let mut want = SoftRotaryControllerConfig::soft_paper(VolumeModeKind::Variable);
    want.fixed_volume = 1.45e-5;
    want.law.rotation_lag = 0.05;
    want.law.k_i = 343774.6770784939;
    assert_eq!(*f, want);
}

/// `volume_source` picks the variable-volume model's estimator: the
/// encoder + ToF one by default, SOFT's ToF-only one on request; the fixed
/// mode ignores it; an unknown source is refused naming the key.
#[test]
fn volume_source_selects_the_estimator() {
    let core = |sets: &[&str]| {
        let c = scenario(sets);
        let crate::scenario::ControllerConfig::SoftRotary(f) = c.controller else {
            panic!()
        };
        f.core_config().unwrap().volume
    };
    assert!(matches!(core(&[]), VolumeMode::Fused(_)));
    assert!(matches!(
        core(&["controller.volume_source=tof"]),
        VolumeMode::Variable(_)
    ));
    let VolumeMode::Fused(v) = core(&["controller.tof_std=0.005"]) else {
        panic!()
    };
    assert_eq!(v.tof.distance_std, 0.005);
    assert!(matches!(
        core(&["controller.volume_mode=fixed"]),
        VolumeMode::Fixed { volume } if volume == 1.45e-5
    ));
    let o = [Override::parse("controller.volume_source=encoder").unwrap()];
    let e = load_builtin("soft-rotary", &o).unwrap_err();
    assert!(format!("{e}").contains("volume_source"), "{e}");
}

/// The adapter on its own: measurements are held across `None` (the
/// ToF's `None` goes through as "no sample"), the duties go to `u1`,
/// `u2` (at most one open), `pwm` is their sum, the estimates are the
/// core's `^gamma`, and the fixed-volume mode reports its constant
/// volume.
#[test]
fn adapter_maps_measurements_commands_and_diagnostics() {
    let names = ["theta_ref".to_owned(), "theta_ref_dot".to_owned()];
    let plant = ["pressure", "theta", "tof", "p_reg"];
    let ctx = ControllerContext {
        control_period_s: 1e-3,
        reference_names: &names,
        plant_signal_names: &plant,
        command_names: &["u1", "u2"],
        seed: 0,
    };
    for mode in [VolumeModeKind::Fixed, VolumeModeKind::Variable] {
        let cfg = SoftRotaryControllerConfig::soft_paper(mode);
        let mut c = SoftRotaryController::new(&cfg, &ctx).unwrap();
        let mut core = SoftRotary::new(cfg.core_config().unwrap()).unwrap();
        assert_eq!(c.measurement_names(), ["theta", "pressure", "p_reg", "tof"]);
        let diag = c.diagnostic_names();
        let at = |n: &str| diag.iter().position(|d| d == n).unwrap();
        let (mut cmd, mut est, mut dg) = ([0.0; 2], [0.0; 2], vec![0.0; diag.len()]);
        let p0 = 1.3e5;
        for k in 0..200 {
            let t = k as f64 * 1e-3;
            // theta and pressure arrive on even ticks only, ToF every 33.
            let th = 0.4 + 0.1 * t;
            let p = p0 + 1e4 * t;
            let fresh = k % 2 == 0;
            let meas = [
                fresh.then_some(th),
                fresh.then_some(p),
                Some(2.0e5),
                (k % 33 == 0).then_some(0.1),
            ];
            let reference = [0.5, 0.2];
            tick_into(&mut c, t, &reference, &meas, &mut cmd, &mut est, &mut dg);
            // The same tick by hand on the core controller.
            let held = if fresh { k } else { k - 1 } as f64 * 1e-3;
            let o = core.update(
                &SoftRotaryMeasurement {
                    theta_rad: 0.4 + 0.1 * held,
                    pressure: p0 + 1e4 * held,
                    p_reg: 2.0e5,
                    tof_distance: (k % 33 == 0).then_some(0.1),
                },
                &SoftRotaryReference {
                    theta_rad: 0.5,
                    theta_rate_rad_s: 0.2,
                    theta_accel_rad_s2: Default::default(),
                },
                1e-3,
            );
            assert_eq!(cmd, [o.u1, o.u2], "tick {k}");
            assert!(cmd[0] == 0.0 || cmd[1] == 0.0);
            assert_eq!(dg[at("pwm")], o.u1 + o.u2);
            assert_eq!(dg[at("p_d")], o.diag.p_d);
            assert_eq!(dg[at("s")], o.diag.s);
            assert_eq!(est, o.diag.gamma_hat);
            if mode == VolumeModeKind::Fixed {
                assert_eq!(dg[at("volume")], cfg.fixed_volume);
                assert_eq!(dg[at("tof_outcome")], 0.0);
            } else if k % 33 == 0 {
                assert_ne!(dg[at("tof_outcome")], 0.0);
            }
        }
    }
}
