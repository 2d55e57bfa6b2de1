//! The JSON Schema of a numeric channel: one property per field, the ones
//! that may be `null` typed `["number", "null"]` with the reason, the unit
//! of the signals whose name does not carry one.
//!
//! A value is `null` in a message when it is NaN or infinite (JSON has
//! neither). Whoever declares a channel knows which of its fields can be:
//! the simulator marks a measurement nullable when its sensor skips ticks
//! (an update rate below the control rate), delivers nothing while its
//! delay line fills, or is the target of a `dropout` or `nan` fault
//! ([`crate::fault`]); the other signals of a run are finite on every tick
//! it logs (the run stops at the first non-finite plant state). A channel
//! declared by field names alone ([`super::McapLogger::add_channel`]) says
//! every field may be null, since the logger cannot know.

use super::TIME_FIELD;

/// One field of a numeric channel as its schema describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// The field name (`[A-Za-z_][A-Za-z0-9_]*`).
    pub name: String,
    /// When and why the value is `null`; `None`: never null.
    pub null_when: Option<String>,
}

impl Field {
    /// A field that is finite in every message.
    pub fn finite(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            null_when: None,
        }
    }

    /// A field that is `null` in the messages `when` describes.
    pub fn nullable(name: impl Into<String>, when: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            null_when: Some(when.into()),
        }
    }
}

/// What a field declared by name alone says about `null`.
pub(super) const UNKNOWN_NULL: &str = "null when the value was NaN or infinite (JSON has neither)";

/// The unit of a signal named `name` in pneu-sim's logs, when its name does
/// not say it: the name without a `cylN_` prefix and an `_applied` suffix,
/// and references as the signal they track (`x_ref_dot`: m/s).
pub fn unit_of(name: &str) -> Option<&'static str> {
    let mut base = name.strip_suffix("_applied").unwrap_or(name);
    if let Some(rest) = base.strip_prefix("cyl") {
        if let Some((digits, tail)) = rest.split_once('_') {
            if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
                base = tail;
            }
        }
    }
    if let Some((signal, order)) = base.split_once("_ref") {
        let (len, ang) = match order {
            "" => ("m", "rad"),
            "_dot" => ("m/s", "rad/s"),
            "_ddot" => ("m/s^2", "rad/s^2"),
            "_dddot" => ("m/s^3", "rad/s^3"),
            _ => return None,
        };
        return match signal {
            "x" => Some(len),
            "theta" => Some(ang),
            _ => None,
        };
    }
    Some(match base {
        "x" => "m (piston position)",
        "v" => "m/s (piston velocity)",
        "p_a" | "p_b" => "Pa absolute (chamber pressure)",
        "p_s" => "Pa absolute (supply pressure)",
        "m_supply" => "kg (air mass drawn from the supply)",
        "spool" | "spool_a" | "spool_b" => "m (spool position)",
        "pressure" => "Pa absolute (chamber pressure)",
        "p_reg" => "Pa absolute (regulator pressure)",
        "theta" | "theta_eq" => "rad",
        "tof" => "m (time-of-flight distance)",
        "volume" => "m^3 (chamber volume)",
        "torque" => "N m (load torque)",
        "u" | "u_a" | "u_b" | "valve_a" | "valve_b" => {
            "valve command, in the plant's command range"
        }
        "u1" | "u2" => "valve command, on/off duty in [0, 1]",
        _ => return None,
    })
}

/// The JSON Schema (Draft 2020-12) of a numeric channel on `topic` with
/// `fields` besides `t_s`: every field required, no others allowed.
pub fn numeric_schema(topic: &str, fields: &[Field]) -> serde_json::Value {
    let mut props = serde_json::Map::new();
    props.insert(
        TIME_FIELD.to_owned(),
        serde_json::json!({"type": "number", "description": "simulated time (s)"}),
    );
    for f in fields {
        let unit = unit_of(&f.name);
        let mut p = serde_json::Map::new();
        let desc = match (&f.null_when, unit) {
            (Some(when), Some(u)) => Some(format!("{u}; {when}")),
            (Some(when), None) => Some(when.clone()),
            (None, Some(u)) => Some(u.to_owned()),
            (None, None) => None,
        };
        p.insert(
            "type".to_owned(),
            if f.null_when.is_some() {
                serde_json::json!(["number", "null"])
            } else {
                serde_json::json!("number")
            },
        );
        if let Some(d) = desc {
            p.insert("description".to_owned(), d.into());
        }
        props.insert(f.name.clone(), serde_json::Value::Object(p));
    }
    let required: Vec<&str> = std::iter::once(TIME_FIELD)
        .chain(fields.iter().map(|f| f.name.as_str()))
        .collect();
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": topic,
        "description": "pneu-sim signals of one control tick, SI units (Pa absolute, m, rad, s, kg, N) unless a field's description or name says otherwise. A field typed [number, null] is null when its description says; the others are finite numbers.",
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false
    })
}
