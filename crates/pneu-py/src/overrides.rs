//! Override values: Python values as TOML, for `simulate`'s overrides (a
//! dict of dotted keys, like the command's `--set`) and the controllers'
//! overrides (a nested dict merged into the `[controller]` section).
//!
//! Values: `bool` (Python or numpy) is a TOML boolean, an integer (Python
//! or numpy, not a bool) a TOML integer (64 bits, else `pneu.ConfigError`),
//! a float (Python or numpy real) a TOML float (NaN and infinities too: the
//! config checks name the key), a `str` a TOML string, a mapping with `str`
//! keys a table, a list, tuple or other sequence (not `str` or `bytes`) an
//! array, a numpy array or `pandas.Series` / `Index` the array of its values
//! (a 0-d array its one value). Anything else (a complex number, `None`,
//! `bytes`, a set, a datetime, an arbitrary object) raises `TypeError` naming
//! the key.
//!
//! One merge rule for both: a dict value merges into the table at its key,
//! so only the keys it gives change (`{"sensors.cyl1_x": {"noise_std":
//! 1e-5}}` is `{"sensors.cyl1_x.noise_std": 1e-5}`, the sensor's other keys
//! kept); any other value, a list included, replaces what was there. In
//! `simulate`'s overrides a dict with a `kind` key selects a variant of a
//! tagged section and replaces the table whole (`{"controller": {"kind":
//! "replay", "file": "rig.mcap"}}`), since the keys of the old variant do
//! not belong to the new one: the rule of the command's `--set`, applied by
//! the same code (`pneu_sim::config::Override::apply`).
//!
//! Limits, checked before anything is read: containers nest at most
//! [`MAX_DEPTH`] deep, none holds more than [`MAX_ITEMS`] entries (its
//! `len()` is asked first, so a `range(10**12)` is refused at once), and a
//! container that contains itself (`l = []; l.append(l)`) is refused naming
//! the key where it recurs; each is a `ValueError` naming the key.

use crate::args::type_name;
use crate::errors;
use pneu_sim::config::Override;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{
    PyBool, PyByteArray, PyBytes, PyFloat, PyInt, PyList, PyMapping, PySequence, PyString, PyTuple,
};

/// Most levels of nested containers in one override value.
pub const MAX_DEPTH: usize = 32;
/// Most entries of one container in an override value.
pub const MAX_ITEMS: usize = 1_000_000;

/// The containers being converted, outermost first (their ids), for the
/// depth and cycle checks.
struct Path {
    ids: Vec<usize>,
}

impl Path {
    /// Enters the container `v` at `key`: `ValueError` if it is too deep or
    /// already on the path.
    fn enter(&mut self, key: &str, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let id = v.as_ptr() as usize;
        if self.ids.contains(&id) {
            return Err(PyValueError::new_err(format!(
                "override `{key}`: the value contains itself (a cyclic container has no TOML form)"
            )));
        }
        if self.ids.len() >= MAX_DEPTH {
            return Err(PyValueError::new_err(format!(
                "override `{key}`: containers nest more than {MAX_DEPTH} deep"
            )));
        }
        self.ids.push(id);
        Ok(())
    }

    fn leave(&mut self) {
        self.ids.pop();
    }
}

/// `ValueError` naming `key` unless the container `v` has at most
/// [`MAX_ITEMS`] entries; returns the count.
fn checked_len(key: &str, v: &Bound<'_, PyAny>) -> PyResult<usize> {
    let n = v.len().map_err(|e| {
        PyTypeError::new_err(format!(
            "override `{key}`: a `{}` without a length ({e})",
            type_name(v)
        ))
    })?;
    if n > MAX_ITEMS {
        return Err(PyValueError::new_err(format!(
            "override `{key}`: {n} entries, more than the {MAX_ITEMS} allowed"
        )));
    }
    Ok(n)
}

fn no_toml_form(key: &str, v: &Bound<'_, PyAny>) -> PyErr {
    PyTypeError::new_err(format!(
        "override `{key}`: a value of type `{}` has no TOML form (use bool, int, float, str, list or dict)",
        type_name(v)
    ))
}

fn too_big(key: &str) -> PyErr {
    errors::sim_config_error(&pneu_sim::SimConfigError::new(
        key,
        "the integer does not fit in 64 bits",
    ))
}

/// The dtype kind of a numpy scalar or array `v`, else `None`.
fn numpy_kind(v: &Bound<'_, PyAny>) -> PyResult<Option<(u8, bool)>> {
    let py = v.py();
    let Ok(np) = py.import("numpy") else {
        return Ok(None);
    };
    let is_array = v.is_instance(&np.getattr("ndarray")?)?;
    if !(is_array || v.is_instance(&np.getattr("generic")?)?) {
        return Ok(None);
    }
    let kind: String = v.getattr("dtype")?.getattr("kind")?.extract()?;
    Ok(kind.bytes().next().map(|k| (k, is_array)))
}

/// The keys and values of the mapping `m` (its `len()` checked first).
fn mapping_items<'py>(
    key: &str,
    m: &Bound<'py, PyMapping>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    checked_len(key, m.as_any())?;
    string_items(m, |k| {
        format!("override `{key}`: table keys must be strings, got {k}")
    })?
    .collect()
}

/// The items of the mapping `m` one by one, each key as a string; a key
/// that is not a string gives `TypeError` with the message `not_text(repr
/// of the key)`.
fn string_items<'py>(
    m: &Bound<'py, PyMapping>,
    not_text: impl Fn(String) -> String,
) -> PyResult<impl Iterator<Item = PyResult<(String, Bound<'py, PyAny>)>>> {
    Ok(m.items()?.into_iter().map(move |item| {
        let (k, x): (Bound<'py, PyAny>, Bound<'py, PyAny>) = item.extract()?;
        let k: String = k.extract().map_err(|_| {
            let repr = k.repr().map(|r| r.to_string()).unwrap_or_default();
            PyTypeError::new_err(not_text(repr))
        })?;
        Ok((k, x))
    }))
}

fn value(key: &str, v: &Bound<'_, PyAny>, path: &mut Path) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v
            .extract::<i64>()
            .map(toml::Value::Integer)
            .map_err(|_| too_big(key));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if v.is_instance_of::<PyBytes>() || v.is_instance_of::<PyByteArray>() {
        return Err(no_toml_form(key, v));
    }
    match numpy_kind(v)? {
        // A numpy array (0-d or not): its values as Python objects.
        Some((kind, true)) => {
            if !matches!(kind, b'b' | b'i' | b'u' | b'f' | b'U' | b'O') {
                return Err(no_toml_form(key, v));
            }
            // Entered like a container: an object array may hold itself.
            path.enter(key, v)?;
            let out = value(key, &v.call_method0("tolist")?, path);
            path.leave();
            return out;
        }
        // A numpy scalar as the Python value of its kind (not `.item()`,
        // which returns a `longdouble` unchanged).
        Some((kind @ (b'b' | b'i' | b'u' | b'f' | b'U'), false)) => {
            let builtin = match kind {
                b'b' => "bool",
                b'i' | b'u' => "int",
                b'f' => "float",
                _ => "str",
            };
            let py_value = v.py().import("builtins")?.getattr(builtin)?.call1((v,))?;
            return value(key, &py_value, path);
        }
        Some(_) => return Err(no_toml_form(key, v)),
        None => {}
    }
    if let Ok(m) = v.cast::<PyMapping>() {
        path.enter(key, v)?;
        let mut t = toml::Table::new();
        for (k, x) in mapping_items(key, m)? {
            let sub = format!("{key}.{k}");
            t.insert(k, value(&sub, &x, path)?);
        }
        path.leave();
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>()
        || v.is_instance_of::<PyTuple>()
        || v.cast::<PySequence>().is_ok()
    {
        path.enter(key, v)?;
        let n = checked_len(key, v)?;
        let mut a = Vec::with_capacity(n);
        for (i, x) in v.try_iter()?.enumerate() {
            if i >= n {
                return Err(PyValueError::new_err(format!(
                    "override `{key}`: yields more entries than its length {n}"
                )));
            }
            a.push(value(&format!("{key}[{i}]"), &x?, path)?);
        }
        path.leave();
        return Ok(toml::Value::Array(a));
    }
    // pandas Series / Index and other array-likes: their numpy values.
    if v.hasattr("__array__")? {
        let arr = v.py().import("numpy")?.getattr("asarray")?.call1((v,))?;
        return value(key, &arr, path);
    }
    Err(no_toml_form(key, v))
}

/// `simulate`'s `overrides` (a mapping of dotted keys to values, or `None`)
/// as pneu-sim overrides, in the mapping's order (module doc).
pub fn override_list(overrides: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<Override>> {
    let mut out = Vec::new();
    let Some(o) = overrides.filter(|o| !o.is_none()) else {
        return Ok(out);
    };
    let m = o.cast::<PyMapping>().map_err(|_| {
        PyTypeError::new_err(format!(
            "`overrides` must be a dict of dotted keys to values, got `{}`",
            type_name(o)
        ))
    })?;
    let mut path = Path { ids: Vec::new() };
    path.enter("overrides", o)?;
    checked_len("overrides", o)?;
    let not_text =
        |k| format!("`overrides` keys must be dotted key strings ('plant.mass'), got {k}");
    for item in string_items(m, not_text)? {
        let (key, v) = item?;
        // A mapping value stays one table: `Override::apply` merges it.
        let value = value(&key, &v, &mut path)?;
        out.push(Override { key, value });
    }
    Ok(out)
}

/// A nested mapping `d` (the argument `name`) as a TOML table, keys named
/// `name.key` in errors (module doc).
pub fn table(name: &str, d: &Bound<'_, PyAny>) -> PyResult<toml::Table> {
    let mut path = Path { ids: Vec::new() };
    match value(name, d, &mut path)? {
        toml::Value::Table(t) => Ok(t),
        _ => Err(PyTypeError::new_err(format!(
            "`{name}` must be a dict, got `{}`",
            type_name(d)
        ))),
    }
}
