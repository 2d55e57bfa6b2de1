//! numpy arguments: checked conversion of a Python argument to a contiguous
//! 1-D `f64` array borrowed as `&[f64]`, and the array results.
//!
//! Rules (the same for every binding, so users meet one behaviour):
//!
//! - a numpy array of a real dtype (float, signed or unsigned integer) or any
//!   sequence of real numbers (list, tuple, `pandas.Series` / `Index`,
//!   array-like) is converted to a contiguous `float64` array (no copy when
//!   it already is one);
//! - the dtype is the one numpy infers for the argument as given, so any
//!   other dtype (bool, complex, object, string, datetime: `[True]`,
//!   `[1j]`, `["0.5"]`, `[1.0, None]`), a masked array (its mask would be
//!   lost) or an object that is not array-like raises `TypeError` naming the
//!   argument;
//! - a 0-d argument (a Python or numpy scalar) is one value, flagged
//!   [`F64Slice::scalar`];
//! - a number of dimensions other than one raises `ValueError` naming the
//!   argument and the shape found;
//! - [`f64_slice_finite`] also raises `ValueError` naming the argument and the
//!   first index holding NaN or an infinity.
//!
//! Results go back to numpy without a copy: [`to_numpy`] hands the `Vec`'s
//! buffer to the array.

use numpy::{
    PyArray1, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray1, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyFloat, PyInt, PyString};
use std::ops::Deref;

/// A contiguous 1-D `float64` array borrowed read-only for the call: derefs
/// to `&[f64]`.
pub struct F64Slice<'py> {
    array: PyReadonlyArray1<'py, f64>,
    /// The argument was 0-d (a Python or numpy scalar, a 0-d array): one
    /// value, returned as a float by the vectorised maps.
    pub scalar: bool,
}

impl<'py> F64Slice<'py> {
    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        // Contiguity is checked when the slice is made (`f64_slice`).
        self.array.as_slice().unwrap_or(&[])
    }

    /// The numpy array itself (to return it unchanged, or keep it).
    pub fn array(&self) -> &Bound<'py, PyArray1<f64>> {
        &self.array
    }
}

impl Deref for F64Slice<'_> {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        self.as_slice()
    }
}

fn type_error(name: &str, what: &str) -> PyErr {
    PyTypeError::new_err(format!(
        "`{name}` must be an array of real numbers (float64), got {what}"
    ))
}

/// Converts the argument `obj` called `name` to a contiguous 1-D `float64`
/// array (module doc: `TypeError` for a wrong dtype or a non-array,
/// `ValueError` for a wrong number of dimensions). NaN and infinities pass;
/// see [`f64_slice_finite`]. A 0-d argument (a Python or numpy scalar, a
/// 0-d array) gives one value and [`F64Slice::scalar`].
pub fn f64_slice<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<F64Slice<'py>> {
    let py = obj.py();
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(name, "a string"));
    }
    // A Python number is one value by the scalar rule (an int past 64 bits
    // is a float, as everywhere else, not an object array).
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        let x = crate::args::real(obj, name)?;
        let array = PyArray1::from_vec(py, vec![x]).readonly();
        return Ok(F64Slice {
            array,
            scalar: true,
        });
    }
    let given = real_array(obj, name)?;
    let scalar = given.ndim() == 0;
    if given.ndim() > 1 {
        let shape: Vec<String> = given.shape().iter().map(|d| d.to_string()).collect();
        return Err(PyValueError::new_err(format!(
            "`{name}` must be 1-D, got shape ({})",
            shape.join(", ")
        )));
    }
    let np = py.import("numpy")?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let converted = np
        .getattr("ascontiguousarray")?
        .call((&given,), Some(&kwargs))
        .map_err(|e| conversion_error(py, e, name, obj))?;
    let typed = converted
        .cast_into::<PyArray1<f64>>()
        .map_err(|_| type_error(name, "an object numpy cannot convert"))?;
    let array = typed.try_readonly().map_err(|e| {
        PyValueError::new_err(format!("`{name}` cannot be borrowed for reading: {e}"))
    })?;
    if array.as_slice().is_err() {
        return Err(PyValueError::new_err(format!(
            "`{name}` is not contiguous after conversion"
        )));
    }
    Ok(F64Slice { array, scalar })
}

/// The argument `obj` called `name` as the numpy array numpy infers from it
/// (no cast), `TypeError` naming it unless that is an array of a real
/// dtype (module doc: strings, masked arrays, bool, complex, object and
/// datetime dtypes are refused).
pub fn real_array<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<Bound<'py, PyUntypedArray>> {
    let py = obj.py();
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(name, "a string"));
    }
    let np = py.import("numpy")?;
    if obj.is_instance(&np.getattr("ma")?.getattr("MaskedArray")?)? {
        return Err(type_error(
            name,
            "a masked array (fill the masked values first, e.g. `.filled(np.nan)`)",
        ));
    }
    // The dtype numpy infers for the argument as given: a list of strings,
    // bools, complex numbers or objects is refused here, not cast.
    let given = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => np
            .getattr("asarray")?
            .call1((obj,))
            .and_then(|a| Ok(a.cast_into::<PyUntypedArray>()?))
            .map_err(|e| conversion_error(py, e, name, obj))?,
    };
    let dtype = given.dtype();
    if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
        return Err(type_error(name, &format!("an array of dtype {dtype}")));
    }
    Ok(given)
}

/// The `TypeError` naming `name` for an argument numpy could not convert
/// (`e`, kept as the cause); an exception that is not an `Exception`
/// (`KeyboardInterrupt`) is passed on unchanged.
fn conversion_error(py: Python<'_>, e: PyErr, name: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    if !e.is_instance_of::<pyo3::exceptions::PyException>(py) {
        return e;
    }
    let tname = obj
        .get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into());
    let err = type_error(name, &format!("a `{tname}` ({e})"));
    err.set_cause(py, Some(e));
    err
}

/// [`f64_slice`], and `ValueError` naming the argument and the index when a
/// value is NaN or infinite.
pub fn f64_slice_finite<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<F64Slice<'py>> {
    let s = f64_slice(obj, name)?;
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "`{name}` must be finite, got {} at index {i}",
            pneu_sim::error::Num(s.get(i).copied().unwrap_or(f64::NAN))
        )));
    }
    Ok(s)
}

/// `ValueError` unless the arrays `a` (called `name_a`) and `b` have the same
/// length.
pub fn check_same_len(name_a: &str, a: &[f64], name_b: &str, b: &[f64]) -> PyResult<()> {
    if a.len() == b.len() {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "`{name_a}` and `{name_b}` must have the same length, got {} and {}",
            a.len(),
            b.len()
        )))
    }
}

/// `ValueError` naming the argument unless the scalar `x` is finite.
pub fn finite_f64(x: f64, name: &str) -> PyResult<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(PyValueError::new_err(format!(
            "`{name}` must be finite, got {}",
            pneu_sim::error::Num(x)
        )))
    }
}

/// A numpy array owning `v`'s buffer (no copy).
pub fn to_numpy(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}
