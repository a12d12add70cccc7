"""Passive baselines: valve shut, or held at a fixed driver voltage."""

from __future__ import annotations

from .base import Controller


class ClosedValve(Controller):
    """Valve shut (0 V): the air spring alone."""

    name = "closed"

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        return 0.0


class FixedVoltage(Controller):
    """Valve held at a constant driver voltage [V] (passive, open-loop)."""

    name = "fixed"

    def __init__(self, rate: float, voltage: float) -> None:
        super().__init__(rate)
        self.voltage = voltage

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        return self.voltage
