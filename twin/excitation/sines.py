"""Sines: one sine, a sum of sines (the thesis's excitation tables) and a constant-amplitude sweep.

The thesis tables store their raw numbers (amplitudes in inches) and are converted to SI in one place.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ..rig.params import Frequency, Length, Time, in_si
from ..util.schema import KeyedError, Strict
from ..util.units import INCH
from .base import Excitation, Signal

AngularFrequency = Annotated[float, in_si("rad/s")]
Angle = Annotated[float, in_si("rad")]


@dataclass(frozen=True)
class SineComponent:
    """One term ``amplitude * sin(omega * t + phase)``.

    Attributes
    ----------
    amplitude : float
        Displacement amplitude [m].
    omega : float
        Angular frequency [rad/s].
    phase : float
        Phase [rad].
    """

    amplitude: float
    omega: float
    phase: float = 0.0


def sum_of_sines(t, components: Iterable[SineComponent]) -> Signal:
    """Sum of sines ``x = sum A sin(w t + phi)`` with its analytic velocity.

    Parameters
    ----------
    t : array_like
        Time [s].
    components : iterable of SineComponent
        Terms to add up; an empty iterable gives zeros.

    Returns
    -------
    x : ndarray
        Displacement [m].
    v : ndarray
        Velocity [m/s].
    """
    t = np.asarray(t, dtype=float)
    x = np.zeros_like(t)
    v = np.zeros_like(t)
    for c in components:
        arg = c.omega * t + c.phase
        x += c.amplitude * np.sin(arg)
        v += c.amplitude * c.omega * np.cos(arg)
    return x, v


def sine(t, amplitude: float, omega: float, phase: float = 0.0) -> Signal:
    """Single sine ``amplitude * sin(omega t + phase)``.

    Parameters
    ----------
    t : array_like
        Time [s].
    amplitude : float
        Amplitude [m].
    omega : float
        Angular frequency [rad/s].
    phase : float, optional
        Phase [rad].

    Returns
    -------
    x, v : ndarray
        Displacement [m] and velocity [m/s].
    """
    return sum_of_sines(t, (SineComponent(amplitude, omega, phase),))


# --- Thesis excitation tables, numbers exactly as printed in the thesis -----
# Table 5.1, Eq. 5.20 (Xd = sum A_i sin(w_i t + phi_i)): (A [in], w [rad/s], phi [rad])
_TABLE_5_1 = {
    1: ((0.42, 5.0, 1.0), (0.18, 6.0, 1.5), (0.30, 7.0, 3.0)),
    2: ((0.30, 10.0, 0.5), (0.18, 11.0, 1.5), (0.36, 12.0, 2.0)),
    3: ((0.30, 20.0, 0.0), (0.48, 40.0, 0.0), (0.18, 60.0, 0.0)),
}
# Tables 6.1 and 7.2, Eq. 6.27 (y = sum b_i A_i sin(w_i t)): (b [-], A [in], w [rad/s])
_TABLE_6_1 = {
    1: ((0.8, 0.6, 4.0), (0.5, 0.6, 6.0), (0.6, 0.6, 8.0)),
    2: ((0.8, 0.6, 15.0), (0.5, 0.6, 13.5), (0.6, 0.6, 18.0)),
    3: ((0.2, 0.6, 30.0), (0.8, 0.6, 36.0), (0.7, 0.6, 45.0)),
}
_TABLE_7_2 = {
    1: ((0.8, 0.6, 4.0), (0.5, 0.6, 6.0), (0.6, 0.6, 8.0)),
    2: ((0.8, 0.6, 15.0), (0.5, 0.6, 13.5), (0.6, 0.6, 18.0)),
    3: ((0.8, 0.6, 30.0), (0.5, 0.6, 36.0), (0.6, 0.6, 45.0)),
}
# Table 7.3, Eq. 6.27 without a b column (b = 1): (A [in], w [rad/s])
_TABLE_7_3 = {
    1: ((0.10, 10.0), (0.10, 11.0), (0.05, 12.0)),
    2: ((0.25, 11.0), (0.15, 12.0), (0.10, 13.0)),
    3: ((0.25, 7.0), (0.20, 8.0), (0.10, 9.0)),
}


def _to_si(table: Mapping[int, Sequence[tuple[float, float, float]]]) -> dict[int, tuple[SineComponent, ...]]:
    """Convert rows of (A [in], w [rad/s], phi [rad]) to SineComponents in SI."""
    return {row: tuple(SineComponent(a_in * INCH, w, phi) for a_in, w, phi in terms) for row, terms in table.items()}


THESIS_TABLES: dict[str, dict[int, tuple[SineComponent, ...]]] = {
    "5.1": _to_si(_TABLE_5_1),
    "6.1": _to_si({r: tuple((b * a, w, 0.0) for b, a, w in ts) for r, ts in _TABLE_6_1.items()}),
    "7.2": _to_si({r: tuple((b * a, w, 0.0) for b, a, w in ts) for r, ts in _TABLE_7_2.items()}),
    "7.3": _to_si({r: tuple((a, w, 0.0) for a, w in ts) for r, ts in _TABLE_7_3.items()}),
}


def thesis_components(table: str, row: int) -> tuple[SineComponent, ...]:
    """Sine components of one row of a thesis excitation table, in SI units.

    Parameters
    ----------
    table : str
        Table number, one of ``"5.1"``, ``"6.1"``, ``"7.2"``, ``"7.3"``.
    row : int
        Row number (1-based, as in the thesis).

    Returns
    -------
    tuple of SineComponent
        Amplitudes [m], angular frequencies [rad/s], phases [rad]; pass to
        :func:`sum_of_sines`.

    Raises
    ------
    ValueError
        If the table or the row does not exist; the message lists valid ones.
    """
    if table not in THESIS_TABLES:
        raise ValueError(f"unknown thesis table {table!r}; valid tables: {', '.join(THESIS_TABLES)}")
    rows = THESIS_TABLES[table]
    if row not in rows:
        raise ValueError(f"thesis table {table} has no row {row!r}; valid rows: {', '.join(map(str, rows))}")
    return rows[row]


def swept_sine(
    t,
    amplitude: float,
    f_start: float,
    f_stop: float,
    sweep_time: float,
    spacing: str = "log",
) -> Signal:
    """Constant-amplitude sine sweep ``amplitude * sin(2 pi int f dt)``.

    The instantaneous frequency goes from ``f_start`` at t = 0 to ``f_stop``
    at ``t = sweep_time`` and is held at ``f_stop`` afterwards (and at
    ``f_start`` for t < 0), so the phase is continuous.

    Parameters
    ----------
    t : array_like
        Time [s].
    amplitude : float
        Amplitude [m].
    f_start, f_stop : float
        Start and stop frequency [Hz], both > 0.
    sweep_time : float
        Sweep duration [s], > 0.
    spacing : {"log", "linear"}, optional
        ``"log"``: exponential sweep, f = f_start (f_stop/f_start)^(t/T);
        ``"linear"``: f = f_start + (f_stop - f_start) t/T.

    Returns
    -------
    x, v : ndarray
        Displacement [m] and velocity [m/s].

    Raises
    ------
    ValueError
        On non-positive frequencies or sweep time, or unknown ``spacing``.
    """
    if f_start <= 0 or f_stop <= 0:
        raise ValueError(f"sweep frequencies must be > 0 Hz, got {f_start} and {f_stop}")
    if sweep_time <= 0:
        raise ValueError(f"sweep_time must be > 0 s, got {sweep_time}")
    if spacing not in ("log", "linear"):
        raise ValueError(f"unknown spacing {spacing!r}; valid: 'log', 'linear'")
    t = np.asarray(t, dtype=float)
    tau = np.clip(t, 0.0, sweep_time)
    if spacing == "linear":
        rate = (f_stop - f_start) / sweep_time  # Hz/s
        freq = f_start + rate * tau
        cycles = f_start * tau + 0.5 * rate * tau**2
    elif f_stop == f_start:
        freq = np.full_like(tau, f_start)
        cycles = f_start * tau
    else:
        log_ratio = np.log(f_stop / f_start)
        freq = f_start * np.exp(log_ratio * tau / sweep_time)
        cycles = (freq - f_start) * sweep_time / log_ratio
    cycles = cycles + f_start * np.minimum(t, 0.0) + f_stop * np.maximum(t - sweep_time, 0.0)
    phase = 2.0 * np.pi * cycles
    return amplitude * np.sin(phase), amplitude * 2.0 * np.pi * freq * np.cos(phase)


class SineExcitation(Excitation):
    type: Literal["sine"]
    amplitude: Length = Field(..., description="[m] displacement amplitude")
    frequency: AngularFrequency = Field(..., gt=0, description="[rad/s] angular frequency (a value in Hz is accepted)")
    phase: Angle = Field(0.0, description="[rad] phase at t = 0")

    def _generate(self, t, seed, base_dir):
        return sine(t, self.amplitude, self.frequency, self.phase)

    def words(self) -> str:
        return f"{self.amplitude * 1e3:.3g} mm sine at {self.frequency:.3g} rad/s ({self.frequency / (2 * np.pi):.3g} Hz)"


class SineComponentConfig(Strict):
    amplitude: Length = Field(..., description="[m]")
    frequency: AngularFrequency = Field(..., gt=0, description="[rad/s] (Hz accepted)")
    phase: Angle = Field(0.0, description="[rad]")


class SumOfSinesExcitation(Excitation):
    """Eq. 5.20 / 6.27: either a thesis table row or explicit components."""

    type: Literal["sum_of_sines"]
    table: Literal["5.1", "6.1", "7.2", "7.3"] | None = Field(None, description="a thesis table of sums of sines: 5.1, 6.1, 7.2 or 7.3")
    row: int | None = Field(None, ge=1, le=3, description="the table's row, 1-3")
    components: list[SineComponentConfig] | None = Field(
        None, description="instead of a table: `[{amplitude, frequency, phase}, ...]`, each in the units of `sine`"
    )
    scale: float = Field(1.0, description="[1] multiplies every amplitude")

    @model_validator(mode="after")
    def _one_source(self):
        if self.components is None and self.table is None:
            raise KeyedError("table", "expected either 'table' and 'row' (thesis Tables 5.1, 6.1, 7.2, 7.3) or 'components'")
        if self.components is None and self.row is None:
            raise KeyedError("row", f"expected the row (1-3) of thesis Table {self.table}")
        if self.components is not None and self.table is not None:
            raise KeyedError("components", "expected either 'table'/'row' or 'components', not both")
        return self

    def components_si(self) -> tuple[SineComponent, ...]:
        if self.components is not None:
            base = tuple(SineComponent(c.amplitude, c.frequency, c.phase) for c in self.components)
        elif self.table is None or self.row is None:
            raise ValueError("sum_of_sines: neither 'components' nor 'table' and 'row' (the validator requires one)")
        else:
            base = thesis_components(self.table, self.row)
        return tuple(SineComponent(c.amplitude * self.scale, c.omega, c.phase) for c in base)

    def _generate(self, t, seed, base_dir):
        return sum_of_sines(t, self.components_si())

    def words(self) -> str:
        source = f"Table {self.table} row {self.row} sum of sines" if self.table else f"sum of {len(self.components or ())} sines"
        rads = ", ".join(f"{c.omega:.3g}" for c in self.components_si())
        return f"{source} ({rads} rad/s)" + (f" x {self.scale:g}" if self.scale != 1 else "")


class SweptSineExcitation(Excitation):
    type: Literal["swept_sine"]
    amplitude: Length = Field(..., description="[m] displacement amplitude")
    f_start: Frequency = Field(0.5, gt=0, description="[Hz] start frequency (§4.2.2: 0.5 Hz)")
    f_stop: Frequency = Field(6.5, gt=0, description="[Hz] stop frequency (§4.2.2: 6.5 Hz)")
    sweep_time: Time = Field(..., gt=0, description="[s] time from f_start to f_stop")
    spacing: Literal["log", "linear"] = Field("log", description="`log` or `linear` frequency against time")

    def _generate(self, t, seed, base_dir):
        return swept_sine(t, self.amplitude, self.f_start, self.f_stop, self.sweep_time, self.spacing)

    def words(self) -> str:
        return f"{self.amplitude * 1e3:.3g} mm {self.spacing} swept sine {self.f_start:g}-{self.f_stop:g} Hz over {self.sweep_time:g} s"
