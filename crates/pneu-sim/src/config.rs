//! Reading configs from TOML: tagged sections, error key paths, range checks
//! and `--set key.path=value` overrides.
//!
//! A scenario file is parsed into a [`toml::Table`], the overrides are
//! applied to that tree ([`Override::apply`]), and the tree is deserialised
//! into the typed configs with [`deserialize`], which reports the dotted path
//! of a wrong or unknown key (`plant.friction.f_d`, `faults[1].start_s`).
//! The typed configs are then validated (ranges, cross-field rules) by their
//! own `validate`, whose [`SimConfigError`] keys are prefixed with the
//! section they sit in.
//!
//! Sections that come in several kinds (`[plant]`, `[controller]`,
//! `[reference]`, `[plant.friction]`) carry a `kind = "..."` key. serde's
//! internally tagged enums buffer the section and lose the path inside it,
//! so those enums implement `Deserialize` with [`deserialize_tagged`]: the
//! section is read as a table, `kind` chooses the variant, and the rest is
//! deserialised (with path tracking) into the variant's struct; an error
//! inside carries its inner path to the outer one through a marked message
//! that [`deserialize`] unpacks.
//!
//! Sections that hold a pneu-core config (`[controller.law]`,
//! `[controller.pair]`) deserialise straight into the core type
//! ([`core_section`]): pneu-core's configs do not reject unknown fields, so
//! the section is deserialised, serialised back, and any key of the input
//! that the round trip does not keep is reported with its path. They are
//! validated once, by the core's own `validate`; [`core_error`] turns its
//! [`pneu_core::ConfigError`] into the TOML key path (the core's section
//! path under the section's prefix, no renaming) with the value found.

use crate::error::{check_finite, SimConfigError};
use serde::de::DeserializeOwned;
use serde::{Deserializer, Serialize};

/// Separates an inner key path from the message in errors that cross a
/// tagged section (an ASCII unit separator: never part of a key or message).
const MARK: char = '\u{1f}';

/// Turns a serde error at `path` into a [`SimConfigError`]: unpacks the
/// inner paths of tagged sections, drops the `in `key`` context lines the
/// toml crate appends (the key path says it), and names an unknown field
/// by its full key (`plant` + "unknown field `foo`" -> key `plant.foo`).
fn path_error(path: &str, message: &str) -> SimConfigError {
    let mut key = if path == "." {
        String::new()
    } else {
        path.to_owned()
    };
    let mut msg = message;
    while let Some(rest) = msg.strip_prefix(MARK) {
        let Some((inner, tail)) = rest.split_once(MARK) else {
            break;
        };
        key = join(&key, inner);
        msg = tail;
    }
    let msg = msg.split('\n').next().unwrap_or_default();
    if let Some(rest) = msg.strip_prefix("unknown field `") {
        if let Some((field, tail)) = rest.split_once('`') {
            // serde_path_to_error ends the path with the unknown key for some
            // map positions and not for others.
            if key == field {
                key.clear();
            } else if let Some(parent) = key.strip_suffix(&format!(".{field}")) {
                key = parent.to_owned();
            }
            let expected = tail
                .strip_prefix(", expected ")
                .map(|k| format!(" (expected {k})"))
                .unwrap_or_default();
            return SimConfigError::new(join(&key, field), format!("is not a known key{expected}"));
        }
    }
    SimConfigError::new(key, msg.to_owned())
}

/// Joins dotted key paths; an index segment (`[2]`) joins without a dot.
pub fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_owned()
    } else if key.is_empty() {
        prefix.to_owned()
    } else if key.starts_with('[') {
        format!("{prefix}{key}")
    } else {
        format!("{prefix}.{key}")
    }
}

/// Deserialises `T` from a TOML tree, with the dotted key path of the first
/// wrong or unknown key in the error.
pub fn deserialize<T: DeserializeOwned>(table: toml::Table) -> Result<T, SimConfigError> {
    serde_path_to_error::deserialize(table).map_err(|e| {
        let path = e.path().to_string();
        path_error(&path, &e.into_inner().to_string())
    })
}

/// The error a tagged section's `Deserialize` returns for a problem at
/// `inner` (a path inside the section) with `message`.
fn marked<E: serde::de::Error>(inner: &str, message: &str) -> E {
    E::custom(format!("{MARK}{inner}{MARK}{message}"))
}

/// `Deserialize` for a section with a `kind = "..."` key (see the module
/// doc): reads the section as a table, takes `kind` out, checks it against
/// `kinds` and hands the kind and the remaining table to `variant`, which
/// deserialises the variant with [`variant`] (keeping the path).
pub fn deserialize_tagged<'de, D, T>(
    d: D,
    kinds: &[&str],
    variant: impl FnOnce(&str, toml::Table) -> Result<T, SimConfigError>,
) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
{
    let mut table: toml::Table = serde::Deserialize::deserialize(d)?;
    let list = kinds.join(", ");
    let kind = match table.remove("kind") {
        Some(toml::Value::String(s)) => s,
        Some(other) => {
            return Err(marked(
                "kind",
                &format!(
                    "must be a string, one of: {list} (got {})",
                    value_text(&other)
                ),
            ))
        }
        None => return Err(marked("kind", &format!("is required, one of: {list}"))),
    };
    if !kinds.contains(&kind.as_str()) {
        return Err(marked(
            "kind",
            &format!("unknown kind `{kind}` (known kinds: {list})"),
        ));
    }
    variant(&kind, table).map_err(|e| marked(&e.key, &e.reason))
}

/// Deserialises one variant's struct from the rest of a tagged section
/// (for the closures given to [`deserialize_tagged`]).
pub fn variant<T: DeserializeOwned>(table: toml::Table) -> Result<T, SimConfigError> {
    deserialize(table)
}

/// `patch` merged into `base`: tables merge key by key, recursively; any
/// other value (numbers, strings, arrays such as `faults`) replaces.
pub fn deep_merge(base: &mut toml::Table, patch: &toml::Table) {
    for (k, v) in patch {
        match (base.get_mut(k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(p)) => deep_merge(b, p),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// Deserialises a section (without `kind`) that holds pneu-core configs,
/// rejecting keys that the round trip does not keep (module doc).
pub fn core_section<T: Serialize + DeserializeOwned>(
    table: toml::Table,
) -> Result<T, SimConfigError> {
    let c: T = deserialize(table.clone())?;
    let back = toml::Table::try_from(&c)
        .map_err(|e| SimConfigError::new("", format!("not serialisable: {e}")))?;
    unknown_key("", &table, &back)?;
    Ok(c)
}

/// The first key of `given` (recursively) that `known` lacks.
fn unknown_key(path: &str, given: &toml::Table, known: &toml::Table) -> Result<(), SimConfigError> {
    for (k, v) in given {
        let here = join(path, k);
        match known.get(k) {
            None => {
                let names: Vec<String> = known.keys().map(|n| format!("`{n}`")).collect();
                return Err(SimConfigError::new(
                    here,
                    format!("is not a known key (expected one of {})", names.join(", ")),
                ));
            }
            Some(toml::Value::Table(kt)) => {
                if let toml::Value::Table(gt) = v {
                    unknown_key(&here, gt, kt)?;
                }
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// The allowed range of a core field whose error kind is
/// [`pneu_core::ErrorKind::OutOfRange`] (the kind does not say it), by the
/// field's last name, as the core's validators state it in their docs.
fn core_range(field: &str) -> Option<&'static str> {
    Some(match field.rsplit('.').next().unwrap_or(field) {
        "b" => "(0, 1)",
        "laminar_ratio" => "(b, 1) or exactly 1",
        "lambda" => "(0, 1]",
        "p_max" => "at least the sum of p0",
        "q" => "[0, p_max / (2 N)]",
        "safe_command" => "[valve.u_min, valve.u_max]",
        "u_neutral" => "[u_min, u_max]",
        "c_q_initial" => "[c_q_min, c_q_max]",
        "w_f_initial" => "[-w_f_max, w_f_max]",
        "k_c1" => "[gamma_min[0], gamma_max[0]]",
        "k_c0" => "[gamma_min[1], gamma_max[1]]",
        "duty_max" => "(0, 1]",
        "w_f_max" => "[0, a quarter of the largest float times g_min / (2 H + 1)]",
        "g_max" => "[w_g_floor, inf) with w_g_floor = g_min + sqrt(2) H w_g_harmonic_max",
        "w_g_initial" => "[w_g_floor, g_max] with w_g_floor = g_min + sqrt(2) H w_g_harmonic_max",
        _ => return None,
    })
}

/// pneu-core's error `e` of a config serialised as `section`, under
/// `prefix`: the key is the core's path (sections and field) joined to the
/// prefix, the reason the core's kind with the allowed range where the
/// kind does not say it, and the value found.
pub fn core_error<S: Serialize>(
    prefix: &str,
    e: &pneu_core::ConfigError,
    section: &S,
) -> SimConfigError {
    let mut key = prefix.to_owned();
    let mut node = toml::Value::try_from(section).ok();
    for s in e.sections().chain([e.field]) {
        key = join(&key, s);
        for part in s.split('.') {
            node = node.and_then(|n| n.get(part).cloned());
        }
    }
    let mut reason = e.kind.describe().to_owned();
    if e.kind == pneu_core::ErrorKind::OutOfRange {
        if let Some(r) = core_range(e.field) {
            reason = format!("must be in {r}");
        }
    }
    match node {
        Some(v @ (toml::Value::Float(_) | toml::Value::Integer(_))) => {
            reason.push_str(&format!(", got {}", value_text(&v)));
        }
        Some(toml::Value::Array(a)) => {
            let items: Vec<String> = a.iter().map(value_text).collect();
            reason.push_str(&format!(", got [{}]", items.join(", ")));
        }
        _ => {}
    }
    SimConfigError::new(key, reason)
}

/// A TOML value as an error message quotes it: floats in the shortest form
/// that reads back as the same number ([`crate::error::Num`]).
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => crate::error::Num(*x).to_string(),
        other => other.to_string(),
    }
}

/// Checks that `x` is finite and inside `lo .. hi`, each end open or closed
/// as given; the reason quotes the interval in mathematical notation
/// (`must be in (0, 1], got 1.5`).
pub fn check_range(
    key: &str,
    x: f64,
    lo: f64,
    lo_closed: bool,
    hi: f64,
    hi_closed: bool,
) -> Result<f64, SimConfigError> {
    check_finite(key, x)?;
    let above = if lo_closed { x >= lo } else { x > lo };
    let below = if hi_closed { x <= hi } else { x < hi };
    if above && below {
        Ok(x)
    } else {
        let l = if lo_closed { '[' } else { '(' };
        let r = if hi_closed { ']' } else { ')' };
        Err(SimConfigError::new(
            key,
            format!(
                "must be in {l}{}, {}{r}, got {}",
                crate::error::Num(lo),
                crate::error::Num(hi),
                crate::error::Num(x)
            ),
        ))
    }
}

/// [`check_range`] with the closed interval `[lo, hi]`.
pub fn check_closed(key: &str, x: f64, lo: f64, hi: f64) -> Result<f64, SimConfigError> {
    check_range(key, x, lo, true, hi, true)
}

/// [`check_range`] with the interval `(lo, hi]`.
pub fn check_pos_max(key: &str, x: f64, hi: f64) -> Result<f64, SimConfigError> {
    check_range(key, x, 0.0, false, hi, true)
}

/// [`check_range`] with the closed interval `range` that another part of
/// the scenario sets, named in the reason (`must be in [0, 10] (the
/// plant's range of command `u`), got 1000`).
pub fn check_within(
    key: &str,
    x: f64,
    range: [f64; 2],
    whose: &str,
) -> Result<f64, SimConfigError> {
    check_range(key, x, range[0], true, range[1], true).map_err(|e| naming_whose(e, whose))
}

/// [`check_range`] with the interval `(0, hi]` whose upper end another part
/// of the scenario sets, named in the reason (`must be in (0, 0.19] (the
/// span of sensor `tof`), got 0`).
pub fn check_pos_within(key: &str, x: f64, hi: f64, whose: &str) -> Result<f64, SimConfigError> {
    check_pos_max(key, x, hi).map_err(|e| naming_whose(e, whose))
}

/// A range error of [`check_range`] with `(whose)` after the interval.
fn naming_whose(mut e: SimConfigError, whose: &str) -> SimConfigError {
    if let Some(at) = e.reason.find(", got ") {
        e.reason.insert_str(at, &format!(" ({whose})"));
    }
    e
}

/// Most segments (dotted parts and indices) of one key path, the merged
/// keys of a table value included: scenario tables nest a few levels, and
/// a deeper path would only build a tree too deep to read or drop.
pub const MAX_KEY_SEGMENTS: usize = 64;

/// One `--set key.path=value` override.
///
/// The value is parsed as a TOML value (`1e-3`, `true`, `"text"`, `[1, 2]`,
/// `{ a = 1 }`, `nan`); text that is not valid TOML is taken as a string, so
/// `--set name=my-run` works without quotes (and a misspelt number such as
/// `1O` then fails the type check of its key).
///
/// The merge rule ([`apply`](Self::apply)), the same for the command's
/// `--set` and Python's `pneu.simulate` overrides: a table value without a
/// `kind` key merges into the table at its key, one key at a time
/// (`plant.valve={tau=0.01}` is `plant.valve.tau=0.01`, the valve's other
/// keys kept; an empty table changes nothing); a table with `kind` selects
/// a variant of a tagged section and replaces the table whole, since the
/// keys of the old variant do not belong to the new one; any other value,
/// an array included, replaces what was there.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The dotted key path (`plant.mass`, `faults[0].end_s`).
    pub key: String,
    /// The parsed value.
    pub value: toml::Value,
}

/// One segment of a key path: a table key or an array index.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
}

fn parse_path(path: &str) -> Result<Vec<Segment>, SimConfigError> {
    let bad = |why: &str| SimConfigError::new(path, format!("is not a valid key path: {why}"));
    if path.is_empty() {
        return Err(bad("empty"));
    }
    let mut out = Vec::new();
    let too_deep = || {
        bad(&format!(
            "more than {MAX_KEY_SEGMENTS} dotted parts and indices"
        ))
    };
    for part in path.split('.') {
        if out.len() >= MAX_KEY_SEGMENTS {
            return Err(too_deep());
        }
        let (name, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-';
        if name.is_empty() || !name.chars().all(bare) {
            return Err(bad(
                "each dotted part must be a bare key ([A-Za-z0-9_-]+) with optional [index] suffixes",
            ));
        }
        out.push(Segment::Key(name.to_owned()));
        while !rest.is_empty() {
            let Some(close) = rest.find(']') else {
                return Err(bad("unclosed `[`"));
            };
            let index = rest[1..close]
                .parse::<usize>()
                .map_err(|_| bad("an index must be a non-negative integer"))?;
            if out.len() >= MAX_KEY_SEGMENTS {
                return Err(too_deep());
            }
            out.push(Segment::Index(index));
            rest = &rest[close + 1..];
            if !rest.is_empty() && !rest.starts_with('[') {
                return Err(bad("text after `]`"));
            }
        }
    }
    Ok(out)
}

/// Whether `text` is written as a decimal integer (an optional sign,
/// digits and `_` separators), whatever its size.
fn is_integer_literal(text: &str) -> bool {
    let digits = text.strip_prefix(['+', '-']).unwrap_or(text);
    digits.starts_with(|c: char| c.is_ascii_digit())
        && digits.chars().all(|c| c.is_ascii_digit() || c == '_')
}

impl Override {
    /// Parses `key.path=value` (the first `=` splits). Errors name the
    /// override's key (or the whole text when there is no `=`): a key path
    /// that is not valid, text that holds more than one TOML value (a
    /// newline and a second `key = value`), an integer beyond 64 bits.
    pub fn parse(text: &str) -> Result<Self, SimConfigError> {
        let Some((key, value)) = text.split_once('=') else {
            return Err(SimConfigError::new(
                text,
                "an override must have the form key.path=value",
            ));
        };
        let key = key.trim();
        parse_path(key)?;
        let value = value.trim();
        let parsed = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
            Ok(mut t) => {
                let v = t.remove("v");
                if let Some(extra) = t.keys().next() {
                    // `--set 'duration_s=1\nseed=3'`: the text sets more
                    // than its key, which would be dropped unseen.
                    return Err(SimConfigError::new(
                        key,
                        format!(
                            "the value must be one TOML value, but the text also sets `{}`",
                            crate::text::excerpt(extra)
                        ),
                    ));
                }
                v
            }
            Err(_) if is_integer_literal(value) => {
                return Err(SimConfigError::new(
                    key,
                    "the integer does not fit in 64 bits",
                ));
            }
            Err(_) => None,
        };
        Ok(Self {
            key: key.to_owned(),
            value: parsed.unwrap_or_else(|| toml::Value::String(value.to_owned())),
        })
    }

    /// Applies the override to `root` by the merge rule (type doc): a table
    /// without `kind` as one override per entry (`key.entry`), recursively;
    /// any other value set at the key, creating missing tables on the way
    /// (a key that does not belong there is then rejected by the typed
    /// deserialisation, with its path). Errors: a key path that is not valid
    /// or too long, an index into something that is not an array or out of
    /// its range, a key below a value that is not a table.
    pub fn apply(&self, root: &mut toml::Table) -> Result<(), SimConfigError> {
        let path = parse_path(&self.key)?;
        if let toml::Value::Table(entries) = &self.value {
            if !entries.contains_key("kind") {
                for (k, v) in entries {
                    Override {
                        key: format!("{}.{k}", self.key),
                        value: v.clone(),
                    }
                    .apply(root)?;
                }
                return Ok(());
            }
        }
        self.set(root, &path)
    }

    /// Sets the value at `path` (this override's parsed key) in `root`
    /// ([`apply`](Self::apply) without the merge).
    fn set(&self, root: &mut toml::Table, path: &[Segment]) -> Result<(), SimConfigError> {
        let mut here = String::new();
        let mut slot: &mut toml::Value = {
            let Some(Segment::Key(first)) = path.first() else {
                return Err(SimConfigError::new(&self.key, "must start with a key"));
            };
            here.push_str(first);
            if path.len() == 1 {
                root.insert(first.clone(), self.value.clone());
                return Ok(());
            }
            root.entry(first.clone())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        };
        for (i, seg) in path.iter().enumerate().skip(1) {
            let last = i == path.len() - 1;
            match seg {
                Segment::Key(k) => {
                    let toml::Value::Table(t) = slot else {
                        return Err(SimConfigError::new(
                            &here,
                            format!("is not a table, so it has no key `{k}`"),
                        ));
                    };
                    here = join(&here, k);
                    if last {
                        t.insert(k.clone(), self.value.clone());
                        return Ok(());
                    }
                    slot = t
                        .entry(k.clone())
                        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                }
                Segment::Index(n) => {
                    let toml::Value::Array(a) = slot else {
                        return Err(SimConfigError::new(
                            &here,
                            format!("is not an array, so it has no index [{n}]"),
                        ));
                    };
                    let len = a.len();
                    let Some(item) = a.get_mut(*n) else {
                        return Err(SimConfigError::new(
                            format!("{here}[{n}]"),
                            format!("index out of range: `{here}` has {len} entries"),
                        ));
                    };
                    here = format!("{here}[{n}]");
                    if last {
                        *item = self.value.clone();
                        return Ok(());
                    }
                    slot = item;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
