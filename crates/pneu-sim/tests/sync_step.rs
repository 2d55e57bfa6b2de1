//! The sync-step scenario (SYNC section IV) through the library: the
//! acceptance bounds with noise and model mismatch on, the
//! ablations (adaptation off, synchronisation off) and the MCAP log (one
//! message per channel per tick, the estimates and diagnostics logged).

mod common;

use common::adaptation_off;
use pneu_sim::config::Override;
use pneu_sim::log::{LogOptions, McapLogger};
use pneu_sim::scenario::builtin::{load_builtin, DEFAULT_SCENARIO};
use pneu_sim::scenario::{RunOptions, RunSummary, Simulation};
use pneu_testkit::logs::{assert_fields, assert_run_topics, topic_fields};

fn run(sets: &[String]) -> RunSummary {
    let o: Vec<Override> = sets.iter().map(|s| Override::parse(s).unwrap()).collect();
    Simulation::new(&load_builtin("sync-step", &o).unwrap())
        .unwrap()
        .run_unlogged(RunOptions::default())
        .unwrap()
}

/// `[cyl1 max, cyl2 max, sync max, cyl1 rms, cyl2 rms, sync rms]` [m].
fn errors(s: &RunSummary) -> [f64; 6] {
    let m = |k: &str| s.metrics[k];
    [
        m("cyl1.max_abs_error_m"),
        m("cyl2.max_abs_error_m"),
        m("sync.max_abs_error_m"),
        m("cyl1.rms_error_m"),
        m("cyl2.rms_error_m"),
        m("sync.rms_error_m"),
    ]
}

#[test]
fn sync_step_is_the_default_and_meets_the_papers_figures() {
    assert_eq!(DEFAULT_SCENARIO, "sync-step");
    let s = run(&[]);
    assert_eq!(s.ticks, 4000);
    assert!(!s.interrupted);
    let e = errors(&s);
    println!("sync-step: {e:?}");
    // Acceptance (SYNC's experimental figures).
    assert!(e[0] <= 3.2e-3 && e[1] <= 3.2e-3, "tracking {e:?}");
    assert!(e[2] <= 3.3e-3, "synchronisation {e:?}");
    // Both arrive: within 1 mm of 0.3 m after 4 s.
    assert!((s.final_state["cyl1_x"] - 0.3).abs() < 1e-3);
    assert!((s.final_state["cyl2_x"] - 0.3).abs() < 1e-3);
    for k in [
        "cyl1.u_rms",
        "cyl2.u_rms",
        "cyl1.air_mass_kg",
        "cyl2.air_mass_kg",
    ] {
        assert!(s.metrics[k] > 0.0, "{k}");
    }
    // The heavier, stickier cylinder 2 needs more valve input.
    assert!(s.metrics["cyl2.u_rms"] > s.metrics["cyl1.u_rms"]);
    // Same seed, same numbers.
    assert_eq!(run(&[]).metrics, s.metrics);
}

#[test]
fn without_adaptation_the_errors_are_clearly_larger() {
    let on = errors(&run(&[]));
    let off = errors(&run(&adaptation_off()));
    println!("adaptation on {on:?}\nadaptation off {off:?}");
    // Each cylinder's max and RMS tracking error at least doubles; the
    // synchronisation error grows too.
    for i in [0, 1, 3, 4] {
        assert!(off[i] > 2.0 * on[i], "{i}: on {on:?} off {off:?}");
    }
    assert!(off[2] > on[2] && off[5] > on[5], "on {on:?} off {off:?}");
    // Without adaptation the paper's figures are not met.
    assert!(off[0].max(off[1]) > 3.2e-3, "{off:?}");
}

/// The synchronisation PID off (kp = ki = kd = 0) against on, same
/// scenario, noise seeds 0 and 1.
fn sync_off() -> Vec<String> {
    ["kp", "ki", "kd"]
        .iter()
        .map(|g| format!("controller.pair.sync.pid.{g}=0"))
        .collect()
}

/// SYNC adds the synchronisation PID "for further reducing the
/// synchronisation error": with it, the max synchronisation error is at
/// most 0.6 times and its RMS at most 0.9 times what the same scenario
/// gives with the PID off (measured, seed 0: max 0.939 against 2.179 mm,
/// RMS 0.294 against 0.371 mm; seed 1: 1.067 / 2.189 mm, 0.280 / 0.395 mm),
/// and each cylinder still meets the paper's 3.2 mm.
#[test]
fn the_synchronisation_pid_reduces_the_synchronisation_error() {
    for seed in [0, 1] {
        let seed_set = format!("seed={seed}");
        let on = errors(&run(std::slice::from_ref(&seed_set)));
        let mut off_sets = sync_off();
        off_sets.push(seed_set);
        let off = errors(&run(&off_sets));
        println!("seed {seed}: sync on {on:?}\n        sync off {off:?}");
        assert!(on[2] < 0.6 * off[2], "max: on {on:?} off {off:?}");
        assert!(on[5] < 0.9 * off[5], "rms: on {on:?} off {off:?}");
        assert!(on[0] <= 3.2e-3 && on[1] <= 3.2e-3, "{on:?}");
        // The PID acted: the errors differ.
        assert_ne!(on, off);
    }
}

#[test]
fn the_log_has_one_message_per_channel_per_tick_with_estimates() {
    let o = [Override::parse("duration_s=0.5").unwrap()];
    let sim = Simulation::new(&load_builtin("sync-step", &o).unwrap()).unwrap();
    let mut log =
        McapLogger::from_writer(std::io::Cursor::new(Vec::new()), LogOptions::default()).unwrap();
    let s = sim.run(Some(&mut log), RunOptions::default()).unwrap();
    assert_eq!(s.ticks, 500);
    let bytes = log.into_inner().unwrap().into_inner();
    let (counts, fields) = topic_fields(&bytes);
    assert_run_topics(&counts, 500);
    let has = |topic: &str, names: &[&str]| assert_fields(&fields, topic, names);
    has(
        "/estimates",
        &[
            "cyl1_d_f0",
            "cyl1_d_pa0",
            "cyl1_c_q",
            "cyl1_d_p0",
            "cyl2_d_f0",
            "cyl2_c_q",
        ],
    );
    has(
        "/diagnostics",
        &[
            "cyl1_z1",
            "cyl1_z2",
            "cyl1_z3",
            "cyl2_z3",
            "e_s",
            "u_s",
            "sync_held",
            "cyl2_flags",
        ],
    );
    has(
        "/command",
        &[
            "cyl1_valve_a",
            "cyl1_valve_b",
            "cyl2_valve_a",
            "cyl2_valve_b",
        ],
    );
    has("/plant", &["cyl1_x", "cyl2_x", "cyl1_p_b", "cyl2_p_a"]);
    has(
        "/reference",
        &["x_ref", "x_ref_dot", "x_ref_ddot", "x_ref_dddot"],
    );
}
