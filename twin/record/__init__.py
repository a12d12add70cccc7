"""Recordings of a run: Rerun (``recording.rrd``) for review, MCAP (``log.mcap``) for analysis.

Logging is separate from physics: everything here works on a finished
:class:`~twin.sim.RunResult` (which holds the samples up to a stop, so
interlocked and interrupted runs record too). Modules, one job each:

* :mod:`.config`    the scenario's ``[record]`` section (:class:`RecordConfig`)
* :mod:`.streams`   which channel goes to which group, topic and plot
* :mod:`.geometry`  the rig's visual geoms from the MJCF
* :mod:`.rerun_log` the Rerun recording and its blueprint
* :mod:`.mcap_log`  the MCAP log's layout (topics, units, Foxglove transforms, events, metadata)
* :mod:`.mcap_columnar` the generic columnar MCAP/protobuf writer it uses
* :mod:`.readback`  reading both back (:func:`read_mcap_channels`)
* :mod:`.viewer`    spawning a viewer, ``twin view``

Rerun and mcap are imported only when a file of theirs is written or read.
"""

from __future__ import annotations

from pathlib import Path

from .config import GROUPS, RecordConfig
from .viewer import can_spawn, open_command, open_in_viewer, spawn_unavailable_reason, view

RRD_NAME = "recording.rrd"
MCAP_NAME = "log.mcap"


def write_recordings(folder: str | Path, loaded, result, config: RecordConfig | None = None, *, spawn: bool = False) -> list[Path]:
    """Write ``folder/recording.rrd`` and ``folder/log.mcap`` (as ``config`` enables) from a finished run.

    Parameters
    ----------
    folder : run folder (exists)
    loaded : the :class:`~twin.scenario.LoadedScenario` that was run
    result : its :class:`~twin.sim.RunResult`, complete or cut short
    config : the ``[record]`` section; default ``RecordConfig()``
    spawn : then open the saved recording in a Rerun viewer, a detached
        process (:func:`~.viewer.open_in_viewer`; the caller checks
        :func:`can_spawn` first). A viewer that fails to start cannot touch
        the files, which are complete before it starts.

    Returns the paths written. Each file is written under ``<name>.part`` and
    renamed into place, so a crash mid-write leaves no truncated recording.
    """
    config = config or RecordConfig()
    folder = Path(folder)
    controller_rate = loaded.scenario.controller.rate
    channels = config.select(result.channels, controller_rate)
    written: list[Path] = []
    if config.rerun:
        from .rerun_log import write_rrd

        written.append(write_rrd(folder / RRD_NAME, loaded, result, config, channels))
    if config.mcap:
        from .mcap_log import write_mcap

        written.append(write_mcap(folder / MCAP_NAME, loaded, result, config, channels))
    if spawn and config.rerun:
        open_in_viewer(folder / RRD_NAME)
    return written


def read_mcap_channels(path: str | Path):
    """Channels of a run's ``log.mcap`` as ``{name: array}`` (SI, same names as the run's time series)."""
    from .readback import read_mcap_channels as read

    return read(path)


__all__ = [
    "RecordConfig",
    "GROUPS",
    "write_recordings",
    "read_mcap_channels",
    "can_spawn",
    "spawn_unavailable_reason",
    "open_command",
    "view",
    "RRD_NAME",
    "MCAP_NAME",
]
