//! Config validation matrix through the scenario loader (the
//! TOML and `--set` half).
//!
//! The keys are not listed by hand: every numeric key of every built-in
//! scenario (`pneu-sim show NAME`'s TOML, plus one `[[faults]]` entry of
//! each kind so the fault fields are covered too) is found by walking the
//! parsed file, so a new field is covered as soon as it is in a scenario.
//! Each key gets each bad value that applies to it; the in-process path
//! (`ScenarioConfig::from_toml` with the value as a `--set` override, then
//! `Simulation::new` on every case, which is what `pneu-sim run` does
//! before it creates a file) must reject it with an error naming the key
//! and the allowed range. A handful of real `pneu-sim` invocations then
//! check exit status 2 and that no file is left, in a file and through
//! `--set`.

use pneu_sim::config::Override;
use pneu_sim::scenario::builtin::BUILTIN;
use pneu_sim::scenario::{ScenarioConfig, Simulation};
use pneu_sim::SimConfigError;
use pneu_testkit::logs::file_names;
use std::process::Command;

/// One `[[faults]]` entry of each kind on targets every cylinder scenario
/// has (`x`, `u`, `supply`, `load`), appended to the file before walking.
const FAULTS_CYLINDER: &str = r#"
[[faults]]
kind = "dropout"
target = "x"
start_s = 0.1
end_s = 0.2
[[faults]]
kind = "nan"
target = "x"
start_s = 0.1
end_s = 0.2
[[faults]]
kind = "stuck_sensor"
target = "x"
start_s = 0.1
end_s = 0.2
[[faults]]
kind = "disturbance"
target = "x"
start_s = 0.1
end_s = 0.2
amplitude = 0.001
probability = 0.5
[[faults]]
kind = "supply_drop"
target = "supply"
start_s = 0.1
end_s = 0.2
fraction = 0.5
[[faults]]
kind = "stuck_valve"
target = "u"
start_s = 0.1
end_s = 0.2
value = 5.0
[[faults]]
kind = "load_step"
target = "load"
start_s = 0.1
value = 10.0
"#;

/// The scenario texts of the matrix: every built-in file, and
/// vertical-poly with one fault of each kind (its `faults = []` removed).
fn scenarios() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = BUILTIN
        .iter()
        .map(|b| (b.name.to_owned(), b.toml.to_owned()))
        .collect();
    let vp = BUILTIN.iter().find(|b| b.name == "vertical-poly").unwrap();
    let text = vp
        .toml
        .replace("faults = []", "")
        .replace("[rk4]", &format!("{FAULTS_CYLINDER}\n[rk4]"));
    // [[faults]] must come before the first table that is not an array
    // element; putting the entries before [rk4] keeps them top level.
    v.push(("vertical-poly+faults".to_owned(), text));
    v
}

/// A numeric leaf: its `--set` path and value.
#[derive(Debug, Clone)]
struct Leaf {
    path: String,
    value: toml::Value,
}

fn walk(prefix: &str, v: &toml::Value, out: &mut Vec<Leaf>, tables: &mut Vec<String>) {
    match v {
        toml::Value::Table(t) => {
            tables.push(prefix.to_owned());
            for (k, x) in t {
                if prefix.is_empty() && k == "cases" {
                    continue; // dotted case names cannot be reached by --set
                }
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                walk(&p, x, out, tables);
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                walk(&format!("{prefix}[{i}]"), x, out, tables);
            }
        }
        toml::Value::Integer(_) | toml::Value::Float(_) => out.push(Leaf {
            path: prefix.to_owned(),
            value: v.clone(),
        }),
        _ => {}
    }
}

/// What the loader does with `text` and the overrides: `Ok` when
/// `pneu-sim run` would start running.
fn load(text: &str, overrides: &[Override]) -> Result<(), String> {
    let cfg = ScenarioConfig::from_toml(text, overrides).map_err(|e| e.to_string())?;
    let cases = cfg.expand_cases().map_err(|e| e.to_string())?;
    for (name, c) in &cases {
        Simulation::new(c).map_err(|e: SimConfigError| {
            if name.is_empty() {
                e.to_string()
            } else {
                e.prefixed(&format!("cases.{name}")).to_string()
            }
        })?;
    }
    Ok(())
}

fn set(path: &str, value: &str) -> Override {
    Override::parse(&format!("{path}={value}")).unwrap()
}

/// The key path of an error (`invalid `KEY`: ...`) and its reason.
fn split(e: &str) -> (&str, &str) {
    let rest = e.strip_prefix("invalid `").unwrap_or_else(|| panic!("{e}"));
    let (key, reason) = rest.split_once("`: ").unwrap_or_else(|| panic!("{e}"));
    (key, reason)
}

fn parent(path: &str) -> &str {
    path.rsplit_once('.').map_or("", |(p, _)| p)
}

/// The error names `path`: the key itself, the key under a case prefix
/// (`cases.a1.fixed.plant.b`), the array the element is in, or another key
/// of the same section that the value conflicts with (`u_min` for a
/// `u_max` below it, `u_neutral` outside `[u_min, u_max]`).
fn names(key: &str, path: &str) -> bool {
    let same = |k: &str| {
        k == path
            || path.starts_with(&format!("{k}["))
            || (!parent(path).is_empty() && parent(k) == parent(path))
    };
    if same(key) {
        return true;
    }
    // `cases.NAME.rest` (NAME may hold dots): some tail of it.
    let Some(mut k) = key.strip_prefix("cases.") else {
        return false;
    };
    while let Some((_, rest)) = k.split_once('.') {
        if same(rest) {
            return true;
        }
        k = rest;
    }
    false
}

/// The reason states the rule broken (an allowed range, a type, a known
/// key, an order).
fn states_the_rule(reason: &str) -> bool {
    [
        "must ",
        "invalid type",
        "lower bound exceeds upper bound",
        "is not a known key",
    ]
    .iter()
    .any(|w| reason.contains(w))
}

/// A key path without the names that repeat (cylinder 1 and 2, fault
/// indices, sensor names), for the lists below.
fn normalise(path: &str) -> String {
    let mut p = path
        .replace("cylinder1", "cylinderN")
        .replace("cylinder2", "cylinderN")
        .replace("cyl1", "cylN")
        .replace("cyl2", "cylN");
    if let Some(rest) = p.strip_prefix("faults[") {
        if let Some((_, tail)) = rest.split_once(']') {
            p = format!("faults[i]{tail}");
        }
    }
    if let Some(rest) = p.strip_prefix("sensors.") {
        if let Some((_, field)) = rest.split_once('.') {
            p = format!("sensors.*.{field}");
        }
    }
    p
}

/// Keys where a negative value is a valid setting (signed quantities:
/// offsets, positions, velocities, loads, gravity along the axis, valve
/// voltages, bounds of signed estimates and their initial values) or is
/// clamped by pneu-core's documented projection (`rls.theta0`: "starts
/// from theta0 clamped into the bounds"). A controller's lower output
/// limit is here only where the plant's actuator range goes below 0 (the
/// reference cylinder's [-1, 1]; the 0-10 V valves reject -1). The test fails if a key is
/// accepted with -1 and is not here, or is here and rejected: the list
/// cannot go stale.
const NEGATIVE_OK: &[&str] = &[
    "controller.law.pos_min",
    "controller.law.w_f_initial",
    "controller.pair.cylinderN.motion.c_q.rls.theta0[0]",
    "controller.pair.cylinderN.motion.d_f0.initial",
    "controller.pair.cylinderN.motion.d_f0.max",
    "controller.pair.cylinderN.motion.d_f0.min",
    "controller.pair.cylinderN.motion.d_pa0.initial",
    "controller.pair.cylinderN.motion.d_pa0.max",
    "controller.pair.cylinderN.motion.d_pa0.min",
    "controller.pair.cylinderN.motion.external_force",
    "controller.pair.cylinderN.pressure.adaptation.initial",
    "controller.pair.cylinderN.pressure.adaptation.max",
    "controller.pair.cylinderN.pressure.adaptation.min",
    "controller.pair.sync.pid.out_max",
    "controller.pair.sync.pid.out_min",
    "controller.u_min",
    "faults[i].value",
    "plant.cylN.gravity",
    "plant.cylN.initial.v",
    "plant.cylN.load",
    "plant.cylN.valve.u_min",
    "plant.friction.coulomb_levels[0][0]",
    "plant.friction.static_levels[0][0]",
    "plant.gravity",
    "plant.initial.v",
    "plant.load",
    "plant.valve.u_min",
    "reference.amplitude",
    "reference.end",
    "reference.offset",
    "reference.phase",
    "reference.start",
];

/// Keys where zero is a valid setting besides those of [`NEGATIVE_OK`]
/// (each of which takes 0 as well): gains, rates, noise,
/// resolution, delays and leakages that may be off (0 = none), positions
/// at the end of the stroke, a fault at t = 0 or a supply to atmosphere,
/// `plant.tof_per_rad` (a ToF that does not see the rotation: a
/// fixed-volume actuator, deliberately allowed), `plant.tof_per_pa` (a
/// rigid wall) and `controller.law.rotation_lag` (SOFT's static
/// feedforward).
const ZERO_ALSO_OK: &[&str] = &[
    "controller.kd",
    "controller.kp",
    "controller.law.delta_v_max",
    "controller.law.eta_f",
    "controller.law.eta_g",
    "controller.law.fault.recovery_ticks",
    "controller.law.integral_limit",
    "controller.law.k_i",
    "controller.law.k_p",
    "controller.law.leakage",
    "controller.law.pos_max",
    "controller.law.rotation_lag",
    "controller.law.switch_band",
    "controller.law.u_min",
    "controller.law.u_neutral",
    "controller.law.w_f_max",
    "controller.law.w_g_harmonic_max",
    "controller.pair.cylinderN.motion.c_q.min_excitation",
    "controller.pair.cylinderN.motion.c_q.rls.alpha",
    "controller.pair.cylinderN.motion.c_q.rls.nu",
    "controller.pair.cylinderN.motion.c_q.rls.q",
    "controller.pair.cylinderN.motion.cylinder.dead_length",
    "controller.pair.cylinderN.motion.fault.recovery_ticks",
    "controller.pair.cylinderN.motion.friction.f_d",
    "controller.pair.cylinderN.motion.friction.f_v",
    "controller.pair.cylinderN.motion.gains.h2",
    "controller.pair.cylinderN.motion.gains.h3",
    "controller.pair.cylinderN.motion.limits.position_margin",
    "controller.pair.cylinderN.motion.safe_command",
    "controller.pair.cylinderN.motion.valve.leak_conductance",
    "controller.pair.cylinderN.motion.valve.tau",
    "controller.pair.cylinderN.motion.valve.u_min",
    "controller.pair.cylinderN.motion.valve.u_neutral",
    "controller.pair.cylinderN.pressure.cylinder.dead_length",
    "controller.pair.cylinderN.pressure.fault.recovery_ticks",
    "controller.pair.cylinderN.pressure.gains.h",
    "controller.pair.cylinderN.pressure.limits.position_margin",
    "controller.pair.cylinderN.pressure.safe_command",
    "controller.pair.cylinderN.pressure.valve.leak_conductance",
    "controller.pair.cylinderN.pressure.valve.tau",
    "controller.pair.cylinderN.pressure.valve.u_min",
    "controller.pair.cylinderN.pressure.valve.u_neutral",
    "controller.pair.sync.pid.kd",
    "controller.pair.sync.pid.ki",
    "controller.pair.sync.pid.kp",
    "controller.u_max",
    "faults[i].fraction",
    "faults[i].start_s",
    "plant.cylN.friction.f_d",
    "plant.cylN.friction.f_v",
    "plant.cylN.initial.x",
    "plant.cylN.valve.leak_conductance_l_per_s_bar",
    "plant.cylN.valve.tau",
    "plant.friction.coulomb_levels[0][1]",
    "plant.friction.coulomb_levels[1][0]",
    "plant.friction.coulomb_levels[1][1]",
    "plant.friction.coulomb_levels[2][1]",
    "plant.friction.f_d",
    "plant.friction.f_v",
    "plant.friction.static_levels[1][0]",
    "plant.friction.viscous",
    "plant.initial.x",
    "plant.initial_rotation_deg",
    "plant.k_c0_l_per_s_bar",
    "plant.k_l0",
    "plant.tof_per_pa",
    "plant.tof_per_rad",
    "plant.valve.leak_conductance_l_per_s_bar",
    "plant.valve.tau",
    "reference.frequency_hz",
    "reference.t0_s",
    "seed",
    "sensors.*.delay_ticks",
    "sensors.*.noise_std",
    "sensors.*.resolution",
];

fn leaves_of(text: &str) -> (Vec<Leaf>, Vec<String>) {
    let root: toml::Value = toml::from_str(text).unwrap();
    let (mut leaves, mut tables) = (Vec::new(), Vec::new());
    walk("", &root, &mut leaves, &mut tables);
    (leaves, tables)
}

/// Checks that `result` is a rejection naming `path` and stating the rule.
fn rejected(result: Result<(), String>, path: &str, what: &str) -> String {
    let e = result
        .err()
        .unwrap_or_else(|| panic!("{path} = {what} was accepted"));
    let (key, reason) = split(&e);
    assert!(
        names(key, path),
        "{path} = {what}: the error names `{key}`: {e}"
    );
    assert!(states_the_rule(reason), "{path} = {what}: {e}");
    e
}

/// Non-finite values and a wrong type, for every numeric key, through
/// `--set` and (NaN) in the file itself; -1 and 0 for every numeric key,
/// checked against [`NEGATIVE_OK`] and [`ZERO_ALSO_OK`].
#[test]
fn every_numeric_key_rejects_non_finite_wrong_type_and_out_of_range_values() {
    let mut tried = 0usize;
    let mut negative_ok = std::collections::BTreeSet::new();
    let mut zero_ok = std::collections::BTreeSet::new();
    let mut negative_bad = std::collections::BTreeSet::new();
    let mut zero_bad = std::collections::BTreeSet::new();
    for (name, text) in scenarios() {
        load(&text, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (leaves, _) = leaves_of(&text);
        assert!(leaves.len() > 40, "{name}: {}", leaves.len());
        for l in &leaves {
            for bad in ["nan", "inf", "-inf", "\"x\"", "true"] {
                rejected(load(&text, &[set(&l.path, bad)]), &l.path, bad);
                tried += 1;
            }
            // The same NaN written in the file.
            let mut table: toml::Table = toml::from_str(&text).unwrap();
            set(&l.path, "nan").apply(&mut table).unwrap();
            let file = toml::to_string(&table).unwrap();
            rejected(load(&file, &[]), &l.path, "nan in the file");
            tried += 1;
            for (bad, ok, not_ok) in [
                ("-1.0", &mut negative_ok, &mut negative_bad),
                ("0", &mut zero_ok, &mut zero_bad),
            ] {
                tried += 1;
                match load(&text, &[set(&l.path, bad)]) {
                    Ok(()) => {
                        ok.insert(normalise(&l.path));
                    }
                    Err(_) => {
                        rejected(load(&text, &[set(&l.path, bad)]), &l.path, bad);
                        not_ok.insert(normalise(&l.path));
                    }
                }
            }
        }
    }
    let list = |l: &[&str]| {
        l.iter()
            .map(|s| (*s).to_owned())
            .collect::<std::collections::BTreeSet<_>>()
    };
    assert_eq!(negative_ok, list(NEGATIVE_OK), "keys that accept -1");
    let zero_expected = &list(NEGATIVE_OK) | &list(ZERO_ALSO_OK);
    assert_eq!(zero_ok, zero_expected, "keys that accept 0");
    // A normalised key accepted in one place is accepted everywhere, but
    // for a fault's `value`, whose range is its target's (a load takes -1,
    // a 0-10 V valve does not).
    let mixed: Vec<_> = negative_ok
        .intersection(&negative_bad)
        .filter(|k| *k != "faults[i].value")
        .collect();
    assert!(mixed.is_empty(), "{mixed:?}");
    assert!(
        negative_bad.contains("faults[i].value"),
        "a stuck valve rejects -1"
    );
    assert!(
        zero_ok.is_disjoint(&zero_bad),
        "{:?}",
        zero_ok.intersection(&zero_bad).collect::<Vec<_>>()
    );
    println!("{tried} bad values tried");
}

/// Every pair of bounds in a section (`X_min`/`X_max`, `min_X`/`max_X`,
/// `min`/`max`, `X_min_Y`/`X_max_Y`) with the lower one above the upper
/// one; every table of breakpoints reversed; an unknown key in every
/// table.
#[test]
fn reversed_bounds_unsorted_tables_and_unknown_keys_are_rejected() {
    let mut pairs = 0usize;
    let mut unsorted = 0usize;
    let mut unknown = 0usize;
    for (name, text) in scenarios() {
        let (leaves, tables) = leaves_of(&text);
        let value = |p: &str| leaves.iter().find(|l| l.path == p).map(|l| &l.value);
        for l in &leaves {
            let (sec, field) = l.path.rsplit_once('.').unwrap_or(("", &l.path));
            let upper = if field == "min" {
                Some("max".to_owned())
            } else if let Some(r) = field.strip_prefix("min_") {
                Some(format!("max_{r}"))
            } else if field.contains("_min") {
                Some(field.replacen("_min", "_max", 1))
            } else {
                None
            };
            let Some(upper) = upper else { continue };
            let up_path = if sec.is_empty() {
                upper
            } else {
                format!("{sec}.{upper}")
            };
            let Some(hi) = value(&up_path).and_then(toml::Value::as_float) else {
                continue;
            };
            let bad = format!("{}", hi + hi.abs() + 1.0);
            let e = rejected(load(&text, &[set(&l.path, &bad)]), &l.path, &bad);
            let (key, _) = split(&e);
            assert!(
                names(key, &l.path) || names(key, &up_path),
                "{name} {}: {e}",
                l.path
            );
            pairs += 1;
        }
        // Breakpoint tables: arrays of [x, y] pairs.
        let root: toml::Value = toml::from_str(&text).unwrap();
        for t in &tables {
            let node = t
                .split('.')
                .filter(|s| !s.is_empty())
                .try_fold(&root, |n, k| n.get(k));
            let Some(toml::Value::Table(tab)) = node else {
                continue;
            };
            for (k, v) in tab {
                let toml::Value::Array(a) = v else { continue };
                if a.len() < 2 || !a.iter().all(|x| x.as_array().is_some_and(|p| p.len() == 2)) {
                    continue;
                }
                let path = if t.is_empty() {
                    k.clone()
                } else {
                    format!("{t}.{k}")
                };
                let mut rev = a.clone();
                rev.reverse();
                let items: Vec<String> = rev.iter().map(|x| x.to_string()).collect();
                let bad = format!("[{}]", items.join(", "));
                let e = load(&text, &[set(&path, &bad)]).unwrap_err();
                let (key, reason) = split(&e);
                assert!(key.starts_with(&path), "{name} {path}: {e}");
                assert!(reason.contains("non-decreasing"), "{name} {path}: {e}");
                unsorted += 1;
            }
        }
        for t in &tables {
            let path = if t.is_empty() {
                "nope_key".to_owned()
            } else {
                format!("{t}.nope_key")
            };
            // `[sensors]` is a map by signal name: an unknown name is a
            // signal the plant does not have.
            let (value, want) = if t == "sensors" {
                ("{ noise_std = 0.0 }", "is not a plant signal")
            } else {
                ("1.0", "is not a known key")
            };
            let e = load(&text, &[set(&path, value)]).unwrap_err();
            let (key, reason) = split(&e);
            assert!(
                key == path || key.ends_with(&format!(".{path}")),
                "{name} {path}: {e}"
            );
            assert!(reason.starts_with(want), "{name} {path}: {e}");
            unknown += 1;
        }
    }
    // The built-in files have these many (a scenario that loses its bound
    // pairs or tables would make the test vacuous).
    assert!(pairs >= 20, "{pairs}");
    assert!(unsorted >= 2, "{unsorted}");
    assert!(unknown >= 100, "{unknown}");
    println!("{pairs} reversed bounds, {unsorted} unsorted tables, {unknown} unknown keys");
}

/// Real `pneu-sim run` invocations on keys taken from the walk (the first,
/// middle and last numeric key of each built-in scenario), bad through
/// `--set` and in a file: exit status 2, the key in the message, no file
/// created.
#[test]
fn the_command_exits_2_and_leaves_no_file() {
    for b in BUILTIN {
        let (leaves, _) = leaves_of(b.toml);
        let n = leaves.len();
        for l in [&leaves[0], &leaves[n / 2], &leaves[n - 1]] {
            let dir = tempfile::tempdir().unwrap();
            // Runs the command in `dir`: exit status 2, the key in the message.
            let refused = |args: &[&str]| {
                let out = Command::new(env!("CARGO_BIN_EXE_pneu-sim"))
                    .args(args)
                    .current_dir(dir.path())
                    .output()
                    .unwrap();
                let err = String::from_utf8_lossy(&out.stderr);
                assert_eq!(out.status.code(), Some(2), "{} {}: {err}", b.name, l.path);
                assert!(
                    err.contains(&format!("{}`", l.path)),
                    "{} {}: {err}",
                    b.name,
                    l.path
                );
            };
            refused(&["run", b.name, "--set", &format!("{}=nan", l.path)]);
            assert!(file_names(dir.path()).is_empty());
            // The same value in a scenario file.
            let mut table: toml::Table = toml::from_str(b.toml).unwrap();
            set(&l.path, "-inf").apply(&mut table).unwrap();
            std::fs::write(
                dir.path().join("bad.toml"),
                toml::to_string(&table).unwrap(),
            )
            .unwrap();
            refused(&["run", "bad.toml", "--out", "o.mcap", "--summary", "o.json"]);
            assert_eq!(file_names(dir.path()), ["bad.toml"]);
        }
    }
}
