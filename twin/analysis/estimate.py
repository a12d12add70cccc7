"""Optimizer plumbing shared by ``twin calibrate`` (thesis targets) and ``twin fit`` (measured records).

* :func:`bounded_least_squares` - scipy ``least_squares`` on scaled variables inside bounds;
* :func:`uncertainty` - standard errors, the correlation matrix and the identifiability of the estimate from the
  Jacobian at the optimum (J^T J scaled by the residual variance), with the findings in plain words;
* :func:`rig_tables` - the ``[rig.<group>.<name>]`` tables of a parameter file (the format of twin/data/calibrated.toml).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import OptimizeResult, least_squares

CORRELATION_LIMIT = 0.95
"""|correlation| above this: the two estimates are not separately identified."""
COLLINEARITY_LIMIT = 15.0
"""Collinearity index 1 / (smallest singular value of the Jacobian with unit-norm columns) above this: a combination of the
parameters the data do not determine (Brun, Reichert and Kuensch 2001, Water Resources Research 37(4): 10 to 15 marks it)."""
RELATIVE_ERROR_LIMIT = 0.5
"""A standard error above this fraction of its estimate: the data do not determine the parameter."""


def bounded_least_squares(
    fun: Callable[[np.ndarray], np.ndarray | Sequence[float]],
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    scale: np.ndarray,
    **options,
) -> OptimizeResult:
    """``least_squares(fun)`` over ``x`` in [``lower``, ``upper``], solved in the scaled variables ``x / scale``.

    ``x0`` is clipped into the bounds; ``options`` go to ``least_squares`` (``diff_step`` is relative to the
    scaled variables). The result's ``x`` is scaled back; its ``jac`` stays in the scaled variables.
    """
    scale = np.asarray(scale, dtype=float)
    lb, ub = np.asarray(lower, dtype=float) / scale, np.asarray(upper, dtype=float) / scale
    sol = least_squares(lambda z: fun(z * scale), np.clip(np.asarray(x0, dtype=float) / scale, lb, ub), bounds=(lb, ub), **options)
    sol.x = sol.x * scale
    return sol


@dataclass
class Uncertainty:
    """What the Jacobian at the optimum says about an estimate (parameters in the order of ``names``)."""

    names: list[str]
    standard_errors: np.ndarray  # in the parameters' units
    correlation: np.ndarray  # names x names
    condition_number: float  # of the Jacobian with unit-norm columns
    collinearity_index: float  # 1 / its smallest singular value
    singular_values: np.ndarray  # of that Jacobian, divided by the largest
    residual_variance: float  # sum of squared residuals / (residuals - parameters), times the correlation time
    correlation_time: float  # samples: the residuals' integrated autocorrelation time (1 = white)
    findings: list[str] = field(default_factory=list)  # plain words: what is not identified, and why

    @property
    def identifiable(self) -> bool:
        return not self.findings


def uncertainty(
    jac: np.ndarray,
    residuals: np.ndarray,
    x: np.ndarray,
    scale: np.ndarray,
    names: Sequence[str],
    *,
    correlation_time: float = 1.0,
    at_bound: Sequence[bool] = (),
) -> Uncertainty:
    """Standard errors and correlations of ``x`` from ``jac`` (d residuals / d (x / ``scale``)) and the ``residuals`` at the optimum.

    Covariance = s^2 (J^T J)^-1 with s^2 = tau * sum(r^2) / (m - n): the residual variance, inflated by the
    residuals' ``correlation_time`` tau [samples] (correlated residuals carry fewer independent samples than they
    have entries; :func:`correlation_time`). A singular J^T J is not inverted on its determined subspace only (the rest is
    reported, not hidden: its variance is that of a singular value 1e-12 of the largest). ``at_bound``: per parameter, whether the estimate sits on a bound (its error is then only
    a local reading).
    """
    names = list(names)
    jac = np.asarray(jac, dtype=float)
    scale = np.asarray(scale, dtype=float)
    m, n = jac.shape
    variance = correlation_time * float(np.sum(np.square(residuals))) / max(m - n, 1)
    norms = np.linalg.norm(jac, axis=0)
    unit = jac / np.where(norms > 0, norms, 1.0)
    u, s, vt = np.linalg.svd(unit, full_matrices=False)
    relative = s / s[0] if s.size and s[0] > 0 else np.zeros_like(s)
    condition = float(s[0] / s[-1]) if s.size and s[-1] > 0 else float("inf")
    collinearity = float(1.0 / s[-1]) if s.size and s[-1] > 0 else float("inf")
    floor = np.maximum(s, 1e-12 * s[0]) if s.size and s[0] > 0 else np.ones_like(s)
    inverse = (vt.T / floor**2) @ vt  # (U^T U)^-1; a singular direction keeps an enormous (not a hidden) variance
    with np.errstate(divide="ignore", invalid="ignore"):
        cov_z = inverse / np.outer(np.where(norms > 0, norms, np.inf), np.where(norms > 0, norms, np.inf))
        cov = variance * cov_z * np.outer(scale, scale)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        se[norms == 0] = np.inf
        se[~np.isfinite(se)] = np.inf
        correlation = cov / np.outer(se, se)
    correlation[~np.isfinite(correlation)] = 0.0
    np.fill_diagonal(correlation, 1.0)
    findings = []
    for i, name in enumerate(names):
        if norms[i] == 0:
            findings.append(f"{name} does not change the fitted channels at all: these records cannot determine it")
        elif at_bound and at_bound[i]:
            findings.append(
                f"{name} = {x[i]:.6g} sits on its bound: the records want it further out (widen the bounds, or the model lacks something)"
            )
        elif abs(x[i]) > 0 and se[i] > RELATIVE_ERROR_LIMIT * abs(x[i]):
            findings.append(f"{name} is poorly determined: standard error {se[i]:.3g} is {100 * se[i] / abs(x[i]):.0f} % of its estimate {x[i]:.6g}")
    for i in range(n):
        for j in range(i + 1, n):
            if abs(correlation[i, j]) > CORRELATION_LIMIT:
                findings.append(
                    f"{names[i]} and {names[j]} are not separately identifiable: their estimates correlate at {correlation[i, j]:+.3f}; "
                    f"these records determine a combination of the two ({'one rising as the other falls' if correlation[i, j] < 0 else 'both rising together'} "
                    "leaves the fit nearly unchanged), not each; fix one, or add a record that separates them"
                )
    if collinearity > COLLINEARITY_LIMIT:
        combos = []
        for k in np.flatnonzero(1.0 / np.where(s > 0, s, 1e-300) > COLLINEARITY_LIMIT):
            v = vt[k] / np.where(norms > 0, norms, np.inf)  # the direction in the scaled variables
            v = v / np.max(np.abs(v))
            combos.append(" ".join(f"{v[i]:+.2f} d{names[i]}" for i in range(n) if abs(v[i]) > 0.05))
        findings.append(
            f"near-zero singular value: collinearity index {collinearity:.3g} > {COLLINEARITY_LIMIT:g} (condition number {condition:.3g}); "
            "the records do not determine the change "
            + "; nor ".join(combos)
            + " (changes in the scaled variables: for twin fit, relative to the start values)"
        )
    return Uncertainty(names, se, correlation, condition, collinearity, relative, variance, correlation_time, findings)


def correlation_time(residuals: np.ndarray, max_lag: int = 2000) -> float:
    """The integrated autocorrelation time [samples] of ``residuals``: 1 + 2 sum of its autocorrelation up to its first drop below 0.05."""
    r = np.asarray(residuals, dtype=float) - np.mean(residuals)
    n = r.size
    if n < 4 or not np.any(r):
        return 1.0
    size = 1 << int(2 * n - 1).bit_length()
    spectrum = np.fft.rfft(r, size)
    acf = np.fft.irfft(spectrum * np.conj(spectrum), size)[: min(n, max_lag + 1)]
    acf = acf / acf[0]
    below = np.flatnonzero(acf[1:] < 0.05)
    stop = int(below[0]) + 1 if below.size else acf.size
    return float(max(1.0, 1.0 + 2.0 * np.sum(acf[1:stop])))


def rig_tables(entries: Mapping[str, Mapping[str, object]], digits: int = 6) -> list[str]:
    """TOML lines of ``[rig.<key>]`` tables, one per ``key: {field: value}`` (floats to ``digits`` significant digits)."""
    lines: list[str] = []
    for key, fields in entries.items():
        lines += ["", f"[rig.{key}]"]
        lines += [f"{name} = {toml_value(value, digits)}" for name, value in fields.items()]
    return lines


def toml_value(value: object, digits: int = 6) -> str:
    """``value`` as a TOML value: a float to ``digits`` significant digits, a string quoted, a list of either."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if value != value else (("inf" if value > 0 else "-inf") if abs(value) == float("inf") else f"{value:.{digits}g}")
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v, digits) for v in value) + "]"
    return json.dumps(str(value), ensure_ascii=False)
