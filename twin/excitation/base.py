"""What every excitation shares: the signal type, the cosine fade-in and the config base class."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..rig.params import Time
from ..util.schema import Strict

Signal = tuple[np.ndarray, np.ndarray]
"""``(x, v)``: commanded base displacement [m] and velocity [m/s], each the shape of ``t``."""

BLOCK = 2048
"""Time samples a generator evaluates at once (the road's sums of cosines): a command generated in pieces that start at
multiples of it, all but the last a multiple of it long, equals the command generated at once, bit for bit."""


def raised_cosine(t: np.ndarray, duration: float) -> Signal:
    """Raised-cosine ramp 0 -> 1 over [0, duration] and its time derivative [1/s].

    ``duration == 0`` gives the unit step (1 for t >= 0) with zero derivative.
    """
    if duration < 0:
        raise ValueError(f"rise/ramp time must be >= 0 s, got {duration}")
    if duration == 0:
        return (t >= 0).astype(float), np.zeros_like(t)
    s = np.clip(t / duration, 0.0, 1.0)
    inside = (t > 0) & (t < duration)
    w = 0.5 * (1.0 - np.cos(np.pi * s))
    dw = np.where(inside, 0.5 * np.pi / duration * np.sin(np.pi * s), 0.0)
    return w, dw


def taper(t, ramp_time: float) -> np.ndarray:
    """Cosine fade-in multiplier: 0 at t <= 0 rising to 1 at ``ramp_time``, 1 after.

    Parameters
    ----------
    t : array_like
        Time [s].
    ramp_time : float
        Fade-in duration [s], >= 0; 0 gives all ones.

    Returns
    -------
    ndarray
        Dimensionless weight in [0, 1].
    """
    t = np.asarray(t, dtype=float)
    if ramp_time == 0:
        return np.ones_like(t)
    return raised_cosine(t, ramp_time)[0]


def apply_taper(t, x, v, ramp_time: float) -> Signal:
    """Fade a signal in with :func:`taper`, keeping velocity consistent.

    Parameters
    ----------
    t : array_like
        Time [s].
    x, v : array_like
        Displacement [m] and velocity [m/s] of the untapered signal.
    ramp_time : float
        Fade-in duration [s], >= 0.

    Returns
    -------
    x, v : ndarray
        ``w x`` [m] and ``w v + (dw/dt) x`` [m/s] (product rule).
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    if ramp_time == 0:
        return x.copy(), v.copy()
    w, dw = raised_cosine(np.asarray(t, dtype=float), ramp_time)
    return w * x, w * v + dw * x


class Excitation(Strict):
    """Base of every ``[excitation]`` table: the fade-in, and :meth:`generate` on top of each type's ``_generate``."""

    ramp_time: Time = Field(0.0, ge=0, description="[s] cosine fade-in of the command")
    whole: ClassVar[bool] = False
    """The command at a time depends on the whole time grid (a ride file's ``np.gradient``): generate it for the whole
    run at once. Otherwise it is a function of time, generated block by block (:class:`twin.scenario.command.Command`)."""

    def generate(self, t: np.ndarray, seed: int, base_dir: Path, track: int = 0) -> Signal:
        """The tapered command (x [m], v [m/s]) at times ``t`` [s] (of wheel track ``track``); ``base_dir`` resolves relative file paths."""
        return self.signal(seed, base_dir, track)(t)

    def signal(self, seed: int, base_dir: Path, track: int = 0) -> Callable[[np.ndarray], Signal]:
        """The tapered command as a function of time, ``t`` [s] -> (x [m], v [m/s]), elementwise in ``t`` (but for a
        :attr:`whole` one); what does not depend on the time (a road's spectrum) is prepared once, here. ``track``:
        the wheel track of a network rig's post (0: the left one, :meth:`_track_signal`)."""
        untapered = self._signal(seed, base_dir) if track == 0 else self._track_signal(seed, base_dir, track)
        ramp_time = self.ramp_time
        return lambda t: apply_taper(t, *untapered(t), ramp_time)

    def _signal(self, seed: int, base_dir: Path) -> Callable[[np.ndarray], Signal]:
        """The untapered command as a function of time; by default :meth:`_generate` at each call."""
        return lambda t: self._generate(t, seed, base_dir)

    def _track_signal(self, seed: int, base_dir: Path, track: int) -> Callable[[np.ndarray], Signal]:
        """The untapered command of wheel track ``track`` > 0; by default the same as track 0's (a road has its own)."""
        return self._signal(seed, base_dir)

    def _generate(self, t, seed, base_dir):
        """(x [m], v [m/s]) at times t [s]; every excitation type defines it or :meth:`_signal` (pydantic models cannot be ABCs)."""
        raise TypeError(f"{type(self).__name__} does not define _generate")

    def words(self) -> str:
        """What the excitation is, in a few words for a picture's title (``Table 7.3 row 2 sum of sines x 0.5``)."""
        return str(getattr(self, "type", type(self).__name__)).replace("_", " ")


class NoExcitation(Excitation):
    """Table held still at nominal position."""

    type: Literal["none"]

    def _generate(self, t, seed, base_dir):
        return np.zeros_like(t), np.zeros_like(t)
