"""The catalogue of run metrics: their names in the order of ``metrics.json`` and their SI units.

A leaf (no NumPy, nothing of the simulation) so the scenario loader can check an ``[[expect]]`` and a tolerance
table against it without loading what computes the metrics (:mod:`twin.run.metrics`).
"""

from __future__ import annotations

TIMING_METRICS = {
    "deadline_misses": "real time: control samples whose answer missed its deadline (the next sample's due time) and were held",
    "latency_p50_s": "median round trip of the answers applied, request sent to reply received [s]",
    "latency_p99_s": "99th percentile of that round trip [s]",
    "max_lateness_s": "real time: the most a request left after its due time t0 + k / rate (the twin behind the wall clock) [s]",
    "realtime_priority": "real time: the SCHED_FIFO priority the twin's pacing thread ran at (0: normal scheduling, not asked for or not granted)",
}
"""The external controller's timing metrics and what they measure (absent from every other controller's run)."""

METRIC_NAMES = (
    "rms_xd_m",
    "rms_xs_m",
    "rms_xr_m",
    "isolation_ratio",
    "rms_as_m_s2",
    "rms_as_wk_m_s2",
    "vdv_m_s1_75",
    "crest_factor",
    "max_abs_xr_m",
    "bumpstop_hits",
    "stroke_needed_m",
    "ps_min_pa",
    "ps_max_pa",
    "ps_swing_pa",
    "pr_min_pa",
    "pr_max_pa",
    "valve_voltage_mean_v",
    "valve_voltage_rms_v",
    "shaker_tracking_rms_m",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    *TIMING_METRICS,
)
"""Every metric of a run, in the order of ``metrics.json`` (the :data:`TIMING_METRICS` only where they apply)."""


METRIC_UNITS = {"_rad_s": "rad/s", "_rad": "rad", "_m_s2": "m/s^2", "_m_s1_75": "m/s^1.75", "_m": "m", "_pa": "Pa", "_v": "V", "_s": "s"}
"""SI unit of a metric by its name's suffix (no suffix: a count or a ratio)."""


def metric_unit(name: str) -> str:
    """SI unit of the metric ``name`` (``"1"`` for counts and ratios); pressures are absolute."""
    return next((unit for suffix, unit in METRIC_UNITS.items() if name.endswith(suffix)), "1")
