"""Proportional solenoid valve (IQ Valves 203319) and its driver.

Driver voltage V [V] sets the target opening u* = clip((V - V_crack) / (V_full
- V_crack), 0, 1): closed below 4 V, fully open at 9 V (thesis §2.1.4). The
opening u is the fraction of the full flow area of the 0.375 in orifice. u follows u*
through a first-order lag of the configured bandwidth (exact discretization)
and a rate limit, so a fast command is tracked with the delay and amplitude
loss the thesis reports at high frequency (§7.3).
"""

from __future__ import annotations

import math

from .params import ValveParams


class Valve:
    """Valve opening state driven by a command voltage."""

    def __init__(self, params: ValveParams, dt: float) -> None:
        if params.full_voltage <= params.crack_voltage:
            raise ValueError("valve.full_voltage must exceed valve.crack_voltage")
        self.crack_voltage = params.crack_voltage
        self.span = params.full_voltage - params.crack_voltage
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * params.bandwidth * dt)
        self.max_step = params.rate_limit * dt
        self.opening = 0.0
        self.target = 0.0
        self.voltage = 0.0

    def target_opening(self, voltage: float) -> float:
        """Steady-state opening 0..1 for a driver voltage [V]."""
        u = (voltage - self.crack_voltage) / self.span
        return 0.0 if u <= 0.0 else (1.0 if u >= 1.0 else u)

    def command(self, voltage: float) -> None:
        """Set the driver voltage [V]; the opening moves towards it in :meth:`step`."""
        self.voltage = voltage
        self.target = self.target_opening(voltage)

    def settle(self, voltage: float) -> None:
        """Command ``voltage`` and put the opening at its steady state at once."""
        self.command(voltage)
        self.opening = self.target

    def step(self) -> float:
        """Advance the opening by one physics step; return it."""
        u = self.opening
        delta = self.target - u
        if delta != 0.0:
            delta *= self.alpha
            limit = self.max_step
            if delta > limit:
                delta = limit
            elif delta < -limit:
                delta = -limit
            u += delta
            if abs(self.target - u) < 1e-12:
                u = self.target
            self.opening = u
        return u
