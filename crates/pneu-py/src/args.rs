//! Scalar arguments: every real, count and text argument of the bindings is
//! converted here, so a wrong one raises the same error everywhere, naming
//! the argument in its message.
//!
//! Rules:
//!
//! - a real ([`real`]) is a Python `int` or `float` or a numpy real scalar
//!   (float, signed or unsigned integer; a 0-d array of such a dtype). A
//!   `bool` (Python or numpy), a complex number, a string, `None` and
//!   anything else raise `TypeError`; an `int` too large for a float64
//!   raises `ValueError`. NaN and infinities pass (the configs and laws
//!   refuse or handle them, naming the field);
//! - a count ([`count`]) is a Python or numpy integer (not a bool) in
//!   `0..=max`: `TypeError` for another type, `ValueError` outside the range
//!   (the bound keeps the work of one call finite);
//! - a text ([`text`]) is a `str`.
//!
//! pyo3 converts arguments before the function body runs and names the
//! argument only in a note, so the bindings take their scalars through the
//! converters of [`real_arg`], [`opt_real_arg`], [`count_arg`] and
//! [`text_arg`] (`#[pyo3(from_py_with = crate::args::real_arg::temp)]`):
//! one function per argument name, each calling the rule with that name.

use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt, PyString};

/// The Python type name of `obj` (for messages).
pub fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// The numpy dtype kind of `obj` (`b'f'`, `b'i'`, `b'b'`, ...) when it is a
/// numpy scalar or a 0-d array, else `None`.
fn numpy_scalar_kind(obj: &Bound<'_, PyAny>) -> PyResult<Option<u8>> {
    let py = obj.py();
    let Ok(np) = py.import("numpy") else {
        return Ok(None);
    };
    let is_generic = obj.is_instance(&np.getattr("generic")?)?;
    let is_0d_array =
        obj.is_instance(&np.getattr("ndarray")?)? && obj.getattr("ndim")?.extract::<usize>()? == 0;
    if !(is_generic || is_0d_array) {
        return Ok(None);
    }
    let kind: String = obj.getattr("dtype")?.getattr("kind")?.extract()?;
    Ok(kind.bytes().next())
}

fn not_real(name: &str, obj: &Bound<'_, PyAny>) -> PyErr {
    let what = if obj.is_instance_of::<PyBool>() {
        format!(
            "a bool ({})",
            obj.repr().map(|r| r.to_string()).unwrap_or_default()
        )
    } else {
        format!("`{}`", type_name(obj))
    };
    PyTypeError::new_err(format!(
        "`{name}` must be a real number (int or float), got {what}"
    ))
}

/// `obj` as a float for the argument `name` (module doc).
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let py = obj.py();
    if obj.is_instance_of::<PyBool>() {
        return Err(not_real(name, obj));
    }
    let as_float = |o: &Bound<'_, PyAny>| -> PyResult<f64> {
        o.extract::<f64>().map_err(|e| {
            if e.is_instance_of::<PyOverflowError>(py) {
                PyValueError::new_err(format!(
                    "`{name}` is too large for a float64: {}",
                    o.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            } else {
                not_real(name, o)
            }
        })
    };
    if obj.is_instance_of::<PyFloat>() || obj.is_instance_of::<PyInt>() {
        return as_float(obj);
    }
    match numpy_scalar_kind(obj)? {
        Some(b'f' | b'i' | b'u') => as_float(&obj.call_method0("item")?),
        _ => Err(not_real(name, obj)),
    }
}

/// [`real`], or `None` for `None`.
pub fn opt_real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<f64>> {
    if obj.is_none() {
        Ok(None)
    } else {
        real(obj, name).map(Some)
    }
}

/// `obj` as a count in `0..=max` for the argument `name` (module doc).
pub fn count(obj: &Bound<'_, PyAny>, name: &str, max: usize) -> PyResult<usize> {
    let integer = !obj.is_instance_of::<PyBool>()
        && (obj.is_instance_of::<PyInt>() || matches!(numpy_scalar_kind(obj)?, Some(b'i' | b'u')));
    if !integer {
        let what = if obj.is_instance_of::<PyBool>() {
            "a bool".to_owned()
        } else {
            format!("`{}`", type_name(obj))
        };
        return Err(PyTypeError::new_err(format!(
            "`{name}` must be an integer, got {what}"
        )));
    }
    let value = obj.call_method0("__index__")?;
    let out_of_range = || {
        PyValueError::new_err(format!(
            "`{name}` must be an integer in 0..={max}, got {}",
            value.repr().map(|r| r.to_string()).unwrap_or_default()
        ))
    };
    match value.extract::<i128>() {
        Ok(v) if (0..=max as i128).contains(&v) => usize::try_from(v).map_err(|_| out_of_range()),
        _ => Err(out_of_range()),
    }
}

/// `obj` as text for the argument `name` (module doc).
pub fn text(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    match obj.cast::<PyString>() {
        Ok(s) => Ok(s.to_str()?.to_owned()),
        Err(_) => Err(PyTypeError::new_err(format!(
            "`{name}` must be a str, got `{}`",
            type_name(obj)
        ))),
    }
}

/// One converter per argument name: `fn NAME(obj) -> PyResult<T>` calling
/// `$rule(obj, "NAME")`.
macro_rules! by_name {
    ($rule:path => $t:ty: $($arg:ident),* $(,)?) => {
        $(
            #[doc = concat!("The argument `", stringify!($arg), "` (see [`", stringify!($rule), "`]).")]
            pub fn $arg(obj: &Bound<'_, PyAny>) -> PyResult<$t> {
                $rule(obj, stringify!($arg))
            }
        )*
    };
}

/// Real arguments by name ([`real`]).
pub mod real_arg {
    use pyo3::prelude::*;
    by_name!(super::real => f64:
        a_e, alpha, b, c_q, conductance, dt, eta, f_d, f_s, f_v, gamma, k_c0, k_c1, k_v, lam,
        lambda_, laminar_ratio, leak_conductance, lower, m, nu, p_atm, q, r_gas, ridge, rho_ref,
        t_ref, tau, temp, u_max, u_min, u_neutral, v_s, v_s_max, v_s_min, x_max, y,
    );
}

/// Optional real arguments by name ([`opt_real`]).
pub mod opt_real_arg {
    use pyo3::prelude::*;
    by_name!(super::opt_real => Option<f64>: dt, duration, p_max, period);
}

/// Text arguments by name ([`text`]).
pub mod text_arg {
    use pyo3::prelude::*;
    by_name!(super::text => String: constraint, name, scenario, units);
}

/// Count arguments by name, each with its bound ([`count`]).
pub mod count_arg {
    use pyo3::prelude::*;

    /// Most alternating rounds of an MPI weight fit.
    pub const MAX_ROUNDS: usize = 10_000;
    /// Most inner iterations of one constrained least-squares solve.
    pub const MAX_ITER: usize = 100_000;
    /// Most points of the Stribeck velocity grid.
    pub const MAX_GRID: usize = 100_000;

    /// The argument `rounds`, in `0..=MAX_ROUNDS`.
    pub fn rounds(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
        super::count(obj, "rounds", MAX_ROUNDS)
    }
    /// The argument `max_iter`, in `0..=MAX_ITER`.
    pub fn max_iter(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
        super::count(obj, "max_iter", MAX_ITER)
    }
    /// The argument `grid`, in `0..=MAX_GRID`.
    pub fn grid(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
        super::count(obj, "grid", MAX_GRID)
    }
}
