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
resolved, with the description), the rig, the status and the versions. Written whole after the run (the run is in
memory) by :class:`twin.files.record.mcap_columnar.ColumnarMcapWriter` (atomically).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from ...rig.channels import unit_of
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


def write_network_mcap(run, folder: Path) -> Path:
    """``folder/log.mcap`` of ``run`` (module docstring); returns its path."""
    from ...scenario import dump_resolved

    ch = run.result.channels
    t = np.asarray(ch["t_s"])
    w = ColumnarMcapWriter(np.round(t * 1e9).astype(np.uint64), library=LIBRARY)
    by_topic: dict[str, list[str]] = {}
    for name in ch:
        if name != "t_s":
            by_topic.setdefault(topic_of(name), []).append(name)
    for topic, names in by_topic.items():
        columns = {name: np.asarray(ch[name], dtype=float) for name in names}
        w.add_columns(f"/rig/{topic}", f"twin.rig.network.{topic.title()}", columns, {"units": json.dumps({n: unit_of(n) for n in names})})
    events = run.result.events
    if events:
        sid = w.add_schema("twin.Event", "jsonschema", json.dumps(EVENT_SCHEMA).encode())
        cid = w.add_channel(sid, "/rig/events", "json", {})
        for e in events:
            w.add_message(int(round(e.time_s * 1e9)), cid, json.dumps(e.as_dict()).encode())
    loaded, described = run.loaded, run.loaded.rig_description
    import mujoco

    w.add_metadata(
        "twin",
        {
            "scenario_name": loaded.scenario.name,
            "scenario_toml": loaded.text,
            "scenario_resolved_json": json.dumps(
                {**dump_resolved(loaded), "rig_description": described.description.model_dump(mode="json")}, default=str
            ),
            "rig": described.name,
            "controller": loaded.scenario.controller.type,
            "twin_version": __version__,
            "mujoco_version": mujoco.__version__,
            "status": run.status,
            "sim_time_s": repr(float(run.result.sim_time_s)),
            "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        },
    )
    return w.write(folder / "log.mcap")
