"""The MCAP log of a described network rig's run: every channel at every control sample, by part of the rig.

Topics (protobuf, one message per sample, one ``double`` per channel named as the channel with its SI unit; the
units in each channel's metadata, ``units``, JSON), as :mod:`twin.rig.description.channels` names the channels:

``/rig/posts``       ``xd_cmd_<post>_m``, ``xd_<post>_m``, ``shaker_force_<post>_n``
``/rig/carrier``     ``xs_m``, ``as_m_s2``, pitch and roll with their rates
``/rig/springs``     ``xs_<spring>_m``, ``xr_<spring>_m``, ``xr_dot_<spring>_m_s``, ``spring_force_<spring>_n``
``/rig/pneumatics``  every gas chamber's pressure, temperature and mass, every path's mass flow
``/rig/valves``      every valve's voltage and opening, the levelling valves' averaged errors
``/rig/sensors``     the transducers' volts
``/rig/events``      ``twin.Event`` (jsonschema + json): bump-stop hits, load changes, interlocks, signals

``log_time`` = ``publish_time`` = simulation time in ns; the ``twin`` metadata record holds the scenario (as given and
resolved, with the description), the rig, the status and the versions. Written as the run goes
(:class:`NetworkMcapStream`, through :class:`twin.files.record.mcap_columnar.ColumnarMcapWriter` block by block):
each chunk's complete zstd chunks synced, so a run killed mid-way leaves a ``log.mcap.part`` that a streaming MCAP
reader reads up to its last chunk; renamed into place at the end.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ...rig.channels import unit_of
from ...util.atomic import PartFile
from ...version import __version__
from .mcap_columnar import ColumnarMcapWriter
from .mcap_log import EVENT_SCHEMA, LIBRARY

TOPICS = (
    ("posts", ("xd_cmd_", "xd_", "shaker_force_")),
    ("carrier", ("xs_m", "as_m_s2", "pitch_", "roll_")),
    ("springs", ("xs_", "xr_", "spring_force_")),
    ("pneumatics", ("p_", "t_", "m_", "mdot_")),
    ("valves", ("valve_", "levelling_")),
    ("sensors", ("sensor_",)),
)
"""Topic -> the channel name prefixes it holds (the first topic whose prefix matches; ``t_s`` is the log time)."""


def topic_of(name: str) -> str:
    """The topic of channel ``name`` (:data:`TOPICS`; ``xs_m`` is the carrier's, ``xs_<spring>_m`` a spring's)."""
    if name in ("xs_m", "as_m_s2"):
        return "carrier"
    for topic, prefixes in TOPICS:
        if name.startswith(prefixes) and not (topic == "carrier" and name.startswith("xs_")):
            return topic
    return "other"


class NetworkMcapStream:
    """``path`` (an .mcap) of a network run written as it goes: :meth:`add` each chunk of samples (every control
    sample) with its events, :meth:`close` at the end (the ``twin`` metadata with the run's final status), or :meth:`discard`."""

    def __init__(self, path: Path, loaded, names: list[str]) -> None:
        self.path, self.loaded = Path(path), loaded
        self.w = w = ColumnarMcapWriter(None, library=LIBRARY)
        by_topic: dict[str, list[str]] = {}
        for name in names:
            if name != "t_s":
                by_topic.setdefault(topic_of(name), []).append(name)
        self.fields = list(by_topic.values())
        for topic, fields in by_topic.items():
            empty = {name: np.zeros(0) for name in fields}
            w.add_columns(f"/rig/{topic}", f"twin.rig.network.{topic.title()}", empty, {"units": json.dumps({n: unit_of(n) for n in fields})})
        sid = w.add_schema("twin.Event", "jsonschema", json.dumps(EVENT_SCHEMA).encode())
        self.events_channel = w.add_channel(sid, "/rig/events", "json", {})
        self.file = PartFile(self.path)
        try:
            w.open(self.file)
            self.file.sync()
        except BaseException:
            self.discard()
            raise

    def add(self, channels: dict[str, np.ndarray], events, before: int = 0) -> None:
        """One chunk of samples (``{name: values}``) and the events since the last, into the file, synced."""
        ns = np.round(np.asarray(channels["t_s"]) * 1e9).astype(np.uint64)
        sparse = [(int(round(e.time_s * 1e9)), self.events_channel, json.dumps(e.as_dict()).encode()) for e in events]
        self.w.write_block(ns, [[np.asarray(channels[name], dtype=float) for name in fields] for fields in self.fields], sparse)
        self.file.sync()

    def close(self, result) -> Path:
        """End the log (the ``twin`` metadata of ``result``, the finished run) and rename it into place."""
        try:
            self.w.add_metadata("twin", _metadata(self.loaded, result))
            self.w.finish()
            return self.file.commit()
        except BaseException:
            self.discard()
            raise

    def discard(self) -> None:
        """Stop the log and remove its ``.part``."""
        self.w.abort()
        self.file.discard()


def _metadata(loaded, result) -> dict[str, str]:
    from ...scenario import dump_resolved

    described = loaded.rig_description
    import mujoco

    return {
        "scenario_name": loaded.scenario.name,
        "scenario_toml": loaded.text,
        "scenario_resolved_json": json.dumps(
            {**dump_resolved(loaded), "rig_description": described.description.model_dump(mode="json")}, default=str
        ),
        "rig": described.name,
        "controller": loaded.scenario.controller.type,
        "twin_version": __version__,
        "mujoco_version": mujoco.__version__,
        "status": result.status,
        "sim_time_s": repr(float(result.sim_time_s)),
        "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
