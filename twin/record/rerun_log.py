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
    plots/<quantity>_<unit>   Scalars, one instance per channel (see twin.record.streams)
    events                    TextLog: bump-stop hits, interlocks, Ctrl-C

Every series goes out through ``send_columns`` (one call per entity), static
data once. The blueprint (3D view beside pressure, voltage and displacement
plots) is stored in the file as its default layout.
"""

from __future__ import annotations

import errno
import uuid
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..atomic import OutputError, write_bytes
from ..version import __version__
from .config import RecordConfig
from .geometry import BAG_GEOM, VALVE_GEOM, RigGeometry, load_geometry, valve_colour
from .streams import Plot, plots_for

TIMELINE = "sim_time"
APPLICATION_ID = "twin"
VALVE_COLOUR_STEPS = 50  # valve colour/label re-logged when the opening moves by 2 %
ENCODE_TIMEOUT_S = 600.0  # the most the Rerun encoder may take to finish a recording held in memory


def _time_column(t_s) -> rr.TimeColumn:
    """``sim_time`` at ``t_s`` [s], rounded to the nanosecond.

    (rerun-sdk 0.41 converts float seconds by truncation, so 2.094 s became 2.093999999 s.)
    """
    ns = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=ns.astype("timedelta64[ns]"))


def _u8(rgba) -> np.ndarray:
    return np.round(np.asarray(rgba, dtype=float) * 255).astype(np.uint8)


def _log_geoms(rec: rr.RecordingStream, geometry: RigGeometry, dynamic: set[str]) -> None:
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
        rec.log(
            "rig/air_spring",
            rr.Cylinders3D.from_fields(radii=[spring.radius], colors=[_u8(spring.rgba)], fill_mode=rr.components.FillMode.Solid),
            static=True,
        )
        rec.send_columns("rig/air_spring", indexes=times, columns=rr.Cylinders3D.columns(lengths=(top - bottom).astype(np.float32), centers=centres))


def _send_valve(rec: rr.RecordingStream, geometry: RigGeometry, channels: dict[str, np.ndarray]) -> None:
    valve = next((g for g in geometry.geoms if g.name == VALVE_GEOM), None)
    if valve is None or "valve_opening" not in channels or len(channels["t_s"]) == 0:
        return
    opening = channels["valve_opening"]
    level = np.round(np.nan_to_num(opening) * VALVE_COLOUR_STEPS).astype(np.int64)
    rows = np.flatnonzero(np.r_[True, level[1:] != level[:-1]])
    shown = level[rows] / VALVE_COLOUR_STEPS
    path = f"rig/{valve.body}/{valve.name}"
    rec.log(
        path,
        rr.Boxes3D.from_fields(
            centers=[valve.pos],
            half_sizes=[valve.size],
            quaternions=[rr.Quaternion(xyzw=valve.quat_xyzw)],
            fill_mode=rr.components.FillMode.Solid,
            show_labels=True,
        ),
        static=True,
    )
    rec.send_columns(
        path,
        indexes=[_time_column(channels["t_s"][rows])],
        columns=rr.Boxes3D.columns(colors=valve_colour(shown), labels=[f"valve {100 * s:.0f} %" for s in shown]),
    )


def _send_plots(rec: rr.RecordingStream, plots: list[Plot], channels: dict[str, np.ndarray], times: list) -> None:
    for plot in plots:
        # the channel names and display scales make the recording self-describing (see readback)
        rec.log(
            plot.entity,
            rr.SeriesLines(names=[s.label for s in plot.series]),
            rr.AnyValues(twin_channels=[s.channel for s in plot.series], twin_scales=np.array([s.scale for s in plot.series])),
            static=True,
        )
        values = np.column_stack([channels[s.channel] * s.scale for s in plot.series])
        rec.send_columns(plot.entity, indexes=times, columns=rr.Scalars.columns(scalars=values))


def _send_events(rec: rr.RecordingStream, events) -> None:
    if not events:
        return
    level = lambda e: rr.TextLogLevel.ERROR if e.terminal else (rr.TextLogLevel.WARN if e.name.startswith("bumpstop") else rr.TextLogLevel.INFO)  # noqa: E731
    rec.send_columns(
        "events",
        indexes=[_time_column([e.time_s for e in events])],
        columns=rr.TextLog.columns(text=[f"{e.name}: {e.detail}" for e in events], level=[level(e) for e in events]),
    )


def blueprint(plots: list[Plot], *, rig: bool, events: bool) -> rrb.Blueprint:
    """Default layout: the 3D rig (and the event log) beside pressure, voltage and displacement plots."""
    by_entity = {p.entity: p for p in plots}
    view = lambda p: rrb.TimeSeriesView(origin=p.entity, name=p.title)  # noqa: E731
    main = [view(by_entity[e]) for e in ("plots/pressure_kPa", "plots/voltage_V", "plots/displacement_mm") if e in by_entity]
    rest = [view(p) for p in plots if p.entity not in {"plots/pressure_kPa", "plots/voltage_V", "plots/displacement_mm"}]
    right: list = list(main)
    if rest:
        right.append(rrb.Tabs(*rest, name="More plots"))
    left: list = []
    if rig:
        left.append(rrb.Spatial3DView(origin="rig", name="Rig"))
    if events:
        left.append(rrb.TextLogView(origin="events", name="Events"))
    columns = []
    if left:
        columns.append(rrb.Vertical(*left, row_shares=[4, 1][: len(left)]) if len(left) > 1 else left[0])
    if right:
        columns.append(rrb.Vertical(*right))
    if not columns:
        return rrb.Blueprint(rrb.TimePanel(timeline=TIMELINE))
    layout = rrb.Horizontal(*columns, column_shares=[1, 1][: len(columns)]) if len(columns) > 1 else columns[0]
    return rrb.Blueprint(layout, rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


def write_rrd(path: Path, loaded, result, config: RecordConfig, channels: dict[str, np.ndarray]) -> Path:
    """Write ``path`` (an .rrd) from a finished run.

    ``channels`` are the run's channels at the logging rate. The recording is encoded in memory
    (a Rerun binary stream, read once: each flush of a stream ends it with its own footer) and
    the file written by :func:`twin.atomic.write_bytes`, under a temporary name renamed into place
    once complete. Not Rerun's file sink: on a full disk it logs the error and then hangs at its
    next flush or disconnect (rerun-sdk 0.46); here a failed write raises
    :class:`twin.atomic.OutputError` like every other file of the run.
    """
    s = loaded.scenario
    groups = config.rerun_groups
    names = list(channels)
    plots = plots_for(names, groups)
    rig = "rig3d" in groups and all(k in channels for k in ("xd_m", "xs_m"))
    events = "events" in groups
    layout = blueprint(plots, rig=rig, events=events)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
    stream = rr.binary_stream(rec)
    rec.send_blueprint(layout, make_active=False, make_default=True)  # what rr.save(default_blueprint=) sends
    try:
        rec.send_recording_name(f"{s.name} ({path.parent.name})")
        rec.send_property(
            "twin",
            rr.AnyValues(
                scenario=s.name,
                model=s.physics.model,
                controller=s.controller.type,
                twin_version=__version__,
                status=result.status,
                scenario_toml=loaded.text,
            ),
        )
        times = [_time_column(channels["t_s"])]
        if rig:
            geometry = load_geometry()
            dynamic = {BAG_GEOM} if geometry.air_spring is not None else set()
            if len(channels["t_s"]) and "valve_opening" in channels:
                dynamic.add(VALVE_GEOM)
            _log_geoms(rec, geometry, dynamic)
            if len(channels["t_s"]):
                _send_rig_motion(rec, geometry, channels, times)
                _send_valve(rec, geometry, channels)
        if len(channels["t_s"]):
            _send_plots(rec, plots, channels, times)
        if events:
            _send_events(rec, result.events)
        try:
            data = stream.read(flush=True, flush_timeout_sec=ENCODE_TIMEOUT_S)
        except RuntimeError as err:  # the flush timed out
            raise OutputError(errno.ETIMEDOUT, f"the Rerun encoder did not finish in {ENCODE_TIMEOUT_S:g} s ({err})", str(path)) from None
    finally:
        rec.disconnect()
    return write_bytes(path, data or b"")
