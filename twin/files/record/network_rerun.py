"""The Rerun recording of a described network rig's run: the 3D rig moving and its time series by element.

Entity tree (one timeline, ``sim_time``)::

    rig/                          ViewCoordinates (Z up), static
      frame/<geom>, <body>/<geom> the generated MJCF's geoms (static, in their bodies' frames)
      table | table_<post>        Transform3D per sample: home + (0, 0, Xd of the post)
      carrier                     Transform3D per sample: heave, and pitch and roll about the centre of mass
      springs/<spring>            Cylinders3D per sample: from its post's platen to the carrier above it (its stroke),
                                  coloured by its gauge pressure (blue low, red high over the run's range)
    plots/posts_mm                every post's commanded and achieved motion
    plots/carrier_mm, plots/carrier_angles_mrad
    plots/strokes_mm              every spring's stroke
    plots/pressures_kPa           every gas chamber's gauge pressure
    plots/valves_pct              every valve's opening
    events                        TextLog: bump-stop hits, load changes, interlocks, signals

Written after the run from its channels (the run is in memory): logged into Rerun's memory sink, then written whole
and atomically (:func:`twin.util.atomic.write_bytes`). The blueprint: the 3D rig beside the strokes, the pressures and the valves.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from ...util.atomic import write_bytes
from .geometry import load_geometry
from .rerun_log import TIMELINE, log_geoms, time_column

MAX_RIG_RATE = 100.0
"""Samples per second of the 3D rig (the plots keep every sample)."""


def _quaternions(pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """xyzw of a rotation by ``roll`` about x then ``pitch`` about y (the carrier's hinges, MuJoCo's order)."""
    cp, sp, cr, sr = np.cos(pitch / 2), np.sin(pitch / 2), np.cos(roll / 2), np.sin(roll / 2)
    return np.column_stack([sr * cp, cr * sp, -sr * sp, cr * cp]).astype(np.float32)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vector ``v`` (3,) rotated by each quaternion of ``q`` (n, 4 xyzw)."""
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    u = np.column_stack([x, y, z])
    t = 2 * np.cross(u, v)
    return v + w[:, None] * t + np.cross(u, t)


def write_network_rrd(run, folder: Path) -> Path:
    """``folder/recording.rrd`` of ``run`` (its ``rig.xml`` already written there); returns its path."""
    import rerun as rr
    import rerun.blueprint as rrb

    described = run.loaded.rig_description
    d = described.description
    ch = run.result.channels
    t = np.asarray(ch["t_s"])
    geometry = load_geometry(folder / "rig.xml")
    rec = rr.RecordingStream("twin", recording_id=str(uuid.uuid4()))
    memory = rec.memory_recording()
    layout = rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="rig", name="Rig"), rrb.TextLogView(origin="events", name="Events"), row_shares=[4, 1]),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/strokes_mm", name="Spring strokes [mm]"),
                rrb.TimeSeriesView(origin="plots/pressures_kPa", name="Gauge pressures [kPa]"),
                rrb.Tabs(
                    rrb.TimeSeriesView(origin="plots/carrier_mm", name="Carrier heave [mm]"),
                    rrb.TimeSeriesView(origin="plots/carrier_angles_mrad", name="Pitch, roll [mrad]"),
                    rrb.TimeSeriesView(origin="plots/posts_mm", name="Posts [mm]"),
                    rrb.TimeSeriesView(origin="plots/valves_pct", name="Valve openings [%]"),
                ),
            ),
            column_shares=[1, 1],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=False,
    )
    rec.send_blueprint(layout, make_default=True)
    try:
        rec.send_recording_name(f"{run.loaded.scenario.name} on {described.name}")
        log_geoms(rec, geometry, {g.name for g in geometry.geoms if g.name.startswith("bag_")})  # the bags: drawn below, at their strokes
        solid = rr.components.FillMode.Solid
        stride = max(1, int(round(len(t) / max(t[-1] if len(t) else 1.0, 1e-9) / MAX_RIG_RATE))) if len(t) > 1 else 1
        rows = slice(None, None, stride)
        times = [time_column(t[rows])]
        n = len(t[rows])
        tables = {}
        for post in d.posts:
            body = "table" if len(d.posts) == 1 else f"table_{post}"
            home = geometry.bodies[body]
            z = home[2] + np.asarray(ch[f"xd_{post}_m"])[rows]
            translation = np.column_stack([np.full(n, home[0]), np.full(n, home[1]), z]).astype(np.float32)
            rec.send_columns(f"rig/{body}", indexes=times, columns=rr.Transform3D.columns(translation=translation))
            tables[post] = z
        home = geometry.bodies["carrier"]
        pitch = np.asarray(ch["pitch_rad"])[rows] if "pitch_rad" in ch else np.zeros(n)
        roll = np.asarray(ch["roll_rad"])[rows] if "roll_rad" in ch else np.zeros(n)
        q = _quaternions(pitch, roll)
        com = np.array([0.0, 0.0, 0.10])  # the centre of mass above the carrier frame (twin.rig.description.mjcf.COM_ABOVE_FRAME)
        origin = home + np.column_stack([np.zeros(n), np.zeros(n), np.asarray(ch["xs_m"])[rows]]) + com - _rotate(q, com)
        rec.send_columns("rig/carrier", indexes=times, columns=rr.Transform3D.columns(translation=origin.astype(np.float32), quaternion=q))
        pa = d.gas.ambient_pressure
        gauges = np.concatenate([np.asarray(ch[f"p_{s}_pa"]) - pa for s in d.springs])
        low, high = float(np.min(gauges)), float(np.max(gauges))
        for s, spring in d.springs.items():
            radius = float(np.sqrt(spring.aeff0 / np.pi)) * 1.2
            post = described.network.posts_of[s]
            bottom = tables[post] + 0.025  # the platen's top face
            top = home[2] + np.asarray(ch[f"xs_{s}_m"])[rows] - 0.015  # under the carrier's bead plate
            centres = np.column_stack([np.full(n, spring.position[0]), np.full(n, spring.position[1]), 0.5 * (bottom + top)]).astype(np.float32)
            share = (np.asarray(ch[f"p_{s}_pa"])[rows] - pa - low) / (high - low) if high > low else np.full(n, 0.5)
            colours = np.column_stack([255 * share, 60 * np.ones(n), 255 * (1 - share), 255 * np.ones(n)]).astype(np.uint8)
            rec.log(f"rig/springs/{s}", rr.Cylinders3D.from_fields(radii=[radius], fill_mode=solid), static=True)
            rec.send_columns(
                f"rig/springs/{s}",
                indexes=times,
                columns=rr.Cylinders3D.columns(lengths=(top - bottom).astype(np.float32), centers=centres, colors=colours),
            )
        series = {
            "plots/posts_mm": [(f"xd_{p}_m", f"{p} achieved", 1e3) for p in d.posts] + [(f"xd_cmd_{p}_m", f"{p} commanded", 1e3) for p in d.posts],
            "plots/carrier_mm": [("xs_m", "heave", 1e3)],
            "plots/carrier_angles_mrad": [(name, name.split("_")[0], 1e3) for name in ("pitch_rad", "roll_rad") if name in ch],
            "plots/strokes_mm": [(f"xr_{s}_m", s, 1e3) for s in d.springs],
            "plots/pressures_kPa": [(f"p_{c}_pa", c, 1e-3) for c, kind in described.network.chambers.items() if kind in ("springs", "volumes")],
            "plots/valves_pct": [(name, name.removeprefix("valve_opening_"), 100.0) for name in ch if name.startswith("valve_opening_")],
        }
        for entity, lines in series.items():
            if not lines:
                continue
            offset = pa if entity == "plots/pressures_kPa" else 0.0
            rec.log(entity, rr.SeriesLines(names=[label for _, label, _ in lines]), static=True)
            values = np.column_stack([(np.asarray(ch[name]) - offset) * scale for name, _, scale in lines])
            rec.send_columns(entity, indexes=[time_column(t)], columns=rr.Scalars.columns(scalars=values))
        events = run.result.events
        if events:
            rec.send_columns(
                "events",
                indexes=[time_column(np.array([e.time_s for e in events]))],
                columns=rr.TextLog.columns(text=[f"{e.name}: {e.detail}" for e in events]),
            )
        rec.flush()
        data = memory.drain_as_bytes()
    finally:
        rec.disconnect()
    return write_bytes(folder / "recording.rrd", data)
