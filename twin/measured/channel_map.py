"""The channel map (TOML): which recorded channel is which twin quantity, in what unit, on what time base.

    rate = "1 kHz"            # optional: the grid the channels are resampled to (else the caller's: the control rate)
    time = "time"             # optional: a CSV/Parquet table's time column, when its name is not time, t, ...
    time_shift = "0.25 s"     # optional: the record time that is the twin's t = 0 (subtracted from every time)
    window = ["0 s", "30 s"]  # optional: the part used, in shifted time; the result's t = 0 is its start
    ambient = "14.7 psi"      # optional: the ambient pressure added to gauge pressures (default 101325 Pa)

    [channels.xd]             # a twin quantity: xd, xs, xr, ps, pr, valve_voltage, as (see QUANTITIES)
    channel = "Xd"            # the channel's name in the record
    unit = "in"               # the unit the recorded numbers are in (default: the unit the file declares)

    [channels.xs]
    channel = "Xs_sensor"
    sensitivity = "0.2 V/in"  # or: a transducer's output per unit of the quantity; the record holds volts
    offset = "0.1 V"          # subtracted first (in V with a sensitivity, else in the quantity's unit)

    [channels.ps]
    channel = "Ps"
    sensitivity = "0.016 V/psi"
    pressure = "gauge"        # ps, pr: gauge (ambient added) or absolute; psig/psia units say it themselves
    time_shift = "2 ms"       # optional, per channel: added to the map's (a channel logged late)
    scale = -1                # optional, per channel: a factor (a transducer mounted the other way round)

Every used channel must pass :meth:`twin.measured.base.RecordChannel.checked` (time strictly increasing, no NaN
gap, at least MIN_SAMPLES samples) and cover the window. Channels on other rates are resampled with
``scipy.signal.resample_poly`` (a polyphase FIR, Kaiser window beta = 10 (:data:`KAISER`), cut-off at the lower of the two Nyquist
frequencies: the anti-aliasing filter; the rate ratio as a fraction with denominator <= 1000), then linearly
interpolated onto the grid ``t = k / rate`` (a sub-sample shift). Everything wrong is a :class:`RecordError`
naming the map or the record file and the quantity or channel.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from ..util.units import GAUGE_UNITS, UnitError, to_si
from .base import Record, RecordChannel, RecordError, record_error

QUANTITIES: dict[str, tuple[str, str, str]] = {
    "xd": ("xd_m", "m", "achieved base (shaker table) displacement"),
    "xs": ("xs_m", "m", "carrier (sprung mass) displacement"),
    "xr": ("xr_m", "m", "air-spring stroke Xs - Xd"),
    "ps": ("ps_pa", "Pa", "air-spring pressure"),
    "pr": ("pr_pa", "Pa", "accumulator pressure"),
    "valve_voltage": ("valve_voltage_v", "V", "valve driver command voltage"),
    "as": ("as_m_s2", "m/s**2", "carrier acceleration"),
}
"""Twin quantity -> (the channel name it becomes, its SI unit, what it is)."""

AMBIENT = 101325.0  # Pa
TOP_KEYS = ("rate", "time", "time_shift", "window", "ambient", "channels", "description")
CHANNEL_KEYS = ("channel", "unit", "sensitivity", "offset", "pressure", "time_shift", "scale")
MAX_RATIO_DENOMINATOR = 1000
KAISER = ("kaiser", 10.0)
"""The anti-aliasing FIR's window in ``resample_poly``: beta 10 keeps the polyphase gain ripple below 3e-6 (scipy's default, 5, leaves 5e-4 when upsampling)."""
IRREGULAR = 0.01
"""A channel whose sample intervals differ from their median by more than this fraction is first interpolated onto a uniform grid."""


@dataclass(frozen=True)
class ChannelSpec:
    """One mapped quantity: where it is in the record and how its numbers become SI."""

    quantity: str
    channel: str
    unit: str | None = None  # the recorded numbers' unit (None: the file's)
    sensitivity: float | None = None  # V per SI unit of the quantity
    offset: float = 0.0  # V with a sensitivity, else SI
    gauge: bool | None = None  # pressures: True gauge, False absolute
    time_shift: float = 0.0  # s, added to the map's
    scale: float = 1.0


@dataclass(frozen=True)
class ChannelMap:
    """A loaded channel map (:func:`load`); :meth:`apply` turns a record into :class:`Measured`. ``quantities``: the
    twin quantities it may name (:data:`QUANTITIES`, or a network rig's: :mod:`twin.measured.rig_quantities`)."""

    source: str
    channels: dict[str, ChannelSpec]
    rate: float | None = None
    time: str | None = None
    time_shift: float = 0.0
    window: tuple[float, float | None] = (0.0, None)
    ambient: float = AMBIENT
    quantities: dict[str, tuple[str, str, str]] = field(default_factory=lambda: dict(QUANTITIES))

    def apply(self, record: Record, rate: float | None = None) -> Measured:
        """The mapped channels of ``record`` in SI on the grid ``t = k / rate`` over the window (``rate`` [Hz] wins over the map's)."""
        rate = rate if rate is not None else self.rate
        if rate is None:
            raise record_error(self.source, "rate", 'expected a target rate (rate = "1 kHz" in the map, or the scenario\'s control rate)')
        used = {
            q: (spec, _shifted(record.channel(spec.channel).checked(record.path), self.time_shift + spec.time_shift))
            for q, spec in self.channels.items()
        }
        start, end = self.window
        last = min(ch.time[-1] for _, ch in used.values())
        end = last if end is None else end
        for quantity, (spec, ch) in used.items():
            period = 1.0 / ch.rate
            if ch.time[0] > start + period or (self.window[1] is not None and ch.time[-1] < end - period):
                raise record_error(
                    record.path,
                    spec.channel,
                    f"expected the channel ({quantity}) to cover the window {start:g} to {end:g} s (shifted time), it covers {ch.time[0]:.6g} to {ch.time[-1]:.6g} s",
                )
        n = int(math.floor((end - start) * rate * (1 + 1e-12))) + 1
        if n < 2 or end <= start:
            raise record_error(
                record.path, "", f"expected a window of at least two samples at {rate:g} Hz, got {start:g} to {end:g} s (a record too short)"
            )
        grid = start + np.arange(n) / rate
        grid[-1] = min(grid[-1], end)
        channels = {"t_s": grid - start}
        units = {"t_s": "s"}
        origins = {}
        for quantity, (spec, ch) in used.items():
            name, si, _ = self.quantities[quantity]
            gain, constant = self._conversion(record, spec, ch)
            channels[name] = resample(ch, grid) * gain + constant
            units[name] = si
            origins[name] = spec.channel
        return Measured(
            t_s=channels["t_s"],
            channels=channels,
            units=units,
            rate=float(rate),
            t0=self.time_shift + start,
            source={
                "record": str(record.path),
                "sha256": record.sha256,
                "format": record.format,
                "synthetic": record.synthetic,
                "map": self.source,
                "channels": origins,
            },
        )

    def _conversion(self, record: Record, spec: ChannelSpec, ch: RecordChannel) -> tuple[float, float]:
        """(gain, constant): SI = gain * recorded + constant."""
        _, si, _ = self.quantities[spec.quantity]
        if spec.sensitivity is not None:
            volts = _unit_factor(record.path, spec.channel, ch.unit or "V", "V", f"a voltage (the map gives a sensitivity for {spec.quantity})")
            gain, constant = volts / spec.sensitivity, -spec.offset / spec.sensitivity
        else:
            unit = spec.unit if spec.unit is not None else ch.unit
            if not unit:
                raise record_error(
                    record.path,
                    spec.channel,
                    f"the file declares no unit for it: give unit = ... or sensitivity = ... for {spec.quantity} in the map",
                )
            gain = _unit_factor(
                self.source if spec.unit is not None else record.path,
                spec.quantity if spec.unit is not None else spec.channel,
                unit,
                si,
                spec.quantity,
            )
            if spec.unit is not None and ch.unit:
                try:
                    declared = to_si(f"1 {ch.unit}", si)
                except UnitError:
                    declared = None  # a unit pint cannot read: the map's stands
                if declared is not None and not math.isclose(declared, gain, rel_tol=1e-9):
                    raise record_error(
                        record.path, spec.channel, f"unit mismatch: the file declares {ch.unit!r}, the map says {spec.unit!r} for {spec.quantity}"
                    )
                if declared is None and _dimension_differs(ch.unit, si):
                    raise record_error(
                        record.path, spec.channel, f"unit mismatch: the file declares {ch.unit!r}, not a unit of {si} ({spec.quantity})"
                    )
            constant = -spec.offset
        gauge = spec.gauge
        if si == "Pa" and gauge is None:
            gauge = bool(GAUGE_UNITS.search(spec.unit or ch.unit or ""))
        return gain * spec.scale, constant * spec.scale + (self.ambient if gauge else 0.0)


@dataclass
class Measured:
    """A record mapped onto the twin's quantities: SI arrays on one uniform grid.

    Attributes
    ----------
    t_s : the grid [s], from 0 (the window's start) every 1/rate
    channels : ``{"t_s": ..., "xs_m": ..., "ps_pa": ...}`` (names and SI units as the twin's channels; ``as_m_s2``)
    units : SI unit of each channel
    rate : the grid's rate [Hz]
    t0 : record time [s] of t = 0 (the map's time_shift plus the window's start)
    source : provenance: record path, sha256, format, synthetic, map, the recorded channel of each quantity
    """

    t_s: np.ndarray
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    rate: float
    t0: float
    source: dict[str, Any] = field(default_factory=dict)


def _dimension_differs(unit: str, si: str) -> bool:
    from ..util.units import registry

    try:
        return registry().Quantity(1.0, unit).dimensionality != registry().Quantity(1.0, si).dimensionality
    except Exception:  # pint's errors on a name it does not know are of several types
        return False


def _unit_factor(where: str | Path, key: str, unit: str, si: str, what: str) -> float:
    """SI value of one ``unit``, as :func:`twin.util.units.to_si` reads ``"1 <unit>"``; a RecordError on a unit of another dimension."""
    try:
        factor = to_si(f"1 {unit}", si)
    except UnitError as err:
        raise record_error(where, key, f"unit mismatch: expected {what} in a unit of {si}, got {unit!r} ({err})") from None
    if factor == 0.0:
        raise record_error(where, key, f"expected a unit with a non-zero size, got {unit!r}")
    return factor


def _shifted(ch: RecordChannel, shift: float) -> RecordChannel:
    return RecordChannel(ch.name, ch.time - shift, ch.values, ch.unit) if shift else ch


def resample(ch: RecordChannel, grid: np.ndarray) -> np.ndarray:
    """``ch`` (checked, shifted) on ``grid`` [s] (uniform): anti-aliased by resample_poly to the grid's rate, then interpolated."""
    from scipy.signal import resample_poly

    t, v = ch.time, ch.values
    dt = np.diff(t)
    median = float(np.median(dt))
    if np.max(np.abs(dt - median)) > IRREGULAR * median:  # irregular sampling: onto a uniform grid at the median rate first
        t = t[0] + np.arange(int((t[-1] - t[0]) / median) + 1) * median
        v = np.interp(t, ch.time, ch.values)
    rate_in = 1.0 / median
    rate_out = 1.0 / float(grid[1] - grid[0]) if grid.size > 1 else rate_in
    ratio = Fraction(rate_out / rate_in).limit_denominator(MAX_RATIO_DENOMINATOR)
    if ratio != 1 and ratio.numerator > 0:
        v = resample_poly(v, ratio.numerator, ratio.denominator, window=KAISER, padtype="line")
        t = t[0] + np.arange(v.size) * (median * ratio.denominator / ratio.numerator)
    return np.interp(grid, t, v)


def load(path: str | Path, quantities: dict[str, tuple[str, str, str]] | None = None) -> ChannelMap:
    """Read and check a channel map file (naming ``quantities``, default :data:`QUANTITIES`); RecordError naming the file and the key on anything wrong."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise record_error(path, "", "no such channel map file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise record_error(path, "", f"cannot read the channel map: {getattr(err, 'strerror', None) or err}") from None
    return loads(text, str(path), quantities)


def loads(text: str, source: str = "<map>", quantities: dict[str, tuple[str, str, str]] | None = None) -> ChannelMap:
    """A channel map from TOML text (``source`` names it in messages)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise record_error(source, "", f"expected TOML: {err}") from None
    except RecursionError:
        raise record_error(source, "", "expected TOML, got tables or arrays nested too deep") from None
    return from_dict(data, source, quantities)


def from_dict(data: dict[str, Any], source: str = "<map>", quantities: dict[str, tuple[str, str, str]] | None = None) -> ChannelMap:
    """A channel map from a parsed TOML table, naming ``quantities`` (default :data:`QUANTITIES`, the single-spring rig's)."""
    known = dict(QUANTITIES) if quantities is None else quantities
    _no_unknown(source, "", data, TOP_KEYS)
    channels = data.get("channels")
    if not isinstance(channels, dict) or not channels:
        raise record_error(source, "channels", f"expected a table [channels.<quantity>] for at least one of {', '.join(known)}")
    specs = {}
    for quantity, table in channels.items():
        key = f"channels.{quantity}"
        if quantity not in known:
            close = difflib.get_close_matches(quantity, list(known), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise record_error(source, key, f"unknown twin quantity{hint}; expected one of {', '.join(known)}")
        if not isinstance(table, dict):
            raise record_error(source, key, f'expected a table with channel = "<name in the record>", got {_show(table)}')
        specs[quantity] = _spec(source, quantity, table, known[quantity][1])
    window = data.get("window", None)
    if window is None:
        span: tuple[float, float | None] = (0.0, None)
    elif isinstance(window, list) and len(window) == 2:
        lo, hi = (_quantity(source, f"window[{i}]", w, "s") for i, w in enumerate(window))
        if not hi > lo:
            raise record_error(source, "window", f"expected [start, end] with end after start, got {lo:g} to {hi:g} s")
        span = (lo, hi)
    else:
        raise record_error(source, "window", f'expected [start, end], two times such as ["0 s", "30 s"], got {_show(window)}')
    rate = _quantity(source, "rate", data["rate"], "Hz") if "rate" in data else None
    if rate is not None and not rate > 0:
        raise record_error(source, "rate", f"expected a positive rate, got {rate:g} Hz")
    time = data.get("time")
    if time is not None and not (isinstance(time, str) and time):
        raise record_error(source, "time", f"expected the name of the time column, got {_show(time)}")
    ambient = _quantity(source, "ambient", data.get("ambient", AMBIENT), "Pa", absolute=True)
    if not ambient > 0:
        raise record_error(source, "ambient", f"expected a positive absolute pressure, got {ambient:g} Pa")
    return ChannelMap(source, specs, rate, time, _quantity(source, "time_shift", data.get("time_shift", 0.0), "s"), span, ambient, dict(known))


def _spec(source: str, quantity: str, table: dict[str, Any], si: str) -> ChannelSpec:
    key = f"channels.{quantity}"
    _no_unknown(source, key, table, CHANNEL_KEYS)
    channel = table.get("channel")
    if not isinstance(channel, str) or not channel:
        raise record_error(source, f"{key}.channel", f"expected the channel's name in the record, got {_show(channel)}")
    unit = table.get("unit")
    if unit is not None:
        if not isinstance(unit, str) or not unit.strip():
            raise record_error(source, f"{key}.unit", f'expected a unit such as "in" or "psi", got {_show(unit)}')
        _unit_factor(source, f"{key}.unit", unit, si, quantity)
    sensitivity = None
    if "sensitivity" in table:
        if unit is not None:
            raise record_error(source, key, "expected unit or sensitivity, not both (with a sensitivity the record holds volts)")
        sensitivity = _quantity(source, f"{key}.sensitivity", table["sensitivity"], f"V/({si})")
        if not (sensitivity != 0 and math.isfinite(sensitivity)):
            raise record_error(source, f"{key}.sensitivity", f"expected a non-zero sensitivity, got {_show(table['sensitivity'])}")
    offset = _quantity(source, f"{key}.offset", table.get("offset", 0.0), "V" if sensitivity is not None else si)
    gauge = None
    if "pressure" in table:
        if si != "Pa":
            raise record_error(source, f"{key}.pressure", f"only for pressures, not {quantity}")
        if table["pressure"] not in ("gauge", "absolute"):
            raise record_error(source, f"{key}.pressure", f'expected "gauge" or "absolute", got {_show(table["pressure"])}')
        gauge = table["pressure"] == "gauge"
        if unit is not None and GAUGE_UNITS.search(unit) and not gauge:
            raise record_error(source, f"{key}.pressure", f'the unit {unit!r} is a gauge unit, but pressure = "absolute"')
    elif si == "Pa" and not (unit is not None and (GAUGE_UNITS.search(unit) or unit.strip().endswith("psia"))):
        raise record_error(source, f"{key}.pressure", 'expected pressure = "gauge" or "absolute" (the twin\'s pressures are absolute)')
    scale = table.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not math.isfinite(scale) or scale == 0:
        raise record_error(source, f"{key}.scale", f"expected a non-zero finite number, got {_show(scale)}")
    return ChannelSpec(
        quantity, channel, unit, sensitivity, offset, gauge, _quantity(source, f"{key}.time_shift", table.get("time_shift", 0.0), "s"), float(scale)
    )


def _quantity(source: str, key: str, value: Any, unit: str, absolute: bool = False) -> float:
    try:
        return to_si(value, unit, absolute=absolute)
    except UnitError as err:
        raise record_error(source, key, str(err)) from None


def _no_unknown(source: str, prefix: str, table: dict[str, Any], known: tuple[str, ...]) -> None:
    for name in table:
        if name not in known:
            where = f"{prefix}.{name}" if prefix else name
            raise record_error(source, where, f"unknown key; expected one of {', '.join(known)}")


def _show(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


__all__ = ["QUANTITIES", "ChannelMap", "ChannelSpec", "Measured", "RecordError", "load", "loads", "from_dict", "resample"]
