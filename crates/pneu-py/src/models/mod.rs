//! The model bindings of `pneu`: flows, valve maps, friction, hysteresis,
//! RLS, projection, the controllers as stateful objects and identification
//! (owned by the models half of the Python package; registered into
//! `pneu._pneu` by [`register`]).
//!
//! One file per concept; every function over arrays follows the rules of
//! [`crate::arrays`] (real dtype or `TypeError`, 1-D or `ValueError`), and
//! array arguments broadcast: each has length 1 (a scalar) or the common
//! length `n`. When every array argument is a Python or numpy scalar the
//! result is a float, otherwise a new numpy array (its buffer is the `Vec`
//! the Rust loop filled, no copy). The GIL is released around the loops.

use crate::arrays::{f64_slice, to_numpy, F64Slice};
use numpy::{PyArray1, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt};

pub mod controllers;
pub mod estimation;
pub mod flow;
pub mod friction;
pub mod hysteresis;
pub mod identify;
pub mod valve;

/// Adds the model classes and functions to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    flow::register(m)?;
    valve::register(m)?;
    friction::register(m)?;
    hysteresis::register(m)?;
    estimation::register(m)?;
    identify::register(m)?;
    controllers::register(m)?;
    Ok(())
}

/// True for a Python or numpy real scalar (not a bool, not an array).
fn is_scalar(obj: &Bound<'_, PyAny>) -> bool {
    if obj.is_instance_of::<PyBool>() {
        return false;
    }
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return true;
    }
    match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.ndim() == 0,
        // numpy integer scalars (np.int64) are neither PyInt nor arrays.
        Err(_) => obj.hasattr("dtype").unwrap_or(false) && obj.hasattr("ndim").unwrap_or(false),
    }
}

/// Array arguments of one vectorised call, broadcast to a common length.
pub(crate) struct Broadcast<'py, const K: usize> {
    /// `K` converted arguments.
    slices: Vec<F64Slice<'py>>,
    /// The common length.
    pub n: usize,
    /// Every argument was a scalar: return a float.
    pub scalar: bool,
}

impl<'py, const K: usize> Broadcast<'py, K> {
    /// Converts `args` (`(object, name)`) and checks that each has length 1
    /// or the common length (`ValueError` naming the first that has not).
    pub fn new(args: [(&Bound<'py, PyAny>, &str); K]) -> PyResult<Self> {
        let scalar = args.iter().all(|(o, _)| is_scalar(o));
        let mut v = Vec::with_capacity(K);
        for (o, name) in args.iter() {
            v.push(f64_slice(o, name)?);
        }
        let n = v
            .iter()
            .map(|s| s.len())
            .filter(|&l| l != 1)
            .max()
            .unwrap_or(1);
        for (s, (_, name)) in v.iter().zip(args.iter()) {
            if s.len() != 1 && s.len() != n {
                let (other, len) = v
                    .iter()
                    .zip(args.iter())
                    .find(|(t, _)| t.len() == n)
                    .map(|(t, (_, nm))| (*nm, t.len()))
                    .unwrap_or(("", n));
                return Err(PyValueError::new_err(format!(
                    "`{name}` has length {} but `{other}` has length {len}; arrays must have the same length or length 1",
                    s.len()
                )));
            }
        }
        Ok(Self {
            slices: v,
            n,
            scalar,
        })
    }

    /// The borrowed values (length 1 or `n` each).
    pub fn values(&self) -> [&[f64]; K] {
        core::array::from_fn(|k| self.slices[k].as_slice())
    }
}

/// Sample `i` of a broadcast argument.
#[inline(always)]
pub(crate) fn at(s: &[f64], i: usize) -> f64 {
    if s.len() == 1 {
        s[0]
    } else {
        s[i]
    }
}

/// Evaluates `f` sample by sample over broadcast arguments, GIL released.
pub(crate) fn map<'py, const K: usize, F>(
    py: Python<'py>,
    args: [(&Bound<'py, PyAny>, &str); K],
    f: F,
) -> PyResult<Bound<'py, PyAny>>
where
    F: Fn([f64; K]) -> f64 + Send + Sync,
{
    let b = Broadcast::new(args)?;
    let vals = b.values();
    let n = b.n;
    let out: Vec<f64> = py.detach(|| {
        (0..n)
            .map(|i| f(core::array::from_fn(|k| at(vals[k], i))))
            .collect()
    });
    if b.scalar {
        Ok(PyFloat::new(py, out[0]).into_any())
    } else {
        Ok(to_numpy(py, out).into_any())
    }
}

/// As [`map`] for a map returning a value and a flag (the inverse maps:
/// command and `saturated`): returns `(values, flags)`, floats and bools for
/// scalar arguments, else a float64 and a bool array.
pub(crate) fn map_flag<'py, const K: usize, F>(
    py: Python<'py>,
    args: [(&Bound<'py, PyAny>, &str); K],
    f: F,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)>
where
    F: Fn([f64; K]) -> (f64, bool) + Send + Sync,
{
    let b = Broadcast::new(args)?;
    let vals = b.values();
    let n = b.n;
    let (out, flags): (Vec<f64>, Vec<bool>) = py.detach(|| {
        (0..n)
            .map(|i| f(core::array::from_fn(|k| at(vals[k], i))))
            .unzip()
    });
    if b.scalar {
        Ok((
            PyFloat::new(py, out[0]).into_any(),
            PyBool::new(py, flags[0]).to_owned().into_any(),
        ))
    } else {
        Ok((
            to_numpy(py, out).into_any(),
            PyArray1::from_vec(py, flags).into_any(),
        ))
    }
}

/// `ValueError` naming `name` unless `s` has exactly `len` entries.
fn check_len(s: &[f64], name: &str, len: usize) -> PyResult<()> {
    if s.len() == len {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "`{name}` must have {len} entries, got {}",
            s.len()
        )))
    }
}

/// A fixed-length vector argument: `ValueError` naming `name` unless it has
/// exactly `len` entries, all finite.
pub(crate) fn vector(obj: &Bound<'_, PyAny>, name: &str, len: usize) -> PyResult<Vec<f64>> {
    let s = crate::arrays::f64_slice_finite(obj, name)?;
    check_len(&s, name, len)?;
    Ok(s.to_vec())
}

/// A fixed-length vector argument that may hold NaN or infinities (the core
/// rejects them itself): `ValueError` naming `name` unless it has exactly
/// `len` entries.
pub(crate) fn vector_any<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    len: usize,
) -> PyResult<F64Slice<'py>> {
    let s = f64_slice(obj, name)?;
    check_len(&s, name, len)?;
    Ok(s)
}

/// Sets `"field": $c.field` in the dict `$d` for each field named, in order
/// (in a function returning `PyResult`).
macro_rules! set_fields {
    ($d:expr, $c:expr, [$($f:ident),* $(,)?]) => {
        $($d.set_item(stringify!($f), $c.$f)?;)*
    };
}
pub(crate) use set_fields;

/// The `#[pymethods]` block of a class (pyo3 reads one block, written out
/// before it expands macros inside it, so the generated methods are written
/// here with it): the items given verbatim, then
///
/// - `getters(law) { /// doc \n field, ... }`: a float getter per field of
///   `self.law.config()`;
/// - `map { /// doc \n fn name(a, b; temp: f64 = 293.15) law => body; }`: a
///   method over broadcast array arguments `a`, `b` (see [`map`]) and scalar
///   keyword defaults, evaluating `body` per sample with the field `law`
///   copied out of `self` and `a`, `b` bound to the sample's floats;
/// - `map_flag { ... }`: the same for a body returning a result with
///   `command` and `saturated` (see [`map_flag`]).
///
/// The Python signature is the argument list as written.
macro_rules! py_methods {
    (
        impl $ty:ident { $($item:tt)* }
        $(getters($gfield:ident) { $($(#[doc = $gdoc:literal])* $g:ident),* $(,)? })?
        $(map { $(
            $(#[doc = $mdoc:literal])*
            fn $m:ident($($ma:ident),+ $(; $($ms:ident: $mst:ty = $mdef:tt),+)?)
                $mfield:ident => $mbody:expr;
        )* })?
        $(map_flag { $(
            $(#[doc = $fdoc:literal])*
            fn $f:ident($($fa:ident),+ $(; $($fs:ident: $fst:ty = $fdef:tt),+)?)
                $ffield:ident => $fbody:expr;
        )* })?
    ) => {
        #[pymethods]
        impl $ty {
            $($item)*

            $($(
                $(#[doc = $gdoc])*
                #[getter]
                fn $g(&self) -> f64 {
                    self.$gfield.config().$g
                }
            )*)?

            $($(
                $(#[doc = $mdoc])*
                #[pyo3(signature = ($($ma),+ $(, $($ms = $mdef),+)?))]
                #[allow(clippy::too_many_arguments)]
                fn $m<'py>(
                    &self,
                    py: Python<'py>,
                    $($ma: &Bound<'py, PyAny>,)+
                    $($($ms: $mst,)+)?
                ) -> PyResult<Bound<'py, PyAny>> {
                    let $mfield = self.$mfield;
                    $crate::models::map(py, [$(($ma, stringify!($ma))),+], move |[$($ma),+]| {
                        $mbody
                    })
                }
            )*)?

            $($(
                $(#[doc = $fdoc])*
                #[pyo3(signature = ($($fa),+ $(, $($fs = $fdef),+)?))]
                #[allow(clippy::too_many_arguments)]
                fn $f<'py>(
                    &self,
                    py: Python<'py>,
                    $($fa: &Bound<'py, PyAny>,)+
                    $($($fs: $fst,)+)?
                ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
                    let $ffield = self.$ffield;
                    $crate::models::map_flag(
                        py,
                        [$(($fa, stringify!($fa))),+],
                        move |[$($fa),+]| {
                            let r = $fbody;
                            (r.command, r.saturated)
                        },
                    )
                }
            )*)?
        }
    };
}
pub(crate) use py_methods;
