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

import math
from dataclasses import dataclass

import numpy as np

from ...util.schema import KeyedError
from ...util.units import PSI
from ..params import STANDARD_GRAVITY
from .catalogue import Described


@dataclass(frozen=True)
class SpringTrim:
    load: float
    """Force the spring carries at trim [N], up on the carrier."""
    pressure: float
    """Absolute pressure [Pa]."""
    volume: float
    """Gas volume at nominal height [m^3] (the spring's own; a pipe's share is the network's)."""
    mass: float
    """Gas mass [kg] in that volume."""


@dataclass(frozen=True)
class Trim:
    springs: dict[str, SpringTrim]
    volumes: dict[str, float]
    """Absolute pressure [Pa] of each volume at the start."""
    notes: tuple[str, ...]
    """What the trim assumed or could not do (one line each)."""


def _balance_rows(d) -> np.ndarray:
    """Rows of the static balance for the carrier's freedoms: heave, then pitch (moment about y), then roll (about x)."""
    x = np.array([s.position[0] for s in d.springs.values()])
    y = np.array([s.position[1] for s in d.springs.values()])
    rows = [np.ones_like(x)]
    if d.carrier.dof in ("heave_pitch", "heave_pitch_roll"):
        rows.append(x)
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


def trim(described: Described) -> Trim:
    """The rig's trim at nominal height (module docstring); KeyedError (key in the description) for a load it cannot carry."""
    d = described.description
    pa, r, temperature = d.gas.ambient_pressure, d.gas.gas_constant, d.gas.temperature
    springs: dict[str, SpringTrim] = {}
    notes: list[str] = []
    for name, load in spring_loads(described).items():
        spring = d.springs[name]
        pressure = spring.pressure if spring.pressure is not None else pa + load / spring.aeff0
        if pressure - pa > spring.max_pressure_gauge:
            raise KeyedError(
                f"springs.{name}",
                f"cannot carry its {load:.0f} N share of the carrier at nominal height: it needs {(pressure - pa) / PSI:.1f} psi gauge, "
                f"above its {spring.max_pressure_gauge / PSI:.0f} psi rating (a larger effective area, or more springs)",
            )
        if spring.pressure is not None and not math.isclose(pressure, pa + load / spring.aeff0, rel_tol=1e-3):
            notes.append(f"springs.{name}: pressure given, {(pressure - pa) * spring.aeff0:.0f} N at nominal height against its {load:.0f} N share")
        springs[name] = SpringTrim(load, pressure, spring.volume0, pressure * spring.volume0 / (r * temperature))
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
    return Trim(springs, volumes, tuple(notes))
