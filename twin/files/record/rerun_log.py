"""Rerun recording of a finished run: the 3D rig, the time series, the events, a blueprint.

Entity tree (one timeline, ``sim_time``, a duration from the start of the run)::

    rig/                      ViewCoordinates (Z up), static
      frame/<geom>            static primitives (base, guides, pipe, valve, accumulator)
      frame/valve             colour + label follow the valve opening (logged on change)
      table                   Transform3D per sample: home + (0, 0, Xd)
      table/<geom>            static primitives in the table frame
      carrier                 Transform3D per sample: home + (0, 0, Xs)
      carrier/<geom>          static primitives in the carrier frame
      air_spring              Cylinders3D per sample: length 4 in + Xr, between platen and bead plate
    plots/<quantity>_<unit>   Scalars, one instance per channel (see twin.files.record.streams)
    plots/<...>/<rate>Hz      the series of a plot whose groups are logged at a lower rate than its others
    events                    TextLog: bump-stop hits, interlocks, Ctrl-C
    run/recording             TextDocument (static): each group's rate, the envelope spans (twin.files.record.budget)

Every series goes out through ``send_columns`` (one call per entity and chunk
of samples: :class:`RrdStream`), static data once. Each group at its rate; in a long run's middle, each plot as its
min/max envelope and the rig at the envelope rate (:mod:`twin.files.record.budget`; the plots then aggregate zoomed-out
pixels by min/max, so peaks stay in view). The blueprint (3D view beside pressure, voltage and displacement plots,
the events and the recording's statement) is stored in the file as its default layout.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
import threading
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ...scenario.record_table import RecordConfig
from ...util.atomic import OutputError, PartFile
from ...version import __version__
from .budget import Plan, Windows, decimated, envelope, statement
from .geometry import BAG_GEOM, VALVE_GEOM, RigGeometry, load_geometry, valve_colour
from .streams import Plot, Series, group_of, plots_for

TIMELINE = "sim_time"
APPLICATION_ID = "twin"
VALVE_COLOUR_STEPS = 50  # valve colour/label re-logged when the opening moves by 2 %
ENCODE_TIMEOUT_S = 600.0  # the most the Rerun file sink may take to finish a recording once disconnected
STATEMENT_ENTITY = "run/recording"


def time_column(t_s) -> rr.TimeColumn:
    """``sim_time`` at ``t_s`` [s], rounded to the nanosecond.

    (rerun-sdk 0.41 converts float seconds by truncation, so 2.094 s became 2.093999999 s.)
    """
    ns = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _u8(rgba) -> np.ndarray:
    return np.round(np.asarray(rgba, dtype=float) * 255).astype(np.uint8)


def log_geoms(rec: rr.RecordingStream, geometry: RigGeometry, dynamic: set[str]) -> None:
    rec.log("rig", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("rig/frame", rr.Transform3D(translation=geometry.bodies.get("frame", np.zeros(3))), static=True)
    solid = rr.components.FillMode.Solid
    for g in geometry.geoms:
        if g.name in dynamic:
            continue  # drawn with its state (air spring height, valve colour) below
        path = f"rig/{g.body}/{g.name}"
        colour = [_u8(g.rgba)]
        quat = [rr.Quaternion(xyzw=g.quat_xyzw)]
        if g.kind == "box":
            rec.log(path, rr.Boxes3D(centers=[g.pos], half_sizes=[g.size], quaternions=quat, colors=colour, fill_mode=solid), static=True)
        elif g.kind == "cylinder":
            rec.log(
                path,
                rr.Cylinders3D(centers=[g.pos], lengths=[2 * g.size[1]], radii=[g.size[0]], quaternions=quat, colors=colour, fill_mode=solid),
                static=True,
            )
        elif g.kind == "capsule":
            start = g.pos - g.axis * g.size[1]
            rec.log(
                path,
                rr.Capsules3D(translations=[start], lengths=[2 * g.size[1]], radii=[g.size[0]], quaternions=quat, colors=colour, fill_mode=solid),
                static=True,
            )
        elif g.kind == "sphere":
            rec.log(path, rr.Ellipsoids3D(centers=[g.pos], half_sizes=[[g.size[0]] * 3], colors=colour, fill_mode=solid), static=True)


def _send_rig_motion(rec: rr.RecordingStream, geometry: RigGeometry, channels: dict[str, np.ndarray], times: list) -> None:
    n = len(channels["t_s"])
    heights = {}
    for body in ("table", "carrier"):
        home = geometry.bodies[body]
        z = geometry.body_z(body, channels)
        heights[body] = z
        translation = np.empty((n, 3), dtype=np.float32)
        translation[:, 0], translation[:, 1], translation[:, 2] = home[0], home[1], z
        rec.send_columns(f"rig/{body}", indexes=times, columns=rr.Transform3D.columns(translation=translation))
    spring = geometry.air_spring
    if spring is not None:
        bottom, top = spring.span(heights["table"], heights["carrier"])
        centres = np.empty((n, 3), dtype=np.float32)
        centres[:, 0], centres[:, 1], centres[:, 2] = spring.xy[0], spring.xy[1], 0.5 * (bottom + top)
        rec.send_columns("rig/air_spring", indexes=times, columns=rr.Cylinders3D.columns(lengths=(top - bottom).astype(np.float32), centers=centres))


def _log_air_spring(rec: rr.RecordingStream, geometry: RigGeometry) -> None:
    spring = geometry.air_spring
    if spring is not None:
        rec.log(
            "rig/air_spring",
            rr.Cylinders3D.from_fields(radii=[spring.radius], colors=[_u8(spring.rgba)], fill_mode=rr.components.FillMode.Solid),
            static=True,
        )


def _log_valve(rec: rr.RecordingStream, geometry: RigGeometry) -> None:
    valve = next((g for g in geometry.geoms if g.name == VALVE_GEOM), None)
    if valve is None:
        return
    rec.log(
        f"rig/{valve.body}/{valve.name}",
        rr.Boxes3D.from_fields(
            centers=[valve.pos],
            half_sizes=[valve.size],
            quaternions=[rr.Quaternion(xyzw=valve.quat_xyzw)],
            fill_mode=rr.components.FillMode.Solid,
            show_labels=True,
        ),
        static=True,
    )


def _send_valve(rec: rr.RecordingStream, geometry: RigGeometry, channels: dict[str, np.ndarray], previous: int | None) -> int | None:
    """The valve's colour and label at the samples where its shown level changes (from ``previous``, the last one
    shown, None at the start); returns the level shown last."""
    valve = next((g for g in geometry.geoms if g.name == VALVE_GEOM), None)
    if valve is None or "valve_opening" not in channels or len(channels["t_s"]) == 0:
        return previous
    opening = channels["valve_opening"]
    level = np.round(np.nan_to_num(opening) * VALVE_COLOUR_STEPS).astype(np.int64)
    before = np.r_[level[:1] + 1 if previous is None else previous, level[:-1]]
    rows = np.flatnonzero(level != before)
    if rows.size:
        shown = level[rows] / VALVE_COLOUR_STEPS
        rec.send_columns(
            f"rig/{valve.body}/{valve.name}",
            indexes=[time_column(channels["t_s"][rows])],
            columns=rr.Boxes3D.columns(colors=valve_colour(shown), labels=[f"valve {100 * s:.0f} %" for s in shown]),
        )
    return int(level[-1])


@dataclass(frozen=True)
class Lane:
    """The series of a plot logged at one step (control samples per logged sample) on one entity."""

    entity: str
    series: tuple[Series, ...]
    step: int


def lanes(plots: list[Plot], steps: dict[str, int], rate: float) -> list[Lane]:
    """Each plot's series by their group's step: the fastest on the plot's entity, each slower step on a child
    ``<entity>/<rate>Hz`` (the plot's view shows its children)."""
    out = []
    for plot in plots:
        by_step: dict[int, list[Series]] = {}
        for ser in plot.series:
            by_step.setdefault(steps[group_of(ser.channel)], []).append(ser)
        fastest = min(by_step)
        for step, series in sorted(by_step.items()):
            entity = plot.entity if step == fastest else f"{plot.entity}/{rate / step:g}Hz".replace(".", "_")
            out.append(Lane(entity, tuple(series), step))
    return out


def _log_plots(rec: rr.RecordingStream, lanes: list[Lane], min_max: bool) -> None:
    for lane in lanes:
        # the channel names and display scales make the recording self-describing (see readback)
        policy = rr.components.AggregationPolicy.MinMax if min_max else None
        rec.log(
            lane.entity,
            rr.SeriesLines(names=[s.label for s in lane.series], aggregation_policy=policy),
            rr.AnyValues(twin_channels=[s.channel for s in lane.series], twin_scales=np.array([s.scale for s in lane.series])),
            static=True,
        )


def _send_lane(rec: rr.RecordingStream, lane: Lane, channels: dict[str, np.ndarray], start: int, bin_size: int | None) -> None:
    """One lane's samples of a piece of the run (every control sample, the first the run's ``start``-th): at its
    step, or with ``bin_size`` as min/max envelope rows."""
    if bin_size is None:
        channels = decimated(channels, lane.step, start)
        t, values = channels["t_s"], np.column_stack([channels[s.channel] * s.scale for s in lane.series])
    else:
        t, values = envelope(channels["t_s"], np.column_stack([channels[s.channel] * s.scale for s in lane.series]), start, bin_size)
    if len(t):
        rec.send_columns(lane.entity, indexes=[time_column(t)], columns=rr.Scalars.columns(scalars=values))


def _send_events(rec: rr.RecordingStream, events) -> None:
    if not events:
        return
    level = lambda e: rr.TextLogLevel.ERROR if e.terminal else (rr.TextLogLevel.WARN if e.name.startswith("bumpstop") else rr.TextLogLevel.INFO)  # noqa: E731
    rec.send_columns(
        "events",
        indexes=[time_column([e.time_s for e in events])],
        columns=rr.TextLog.columns(text=[f"{e.name}: {e.detail}" for e in events], level=[level(e) for e in events]),
    )


def blueprint(plots: list[Plot], *, rig: bool, events: bool) -> rrb.Blueprint:
    """Default layout: the 3D rig (and the event log, the recording's statement) beside pressure, voltage and displacement plots."""
    by_entity = {p.entity: p for p in plots}
    view = lambda p: rrb.TimeSeriesView(origin=p.entity, name=p.title)  # noqa: E731
    main = [view(by_entity[e]) for e in ("plots/pressure_kPa", "plots/voltage_V", "plots/displacement_mm") if e in by_entity]
    rest = [view(p) for p in plots if p.entity not in {"plots/pressure_kPa", "plots/voltage_V", "plots/displacement_mm"}]
    right: list = list(main)
    if rest:
        right.append(rrb.Tabs(*rest, name="More plots"))
    notes: list = [rrb.TextLogView(origin="events", name="Events")] if events else []
    notes.append(rrb.TextDocumentView(origin=STATEMENT_ENTITY, name="Recording"))
    left: list = [rrb.Spatial3DView(origin="rig", name="Rig")] if rig else []
    left.append(rrb.Tabs(*notes) if len(notes) > 1 else notes[0])
    columns = [rrb.Vertical(*left, row_shares=[4, 1]) if len(left) > 1 else left[0]]
    if right:
        columns.append(rrb.Vertical(*right))
    layout = rrb.Horizontal(*columns, column_shares=[1, 1]) if len(columns) > 1 else columns[0]
    return rrb.Blueprint(layout, rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


class RerunLog:
    """A twin recording's content logged into the Rerun stream ``rec`` chunk by chunk: the recording name and the
    ``twin`` property (:meth:`begin`, :meth:`end`), the static rig and plot entities before the first samples, each
    chunk's samples (every control sample: each group at its rate, a long run's middle as envelopes; see
    :mod:`twin.files.record.budget`) and events (:meth:`add`), and the recording's statement (``run/recording``). The saved
    recording (:class:`RrdStream`) and the live stream (:mod:`twin.files.record.live`) log the same calls; ``layout`` is the
    blueprint their sink is given.
    """

    def __init__(self, rec: rr.RecordingStream, loaded, config: RecordConfig, names: list[str], title: str) -> None:
        self.rec, self.loaded, self.title = rec, loaded, title
        groups = config.rerun_groups
        self.plan = Plan.of(loaded, config)
        self.windows = Windows(self.plan)
        self.plots = plots_for(names, groups)
        self.lanes = lanes(self.plots, self.plan.steps, self.plan.rate)
        self.rig = "rig3d" in groups and all(k in names for k in ("xd_m", "xs_m"))
        self.events = "events" in groups
        recorded = {group_of(s.channel) for p in self.plots for s in p.series} | ({"rig3d"} if self.rig else set())
        self.groups = [g for g in groups if g in recorded or g == "events"]
        self.mcap = config.mcap
        self.layout = blueprint(self.plots, rig=self.rig, events=self.events)
        self.started = False
        self.valve_level: int | None = None

    def begin(self) -> None:
        """The recording's name, the ``twin`` property of a run still going, the statement of the planned budget."""
        self.rec.send_recording_name(self.title)
        self._send_property("running")
        self._send_statement(None)

    def _send_property(self, status: str) -> None:
        s = self.loaded.scenario
        self.rec.send_property(
            "twin",
            rr.AnyValues(
                scenario=s.name,
                model=s.physics.model,
                controller=s.controller.type,
                twin_version=__version__,
                status=status,
                scenario_toml=self.loaded.text,
            ),
        )

    def _send_statement(self, enveloped: list[int] | None) -> None:
        text, doc = statement(self.plan, self.groups, enveloped, mcap=self.mcap)
        self.rec.log(STATEMENT_ENTITY, rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN), rr.AnyValues(twin_budget=doc), static=True)

    def _start(self, samples: bool) -> None:
        """The static parts: the rig's geoms (the air spring and valve drawn with their state when there are samples)."""
        self.started = True
        if self.rig:
            geometry = self.geometry = load_geometry()
            dynamic = {BAG_GEOM} if geometry.air_spring is not None else set()
            if samples:
                dynamic.add(VALVE_GEOM)
            log_geoms(self.rec, geometry, dynamic)
            if samples:
                _log_air_spring(self.rec, geometry)
                _log_valve(self.rec, geometry)
        if samples:
            _log_plots(self.rec, self.lanes, min_max=self.plan.bin is not None)

    def add(self, channels: dict[str, np.ndarray], events, before: int) -> None:
        """One chunk of samples (``{name: values}``, every control sample; ``before``: the run's samples before it) and
        the events since the last."""
        if len(channels["t_s"]) and not self.started:
            self._start(True)
        for piece, start, enveloped in self.windows.add(channels, events, before):
            self._send(piece, start, enveloped)
        if self.events:
            _send_events(self.rec, events)

    def _send(self, channels: dict[str, np.ndarray], start: int, enveloped: bool) -> None:
        if self.rig:
            rig = decimated(channels, self.plan.rig_step(enveloped), start)
            if len(rig["t_s"]):
                _send_rig_motion(self.rec, self.geometry, rig, [time_column(rig["t_s"])])
                self.valve_level = _send_valve(self.rec, self.geometry, rig, self.valve_level)
        for lane in self.lanes:
            _send_lane(self.rec, lane, channels, start, self.plan.bin_for(lane.step) if enveloped else None)

    def end(self, status: str) -> None:
        """The window held back, the static parts if no samples came, the statement of what was logged, and the
        ``twin`` property with the run's final ``status``."""
        for piece, start, enveloped in self.windows.finish():
            self._send(piece, start, enveloped)
        if not self.started:
            self._start(False)
        self._send_statement(self.windows.enveloped)
        self._send_property(status)


class RrdStream:
    """``path`` (an .rrd) written as the run goes: :meth:`add` each chunk of samples (every control sample) with its
    events, :meth:`close` at the end (or :meth:`discard`).

    Through Rerun's own file sink, pointed at a pipe that a thread of this process drains into ``path.part``
    (:class:`twin.util.atomic.PartFile`): each :meth:`add` flushes the recording into the file, so a run killed
    mid-way leaves the recording up to its last chunk (no footer: ``rerun rrd verify`` says so; Rerun reads it;
    a long run's middle window held back for its envelope decision is not in it).
    A write that fails (a full disk) is raised as :class:`twin.util.atomic.OutputError` at the next :meth:`add` or
    :meth:`close`, and the thread keeps draining the pipe, so the sink never blocks (Rerun's file sink writing a
    full disk itself hangs at its next flush, rerun-sdk 0.46). Without pipes (Windows) the sink writes the
    ``.part`` itself. The content is :class:`RerunLog`'s, or what ``content(rec)`` makes (an object with ``layout``,
    ``begin()``, ``add(channels, events, before)`` and ``end(status)`` that logs into ``rec``: a network rig's recording,
    :class:`twin.files.record.network_rerun.NetworkRerunLog`).
    """

    def __init__(self, path: Path, loaded, config: RecordConfig, names: list[str], content=None) -> None:
        self.path = Path(path)
        self.file = PartFile(self.path)
        self.error: OutputError | None = None
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
        self.log = (
            content(self.rec)
            if content is not None
            else RerunLog(self.rec, loaded, config, names, f"{loaded.scenario.name} ({self.path.parent.name})")
        )
        self.connected = True
        self.drain: threading.Thread | None = None
        self.pipe_dir: str | None = None
        if hasattr(os, "mkfifo"):
            self.pipe_dir = tempfile.mkdtemp(prefix="twin-rrd-")
            pipe = os.path.join(self.pipe_dir, "sink")
            os.mkfifo(pipe)
            self.drain = threading.Thread(target=self._drain, args=(pipe,), name="twin-rrd-drain", daemon=True)
            self.drain.start()
            self.rec.save(pipe, default_blueprint=self.log.layout)
        else:  # pragma: no cover - no named pipes
            self.file.discard()
            self.rec.save(str(self.file.part), default_blueprint=self.log.layout)
        self.log.begin()

    def _drain(self, pipe: str) -> None:
        with open(pipe, "rb", buffering=0) as fh:
            while data := fh.read(1 << 20):
                if self.error is None:
                    try:
                        self.file.write(data)
                    except OutputError as err:
                        self.error = err

    def _check(self) -> None:
        if self.error is not None:
            raise self.error

    def add(self, channels: dict[str, np.ndarray], events, before: int) -> None:
        """One chunk of samples (``{name: values}``, every control sample; ``before``: the run's samples before it) and
        the events since the last, into the file."""
        self._check()
        self.log.add(channels, events, before)
        self.rec.flush()
        self._check()
        self.file.sync()

    def close(self, result) -> Path:
        """End the recording (``result``: the finished run, for its status) and rename it into place."""
        try:
            self.log.end(result.status)
            self._finish_sink()
            self._check()
            return self.file.commit()
        except BaseException:
            self.discard()
            raise

    def _finish_sink(self) -> None:
        if self.connected:
            self.connected = False
            self.rec.flush()
            self.rec.disconnect()
        if self.drain is not None:
            self.drain.join(ENCODE_TIMEOUT_S)
            if self.drain.is_alive() and self.error is None:
                self.error = OutputError(errno.ETIMEDOUT, f"the Rerun file sink did not finish in {ENCODE_TIMEOUT_S:g} s", str(self.path))
            self.drain = None
        if self.pipe_dir is not None:
            shutil.rmtree(self.pipe_dir, ignore_errors=True)
            self.pipe_dir = None

    def discard(self) -> None:
        """Stop the recording and remove its ``.part``."""
        try:
            self._finish_sink()
        finally:
            self.file.discard()
