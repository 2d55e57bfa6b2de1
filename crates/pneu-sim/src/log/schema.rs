//! The JSON Schema of a numeric channel: one property per field, the ones
//! that may be `null` typed `["number", "null"]` with the reason, and a
//! description naming the unit of the signals whose name does not carry
//! one.
//!
//! A value is `null` in a message when it is NaN or infinite (JSON has
//! neither). Whoever declares a channel knows which of its fields can be
//! and says so with [`Field`] (the simulator's rules are in
//! `scenario::run`'s field declarations). A channel declared by field names
//! alone ([`super::McapLogger::add_channel`]) says every field may be null,
//! since the logger cannot know.

use super::TIME_FIELD;

/// The JSON Schema dialect of every schema in pneu-sim's logs (`$schema`).
pub const SCHEMA_DIALECT: &str = "https://json-schema.org/draft/2020-12/schema";

/// One field of a numeric channel as its schema describes it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Field {
    /// The field name (`[A-Za-z_][A-Za-z0-9_]*`).
    pub name: String,
    /// What the value is, with its unit; `None`: the unit of its name
    /// ([`unit_of`]), if any.
    pub description: Option<String>,
    /// When and why the value is `null`; `None`: never null.
    pub null_when: Option<String>,
}

impl Field {
    /// A field that is finite in every message.
    pub fn finite(name: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            description: None,
            null_when: None,
        }
    }

    /// A field that is `null` in the messages `when` describes.
    pub fn nullable(name: impl Into<String>, when: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            description: None,
            null_when: Some(when.into()),
        }
    }

    /// The field with `description` (what it is, its unit) in place of the
    /// unit its name implies.
    pub fn described(self, description: impl Into<String>) -> Self {
        Self {
            description: Some(description.into()),
            ..self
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
        let what = f
            .description
            .clone()
            .or_else(|| unit_of(&f.name).map(str::to_owned));
        let desc = match (what, &f.null_when) {
            (Some(w), Some(when)) => Some(format!("{w}; {when}")),
            (None, Some(when)) => Some(when.clone()),
            (w, None) => w,
        };
        let mut p = serde_json::Map::new();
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
        "$schema": SCHEMA_DIALECT,
        "title": topic,
        "description": "pneu-sim signals of one control tick, SI units (Pa absolute, m, rad, s, kg, N) unless a field's description or name says otherwise. A field typed [number, null] is null when its description says; the others are finite numbers.",
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false
    })
}
