"""Datasheet air springs: force against height at several gauge pressures and volume against height, from a CSV.

The file, as manufacturers publish the numbers (Firestone's design guide, a MotionView AirSpring property file):
lines starting with ``#`` are comments; the header names each column with its unit in brackets,

``height [in], force at 40 psi [lbf], force at 60 psi [lbf], force at 80 psi [lbf], volume [in^3]``

one ``height`` column, one or more ``force at <gauge pressure>`` columns, one ``volume`` column (the internal
volume at that height); any units the scenario files take. The twin derives the effective area at each height as
the least-squares ratio of force to gauge pressure over the pressure columns, ``Aeff = sum(F p) / sum(p^2)``, and
interpolates area and volume against the stroke ``Xr = height - nominal_height`` with Akima splines (smooth, no
overshoot: no kinks that make noise in the force), sampled on a uniform grid that the compiled step evaluates by
cubic Hermite interpolation (value and slope at each node, so the force is continuous with a continuous slope).

Checks, each one line naming the file and the row: heights strictly increasing, forces positive and each column's
area within 10 % of the fitted one (a pressure column that does not fit the others), volume increasing with height
(a bag grows as it extends), the table covering the stroke (``nominal_height +- stroke``).
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...util.schema import KeyedError
from ...util.units import UnitError, to_si

NODES = 257
"""Grid nodes over the table's span of stroke (the Hermite interpolation between them)."""
MIN_ROWS = 5
_HEADER = re.compile(r"^\s*(height|volume|force at (?P<pressure>[^\[]+?))\s*\[(?P<unit>[^\]]+)\]\s*$", re.IGNORECASE)


@dataclass(frozen=True)
class SpringTable:
    """A datasheet spring on a uniform grid of stroke: ``x0`` [m] the first node's stroke, ``dx`` [m] the spacing,
    ``nodes`` (NODES, 4): effective area [m^2], its slope dA/dXr [m], volume [m^3], its slope dV/dXr [m^2] at each node."""

    path: Path
    x0: float
    dx: float
    nodes: np.ndarray
    heights: np.ndarray
    """The table's rows: height [m], effective area [m^2], volume [m^3] (for ``twin rig show`` and the checks)."""
    areas: np.ndarray
    volumes: np.ndarray

    def at(self, xr: float) -> tuple[float, float, float, float]:
        """``(area, dA/dXr, volume, dV/dXr)`` at stroke ``xr`` [m] (the compiled step's interpolation)."""
        from ..pneumatics.network import table_point

        return table_point(self.nodes, self.x0, 1.0 / self.dx, xr)


def _factor(unit: str, si: str, where: str) -> float:
    try:
        return to_si(f"1 {unit}", si)
    except UnitError as err:
        raise KeyedError(where, f"expected a unit of {si} in the header, got [{unit}]: {err}") from None


def read_table(path: Path, nominal_height: float, stroke: float, key: str) -> SpringTable:
    """The checked :class:`SpringTable` of CSV ``path`` (module docstring); KeyedError on ``key`` (the spring's ``table``) naming the row."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise KeyedError(key, f"expected a readable CSV table, {path}: {getattr(err, 'strerror', None) or err}") from None
    rows = [row for row in csv.reader(line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#"))]
    if not rows:
        raise KeyedError(key, f"{path}: expected a header (height [unit], force at <pressure> [unit], ..., volume [unit]) and rows")
    header, body = rows[0], rows[1:]
    height_col = volume_col = None
    forces: list[tuple[int, float, float]] = []  # (column, gauge pressure [Pa], force factor)
    for i, cell in enumerate(header):
        match = _HEADER.match(cell)
        if match is None:
            raise KeyedError(
                key, f"{path}: header column {i + 1} {cell.strip()!r}: expected 'height [unit]', 'force at <pressure> [unit]' or 'volume [unit]'"
            )
        name = match.group(1).lower()
        if name == "height":
            height_col, height_factor = i, _factor(match["unit"], "m", key)
        elif name == "volume":
            volume_col, volume_factor = i, _factor(match["unit"], "m**3", key)
        else:
            try:
                pressure = to_si(match["pressure"].strip(), "Pa")
            except UnitError as err:
                raise KeyedError(key, f"{path}: header column {i + 1}: expected a gauge pressure with its unit ('40 psi'): {err}") from None
            if pressure <= 0:
                raise KeyedError(key, f"{path}: header column {i + 1}: expected a gauge pressure above 0, got {pressure:g} Pa")
            forces.append((i, pressure, _factor(match["unit"], "N", key)))
    if height_col is None or volume_col is None or not forces:
        raise KeyedError(key, f"{path}: expected a 'height', a 'volume' and at least one 'force at <pressure>' column")
    if len(body) < MIN_ROWS:
        raise KeyedError(key, f"{path}: expected at least {MIN_ROWS} rows of heights, got {len(body)}")
    data = np.empty((len(body), len(header)))
    for r, row in enumerate(body):
        if len(row) != len(header):
            raise KeyedError(key, f"{path}: row {r + 1}: expected {len(header)} values, got {len(row)}")
        try:
            data[r] = [float(v) for v in row]
        except ValueError:
            raise KeyedError(key, f"{path}: row {r + 1}: expected numbers, got {', '.join(row)}") from None
    if not np.all(np.isfinite(data)):
        raise KeyedError(key, f"{path}: row {int(np.flatnonzero(~np.isfinite(data).all(axis=1))[0]) + 1}: expected finite numbers")
    heights, volumes = data[:, height_col] * height_factor, data[:, volume_col] * volume_factor
    for r in range(1, len(heights)):
        if heights[r] <= heights[r - 1]:
            raise KeyedError(key, f"{path}: row {r + 1}: expected heights increasing, {heights[r] * 1e3:g} mm after {heights[r - 1] * 1e3:g} mm")
        if volumes[r] <= volumes[r - 1]:
            raise KeyedError(key, f"{path}: row {r + 1}: expected the volume to grow with the height (a bag grows as it extends)")
    force = np.column_stack([data[:, c] * f for c, _, f in forces])
    gauge = np.array([p for _, p, _ in forces])
    if np.any(force <= 0):
        raise KeyedError(key, f"{path}: row {int(np.flatnonzero((force <= 0).any(axis=1))[0]) + 1}: expected positive forces")
    areas = force @ gauge / (gauge @ gauge)
    spread = np.abs(force / gauge - areas[:, None]) / areas[:, None]
    if spread.max() > 0.1:
        worst_row, worst_col = (int(i) for i in np.unravel_index(int(np.argmax(spread)), spread.shape))
        raise KeyedError(
            key,
            f"{path}: row {worst_row + 1}, force at {gauge[worst_col]:g} Pa: its area is {spread[worst_row, worst_col]:.0%} off the other "
            "pressures' (expected within 10 %)",
        )
    low, high = nominal_height - stroke, nominal_height + stroke
    if heights[0] > low + 1e-9 or heights[-1] < high - 1e-9:
        raise KeyedError(
            key,
            f"{path}: covers heights {heights[0] * 1e3:g}-{heights[-1] * 1e3:g} mm, the stroke needs {low * 1e3:g}-{high * 1e3:g} mm "
            "(nominal_height +- stroke)",
        )
    from scipy.interpolate import Akima1DInterpolator

    x = heights - nominal_height
    area, volume = Akima1DInterpolator(x, areas), Akima1DInterpolator(x, volumes)
    grid = np.linspace(x[0], x[-1], NODES)
    nodes = np.column_stack([area(grid), area(grid, 1), volume(grid), volume(grid, 1)])
    return SpringTable(path, float(grid[0]), float(grid[1] - grid[0]), nodes, heights, areas, volumes)
