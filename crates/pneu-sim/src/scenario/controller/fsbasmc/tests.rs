use super::*;
use crate::scenario::builtin::load_builtin;
use crate::scenario::ControllerConfig;

const REFS: [&str; 4] = ["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"];

fn build(
    c: &FsbasmcControllerConfig,
    commands: &[&'static str],
) -> Result<FsbasmcController, SimConfigError> {
    let refs: Vec<String> = REFS.iter().map(|s| (*s).to_owned()).collect();
    let ctx = ControllerContext {
        control_period_s: 1e-3,
        reference_names: &refs,
        plant_signal_names: &["x", "v", "p_a", "p_b"],
        command_names: commands,
        seed: 0,
    };
    FsbasmcController::new(c, &ctx)
}

/// One tick of the adapter: (command, diagnostics, estimates).
fn tick(c: &mut FsbasmcController, x: Option<f64>, r: [f64; 4]) -> (f64, [f64; 24], [f64; 22]) {
    let (mut u, mut d, mut e) = ([0.0], [0.0; 24], [0.0; 22]);
    let meas = [x, Some(2.0e5), Some(1.5e5)];
    c.update(
        &ControlInput {
            t: 0.0,
            reference: &r,
            measurements: &meas,
        },
        &mut ControlOutput {
            commands: &mut u,
            estimates: &mut e,
            diagnostics: &mut d,
        },
    );
    (u[0], d, e)
}

fn diag(name: &str) -> usize {
    FSBASMC_DIAGNOSTICS.iter().position(|(n, _)| *n == name).unwrap()
}

#[test]
fn section_is_the_core_preset_and_the_scenario_retunes_three_keys() {
    assert_eq!(
        FsbasmcControllerConfig::vert_paper().law,
        FsbasmcConfig::vert_paper()
    );
    // vertical-poly is the preset except for the three keys its file
    // documents (basis period, W_F rate, derivative filter, tuned for
    // its single move), with the pressures logged.
    let s = load_builtin("vertical-poly", &[]).unwrap();
    let mut law = FsbasmcConfig::vert_paper();
    law.basis_period_s = 12.0;
    law.eta_f = 300.0;
    law.filter.pole_hz = 300.0;
    assert_eq!(
        s.controller,
        ControllerConfig::Fsbasmc(FsbasmcControllerConfig {
            measure_pressures: true,
            law,
        })
    );
    let c = build(&FsbasmcControllerConfig::vert_paper(), &["u"]).unwrap();
    assert_eq!(c.measurement_names(), ["x"]);
    assert_eq!(c.estimate_names().len(), 22);
    assert_eq!(c.estimate_names()[0], "w_f_c0");
    assert_eq!(c.estimate_names()[11], "w_g_c0");
    let mut with_v = FsbasmcControllerConfig::vert_paper();
    with_v.law.derivatives = DerivativeSource::PositionVelocity;
    with_v.measure_pressures = true;
    let with_v = build(&with_v, &["u"]).unwrap();
    assert_eq!(with_v.measurement_names(), ["x", "v", "p_a", "p_b"]);
}

#[test]
fn errors_name_the_section_key() {
    let ok = FsbasmcControllerConfig::vert_paper();
    let with = |f: &dyn Fn(&mut FsbasmcConfig<f64>)| {
        let mut c = ok;
        f(&mut c.law);
        c
    };
    for (c, key) in [
        (with(&|l| l.filter.pole_hz = 0.0), "law.filter.pole_hz"),
        (with(&|l| l.u_neutral = 11.0), "law.u_neutral"),
        (with(&|l| l.basis_period_s = f64::NAN), "law.basis_period_s"),
        (with(&|l| l.fault.latch_after = 0), "law.fault.latch_after"),
        (with(&|l| l.w_g_initial = 1.0), "law.w_g_initial"),
        (
            with(&|l| l.derivatives = DerivativeSource::Measured),
            "law.derivatives",
        ),
    ] {
        assert_eq!(build(&c, &["u"]).unwrap_err().key, key);
    }
    assert_eq!(build(&ok, &["u_a", "u_b"]).unwrap_err().key, "kind");
    // The reason gives the allowed range and the value.
    let e = build(&with(&|l| l.u_neutral = 11.0), &["u"]).unwrap_err();
    assert_eq!(e.reason, "must be in [u_min, u_max], got 11");
    let e = build(&with(&|l| l.w_f_initial = 2e4), &["u"]).unwrap_err();
    assert_eq!(
        (e.key.as_str(), e.reason.as_str()),
        (
            "law.w_f_initial",
            "must be in [-w_f_max, w_f_max], got 20000"
        )
    );
}

/// The adapter is the core law: same commands, terms and weights, bit
/// for bit, along a noisy error sequence.
#[test]
fn adapter_equals_the_core_law() {
    let mut a = build(&FsbasmcControllerConfig::vert_paper(), &["u"]).unwrap();
    let mut core = Fsbasmc::<f64, 5>::new(FsbasmcConfig::vert_paper()).unwrap();
    for k in 0..400 {
        let t = k as f64 * 1e-3;
        let r = [0.1 * t, 0.1, 0.0, 0.0];
        let x = 0.1 * t - 1e-3 * (7.0 * t).sin() + 1e-7 * ((k * 37 % 11) as f64);
        let (u, d, e) = tick(&mut a, Some(x), r);
        let o = core.update(
            &FsbasmcMeasurement {
                pos: x,
                vel: f64::NAN,
                acc: f64::NAN,
            },
            &FsbasmcReference {
                pos: r[0],
                vel: r[1],
                acc: r[2],
                jerk: r[3],
            },
            1e-3,
        );
        assert_eq!(u, o.command);
        assert_eq!(d[diag("s")], o.diag.s);
        assert_eq!(d[diag("f_hat")], o.diag.f_hat);
        assert_eq!(d[diag("g_hat")], o.diag.g_hat);
        assert_eq!(d[diag("u_applied")], o.diag.u_applied);
        assert_eq!(d[diag("flags")], f64::from(o.diag.flags.0));
        assert_eq!(e[0], core.weights_f().c0);
        assert_eq!(e[5], core.weights_f().cos[4]);
        assert_eq!(e[11], core.weights_g().c0);
        assert_eq!(e[21], core.weights_g().sin[4]);
    }
    assert!(core.weights_f().norm() > 0.0, "the weights adapted");
}

/// A dropout (`None`) is a bad tick for the law: the command is held
/// and flagged; the next good tick's phase has moved by the whole time
/// since the last good one (the Fourier basis keeps time).
#[test]
fn dropout_holds_the_command_and_keeps_time() {
    let mut a = build(&FsbasmcControllerConfig::vert_paper(), &["u"]).unwrap();
    let r = [0.0, 0.0, 0.0, 0.0];
    let mut last = (0.0, 0.0);
    for k in 0..50 {
        let (u, d, _) = tick(&mut a, Some(1e-4 * k as f64), r);
        assert_eq!(d[diag("bad_input")], 0.0);
        last = (u, d[diag("phase")]);
    }
    for _ in 0..2 {
        let (u, d, _) = tick(&mut a, None, r);
        assert_eq!(d[diag("bad_input")], 1.0);
        assert_eq!(u, last.0);
    }
    let (_, d, _) = tick(&mut a, Some(5e-3), r);
    assert_eq!(d[diag("bad_input")], 0.0);
    let w = 2.0 * std::f64::consts::PI / 4.0;
    assert!((d[diag("phase")] - last.1 - 3.0 * w * 1e-3).abs() < 1e-12);
}
