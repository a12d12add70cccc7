"""Where the sliding-mode law of thesis §6.3 keeps the loop stable: its gains, boundary layer and sample rate on the
linearized twin (thesis future work 5).

Inside the boundary layer (``|s| < phi``) law (6.25) is linear: ``F_adj = F_r - K_r e1 + M m e2 - rho s / phi``
with ``e1 = Xs - Xsr``, ``e2 = Xs' - Xsr'``, ``s = m e1 + e2``. The reference (driven by the measured base motion)
and ``F_r`` only feed forward, so the loop's stability is that of the carrier under the feedback part,

    F_adj = -(K_r + rho m / phi) Xs_f + (M m - rho / phi) Xs'_f     (rho < 0: a stiffness and a damping),

with ``Xs_f``, ``Xs'_f`` the position transducer's reading through the controller's state-variable filter
(``velocity_bandwidth``, :class:`twin.control.estimators.StateVariableFilter`), sampled at ``rate`` and held
(zero-order) until the next sample. The plant is the ``physical`` twin linearized with its valve held at a
voltage (:func:`twin.analysis.linearize.plant`: carrier, spring gas, accumulator gas, temperatures) and the force
``F_adj`` acting on the carrier as Eq. 6.10 has it (pushing it down when positive): the thesis's idealization,
a force actuator. The closed loop, discretized exactly (the plant by its matrix exponential over one sample, the
filter by Tustin as the controller runs it), is stable when its spectral radius is below 1.

On the semi-active rig the force is a valve's damping, which can only take energy out, so a point outside the
region does not run away on the nonlinear twin: it chatters (:func:`twin.design.smc_report` runs a few points and
reports that).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..control.estimators import StateVariableFilter
from ..control.smc import SlidingModeLaw
from ..rig.params import RigParams
from .linearize import plant


@dataclass(frozen=True)
class LinearCarrier:
    """The linearized twin as the loop needs it: ``z' = a z + b F``, ``Xs = c z`` (F [N] on the carrier, down positive)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    mass: float
    voltage: float


def linear_carrier(params: RigParams, voltage: float) -> LinearCarrier:
    """The ``physical`` twin linearized with the valve at ``voltage`` [V], a force input on the carrier added."""
    pl = plant(params, voltage)
    b = np.zeros(pl.a.shape[0])
    b[pl.states.index("vs")] = -1.0 / params.carrier.mass
    return LinearCarrier(pl.a, b, pl.c[0], params.carrier.mass, voltage)


def spectral_radius(carrier: LinearCarrier, law: SlidingModeLaw, rate: float, velocity_bandwidth: float) -> float:
    """The largest |eigenvalue| of the sampled closed loop (module docstring): below 1, stable."""
    dt = 1.0 / rate
    n = carrier.a.shape[0]
    big = np.zeros((n + 1, n + 1))
    big[:n, :n], big[:n, n] = carrier.a * dt, carrier.b * dt
    e = expm(big)
    phi_z, gamma = e[:n, :n], e[:n, n]
    svf = StateVariableFilter(rate, velocity_bandwidth).block
    af, bf, cf, df = svf.a, svf.b[:, 0], svf.c, svf.d[:, 0]
    g = np.array([-(law.k_r + law.rho * law.m / law.phi), law.mass * law.m - law.rho / law.phi])  # on (Xs_f, Xs'_f)
    kz = (g @ df) * carrier.c  # F from the plant state through the filter's feedthrough
    kw = g @ cf
    nf = af.shape[0]
    closed = np.zeros((n + nf, n + nf))
    closed[:n, :n] = phi_z + np.outer(gamma, kz)
    closed[:n, n:] = np.outer(gamma, kw)
    closed[n:, :n] = np.outer(bf, carrier.c)
    closed[n:, n:] = af
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


@dataclass
class StabilityMap:
    """Spectral radii over ``m`` [1/s] (columns) and ``phi`` [m/s] (rows), one grid per ``rate`` [Hz], at ``rho`` [N]."""

    m: np.ndarray
    phi: np.ndarray
    rates: tuple[float, ...]
    rho: float
    velocity_bandwidth: float
    voltage: float
    radius: dict[float, np.ndarray]


def stability_map(
    params: RigParams,
    *,
    voltage: float,
    rates: tuple[float, ...],
    m: np.ndarray,
    phi: np.ndarray,
    law: SlidingModeLaw,
    velocity_bandwidth: float,
) -> StabilityMap:
    """The :class:`StabilityMap` of ``law`` (its ``rho``, ``k_r``, ``mass``; ``m`` and ``phi`` over the grids) on the twin at ``voltage``."""
    carrier = linear_carrier(params, voltage)
    radius = {}
    for rate in rates:
        grid = np.empty((phi.size, m.size))
        for i, p in enumerate(phi):
            for j, slope in enumerate(m):
                trial = SlidingModeLaw(m=float(slope), rho=law.rho, phi=float(p), k_r=law.k_r, mass=law.mass)
                grid[i, j] = spectral_radius(carrier, trial, rate, velocity_bandwidth)
        radius[rate] = grid
    return StabilityMap(m, phi, tuple(rates), law.rho, velocity_bandwidth, voltage, radius)


def edge(carrier: LinearCarrier, law: SlidingModeLaw, rate: float, velocity_bandwidth: float, key: str, direction: float) -> float:
    """The value of ``key`` (``m``, ``phi`` or ``rate``) at which the loop stops being stable, moving from ``law``'s (and
    ``rate``) by factors of ``direction`` (> 1 up, < 1 down); inf or 0 when it stays stable over six decades."""

    def stable(value: float) -> bool:
        trial = {"m": law.m, "phi": law.phi}
        r = rate
        if key == "rate":
            r = value
            if velocity_bandwidth >= r / 2:
                return False  # the filter cannot be built at or above its Nyquist frequency
        else:
            trial[key] = value
        return (
            spectral_radius(carrier, SlidingModeLaw(m=trial["m"], rho=law.rho, phi=trial["phi"], k_r=law.k_r, mass=law.mass), r, velocity_bandwidth)
            < 1.0
        )

    start = {"m": law.m, "phi": law.phi, "rate": rate}[key]
    if not stable(start):
        return start
    inside, value = start, start
    for _ in range(60):  # coarse steps to the edge, then bisection in log
        value = inside * direction
        if not stable(value):
            break
        inside = value
        if abs(math.log10(value / start)) > 6:
            return math.inf if direction > 1 else 0.0
    outside = value
    for _ in range(40):
        middle = math.sqrt(inside * outside)
        inside, outside = (middle, outside) if stable(middle) else (inside, middle)
    return inside
