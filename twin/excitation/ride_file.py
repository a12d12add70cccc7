"""Measured ride files: a CSV record of time and displacement, resampled onto the run's time grid."""

from __future__ import annotations

from functools import lru_cache
from os import PathLike
from pathlib import Path
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..rig.params import Time
from ..util.units import INCH
from .base import Excitation, Signal

_TIME_UNITS = {"time": 1.0, "time_s": 1.0, "time_ms": 1e-3}  # -> s
_DISPLACEMENT_UNITS = {  # -> m
    "displacement": 1.0,
    "displacement_m": 1.0,
    "displacement_mm": 1e-3,
    "displacement_in": INCH,
}


class RideFileError(ValueError):
    """A ride file is missing, malformed, or does not cover the scenario."""


def _read_ride_file(path: str | PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Parse a ride CSV into (time [s], displacement [m]), read-only; see :func:`ride_file`.

    The parse is kept for the file as it is (its size and modification time): a scenario's inputs are checked
    when it is loaded and the file is read again when the run is built.
    """
    try:
        stat = Path(path).stat()
    except OSError as exc:
        raise RideFileError(f"{path}: cannot read ride file: {exc}") from exc
    return _parsed(str(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=4)
def _parsed(path: str, mtime_ns: int, size: int) -> tuple[np.ndarray, np.ndarray]:
    times, disps = _parse(path)
    times.flags.writeable = disps.flags.writeable = False
    return times, disps


def _parse(path: str) -> tuple[np.ndarray, np.ndarray]:
    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise RideFileError(f"{path}: cannot read ride file: {exc}") from exc
    time_unit, disp_unit = 1.0, 1.0
    times: list[float] = []
    disps: list[float] = []
    first = True
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{path}, line {lineno}"
        cells = [cell.strip() for cell in line.split(",")]
        if len(cells) != 2:
            raise RideFileError(f"{where}: expected 2 comma-separated columns (time, displacement), got {len(cells)}: {line!r}")
        if first and not _is_number(cells[0]):
            time_name, disp_name = (cell.lower() for cell in cells)
            if time_name not in _TIME_UNITS or disp_name not in _DISPLACEMENT_UNITS:
                raise RideFileError(
                    f"{where}: expected a header with time column one of "
                    f"{', '.join(_TIME_UNITS)} and displacement column one of "
                    f"{', '.join(_DISPLACEMENT_UNITS)}, got {line!r}"
                )
            time_unit, disp_unit = _TIME_UNITS[time_name], _DISPLACEMENT_UNITS[disp_name]
            first = False
            continue
        first = False
        try:
            time_i, disp_i = float(cells[0]) * time_unit, float(cells[1]) * disp_unit
        except ValueError:
            raise RideFileError(f"{where}: expected two numbers, got {line!r}") from None
        if not (np.isfinite(time_i) and np.isfinite(disp_i)):
            raise RideFileError(f"{where}: expected finite numbers, got {line!r}")
        if times and time_i <= times[-1]:
            raise RideFileError(f"{where}: expected strictly increasing time, but {time_i:g} s follows {times[-1]:g} s")
        times.append(time_i)
        disps.append(disp_i)
    if len(times) < 2:
        raise RideFileError(f"{path}: expected at least 2 data rows, found {len(times)}")
    return np.array(times), np.array(disps)


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def ride_file(path: str | PathLike, t, scale: float = 1.0, time_offset: float = 0.0) -> Signal:
    """Measured displacement record resampled onto ``t``.

    The file is CSV with two columns, time and displacement. Blank lines and
    lines starting with ``#`` are ignored. An optional first row is a header
    whose names select the units: time ``time`` or ``time_s`` [s], ``time_ms``
    [ms]; displacement ``displacement`` or ``displacement_m`` [m],
    ``displacement_mm`` [mm], ``displacement_in`` [in]. Without a header the
    columns are seconds and metres.

    Parameters
    ----------
    path : str or path-like
        CSV file.
    t : array_like, shape (n,)
        Scenario time [s], increasing.
    scale : float, optional
        Factor applied to the displacement [-].
    time_offset : float, optional
        File time at scenario t = 0 [s]: the file is sampled at
        ``t + time_offset``, so a positive offset skips the start of the record.

    Returns
    -------
    x : ndarray
        Displacement [m], linear interpolation of the record (``np.interp``).
    v : ndarray
        Velocity [m/s], ``np.gradient`` of ``x`` over ``t`` (zero if n < 2).

    Raises
    ------
    RideFileError
        If the file is missing or unreadable, malformed (message gives the
        path, line number and what was expected), has fewer than 2 rows, or
        does not cover ``t + time_offset``.
    """
    file_time, file_disp = _read_ride_file(path)
    t = np.asarray(t, dtype=float)
    query = t + time_offset
    t0, t1 = file_time[0], file_time[-1]
    tol = 1e-9 * (t1 - t0)  # forgive round-off in the scenario's time grid
    lo, hi = query.min(), query.max()
    if lo < t0 - tol or hi > t1 + tol:
        raise RideFileError(
            f"{path}: file covers [{t0:g}, {t1:g}] s but the scenario needs file times from {lo:g} s up to {hi:g} s (time_offset = {time_offset:g} s)"
        )
    x = scale * np.interp(query, file_time, file_disp)
    v = np.gradient(x, t) if t.size > 1 else np.zeros_like(x)
    return x, v


class RideFileExcitation(Excitation):
    type: Literal["ride_file"]
    path: str = Field(..., description="CSV time,displacement; relative to the scenario file")
    scale: float = Field(1.0, description="[1] multiplies the file's displacement")
    time_offset: Time = Field(0.0, description="[s] file time played at t = 0")
    whole: ClassVar[bool] = True  # the velocity is np.gradient over the whole grid, and the file is in memory anyway

    def _generate(self, t, seed, base_dir):
        path = Path(self.path)
        if not path.is_absolute():
            path = base_dir / path
        return ride_file(path, t, self.scale, self.time_offset)

    def words(self) -> str:
        return f"ride file {Path(self.path).name}" + (f" x {self.scale:g}" if self.scale != 1 else "")
