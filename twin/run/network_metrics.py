"""The metrics of a described network rig's run (:func:`twin.rig.description.channels.metric_names` lists them).

Over the samples after the settle time, as the single circuit's metrics (:mod:`.metrics`): RMS values of the posts'
motion and tracking, the carrier's heave, pitch and roll, each spring's stroke and the carrier above it; the ISO
2631-1 comfort metrics of the heave acceleration (:func:`.comfort.comfort_metrics`); the extremes of every gas
chamber's pressure over the whole run; bump-stop hits per spring (counted by the loop, one per excursion) and in all.

A run handed over in chunks (:meth:`twin.run.network.NetworkRun.run` with a sink) gathers its metrics' inputs in
:class:`NetworkMetricInputs`, in bounded memory, as the single circuit's :class:`twin.run.metrics.MetricInputs` does:
the channels the metrics read kept while the run has at most :data:`~twin.run.metrics.KEEP_SAMPLES` samples (the
metrics then bit for bit those of the run held in memory), running sums, extremes and the levelling state beyond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..rig.description import Described
from ..rig.description.channels import metric_names
from .comfort import WeightedSums, comfort_metrics
from .metrics import KEEP_SAMPLES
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
    return _air(valve, relevel, float(np.max(np.abs(xr[since]))) if since.any() else math.nan, moved, gas_constant)


def _air(valve: str, relevel: float, peak: float, moved, gas_constant: float) -> dict[str, float]:
    """The levelling metrics of ``valve``: its re-level time [s] and peak height error [m], and the air it moved."""
    filled = moved[f"{valve}_fill"][0] - moved[f"{valve}_fill"][1]
    vented = moved[f"{valve}_exhaust"][0] - moved[f"{valve}_exhaust"][1]
    density = 101325.0 / (gas_constant * 273.15)
    return {
        f"relevel_time_{valve}_s": relevel,
        f"peak_height_error_{valve}_m": peak,
        f"air_used_{valve}_kg": filled,
        f"air_used_{valve}_nl": filled / density * 1000.0,
        f"air_vented_{valve}_kg": vented,
    }


def metric_channels(described: Described, names) -> list[str]:
    """The channels of ``names`` (a run's) that :func:`compute_network` reads."""
    d = described.description
    wanted = {"t_s", "xs_m", "as_m_s2", "pitch_rad", "pitch_rate_rad_s", "roll_rad", "roll_rate_rad_s"}
    wanted |= {f"{k}_{p}_m" for p in d.posts for k in ("xd", "xd_cmd")} | {f"{k}_{s}_m" for s in d.springs for k in ("xs", "xr")}
    wanted |= {f"p_{c}_pa" for c, kind in described.network.chambers.items() if kind in ("springs", "volumes")}
    wanted |= {f"piston_{k}_{v}_{u}" for v in d.volumes for k, u in (("position", "m"), ("force", "n"))}
    return [name for name in names if name in wanted]


@dataclass
class _Levelling:
    """A levelling valve's state in :class:`NetworkMetricInputs`: whether a sample came after the last load, whether one
    after it lay outside the dead band, the time of the sample after the latest such one (``until``; ``pending`` while
    that sample has not come), the peak |Xr| since the first load [m]."""

    after: bool = False
    outside: bool = False
    pending: bool = False
    until: float = math.nan
    peak: float = math.nan


class NetworkMetricInputs:
    """What :func:`compute_network` needs of a network run handed over in chunks, in bounded memory (module docstring).

    ``loads``: the times [s] of the run's load changes (its ``[[events]]``), for the levelling metrics. Beyond the kept
    samples: windowed sums of squares (:func:`math.fsum` of per-chunk sums), windowed peaks, whole-run pressure extremes,
    the comfort metrics' :class:`~twin.run.comfort.WeightedSums`, and per levelling valve the last sample outside its
    dead band after the last load and the peak height error since the first.
    """

    def __init__(self, described: Described, names, settle_time_s: float, loads: list[float]) -> None:
        self.described, self.settle, self.loads = described, settle_time_s, sorted(loads)
        self.names = metric_channels(described, names)
        self.kept: dict[str, list[np.ndarray]] | None = {name: [] for name in self.names}
        self.samples = self.window = 0
        self.squares: dict[str, list[float]] = {}
        self.peaks: dict[str, float] = {}
        self.lows: dict[str, float] = {}
        self.highs: dict[str, float] = {}
        self.comfort = WeightedSums(settle_time_s)
        self.levelling: dict[str, _Levelling] = {}

    def add(self, channels: dict[str, np.ndarray]) -> None:
        """One chunk of the run's samples (copied where kept)."""
        t = channels["t_s"]
        if not t.size:
            return
        self.samples += t.size
        d, w = self.described.description, t >= self.settle
        self.window += int(w.sum())
        for name in self.names:
            x = channels[name]
            if name.startswith("p_"):
                self.lows[name] = min(self.lows.get(name, math.inf), float(x.min()))
                self.highs[name] = max(self.highs.get(name, -math.inf), float(x.max()))
            elif name != "t_s" and name != "as_m_s2":
                self.squares.setdefault(name, []).append(float(np.sum(np.square(x[w]))))
                if w.any():
                    self.peaks[name] = max(self.peaks.get(name, 0.0), float(np.max(np.abs(x[w]))))
        for p in d.posts:
            error = channels[f"xd_{p}_m"][w] - channels[f"xd_cmd_{p}_m"][w]
            self.squares.setdefault(f"tracking_{p}", []).append(float(np.sum(np.square(error))))
        self.comfort.add(t, channels["as_m_s2"])
        for v, spec in d.valves.items():
            if spec.kind == "levelling":
                self._levelling(v, t, channels[f"xr_{spec.spring}_m"], 0.5 * spec.dead_band)
        if self.kept is not None:
            if self.samples > KEEP_SAMPLES:
                self.kept = None
            else:
                for name in self.names:
                    self.kept[name].append(channels[name].copy())

    def _levelling(self, valve: str, t: np.ndarray, xr: np.ndarray, half_band: float) -> None:
        state = self.levelling.setdefault(valve, _Levelling())
        last, first = (self.loads[-1], self.loads[0]) if self.loads else (0.0, 0.0)
        if state.pending:  # the last chunk ended outside the band: this chunk's first sample is the one after it
            state.pending, state.until = False, float(t[0])
        after = t >= last
        state.after = state.after or bool(after.any())
        outside = np.flatnonzero(after & (np.abs(xr) > half_band))
        if outside.size:
            state.outside = True
            if outside[-1] == len(t) - 1:
                state.pending = True
            else:
                state.until = float(t[outside[-1] + 1])
        since = t >= first
        if since.any():
            state.peak = max(state.peak, float(np.max(np.abs(xr[since])))) if math.isfinite(state.peak) else float(np.max(np.abs(xr[since])))

    def channels(self) -> dict[str, np.ndarray] | None:
        """The kept channels, whole (None past :data:`~twin.run.metrics.KEEP_SAMPLES`)."""
        if self.kept is None:
            return None
        return {name: np.concatenate(parts) if parts else np.empty(0) for name, parts in self.kept.items()}

    def rms(self, key: str) -> float:
        return math.sqrt(math.fsum(self.squares.get(key, [])) / self.window) if self.window else math.nan


def compute_network(
    described: Described, result: NetworkResult, settle_time: float, inputs: NetworkMetricInputs | None = None
) -> dict[str, float | int]:
    """Every metric of :func:`~twin.rig.description.channels.metric_names` for ``result``; NaN where undefined.
    ``inputs``: those of a run handed over in chunks (``result.channels`` then empty)."""
    kept = inputs.channels() if inputs is not None else None
    if inputs is not None and kept is None:
        out = _from_sums(described, result, inputs)
    else:
        out = _from_channels(described, result, settle_time, result.channels if kept is None else kept)
    d = described.description
    for s in d.springs:
        out[f"max_abs_xr_{s}_m"] = result.max_abs_xr_m[s]
        out[f"bumpstop_hits_{s}"] = result.hits[s]
    for v, volume in d.volumes.items():
        if volume.is_piston:
            work, energy = result.piston_work_j[v]
            out[f"piston_energy_{v}_j"], out[f"piston_work_{v}_j"] = energy, work
    out["bumpstop_hits"] = sum(result.hits.values())
    out["max_abs_xr_m"] = max(result.max_abs_xr_m.values())
    out["sim_time_s"] = result.sim_time_s
    out["wall_time_s"] = result.wall_time_s
    out["realtime_factor"] = result.sim_time_s / result.wall_time_s if result.wall_time_s > 0 else math.nan
    return {name: out[name] for name in metric_names(described)}


def _from_channels(described: Described, result: NetworkResult, settle_time: float, ch) -> dict[str, float | int]:
    """The metrics read off the channels ``ch`` (whole)."""
    d = described.description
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
            out[f"rms_piston_position_{v}_m"] = _rms(ch[f"piston_position_{v}_m"][w])
            force = ch[f"piston_force_{v}_n"][w]
            out[f"max_abs_piston_force_{v}_n"] = float(np.max(np.abs(force))) if force.size else math.nan
    return out


def _from_sums(described: Described, result: NetworkResult, inputs: NetworkMetricInputs) -> dict[str, float | int]:
    """The metrics of a run past the kept samples, from ``inputs``' sums, extremes and levelling state."""
    d = described.description
    out: dict[str, float | int] = {}
    for post in d.posts:
        out[f"rms_xd_{post}_m"] = inputs.rms(f"xd_{post}_m")
        out[f"shaker_tracking_rms_{post}_m"] = inputs.rms(f"tracking_{post}")
    out["rms_xs_m"] = inputs.rms("xs_m")
    out.update(inputs.comfort.metrics())
    for name in ("pitch_rad", "pitch_rate_rad_s", "roll_rad", "roll_rate_rad_s"):
        if name in inputs.names:
            out[f"rms_{name}"] = inputs.rms(name)
    for s in d.springs:
        out[f"rms_xs_{s}_m"] = inputs.rms(f"xs_{s}_m")
        out[f"rms_xr_{s}_m"] = inputs.rms(f"xr_{s}_m")
    for c, kind in described.network.chambers.items():
        if kind in ("springs", "volumes"):
            out[f"p_min_{c}_pa"] = inputs.lows.get(f"p_{c}_pa", math.nan)
            out[f"p_max_{c}_pa"] = inputs.highs.get(f"p_{c}_pa", math.nan)
    for v, spec in d.valves.items():
        if spec.kind == "levelling":
            state = inputs.levelling.get(v, _Levelling())
            last = inputs.loads[-1] if inputs.loads else 0.0
            if not state.after or state.pending:  # no sample after the last load, or still outside the band at the end
                relevel = math.nan
            else:
                relevel = state.until - last if state.outside else 0.0
            out.update(_air(v, relevel, state.peak, result.moved_kg, d.gas.gas_constant))
    for v, volume in d.volumes.items():
        if volume.is_piston:
            out[f"rms_piston_position_{v}_m"] = inputs.rms(f"piston_position_{v}_m")
            out[f"max_abs_piston_force_{v}_n"] = inputs.peaks.get(f"piston_force_{v}_n", math.nan)
    return out
