"""The smoothed step."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..rig.params import Length, Time
from .base import Excitation, Signal, raised_cosine


def step(t, amplitude: float, t_step: float, rise_time: float) -> Signal:
    """Smoothed step: raised-cosine rise from 0 to ``amplitude``.

    Parameters
    ----------
    t : array_like
        Time [s].
    amplitude : float
        Final displacement [m].
    t_step : float
        Start of the rise [s]; x = 0 before it.
    rise_time : float
        Duration of the rise [s], >= 0. Zero gives an ideal step with v = 0
        everywhere (the impulse at ``t_step`` is not represented).

    Returns
    -------
    x, v : ndarray
        Displacement [m] and velocity [m/s].
    """
    w, dw = raised_cosine(np.asarray(t, dtype=float) - t_step, rise_time)
    return amplitude * w, amplitude * dw


class StepExcitation(Excitation):
    type: Literal["step"]
    amplitude: Length = Field(..., description="[m] step height")
    time: Time = Field(0.5, ge=0, description="[s] start of the step")
    rise_time: Time = Field(0.0, ge=0, description="[s] raised-cosine rise (0 = ideal step)")

    def _generate(self, t, seed, base_dir):
        return step(t, self.amplitude, self.time, self.rise_time)

    def words(self) -> str:
        return f"{self.amplitude * 1e3:.3g} mm step at {self.time:g} s"
