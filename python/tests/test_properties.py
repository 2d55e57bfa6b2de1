"""Property-based tests (Hypothesis) of the Python API's promise, over every
public function and method: whatever one argument is (floats with NaN,
infinities, subnormals and huge values, ints past 64 bits, bools, complex
numbers, numeric and other strings, None, nested and cyclic containers,
numpy arrays of every dtype, shape, order and stride, masked arrays,
datetimes, pandas Series and Index), the call

- returns a result of the right shape, finite wherever the input was, or
- raises an ``Exception`` subclass (never ``PanicException``, which is a
  ``BaseException``) whose message names the argument (or its config key),

and a stateful object is unchanged after a call that raised. The inputs
that once crashed the interpreter (cyclic and deep override containers) run
in a subprocess. Profiles (conftest.py): ``ci`` (default, derandomised,
bounded) and ``long`` (``HYPOTHESIS_PROFILE=long``).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import assume, given  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import pneu  # noqa: E402

# A silent cast (complex to real drops the imaginary part) is a wrong
# result: numpy's warning fails the test.
pytestmark = pytest.mark.filterwarnings("error::numpy.exceptions.ComplexWarning")

try:
    import pandas as pd
except ImportError:  # pragma: no cover - pandas is a test extra
    pd = None

# -- hostile values ------------------------------------------------------------

FLOATS = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True) | st.sampled_from(
    [0.0, -0.0, 5e-324, 1e-308, 1.7e308, -1.7e308, 1e300, float("nan"), float("inf"), float("-inf")]
)
INTS = st.integers() | st.sampled_from([0, -1, 2**63, -(2**63) - 1, 10**400])
NUMPY_SCALARS = st.sampled_from(
    [np.float32(1.5), np.float64("nan"), np.int8(-3), np.uint64(2**64 - 1), np.bool_(True), np.complex64(1 + 2j),
     np.longdouble(1e300), np.longdouble(1.5), np.array([np.longdouble(2.0)]), np.float16(65504), np.datetime64("2020-01-01"), np.str_("1.0"), np.array(2.0),
     np.array(True), np.array("x")]
)
SCALARS = FLOATS | INTS | st.booleans() | st.complex_numbers() | NUMPY_SCALARS | st.none() | st.text(max_size=8) | st.sampled_from(
    ["0.5", "nan", "1e308", "", b"1.0", object(), Ellipsis, 1.5 + 0j]
)
DTYPES = (
    hnp.floating_dtypes() | hnp.integer_dtypes() | hnp.unsigned_integer_dtypes() | hnp.boolean_dtypes()
    | hnp.complex_number_dtypes() | hnp.datetime64_dtypes() | hnp.timedelta64_dtypes()
    | hnp.unicode_string_dtypes(max_len=3) | hnp.byte_string_dtypes(max_len=3)
)


@st.composite
def numpy_arrays(draw: st.DrawFn) -> Any:
    """Arrays of any dtype and shape (0-d to 3-d), C or Fortran order, and
    strided views (every other element, reversed, transposed)."""
    a = draw(hnp.arrays(DTYPES, hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=5)))
    view = draw(st.sampled_from(["plain", "fortran", "stride", "reverse", "transpose"]))
    if view == "fortran":
        a = np.asfortranarray(a)
    elif view == "stride" and a.ndim >= 1:
        a = a[::2]
    elif view == "reverse" and a.ndim >= 1:
        a = a[::-1]
    elif view == "transpose":
        a = a.T
    return a


def float_arrays(n: int | None = None) -> st.SearchStrategy[Any]:
    """1-D float64 arrays of hostile values (length n, or 0 to 6)."""
    size = st.just(n) if n is not None else st.integers(0, 6)
    return size.flatmap(lambda k: hnp.arrays(np.float64, k, elements=FLOATS))


@st.composite
def containers(draw: st.DrawFn) -> Any:
    """Lists, tuples, dicts and sets of scalars, nested a few levels, some
    ragged, some holding themselves."""
    inner = st.recursive(
        SCALARS,
        lambda c: st.lists(c, max_size=3) | st.tuples(c, c) | st.dictionaries(st.text(max_size=3), c, max_size=3),
        max_leaves=6,
    )
    v = draw(inner | st.frozensets(st.integers(), max_size=3))
    if draw(st.booleans()) and isinstance(v, list):
        v.append(v)
    return v


@st.composite
def pandas_values(draw: st.DrawFn) -> Any:
    values = draw(st.lists(FLOATS, max_size=5))
    kind = draw(st.sampled_from(["series", "index", "object", "masked"]))
    if kind == "masked":
        return np.ma.masked_array(values, mask=[i % 2 == 0 for i in range(len(values))])
    if pd is None:
        return np.array(values)
    if kind == "series":
        return pd.Series(values, dtype=float)
    if kind == "index":
        return pd.Index(values, dtype=float)
    return pd.Series(values, dtype=object)


HOSTILE = SCALARS | numpy_arrays() | containers() | pandas_values() | float_arrays()


# -- the promise ------------------------------------------------------------------


def is_panic(e: BaseException) -> bool:
    return type(e).__name__ == "PanicException"


def names_in(message: str, names: tuple[str, ...]) -> bool:
    return any(n in message for n in names)


def outcome(call: Callable[[], Any], names: tuple[str, ...]) -> tuple[bool, Any]:
    """(True, result) or (False, exception) of ``call``; fails on anything
    but an ``Exception`` subclass naming one of ``names``."""
    try:
        return True, call()
    except Exception as e:
        assert not is_panic(e), f"PanicException: {e}"
        # The message, the config key, and the notes (a sweep names its entry there).
        msg = " ".join([str(e), str(getattr(e, "key", "")), *getattr(e, "__notes__", [])])
        assert names_in(msg, names), f"{type(e).__name__} does not name {names}: {msg}"
        return False, e
    except BaseException as e:  # PanicException, SystemExit, ...
        raise AssertionError(f"{type(e).__name__} escaped: {e}") from e


def finite_real(x: Any) -> bool:
    """x is a real number (not a bool) or a real array with every value finite."""
    if isinstance(x, int) and not isinstance(x, bool):
        try:
            return math.isfinite(float(x))
        except OverflowError:
            return False
    try:
        a = np.asarray(x)
    except Exception:
        return False
    if isinstance(x, (bool, np.bool_)) or a.dtype.kind not in "fiu":
        return False
    if np.ma.isMaskedArray(x):
        return False
    try:
        return bool(np.all(np.isfinite(a.astype(np.float64))))
    except (OverflowError, ValueError):
        return False


def check_map_result(result: Any, value: Any) -> None:
    """A vectorised map's result for one argument ``value`` (the others
    scalars): a float for a 0-d real argument, else an array of its length;
    finite wherever the argument was."""
    arr = np.asarray(value, dtype=np.float64)
    outs = list(result.values()) if isinstance(result, dict) else list(result) if isinstance(result, tuple) else [result]
    for out in outs:
        if arr.ndim == 0:
            assert isinstance(out, (float, bool)), type(out)
        else:
            assert isinstance(out, np.ndarray) and out.shape == arr.shape, (out, arr.shape)
        o = np.asarray(out, dtype=np.float64)
        assert np.all(np.isfinite(o[np.isfinite(arr)])), (value, out)


# -- the entry points -----------------------------------------------------------------


@dataclass
class Map:
    """A vectorised method: ``make()`` builds the object, ``method`` the
    name, ``args`` valid scalar values by name (array arguments first),
    ``arrays`` how many of them are arrays; ``aliases`` other names an
    error may use for an argument."""

    make: Callable[[], Any]
    method: str
    args: dict[str, Any]
    arrays: int
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)


MAPS = {
    "Iso6358.flow_function": Map(lambda: pneu.Iso6358(1e-8, 0.3), "flow_function", {"ratio": 0.5}, 1),
    "Iso6358.mass_flow": Map(lambda: pneu.Iso6358(1e-8, 0.3), "mass_flow", {"p_up": 6e5, "p_down": 1e5, "temp": 293.15}, 2),
    "Iso6358.mass_flow_bidir": Map(lambda: pneu.Iso6358(1e-8, 0.3), "mass_flow_bidir", {"p1": 6e5, "p2": 1e5, "temp": 293.15}, 2),
    "Orifice.flow_parameter": Map(lambda: pneu.Orifice(1e-6, 0.8, 0.3), "flow_parameter", {"ratio": 0.5}, 1),
    "Orifice.mass_flow": Map(lambda: pneu.Orifice(1e-6, 0.8, 0.3), "mass_flow", {"p_up": 6e5, "p_down": 1e5, "temp": 293.15}, 2),
    "Orifice.mass_flow_bidir": Map(lambda: pneu.Orifice(1e-6, 0.8, 0.3), "mass_flow_bidir", {"p1": 6e5, "p2": 1e5, "temp": 293.15}, 2),
    "ProportionalValve.spool": Map(pneu.ProportionalValve.mpye_5_1_8_hf, "spool", {"u": 6.0}, 1),
    "ProportionalValve.chamber_flow": Map(
        pneu.ProportionalValve.mpye_5_1_8_hf, "chamber_flow", {"u": 6.0, "p_s": 7e5, "p_e": 1e5, "p": 3e5, "temp": 293.15}, 4
    ),
    "ProportionalValve.flows": Map(
        pneu.ProportionalValve.mpye_5_1_8_hf, "flows",
        {"u": 6.0, "p_s": 7e5, "p_e": 1e5, "p_a": 3e5, "p_b": 3e5, "temp": 293.15}, 5,
    ),
    "ProportionalValve.command_for_flow_a": Map(
        pneu.ProportionalValve.mpye_5_1_8_hf, "command_for_flow_a", {"q_a": 1e-3, "p_s": 7e5, "p_e": 1e5, "p_a": 3e5, "temp": 293.15}, 4
    ),
    "ProportionalValve.command_for_flow_b": Map(
        pneu.ProportionalValve.mpye_5_1_8_hf, "command_for_flow_b", {"q_b": 1e-3, "p_s": 7e5, "p_e": 1e5, "p_b": 3e5, "temp": 293.15}, 4
    ),
    "ProportionalValve.command_for_chamber_flow": Map(
        pneu.ProportionalValve.mpye_5_1_8_hf, "command_for_chamber_flow", {"q": 1e-3, "p_s": 7e5, "p_e": 1e5, "p": 3e5, "temp": 293.15}, 4
    ),
    "PwmValve.conductance": Map(pneu.PwmValve.soft_paper, "conductance", {"u": 0.5}, 1),
    "PwmValve.charge_flow": Map(pneu.PwmValve.soft_paper, "charge_flow", {"u": 0.5, "p_supply": 2e5, "p": 1.2e5, "temp": 293.15}, 3),
    "PwmValve.exhaust_flow": Map(pneu.PwmValve.soft_paper, "exhaust_flow", {"u": 0.5, "p": 2e5, "p_atm": 101325.0, "temp": 293.15}, 2),
    "PwmValve.duty_for_charge": Map(pneu.PwmValve.soft_paper, "duty_for_charge", {"q": 1e-4, "p_supply": 2e5, "p": 1.2e5, "temp": 293.15}, 3),
    "PwmValve.duty_for_exhaust": Map(pneu.PwmValve.soft_paper, "duty_for_exhaust", {"q": 1e-4, "p": 2e5, "p_atm": 101325.0, "temp": 293.15}, 2),
    "Stribeck.force": Map(pneu.Stribeck.reference_cylinder, "force", {"v": 0.1}, 1),
}


@pytest.mark.parametrize("entry", sorted(MAPS))
@given(data=st.data())
def test_vectorised_maps_keep_their_promise(entry: str, data: st.DataObject) -> None:
    spec = MAPS[entry]
    obj = spec.make()
    names = list(spec.args)
    name = data.draw(st.sampled_from(names), label="argument")
    value = data.draw(HOSTILE, label=name)
    kwargs = dict(spec.args, **{name: value})
    ok, result = outcome(lambda: getattr(obj, spec.method)(**kwargs), (f"`{name}", name))
    is_array_arg = names.index(name) < spec.arrays
    real = finite_real(value) or (
        is_array_arg and isinstance(value, np.ndarray) and value.dtype.kind == "f" and not np.ma.isMaskedArray(value)
    )
    if ok:
        if is_array_arg:
            try:
                as_floats = np.asarray(value, dtype=np.float64)
            except Exception as e:
                raise AssertionError(f"accepted {value!r}, which numpy cannot read as floats") from e
            assert as_floats.ndim <= 1, value
            check_map_result(result, as_floats)
        else:
            assert real or isinstance(value, float), value  # a keyword: a real number
    elif is_array_arg:
        # A real 0-d / 1-d array is always accepted; only an overflow of the
        # law may refuse it (and then says so).
        if real and np.asarray(value).ndim <= 1:  # `real` implies numpy reads it
            assert "overflows" in str(result), result


@dataclass
class Ctor:
    make: Callable[..., Any]
    args: dict[str, Any]
    aliases: dict[str, tuple[str, ...]] = field(default_factory=dict)


CTORS = {
    "Iso6358": Ctor(pneu.Iso6358, {"conductance": 1e-8, "b": 0.3, "m": 0.5, "laminar_ratio": 1.0, "t_ref": 293.15, "rho_ref": 1.185}),
    "Orifice": Ctor(pneu.Orifice, {"a_e": 1e-6, "c_q": 0.8, "b": 0.3, "lam": 1.0, "gamma": 1.4, "r_gas": 287.0}, {"lam": ("lambda",)}),
    "ProportionalValve": Ctor(
        pneu.ProportionalValve,
        {"conductance": 2.6e-8, "b": 0.4, "m": 0.5, "laminar_ratio": 1.0, "leak_conductance": 0.0, "k_v": 2e-4,
         "u_neutral": 5.0, "u_min": 0.0, "u_max": 10.0, "x_max": 1e-3, "tau": 0.0},
    ),
    "PwmValve": Ctor(pneu.PwmValve, {"k_c1": 5.7e-9, "k_c0": 3e-10, "b": 0.35, "m": 0.5, "laminar_ratio": 1.0, "t_ref": 293.15, "rho_ref": 1.185}),
    "PwmValve.from_l_per_s_bar": Ctor(pneu.PwmValve.from_l_per_s_bar, {"k_c1": 0.57, "k_c0": 0.03, "b": 0.35, "laminar_ratio": 1.0}),
    "Stribeck": Ctor(pneu.Stribeck, {"f_d": 20.0, "f_s": 30.0, "v_s": 0.01, "eta": 1e-3, "f_v": 50.0}),
    "Mpi": Ctor(pneu.Mpi, {"r_h": [0.0, 1.0], "w_h": [1.0, 0.5], "d": [0.0], "w_d": [1.0], "y0": [0.0, 0.0]}, {"y0": ("y0", "r_h")}),
    "Rls": Ctor(pneu.Rls, {"theta0": [0.0], "theta_min": [-1.0], "theta_max": [1.0], "p0": 1.0, "p_max": 10.0,
                           "lambda_": 0.99, "alpha": 0.0, "nu": 0.0, "q": 0.0}, {"lambda_": ("lambda",)}),
    "Projection": Ctor(pneu.Projection, {"gamma": 1.0, "min": [0.0], "max": [1.0], "initial": [0.5]}),
}


@pytest.mark.parametrize("entry", sorted(CTORS))
@given(data=st.data())
def test_constructors_keep_their_promise(entry: str, data: st.DataObject) -> None:
    spec = CTORS[entry]
    name = data.draw(st.sampled_from(list(spec.args)), label="argument")
    value = data.draw(HOSTILE, label=name)
    kwargs = dict(spec.args, **{name: value})
    # A config rule that involves two fields may be reported at either.
    names = (f"`{name}", *spec.aliases.get(name, ()), *spec.args)
    ok, obj = outcome(lambda: spec.make(**kwargs), names)
    if ok:
        cfg = obj.config() if hasattr(obj, "config") else obj.params() if hasattr(obj, "params") else {}
        for k, v in cfg.items():
            assert np.all(np.isfinite(np.asarray(v, dtype=np.float64))), (k, v)


# -- stateful objects: unchanged after an error ------------------------------------------


def snapshot(obj: Any) -> list[Any]:
    out = []
    for attr in ("state", "estimate", "covariance", "resets", "ticks"):
        if hasattr(obj, attr):
            out.append(np.array(getattr(obj, attr), dtype=np.float64, copy=True))
    return out


def same(a: list[Any], b: list[Any]) -> bool:
    return all(np.array_equal(x, y, equal_nan=True) for x, y in zip(a, b))


def rls() -> Any:
    return pneu.Rls([0.0, 0.0], [-10.0, -10.0], [10.0, 10.0], p0=100.0)


def projection() -> Any:
    return pneu.Projection(1.0, [0.0, 0.0], [1.0, 1.0], [0.5, 0.5])


STATEFUL: dict[str, tuple[Callable[[], Any], str, dict[str, Any]]] = {
    "Mpi.forward": (pneu.Mpi.table2, "forward", {"x": [10.0, 20.0]}),
    "Mpi.inverse": (pneu.Mpi.table2, "inverse", {"z": [1.0, 2.0]}),
    "Rls.update": (rls, "update", {"phi": [1.0, 0.5], "y": 1.0}),
    "Rls.update_continuous": (rls, "update_continuous", {"phi": [1.0, 0.5], "y": 1.0, "dt": 1e-3}),
    "Rls.run": (rls, "run", {"phi": [[1.0, 0.5], [0.2, 1.0]], "y": [1.0, 2.0], "dt": None}),
    "Projection.update": (projection, "update", {"tau": [1.0, -1.0], "dt": 1e-3}),
    "Projection.run": (projection, "run", {"tau": [[1.0, -1.0]], "dt": 1e-3}),
    "Projection.set_estimate": (projection, "set_estimate", {"theta": [0.2, 0.3]}),
    "Controller.update": (pneu.SyncPairController, "update", {"measurements": [0.1, 0.0, 3e5, 3e5, 7e5] * 2, "reference": [0.1, 0.0, 0.0, 0.0]}),
    "Controller.step": (pneu.SoftRotaryController, "step", {"measurements": [0.0, 2e5, 3e5, 0.05], "reference": [0.0, 0.0]}),
}


@pytest.mark.parametrize("entry", sorted(STATEFUL))
@given(data=st.data())
def test_stateful_objects_are_unchanged_by_a_failed_call(entry: str, data: st.DataObject) -> None:
    make, method, args = STATEFUL[entry]
    obj = make()
    getattr(obj, method)(**args)  # a valid call first: a state to keep
    name = data.draw(st.sampled_from(list(args)), label="argument")
    value = data.draw(HOSTILE | st.lists(HOSTILE, min_size=1, max_size=10), label=name)
    before = snapshot(obj)
    ok, result = outcome(lambda: getattr(obj, method)(**dict(args, **{name: value})), (f"`{name}",))
    if not ok:
        assert same(snapshot(obj), before), f"{entry} changed its state on {type(result).__name__}: {result}"
    else:
        for v in (result.values() if isinstance(result, dict) else [result]):
            if isinstance(v, (float, np.ndarray, tuple)) and entry.startswith(("Controller", "Projection")):
                assert np.all(np.isfinite(np.asarray(v, dtype=np.float64))), (entry, v)


# -- fits -----------------------------------------------------------------------------------

V = np.linspace(-0.3, 0.3, 41)
F = pneu.Stribeck(25.0, 40.0, 0.02, 1e-3, 60.0).force(V)
U = np.tile(np.linspace(0.0, 1.0, 11), 2)
PS = np.repeat([2e5, 3e5], 11)
Q = np.concatenate([pneu.PwmValve.from_l_per_s_bar(0.57, k0, 0.35, laminar_ratio=0.995).charge_flow(U[:11], p, 1.013e5)
                    for k0, p in ((0.03, 2e5), (0.06, 3e5))])
MPI_X = 32.0 + 30.0 * np.sin(np.linspace(0.0, 20.0, 300))
MPI_Z = pneu.Mpi.table2().forward(MPI_X)
COUNTS = st.sampled_from([-1, 0, 1, 2, 10**12, 2**64, True, 1.5, "1", None, np.int64(-3), np.uint8(2)])

FITS: dict[str, tuple[Callable[..., Any], dict[str, Any], set[str]]] = {
    "fit_stribeck": (pneu.fit_stribeck, {"v": V, "force": F, "eta": 1e-3, "v_s_min": 1e-4, "v_s_max": 1.0, "grid": 21}, {"grid"}),
    "fit_pwm_valve": (
        pneu.fit_pwm_valve,
        {"duty": U, "p_up": PS, "p_down": 1.013e5, "mass_flow": Q, "sets": PS, "temp": 293.15, "b": 0.35, "m": 0.5, "laminar_ratio": 0.995},
        set(),
    ),
    "Mpi.fit": (
        pneu.Mpi.fit,
        {"x": MPI_X, "z": MPI_Z, "r_h": [0.0, 5.0, 10.0], "d": [0.0, 10.0], "rounds": 1, "constraint": "cumulative",
         "lower": 1e-6, "ridge": 0.0, "max_iter": 50},
        {"rounds", "max_iter"},
    ),
}


@pytest.mark.parametrize("entry", sorted(FITS))
@given(data=st.data())
def test_fits_keep_their_promise(entry: str, data: st.DataObject) -> None:
    fit, args, counts = FITS[entry]
    name = data.draw(st.sampled_from(list(args)), label="argument")
    value = data.draw(COUNTS if name in counts else HOSTILE, label=name)
    # A rule between data arguments (lengths, p_down < p_up) may be reported
    # at either argument; a fit the data cannot determine is a FitError of
    # its kind.
    try:
        ok, result = outcome(lambda: fit(**dict(args, **{name: value})), (f"`{name}", name, *args))
    except AssertionError:
        ok = False
        try:
            fit(**dict(args, **{name: value}))
        except pneu.FitError as e:
            assert e.kind in {"degenerate", "not_finite", "singular", "not_converged", "not_invertible", "no_samples"}
            return
        raise
    if ok:
        numbers = [result[1]] if isinstance(result, tuple) else [
            getattr(result, f) for f in ("f_d", "f_s", "v_s", "f_v", "rmse", "k_c1", "k_c0", "rmse_flow") if hasattr(result, f)
        ]
        assert all(math.isfinite(x) for x in numbers), numbers


# -- simulation, sweeps, scenarios, logs ----------------------------------------------------


def not_a_short_run(d: Any) -> bool:
    """True unless ``d`` is a valid duration longer than a short test run."""
    try:
        x = float(np.real(d)) if np.iscomplexobj(d) else float(d)
    except Exception:
        return True
    return not (0.02 < x <= 1e6) or isinstance(d, (bool, np.bool_, str, bytes))


@given(key=st.sampled_from(["plant.mass", "rk4.substeps", "name", "faults", "plant", "reference.amplitude", "seed"]), value=HOSTILE)
def test_simulate_overrides_keep_their_promise(key: str, value: Any) -> None:
    try:
        ok, result = outcome(lambda: pneu.simulate("reference-cylinder", {key: value}, duration=0.01, signals=False), (key,))
    except AssertionError:
        # A valid but extreme value (a mass of 1e-45 kg) may make the plant
        # diverge: the documented SimulationError, with its time and state.
        with pytest.raises(pneu.SimulationError) as info:
            pneu.simulate("reference-cylinder", {key: value}, duration=0.01, signals=False)
        assert info.value.component and info.value.ticks >= 1
        return
    if ok:
        assert all(math.isfinite(v) or math.isnan(v) for v in result.metrics.values())
        assert result.ticks == 10


@given(value=HOSTILE)
def test_simulate_duration_scenario_and_out_keep_their_promise(value: Any) -> None:
    assume(not_a_short_run(value))
    outcome(lambda: pneu.simulate("reference-cylinder", duration=value, signals=False), ("duration",))
    if not isinstance(value, str):
        outcome(lambda: pneu.simulate(value, duration=0.01), ("scenario",))
        outcome(lambda: pneu.simulate("reference-cylinder", duration=0.01, out=value), ("out",))
        outcome(lambda: pneu.scenario_toml(value), ("name",))
        outcome(lambda: pneu.Controller(value), ("scenario",))
        outcome(lambda: pneu.read_mcap(value), ("path",))
    outcome(lambda: pneu.SyncPairController(period=value), ("period",))
    if value is not None and not hasattr(value, "keys"):
        outcome(lambda: pneu.simulate("reference-cylinder", value, duration=0.01), ("overrides",))


@given(text=st.text(max_size=30))
def test_scenario_text_gives_a_pneu_error_or_a_run(text: str) -> None:
    try:
        pneu.simulate(text, duration=0.01, signals=False)
    except (pneu.PneuError, FileNotFoundError, IsADirectoryError, PermissionError, ValueError) as e:
        assert not is_panic(e)


@given(configs=st.lists(HOSTILE, max_size=3) | HOSTILE)
def test_sweep_configs_keep_their_promise(configs: Any) -> None:
    ok, result = outcome(lambda: pneu.sweep(configs, duration=0.01, progress=False), ("configs",))
    if ok:
        assert all(isinstance(r, pneu.SimResult) and r.ticks > 0 for r in result)


# -- the riskiest: cyclic and deep override containers, in a subprocess ------------------------

ISOLATED = os.environ.get("PNEU_ISOLATED") == "1"


@st.composite
def cyclic_or_deep(draw: st.DrawFn) -> Any:
    depth = draw(st.integers(0, 200))
    v: Any = draw(SCALARS)
    for _ in range(depth):
        v = draw(st.sampled_from([lambda x: [x], lambda x: {"k": x}, lambda x: (x, 1.0)]))(v)
    if draw(st.booleans()):
        loop: Any = draw(st.sampled_from([[], {}]))
        if isinstance(loop, list):
            loop.append(v)
            loop.append(loop)
        else:
            loop["v"] = v
            loop["self"] = loop
        v = loop
    return v


@pytest.mark.skipif(not ISOLATED, reason="run in a subprocess by test_the_riskiest_inputs_run_isolated")
@given(value=cyclic_or_deep(), key=st.sampled_from(["faults", "plant", "sensors.x", "plant.mass"]))
def test_cyclic_and_deep_overrides_are_refused(value: Any, key: str) -> None:
    outcome(lambda: pneu.simulate("reference-cylinder", {key: value}, duration=0.01, signals=False), (key,))
    outcome(lambda: pneu.SyncPairController({"pair": value}), ("overrides", "controller.pair"))


def test_the_riskiest_inputs_run_isolated() -> None:
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", f"{Path(__file__).name}::test_cyclic_and_deep_overrides_are_refused"],
        capture_output=True, text=True, timeout=900, cwd=Path(__file__).parent, env=dict(os.environ, PNEU_ISOLATED="1"),
    )
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-4000:]
    assert "1 passed" in p.stdout, p.stdout[-2000:]


# -- the exception policy: no PanicException can reach Python -------------------------------


def test_no_panic_exception_is_reachable_and_panics_are_not_exceptions() -> None:
    """pyo3 turns a Rust panic into PanicException, a BaseException that
    `except Exception` does not catch: the suite above fails on one
    (``outcome``). The binding crate denies the panicking constructs
    (indexing, unwrap, expect, panic!) at compile time; this checks the
    attribute is in force and that the once-panicking inputs now raise
    clean errors."""
    lib = Path(__file__).resolve().parents[2] / "crates" / "pneu-py" / "src" / "lib.rs"
    text = lib.read_text()
    for lint in ("clippy::indexing_slicing", "clippy::unwrap_used", "clippy::expect_used", "clippy::panic"):
        assert lint in text.split("#![deny(", 1)[1].split(")]", 1)[0], lint
    s = pneu.Stribeck.reference_cylinder()
    for arg in ([], np.array([]), np.empty((0,)), np.zeros(0, dtype=np.int8)):
        assert outcome(lambda: s.force(arg), ("`v",))[1].shape == (0,)
    if pd is not None:
        assert s.force(pd.Series([], dtype=float)).shape == (0,)
        assert s.force(pd.Index([], dtype=float)).shape == (0,)
