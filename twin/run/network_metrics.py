"""The metrics of a described network rig's run (:func:`twin.rig.description.channels.metric_names` lists them).

Over the samples after the settle time, as the single circuit's metrics (:mod:`.metrics`): RMS values of the posts'
motion and tracking, the carrier's heave, pitch and roll, each spring's stroke and the carrier above it; the ISO
2631-1 comfort metrics of the heave acceleration (:func:`.comfort.comfort_metrics`); the extremes of every gas
chamber's pressure over the whole run; bump-stop hits per spring (counted by the loop, one per excursion) and in all.
"""

from __future__ import annotations

import math

import numpy as np

from ..rig.description import Described
from ..rig.description.channels import metric_names
from .comfort import comfort_metrics
from .network import NetworkResult


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


def _levelling(valve: str, xr: np.ndarray, t: np.ndarray, half_band: float, loads: list[float], moved, gas_constant: float) -> dict[str, float]:
    """:func:`~twin.rig.description.channels.LEVELLING_METRICS` of ``valve`` from its spring's stroke ``xr`` [m] at times ``t``."""
    last = loads[-1] if loads else 0.0
    after = t >= last
    outside = np.flatnonzero(after & (np.abs(xr) > half_band))
    if not after.any():
        relevel = math.nan
    elif outside.size == 0:
        relevel = 0.0
    elif outside[-1] == len(t) - 1:
        relevel = math.nan  # still outside the band at the end
    else:
        relevel = float(t[outside[-1] + 1] - last)
    since = t >= (loads[0] if loads else 0.0)
    filled = moved[f"{valve}_fill"][0] - moved[f"{valve}_fill"][1]
    vented = moved[f"{valve}_exhaust"][0] - moved[f"{valve}_exhaust"][1]
    density = 101325.0 / (gas_constant * 273.15)
    return {
        f"relevel_time_{valve}_s": relevel,
        f"peak_height_error_{valve}_m": float(np.max(np.abs(xr[since]))) if since.any() else math.nan,
        f"air_used_{valve}_kg": filled,
        f"air_used_{valve}_nl": filled / density * 1000.0,
        f"air_vented_{valve}_kg": vented,
    }


def compute_network(described: Described, result: NetworkResult, settle_time: float) -> dict[str, float | int]:
    """Every metric of :func:`~twin.rig.description.channels.metric_names` for ``result``; NaN where undefined."""
    d, ch = described.description, result.channels
    t = ch["t_s"]
    w = t >= settle_time
    out: dict[str, float | int] = {}
    for post in d.posts:
        out[f"rms_xd_{post}_m"] = _rms(ch[f"xd_{post}_m"][w])
        out[f"shaker_tracking_rms_{post}_m"] = _rms(ch[f"xd_{post}_m"][w] - ch[f"xd_cmd_{post}_m"][w])
    out["rms_xs_m"] = _rms(ch["xs_m"][w])
    out.update(comfort_metrics(t, ch["as_m_s2"], settle_time))
    for name in ("pitch_rad", "pitch_rate_rad_s", "roll_rad", "roll_rate_rad_s"):
        if name in ch:
            out[f"rms_{name}"] = _rms(ch[name][w])
    for s in d.springs:
        out[f"rms_xs_{s}_m"] = _rms(ch[f"xs_{s}_m"][w])
        out[f"rms_xr_{s}_m"] = _rms(ch[f"xr_{s}_m"][w])
        out[f"max_abs_xr_{s}_m"] = result.max_abs_xr_m[s]
        out[f"bumpstop_hits_{s}"] = result.hits[s]
    for c, kind in described.network.chambers.items():
        if kind in ("springs", "volumes"):
            p = ch[f"p_{c}_pa"]
            out[f"p_min_{c}_pa"] = float(p.min()) if p.size else math.nan
            out[f"p_max_{c}_pa"] = float(p.max()) if p.size else math.nan
    loads = [e.time_s for e in result.events if e.name == "load_change"]
    for v, spec in d.valves.items():
        if spec.kind == "levelling":
            out.update(_levelling(v, ch[f"xr_{spec.spring}_m"], t, 0.5 * spec.dead_band, loads, result.moved_kg, d.gas.gas_constant))
    for v, volume in d.volumes.items():
        if volume.is_piston:
            work, energy = result.piston_work_j[v]
            out[f"piston_energy_{v}_j"], out[f"piston_work_{v}_j"] = energy, work
            out[f"rms_piston_position_{v}_m"] = _rms(ch[f"piston_position_{v}_m"][w])
            force = ch[f"piston_force_{v}_n"][w]
            out[f"max_abs_piston_force_{v}_n"] = float(np.max(np.abs(force))) if force.size else math.nan
    out["bumpstop_hits"] = sum(result.hits.values())
    out["max_abs_xr_m"] = max(result.max_abs_xr_m.values())
    out["sim_time_s"] = result.sim_time_s
    out["wall_time_s"] = result.wall_time_s
    out["realtime_factor"] = result.sim_time_s / result.wall_time_s if result.wall_time_s > 0 else math.nan
    return {name: out[name] for name in metric_names(described)}
