"""The scenario's ``[record]`` section: what a run records, at what rate, to which files.

Groups (any subset). Default (``groups`` not given): every group but
``acceleration`` in the MCAP log, and every group but ``acceleration`` and ``gas``
in the Rerun recording, which keeps a 60 s run at 1 kHz under 20 MB per file (the
gas states are analysis data, not review data; the carrier acceleration, 0.3 MB
in the ``.rrd`` and 0.5 MB in the ``.mcap`` per minute, would take both files past
the budget: it is always in ``timeseries.npz``, and in the recordings when asked
for). Given explicitly, ``groups`` applies to both files.

============= =============================================================== =================
group         content                                                         MCAP topic
============= =============================================================== =================
rig3d         the 3D rig: transforms of ``table`` and ``carrier``, the air     ``/rig/tf``,
              spring at its current height, the valve coloured by its         ``/rig/scene``
              opening (Rerun); Foxglove FrameTransform + SceneUpdate (MCAP)
displacements commanded and achieved base Xd, carrier Xs, stroke Xr, dXr/dt   ``/rig/motion``
acceleration  carrier acceleration As (not recorded unless listed)            ``/rig/motion``
forces        air-spring force, shaker cylinder force                         ``/rig/motion``
pressures     spring Ps and accumulator Pr (absolute)                         ``/rig/pneumatics``
gas           gas temperatures, air masses, mass flow spring -> accumulator   ``/rig/pneumatics``
valve         valve driver command voltage and actual opening                 ``/rig/pneumatics``
sensors       the three transducer voltages (carrier, base, spring pressure)  ``/rig/sensors``
controller    every ``ctrl_*`` channel the controller exposes                 ``/rig/controller``
other         any channel not named above (new channels stay recorded)        ``/rig/other``
events        bump-stop hits, interlocks, Ctrl-C (Rerun ``TextLog``)          ``/rig/events``
============= =============================================================== =================

Example::

    [record]
    rate = "250 Hz"          # default: the controller rate (every recorded sample)
    groups = ["rig3d", "pressures", "displacements", "events"]
    rerun = true
    mcap = false
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field, field_validator

from ..params import Frequency
from ..schema import Strict

GroupName = Literal["rig3d", "displacements", "acceleration", "pressures", "gas", "valve", "sensors", "forces", "controller", "other", "events"]
GROUPS: tuple[str, ...] = GroupName.__args__  # type: ignore[attr-defined]
MCAP_DEFAULT_SKIP = ("acceleration",)
RERUN_DEFAULT_SKIP = ("gas", "acceleration")


class RecordConfig(Strict):
    """What a run records (the ``[record]`` table of a scenario)."""

    rate: Annotated[Frequency, Field(gt=0)] | None = Field(
        None, description="[Hz] logging rate; default (None): the controller rate, i.e. every recorded sample; must divide the controller rate evenly"
    )
    groups: list[GroupName] | None = Field(
        None,
        description="channel groups to record in both files; default: all but 'acceleration' in the MCAP log, all but 'acceleration' and 'gas' "
        "in the Rerun recording",
    )
    rerun: bool = Field(True, description="write RUN/recording.rrd (Rerun)")
    mcap: bool = Field(True, description="write RUN/log.mcap (MCAP)")

    @field_validator("groups")
    @classmethod
    def _unique(cls, groups: list[str] | None) -> list[str] | None:
        return None if groups is None else list(dict.fromkeys(groups))

    def rate_problem(self, controller_rate: float) -> str | None:
        """Why ``rate`` does not fit a controller running at ``controller_rate`` [Hz], or None."""
        if self.rate is None:
            return None
        ratio = controller_rate / self.rate
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9:
            return f"expected a logging rate that divides controller.rate ({controller_rate:g} Hz) evenly, got {self.rate:g} Hz"
        return None

    def decimation(self, controller_rate: float) -> int:
        """Recorded samples per logged sample: ``controller_rate / rate``, a whole number >= 1.

        Raises ``ValueError("record.rate: expected ...")`` when ``rate`` does not
        divide the controller rate evenly (or exceeds it).
        """
        problem = self.rate_problem(controller_rate)
        if problem:
            raise ValueError(f"record.rate: {problem}")
        return 1 if self.rate is None else int(round(controller_rate / self.rate))

    @property
    def mcap_groups(self) -> list[str]:
        """Groups written to the MCAP log."""
        return [g for g in GROUPS if g not in MCAP_DEFAULT_SKIP] if self.groups is None else list(self.groups)

    @property
    def rerun_groups(self) -> list[str]:
        """Groups written to the Rerun recording."""
        return [g for g in GROUPS if g not in RERUN_DEFAULT_SKIP] if self.groups is None else list(self.groups)

    def select(self, channels: dict[str, np.ndarray], controller_rate: float) -> dict[str, np.ndarray]:
        """The channels at the logging rate: every ``decimation``-th sample, starting at t = 0."""
        step = self.decimation(controller_rate)
        if step == 1:
            return channels
        return {name: values[::step] for name, values in channels.items()}


__all__ = ["RecordConfig", "GROUPS", "GroupName"]
