"""The default job beside the passive valves: why its isolation ratio above 1 is the thesis's result, not a fault.

The default scenario (Table 7.3 case 2, Eq. 6.27: 0.25 in at 11 rad/s + 0.15 in at 12 + 0.1 in at 13, under the
hybrid controller with mapping 2) sits on the rig's resonance, where every valve setting amplifies the base. The
thesis compared its closed loop with the closed valve only (Fig. 7.24). :func:`run_default_job` runs the same
job with the valve closed, fully open (fixed 9 V) and under the hybrid controller, on that excitation and on an
ISO 8608 class C road at 20 m/s, so the report can say, measured each run, what the ratio is compared with.
Nothing here is judged: it is context for the reader, not a target (:mod:`.targets`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ..batch import Failed
from .common import base_raw, parallel_map, simulate, stopped_by
from .sysid import rig_dict, rig_overrides

CONTROLLERS: dict[str, dict[str, Any]] = {
    "closed": {"type": "closed"},
    "fixed 9 V": {"type": "fixed", "voltage": 9.0},
    "hybrid": {"type": "hybrid", "mapping": 2, "rate": 1000.0},
}
"""The controllers compared, as ``twin compare ... --controllers closed,fixed:9V,hybrid`` runs them on the default job."""

EXCITATIONS: dict[str, dict[str, Any]] = {
    "Table 7.3 case 2 (the default job)": {"type": "sum_of_sines", "table": "7.3", "row": 2, "ramp_time": 2.0},
    "ISO 8608 class C road, 20 m/s": {"type": "iso8608", "road_class": "C", "speed": 20.0},
}
DURATION, QUICK_DURATION, SETTLE = 60.0, 15.0, 5.0  # s: the default scenario's duration and settle time; --quick runs 15 s
COMMAND = "twin compare scenarios/default.toml --controllers closed,fixed:9V,hybrid"


@dataclass(frozen=True)
class JobCase:
    excitation: str
    controller: str
    duration: float
    rig: tuple = ()


def run_case(case: JobCase) -> dict[str, Any]:
    """One run of the default job (the default scenario's physics, seed and settle time) with ``case``'s excitation and controller."""
    raw = base_raw("physical", case.duration, dict(CONTROLLERS[case.controller]), rig_dict(case.rig))
    raw["settle_time"] = SETTLE
    raw["excitation"] = dict(EXCITATIONS[case.excitation])
    run = simulate(raw, keep=("t_s",))
    m = run.metrics
    return {
        "excitation": case.excitation,
        "controller": case.controller,
        "duration_s": case.duration,
        "status": run.status,
        "stopped_by": stopped_by(run),
        "rms_xs_mm": m["rms_xs_m"] * 1e3,
        "isolation_ratio": m["isolation_ratio"],
        "bumpstop_hits": m["bumpstop_hits"],
        "rms_as_wk_m_s2": m["rms_as_wk_m_s2"],
        "vdv_m_s1_75": m["vdv_m_s1_75"],
    }


def run_default_job(
    rig: dict | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    quick: bool = False,
    controllers: Sequence[str] = tuple(CONTROLLERS),
) -> list[dict[str, Any]]:
    """Every excitation of :data:`EXCITATIONS` x each of ``controllers`` (keys of :data:`CONTROLLERS`; the ``physical``
    model), as rows; a run that raised is a row with status ``error`` and the error in ``stopped_by``."""
    duration = QUICK_DURATION if quick else DURATION
    cases = [JobCase(e, c, duration, rig_overrides(rig)) for e in EXCITATIONS for c in controllers]
    results = parallel_map(run_case, cases, workers, "default job", progress)
    return [
        r
        if not isinstance(r, Failed)
        else {"excitation": c.excitation, "controller": c.controller, "duration_s": c.duration, "status": "error", "stopped_by": r.error}
        for c, r in zip(cases, results)
    ]


def summary(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Per excitation, one sentence read off ``rows``: the lowest RMS Xs and where the hybrid stands against the closed valve."""
    lines = []
    for excitation in dict.fromkeys(r["excitation"] for r in rows):
        got = {r["controller"]: r for r in rows if r["excitation"] == excitation and math.isfinite(r.get("rms_xs_mm", math.nan))}
        missing = [c for c in CONTROLLERS if c not in got]
        if missing:
            lines.append(f"* {excitation}: no result for {', '.join(missing)} (see the table).")
            continue
        best = min(got.values(), key=lambda r: r["rms_xs_mm"])
        closed, hybrid = got["closed"], got["hybrid"]
        verb = "beats" if hybrid["rms_xs_mm"] < closed["rms_xs_mm"] else "does not beat"
        lines.append(
            f"* {excitation}: the lowest RMS Xs is {best['controller']}'s ({best['rms_xs_mm']:.3g} mm, Wk-weighted "
            f"{best['rms_as_wk_m_s2']:.3g} m/s²); the hybrid {verb} the closed valve, the thesis's comparison "
            f"({hybrid['rms_xs_mm']:.3g} against {closed['rms_xs_mm']:.3g} mm, {hybrid['bumpstop_hits']} bump-stop hits against "
            f"{closed['bumpstop_hits']})."
        )
    return lines
