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
    """A levelling valve's state in :class:`NetworkMetricInputs`, over the samples since the most recent load change
    (``start`` [s]; 0 before the first): whether one came (``after``), whether one lay outside the dead band
    (``outside``), the time of the sample after the latest such one (``until``; ``pending`` while that sample has not
    come); and the peak |Xr| [m] of the whole run (``peak_all``) and since the first load change (``peak_loaded``)."""

    start: float = 0.0
    loaded: bool = False
    after: bool = False
    outside: bool = False
    pending: bool = False
    until: float = math.nan
    peak_all: float = -math.inf
    peak_loaded: float = -math.inf

    def load(self, time_s: float) -> None:
        """A load change at ``time_s``: what follows is judged from it."""
        self.start, self.loaded = time_s, True
        self.after = self.outside = self.pending = False
        self.until = math.nan

    def samples(self, t: np.ndarray, xr: np.ndarray, half_band: float) -> None:
        """Samples at times ``t`` [s], all at or after :attr:`start`, of the spring's stroke ``xr`` [m]."""
        if not t.size:
            return
        if self.loaded:
            self.peak_loaded = float(np.maximum(self.peak_loaded, np.max(np.abs(xr))))  # (NaN stays NaN, as in memory)
        if self.pending:  # the latest sample outside the band was the last one seen: this is the one after it
            self.pending, self.until = False, float(t[0])
        self.after = True
        outside = np.flatnonzero(np.abs(xr) > half_band)
        if outside.size:
            self.outside = True
            if outside[-1] == len(t) - 1:
                self.pending = True
            else:
                self.until = float(t[outside[-1] + 1])

    def metrics(self) -> tuple[float, float]:
        """The re-level time [s] (NaN: no sample after the last load, or still outside the band at the end) and the peak height error [m]."""
        relevel = math.nan if not self.after or self.pending else (self.until - self.start if self.outside else 0.0)
        peak = self.peak_loaded if self.loaded else self.peak_all
        return relevel, peak if math.isfinite(peak) or math.isnan(peak) else math.nan


class NetworkMetricInputs:
    """What :func:`compute_network` needs of a network run handed over in chunks, in bounded memory (module docstring).

    Beyond the kept samples: windowed sums of squares (:func:`math.fsum` of per-chunk sums), windowed peaks, whole-run
    pressure extremes (NaN once a NaN came, as over the whole channels), the comfort metrics'
    :class:`~twin.run.comfort.WeightedSums`, and per levelling valve the samples outside its dead band after the
    latest ``load_change`` event handed over and its peak height error (:class:`_Levelling`).
    """

    def __init__(self, described: Described, names, settle_time_s: float) -> None:
        self.described, self.settle = described, settle_time_s
        self.names = metric_channels(described, names)
        self.kept: dict[str, list[np.ndarray]] | None = {name: [] for name in self.names}
        self.samples = self.window = 0
        self.squares: dict[str, list[float]] = {}
        self.peaks: dict[str, float] = {}
        self.lows: dict[str, float] = {}
        self.highs: dict[str, float] = {}
        self.comfort = WeightedSums(settle_time_s)
        self.levelling = {v: _Levelling() for v, spec in described.description.valves.items() if spec.kind == "levelling"}

    def add(self, channels: dict[str, np.ndarray], events=()) -> None:
        """One chunk of the run's samples (copied where kept) and the events since the last (its load changes)."""
        t = channels["t_s"]
        loads = sorted(e.time_s for e in events if e.name == "load_change")
        d = self.described.description
        for v, state in self.levelling.items():
            xr, half_band, done = channels[f"xr_{d.valves[v].spring}_m"], 0.5 * d.valves[v].dead_band, 0
            if t.size:
                state.peak_all = float(np.maximum(state.peak_all, np.max(np.abs(xr))))
            for load in loads:  # the samples before each load change judged from the one before it
                cut = int(np.searchsorted(t, load, side="left"))
                state.samples(t[done:cut], xr[done:cut], half_band)
                state.load(load)
                done = max(done, cut)
            state.samples(t[done:], xr[done:], half_band)
        if not t.size:
            return
        self.samples += t.size
        w = t >= self.settle
        self.window += int(w.sum())
        for name in self.names:
            x = channels[name]
            if name.startswith("p_"):
                self.lows[name] = float(np.minimum(self.lows.get(name, math.inf), x.min()))  # (NaN stays NaN)
                self.highs[name] = float(np.maximum(self.highs.get(name, -math.inf), x.max()))
            elif name != "t_s" and name != "as_m_s2":
                self.squares.setdefault(name, []).append(float(np.sum(np.square(x[w]))))
                if w.any():
                    self.peaks[name] = float(np.maximum(self.peaks.get(name, 0.0), np.max(np.abs(x[w]))))
        for p in d.posts:
            error = channels[f"xd_{p}_m"][w] - channels[f"xd_cmd_{p}_m"][w]
            self.squares.setdefault(f"tracking_{p}", []).append(float(np.sum(np.square(error))))
        self.comfort.add(t, channels["as_m_s2"])
        if self.kept is not None:
            if self.samples > KEEP_SAMPLES:
                self.kept = None
            else:
                for name in self.names:
                    self.kept[name].append(channels[name].copy())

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
            relevel, peak = inputs.levelling[v].metrics()
            out.update(_air(v, relevel, peak, result.moved_kg, d.gas.gas_constant))
    for v, volume in d.volumes.items():
        if volume.is_piston:
            out[f"rms_piston_position_{v}_m"] = inputs.rms(f"piston_position_{v}_m")
            out[f"max_abs_piston_force_{v}_n"] = inputs.peaks.get(f"piston_force_{v}_n", math.nan)
    return out
