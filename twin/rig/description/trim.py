"""Automatic trim: the static equilibrium of a described rig at nominal height, before anything steps.

The carrier's weight is shared by its springs so that forces and moments balance for its degrees of freedom
(heave: the sum; pitch: the moment about y; roll: the moment about x). With more springs than freedoms (four
springs under heave + pitch + roll) the balance leaves a family of load sets; the trim takes the one nearest to
equal loads (the least-squares, minimum-norm solution: zero warp on a symmetric body). Each spring's gauge
pressure is its load over its effective area at nominal height, ``Ps - Pa = F / Aeff0``, unless the description
gives its pressure; a volume starts at the pressure of the springs it is joined to (their mean if they differ:
air then moves when the valves open, and :class:`Trim` says so) unless it gives its own; the gas masses follow
from ``m = P V / (R T)`` at the gas temperature.

A load the rig cannot carry is refused in one line naming the spring: a spring that would have to pull (the centre
of mass outside the springs' footprint) or a pressure above the spring's rating.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...util.schema import KeyedError
from ...util.units import PSI
from ..params import STANDARD_GRAVITY
from .catalogue import Described
from .network import pipe_shares


@dataclass(frozen=True)
class SpringTrim:
    load: float
    """Force the spring carries at trim [N], up on the carrier."""
    pressure: float
    """Absolute pressure [Pa] at the start (at its trim stroke)."""
    volume: float
    """The spring's own gas volume at its trim stroke [m^3] (a pipe's share is the network's)."""
    mass: float
    """Gas mass [kg] in that volume."""
    stroke: float = 0.0
    """Its stroke at the start [m]: 0 at nominal height; where the carrier rests when pressures are given."""


@dataclass(frozen=True)
class Trim:
    springs: dict[str, SpringTrim]
    volumes: dict[str, float]
    """Absolute pressure [Pa] of each volume at the start."""
    notes: tuple[str, ...]
    """What the trim assumed or could not do (one line each)."""
    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Where the carrier rests: heave [m], pitch [rad], roll [rad] from nominal (non-zero only when pressures are given)."""


def _balance_rows(d) -> np.ndarray:
    """The springs' lever arms on the carrier's freedoms (freedoms x springs): heave 1, pitch ``-x`` (front down
    positive), roll ``+y`` (left up positive): a spring's stroke is ``rows.T @ q`` for a displacement ``q``, and
    ``rows @ F`` the springs' force and moments (balanced by the weight on heave alone)."""
    x = np.array([s.position[0] for s in d.springs.values()])
    y = np.array([s.position[1] for s in d.springs.values()])
    rows = [np.ones_like(x)]
    if d.carrier.dof in ("heave_pitch", "heave_pitch_roll"):
        rows.append(-x)
    if d.carrier.dof == "heave_pitch_roll":
        rows.append(y)
    return np.array(rows)


def spring_loads(described: Described) -> dict[str, float]:
    """Each spring's share of the carrier's weight [N] (module docstring); KeyedError if one would have to pull."""
    d = described.description
    rows = _balance_rows(d)
    weight = np.zeros(rows.shape[0])
    weight[0] = d.carrier.mass * STANDARD_GRAVITY
    loads = np.linalg.lstsq(rows, weight, rcond=None)[0] if rows.shape[1] > 1 else weight[:1]
    out = dict(zip(d.springs, (float(f) for f in loads), strict=True))
    for name, load in out.items():
        if load <= 0.0:
            raise KeyedError(
                f"springs.{name}.position",
                f"the carrier cannot stand on its springs: this one would have to pull {-load:.0f} N (the centre of mass, at x = y = 0, "
                "lies outside the springs' footprint)",
            )
    return out


def _geometry(described: Described, name: str, x: float) -> tuple[float, float]:
    """Effective area [m^2] and own gas volume [m^3] of spring ``name`` at stroke ``x`` [m] (its table's, or the parametric sleeve's)."""
    table = described.tables.get(name)
    if table is not None:
        area, _, volume, _ = table.at(x)
        return area, volume
    s = described.description.springs[name]
    return s.aeff0 + s.aeff_slope * x, s.volume0 + x * (s.dvdx + 0.5 * s.aeff_slope * x)


def trim(described: Described) -> Trim:
    """The rig's trim (module docstring); KeyedError (key in the description) for a load it cannot carry.

    Without given pressures every spring carries its share at nominal height. A spring's ``pressure`` is its pressure
    at nominal height (its gas mass, with its pipes' share); given for any spring, the carrier is let settle: the
    static balance of heave (and pitch, roll) is solved with every spring's gas mass fixed (isothermal, the gas at
    the wall temperature), the posts at mid-stroke, and the run starts there."""
    d = described.description
    pa, r, temperature = d.gas.ambient_pressure, d.gas.gas_constant, d.gas.temperature
    springs: dict[str, SpringTrim] = {}
    notes: list[str] = []
    loads = spring_loads(described)
    for name, load in loads.items():
        spring = d.springs[name]
        pressure = spring.pressure if spring.pressure is not None else pa + load / spring.aeff0
        if pressure - pa > spring.max_pressure_gauge:
            raise KeyedError(
                f"springs.{name}",
                f"cannot carry its {load:.0f} N share of the carrier at nominal height: it needs {(pressure - pa) / PSI:.1f} psi gauge, "
                f"above its {spring.max_pressure_gauge / PSI:.0f} psi rating (a larger effective area, or more springs)",
            )
        springs[name] = SpringTrim(load, pressure, spring.volume0, pressure * spring.volume0 / (r * temperature))
    displacement = (0.0, 0.0, 0.0)
    if any(s.pressure is not None for s in d.springs.values()):
        springs, displacement = _settled(described, springs, notes)
    volumes: dict[str, float] = {}
    for name, volume in d.volumes.items():
        neighbours = [end for p in described.network.paths_at(name) for end in p.ends if end in springs]
        if volume.pressure is not None:
            volumes[name] = volume.pressure
        elif neighbours:
            pressures = [springs[s].pressure for s in neighbours]
            volumes[name] = sum(pressures) / len(pressures)
            if max(pressures) - min(pressures) > 1e-6 * max(pressures):
                notes.append(f"volumes.{name}: joined to springs at different trim pressures; it starts at their mean")
        else:
            volumes[name] = pa
            notes.append(f"volumes.{name}: joined to no spring and no pressure given; it starts at the ambient pressure")
    return Trim(springs, volumes, tuple(notes), displacement)


def _settled(described: Described, nominal: dict[str, SpringTrim], notes: list[str]) -> tuple[dict[str, SpringTrim], tuple[float, float, float]]:
    """The springs where the carrier rests with their gas masses fixed (:func:`trim`), and its displacement."""
    from scipy.optimize import root

    d = described.description
    pa, r, temperature = d.gas.ambient_pressure, d.gas.gas_constant, d.gas.temperature
    shares = pipe_shares(d, described.network)
    rows = _balance_rows(d)  # (freedoms, springs): the springs' lever arms on heave, pitch, roll
    names = list(d.springs)
    gas = {n: nominal[n].pressure * (_geometry(described, n, 0.0)[1] + shares[n]) / (r * temperature) for n in names}  # m R T... as p V

    def forces(q: np.ndarray) -> np.ndarray:
        x = rows.T @ q
        out = np.empty(len(names))
        for i, n in enumerate(names):
            area, volume = _geometry(described, n, float(x[i]))
            out[i] = (gas[n] * r * temperature / (volume + shares[n]) - pa) * area
        return out

    weight = np.zeros(rows.shape[0])
    weight[0] = d.carrier.mass * STANDARD_GRAVITY
    solution = root(lambda q: rows @ forces(q) - weight, np.zeros(rows.shape[0]), method="hybr", tol=1e-12)
    x = rows.T @ solution.x
    if not solution.success or not np.all(np.isfinite(x)):
        raise KeyedError("springs", f"the carrier finds no rest with the pressures given ({solution.message})")
    f = forces(solution.x)
    out: dict[str, SpringTrim] = {}
    for i, n in enumerate(names):
        spring = d.springs[n]
        if abs(x[i]) > spring.stroke:
            raise KeyedError(
                f"springs.{n}.pressure",
                f"the carrier cannot rest inside the stops with the pressures given: this spring would stand at {x[i] * 1e3:+.1f} mm, "
                f"beyond its +-{spring.stroke * 1e3:.1f} mm",
            )
        if f[i] <= 0.0:
            raise KeyedError(
                f"springs.{n}.pressure", f"the carrier cannot rest on its springs with the pressures given: this one would pull {-f[i]:.0f} N"
            )
        _, volume = _geometry(described, n, float(x[i]))
        pressure = gas[n] * r * temperature / (volume + shares[n])
        out[n] = SpringTrim(float(f[i]), float(pressure), float(volume), float(pressure * volume / (r * temperature)), float(x[i]))
    q = np.zeros(3)
    q[: len(solution.x)] = solution.x
    notes.append(f"pressures given: the carrier rests at heave {q[0] * 1e3:+.2f} mm, pitch {q[1] * 1e3:+.3f} mrad, roll {q[2] * 1e3:+.3f} mrad")
    return out, (float(q[0]), float(q[1]), float(q[2]))
