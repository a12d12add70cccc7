"""The run folder: metrics.json, timeseries.npz, the scenario, and a summary table.

Files are written to a temporary name and renamed into place (:mod:`twin.util.atomic`), so a run
that is interrupted or fails while writing (a full disk) never leaves a truncated file behind.
A run writes its folder as it goes (:class:`FolderWriter`): the scenario first, then the time
series and the recordings chunk by chunk while it steps (``<name>.part``, synced after each
chunk: what a killed run leaves, :mod:`twin.files.check_run` reads it), renamed into place at its end,
and ``metrics.json`` last: its presence says the others are complete.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..run.metrics import MetricInputs
from ..run.metrics import passed as run_passed
from ..run.simulation import Event, RunResult
from ..scenario import LoadedScenario, dump_resolved
from ..util.atomic import write_bytes
from ..util.json_values import json_safe
from ..util.naming import stamped_folder
from ..version import __version__
from .record import MCAP_NAME, RRD_NAME, Recorder, chunk_samples, feed
from .report.plot_digest import PlotDigest
from .report.run_plots import PLOT_FILES
from .timeseries import NPZ_NAME, TMP_NAME, TimeseriesWriter, read_partial

if TYPE_CHECKING:
    from .record.live import Batch

RUN_FILES = ("scenario.toml", "scenario.resolved.json", NPZ_NAME, RRD_NAME, MCAP_NAME, "metrics.json", *PLOT_FILES)
"""What a run writes into its folder, in the order the files are complete (the pictures after ``metrics.json``: drawn from the finished files)."""
VERDICT_FILES = ("baseline.json", "baseline_*.png")
"""What a run held against a baseline adds (:mod:`twin.files.baseline.judging`): the verdict before ``metrics.json``, a picture
per failing channel after it."""


def run_name(loaded: LoadedScenario) -> str:
    """What tells a run apart in a file browser: ``<scenario>-<controller>``, and ``-<6 hex digits>`` of its ``--set``
    items and parameter set when it has any (``default-hybrid-3fa2c1``). The controller is its type, with the voltage
    of a fixed valve (``fixed6.5V``) and the class of a plugin (``python-OnOff``)."""
    c = loaded.scenario.controller
    label: str = c.type
    if c.type == "fixed":
        label = f"fixed{getattr(c, 'voltage', 0.0):g}V"
    elif c.type == "python":
        label = f"python-{str(getattr(c, 'class_', '')).rpartition(':')[2].rpartition('.')[2]}"
    changes = [*loaded.overrides, *([f"calibration={loaded.calibration}"] if loaded.calibration is not True else [])]
    digest = "-" + hashlib.sha256("\n".join(changes).encode()).hexdigest()[:6] if changes else ""
    return f"{loaded.scenario.name}-{label}{digest}"


def run_folder(loaded: LoadedScenario, out: str | Path | None, name: str | None = None) -> Path:
    """``out`` if given, else ``runs/<name>-<UTC timestamp>`` (``name`` default :func:`run_name`); created."""
    out = Path(out) if out is not None else stamped_folder(name or run_name(loaded))
    out.mkdir(parents=True, exist_ok=True)
    return out


def clear_run_files(folder: Path) -> None:
    """Delete what an earlier run wrote into ``folder`` (:data:`RUN_FILES`, :data:`VERDICT_FILES` and ``.part`` leftovers), and nothing else.

    Called when the new run's files are about to be written, so a folder used again never
    mixes two runs (e.g. an older recording the new run does not write) and a run that fails
    before writing leaves the older files alone.
    """
    for name in RUN_FILES + (TMP_NAME,):
        for stale in (folder / name, folder / (name + ".part")):
            if stale.is_file():
                stale.unlink()
    for pattern in VERDICT_FILES:
        for stale in folder.glob(pattern):
            stale.unlink()


def run_provenance(loaded: LoadedScenario) -> dict[str, Any]:
    """``overrides`` (the ``--set`` items applied, in order) and ``provenance`` (calibration file and hash, git commit:
    :func:`twin.files.provenance.provenance`), as ``metrics.json`` and ``scenario.resolved.json`` record them."""
    from .provenance import provenance

    return {"overrides": list(loaded.overrides), "provenance": provenance(loaded.calibration)}


def scenario_origin(loaded: LoadedScenario) -> dict[str, str | None]:
    """``source`` (the scenario file as given, None for a text or a table) and ``base_dir`` (the absolute folder where
    its relative paths start), as ``scenario.resolved.json`` records them so that a baseline saved from the run
    folder can run the scenario again."""
    return {"source": str(loaded.path) if loaded.path is not None else None, "base_dir": str(loaded.base_dir.resolve())}


def resolved_document(loaded: LoadedScenario) -> dict[str, Any]:
    """The content of ``scenario.resolved.json``: the scenario resolved (SI, :func:`twin.scenario.dump_resolved`), its
    overrides and provenance, its origin, and ``as_written``: every quantity it gave in a unit of its own, as given
    (:func:`twin.scenario.written.written_quantities`: ``{"rig.accumulator.volume": "2 gal"}``)."""
    from ..scenario.written import written_quantities

    return {**dump_resolved(loaded), **run_provenance(loaded), **scenario_origin(loaded), "as_written": written_quantities(loaded.raw)}


def metrics_document(loaded: LoadedScenario, result: RunResult, metrics: dict, verdicts: list[dict]) -> dict:
    """The content of ``metrics.json``; its ``warnings`` (:func:`twin.files.report.cautions.verdict_warnings`, after the
    scenario's own: bare numbers far from their defaults) say what a PASSED verdict does not."""
    from .report.cautions import realtime_warnings, verdict_warnings

    s = loaded.scenario
    passed = run_passed(result.status, verdicts)
    doc: dict[str, Any] = {
        "scenario": s.name,
        "model": s.physics.model,
        "controller": s.controller.type,
        "twin_version": __version__,
        "status": result.status,
        **metrics,
        "events": [e.as_dict() for e in result.events],
        "expectations": verdicts,
        "passed": passed,
        "mujoco_warnings": result.warnings,
        **run_provenance(loaded),
    }
    doc = json_safe(doc)
    doc["warnings"] = list(loaded.warnings) + verdict_warnings(loaded, doc) + realtime_warnings(loaded, doc)
    return doc


class LiveBatches:
    """The sink of a folder writer that may stream its run live: each chunk goes to the live view at once
    (``_live_add``) and to the files (``_write``) in batches of ``batch`` (a :class:`twin.files.record.live.Batch`;
    None without a live view: every chunk to the files as it comes). :meth:`finish_live` writes the last batch and
    ends the live view (``_live_end``, which gives ``live_dropped``)."""

    batch: Batch | None = None

    def add(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        """One chunk of the run's samples and the events since the last (the run's :data:`twin.run.simulation.Sink`)."""
        if self.batch is not None:
            self._live_add(channels, events)
            batch = self.batch.add(channels, events)
            if batch is None:
                return
            channels, events = batch
        self._write(channels, events)

    def finish_live(self, status: str | None) -> int | None:
        """The last batch into the files, and the live stream ended (``status``: the run's); ``live_dropped``, None without one."""
        if self.batch is None:
            return None
        rest = self.batch.take()
        if rest is not None:
            self._write(*rest)
        return self._live_end(status)

    def _live_add(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        raise NotImplementedError

    def _live_end(self, status: str | None) -> int | None:
        raise NotImplementedError

    def _write(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        raise NotImplementedError


class FolderWriter(LiveBatches):
    """A run folder written as the run goes: ``add`` is the run's :data:`twin.run.simulation.Sink`.

    Opening clears what an earlier run wrote (:func:`clear_run_files`), writes ``scenario.toml`` and
    ``scenario.resolved.json`` and opens the streamed files: the time series (:class:`twin.files.timeseries.TimeseriesWriter`)
    and, with ``record``, the recordings of the scenario's ``[record]`` (:class:`twin.files.record.Recorder`).
    :meth:`close` ends them in the order of :data:`RUN_FILES`, ``metrics.json`` last; :meth:`discard` removes the
    streamed files (a failed write: the scenario files stay). A file that cannot be written raises
    :class:`twin.util.atomic.OutputError`. ``inputs`` gathers the metrics' inputs (:class:`twin.run.metrics.MetricInputs`).
    ``live``: with ``record``, the Recorder also streams the Rerun recording to a viewer (:mod:`twin.files.record.live`):
    each chunk the run hands over (a live run's small ones) goes to it at once, and to the files in batches of
    :data:`twin.run.simulation.CHUNK_S` (:class:`twin.files.record.live.Batch`: the files' cost and content as without it);
    :meth:`finish_live` writes the last batch and ends the stream. ``digest`` gathers what the run's pictures draw
    (:class:`twin.files.report.plot_digest.PlotDigest`), so they are drawn at the end without reading the files back.
    """

    def __init__(self, folder: Path, loaded: LoadedScenario, names: list[str], *, record: bool, live=None) -> None:
        self.folder, self.names = Path(folder), list(names)
        clear_run_files(self.folder)
        write_bytes(self.folder / "scenario.toml", loaded.text.encode())
        write_bytes(self.folder / "scenario.resolved.json", json.dumps(resolved_document(loaded), indent=2, default=str).encode())
        self.inputs = MetricInputs(loaded.scenario.settle_time)
        s = loaded.scenario
        self.digest = PlotDigest(int(round(s.duration * s.controller.rate)) + 1, s.settle_time)
        self.series = TimeseriesWriter(self.folder, self.names)
        self.recorder: Recorder | None = None
        if record:
            try:
                self.recorder = Recorder(self.folder, loaded, self.names, loaded.scenario.record, live=live)
            except BaseException:
                self.series.discard()
                raise
        self.batch = None
        if live is not None and self.recorder is not None:
            from .record.live import Batch

            self.batch = Batch(chunk_samples(loaded))

    def _live_add(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        assert self.recorder is not None
        self.recorder.add_live(channels, events)

    def _live_end(self, status: str | None) -> int | None:
        assert self.recorder is not None
        return self.recorder.finish_live(status)

    def _write(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        self.series.add(channels)
        self.inputs.add(channels)
        self.digest.add(channels, events)
        if self.recorder is not None:
            self.recorder.add(channels, events)

    def close(self, result: RunResult, document: dict) -> None:
        """End every file of the finished run ``result``; ``document``: the content of ``metrics.json``, written last."""
        try:
            self.finish_live(result.status)
            self.series.finish()
            if self.recorder is not None:
                self.recorder.close(result)
        except BaseException:
            self.discard()
            raise
        write_bytes(self.folder / "metrics.json", json.dumps(document, indent=2).encode())

    def discard(self) -> None:
        self.series.discard()
        if self.recorder is not None:
            self.recorder.discard()


def write_run(folder: Path, loaded: LoadedScenario, result: RunResult, document: dict, *, record: bool = False) -> PlotDigest:
    """Write every file of a finished run (its channels in memory) into ``folder``, ``metrics.json`` last (its presence
    says the others are complete), through :class:`FolderWriter` as a run does while it steps; what its pictures draw.

    A file that cannot be written raises :class:`twin.util.atomic.OutputError` and the files after it are not written.
    """
    writer = FolderWriter(folder, loaded, list(result.channels), record=record)
    try:
        feed(writer.add, dict(result.channels), result.events, chunk_samples(loaded))
    except BaseException:
        writer.discard()
        raise
    writer.close(result, document)
    return writer.digest


class StoredChannels(Mapping):
    """The channels of a run folder's time series, each read from it at its first access (a streamed run's ``channels``:
    what is not asked for, e.g. by the run's pictures, never comes into memory)."""

    def __init__(self, folder: Path, names: list[str]) -> None:
        self.folder, self.names = Path(folder), list(names)
        self._loaded: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.names:
            raise KeyError(name)
        if name not in self._loaded:
            with np.load(self.folder / NPZ_NAME) as npz:
                self._loaded[name] = npz[name]
        return self._loaded[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.names)

    def __len__(self) -> int:
        return len(self.names)


def load_timeseries(folder: str | Path) -> dict[str, np.ndarray]:
    """Channels of a run folder's ``timeseries.npz`` (units under ``__units__`` as JSON).

    A folder whose run did not end (killed: no ``timeseries.npz``, its streamed ``timeseries.npz.part``) gives the
    samples up to the last complete chunk (:func:`twin.files.timeseries.read_partial`).
    """
    folder = Path(folder)
    if not (folder / NPZ_NAME).is_file() and (folder / (NPZ_NAME + ".part")).is_file():
        return read_partial(folder / (NPZ_NAME + ".part"))[0]
    with np.load(folder / NPZ_NAME) as npz:
        return {k: npz[k] for k in npz.files if k != "__units__"}


def _fmt(value, scale: float = 1.0, digits: str = ".3f") -> str:
    """A metric for the summary table; ``-`` when it is undefined (NaN saved as null)."""
    if value is None:
        return "-"
    return format(value * scale, digits)


def _network_rows(d: dict) -> list[tuple[str, str, str]]:
    """The summary rows of a network rig's run (its ``metrics.json`` names its ``rig``): per element, in the metrics' order."""
    rows = [("status", d["status"], ""), ("rig", d["rig"], "")]
    for name, value in d.items():
        if name.startswith("rms_xd_") and name.endswith("_m"):
            rows.append((f"RMS Xd post {name[7:-2]}", _fmt(value, 1000), "mm"))
    rows.append(("RMS heave (centre of mass)", _fmt(d["rms_xs_m"], 1000), "mm"))
    for angle in ("pitch", "roll"):
        if f"rms_{angle}_rad" in d:
            rows.append(
                (f"RMS {angle} / its rate", f"{_fmt(d[f'rms_{angle}_rad'], 1000)} mrad / {_fmt(d[f'rms_{angle}_rate_rad_s'], 1000)}", "mrad/s")
            )
    rows.append(("RMS As / Wk-weighted", f"{_fmt(d['rms_as_m_s2'])} / {_fmt(d['rms_as_wk_m_s2'])}", "m/s^2"))
    rows.append(("VDV (Wk) / crest factor", f"{_fmt(d['vdv_m_s1_75'])} m/s^1.75 / {_fmt(d['crest_factor'], 1, '.2f')}", ""))
    for name, value in d.items():
        if name.startswith("rms_xr_") and name.endswith("_m"):
            spring = name[7:-2]
            rows.append(
                (
                    f"spring {spring}: RMS Xr / max |Xr| / hits",
                    f"{_fmt(value, 1000)} / {_fmt(d[f'max_abs_xr_{spring}_m'], 1000, '.2f')} mm / {d[f'bumpstop_hits_{spring}']}",
                    "",
                )
            )
    for name, value in d.items():
        if name.startswith("p_min_") and name.endswith("_pa"):
            chamber = name[6:-3]
            rows.append((f"{chamber} p min / max", f"{_fmt(value, 1e-3, '.1f')} / {_fmt(d[f'p_max_{chamber}_pa'], 1e-3, '.1f')}", "kPa abs"))
    for name, value in d.items():
        if name.startswith("piston_energy_") and name.endswith("_j"):
            volume = name[14:-2]
            rows.append(
                (
                    f"piston {volume}: energy / net work / RMS x",
                    f"{_fmt(value, 1e-3, '.2f')} / {_fmt(d[f'piston_work_{volume}_j'], 1e-3, '.2f')} kJ / {_fmt(d[f'rms_piston_position_{volume}_m'], 1000, '.2f')}",
                    "mm",
                )
            )
    rows.append(("sim / wall time", f"{_fmt(d['sim_time_s'], 1, '.2f')} / {_fmt(d['wall_time_s'], 1, '.2f')}", "s"))
    rows.append(("real-time factor", _fmt(d["realtime_factor"], 1, ".1f"), "x"))
    return rows


def summary_table(document: dict, isolation_note: str = "") -> str:
    """Human-readable summary of a run's metrics and verdicts; ``isolation_note`` beside the isolation ratio (what a
    ratio above 1 means: :func:`twin.files.report.cautions.isolation_note`)."""
    d = document
    rows = (
        _network_rows(d)
        if "rig" in d
        else [
            ("status", d["status"], ""),
            ("RMS Xd (base)", _fmt(d["rms_xd_m"], 1000), "mm"),
            ("RMS Xs (carrier)", _fmt(d["rms_xs_m"], 1000), "mm"),
            ("RMS Xr (stroke)", _fmt(d["rms_xr_m"], 1000), "mm"),
            ("isolation RMS Xs/Xd", _fmt(d["isolation_ratio"]), isolation_note),
            ("max |Xr|", _fmt(d["max_abs_xr_m"], 1000, ".2f"), "mm"),
            ("bump-stop hits", str(d["bumpstop_hits"]), ""),
            ("stroke needed", _fmt(d["stroke_needed_m"], 1000, ".2f"), "mm" if d["stroke_needed_m"] is not None else "(stops hit: --free-stroke)"),
            ("RMS As / Wk-weighted", f"{_fmt(d['rms_as_m_s2'])} / {_fmt(d['rms_as_wk_m_s2'])}", "m/s^2"),
            ("VDV (Wk) / crest factor", f"{_fmt(d['vdv_m_s1_75'])} m/s^1.75 / {_fmt(d['crest_factor'], 1, '.2f')}", ""),
            ("Ps min / max", f"{_fmt(d['ps_min_pa'], 1e-3, '.1f')} / {_fmt(d['ps_max_pa'], 1e-3, '.1f')}", "kPa abs"),
            ("Pr min / max", f"{_fmt(d['pr_min_pa'], 1e-3, '.1f')} / {_fmt(d['pr_max_pa'], 1e-3, '.1f')}", "kPa abs"),
            ("valve voltage mean", _fmt(d["valve_voltage_mean_v"], 1, ".2f"), "V"),
            ("sim / wall time", f"{_fmt(d['sim_time_s'], 1, '.2f')} / {_fmt(d['wall_time_s'], 1, '.2f')}", "s"),
            ("real-time factor", _fmt(d["realtime_factor"], 1, ".1f"), "x"),
        ]
    )
    if "latency_p50_s" in d:  # an external controller's run
        rows.append(("round trip p50 / p99", f"{_fmt(d['latency_p50_s'], 1e6, '.0f')} / {_fmt(d['latency_p99_s'], 1e6, '.0f')}", "us"))
    if "deadline_misses" in d:  # ... in real time
        rows.append(("deadline misses", str(d["deadline_misses"]), ""))
        rows.append(("max lateness", _fmt(d["max_lateness_s"], 1e6, ".0f"), "us"))
    width = max(len(r[0]) for r in rows)
    lines = [f"  {name:<{width}}  {value} {unit}".rstrip() for name, value, unit in rows]
    for e in d["events"]:
        if e["terminal"]:
            lines.append(f"  event at {e['time_s']:.3f} s: {e['name']} - {e['detail']}")
    for v in d["expectations"]:
        bound = " and ".join(
            f"{'>=' if k == 'min' else '<='} {'-' if b is None else format(b, 'g')}" for k, b in v["bound"].items()
        )  # None: NaN in JSON
        value = "n/a" if v["value"] is None else f"{v['value']:.6g}"
        lines.append(f"  [{'PASS' if v['passed'] else 'FAIL'}] {v['name']} = {value} (expected {bound})")
    lines.append(f"  => {'PASSED' if d['passed'] else 'FAILED'}")
    return "\n".join(lines)
