"""Replay a measured record on the twin (open loop, as thesis §4.3 compares its model) and score the twin against it.

:func:`replay` maps the record (:mod:`twin.measured.channel_map`) onto the scenario's control grid, then runs the
scenario through :func:`twin.run_scenario` with

* the measured *achieved* base motion ``xd``, low-passed at 40 Hz (zero phase: :func:`drive`, the transducer's noise
  is not motion), as the shaker's command, written beside the run as ``replay_xd.csv`` and played by a ``ride_file`` excitation, with the shaker's velocity feed-forward set to 1 so that its position
  loop tracks the command without the lag of a pure position loop, then corrected by :data:`DRIVE_PASSES` pass of
  drive iteration (:func:`track`: the command plus what the achieved motion missed), because the servo's finite
  stiffness still gives way to the table's inertia and the spring's force by micrometres, and on a fit those
  micrometres are not noise but a bias (``replay.json`` ``drive`` reports the tracking error before and after);
* the measured valve voltage played sample by sample (:class:`VoltagePlayback`, open loop), or with
  ``controller=True`` the scenario's own controller (a closed-loop comparison).

It writes the run folder (:func:`twin.run_scenario`'s files), ``measured.csv`` (the mapped record on the run's
grid), ``replay.json`` (per channel: NRMSE, max error, correlation, RMS ratio, ISO/TS 18571 rating; for Xs/Xd the FRF magnitude and
phase error over the band where the measured coherence is at least 0.9, :func:`frf_errors`; the record's provenance) and
``replay.png`` (measured dashed over the twin, the error under each channel, Xs/Xd against frequency: :mod:`twin.measured.replay_plot`); with ``record=True`` also the run's recordings and the overlay
recordings ``replay.rrd`` and ``replay.mcap`` (the twin's and the measured series side by side: :mod:`twin.measured.overlay`).

Metrics, per channel the record and the twin share, over the whole replay: ``nrmse`` = RMS(twin - measured) /
(max - min of measured); ``max_error`` [SI] = max |twin - measured|; ``correlation`` = Pearson's r; ``rms_ratio``
= RMS(twin - its mean) / RMS(measured - its mean); ``iso18571`` the ISO/TS 18571 objective rating of the twin
against the record (:mod:`twin.files.baseline.iso18571`: corridor, phase, magnitude, slope, overall, grade). The twin's carrier acceleration ``as_m_s2`` is its own channel
(MuJoCo's acceleration of the carrier joint, what an accelerometer on the carrier reads, gravity excluded).
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..control.base import Controller
from ..scenario import LoadedScenario
from .base import record_error
from .channel_map import ChannelMap, Measured
from .replay_signals import drive, frf_errors, write_ride

if TYPE_CHECKING:
    from ..rig.params import Calibration

DEFAULT_SCENARIO: dict[str, Any] = {
    "name": "replay",
    "duration": 1.0,  # the record's, and its base motion, replace these two
    "excitation": {"type": "none"},
    "settle_time": 0.0,
    "physics": {"rate": "2 kHz", "model": "physical"},
    "controller": {"type": "closed", "rate": "1 kHz"},
}
"""The scenario a replay runs when none is given (the default rig, physics and control rates)."""

COMPARED = ("xd_m", "xs_m", "xr_m", "ps_pa", "pr_pa", "valve_voltage_v", "as_m_s2")
RIDE_NAME = "replay_xd.csv"
MEASURED_NAME = "measured.csv"
REPLAY_NAME = "replay.json"
PLOT_NAME = "replay.png"


class VoltagePlayback(Controller):
    """Open loop: the valve voltage of sample ``k`` is ``voltages[k]`` (the last one held after the end)."""

    name = "playback"

    def __init__(self, rate: float, voltages: np.ndarray) -> None:
        super().__init__(rate)
        self.voltages = np.asarray(voltages, dtype=np.float64)

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        k = min(int(round(t * self.rate)), self.voltages.size - 1)
        return float(self.voltages[k])


@dataclass
class Replay:
    """A finished replay: the twin's run, the measured channels on its grid, and the scores (``replay.json``)."""

    run: Any  # twin.api.Run
    measured: Measured
    scores: dict[str, dict[str, Any]]
    document: dict[str, Any]
    folder: Path | None


DRIVE_PASSES = 1
"""Passes of drive iteration :func:`track` makes by default. The shaker's servo gives way to the load by (inertia +
spring force) / its stiffness (2.5e7 N/m): on a 3 s swept sine at 0.3 in the achieved base motion misses the measured
one by 10 um RMS, and a one-parameter fit of the bag damping on noise-free synthetic records came out 0.8 % high, 0.7
of its standard error with the records' noise (``tests/test_fit.py``). One pass leaves 0.5 um and 0.1 %; it costs one
more run per replay (a fit makes it once per record, at the start values)."""

BIAS_DOMINATES = 0.7
"""A channel's mean error is said to dominate its error when it is at least this share of the RMS error."""
MAX_LAG_S = 0.5
"""The time shifts :func:`lag` looks for, either way [s]."""


def scores(twin: dict[str, np.ndarray], measured: dict[str, np.ndarray], rate: float, names: Sequence[str] = COMPARED) -> dict[str, dict[str, Any]]:
    """Per channel of ``names`` both hold: ``nrmse``, ``rms_error`` and ``max_error`` [SI], ``bias`` (the mean error,
    twin minus measured [SI]) and ``bias_share`` (|bias| / RMS error: near 1, an offset explains the error),
    ``correlation``, ``r2`` (1 - SS_err / SS_measured), ``rms_ratio``, ``lag_s`` (:func:`lag`), ``constant`` (the
    measured channel does not vary: NRMSE, r, R² and the rating are then undefined, ``None``, and the RMS error says it
    all) and the ISO/TS 18571 rating (see the module's description)."""
    out = {}
    n = min(twin["t_s"].size, measured["t_s"].size)
    for name in names:
        if name not in measured or name not in twin:
            continue
        a, b = twin[name][:n], measured[name][:n]
        error = a - b
        span = float(np.ptp(b)) if b.size else 0.0
        ac_a, ac_b = a - a.mean(), b - b.mean()
        rms_b = float(np.sqrt(np.mean(ac_b**2)))
        rms_error = float(np.sqrt(np.mean(error**2)))
        bias = float(np.mean(error))
        constant = not span > 0
        out[name] = {
            "nrmse": rms_error / span if not constant else None,
            "rms_error": rms_error,
            "max_error": float(np.max(np.abs(error))),
            "bias": bias,
            "bias_share": abs(bias) / rms_error if rms_error > 0 else 0.0,
            "correlation": float(np.corrcoef(a, b)[0, 1]) if np.std(a) > 0 and np.std(b) > 0 else None,
            "r2": 1.0 - float(np.sum(error**2)) / float(np.sum(ac_b**2)) if not constant else None,
            "rms_ratio": float(np.sqrt(np.mean(ac_a**2)) / rms_b) if rms_b > 0 else None,
            "lag_s": lag(a, b, rate) if not constant and np.std(a) > 0 else None,
            "constant": constant,
            "iso18571": _rating(b, a, 1.0 / rate) if not constant else None,
        }
    return out


def lag(twin: np.ndarray, measured: np.ndarray, rate: float) -> float:
    """How late the measured channel runs behind the twin's [s] (negative: early): the peak of their cross-correlation
    within :data:`MAX_LAG_S`, refined between samples by a parabola through the peak and its neighbours."""
    a, b = twin - twin.mean(), measured - measured.mean()
    size = 1 << int(2 * a.size - 1).bit_length()
    corr = np.fft.irfft(np.fft.rfft(b, size) * np.conj(np.fft.rfft(a, size)), size)  # corr[L] = sum b[n + L] a[n]
    most = min(int(MAX_LAG_S * rate), a.size - 1)
    values = np.concatenate([corr[size - most :], corr[: most + 1]])  # lags -most .. most
    k = int(np.argmax(values))
    shift = float(k - most)
    if 0 < k < values.size - 1:
        left, peak, right = values[k - 1], values[k], values[k + 1]
        curvature = left - 2.0 * peak + right
        if curvature < 0:
            shift += 0.5 * (left - right) / curvature
    return shift / rate


def bias_warnings(table: dict[str, dict[str, Any]], units: dict[str, str]) -> list[str]:
    """One line per channel whose mean error dominates its error (:data:`BIAS_DOMINATES`): an offset, not the dynamics."""
    out = []
    for name, s in table.items():
        if not s.get("constant") and s["rms_error"] > 0 and s["bias_share"] >= BIAS_DOMINATES:
            out.append(
                f"{name}: the mean error {s['bias']:+.4g} {units.get(name, '')} is {100 * s['bias_share']:.0f} % of its RMS error: "
                "an offset (a transducer's zero, a pressure's gauge/absolute reading) rather than the dynamics; check the map's offset "
                f"(or fit it: twin fit ... --params map.{name.rsplit('_', 1)[0]}.offset)"
            )
    return out


def _rating(measured: np.ndarray, twin: np.ndarray, dt: float) -> dict | None:
    """The ISO/TS 18571 rating of the twin (C) against the measured channel (T); None for a constant record."""
    from ..files.baseline import iso18571

    rated = iso18571.rate(measured, twin, dt)
    return rated.as_dict() if rated is not None else None


def prepare(record_path: str | Path, channel_map: ChannelMap, rate: float, *, controller: bool = False, loaded=None) -> Measured:
    """The record at ``record_path`` through ``channel_map`` on the control grid ``rate`` [Hz], checked for a replay on
    the loaded scenario ``loaded``'s rig (None: the single-spring rig).

    RecordError (one line) for a record or map that cannot be used, or one without the base motion (or, open loop, the
    valve voltage): on a network rig every post's and every valve's (:func:`twin.measured.network_replay.check_drive`).
    """
    from . import read_record

    if loaded is not None and loaded.is_network:
        from .rig_quantities import quantities_of

        if channel_map.quantities != quantities_of(loaded):
            raise record_error(
                channel_map.source,
                "channels",
                f"the map was read for another rig than {loaded.rig_description.name!r}: read it for the scenario's rig "
                "(twin.measured.load_map(path, quantities_of(loaded)), as twin replay does)",
            )
    rec = read_record(record_path, channel_map.time)
    measured = channel_map.apply(rec, rate=rate)
    if loaded is not None and loaded.is_network:
        from .network_replay import check_drive

        check_drive(measured, loaded, channel_map.source, controller)
        return measured
    if "xd_m" not in measured.channels:
        raise record_error(channel_map.source, "channels.xd", "a replay needs the base motion: map xd (the achieved table displacement)")
    if not controller and "valve_voltage_v" not in measured.channels:
        raise record_error(
            channel_map.source,
            "channels.valve_voltage",
            "an open-loop replay needs the valve voltage: map valve_voltage, or replay with the scenario's controller",
        )
    return measured


def replay(
    record_path: str | Path,
    channel_map: ChannelMap,
    *,
    scenario=None,
    overrides: Sequence[str] = (),
    out: str | Path | None = None,
    controller: bool = False,
    calibration: Calibration = None,
    record: bool = False,
    progress=False,
    align: bool = False,
    drive_passes: int = DRIVE_PASSES,
) -> Replay:
    """Replay the record at ``record_path`` through ``channel_map`` on ``scenario`` (None: :data:`DEFAULT_SCENARIO`).

    ``out``: the run folder (None: nothing written). ``controller``: run the scenario's controller instead of the
    measured valve voltage. ``record``: also the run's Rerun/MCAP recordings and the overlay ``replay.rrd`` / ``replay.mcap``. ``calibration``: the rig's parameter set
    (True, False, a parameter file, None as configured). ``align``: replay once, then shift every response channel
    (not the driving base motion and valve voltages) by the lag :func:`scores` found for it and replay again: the
    document's ``aligned_s`` says by how much. ``drive_passes``: passes of drive iteration (:func:`track`; 0: the
    measured motion itself is the command). Raises RecordError (one line) for a record or map that cannot be used,
    ScenarioError for the scenario.
    """
    from ..api import load_scenario

    base = load_scenario(DEFAULT_SCENARIO if scenario is None else scenario, overrides, calibration=calibration)
    measured = prepare(record_path, channel_map, base.scenario.controller.rate, controller=controller, loaded=base)
    title = Path(record_path).name
    drive = track(measured, base, controller=controller, passes=drive_passes)
    if not align:
        return replay_measured(measured, base, drive, out=out, controller=controller, record=record, progress=progress, title=title)
    first = replay_measured(measured, base, drive, controller=controller, progress=progress, title=title)
    shifts = aligned_shifts(first.scores, channel_map)
    shifted = replace(
        channel_map, channels={q: replace(spec, time_shift=spec.time_shift + shifts.get(q, 0.0)) for q, spec in channel_map.channels.items()}
    )
    measured = prepare(record_path, shifted, base.scenario.controller.rate, controller=controller, loaded=base)
    return replay_measured(measured, base, drive, out=out, controller=controller, record=record, progress=progress, title=title, aligned=shifts)


def aligned_shifts(table: dict[str, dict[str, Any]], channel_map: ChannelMap) -> dict[str, float]:
    """Per response quantity of ``channel_map`` (not a base motion or a valve voltage: they drive the replay), the lag
    [s] the scores found, to add to its ``time_shift``."""
    out = {}
    for quantity in channel_map.channels:
        name = channel_map.quantities[quantity][0]
        driving = quantity == "xd" or quantity.startswith(("xd_", "valve_voltage"))
        found = table.get(name, {}).get("lag_s")
        if not driving and found is not None:
            out[quantity] = float(found)
    return out


@dataclass
class Drive:
    """The displacement commands [m] a replay plays, by driving channel (``xd_m``; a network rig's ``xd_<post>_m``), the
    motion they aim at (``targets``: the measured motion low-passed), and how well they tracked: ``tracking_rms_m[channel]``
    the RMS of target minus achieved motion [m] of every pass :func:`track` made, the first one with the target itself
    as the command."""

    commands: dict[str, np.ndarray]
    targets: dict[str, np.ndarray]
    passes: int = 0
    tracking_rms_m: dict[str, list[float]] = field(default_factory=dict)

    def missed(self, run) -> dict[str, np.ndarray]:
        """Per driving channel, target minus what ``run`` achieved [m] (0 beyond the end of a run that stopped early)."""
        out = {}
        for name, target in self.targets.items():
            achieved = run.channels[name][: target.size]
            missed = np.zeros_like(target)
            missed[: achieved.size] = target[: achieved.size] - achieved
            out[name] = missed
        return out


def driving_channels(base: LoadedScenario) -> list[str]:
    """The channels whose measured motion drives a replay on ``base``'s rig: ``xd_m``, or every post's ``xd_<post>_m``."""
    if not base.is_network:
        return ["xd_m"]
    from .network_replay import drive_quantities

    return [f"{quantity}_m" for quantity in drive_quantities(base)[0]]


def track(measured: Measured, base: LoadedScenario, *, controller: bool = False, passes: int = DRIVE_PASSES) -> Drive:
    """The shaker commands that make the twin's base follow ``measured``: the measured motion low-passed
    (:func:`~twin.measured.replay_signals.drive`), then ``passes`` times played (open loop, or with ``controller``) and
    corrected by what the achieved motion missed (command += target - achieved; beyond the end of a run that stopped
    early, nothing). Every pass is one run of ``base`` in memory; :data:`DRIVE_PASSES` says what one pass buys."""
    targets = {name: drive(measured, name) for name in driving_channels(base)}
    result = Drive(dict(targets), targets, passes, {name: [] for name in targets})
    for _ in range(passes):
        with ride_folder(None) as where:
            run = _play(measured, base, result.commands, where, controller=controller, out=None, record=False, progress=False)
        for name, missed in result.missed(run).items():
            result.tracking_rms_m[name].append(_rms(missed))
            result.commands[name] = result.commands[name] + missed
    return result


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else 0.0


def _play(measured: Measured, base: LoadedScenario, commands: dict[str, np.ndarray], where: Path, *, controller: bool, out, record, progress):
    """One run of ``base`` with ``commands`` as the shaker's (every post's) command and, open loop, the measured valve voltage."""
    if base.is_network:
        from .network_replay import play

        return play(measured, base, commands, where, controller=controller, out=out, record=record, progress=progress)
    rate = base.scenario.controller.rate
    # what scenario.toml shows for an open-loop replay; the playback runs
    shown = None if controller else {"type": "fixed", "voltage": min(max(float(measured.channels["valve_voltage_v"][0]), 0.0), 10.0), "rate": rate}
    return play_command(
        base,
        measured.t_s,
        commands["xd_m"],
        (where / RIDE_NAME).resolve(),
        comment="measured achieved base motion of " + str(measured.source.get("record", "")),
        velocity_feedforward=1.0,
        controller_table=shown,
        controller=None if controller else VoltagePlayback(rate, measured.channels["valve_voltage_v"]),
        out=out,
        record=record,
        progress=progress,
        calibration=base.calibration,
    )


def replay_measured(
    measured: Measured,
    base,
    drive: Drive | None = None,
    *,
    out: str | Path | None = None,
    controller: bool = False,
    record: bool = False,
    progress=False,
    title: str = "",
    aligned: dict[str, float] | None = None,
) -> Replay:
    """Replay ``measured`` (from :func:`prepare`, on ``base``'s control grid) on the loaded scenario ``base`` with the
    commands of ``drive`` (None: :func:`track`'s, made now); see :func:`replay`."""
    rate = base.scenario.controller.rate
    duration = float(measured.t_s[-1])
    folder = Path(out) if out is not None else None
    drive = track(measured, base, controller=controller) if drive is None else drive
    with ride_folder(folder) as where:
        run = _play(measured, base, drive.commands, where, controller=controller, out=folder, record=record, progress=progress)
    if base.is_network:
        from .network_replay import frf_per_spring

        table = scores(run.channels, measured.channels, rate, [name for name in measured.channels if name != "t_s"])
        frf = frf_per_spring(run.channels, measured.channels, base, rate)
    else:
        table = scores(run.channels, measured.channels, rate)
        frf = frf_errors(run.channels, measured.channels, rate)
    return _finish(run, measured, table, frf, drive, folder, controller=controller, record=record, title=title, duration=duration, aligned=aligned)


def _finish(
    run,
    measured: Measured,
    table: dict,
    frf: dict,
    drive: Drive,
    folder: Path | None,
    *,
    controller: bool,
    record: bool,
    title: str,
    duration: float,
    aligned: dict[str, float] | None = None,
) -> Replay:
    """The replay's document (``replay.json``) and, with ``folder``, its files: ``measured.csv``, ``replay.json``, ``replay.png``, the overlays."""
    loaded = run.loaded
    document = {
        "record": measured.source,
        "scenario": loaded.scenario.name,
        "mode": "closed loop (the scenario's controller)" if controller else "open loop (the measured valve voltage)",
        "status": run.status,
        "duration_s": duration,
        "rate_hz": loaded.scenario.controller.rate,
        "t0_record_s": measured.t0,
        "metrics": table,
        "frf": frf,
        "warnings": bias_warnings(table, measured.units),
        "aligned_s": aligned or {},
        "drive": {
            "passes": drive.passes,
            "tracking_rms_m": {name: [*drive.tracking_rms_m[name], _rms(missed)] for name, missed in drive.missed(run).items()},
        },
    }
    if folder is not None:
        from ..util.atomic import write_bytes
        from ..util.json_values import json_safe

        _write_measured(folder / MEASURED_NAME, measured)
        write_bytes(folder / REPLAY_NAME, (json.dumps(json_safe(document), indent=2) + "\n").encode())
        from .replay_plot import plot

        pairs = (
            [(spring, f"xd_{post}_m", f"xs_{spring}_m") for spring, post in loaded.rig_description.network.posts_of.items()]
            if loaded.is_network
            else [("Xs/Xd", "xd_m", "xs_m")]
        )
        plot(
            run.channels,
            measured,
            table,
            folder / PLOT_NAME,
            title=f"{title}{' (synthetic)' if measured.source.get('synthetic') else ''}",
            pairs=pairs,
        )
        if record:
            from .overlay import write_overlay

            write_overlay(folder, run.channels, measured, document)
    return Replay(run, measured, table, document, folder)


def play_command(
    base: LoadedScenario,
    t_s: np.ndarray,
    command_m: np.ndarray,
    ride: Path,
    *,
    comment: str,
    velocity_feedforward: float | None = None,
    controller_table: dict[str, Any] | None = None,
    controller: Controller | None = None,
    out: Path | None = None,
    record: bool = False,
    progress=False,
    calibration: Calibration = None,
) -> Any:
    """Play the displacement ``command_m`` [m] at times ``t_s`` [s] (from 0) as the shaker's command on ``base``'s rig.

    The command is written to the ride file ``ride`` (``time_s,displacement_m``, ``comment`` as its first line) and
    played by a ``ride_file`` excitation over ``t_s[-1]`` seconds without settling, through :func:`twin.run_scenario`
    (returns its Run). ``velocity_feedforward``: the shaker's (None: the scenario's); ``controller_table``: the
    scenario's ``[controller]`` replaced (what ``scenario.toml`` shows); ``controller``: an instance that runs instead.
    A command beyond the shaker's stroke is refused by the run (ScenarioError on ``excitation``).
    """
    from ..api import run_scenario
    from ..scenario import load_dict

    raw = dict(base.raw)
    raw["duration"] = float(t_s[-1])
    raw["settle_time"] = 0.0
    if velocity_feedforward is not None:
        rig = dict(raw.get("rig", {}))
        rig["shaker"] = {**dict(rig.get("shaker", {})), "velocity_feedforward": velocity_feedforward}
        raw["rig"] = rig
    write_ride(ride, t_s, command_m, comment)
    raw["excitation"] = {"type": "ride_file", "path": str(ride)}
    if controller_table is not None:
        raw["controller"] = controller_table
    loaded = load_dict(raw, [], calibration=calibration, source=base.source, folder=base.base_dir)
    return run_scenario(loaded, out=out, record=record, controller=controller, progress=progress)


@contextmanager
def ride_folder(folder: Path | None) -> Iterator[Path]:
    """Where a ride file goes: ``folder`` (created), or a temporary folder (removed afterwards) for a run kept in memory."""
    if folder is not None:
        folder.mkdir(parents=True, exist_ok=True)
        yield folder
    else:
        with tempfile.TemporaryDirectory(prefix="twin-replay-") as tmp:
            yield Path(tmp)


def _write_measured(path: Path, measured: Measured) -> None:
    from ..util.atomic import write_bytes

    names = list(measured.channels)
    data = np.column_stack([measured.channels[n] for n in names])
    lines = [",".join(names)] + [",".join(repr(v) for v in row) for row in data.tolist()]
    write_bytes(path, ("\n".join(lines) + "\n").encode())
