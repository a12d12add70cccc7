"""The Pareto front of two minimized quantities (used by the results table and the sweep plots).

A sweep's fronts (:func:`clear_front`) are drawn among the variants that completed clear of the stops: a
variant that hit the bump stops or stopped on an interlock (or diverged) got its small stroke from the stops
or its numbers from a shortened run, and is never "best".
"""

from __future__ import annotations

import math
from typing import Any

STOPPED = ("interlock", "diverged")
"""Statuses of a run the rig (or the control law) ended early; their metrics cover the samples up to the stop."""


def pareto_front(points: list[tuple[float, float]]) -> list[bool]:
    """Which points no other point beats in both coordinates (both minimized)."""
    flags = []
    for i, (x, y) in enumerate(points):
        dominated = any((x2 <= x and y2 <= y) and (x2 < x or y2 < y) for j, (x2, y2) in enumerate(points) if j != i)
        flags.append(not dominated)
    return flags


def finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def hit_stops(row: dict) -> bool:
    """A completed variant that touched the bump stops."""
    return row.get("status") == "completed" and finite(row.get("bumpstop_hits")) and row["bumpstop_hits"] > 0


def clear_of_stops(row: dict) -> bool:
    """A variant that completed without touching the bump stops (a front candidate)."""
    return row.get("status") == "completed" and row.get("bumpstop_hits") == 0


def clear_front(rows: list[dict], x: str, y: str) -> list[dict]:
    """The rows on the Pareto front of metrics ``x`` and ``y`` (both minimized) among those clear of the stops with both finite."""
    candidates = [r for r in rows if clear_of_stops(r) and finite(r.get(x)) and finite(r.get(y))]
    flags = pareto_front([(r[x], r[y]) for r in candidates])
    return [r for r, on in zip(candidates, flags) if on]
