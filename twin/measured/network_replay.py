"""Replay a measured record on a described network rig: each post driven by its own measured motion, each valve by its
measured voltage (or the scenario's controller), every mapped channel scored.

As :mod:`twin.measured.replay` does for the single-spring rig, per element (:mod:`twin.measured.rig_quantities`):
every post's achieved displacement ``xd_<post>`` (low-passed at :data:`~twin.measured.replay_signals.DRIVE_LOWPASS`, zero
phase, and corrected by drive iteration as :func:`twin.measured.replay.track` does for the single post) is written as ``replay_xd_<post>.csv`` and played as that post's ``[excitations.<post>]`` ride file, with the
post's velocity feed-forward at 1 and its delay at 0 (the record holds the motion as it came); open loop every
commanded valve plays its ``valve_voltage_<valve>`` (:class:`VoltagesPlayback`). The scores (``replay.json``
``metrics``) cover every channel the record and the twin share; ``frf`` holds, per spring whose ``xs_<spring>`` and
post's ``xd_<post>`` the record has, the Xs/Xd error of :func:`~twin.measured.replay_signals.frf_errors`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..control.rig_controller import Readings, RigController
from .base import record_error
from .channel_map import Measured


class VoltagesPlayback(RigController):
    """Open loop on many valves: valve ``v``'s voltage at sample ``k`` is ``voltages[v][k]`` (the last one held after the end)."""

    name = "playback"

    def __init__(self, rate: float, voltages: dict[str, np.ndarray]) -> None:
        super().__init__(rate)
        self.commands = tuple(voltages)
        self.table = np.array([np.asarray(v, dtype=np.float64) for v in voltages.values()]).reshape(len(voltages), -1)

    def update(self, t: float, readings: Readings) -> Sequence[float]:
        k = min(int(round(t * self.rate)), self.table.shape[1] - 1)
        return self.table[:, k].tolist()


def drive_quantities(loaded) -> tuple[list[str], list[str]]:
    """The quantities that drive a network rig's replay: every post's ``xd_<post>``, every commanded valve's ``valve_voltage_<valve>``."""
    from ..rig.description.gas import COMMANDED

    d = loaded.rig_description.description
    return [f"xd_{p}" for p in d.posts], [f"valve_voltage_{v}" for v, spec in d.valves.items() if spec.kind in COMMANDED]


def check_drive(measured: Measured, loaded, source: str, controller: bool) -> None:
    """RecordError naming the map's key for a post whose motion (or, open loop, a valve whose voltage) the record lacks."""
    posts, valves = drive_quantities(loaded)
    for quantity in posts:
        if f"{quantity}_m" not in measured.channels:
            raise record_error(
                source, f"channels.{quantity}", f"a replay needs every post's motion: map {quantity} (the achieved table displacement)"
            )
    if not controller:
        for quantity in valves:
            if f"{quantity}_v" not in measured.channels:
                raise record_error(
                    source,
                    f"channels.{quantity}",
                    f"an open-loop replay needs every valve's voltage: map {quantity}, or replay with the scenario's controller",
                )


def play(
    measured: Measured, base, commands: dict[str, np.ndarray], where: Path, *, controller: bool, out: Path | None, record: bool, progress
) -> Any:
    """Run ``base`` (a network rig's loaded scenario) with every post playing its command (``commands["xd_<post>_m"]`` [m],
    from :func:`twin.measured.replay.track`) and, open loop, every valve its measured voltage (module docstring); returns
    the :class:`twin.api.Run`."""
    from ..api import run_scenario
    from ..scenario import load_dict
    from .replay_signals import write_ride

    posts, valves = drive_quantities(base)
    raw = dict(base.raw)
    raw["duration"] = float(measured.t_s[-1])
    raw["settle_time"] = 0.0
    raw["excitation"] = {"type": "none"}
    raw.pop("excitations", None)
    rig = dict(raw.get("rig", {}))
    tables = dict(rig.get("posts", {}))
    excitations = {}
    for quantity in posts:
        post = quantity.removeprefix("xd_")
        ride = (where / f"replay_{quantity}.csv").resolve()
        write_ride(ride, measured.t_s, commands[f"{quantity}_m"], f"measured achieved motion of post {post} of {measured.source.get('record', '')}")
        excitations[post] = {"type": "ride_file", "path": str(ride)}
        tables[post] = {**dict(tables.get(post, {})), "velocity_feedforward": 1.0, "delay": 0.0}
    raw["excitations"], raw["rig"] = excitations, {**rig, "posts": tables}
    if not controller:
        raw["controller"] = {"type": "closed", "rate": base.scenario.controller.rate}  # what scenario.toml shows; the playback runs
    loaded = load_dict(raw, [], calibration=base.calibration, source=base.source, folder=base.base_dir)
    playback = (
        None
        if controller
        else VoltagesPlayback(loaded.scenario.controller.rate, {v.removeprefix("valve_voltage_"): measured.channels[f"{v}_v"] for v in valves})
    )
    return run_scenario(loaded, out=out, record=record, controller=playback, progress=progress)


def frf_per_spring(twin: dict[str, np.ndarray], measured: dict[str, np.ndarray], loaded, rate: float) -> dict[str, Any]:
    """Per spring whose Xs and whose post's Xd the record holds: :func:`~twin.measured.replay_signals.frf_errors` of Xs/Xd."""
    from .replay_signals import frf_errors

    posts_of = loaded.rig_description.network.posts_of
    out: dict[str, Any] = {}
    for spring, post in posts_of.items():
        xs, xd = f"xs_{spring}_m", f"xd_{post}_m"
        if xs in measured and xd in measured:
            out[spring] = frf_errors(twin, measured, rate, xd, xs)
    return out or {"bins": 0, "note": "the record has no spring's Xs with its post's Xd to compare"}
