"""The sweep console's closing table: the best variant for each headline metric, among those completed clear of the stops.

A variant that hit the bump stops, stopped on an interlock or diverged is never "best" (its small stroke came
from the stops, its numbers from a shortened run); the table says how many were left out and why.
"""

from __future__ import annotations

from collections import Counter

from .labels import metric_label
from .pareto import STOPPED, clear_of_stops, finite, hit_stops

HEADLINE = ("isolation_ratio", "rms_xs_m", "max_abs_xr_m", "rms_as_wk_m_s2")
"""The metrics the table ranks by (all minimized): isolation ratio, RMS Xs, peak stroke, Wk-weighted RMS acceleration."""
COLUMNS = {"isolation_ratio": "Xs/Xd", "rms_xs_m": "RMS Xs [mm]", "max_abs_xr_m": "peak stroke [mm]", "rms_as_wk_m_s2": "Wk RMS [m/s²]"}
ROWS = {"isolation_ratio": "isolation ratio", "rms_xs_m": "RMS Xs", "max_abs_xr_m": "peak stroke", "rms_as_wk_m_s2": "Wk-weighted RMS"}


def best(rows: list[dict], metric: str) -> dict | None:
    """The row with the least ``metric`` among those clear of the stops (the first of equals); None if none has a value."""
    candidates = [r for r in rows if clear_of_stops(r) and finite(r.get(metric))]
    return min(candidates, key=lambda r: r[metric]) if candidates else None


def excluded(rows: list[dict]) -> Counter:
    """Variants with metrics left out of the ranking, by reason."""
    out: Counter[str] = Counter()
    for r in rows:
        if hit_stops(r):
            out["hit the bump stops"] += 1
        elif r.get("status") in STOPPED:
            out[str(r["status"])] += 1
    return out


def table(rows: list[dict]) -> str:
    """Best variant per headline metric, with its other headline values and its swept values as written; '' when no variant ranks."""
    winners = [(m, best(rows, m)) for m in HEADLINE]
    if not any(r is not None for _, r in winners):
        return ""
    left = excluded(rows)
    ranked = sum(1 for r in rows if clear_of_stops(r))
    note = f"; {sum(left.values())} excluded: " + ", ".join(f"{n} {why}" for why, n in sorted(left.items())) if left else ""
    words = max(len(w) for w in ROWS.values())
    lines = [f"  best variants (of {ranked} completed clear of the stops{note}):"]
    lines.append(f"  {'best in':<{words}}  {'variant':>7}" + "".join(f"  {COLUMNS[m]:>{max(7, len(COLUMNS[m]))}}" for m in HEADLINE) + "  values")
    for metric, row in winners:
        if row is None:
            lines.append(f"  {ROWS[metric]:<{words}}  {'-':>7}  (no variant has a value)")
            continue
        cells = ""
        for m in HEADLINE:
            value, width = row.get(m), max(7, len(COLUMNS[m]))
            cells += f"  {row[m] * metric_label(m).per_si:>{width}.4g}" if finite(value) else f"  {'-':>{width}}"
        lines.append(f"  {ROWS[metric]:<{words}}  {row.get('variant', '?'):>7}{cells}  {row.get('label', '')}")
    return "\n".join(lines)
