"""On/off skyhook at both ends of the beam rig, and its cross-link valve held open: a user's RigController.

Run it with the scenario next to this file::

    twin run examples/controllers/beam_skyhook.toml

A :class:`~twin.control.RigController` reads the rig's transducers by name and returns one command per valve it
names. This one reads the carrier's position above each spring and each post's table (the rig's default
transducers ``xs_front``, ``xs_rear``, ``xd_front``, ``xd_rear``), turns them into velocities with the twin's
state-variable filters, and opens each end's valve while a skyhook damper there could be realized
(``Xs' (Xs' - Xd') > 0``); the link valve between the two accumulators stays at ``link_voltage``.
"""

from __future__ import annotations

from twin.control import RigController
from twin.control.estimators import StateVariableFilter


class BeamSkyhook(RigController):
    """On/off skyhook per end (``v_on`` / 0 V), the cross-link valve at ``link_voltage``."""

    name = "beam_skyhook"
    inputs = ("xs_front", "xs_rear", "xd_front", "xd_rear")
    commands = ("front_valve", "rear_valve", "link_valve")
    signals = ("vs_front_m_s", "vs_rear_m_s")
    param_units = {"v_on": "V", "link_voltage": "V", "velocity_bandwidth": "Hz"}

    def __init__(self, rate: float, v_on: float = 6.5, link_voltage: float = 0.0, velocity_bandwidth: float = 20.0) -> None:
        super().__init__(rate)
        self.v_on, self.link_voltage = v_on, link_voltage
        self.filters = [StateVariableFilter(rate, velocity_bandwidth) for _ in self.inputs]
        self.velocities = [0.0] * 4

    def reset(self) -> None:
        for f in self.filters:
            f.reset()

    def update(self, t: float, readings) -> list[float]:
        for i, name in enumerate(self.inputs):
            _, self.velocities[i] = self.filters[i].update(readings[name])
        vs_front, vs_rear, vd_front, vd_rear = self.velocities
        front = self.v_on if vs_front * (vs_front - vd_front) > 0.0 else 0.0
        rear = self.v_on if vs_rear * (vs_rear - vd_rear) > 0.0 else 0.0
        return [front, rear, self.link_voltage]

    def outputs(self) -> tuple[float, ...]:
        return (self.velocities[0], self.velocities[1])
