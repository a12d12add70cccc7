"""Commanded base-displacement signals for the hydraulic shaker.

Every generator takes a time vector ``t`` [s] and returns ``(x, v)``: the
commanded base displacement Xd(t) [m] and its velocity [m/s], both arrays of
the same shape as ``t``. Velocities are analytic wherever the signal has a
closed form; only the measured ride file is differentiated numerically.

Pure NumPy; SI units throughout the API. The thesis tables store their raw
numbers (amplitudes in inches) and are converted to SI in one place.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from .units import INCH

Signal = tuple[np.ndarray, np.ndarray]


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


def _to_si(table: dict[int, tuple[tuple[float, float, float], ...]]):
    """Convert rows of (A [in], w [rad/s], phi [rad]) to SineComponents in SI."""
    return {
        row: tuple(SineComponent(a_in * INCH, w, phi) for a_in, w, phi in terms)
        for row, terms in table.items()
    }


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
        raise ValueError(
            f"unknown thesis table {table!r}; valid tables: {', '.join(THESIS_TABLES)}"
        )
    rows = THESIS_TABLES[table]
    if row not in rows:
        raise ValueError(
            f"thesis table {table} has no row {row!r}; valid rows: {', '.join(map(str, rows))}"
        )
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


def _raised_cosine(t: np.ndarray, duration: float) -> Signal:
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
    w, dw = _raised_cosine(np.asarray(t, dtype=float) - t_step, rise_time)
    return amplitude * w, amplitude * dw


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
    return _raised_cosine(t, ramp_time)[0]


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
    w, dw = _raised_cosine(np.asarray(t, dtype=float), ramp_time)
    return w * x, w * v + dw * x


# --- Measured ride files ------------------------------------------------------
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
    """Parse a ride CSV into (time [s], displacement [m]); see :func:`ride_file`."""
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
            raise RideFileError(
                f"{where}: expected 2 comma-separated columns (time, displacement), "
                f"got {len(cells)}: {line!r}"
            )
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
            raise RideFileError(
                f"{where}: expected strictly increasing time, but {time_i:g} s "
                f"follows {times[-1]:g} s"
            )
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
            f"{path}: file covers [{t0:g}, {t1:g}] s but the scenario needs file "
            f"times from {lo:g} s up to {hi:g} s (time_offset = {time_offset:g} s)"
        )
    x = scale * np.interp(query, file_time, file_disp)
    v = np.gradient(x, t) if t.size > 1 else np.zeros_like(x)
    return x, v


# --- ISO 8608 random road -----------------------------------------------------
ISO8608_N0 = 0.1  # reference spatial frequency [cycles/m]
# Geometric-mean displacement PSD Gd(n0) of each road class [m^3]
ISO8608_GD_N0: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}
_ISO8608_DEFAULT_COMPONENTS = 2000
_CHUNK = 2048  # time samples per block in _equispaced_cosines


def iso8608_road(
    t,
    road_class: str,
    speed: float,
    seed,
    n_min: float = 0.011,
    n_max: float = 2.83,
    waviness: float = 2.0,
    n_components: int | None = None,
) -> Signal:
    """ISO 8608 random road profile as seen by a wheel driving at ``speed``.

    The displacement PSD is ``Gd(n) = Gd(n0) (n / n0)^(-waviness)`` with
    n0 = 0.1 cycles/m and ``Gd(n0)`` from :data:`ISO8608_GD_N0`. The profile
    is a sum of cosines ``sqrt(2 Gd(n_i) dn) cos(2 pi n_i speed t + phi_i)``
    at the midpoints n_i of ``n_components`` equal bins of width dn over
    [n_min, n_max], with phases phi_i uniform on [0, 2 pi) from
    ``np.random.default_rng(seed)``. Its variance is therefore
    ``sum Gd(n_i) dn``, the midpoint rule for the integral of Gd.

    Parameters
    ----------
    t : array_like
        Time [s]; the wheel is at road position ``speed * t``.
    road_class : str
        ISO 8608 class ``"A"`` to ``"H"`` (case-insensitive).
    speed : float
        Vehicle speed [m/s], > 0.
    seed : int or numpy seed
        Seed for the phases; the same seed gives the same road.
    n_min, n_max : float, optional
        Spatial frequency band [cycles/m], 0 < n_min < n_max.
    waviness : float, optional
        PSD exponent w [-].
    n_components : int, optional
        Number of cosines; default 2000. The profile repeats every
        ``n_components / (n_max - n_min)`` m (about 710 m by default).

    Returns
    -------
    x, v : ndarray
        Displacement [m] and analytic velocity [m/s].

    Raises
    ------
    ValueError
        On an unknown class (message lists the valid ones), ``speed <= 0``,
        ``n_min <= 0``, ``n_min >= n_max`` or ``n_components < 1``.
    """
    key = str(road_class).upper()
    if key not in ISO8608_GD_N0:
        raise ValueError(
            f"unknown ISO 8608 road class {road_class!r}; valid classes: "
            f"{', '.join(ISO8608_GD_N0)}"
        )
    if speed <= 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    if not 0 < n_min < n_max:
        raise ValueError(f"need 0 < n_min < n_max [cycles/m], got n_min={n_min}, n_max={n_max}")
    n = _ISO8608_DEFAULT_COMPONENTS if n_components is None else int(n_components)
    if n < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    dn = (n_max - n_min) / n
    n_i = n_min + dn * (np.arange(n) + 0.5)
    gd = ISO8608_GD_N0[key] * (n_i / ISO8608_N0) ** (-waviness)
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, n)
    return _equispaced_cosines(
        np.asarray(t, dtype=float),
        omega0=2.0 * np.pi * n_i[0] * speed,
        d_omega=2.0 * np.pi * dn * speed,
        amplitude=np.sqrt(2.0 * gd * dn),
        phase=phases,
    )


def _equispaced_cosines(
    t: np.ndarray, omega0: float, d_omega: float, amplitude: np.ndarray, phase: np.ndarray
) -> Signal:
    """``x = sum_i a_i cos(w_i t + phi_i)`` with ``w_i = omega0 + i d_omega``, and dx/dt.

    Splitting the index as i = p K + q (K ~ sqrt(N)) factors
    ``exp(j w_i t) = exp(j (omega0 + p K d_omega) t) * exp(j q d_omega t)``, so
    each time sample needs only about 2 sqrt(N) complex powers (``np.vander``)
    and the O(N) remainder is a matrix product, instead of N cosines.
    """
    n = amplitude.size
    k = int(np.ceil(np.sqrt(n)))
    p = -(-n // k)
    c = np.zeros(p * k, dtype=complex)
    c[:n] = amplitude * np.exp(1j * phase)
    omega = omega0 + d_omega * np.arange(p * k)
    # Columns: p blocks of displacement coefficients, then p blocks for the
    # velocity (d/dt multiplies each term by j w_i); Re(...) gives x and v.
    coef = np.concatenate([c, 1j * omega * c]).reshape(2 * p, k).T  # (k, 2p)
    flat = t.ravel()
    x = np.empty_like(flat)
    v = np.empty_like(flat)
    for start in range(0, flat.size, _CHUNK):
        tc = flat[start : start + _CHUNK]
        inner = np.vander(np.exp(1j * d_omega * tc), k, increasing=True)  # (L, k)
        outer = np.exp(1j * omega0 * tc)[:, None] * np.vander(
            np.exp(1j * k * d_omega * tc), p, increasing=True
        )  # (L, p)
        blocks = (inner @ coef).reshape(tc.size, 2, p)
        xv = np.einsum("lsp,lp->sl", blocks, outer).real
        x[start : start + _CHUNK] = xv[0]
        v[start : start + _CHUNK] = xv[1]
    return x.reshape(t.shape), v.reshape(t.shape)
