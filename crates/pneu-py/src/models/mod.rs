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
use numpy::PyArray1;
use pneu_core::valve::InverseCommand;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyTuple};

pub mod controllers;
pub mod estimation;
pub mod flow;
pub mod friction;
pub mod hysteresis;
pub mod identify;
pub mod valve;

/// Adds the model classes and functions to the module `m`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<flow::Iso6358>()?;
    m.add_class::<flow::Orifice>()?;
    m.add_class::<valve::ProportionalValve>()?;
    m.add_class::<valve::PwmValve>()?;
    m.add_class::<friction::Stribeck>()?;
    m.add_class::<hysteresis::Mpi>()?;
    m.add_class::<estimation::Rls>()?;
    m.add_class::<estimation::Projection>()?;
    identify::register(m)?;
    m.add_class::<controllers::Controller>()?;
    m.add_class::<controllers::ControlStep>()?;
    Ok(())
}

/// Array arguments of one vectorised call, broadcast to a common length.
pub(crate) struct Broadcast<'py, const K: usize> {
    /// `K` converted arguments.
    slices: [F64Slice<'py>; K],
    /// The common length.
    pub n: usize,
    /// The arguments' names.
    names: [String; K],
    /// Every argument was a scalar: return a float.
    pub scalar: bool,
}

impl<'py, const K: usize> Broadcast<'py, K> {
    /// Converts `args` (`(object, name)`) and checks that each has length 1
    /// or the common length (`ValueError` naming the first that has not).
    pub fn new(args: [(&Bound<'py, PyAny>, &str); K]) -> PyResult<Self> {
        let v: Vec<F64Slice<'py>> = args
            .iter()
            .map(|(o, name)| f64_slice(o, name))
            .collect::<PyResult<_>>()?;
        let v: [F64Slice<'py>; K] = v
            .try_into()
            .map_err(|_| PyValueError::new_err("internal error: argument count"))?;
        let scalar = v.iter().all(|s| s.scalar);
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
            names: args.each_ref().map(|(_, name)| (*name).to_owned()),
            n,
            scalar,
        })
    }

    /// The borrowed values (length 1 or `n` each).
    pub fn values(&self) -> [&[f64]; K] {
        self.slices.each_ref().map(|s| s.as_slice())
    }

    /// The names of the arguments.
    fn names(&self) -> [&str; K] {
        self.names.each_ref().map(|n| n.as_str())
    }

    /// `ValueError` for the first sample whose arguments (and the scalar
    /// keyword arguments `kwargs`) are all finite but whose result `out`
    /// is not: the law overflowed (inputs near the largest float64), which
    /// is refused rather than returned as NaN or an infinity. The message
    /// names the arguments with their values.
    pub fn check_finite<R: SampleResult>(
        &self,
        kwargs: &[(&str, f64)],
        out: &[R],
        per_sample: usize,
    ) -> PyResult<()> {
        if kwargs.iter().any(|(_, x)| !x.is_finite()) {
            return Ok(());
        }
        let vals = self.values();
        for i in 0..self.n {
            let finite_in = vals.iter().all(|s| at(s, i).is_finite());
            let start = i * per_sample;
            let finite_out = out
                .get(start..start + per_sample)
                .is_none_or(|o| o.iter().all(|x| x.value().is_finite()));
            if finite_in && !finite_out {
                let mut given: Vec<String> = self
                    .names()
                    .iter()
                    .zip(vals.iter())
                    .map(|(n, s)| format!("{n}={:e}", at(s, i)))
                    .collect();
                given.extend(kwargs.iter().map(|(n, x)| format!("{n}={x:e}")));
                return Err(PyValueError::new_err(format!(
                    "the result at index {i} overflows for finite arguments ({}): values this large are outside the law's range",
                    given.join(", ")
                )));
            }
        }
        Ok(())
    }

    /// The one value of a scalar call, else the array.
    pub fn result<'a>(&self, py: Python<'a>, out: Vec<f64>) -> PyResult<Bound<'a, PyAny>> {
        f64::to_python(py, self.scalar, out)
    }
}

/// The object `slf` borrowed for a call that changes it and releases the
/// GIL (a long `forward` or `run`): a second thread calling such a method
/// on the same object meanwhile gets `RuntimeError` saying so (pyo3's own
/// message is "Already borrowed").
pub(crate) fn exclusive<'py, T>(slf: &Bound<'py, T>) -> PyResult<PyRefMut<'py, T>>
where
    T: pyo3::PyClass<Frozen = pyo3::pyclass::boolean_struct::False>,
{
    slf.try_borrow_mut().map_err(|_| {
        let name = crate::args::type_name(slf.as_any());
        pyo3::exceptions::PyRuntimeError::new_err(format!(
            "this `{name}` object is in use by another thread: calls that change one object must not overlap (use one object per thread, or a lock)"
        ))
    })
}

/// Sample `i` of a broadcast argument.
#[inline(always)]
pub(crate) fn at(s: &[f64], i: usize) -> f64 {
    match s {
        [x] => *x,
        _ => s.get(i).copied().unwrap_or(f64::NAN),
    }
}

/// What a law gives per sample of a vectorised call ([`map`]), and how the
/// call's samples become its Python result.
pub(crate) trait SampleResult: Send + Sized {
    /// The float that must be finite for finite arguments
    /// ([`Broadcast::check_finite`]).
    fn value(&self) -> f64;

    /// The call's result from its samples `out` (`scalar`: every array
    /// argument was a scalar).
    fn to_python(py: Python<'_>, scalar: bool, out: Vec<Self>) -> PyResult<Bound<'_, PyAny>>;
}

/// A value per sample: a float for scalar arguments, else a float64 array.
impl SampleResult for f64 {
    fn value(&self) -> f64 {
        *self
    }

    fn to_python(py: Python<'_>, scalar: bool, out: Vec<Self>) -> PyResult<Bound<'_, PyAny>> {
        Ok(match (scalar, out.as_slice()) {
            (true, [x]) => PyFloat::new(py, *x).into_any(),
            _ => to_numpy(py, out).into_any(),
        })
    }
}

/// An inverse map's command and `saturated` flag per sample: the tuple
/// `(commands, flags)`, a float and a bool for scalar arguments, else a
/// float64 and a bool array.
impl SampleResult for InverseCommand<f64> {
    fn value(&self) -> f64 {
        self.command
    }

    fn to_python(py: Python<'_>, scalar: bool, out: Vec<Self>) -> PyResult<Bound<'_, PyAny>> {
        let (commands, flags): (Vec<f64>, Vec<bool>) =
            out.into_iter().map(|r| (r.command, r.saturated)).unzip();
        let flags = match (scalar, flags.as_slice()) {
            (true, [flag]) => PyBool::new(py, *flag).to_owned().into_any(),
            _ => PyArray1::from_vec(py, flags).into_any(),
        };
        let commands = f64::to_python(py, scalar, commands)?;
        Ok(PyTuple::new(py, [commands, flags])?.into_any())
    }
}

/// Evaluates `f` sample by sample over broadcast arguments, GIL released.
pub(crate) fn map<'py, const K: usize, R, F>(
    py: Python<'py>,
    args: [(&Bound<'py, PyAny>, &str); K],
    kwargs: &[(&str, f64)],
    f: F,
) -> PyResult<Bound<'py, PyAny>>
where
    R: SampleResult,
    F: Fn([f64; K]) -> R + Send + Sync,
{
    let b = Broadcast::new(args)?;
    let vals = b.values();
    let n = b.n;
    let out: Vec<R> = py.detach(|| (0..n).map(|i| f(vals.map(|s| at(s, i)))).collect());
    b.check_finite(kwargs, &out, 1)?;
    R::to_python(py, b.scalar, out)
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
/// - `new(a, b; c = 1.0, ...) => body;`: the constructor over real
///   arguments (`a`, `b` positional, `c` keyword-only with its default),
///   each converted by its [`crate::args::real_arg`] rule, returning `body`
///   (a `PyResult<Self>`);
/// - `presets(Config) { /// doc \n name, ... }`: a static method per preset
///   `Config::name()`, built by the class's `build`;
/// - `getters(law) { /// doc \n field, ... }`: a float getter per field of
///   `self.law.config()`;
/// - `map { /// doc \n fn name(a, b; temp: f64 = 293.15) law => body; }`: a
///   method over broadcast array arguments `a`, `b` (see [`map`]) and scalar
///   keyword defaults, evaluating `body` per sample with the field `law`
///   copied out of `self` and `a`, `b` bound to the sample's floats; `body`
///   gives a [`SampleResult`] (a float, or an inverse map's command and
///   `saturated` flag).
///
/// The Python signature is the argument list as written.
macro_rules! py_methods {
    (
        impl $ty:ident { $($item:tt)* }
        $(new($($na:ident),+ $(; $($nk:ident = $ndef:tt),+)?) => $nbody:expr;)?
        $(presets($pcfg:ty) { $($(#[doc = $pdoc:literal])* $p:ident),* $(,)? })?
        $(getters($gfield:ident) { $($(#[doc = $gdoc:literal])* $g:ident),* $(,)? })?
        $(map { $(
            $(#[doc = $mdoc:literal])*
            fn $m:ident($($ma:ident),+ $(; $($ms:ident: $mst:ty = $mdef:tt),+)?)
                $mfield:ident => $mbody:expr;
        )* })?
    ) => {
        #[pymethods]
        impl $ty {
            $(
                #[new]
                #[pyo3(signature = ($($na),+ $(, *, $($nk = $ndef),+)?))]
                #[allow(clippy::too_many_arguments)]
                fn new(
                    $(#[pyo3(from_py_with = $crate::args::real_arg::$na)] $na: f64,)+
                    $($(#[pyo3(from_py_with = $crate::args::real_arg::$nk)] $nk: f64,)+)?
                ) -> PyResult<Self> {
                    $nbody
                }
            )?

            $($(
                $(#[doc = $pdoc])*
                #[staticmethod]
                fn $p() -> PyResult<Self> {
                    Self::build(<$pcfg>::$p())
                }
            )*)?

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
                    $($(#[pyo3(from_py_with = $crate::args::real_arg::$ms)] $ms: $mst,)+)?
                ) -> PyResult<Bound<'py, PyAny>> {
                    let $mfield = self.$mfield;
                    $crate::models::map(
                        py,
                        [$(($ma, stringify!($ma))),+],
                        &[$($((stringify!($ms), $ms)),+)?],
                        move |[$($ma),+]| $mbody,
                    )
                }
            )*)?
        }
    };
}
pub(crate) use py_methods;
