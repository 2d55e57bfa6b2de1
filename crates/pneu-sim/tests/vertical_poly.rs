//! The `vertical-poly` scenario (VERT section 4): FSBASMC + H-infinity
//! on the vertical cylinder, end to end through the library and through the
//! `pneu-sim` command; the summary keys of the issue, the tracking error
//! against a bound from what was measured, and one MCAP message per channel
//! per tick (read back with the Rust `mcap` reader: the Python `mcap`
//! package is not installed here).

mod cli_support;

use cli_support::{files, run_ok, summary, text};
use pneu_sim::config::Override;
use pneu_sim::log::{LogOptions, McapLogger};
use pneu_sim::scenario::builtin::load_builtin;
use pneu_sim::scenario::{RunOptions, RunSummary, Simulation};
use pneu_testkit::logs::{assert_fields, assert_run_topics, assert_summary_head, topic_fields};

/// The acceptance figure (VERT's experiment): max |x - x_ref|
/// <= 0.9 mm with the default scenario (noise and model mismatch on).
/// Measured with the built-in scenario: 0.556 mm (at t = 0.85 s,
/// mid-move), RMS 0.290 mm, u_rms 0.906 V; the same to 0.01 mm for seeds
/// 7 and 11 and for 10 instead of 20 RK4 substeps. Without adaptation the
/// same loop misses by 36.6 mm (`adaptation_matters`).
const MAX_ERROR_BOUND_M: f64 = 0.9e-3;
/// RMS bound, the measured 0.290 mm plus 30 %.
const RMS_ERROR_BOUND_M: f64 = 0.38e-3;

fn config(sets: &[&str]) -> pneu_sim::scenario::ScenarioConfig {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    load_builtin("vertical-poly", &o).unwrap()
}

fn run(sets: &[&str]) -> RunSummary {
    Simulation::new(&config(sets))
        .unwrap()
        .run_unlogged(RunOptions::default())
        .unwrap()
}

/// Messages per topic and the sorted schema fields per topic.
#[test]
fn library_run_tracks_the_path_within_the_measured_bound() {
    let c = config(&[]);
    assert_eq!(c.ticks(), 3000);
    let sim = Simulation::new(&c).unwrap();
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let s = sim.run(Some(&mut log), RunOptions::default()).unwrap();
    let bytes = log.into_inner().unwrap().into_inner();
    assert_eq!(s.scenario, "vertical-poly");
    assert_eq!(s.ticks, 3000);
    assert!(!s.interrupted);
    let m = &s.metrics;
    println!("vertical-poly metrics: {m:?}");
    for k in [
        "max_abs_error_m",
        "rms_error_m",
        "mean_abs_error_m",
        "u_rms",
        "u_mean_abs",
        "u_total_variation",
        "air_mass_kg",
    ] {
        assert!(m[k].is_finite(), "{k}");
    }
    assert!(m["max_abs_error_m"] < MAX_ERROR_BOUND_M, "{m:?}");
    assert!(m["rms_error_m"] < RMS_ERROR_BOUND_M, "{m:?}");
    assert!(m["mean_abs_error_m"] <= m["rms_error_m"]);
    assert!(m["rms_error_m"] <= m["max_abs_error_m"]);
    // The law acts: the command moves away from neutral, but stays in the
    // valve's +-5 V.
    assert!(m["u_rms"] > 0.1 && m["u_rms"] < 5.0, "{m:?}");
    // The piston ends near the end of the path (200 mm up from 0.1 m).
    assert!((s.final_state["x"] - 0.3).abs() < MAX_ERROR_BOUND_M);
    // One message per channel per tick, with the adapter's fields.
    let (counts, fields) = topic_fields(&bytes);
    assert_run_topics(&counts, 3000);
    let has = |topic: &str, names: &[&str]| assert_fields(&fields, topic, names);
    has("/measurement", &["x", "p_a", "p_b"]);
    has("/command", &["u", "u_applied"]);
    has(
        "/reference",
        &["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"],
    );
    has(
        "/diagnostics",
        &[
            "s",
            "f_hat",
            "g_hat",
            "u_robust",
            "u_jerk",
            "saturated",
            "flags",
        ],
    );
    has("/estimates", &["w_f_c0", "w_f_cos5", "w_g_c0", "w_g_sin5"]);
    assert_eq!(
        fields["/estimates"].len(),
        4 * 5 + 2 + 1,
        "22 weights + t_s"
    );
    // The logged run gives the same numbers as an unlogged one.
    assert_eq!(run(&[]).metrics, s.metrics);
}

/// The adaptation does the tracking: frozen weights (eta_F = eta_G = 0, the
/// robust and derivative terms on W_G(0) alone) miss the path by more than
/// ten times as much (measured: 36.6 mm against 0.556 mm).
#[test]
fn adaptation_matters() {
    let adaptive = run(&[]).metrics["max_abs_error_m"];
    let frozen =
        run(&["controller.law.eta_f=0", "controller.law.eta_g=0"]).metrics["max_abs_error_m"];
    println!(
        "max |e|: adaptive {:.3} mm, frozen {:.3} mm",
        adaptive * 1e3,
        frozen * 1e3
    );
    assert!(frozen > 10.0 * adaptive, "{frozen} vs {adaptive}");
}

/// The documented model mismatch: the plant's true input gain
/// `g = (A / M) d(p_a' - p_b')/du` (from the plant's right-hand side, spool
/// at its target, at rest with the scenario's initial pressures) is 7 to 10
/// times the controller's W_G(0) along the path, and 0.72 times that of the
/// rig the preset was tuned on (2.0 kg, 0.4 l/(s bar)): the ratio of masses
/// times the ratio of conductances, as choked flow predicts.
#[test]
fn documented_model_mismatch() {
    use pneu_sim::plant::cylinder::{
        CylinderModel, CylinderPlantConfig, ValveParams, ValveTopology, PA, PB, SPOOL_A, STATES, X,
    };
    use pneu_sim::rk4::System;
    use pneu_sim::scenario::{ControllerConfig, PlantConfig};
    let c = config(&[]);
    let PlantConfig::Cylinder(p) = &c.plant else {
        panic!("a cylinder plant")
    };
    let ControllerConfig::Fsbasmc(ctrl) = &c.controller else {
        panic!("the fsbasmc controller")
    };
    let rig = CylinderPlantConfig {
        mass: 2.0,
        valve: ValveParams::mpye_5_m5(ValveTopology::FiveThree),
        ..p.clone()
    };
    let gain = |cfg: &CylinderPlantConfig, x: f64| {
        let m = CylinderModel::new(cfg).unwrap();
        let jerk = |u: f64| {
            let input = m.input(&[u]);
            let mut s = [0.0; STATES];
            s[X] = x;
            s[PA] = p.initial.p_a;
            s[PB] = p.initial.p_b;
            s[SPOOL_A] = input.spool_target[0];
            let d = m.derivative(0.0, &s, &input);
            cfg.area * (d[PA] - d[PB]) / cfg.mass
        };
        (jerk(5.1) - jerk(4.9)) / 0.2
    };
    for x in [0.1, 0.2, 0.3] {
        let (g, g_rig) = (gain(p, x), gain(&rig, x));
        println!("x = {x} m: g = {g:.1}, rig {g_rig:.1} m/s^3/V");
        let ratio = g / ctrl.law.w_g_initial;
        assert!((6.5..10.5).contains(&ratio), "{x}: {ratio}");
        let want = (2.0 / p.mass) * (p.valve.conductance_l_per_s_bar / 0.4);
        assert!((g / g_rig - want).abs() < 0.01 * want, "{x}: {}", g / g_rig);
    }
}

#[test]
fn cli_runs_the_scenario_and_writes_the_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_ok(dir.path(), "run vertical-poly --no-log --summary s.json");
    let stdout = text(&out.stdout);
    assert!(stdout.contains("vertical-poly: 3000 ticks"), "{stdout}");
    assert_eq!(
        files(dir.path()),
        ["s.json"],
        "--no-log writes no MCAP file"
    );
    let s = summary(&dir.path().join("s.json"));
    assert_summary_head(&s, "vertical-poly", 3.0, 1000.0);
    // The command gives the library's numbers.
    let lib = run(&[]);
    for k in ["max_abs_error_m", "rms_error_m", "u_rms"] {
        assert_eq!(s["metrics"][k].as_f64().unwrap(), lib.metrics[k], "{k}");
    }
}

#[test]
fn cli_log_has_one_message_per_channel_per_tick() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(
        dir.path(),
        "run vertical-poly --out v.mcap --summary v.json --duration 0.5",
    );
    let bytes = std::fs::read(dir.path().join("v.mcap")).unwrap();
    let (counts, _) = topic_fields(&bytes);
    assert_eq!(counts.len(), 6, "{counts:?}");
    assert!(counts.values().all(|&n| n == 500), "{counts:?}");
}
