//! numpy arguments: checked conversion of a Python argument to a contiguous
//! 1-D `f64` array borrowed as `&[f64]`, and the array results.
//!
//! Rules (the same for every binding, so users meet one behaviour):
//!
//! - a numpy array of a real dtype (float, signed or unsigned integer) or any
//!   sequence of real numbers (list, tuple, array-like) is converted to a
//!   contiguous `float64` array (no copy when it already is one);
//! - any other dtype (bool, complex, object, string, datetime) or an object
//!   that is not array-like raises `TypeError` naming the argument;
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
use pyo3::types::{PyBytes, PyString};
use std::ops::Deref;

/// A contiguous 1-D `float64` array borrowed read-only for the call: derefs
/// to `&[f64]`.
pub struct F64Slice<'py> {
    array: PyReadonlyArray1<'py, f64>,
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
        "`{name}` must be a 1-D array of real numbers (float64), got {what}"
    ))
}

/// Converts the argument `obj` called `name` to a contiguous 1-D `float64`
/// array (module doc: `TypeError` for a wrong dtype or a non-array,
/// `ValueError` for a wrong number of dimensions). NaN and infinities pass;
/// see [`f64_slice_finite`].
pub fn f64_slice<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<F64Slice<'py>> {
    let py = obj.py();
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(type_error(name, "a string"));
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let dtype = a.dtype();
        if !matches!(dtype.kind(), b'f' | b'i' | b'u') {
            return Err(type_error(name, &format!("an array of dtype {dtype}")));
        }
    }
    let np = py.import("numpy")?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", np.getattr("float64")?)?;
    let converted = match np.getattr("ascontiguousarray")?.call((obj,), Some(&kwargs)) {
        Ok(c) => c,
        Err(e) => {
            let tname = obj
                .get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "?".into());
            return Err(type_error(name, &format!("a `{tname}` ({e})")));
        }
    };
    let untyped = converted
        .cast::<PyUntypedArray>()
        .map_err(|_| type_error(name, "an object numpy cannot convert"))?;
    if untyped.ndim() != 1 {
        let shape: Vec<String> = untyped.shape().iter().map(|d| d.to_string()).collect();
        return Err(PyValueError::new_err(format!(
            "`{name}` must be 1-D, got shape ({})",
            shape.join(", ")
        )));
    }
    // An array-like of objects (a list of strings, None) arrives here as
    // float64 only if numpy could convert each element: the dtype is float64
    // after `ascontiguousarray(..., dtype=float64)`.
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
    Ok(F64Slice { array })
}

/// [`f64_slice`], and `ValueError` naming the argument and the index when a
/// value is NaN or infinite.
pub fn f64_slice_finite<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<F64Slice<'py>> {
    let s = f64_slice(obj, name)?;
    if let Some(i) = s.iter().position(|x| !x.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "`{name}` must be finite, got {} at index {i}",
            pneu_sim::error::Num(s[i])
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
