"""Tests of the model bindings (pneu.models): reference values recomputed
from the documented formulas in numpy, invariants (inverse maps, hysteresis
inverse), fits recovering known parameters, and every bad-input case raising
its documented exception."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest

import pneu
from pneu import _pneu

RHO0, T0, P_ATM = 1.185, 293.15, 101_325.0
L_PER_S_BAR = 1e-8


def iso_f(r: np.ndarray, b: float, m: float, lam: float = 1.0) -> np.ndarray:
    """ISO 6358 flow function f(r) (SOFT eq. 1) with an optional laminar
    branch above `lam`, linear to 0 at r = 1 and continuous at lam."""
    r = np.asarray(r, dtype=float)
    ell = lambda x: np.sqrt(np.clip(1.0 - ((x - b) / (1.0 - b)) ** 2, 0.0, None)) ** (2 * m)
    f = np.where(r <= b, 1.0, ell(r))
    if lam < 1.0:
        f = np.where(r > lam, ell(lam) * (1.0 - r) / (1.0 - lam), f)
    return np.where(r >= 1.0, 0.0, f)


# ---------------------------------------------------------------------------
# Docstring examples of the compiled classes are runnable and correct.
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name",
    ["Iso6358", "Orifice", "ProportionalValve", "PwmValve", "Stribeck", "Mpi", "Rls", "Projection", "Controller"],
)
def test_docstring_examples_run(name: str) -> None:
    obj = getattr(_pneu, name)
    tests = doctest.DocTestFinder().find(obj, name, globs={})
    assert any(t.examples for t in tests), f"{name} has no example"
    runner = doctest.DocTestRunner()
    for t in tests:
        runner.run(t)
    res = runner.summarize(verbose=False)
    assert res.failed == 0 and res.attempted > 0


# ---------------------------------------------------------------------------
# Flows
# ---------------------------------------------------------------------------


def test_iso6358_matches_the_formula() -> None:
    c, b, m = 2.6e-8, 0.4, 0.5
    law = pneu.Iso6358(conductance=c, b=b, m=m)
    p_up = np.full(200, 6e5)
    p_down = np.linspace(0.0, 6e5, 200)
    temp = 320.0
    q = law.mass_flow(p_up, p_down, temp)
    want = c * RHO0 * np.sqrt(T0 / temp) * p_up * iso_f(p_down / p_up, b, m)
    np.testing.assert_allclose(q, want, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(law.flow_function(p_down / p_up), iso_f(p_down / p_up, b, m), rtol=1e-12, atol=1e-15)
    # One-way: zero for reversed pressures; bidirectional: antisymmetric.
    assert law.mass_flow(3e5, 4e5) == 0.0
    assert law.mass_flow_bidir(3e5, 4e5) == -law.mass_flow_bidir(4e5, 3e5)
    # Scalars in, float out; broadcasting of a length-1 array.
    assert isinstance(law.mass_flow(6e5, 1e5), float)
    assert law.mass_flow(np.array([6e5]), np.array([1e5, 2e5])).shape == (2,)
    # With a laminar region and another exponent.
    law2 = pneu.Iso6358(conductance=c, b=0.3, m=0.6, laminar_ratio=0.995)
    r = np.linspace(0.0, 1.0, 1001)
    np.testing.assert_allclose(law2.flow_function(r), iso_f(r, 0.3, 0.6, 0.995), rtol=1e-10, atol=1e-13)


def test_orifice_is_iso6358_with_the_equivalent_conductance() -> None:
    o = pneu.Orifice(a_e=2e-6, c_q=0.7, b=0.3)
    gamma, r_gas = 1.4, 287.0
    c_sonic = math.sqrt(gamma / r_gas * (2 / (gamma + 1)) ** ((gamma + 1) / (gamma - 1)))
    assert o.sonic_parameter == pytest.approx(c_sonic, rel=1e-12)
    p2 = np.linspace(1e5, 6e5, 50)
    q = o.mass_flow(6e5, p2, 300.0)
    want = 2e-6 * 0.7 * c_sonic * iso_f(p2 / 6e5, 0.3, 0.5) * 6e5 / math.sqrt(300.0)
    np.testing.assert_allclose(q, want, rtol=1e-12, atol=1e-15)
    iso = pneu.Iso6358(conductance=o.equivalent_conductance(), b=0.3)
    np.testing.assert_allclose(iso.mass_flow(6e5, p2, 300.0), q, rtol=1e-12)


# ---------------------------------------------------------------------------
# Valves
# ---------------------------------------------------------------------------


def test_proportional_valve_forward_and_inverse() -> None:
    v = pneu.ProportionalValve.mpye_5_1_8_hf()
    cfg = v.config()
    u = np.linspace(0.0, 10.0, 101)
    p_s, p_e, p_a, p_b = 7e5, P_ATM, 3.5e5, 2.5e5
    f = v.flows(u, p_s, p_e, p_a, p_b)
    # Reference: opening s = clamp(k_v (u - 5) / x_max, -1, 1), edges C s + leak.
    s = np.clip(cfg["k_v"] * (u - cfg["u_neutral"]) / cfg["x_max"], -1, 1)
    c, leak = cfg["conductance"], cfg["leak_conductance"]
    c_pos = np.where(s >= 0, leak + c * s, leak)
    c_neg = np.where(s >= 0, leak, leak - c * s)
    g = lambda p1, p2: RHO0 * p1 * iso_f(p2 / p1, cfg["b"], cfg["m"], cfg["laminar_ratio"])
    np.testing.assert_allclose(f["supply_to_a"], c_pos * g(p_s, p_a), rtol=1e-12)
    np.testing.assert_allclose(f["a_to_exhaust"], c_neg * g(p_a, p_e), rtol=1e-12)
    np.testing.assert_allclose(f["into_b"], c_neg * g(p_s, p_b) - c_pos * g(p_b, p_e), rtol=1e-12, atol=1e-18)
    # Monotone in u, and the inverse recovers u exactly where reachable.
    assert np.all(np.diff(f["into_a"]) >= 0)
    cmd, sat = v.command_for_flow_a(f["into_a"], p_s, p_e, p_a)
    np.testing.assert_allclose(cmd, u, atol=1e-9)
    assert not sat.any()
    cmd_b, sat_b = v.command_for_flow_b(f["into_b"], p_s, p_e, p_b)
    np.testing.assert_allclose(cmd_b, u, atol=1e-9)
    # Out of reach saturates at the limit; NaN gives neutral, saturated.
    big, sat_big = v.command_for_flow_a(1.0, p_s, p_e, p_a)
    assert big == 10.0 and sat_big is True
    nan_cmd, nan_sat = v.command_for_flow_a(float("nan"), p_s, p_e, p_a)
    assert nan_cmd == 5.0 and nan_sat is True
    # Single-chamber valve: forward and inverse.
    q = v.chamber_flow(u, p_s, p_e, p_a)
    back, sat_c = v.command_for_chamber_flow(q, p_s, p_e, p_a)
    np.testing.assert_allclose(back, u, atol=1e-9)
    assert not sat_c.any()


def test_pwm_valve_forward_and_inverse() -> None:
    v = pneu.PwmValve.from_l_per_s_bar(0.57, 0.04, 0.35)
    u = np.linspace(0.0, 1.0, 101)
    c = np.maximum(0.57e-8 * u - 0.04e-8, 0.0)
    np.testing.assert_allclose(v.conductance(u), c, rtol=1e-12, atol=1e-24)
    q = v.charge_flow(u, 2e5, 1.2e5)
    np.testing.assert_allclose(q, c * RHO0 * 2e5 * iso_f(1.2 / 2.0, 0.35, 0.5), rtol=1e-12, atol=1e-20)
    open_u = u[u > v.dead_duty + 1e-9]
    duty, sat = v.duty_for_charge(v.charge_flow(open_u, 2e5, 1.2e5), 2e5, 1.2e5)
    np.testing.assert_allclose(duty, open_u, atol=1e-12)
    assert not sat.any()
    qe = v.exhaust_flow(0.8, 1.6e5)
    d_e, s_e = v.duty_for_exhaust(qe, 1.6e5)
    assert d_e == pytest.approx(0.8, abs=1e-12) and s_e is False
    assert v.config()["k_c1_l_per_s_bar"] == pytest.approx(0.57)


# ---------------------------------------------------------------------------
# Friction
# ---------------------------------------------------------------------------


def test_stribeck_matches_the_formula() -> None:
    s = pneu.Stribeck(20.0, 30.0, 0.01, 1e-3, 50.0)
    v = np.linspace(-0.5, 0.5, 1001)
    want = (20.0 + 10.0 * np.exp(-((v / 0.01) ** 2))) * np.tanh(v / 1e-3) + 50.0 * v
    np.testing.assert_allclose(s.force(v), want, rtol=1e-12, atol=1e-12)
    assert math.isnan(s.force(float("nan")))
    assert s.config() == {"f_d": 20.0, "f_s": 30.0, "v_s": 0.01, "eta": 1e-3, "f_v": 50.0}


# ---------------------------------------------------------------------------
# Hysteresis
# ---------------------------------------------------------------------------


def excitation(n: int, mid: float, amp: float) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)
    return mid + amp * (1.0 - 0.9 * t) * np.sin(40.0 * t * 2 * np.pi) + 0.1 * amp * np.sin(3.0 * t * 2 * np.pi)


def mpi_reference(x: np.ndarray, r: np.ndarray, w: np.ndarray, d: np.ndarray, wd: np.ndarray) -> np.ndarray:
    """SOFT eq. 5-9 in plain numpy: plays from rest, then deadzones."""
    y = np.zeros(len(r))
    out = np.empty(len(x))
    for k, xk in enumerate(x):
        y = np.maximum(xk - r, np.minimum(xk + r, y))
        p = w @ y
        dz = np.where(d > 0, np.maximum(p - d, 0.0), p)
        out[k] = wd @ dz
    return out


def test_mpi_table2_forward_matches_the_formula_and_inverts() -> None:
    m = pneu.Mpi.table2()
    x = excitation(3000, 40.0, 38.0)
    z = m.forward(x)
    want = mpi_reference(x, m.r_h, m.w_h, m.d, m.w_d)
    np.testing.assert_allclose(z, want, rtol=1e-12, atol=1e-10)
    # inverse(forward(x)) == x to 1e-9 through the Python API.
    xi = m.inverse(z)
    assert np.max(np.abs(xi - x)) <= 1e-9
    # State continues between calls; reset returns to rest.
    m.reset()
    np.testing.assert_array_equal(m.forward(x[:1000]), z[:1000])
    np.testing.assert_array_equal(m.forward(x[1000:]), z[1000:])
    m.reset()
    assert np.all(m.state == 0.0)
    # NaN samples give NaN and keep the state.
    out = m.forward(np.array([10.0, np.nan, 12.0]))
    assert math.isnan(out[1]) and out[2] == pytest.approx(mpi_reference(np.array([10.0, 12.0]), m.r_h, m.w_h, m.d, m.w_d)[1])


@pytest.mark.parametrize("n_play,n_dz", [(1, 1), (3, 2), (7, 11), (20, 5), (32, 32)])
def test_mpi_padding_is_exact_for_every_size(n_play: int, n_dz: int) -> None:
    rng = np.random.default_rng(n_play * 100 + n_dz)
    r = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 2.0, n_play - 1))])
    w = rng.uniform(0.05, 1.0, n_play)
    d = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 3.0, n_dz - 1))])
    wd = rng.uniform(0.05, 1.0, n_dz)
    m = pneu.Mpi(r, w, d, wd)
    x = excitation(1500, 5.0, 6.0)
    z = m.forward(x)
    np.testing.assert_allclose(z, mpi_reference(x, r, w, d, wd), rtol=1e-12, atol=1e-10)
    assert np.max(np.abs(m.inverse(z) - x)) <= 1e-9
    p = m.params()
    assert len(p["r_h"]) == n_play and len(p["w_d"]) == n_dz
    ip = m.inverse_params()
    np.testing.assert_allclose(ip["w_h"][0], 1.0 / w[0])


def test_mpi_fit_recovers_weights() -> None:
    true = pneu.Mpi.table2()
    x = excitation(4000, 32.0, 32.0)
    z = true.forward(x)
    # Known deadzone weights: the true model is a fixed point (one round).
    model, rmse = pneu.Mpi.fit(x, z, true.r_h, true.d, w_d=true.w_d, rounds=1)
    assert rmse < 1e-8
    np.testing.assert_allclose(model.forward(x), z, atol=1e-7)
    # From the identity deadzone the alternating fit improves on a PI fit
    # (round 1) and keeps an invertible model.
    m1, rmse1 = pneu.fit_mpi(x, z, true.r_h, true.d, rounds=1)
    m30, rmse30 = pneu.fit_mpi(x, z, true.r_h, true.d, rounds=30)
    assert rmse30 < 0.5 * rmse1
    assert rmse30 < 1.0  # deg, on a 0..110 deg range (measured: 0.53)
    zz = m30.forward(x)
    # Fitted weights are far less well conditioned than Table II (w_h[0] sits
    # on the bound 1e-6, so the inverse multiplies rounding by 1e6).
    assert np.max(np.abs(m30.inverse(zz) - x)) <= 1e-6
    # The RMSE is the RMS output error of the returned model.
    assert rmse30 == pytest.approx(float(np.sqrt(np.mean((zz - z) ** 2))), rel=1e-9)


def test_mpi_bad_input() -> None:
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Mpi([0.0, 2.0, 1.0], [1.0, 1.0, 1.0], [0.0], [1.0])
    assert e.value.key == "r_h" and e.value.kind == "not_sorted"
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Mpi([0.0, 1.0], [1.0, -1.0], [0.0], [1.0])
    assert e.value.key == "w_h"
    with pytest.raises(ValueError, match="`w_h` must have the same length"):
        pneu.Mpi([0.0, 1.0], [1.0], [0.0], [1.0])
    with pytest.raises(ValueError, match="`r_h` must have 1 to 32"):
        pneu.Mpi(np.arange(33.0), np.ones(33), [0.0], [1.0])
    with pytest.raises(ValueError, match="`d` must be finite"):
        pneu.Mpi([0.0], [1.0], [0.0, np.nan], [1.0, 1.0])
    with pytest.raises(TypeError, match="`x`"):
        pneu.Mpi.table2().forward(np.array(["a", "b"]))
    with pytest.raises(ValueError, match="`x` must be 1-D"):
        pneu.Mpi.table2().forward(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="`units`"):
        pneu.Mpi.table2("bar")
    true = pneu.Mpi.table2()
    with pytest.raises(ValueError, match="`x` and `z`"):
        pneu.Mpi.fit(np.zeros(10), np.zeros(9), true.r_h, true.d)
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Mpi.fit(np.zeros(10), np.zeros(10), true.r_h, true.d, rounds=0)
    assert e.value.key == "rounds"
    with pytest.raises(pneu.FitError) as e:
        pneu.Mpi.fit(np.full(10, np.nan), np.full(10, np.nan), true.r_h, true.d)
    assert e.value.kind == "no_samples"
    with pytest.raises(ValueError, match="`constraint`"):
        pneu.Mpi.fit(np.zeros(10), np.zeros(10), true.r_h, true.d, constraint="x")


# ---------------------------------------------------------------------------
# RLS and projection
# ---------------------------------------------------------------------------


def test_rls_is_the_regularised_least_squares_solution() -> None:
    rng = np.random.default_rng(3)
    phi = rng.normal(size=(50, 3))
    theta = np.array([1.5, -0.5, 2.0])
    y = phi @ theta + 0.01 * rng.normal(size=50)
    p0 = 10.0
    rls = pneu.Rls(theta0=np.zeros(3), theta_min=[-10] * 3, theta_max=[10] * 3, p0=p0)
    est = rls.run(phi, y)
    # With lambda = 1, q = 0, nu = 0 and no bound active, RLS equals the
    # batch least squares with the prior P0^-1 after every sample.
    for k in (1, 5, 50):
        a = np.eye(3) / p0 + phi[:k].T @ phi[:k]
        np.testing.assert_allclose(est[k - 1], np.linalg.solve(a, phi[:k].T @ y[:k]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rls.covariance, np.linalg.inv(np.eye(3) / p0 + phi.T @ phi), rtol=1e-8)
    # The bounds hold.
    b = pneu.Rls(theta0=[0.0], theta_min=[-1.0], theta_max=[1.0], p0=100.0)
    step = b.update([1.0], 5.0)
    assert step["estimate"] == [1.0] and step["active"] == [True]
    # NaN is rejected without touching the state.
    s = b.update([float("nan")], 1.0)
    assert s["updated"] is False and b.estimate[0] == 1.0
    b.reset()
    assert b.estimate[0] == 0.0
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Rls([0.0], [-1.0], [1.0], lambda_=1.5)
    assert e.value.key == "lambda"
    with pytest.raises(ValueError, match="`theta_max` must have 1 entries"):
        pneu.Rls([0.0], [-1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="`phi` must have shape"):
        rls.run(np.zeros((4, 2)), np.zeros(4))
    with pytest.raises(ValueError, match="`theta0` must have 1 to 6"):
        pneu.Rls(np.zeros(7), np.zeros(7), np.ones(7))


def test_projection_follows_gamma_tau_inside_and_stops_at_bounds() -> None:
    p = pneu.Projection(gamma=[2.0, 0.5], min=[-1.0, -1.0], max=[1.0, 1.0], initial=[0.0, 0.0])
    s = p.update([0.1, -0.2], 0.01)
    # Inside the box: theta += dt Gamma tau.
    np.testing.assert_allclose(s["estimate"], [0.002, -0.001], rtol=1e-12)
    np.testing.assert_allclose(s["rate"], [0.2, -0.1], rtol=1e-12)
    est = p.run(np.tile([100.0, -100.0], (100, 1)), 0.01)
    assert est[-1].tolist() == [1.0, -1.0]
    assert np.all(est[:, 0] <= 1.0) and np.all(est[:, 1] >= -1.0)
    p.reset()
    assert p.estimate.tolist() == [0.0, 0.0]
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Projection(gamma=[[1.0, 2.0], [2.0, 1.0]], min=[0, 0], max=[1, 1], initial=[0, 0])
    assert e.value.key == "gamma"
    with pytest.raises(pneu.ConfigError) as e:
        pneu.Projection(gamma=1.0, min=[1.0], max=[0.0], initial=[0.0])
    assert e.value.key == "min"


# ---------------------------------------------------------------------------
# Identification
# ---------------------------------------------------------------------------


def pwm_data(lines: list[tuple[float, float]], supplies: list[float], noise: float = 0.0, seed: int = 0):
    rng = np.random.default_rng(seed)
    u = np.linspace(0.0, 1.0, 21)
    cols: list[list[np.ndarray]] = [[], [], [], []]
    for (k1, k0), ps in zip(lines, supplies):
        v = pneu.PwmValve.from_l_per_s_bar(k1, k0, 0.35, laminar_ratio=0.995)
        q = v.charge_flow(u, ps, P_ATM)
        q = q + noise * float(v.charge_flow(1.0, ps, P_ATM)) * rng.normal(size=u.size)
        for c, a in zip(cols, [u, np.full(u.size, ps), np.full(u.size, P_ATM), q]):
            c.append(a)
    return [np.concatenate(c) for c in cols]


def test_fit_pwm_valve_recovers_lines_and_bounds() -> None:
    lines = [(0.5661, 0.0684), (0.5700, 0.0300), (0.5750, 0.0073)]
    supplies = [2e5, 3e5, 4e5]
    u, pu, pd, q = pwm_data(lines, supplies)
    # Shuffle: the sets are found by label, not by position.
    perm = np.random.default_rng(1).permutation(u.size)
    fit = pneu.fit_pwm_valve(u[perm], pu[perm], pd[perm], q[perm], sets=pu[perm])
    np.testing.assert_allclose(fit.gamma_min_l_per_s_bar, [0.5661, 0.0073], atol=1e-9)
    np.testing.assert_allclose(fit.gamma_max_l_per_s_bar, [0.5750, 0.0684], atol=1e-9)
    assert fit.sets == 3 and fit.samples == 63 and fit.set_labels == (2e5, 3e5, 4e5)
    assert fit.gamma_min[0] <= fit.k_c1 <= fit.gamma_max[0]
    # rmse_flow is the RMS flow residual of the pooled line.
    resid = q - fit.valve().charge_flow(u, pu, P_ATM)
    assert fit.rmse_flow == pytest.approx(float(np.sqrt(np.mean(resid**2))), rel=1e-9)
    toml = fit.to_toml()
    assert f"k_c1_l_per_s_bar = {fit.k_c1_l_per_s_bar!r}" in toml
    # One set, 1 % noise, ten repeats: within a few standard errors.
    data = [pwm_data([(0.572, 0.056)], [3e5], noise=0.01, seed=s) for s in range(10)]
    u, pu, pd, q = (np.concatenate([d[i] for d in data]) for i in range(4))
    fit = pneu.fit_pwm_valve(u, pu, pd, q)
    assert fit.k_c1_l_per_s_bar == pytest.approx(0.572, abs=3e-3)
    assert fit.k_c0_l_per_s_bar == pytest.approx(0.056, abs=2e-3)


def test_fit_pwm_valve_bad_input() -> None:
    u, pu, pd, q = pwm_data([(0.57, 0.03)], [2e5])
    with pytest.raises(ValueError, match="`p_up` has length 20, expected 21"):
        pneu.fit_pwm_valve(u, pu[:-1], pd, q)
    bad = u.copy()
    bad[3] = np.nan
    with pytest.raises(ValueError, match=r"`duty\[3\]` must be finite"):
        pneu.fit_pwm_valve(bad, pu, pd, q)
    bad = u.copy()
    bad[4] = 1.5
    with pytest.raises(ValueError, match=r"`duty\[4\]` is outside"):
        pneu.fit_pwm_valve(bad, pu, pd, q)
    with pytest.raises(ValueError, match=r"`p_down\[0\]`"):
        pneu.fit_pwm_valve(u, pu, pu, q)
    with pytest.raises(ValueError, match="`set_lengths` has 2 usable points"):
        pneu.fit_pwm_valve(u, pu, pd, q, sets=np.r_[np.zeros(19), [1.0, 1.0]])
    with pytest.raises(ValueError, match="`sets` has length"):
        pneu.fit_pwm_valve(u, pu, pd, q, sets=[1.0, 2.0])
    with pytest.raises(pneu.FitError) as e:
        pneu.fit_pwm_valve(u, pu, pd, np.zeros_like(q))
    assert e.value.kind == "degenerate" and "mass_flow" in str(e.value)
    with pytest.raises(pneu.FitError, match="duty"):
        pneu.fit_pwm_valve(np.full_like(u, 0.5), pu, pd, q)
    with pytest.raises(pneu.ConfigError) as ce:
        pneu.fit_pwm_valve(u, pu, pd, q, b=1.5)
    assert ce.value.key == "b"
    with pytest.raises(pneu.ConfigError) as ce:
        pneu.fit_pwm_valve(u, pu, pd, q, temp=-1.0)
    assert ce.value.key == "temp"
    with pytest.raises(TypeError, match="`mass_flow`"):
        pneu.fit_pwm_valve(u, pu, pd, ["x"] * 21)


def test_fit_stribeck_recovers_parameters() -> None:
    v = np.concatenate([s * np.geomspace(5e-4, 0.5, 40) for s in (1.0, -1.0)])
    truth = pneu.Stribeck(48.0, 72.0, 0.015, 1e-3, 80.0)
    fit = pneu.fit_stribeck(v, truth.force(v))
    for k, want in truth.config().items():
        assert getattr(fit, k) == pytest.approx(want, rel=1e-6)
    assert fit.rmse < 1e-6
    np.testing.assert_allclose(fit.model().force(v), truth.force(v), atol=1e-5)
    assert "f_s = " in fit.to_toml()
    rng = np.random.default_rng(5)
    vv = np.tile(v, 5)
    noisy = pneu.fit_stribeck(vv, truth.force(vv) + 0.5 * rng.normal(size=vv.size))
    assert noisy.f_d == pytest.approx(48.0, abs=0.5)
    assert noisy.f_s == pytest.approx(72.0, abs=1.0)
    assert noisy.v_s == pytest.approx(0.015, abs=1.5e-3)
    assert noisy.f_v == pytest.approx(80.0, abs=2.0)
    assert 0.4 < noisy.rmse < 0.6


def test_fit_stribeck_bad_input() -> None:
    v = np.linspace(0.01, 0.5, 20)
    f = pneu.Stribeck.reference_cylinder().force(v)
    with pytest.raises(ValueError, match="`force` has length 19, expected 20"):
        pneu.fit_stribeck(v, f[1:])
    with pytest.raises(ValueError, match=r"`v\[2\]` must be finite"):
        pneu.fit_stribeck(np.r_[v[:2], np.nan, v[3:]], f)
    with pytest.raises(ValueError, match="`v` has 4 usable points"):
        pneu.fit_stribeck(v[:4], f[:4])
    with pytest.raises(pneu.FitError) as e:
        pneu.fit_stribeck(np.full(10, 0.1), np.full(10, 25.0))
    assert e.value.kind == "degenerate"
    with pytest.raises(pneu.ConfigError) as ce:
        pneu.fit_stribeck(v, f, eta=0.0)
    assert ce.value.key == "eta"
    with pytest.raises(pneu.ConfigError) as ce:
        pneu.fit_stribeck(v, f, v_s_min=2.0)
    assert ce.value.key == "v_s_min"
    with pytest.raises(TypeError, match="`v`"):
        pneu.fit_stribeck(np.array([1 + 2j] * 20), f)


# ---------------------------------------------------------------------------
# Controllers
# ---------------------------------------------------------------------------


def test_sync_pair_controller_runs_the_core_law() -> None:
    c = pneu.SyncPairController()
    assert c.kind == "sync_pair" and c.period == pytest.approx(1e-3)
    assert c.measurement_names[:5] == ("cyl1_x", "cyl1_v", "cyl1_p_a", "cyl1_p_b", "cyl1_p_s")
    m = [0.1, 0.0, 3e5, 3e5, 7e5] * 2
    r = [0.3, 0.0, 0.0, 0.0]
    steps = [c.update(m, r) for _ in range(5)]
    for s in steps:
        assert len(s.commands) == 4 and all(0.0 <= u <= 10.0 for u in s.commands)
        assert set(s.diagnostics) == set(c.diagnostic_names)
        assert set(s.estimates) == set(c.estimate_names)
    # Position error 0.2 m: the motion tracking error z1 = x - x_d.
    assert steps[-1].diagnostics["cyl1_z1"] == pytest.approx(-0.2)
    # Behind the reference: chamber A is filled (valve above neutral 5 V).
    assert steps[-1].commands[0] > 5.0
    assert c.ticks == 5
    # reset() gives the same sequence again; step() gives the same commands.
    c.reset()
    again = [c.step(m, r) for _ in range(5)]
    assert again == [s.commands for s in steps]
    d = steps[-1].as_dict()
    assert d["cyl1_valve_a"] == steps[-1].commands[0]


def test_soft_rotary_and_fsbasmc_controllers() -> None:
    s = pneu.SoftRotaryController({"volume_mode": "fixed"})
    out = s.update([0.5, 1.4e5, 2e5, 0.1], [0.8, 0.0])
    assert all(0.0 <= u <= 1.0 for u in out.commands)
    # Rotation behind the reference: charge (valve 1), never both valves.
    assert min(out.commands) == 0.0
    assert "k_c1_hat" in out.estimates
    f = pneu.FsbasmcController()
    o = f.update([0.0, 3e5, 3e5], [0.01, 0.0, 0.0, 0.0])
    assert len(o.commands) == 1 and math.isfinite(o.commands[0])
    # A missing reading (None) is allowed; NaN is a bad sample handled by
    # the fault guard: the command stays finite.
    o2 = f.update([None, None, None], [0.01, 0.0, 0.0, 0.0])
    o3 = f.update([float("nan"), 3e5, 3e5], [0.01, 0.0, 0.0, 0.0])
    assert math.isfinite(o2.commands[0]) and math.isfinite(o3.commands[0])


def test_controller_bad_input() -> None:
    with pytest.raises(pneu.ConfigError) as e:
        pneu.SyncPairController({"bogus": 1.0})
    assert e.value.key == "controller.bogus"
    with pytest.raises(pneu.ConfigError) as e:
        pneu.SyncPairController({"pair": {"cylinder2": {"motion": {"gains": {"k2": -1.0}}}}})
    assert "cylinder2.motion.gains.k2" in e.value.key
    with pytest.raises(pneu.ScenarioNotFound):
        pneu.Controller("no-such-scenario")
    with pytest.raises(ValueError, match="`period`"):
        pneu.SyncPairController(period=0.0)
    with pytest.raises(TypeError, match=r"`overrides\.counter_pressure_gauge_pa`"):
        pneu.SyncPairController({"counter_pressure_gauge_pa": None})
    c = pneu.SyncPairController()
    with pytest.raises(ValueError, match="`measurements` must have 10 entries"):
        c.update([0.0] * 3, [0.0] * 4)
    with pytest.raises(ValueError, match="`reference` must have 4 entries"):
        c.update([0.0] * 10, [0.0])
    with pytest.raises(TypeError, match=r"`measurements\[0\]`"):
        c.update(["a"] * 10, [0.0] * 4)
    assert c.ticks == 0


def test_models_module_examples_run() -> None:
    import pneu.models

    res = doctest.testmod(pneu.models)
    assert res.failed == 0 and res.attempted >= 10


def test_fit_mpi_example_runs() -> None:
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "fit_mpi.py"
    p = subprocess.run(
        [sys.executable, str(script), "--no-plot", "--rounds", "3"], capture_output=True, text=True, timeout=600
    )
    assert p.returncode == 0, p.stdout + p.stderr
    # The fitted model inverts to rounding ("max 6.41e-10 kPa" or so).
    line = next(l for l in p.stdout.splitlines() if l.startswith("inverse(forward(x)) - x"))
    assert float(line.split("max")[1].split()[0]) < 1e-6
