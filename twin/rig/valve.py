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

import numpy as np

from .compiled import kernel
from .params import ValveParams

# Layout of Valve.state: opening and target opening (0..1), lag factor per physics step, rate limit per step.
OPENING, TARGET, ALPHA, MAX_STEP = range(4)


class Valve:
    """Valve opening state driven by a command voltage.

    The state lives in :attr:`state` (layout above), which the simulator's
    compiled loop advances with :func:`valve_step` every physics step.
    """

    def __init__(self, params: ValveParams, dt: float) -> None:
        if params.full_voltage <= params.crack_voltage:
            raise ValueError("valve.full_voltage must exceed valve.crack_voltage")
        self.crack_voltage = params.crack_voltage
        self.span = params.full_voltage - params.crack_voltage
        self.state = np.zeros(4)
        self.state[ALPHA] = 1.0 - math.exp(-2.0 * math.pi * params.bandwidth * dt)
        self.state[MAX_STEP] = params.rate_limit * dt

    @property
    def opening(self) -> float:
        """Current opening 0..1."""
        return float(self.state[OPENING])

    @property
    def target(self) -> float:
        """Opening 0..1 the valve is moving to."""
        return float(self.state[TARGET])

    def target_opening(self, voltage: float) -> float:
        """Steady-state opening 0..1 for a driver voltage [V]."""
        u = (voltage - self.crack_voltage) / self.span
        return 0.0 if u <= 0.0 else (1.0 if u >= 1.0 else u)

    def command(self, voltage: float) -> None:
        """Set the driver voltage [V]; the opening moves towards it one physics step at a time (:func:`valve_step`)."""
        self.state[TARGET] = self.target_opening(voltage)

    def settle(self, voltage: float) -> None:
        """Command ``voltage`` and put the opening at its steady state at once."""
        self.command(voltage)
        self.state[OPENING] = self.state[TARGET]

    def settle_opening(self, opening: float) -> None:
        """Put the target and the opening at ``opening`` (0..1) at once (an on/off valve switched before the run)."""
        self.state[TARGET] = self.state[OPENING] = opening

    def step(self) -> float:
        """Advance the opening by one physics step; return it."""
        return valve_step(self.state)


@kernel
def valve_step(v: np.ndarray) -> float:
    """Advance the opening in ``v`` (:attr:`Valve.state`) by one physics step: lag, then rate limit; return it."""
    u = v[OPENING]
    delta = v[TARGET] - u
    if delta != 0.0:
        delta *= v[ALPHA]
        limit = v[MAX_STEP]
        if delta > limit:
            delta = limit
        elif delta < -limit:
            delta = -limit
        u += delta
        if abs(v[TARGET] - u) < 1e-12:
            u = v[TARGET]
        v[OPENING] = u
    return u
