"""The ``physical`` model's equations linearized at static equilibrium with the valve held at a voltage (:func:`plant`):
the carrier, the spring's and the accumulator's gas and their temperatures, in physical coordinates, NumPy only.

:mod:`twin.analysis.linearize` and :func:`twin.linearize` build their models on it (they describe the equations,
the conductance's tangent and describing function, and the dry friction's equivalent). It lives with the rig so that
the run's own reports may ask it what the rig's natural frequency is (:func:`natural_frequency_hz`: about a
millisecond, no SciPy) without importing the analysis apps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import STANDARD_GRAVITY, RigParams
from .pneumatics.flow import FlowPath


def valve_opening(params: RigParams, voltage: float) -> float:
    v = params.valve
    u = (voltage - v.crack_voltage) / (v.full_voltage - v.crack_voltage)
    return min(1.0, max(0.0, u))


def path_conductance(params: RigParams, opening: float, pressure_amplitude: float | None = None) -> float:
    """Small-signal (or equivalent, at ``pressure_amplitude`` [Pa]) conductance of the valve path [kg/(s Pa)]."""
    if opening <= 0.0:
        return 0.0
    path = FlowPath.from_params(params)
    p = params.equilibrium_pressure()
    t = params.gas.temperature
    if pressure_amplitude is None or pressure_amplitude <= 0.0:
        dp = 1e-6 * p
        return path.mass_flow(p + 0.5 * dp, t, p - 0.5 * dp, opening) / dp
    theta = np.linspace(0.0, math.pi, 401)[1:-1]
    d = pressure_amplitude
    flow = np.array([path.mass_flow(p + 0.5 * d * s, t, p - 0.5 * d * s, opening) for s in np.sin(theta)])
    b1 = 2.0 / math.pi * np.trapezoid(flow * np.sin(theta), theta)
    return float(b1 / d)


@dataclass
class Plant:
    """The linearization in physical coordinates, with a mass flow through the valve path as an extra input.

    ``z' = a z + b u``, ``y = c z + d u`` about the operating point: ``z`` the deviations of :attr:`states`
    (``xs`` [m], ``vs`` [m/s], ``ms`` [kg], ``ts``, ``tr`` [K]); inputs ``u = (Xd [m], Xd' [m/s], q [kg/s])``, ``q``
    a mass flow from the spring to the accumulator added to the path's own ``G (Ps - Pr)``; outputs
    ``y = (Xs [m], Ps - Ps° [Pa], Ps - Pr [Pa])``. A shut valve's model has no gas states (``q``'s column is zero).
    """

    a: np.ndarray
    b: np.ndarray  # columns: xd, vd, q
    c: np.ndarray  # rows: xs, ps, ps - pr
    d: np.ndarray
    states: tuple[str, ...]
    conductance: float  # kg/(s Pa): G of the valve path at the voltage


def plant(params: RigParams, voltage: float, pressure_amplitude: float | None = None, stroke_amplitude: float | None = None) -> Plant:
    """Linearize the ``physical`` twin at its operating point with the valve held at ``voltage`` [V] (:class:`Plant`).

    ``pressure_amplitude`` [Pa] and ``stroke_amplitude`` [m] as in :func:`linearize`.
    """
    gas, spring = params.gas, params.spring
    r, gamma, tw = gas.gas_constant, gas.gamma, gas.temperature
    tau = params.thermal.time_constant
    m = params.carrier.mass
    pa = gas.ambient_pressure
    pipe_volume = params.pipe_volume()
    side = params.pipe.valve_position
    v0 = spring.volume0 + side * pipe_volume
    vr = params.accumulator.volume + (1.0 - side) * pipe_volume
    a0, slope, dvdx = spring.aeff0, spring.aeff_slope, spring.dvdx
    p0 = params.equilibrium_pressure()
    pr0 = params.accumulator_start_pressure()
    ms0 = p0 * v0 / (r * tw)
    mr0 = pr0 * vr / (r * tw)
    total = ms0 + mr0
    opening = valve_opening(params, voltage)
    g = path_conductance(params, opening, pressure_amplitude)
    c_bag = spring.bag_damping
    c_guide = 0.0
    if stroke_amplitude:
        wn_guess = math.sqrt(make_closed_stiffness(params) / m)
        c_bag += 4.0 * spring.bag_friction / (math.pi * wn_guess * stroke_amplitude)
        c_guide += 4.0 * params.carrier.guide_friction / (math.pi * wn_guess * stroke_amplitude)
    heat = 0.0 if math.isinf(tau) else (math.inf if tau == 0.0 else 1.0 / tau)
    gas_states = g > 0.0
    thermal_states = heat != math.inf

    names = ["xs", "vs"] + (["ms"] if gas_states else []) + (["ts"] if thermal_states else []) + (["tr"] if gas_states and thermal_states else [])

    def unpack(z):
        d = dict(zip(names, z))
        return (d["xs"], d["vs"], d.get("ms", ms0), d.get("ts", tw), d.get("tr", tw))

    def pressures(z, xd):
        """(Ps [Pa], Pr [Pa], Vs [m^3]) at state ``z`` and base position ``xd``."""
        xs, _, ms, ts, tr = unpack(z)
        xr = xs - xd
        vs_vol = v0 + xr * (dvdx + 0.5 * slope * xr)  # SpringGeometry.volume
        return ms * r * ts / vs_vol, (total - ms) * r * tr / vr, vs_vol

    def rhs(z, xd, vd, q=0.0):
        xs, vs, ms, ts, tr = unpack(z)
        xr, vrel = xs - xd, vs - vd
        ps, pr, vs_vol = pressures(z, xd)
        dvs_dxr = dvdx + slope * xr
        mr = total - ms
        mdot = g * (ps - pr) + q
        force = (ps - pa) * (a0 + slope * xr)
        acc = (force - m * STANDARD_GRAVITY - c_bag * vrel - c_guide * vs) / m
        out = {
            "xs": vs,
            "vs": acc,
            "ms": -mdot,
            "ts": -(gamma - 1.0) * ts * (dvs_dxr * vrel / vs_vol + mdot / ms) + (heat * (tw - ts) if thermal_states else 0.0),
            "tr": (gamma - 1.0) * tr * mdot / mr + (heat * (tw - tr) if thermal_states else 0.0),
        }
        return np.array([out[n] for n in names])

    def outputs(z, xd):
        ps, pr, _ = pressures(z, xd)
        return np.array([unpack(z)[0], ps - p0, ps - pr])

    z0 = np.array([{"xs": 0.0, "vs": 0.0, "ms": ms0, "ts": tw, "tr": tw}[n] for n in names])
    scale = np.array([{"xs": 1e-4, "vs": 1e-3, "ms": 1e-6 * ms0, "ts": 1e-4 * tw, "tr": 1e-4 * tw}[n] for n in names])
    n = len(names)
    a = np.zeros((n, n))
    c = np.zeros((3, n))
    for j in range(n):
        dz = np.zeros(n)
        dz[j] = scale[j]
        a[:, j] = (rhs(z0 + dz, 0.0, 0.0) - rhs(z0 - dz, 0.0, 0.0)) / (2 * scale[j])
        c[:, j] = (outputs(z0 + dz, 0.0) - outputs(z0 - dz, 0.0)) / (2 * scale[j])
    b0 = (rhs(z0, 1e-4, 0.0) - rhs(z0, -1e-4, 0.0)) / 2e-4
    b1 = (rhs(z0, 0.0, 1e-3) - rhs(z0, 0.0, -1e-3)) / 2e-3
    dq = 1e-9  # kg/s
    bq = (rhs(z0, 0.0, 0.0, dq) - rhs(z0, 0.0, 0.0, -dq)) / (2 * dq) if gas_states else np.zeros(n)
    d = np.zeros((3, 3))
    d[:, 0] = (outputs(z0, 1e-4) - outputs(z0, -1e-4)) / 2e-4
    return Plant(a, np.column_stack([b0, b1, bq]), c, d, tuple(names), g)


def make_closed_stiffness(params: RigParams) -> float:
    """Adiabatic closed-valve stiffness of the ``physical`` model [N/m] (for the friction equivalents)."""
    from .pneumatics import PhysicalModel

    return PhysicalModel(params).stiffness(False, params.gas.gamma)


def natural_frequency_hz(params: RigParams, voltage: float) -> float:
    """The natural frequency [Hz] of the lightest-damped oscillatory pole pair of :func:`plant` at ``voltage`` [V]
    (the valve path's tangent conductance, dry friction left out); NaN when it has no oscillatory pole."""
    oscillatory = [complex(p) for p in np.linalg.eigvals(plant(params, voltage).a) if p.imag > 1e-6]
    if not oscillatory:
        return math.nan
    dominant = min(oscillatory, key=lambda p: abs(p.real))
    return abs(dominant) / (2 * math.pi)


__all__ = ["Plant", "plant", "valve_opening", "path_conductance", "make_closed_stiffness", "natural_frequency_hz"]
