"""What a fit's Jacobian says about its parameters: standard errors, the
correlation matrix and the identifiability diagnostics of
:func:`pneu.calibrate`.

At the optimum, with ``m`` residuals ``r`` (in noise units, see
``calibrate``), ``n`` parameters and the Jacobian ``J`` in the normalised
coordinates ``z_i = p_i / s_i`` (``s_i`` the parameter's scale: its nominal
value, or its bound range when the nominal value is 0), the covariance is
the Gauss-Newton one, ``cov_z = sigma^2 (J^T J)^-1`` with
``sigma^2 = |r|^2 / (m - n)``, computed from the singular value decomposition
``J = U S V^T`` as ``V diag(sigma^2 / S^2) V^T`` (a zero singular value gives
an infinite variance along its direction, not a failure).

Diagnostics, each naming the parameters concerned:

- ``unmoved``: a parameter whose Jacobian column is zero (or 1e-9 of the
  largest): the compared signals do not depend on it;
- ``flat``: a direction ``v`` of ``V`` along which the data pin ``z`` no
  better than ``FLAT_SE`` (1-sigma ``sigma / S_k > FLAT_SE``, 5 % of the
  parameters' scales), printed with the combination the data do pin (the
  orthogonal combination within the parameters the direction moves, in
  physical units: ``1.000 * friction + 1.012 * plant.load``);
- ``correlated``: a pair with ``|correlation| > CORRELATION_LIMIT`` (0.95);
- ``se_wider_than_bounds``: a standard error larger than the parameter's
  bound range;
- ``at_bound``: the fitted value on a bound (the optimiser's active set, or
  within 1e-6 of the range), so its standard error means nothing.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import numpy.typing as npt

__all__ = ["Diagnostic", "Uncertainty", "diagnose", "CORRELATION_LIMIT", "FLAT_SE"]

FloatArray = npt.NDArray[np.float64]

#: Pairs above this |correlation| are reported.
CORRELATION_LIMIT = 0.95
#: A direction pinned worse than this (1 sigma, in units of the parameters'
#: scales) is reported as flat.
FLAT_SE = 0.05
#: A column below this fraction of the largest is a parameter the data do not move.
UNMOVED = 1e-9
#: Components of a flat direction below this are left out of its description.
INVOLVED = 0.2


@dataclass(frozen=True)
class Diagnostic:
    """One identifiability problem: ``kind`` (``unmoved``, ``flat``,
    ``correlated``, ``se_wider_than_bounds``, ``at_bound``), the parameters
    concerned and a sentence saying what the data do and do not pin."""

    kind: str
    params: tuple[str, ...]
    message: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"


@dataclass(frozen=True)
class Uncertainty:
    """Standard errors (physical units), correlation matrix and diagnostics."""

    stderr: FloatArray
    correlation: FloatArray
    sigma: float
    singular_values: FloatArray
    diagnostics: list[Diagnostic]


def _combination(names: Sequence[str], coef: FloatArray) -> str:
    top = float(np.max(np.abs(coef)))
    c = coef / top if top > 0 else coef
    c = c * (1.0 if c[int(np.argmax(np.abs(c)))] > 0 else -1.0)
    parts = [f"{'-' if x < 0 else '+'} {abs(x):.3f} * {n}" for x, n in zip(c, names)]
    text = " ".join(parts)
    return text[2:] if text.startswith("+ ") else text


def diagnose(
    names: Sequence[str],
    jac_z: FloatArray,
    residuals: FloatArray,
    scales: FloatArray,
    values: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    active: Sequence[int] | None = None,
) -> Uncertainty:
    """The uncertainty of a fit (module doc) from its Jacobian in normalised
    coordinates ``jac_z`` (m x n), its residuals, the parameters' scales,
    fitted values and bounds (physical units), and the optimiser's active
    set (``least_squares``' ``active_mask``)."""
    m, n = jac_z.shape
    dof = max(m - n, 1)
    sigma = float(np.sqrt(np.sum(residuals**2) / dof))
    _, s, vt = np.linalg.svd(jac_z, full_matrices=False)
    pinned = s > 1e-14 * (s.max() if len(s) else 0.0)
    cov_z = (vt[pinned].T * (sigma**2 / s[pinned] ** 2)) @ vt[pinned]
    var_z = np.diag(cov_z).copy()
    # A zero singular value: infinite variance for every parameter its
    # direction moves, no correlation for them.
    loose = np.zeros(n, dtype=bool)
    for zero in np.flatnonzero(~pinned):
        loose |= np.abs(vt[zero]) > 1e-12
    var_z[loose] = np.inf
    se_z = np.sqrt(np.abs(var_z))
    stderr = se_z * np.abs(scales)
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov_z / np.outer(se_z, se_z)
    corr[loose, :] = np.nan
    corr[:, loose] = np.nan
    corr = np.where(np.isfinite(corr), corr, np.nan)
    np.fill_diagonal(corr, 1.0)
    out: list[Diagnostic] = []
    cols = np.linalg.norm(jac_z, axis=0)
    top = float(cols.max()) if n else 0.0
    unmoved = set()
    for i, name in enumerate(names):
        if cols[i] == 0.0 or cols[i] <= UNMOVED * top:
            unmoved.add(i)
            out.append(Diagnostic("unmoved", (name,), f"`{name}` does not move the compared signals: the data cannot pin it"))
    for k in range(len(s)):
        se_dir = sigma / s[k] if s[k] > 0 else np.inf
        if se_dir <= FLAT_SE:
            continue
        v = vt[k]
        inv_idx: list[int] = [i for i in range(n) if abs(v[i]) >= INVOLVED and i not in unmoved]
        if not inv_idx:
            continue
        involved = [names[i] for i in inv_idx]
        flat = _combination(involved, v[inv_idx] / scales[inv_idx])
        if len(inv_idx) == 1:
            msg = f"the data pin `{involved[0]}` only to +-{se_dir * 100:.3g} % of its scale (1 sigma)"
        else:
            w = np.zeros(n)
            if len(inv_idx) == 2:
                a, b = int(inv_idx[0]), int(inv_idx[1])
                w[a], w[b] = v[b], -v[a]
            else:
                # The best-pinned direction, restricted to the parameters involved.
                w[inv_idx] = vt[0][inv_idx]
            kept = _combination(involved, w[inv_idx] / scales[inv_idx])
            msg = (
                f"the data pin only {kept}; along {flat} they move by less than the noise "
                f"(1 sigma {se_dir * 100:.3g} % of the scales): {', '.join(involved)} trade off"
            )
        out.append(Diagnostic("flat", tuple(involved), msg))
    for i in range(n):
        for j in range(i + 1, n):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATION_LIMIT:
                out.append(
                    Diagnostic(
                        "correlated",
                        (names[i], names[j]),
                        f"`{names[i]}` and `{names[j]}` are correlated at {corr[i, j]:+.4f}",
                    )
                )
    for i, name in enumerate(names):
        width = upper[i] - lower[i]
        if stderr[i] > width:
            out.append(
                Diagnostic(
                    "se_wider_than_bounds",
                    (name,),
                    f"the standard error of `{name}` ({stderr[i]:.4g}) is wider than its bounds "
                    f"[{lower[i]:.4g}, {upper[i]:.4g}]",
                )
            )
        on = (active is not None and active[i] != 0) or min(values[i] - lower[i], upper[i] - values[i]) <= 1e-6 * width
        if on:
            side = "lower" if values[i] - lower[i] <= upper[i] - values[i] else "upper"
            out.append(
                Diagnostic(
                    "at_bound",
                    (name,),
                    f"`{name}` = {values[i]:.6g} sits at its {side} bound: the data push it beyond, "
                    "its standard error means nothing",
                )
            )
    return Uncertainty(stderr=stderr, correlation=corr, sigma=sigma, singular_values=s, diagnostics=out)
