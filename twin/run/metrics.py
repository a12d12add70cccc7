"""Run metrics, expectation verdicts and the pass rule (``metrics.json``).

:data:`METRIC_NAMES` is the catalogue of metrics (what :func:`compute` returns and
a scenario's ``[[expect]]`` may bound); a name's suffix gives its SI unit
(:data:`METRIC_UNITS`).

RMS values are of the signal about zero (the nominal position), over the
samples after the scenario's settle time. ``isolation_ratio`` is
RMS(Xs) / RMS(Xd) with the achieved base motion Xd (NaN without base motion,
RMS Xd below 1 um). The ride-comfort metrics of the carrier acceleration
(``rms_as_m_s2``, the ISO 2631-1 Wk-weighted ``rms_as_wk_m_s2``, ``vdv_m_s1_75``,
``crest_factor``) are :func:`twin.run.comfort.comfort_metrics`, over the same window.
Counted at every physics step over the whole run, as the stops act from the
start: ``bumpstop_hits``, ``max_abs_xr_m``, and ``stroke_needed_m``, the stroke
the test needs: ``max_abs_xr_m`` when the stops never acted (no hit; always so
with ``physics.free_stroke``, the stops out of the way), NaN when they cut the
stroke short. The pressure extremes and ``ps_swing_pa`` (max - min of Ps) are
over the whole run too. A run that stopped before
its settle time has no such samples: those metrics are NaN (null in
``metrics.json``) and any expectation on them fails, rather than being
computed from the start-up transient.

The timing metrics (:data:`TIMING_METRICS`) are an external controller's
(:mod:`twin.control.external`) and only its runs have them: the round-trip
latency in lock-step and in real time, the deadline misses and the lateness
only in real time. Where a run has no such metric it is absent from
``metrics.json``, and an expectation on it fails (its value null).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..scenario.metric_names import TIMING_METRICS
from .comfort import WeightedSums, comfort_metrics

if TYPE_CHECKING:
    from ..scenario import Expectation
    from .simulation import RunResult

MIN_BASE_RMS = 1e-6  # m: below this RMS base motion the isolation ratio is undefined (NaN), not 0 or huge


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else math.nan


KEEP_SAMPLES = 2**18
"""Control samples (4.4 min at 1 kHz) up to which a streamed run keeps its metrics' channels in memory (seven float64:
14.7 MB) and computes them from the whole arrays, exactly as a run held in memory; beyond, from running sums."""
INPUTS = ("t_s", "xd_m", "xs_m", "xr_m", "xd_cmd_m", "valve_voltage_v", "as_m_s2")
"""The channels the windowed metrics read (``ps_pa``, ``pr_pa`` only for their extremes)."""


class MetricInputs:
    """What :func:`compute` needs of a run handed over in chunks (:data:`twin.run.simulation.Sink`), in bounded memory.

    The channels of :data:`INPUTS` are kept while the run has at most :data:`KEEP_SAMPLES` samples (its metrics
    are then bit for bit those of the run held in memory); past that they are dropped and the RMS values and the
    mean come from per-chunk sums of the windowed samples added with :func:`math.fsum` (the same to about 1e-15
    relative). The pressure extremes are exact either way.
    """

    def __init__(self, settle_time_s: float) -> None:
        self.settle = settle_time_s
        self.kept: dict[str, list[np.ndarray]] | None = {name: [] for name in INPUTS}
        self.samples = 0
        self.window = 0
        self.sums: dict[str, list[float]] = {name: [] for name in ("xd2", "xs2", "xr2", "v", "v2", "track2")}
        self.extremes: dict[str, list[float]] = {"ps_pa": [], "pr_pa": []}
        self.comfort = WeightedSums(settle_time_s)

    def add(self, channels: dict[str, np.ndarray]) -> None:
        """One chunk of the run's samples (copied where kept)."""
        t = channels["t_s"]
        if not t.size:
            return
        self.samples += t.size
        for name, found in self.extremes.items():
            found += [float(channels[name].min()), float(channels[name].max())]
        w = t >= self.settle
        xd, xs, xr = (channels[k][w] for k in ("xd_m", "xs_m", "xr_m"))
        volts = driver_volts(channels["valve_voltage_v"][w])
        self.window += int(w.sum())
        for key, x in (("xd2", xd), ("xs2", xs), ("xr2", xr), ("v2", volts), ("track2", xd - channels["xd_cmd_m"][w])):
            self.sums[key].append(float(np.sum(np.square(x))))
        self.sums["v"].append(float(np.sum(volts)))
        self.comfort.add(t, channels["as_m_s2"])
        if self.kept is not None:
            if self.samples > KEEP_SAMPLES:
                self.kept = None
            else:
                for name in INPUTS:
                    self.kept[name].append(channels[name].copy())

    def channels(self) -> dict[str, np.ndarray] | None:
        """The kept channels, whole (None past :data:`KEEP_SAMPLES`)."""
        if self.kept is None:
            return None
        return {name: np.concatenate(parts) if parts else np.empty(0) for name, parts in self.kept.items()}

    def _rms(self, key: str) -> float:
        return math.sqrt(math.fsum(self.sums[key]) / self.window) if self.window else math.nan


DRIVER_RANGE_V = (0.0, 10.0)
"""The valve driver's input range [V]: a command outside it acts as the nearer end (:class:`twin.control.base.Controller`)."""


def driver_volts(volts: np.ndarray) -> np.ndarray:
    """The voltages the valve driver acts on: the commands clipped to :data:`DRIVER_RANGE_V` (so the voltage metrics are
    finite for any finite command, 1e308 V included; the ``valve_voltage_v`` channel keeps the command as returned)."""
    return np.clip(volts, *DRIVER_RANGE_V)


def compute(result: RunResult, inputs: MetricInputs | None = None) -> dict[str, float | int]:
    """Metrics of one run (SI units, names carry the unit); ``inputs``: those of a run handed over in chunks."""
    kept = inputs.channels() if inputs is not None else None
    if inputs is not None and kept is None:
        return _from_sums(result, inputs)
    ch = result.channels if kept is None else kept
    metrics = _from_channels(result, ch)
    if inputs is not None:
        metrics.update(_extremes(inputs))
        metrics["ps_swing_pa"] = metrics["ps_max_pa"] - metrics["ps_min_pa"]
    return metrics


def _extremes(inputs: MetricInputs) -> dict[str, float]:
    out = {}
    for name in ("ps", "pr"):
        found = inputs.extremes[f"{name}_pa"]
        out[f"{name}_min_pa"] = min(found) if found else math.nan
        out[f"{name}_max_pa"] = max(found) if found else math.nan
    return out


def _from_sums(result: RunResult, inputs: MetricInputs) -> dict[str, float | int]:
    rms_xd, rms_xs = inputs._rms("xd2"), inputs._rms("xs2")
    extremes = _extremes(inputs)
    return {
        "rms_xd_m": rms_xd,
        "rms_xs_m": rms_xs,
        "rms_xr_m": inputs._rms("xr2"),
        "isolation_ratio": rms_xs / rms_xd if rms_xd >= MIN_BASE_RMS else math.nan,
        **inputs.comfort.metrics(),
        "max_abs_xr_m": float(result.max_abs_xr_m),
        "bumpstop_hits": int(result.bumpstop_hits),
        "stroke_needed_m": _stroke_needed(result),
        "ps_min_pa": extremes["ps_min_pa"],
        "ps_max_pa": extremes["ps_max_pa"],
        "ps_swing_pa": extremes["ps_max_pa"] - extremes["ps_min_pa"],
        "pr_min_pa": extremes["pr_min_pa"],
        "pr_max_pa": extremes["pr_max_pa"],
        "valve_voltage_mean_v": math.fsum(inputs.sums["v"]) / inputs.window if inputs.window else math.nan,
        "valve_voltage_rms_v": inputs._rms("v2"),
        "shaker_tracking_rms_m": inputs._rms("track2"),
        **_times(result),
        **_timing(result),
    }


def _times(result: RunResult) -> dict[str, float]:
    return {
        "sim_time_s": float(result.sim_time_s),
        "wall_time_s": float(result.wall_time_s),
        "realtime_factor": float(result.sim_time_s / result.wall_time_s) if result.wall_time_s > 0 else math.nan,
    }


def _from_channels(result: RunResult, ch) -> dict[str, float | int]:
    t = ch["t_s"]
    window = t >= result.settle_time_s  # empty when the run stopped before the settle time: those metrics are NaN
    xd, xs, xr = ch["xd_m"][window], ch["xs_m"][window], ch["xr_m"][window]
    rms_xd, rms_xs = _rms(xd), _rms(xs)
    volts = driver_volts(ch["valve_voltage_v"][window])
    # (a streamed run's kept channels have no pressures: compute() takes their extremes from MetricInputs)
    ps_min, ps_max = (float(ch["ps_pa"].min()), float(ch["ps_pa"].max())) if t.size and "ps_pa" in ch else (math.nan, math.nan)
    metrics = {
        "rms_xd_m": rms_xd,
        "rms_xs_m": rms_xs,
        "rms_xr_m": _rms(xr),
        "isolation_ratio": rms_xs / rms_xd if rms_xd >= MIN_BASE_RMS else math.nan,
        **comfort_metrics(t, ch["as_m_s2"], result.settle_time_s),
        "max_abs_xr_m": float(result.max_abs_xr_m),
        "bumpstop_hits": int(result.bumpstop_hits),
        "stroke_needed_m": _stroke_needed(result),
        "ps_min_pa": ps_min,
        "ps_max_pa": ps_max,
        "ps_swing_pa": ps_max - ps_min,
        "pr_min_pa": float(ch["pr_pa"].min()) if t.size and "pr_pa" in ch else math.nan,
        "pr_max_pa": float(ch["pr_pa"].max()) if t.size and "pr_pa" in ch else math.nan,
        "valve_voltage_mean_v": float(volts.mean()) if volts.size else math.nan,
        "valve_voltage_rms_v": _rms(volts),
        "shaker_tracking_rms_m": _rms(ch["xd_m"][window] - ch["xd_cmd_m"][window]),
        **_times(result),
    }
    metrics.update(_timing(result))
    return metrics


def _timing(result: RunResult) -> dict[str, float]:
    """The :data:`TIMING_METRICS` the run's controller measured (an external one's; none for the others)."""
    return {name: result.controller_timing[name] for name in TIMING_METRICS if name in result.controller_timing}


def _stroke_needed(result: RunResult) -> float:
    """The stroke the test needs [m]: max |Xr| of a run that never touched the stops (``--free-stroke``), else NaN."""
    return float(result.max_abs_xr_m) if result.bumpstop_hits == 0 else math.nan


def judge(metrics: dict, expectations: list[Expectation]) -> list[dict]:
    """One verdict per expectation: name, value, bound, passed."""
    out = []
    for e in expectations:
        value = metrics.get(e.metric)  # None: a metric this run has not (a timing metric without its controller)
        ok = value is not None and not (isinstance(value, float) and math.isnan(value))
        if value is not None and ok and e.min is not None:
            ok = value >= e.min
        if value is not None and ok and e.max is not None:
            ok = value <= e.max
        bound = {k: v for k, v in (("min", e.min), ("max", e.max)) if v is not None}
        out.append({"name": e.metric, "value": value, "bound": bound, "passed": bool(ok)})
    return out


def passed(status: str, verdicts: list[dict]) -> bool:
    """The pass rule: the run completed (no terminal event, not interrupted) and every expectation holds."""
    return status == "completed" and all(v["passed"] for v in verdicts)
