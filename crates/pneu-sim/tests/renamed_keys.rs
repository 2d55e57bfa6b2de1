//! The scenario keys that follow the naming rule of docs/architecture.md
//! ("Units and key names") are the only spellings: each built-in scenario
//! has the key under its current name, and the same file with the key
//! spelled the way the rule replaced is refused with an error naming that
//! key as unknown (no silent default, no alias).

use pneu_sim::scenario::builtin::builtin;
use pneu_sim::scenario::{ScenarioConfig, ScenarioError};

/// Per scenario, (replaced spelling, current key) as dotted paths.
const RENAMED: &[(&str, &[(&str, &str)])] = &[
    (
        "reference-cylinder",
        &[
            ("plant.gas_constant_j_kg_k", "plant.gas_constant"),
            ("plant.temperature_k", "plant.temperature"),
            ("plant.reference_temperature_k", "plant.t_ref"),
            ("plant.reference_density_kg_m3", "plant.rho_ref"),
            ("plant.supply_abs_pa", "plant.p_s"),
            ("plant.exhaust_abs_pa", "plant.p_exhaust"),
            ("plant.area_m2", "plant.area"),
            ("plant.stroke_m", "plant.stroke"),
            ("plant.dead_volume_m3", "plant.dead_volume"),
            ("plant.mass_kg", "plant.mass"),
            ("plant.end_stop_stiffness_n_m", "plant.end_stop_stiffness"),
            ("plant.friction.f_d_n", "plant.friction.f_d"),
            ("plant.friction.f_s_n", "plant.friction.f_s"),
            ("plant.friction.v_s_m_s", "plant.friction.v_s"),
            ("plant.friction.eta_m_s", "plant.friction.eta"),
            ("plant.friction.f_v_n_s_m", "plant.friction.f_v"),
            ("plant.initial.x_m", "plant.initial.x"),
            ("plant.initial.v_m_s", "plant.initial.v"),
            ("plant.initial.p_a_abs_pa", "plant.initial.p_a"),
            ("plant.initial.p_b_abs_pa", "plant.initial.p_b"),
            ("reference.phase_rad", "reference.phase"),
        ],
    ),
    (
        "vertical-poly",
        &[
            ("plant.area_m2", "plant.area"),
            ("plant.stroke_m", "plant.stroke"),
            ("plant.dead_length_m", "plant.dead_length"),
            ("plant.mass_kg", "plant.mass"),
            ("plant.gravity_m_s2", "plant.gravity"),
            ("plant.load_n", "plant.load"),
            ("plant.atmosphere_pa", "plant.p_atm"),
            ("plant.temperature_k", "plant.temperature"),
            ("plant.friction.deadband_m_s", "plant.friction.deadband"),
            ("plant.friction.viscous_n_s_m", "plant.friction.viscous"),
            ("plant.valve.u_min_v", "plant.valve.u_min"),
            ("plant.valve.u_max_v", "plant.valve.u_max"),
            ("plant.valve.u_neutral_v", "plant.valve.u_neutral"),
            ("plant.valve.tau_s", "plant.valve.tau"),
            ("plant.initial.x_m", "plant.initial.x"),
            ("plant.initial.p_a_abs_pa", "plant.initial.p_a"),
        ],
    ),
    (
        "sync-step",
        &[
            ("plant.cyl1.area_m2", "plant.cyl1.area"),
            ("plant.cyl2.atmosphere_pa", "plant.cyl2.p_atm"),
            ("plant.cyl2.friction.f_d_n", "plant.cyl2.friction.f_d"),
            ("plant.cyl1.valve.tau_s", "plant.cyl1.valve.tau"),
        ],
    ),
    (
        "soft-rotary",
        &[
            ("plant.atmosphere_abs_pa", "plant.p_atm"),
            ("plant.regulator_abs_pa", "plant.p_reg"),
            ("plant.temperature_k", "plant.temperature"),
            ("plant.k_l1_m2", "plant.k_l1"),
            ("plant.k_l0_m3", "plant.k_l0"),
            ("plant.tof_at_zero_m", "plant.tof_at_zero"),
            ("plant.tof_per_rad_m", "plant.tof_per_rad"),
            ("plant.tof_per_pa_m", "plant.tof_per_pa"),
            ("plant.rotation_time_constant_s", "plant.rotation_lag"),
            ("plant.load_stiffness_nm_per_rad", "plant.load_stiffness"),
            ("plant.load_nm", "plant.load"),
            ("controller.fixed_volume_m3", "controller.fixed_volume"),
            ("controller.tof_std_m", "controller.tof_std"),
            ("reference.phase_rad", "reference.phase"),
        ],
    ),
];

/// The table holding the last segment of `path`.
fn parent<'a>(table: &'a mut toml::Table, path: &str) -> (&'a mut toml::Table, String) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap().to_string();
    let mut t = table;
    for p in parts {
        t = t
            .get_mut(p)
            .and_then(toml::Value::as_table_mut)
            .unwrap_or_else(|| panic!("no table `{p}` on the way to `{path}`"));
    }
    (t, last)
}

#[test]
fn every_replaced_spelling_is_refused_by_name() {
    for &(scenario, pairs) in RENAMED {
        for &(old, new) in pairs {
            refused(scenario, old, new);
        }
    }
}

/// `scenario` with the value of `new` moved to the replaced spelling `old`
/// is refused naming `old`.
fn refused(scenario: &str, old: &str, new: &str) {
    let text = builtin(scenario).unwrap().toml;
    let mut table: toml::Table = text.parse().unwrap();
    let (t, new_last) = parent(&mut table, new);
    let value = t
        .remove(&new_last)
        .unwrap_or_else(|| panic!("{scenario} has no key `{new}`"));
    let (_, old_last) = old.rsplit_once('.').unwrap();
    t.insert(old_last.to_string(), value);
    match ScenarioConfig::from_toml(&toml::to_string(&table).unwrap(), &[]) {
        Err(ScenarioError::Invalid(e)) => {
            assert_eq!(e.key, old, "{scenario}: {e}");
            assert!(e.reason.contains("is not a known key"), "{scenario}: {e}");
            assert!(
                e.reason.contains(&format!("`{new_last}`")),
                "{scenario}: {e}"
            );
        }
        Err(other) => panic!("{scenario} `{old}`: {other}"),
        Ok(_) => panic!("{scenario}: `{old}` was accepted"),
    }
}
