"""The replay's overlay recordings: ``replay.rrd`` (Rerun) and ``replay.mcap``, the twin's and the measured series side by side.

Written by :func:`twin.measured.replay.replay_measured` into the run folder with ``record=True`` (``twin replay
--record``), beside the run's own ``recording.rrd`` and ``log.mcap``. Both hold, for every channel of
:data:`SERIES` the record and the twin share, every sample of the control grid (``t = k / rate``, the first
``n`` samples both have): the twin's channel as the run computed it and the measured one as
:class:`~twin.measured.channel_map.Measured` holds it.

Rerun (timeline ``sim_time``)::

    twin/<q>          Scalars: the twin's channel in display units (mm, kPa, V, m/s²), SeriesLines "<Q> twin"
    measured/<q>      Scalars: the measured one, SeriesLines "<Q> measured" (red, thinner, translucent)
    replay/scores     TextDocument (markdown): the replay.json scores, the FRF errors, the record's provenance

``<q>`` is the quantity of the channel map (``xd``, ``xs``, ``xr``, ``ps``, ``pr``, ``valve_voltage``, ``as``).
Rerun 0.46 draws no dashed lines, so the measured series is told apart by colour (red, as the dashed line of
``replay.png``; the twin blue), width, and "measured" in its legend. Each entity carries static ``twin_channels`` /
``twin_scales`` (the measured ones named ``measured_<channel>``), so :func:`twin.files.record.readback.read_rrd_channels`
reads both sets back in SI. The blueprint: one time-series view per quantity with the pair, the unit in its title,
beside the scores.

MCAP (:class:`~twin.files.record.mcap_columnar.ColumnarMcapWriter`; ``log_time`` = simulation time in ns)::

    /twin/compared      protobuf twin.replay.Twin: one double per channel (xs_m, ps_pa, ...)
    /measured/compared  protobuf twin.replay.Measured: the same channels named measured_<channel>

Both topics on the same sample times, units in each channel's metadata (``units``, JSON), the replay.json document
in the metadata record ``twin_replay``: :func:`twin.files.record.readback.read_mcap_channels` reads both sets back.
"""

from __future__ import annotations

import json
import math
import uuid
from pathlib import Path
from typing import Any

import numpy as np

from ..rig.channels import unit_of
from ..version import __version__
from .channel_map import QUANTITIES, Measured

RRD_NAME = "replay.rrd"
MCAP_NAME = "replay.mcap"
MEASURED_PREFIX = "measured_"
"""The measured channels' names in both files: ``measured_xs_m`` beside the twin's ``xs_m``."""
SCORES_ENTITY = "replay/scores"
TWIN_COLOUR = (31, 119, 180, 255)  # matplotlib's C0, the twin's line in replay.png
MEASURED_COLOUR = (214, 39, 40, 210)  # C3, the measured line in replay.png, slightly translucent
TWIN_WIDTH, MEASURED_WIDTH = 1.5, 1.0
LIBRARY = f"twin/{__version__} (twin.measured.overlay)"

SERIES = (
    ("xd_m", "Xd", "Xd base", 1e3, "mm"),
    ("xs_m", "Xs", "Xs carrier", 1e3, "mm"),
    ("xr_m", "Xr", "Xr stroke", 1e3, "mm"),
    ("ps_pa", "Ps", "Ps spring (abs.)", 1e-3, "kPa"),
    ("pr_pa", "Pr", "Pr accumulator (abs.)", 1e-3, "kPa"),
    ("valve_voltage_v", "voltage", "Valve voltage", 1.0, "V"),
    ("as_m_s2", "As", "As carrier acceleration", 1.0, "m/s²"),
)
"""(channel, legend, view title, display units per SI unit, display unit) of each compared channel, in the order of the views."""
QUANTITY_OF = {channel: q for q, (channel, _, _) in QUANTITIES.items()}
DISPLAY = (("_m_s2", 1.0, "m/s²"), ("_m", 1e3, "mm"), ("_pa", 1e-3, "kPa"), ("_rad", 1e3, "mrad"), ("_v", 1.0, "V"))
"""A network rig's channel's display unit by its name's suffix (the first that matches): SI unit suffix, factor, unit."""


def element_series(channel: str) -> tuple[str, str, str, float, str]:
    """The :data:`SERIES` entry of a network rig's channel (``xs_front_m``: "xs_front", mm; pressures absolute)."""
    for suffix, scale, unit in DISPLAY:
        if channel.endswith(suffix):
            stem = channel.removesuffix(suffix)
            return channel, stem, stem + (" (abs.)" if suffix == "_pa" else ""), scale, unit
    return channel, channel, channel, 1.0, "1"


def quantity_of(channel: str) -> str:
    """The entity name of a channel's pair: its channel-map quantity (``xs``, ``xd_front``)."""
    return QUANTITY_OF.get(channel) or element_series(channel)[1]


def shared(twin: dict[str, np.ndarray], measured: Measured) -> tuple[list[tuple[str, str, str, float, str]], int]:
    """The :data:`SERIES` both hold (a network rig's: every channel both hold, :func:`element_series`), and the sample
    count both have (a twin stopped early has fewer)."""
    series = [s for s in SERIES if s[0] in twin and s[0] in measured.channels]
    if not series:
        series = [element_series(name) for name in measured.channels if name != "t_s" and name in twin]
    return series, min(twin["t_s"].size, measured.t_s.size)


def write_overlay(folder: Path, twin: dict[str, np.ndarray], measured: Measured, document: dict[str, Any]) -> list[Path]:
    """Write ``folder/replay.rrd`` and ``folder/replay.mcap`` from the run's channels ``twin`` and the ``measured`` ones.

    ``document``: the replay.json document (its scores go into both files). Returns the paths written; each file is
    written under a temporary name and renamed into place (:mod:`twin.util.atomic`).
    """
    series, n = shared(twin, measured)
    t_s = np.asarray(twin["t_s"][:n], dtype=np.float64)
    return [
        write_rrd(folder / RRD_NAME, t_s, series, twin, measured, document),
        write_mcap(folder / MCAP_NAME, t_s, series, twin, measured, document),
    ]


def write_rrd(path: Path, t_s: np.ndarray, series, twin: dict[str, np.ndarray], measured: Measured, document: dict[str, Any]) -> Path:
    """The Rerun recording (see the module's description), built in memory and written atomically."""
    import rerun as rr

    from ..files.record.rerun_log import APPLICATION_ID, TIMELINE
    from ..util.atomic import write_bytes

    n = t_s.size
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
    memory = rec.memory_recording()
    rec.send_blueprint(blueprint(series), make_active=True, make_default=True)
    rec.send_recording_name(f"replay of {Path(str(measured.source.get('record', ''))).name}")
    rec.send_property("twin", rr.AnyValues(twin_version=__version__, scenario=str(document.get("scenario", "")), mode=str(document.get("mode", ""))))
    times = [rr.TimeColumn(TIMELINE, duration=np.round(t_s * 1e9).astype(np.int64).astype("timedelta64[ns]"))]
    for channel, legend, _, scale, _ in series:
        q = quantity_of(channel)
        for side, values, name, colour, width in (
            ("twin", twin[channel], channel, TWIN_COLOUR, TWIN_WIDTH),
            ("measured", measured.channels[channel], MEASURED_PREFIX + channel, MEASURED_COLOUR, MEASURED_WIDTH),
        ):
            entity = f"{side}/{q}"
            rec.log(
                entity,
                rr.SeriesLines(names=[f"{legend} {side}"], colors=[colour], widths=[width]),
                rr.AnyValues(twin_channels=[name], twin_scales=np.array([scale])),
                static=True,
            )
            rec.send_columns(entity, indexes=times, columns=rr.Scalars.columns(scalars=np.asarray(values[:n], dtype=np.float64) * scale))
    rec.log(SCORES_ENTITY, rr.TextDocument(scores_markdown(document, series), media_type=rr.MediaType.MARKDOWN), static=True)
    rec.flush()
    data = memory.drain_as_bytes()
    rec.disconnect()
    return write_bytes(path, data)


def blueprint(series):
    """One time-series view per quantity, its twin/measured pair, the unit in the title; the scores beside them."""
    import rerun.blueprint as rrb

    from ..files.record.rerun_log import TIMELINE

    views = [
        rrb.TimeSeriesView(origin="/", contents=[f"twin/{quantity_of(c)}", f"measured/{quantity_of(c)}"], name=f"{label} [{unit}]: twin vs measured")
        for c, _, label, _, unit in series
    ]
    scores = rrb.TextDocumentView(origin=SCORES_ENTITY, name="Replay scores")
    plots = rrb.Grid(*views, grid_columns=2) if len(views) > 3 else rrb.Vertical(*views)
    return rrb.Blueprint(rrb.Horizontal(plots, scores, column_shares=[3, 1]), rrb.TimePanel(timeline=TIMELINE), collapse_panels=False)


def scores_markdown(document: dict[str, Any], series) -> str:
    """The replay.json scores as a markdown document: a table per channel, the FRF errors, the record's provenance."""
    record = document.get("record", {})
    metrics = document.get("metrics", {})
    lines = [
        f"# Replay of `{Path(str(record.get('record', ''))).name}`"
        + (" (synthetic: made by the twin, not measured)" if record.get("synthetic") else ""),
        "",
        f"{document.get('mode', '')}, scenario `{document.get('scenario', '')}`, {document.get('duration_s', 0.0):g} s at "
        f"{document.get('rate_hz', 0.0):g} Hz, status {document.get('status', '')}.",
        "",
        "| channel | NRMSE | RMS error | bias | R² | correlation | RMS ratio | ISO/TS 18571 |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]

    def number(value, spec: str) -> str:
        return "-" if value is None or not math.isfinite(value) else format(value, spec)

    for channel, _, label, scale, unit in series:
        s = metrics.get(channel)
        if s:
            iso = f"{s['iso18571']['overall']:.3f} {s['iso18571']['grade']}" if s.get("iso18571") else ("constant" if s.get("constant") else "-")
            nrmse = "-" if s.get("nrmse") is None else f"{100 * s['nrmse']:.2f} %"
            lines.append(
                f"| {label} | {nrmse} | {s['rms_error'] * scale:.4g} {unit} | {s['bias'] * scale:+.3g} {unit} | {number(s.get('r2'), '.4f')} | "
                f"{number(s.get('correlation'), '.4f')} | {number(s.get('rms_ratio'), '.4f')} | {iso} |"
            )
    frf = document.get("frf", {})
    lines.append("")
    if frf.get("bins"):
        lines.append(
            f"Xs/Xd over {frf['band_hz'][0]:g}-{frf['band_hz'][1]:g} Hz (coherence >= 0.9): magnitude error {frf['magnitude_rms_db']:.2f} dB RMS "
            f"({frf['magnitude_max_db']:.2f} max), phase error {frf['phase_rms_deg']:.1f} deg RMS ({frf['phase_max_deg']:.1f} max)."
        )
    else:
        lines.append(f"FRF: {frf.get('note', 'not compared')}.")
    lines += ["", "NRMSE = RMS(twin - measured) / (max - min of measured). Measured: red, thinner; twin: blue.", ""]
    lines += [f"- {key}: `{value}`" for key, value in record.items() if key in ("record", "sha256", "format", "map")]
    return "\n".join(lines) + "\n"


def write_mcap(path: Path, t_s: np.ndarray, series, twin: dict[str, np.ndarray], measured: Measured, document: dict[str, Any]) -> Path:
    """The MCAP log (see the module's description), written atomically."""
    from ..files.record.mcap_columnar import ColumnarMcapWriter
    from ..util.json_values import json_safe

    n = t_s.size
    w = ColumnarMcapWriter(np.round(t_s * 1e9).astype(np.uint64), library=LIBRARY)
    channels = [c for c, *_ in series]
    w.add_columns(
        "/twin/compared",
        "twin.replay.Twin",
        {c: np.asarray(twin[c][:n], dtype=np.float64) for c in channels},
        {"units": json.dumps({c: unit_of(c) for c in channels}), "source": "the twin's run"},
    )
    w.add_columns(
        "/measured/compared",
        "twin.replay.Measured",
        {MEASURED_PREFIX + c: np.asarray(measured.channels[c][:n], dtype=np.float64) for c in channels},
        {
            "units": json.dumps({MEASURED_PREFIX + c: unit_of(c) for c in channels}),
            "source": str(measured.source.get("record", "")),
            "sha256": str(measured.source.get("sha256", "")),
        },
    )
    w.add_metadata("twin_replay", {"replay_json": json.dumps(json_safe(document)), "twin_version": __version__})
    return w.write(path)


__all__ = ["write_overlay", "RRD_NAME", "MCAP_NAME", "MEASURED_PREFIX", "SERIES"]
