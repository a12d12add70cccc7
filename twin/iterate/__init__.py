"""Drive-file iteration (time waveform replication): the shaker command that makes the rig reproduce a target record.

    >>> from twin.iterate import iterate
    >>> from twin.measured import load_map
    >>> result = iterate("examples/iterate/road_c_20ms.csv", load_map("examples/iterate/road.map.toml"), "xd", out="runs/iterate")
    >>> result.verdict, result.error, result.drive_m

:func:`~twin.iterate.loop.iterate` (the algorithm, docs/iterate.md), :mod:`twin.iterate.frf` (FRF estimate and
inverse), :mod:`twin.iterate.output` (the files), :mod:`twin.iterate.targets` (synthetic targets).
"""

from __future__ import annotations

from .loop import RESPONSES, Iteration, Settings, Unreachable, iterate

__all__ = ["RESPONSES", "Iteration", "Settings", "Unreachable", "iterate"]
