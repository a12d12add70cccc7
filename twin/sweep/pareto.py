"""The Pareto front of two minimized quantities (used by the results table and the sweep plots)."""

from __future__ import annotations


def pareto_front(points: list[tuple[float, float]]) -> list[bool]:
    """Which points no other point beats in both coordinates (both minimized)."""
    flags = []
    for i, (x, y) in enumerate(points):
        dominated = any((x2 <= x and y2 <= y) and (x2 < x or y2 < y) for j, (x2, y2) in enumerate(points) if j != i)
        flags.append(not dominated)
    return flags
