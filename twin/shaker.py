"""Servo-hydraulic shaker position loop (MOOG G761 servo valve + cylinder).

The cylinder is a velocity servo in the MJCF (actuator ``shaker``: force =
kv (v_demand - v), clipped to the force limit). This loop turns the commanded
base displacement into that velocity demand:

    v_demand = ff * v_cmd + wb * (x_cmd - x) + wb * wi * integral(x_cmd - x) dt

with wb = 2 pi * bandwidth (the -3 dB frequency of the closed position loop
x/x_cmd = wb / (s + wb) when ff = 0) and wi = integral_ratio * wb. The
integrator starts at the velocity offset that holds the static load, so the
table starts at rest at its nominal position. Achieved motion lags and
attenuates the command above a few Hz, as on the real rig (thesis §7.3).
"""

from __future__ import annotations

import math

from .params import ShakerParams


class ShakerLoop:
    """Position controller of the shaker table."""

    def __init__(self, params: ShakerParams, dt: float, static_load: float) -> None:
        """``static_load`` [N]: downward force on the table at rest (its weight + spring force)."""
        self.wb = 2.0 * math.pi * params.bandwidth
        self.ki_dt = self.wb * params.integral_ratio * self.wb * dt
        self.ff = params.velocity_feedforward
        self.kv = params.servo_damping
        self.integral = static_load / self.kv
        self.start_integral = self.integral

    def reset(self) -> None:
        self.integral = self.start_integral

    def velocity_demand(self, x_cmd: float, v_cmd: float, x: float) -> float:
        """Velocity demand [m/s] for command (x_cmd [m], v_cmd [m/s]) and table position x [m]."""
        error = x_cmd - x
        self.integral += self.ki_dt * error
        return self.ff * v_cmd + self.wb * error + self.integral

    def stepper(self, x_cmd: list[float], v_cmd: list[float]):
        """A fast ``demand(k, x)`` for a precomputed command (one entry per physics step).

        Same law as :meth:`velocity_demand`, with the command terms folded in
        advance; the integrator lives in the closure and is written back by
        the returned ``finish()``.
        """
        wb, ki_dt, ff = self.wb, self.ki_dt, self.ff
        drive = [ff * v + wb * x for x, v in zip(x_cmd, v_cmd)]
        integral = self.integral

        def demand(k: int, x: float) -> float:
            nonlocal integral
            integral += ki_dt * (x_cmd[k] - x)
            return drive[k] - wb * x + integral

        def finish() -> None:
            self.integral = integral

        return demand, finish
