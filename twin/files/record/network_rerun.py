"""The Rerun recording of a described network rig's run: the 3D rig moving and its time series by element.

Entity tree (one timeline, ``sim_time``)::

    rig/                          ViewCoordinates (Z up), static
      frame/<geom>, <body>/<geom> the generated MJCF's geoms (static, in their bodies' frames)
      table | table_<post>        Transform3D per sample: home + (0, 0, Xd of the post)
      carrier                     Transform3D per sample: heave, and pitch and roll about the centre of mass
      springs/<spring>            Cylinders3D per sample: from its post's platen to the carrier above it (its stroke),
                                  coloured by its gauge pressure: blue at 0, red at twice the highest trim gauge
                                  pressure of the rig's springs (a spring at rest shows its share of the load)
    plots/posts_mm                every post's commanded and achieved motion
    plots/carrier_mm, plots/carrier_angles_mrad
    plots/strokes_mm              every spring's stroke
    plots/pressures_kPa           every gas chamber's gauge pressure
    plots/valves_pct              every valve's opening
    events                        TextLog: bump-stop hits, load changes, interlocks, signals

Logged as the run goes (:class:`NetworkRerunLog`, chunk by chunk) through the single circuit's streamed file
(:class:`twin.files.record.rerun_log.RrdStream`: ``recording.rrd.part`` flushed each chunk, renamed at the end). The
blueprint: the 3D rig beside the strokes, the pressures and the valves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .budget import decimated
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


class NetworkRerunLog:
    """The recording of a network rig's run logged into ``rec`` chunk by chunk (module docstring): :meth:`begin` the
    static parts, :meth:`add` each chunk of samples (every control sample; ``before``: the run's samples before it; the
    3D rig at :data:`MAX_RIG_RATE`) with its events, :meth:`end` nothing more. ``names``: the run's channels; ``xml``:
    its ``rig.xml`` (the geometry); ``rate``: its control samples per second [Hz]."""

    def __init__(self, rec, loaded, names: list[str], xml: Path, rate: float) -> None:
        import rerun.blueprint as rrb

        from ...rig.description.trim import trim

        self.rec, self.loaded = rec, loaded
        self.described = described = loaded.rig_description
        self.d = d = described.description
        self.geometry = load_geometry(xml)
        self.stride = max(1, int(round(rate / MAX_RIG_RATE)))
        self.pa = d.gas.ambient_pressure
        self.full_scale = 2.0 * max((s.pressure - self.pa for s in trim(described).springs.values()), default=0.0)
        self.series: dict[str, list[tuple[str, str, float]]] = {
            "plots/posts_mm": [(f"xd_{p}_m", f"{p} achieved", 1e3) for p in d.posts] + [(f"xd_cmd_{p}_m", f"{p} commanded", 1e3) for p in d.posts],
            "plots/carrier_mm": [("xs_m", "heave", 1e3)],
            "plots/carrier_angles_mrad": [(name, name.split("_")[0], 1e3) for name in ("pitch_rad", "roll_rad") if name in names],
            "plots/strokes_mm": [(f"xr_{s}_m", s, 1e3) for s in d.springs],
            "plots/pressures_kPa": [(f"p_{c}_pa", c, 1e-3) for c, kind in described.network.chambers.items() if kind in ("springs", "volumes")],
            "plots/valves_pct": [(name, name.removeprefix("valve_opening_"), 100.0) for name in names if name.startswith("valve_opening_")],
        }
        self.layout = rrb.Blueprint(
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

    def begin(self) -> None:
        """The recording's name, the rig's static geoms (its bags drawn per sample instead), the springs' radii, the plots' names."""
        import rerun as rr

        rec, d = self.rec, self.d
        rec.send_recording_name(f"{self.loaded.scenario.name} on {self.described.name}")
        log_geoms(rec, self.geometry, {g.name for g in self.geometry.geoms if g.name.startswith("bag_")})
        for s, spring in d.springs.items():
            radius = float(np.sqrt(spring.aeff0 / np.pi)) * 1.2
            rec.log(f"rig/springs/{s}", rr.Cylinders3D.from_fields(radii=[radius], fill_mode=rr.components.FillMode.Solid), static=True)
        for entity, lines in self.series.items():
            if lines:  # the channel names, scales and offsets make the recording self-describing (twin.files.record.readback)
                rec.log(
                    entity,
                    rr.SeriesLines(names=[label for _, label, _ in lines]),
                    rr.AnyValues(
                        twin_channels=[name for name, _, _ in lines],
                        twin_scales=np.array([scale for _, _, scale in lines]),
                        twin_offsets=np.array([self._offset(entity)] * len(lines)),
                    ),
                    static=True,
                )

    def add(self, channels: dict[str, np.ndarray], events, before: int) -> None:
        """One chunk of samples and the events since the last."""
        import rerun as rr

        rec = self.rec
        t = np.asarray(channels["t_s"])
        if t.size:
            self._rig(decimated(channels, self.stride, before))
            for entity, lines in self.series.items():
                if lines:
                    offset = self._offset(entity)
                    values = np.column_stack([(np.asarray(channels[name]) - offset) * scale for name, _, scale in lines])
                    rec.send_columns(entity, indexes=[time_column(t)], columns=rr.Scalars.columns(scalars=values))
        if events:
            rec.send_columns(
                "events",
                indexes=[time_column(np.array([e.time_s for e in events]))],
                columns=rr.TextLog.columns(text=[f"{e.name}: {e.detail}" for e in events]),
            )

    def _offset(self, entity: str) -> float:
        """What a plot subtracts from its channels before scaling them (SI): the pressures are gauge."""
        return self.pa if entity == "plots/pressures_kPa" else 0.0

    def _rig(self, ch: dict[str, np.ndarray]) -> None:
        """The tables, the carrier and the springs at the samples of ``ch`` (the 3D rig's)."""
        import rerun as rr

        rec, d, geometry = self.rec, self.d, self.geometry
        n = len(ch["t_s"])
        if not n:
            return
        times = [time_column(ch["t_s"])]
        tables = {}
        for post in d.posts:
            body = "table" if len(d.posts) == 1 else f"table_{post}"
            home = geometry.bodies[body]
            z = home[2] + np.asarray(ch[f"xd_{post}_m"])
            translation = np.column_stack([np.full(n, home[0]), np.full(n, home[1]), z]).astype(np.float32)
            rec.send_columns(f"rig/{body}", indexes=times, columns=rr.Transform3D.columns(translation=translation))
            tables[post] = z
        home = geometry.bodies["carrier"]
        pitch = np.asarray(ch["pitch_rad"]) if "pitch_rad" in ch else np.zeros(n)
        roll = np.asarray(ch["roll_rad"]) if "roll_rad" in ch else np.zeros(n)
        q = _quaternions(pitch, roll)
        com = np.array([0.0, 0.0, 0.10])  # the centre of mass above the carrier frame (twin.rig.description.mjcf.COM_ABOVE_FRAME)
        origin = home + np.column_stack([np.zeros(n), np.zeros(n), np.asarray(ch["xs_m"])]) + com - _rotate(q, com)
        rec.send_columns("rig/carrier", indexes=times, columns=rr.Transform3D.columns(translation=origin.astype(np.float32), quaternion=q))
        for s, spring in d.springs.items():
            bottom = tables[self.described.network.posts_of[s]] + 0.025  # the platen's top face
            top = home[2] + np.asarray(ch[f"xs_{s}_m"]) - 0.015  # under the carrier's bead plate
            centres = np.column_stack([np.full(n, spring.position[0]), np.full(n, spring.position[1]), 0.5 * (bottom + top)]).astype(np.float32)
            gauge = np.asarray(ch[f"p_{s}_pa"]) - self.pa
            share = np.clip(gauge / self.full_scale, 0.0, 1.0) if self.full_scale > 0 else np.full(n, 0.5)
            colours = np.column_stack([255 * share, 60 * np.ones(n), 255 * (1 - share), 255 * np.ones(n)]).astype(np.uint8)
            rec.send_columns(
                f"rig/springs/{s}",
                indexes=times,
                columns=rr.Cylinders3D.columns(lengths=(top - bottom).astype(np.float32), centers=centres, colors=colours),
            )

    def end(self, status: str) -> None:
        """Nothing more to log (the samples and events went with :meth:`add`)."""
