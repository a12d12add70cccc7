"""Rig and model parameters: one typed tree, SI units, each value with its source.

Every field can be overridden from a scenario's ``[rig]`` table or with
``--set rig.<group>.<name>=<value>`` (bare SI number or a quantity string such
as ``"10 gal"``). The values written below are the built-in set; their provenance is in each field's ``source``
and in the parameter table of docs/thesis.md.

Calibrated values: ``twin/data/calibrated.toml`` (written by ``twin calibrate``) holds the values fitted to the
thesis's measurements (the targets of twin/analysis/targets.py), each with the target it was fitted to, the date
and the cost. When it is enabled (its ``enabled = true``) its values are the fields' defaults, read once at import
from the package's own file (:data:`SHIPPED_CALIBRATION`): ``RigParams()`` built anywhere is the set a default
run uses, and :func:`parameter_table` shows each calibrated value with its provenance. Each field keeps its
built-in value (the thesis's, or the twin's reading) as ``built_in`` beside its unit and source.

Another set is chosen explicitly, never inside a validator: ``RigParams.build(data, calibration=False)`` (the
built-in values), ``calibration=path`` (a parameter file, ``twin fit`` writes them), or ``None`` for what the
environment variable ``TWIN_CALIBRATION`` (on, off or a file) and the file's flag say at that call
(:func:`calibration_choice`); the scenario loader does the same for a scenario's ``[rig]`` table
(:func:`on_parameter_set`). A scenario's ``[rig]`` table and ``--set`` win over any set.
"""

from __future__ import annotations

import math
import os
import tomllib
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any, cast

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from ..util import environment
from ..util.atomic import write_text
from ..util.schema import STRICT, KeyedError
from ..util.units import GALLON, INCH, PSI, to_si

STANDARD_GRAVITY = 9.80665  # m/s^2
KGF = 9.80665  # N per kgf


def in_si(unit: str, allow_infinite: bool = False, absolute: bool = False) -> BeforeValidator:
    """The validator of a float field in the SI unit ``unit`` that also accepts quantity strings (``"0.3 in"``), for
    ``Annotated[float, in_si("m")]`` (``absolute``: no gauge pressure units; ``allow_infinite``: ``inf`` is a value)."""
    return BeforeValidator(lambda value: to_si(value, unit, allow_infinite, absolute))


Length = Annotated[float, in_si("m")]
Area = Annotated[float, in_si("m**2")]
Volume = Annotated[float, in_si("m**3")]
Mass = Annotated[float, in_si("kg")]
Force = Annotated[float, in_si("N")]
Pressure = Annotated[float, in_si("Pa")]
AbsolutePressure = Annotated[float, in_si("Pa", absolute=True)]
Temperature = Annotated[float, in_si("K")]
Time = Annotated[float, in_si("s")]
TimeOrInfinite = Annotated[float, in_si("s", allow_infinite=True)]
Frequency = Annotated[float, in_si("Hz")]
Voltage = Annotated[float, in_si("V")]
Damping = Annotated[float, in_si("N*s/m")]
Viscosity = Annotated[float, in_si("Pa*s")]
PerSecond = Annotated[float, in_si("1/s")]
PerVolt = Annotated[float, in_si("1/V")]
Dimensionless = Annotated[float, in_si("1")]
SpecificGasConstant = Annotated[float, in_si("J/(kg*K)")]
VoltsPerMetre = Annotated[float, in_si("V/m")]
VoltsPerPascal = Annotated[float, in_si("V/Pa")]
LaminarResistance = Annotated[float, in_si("Pa*s/m**3")]


def param(default: Any, unit: str, source: str, **constraints) -> Any:
    """A parameter field: default value, its SI unit and where it came from."""
    return Field(default, description=f"[{unit}] {source}", json_schema_extra={"unit": unit, "source": source}, **constraints)


# The span a value of each unit can have on a rig of any sensible build, orders of magnitude wider than this one's
# (lower end: for the strictly positive parameters only). Beyond it a value is a typo or a wrong unit, and it would
# overflow or underflow the parts' arithmetic (a 1e77 m pipe) instead of simulating anything.
PLAUSIBLE_SPAN: dict[str, tuple[float, float]] = {
    "m": (1e-6, 100.0),
    "m^2": (1e-8, 100.0),
    "m^3": (1e-9, 1e3),
    "kg": (1e-3, 1e6),
    "N": (1e-3, 1e9),
    "N*s/m": (1e-3, 1e10),
    "Pa": (1.0, 1e9),
    "Pa*s/m^3": (1e-3, 1e15),
    "Pa*s": (1e-9, 1e3),
    "V": (1e-6, 1e3),
    "Hz": (1e-6, 1e6),
    "1/s": (1e-6, 1e6),
    "1/V": (1e-6, 1e3),
    "J/(kg*K)": (1.0, 1e6),
    "K": (1.0, 1e4),
    "s": (1e-9, 1e9),
    "V/m": (1e-6, 1e9),
    "V/Pa": (1e-12, 1.0),
    "1": (1e-9, 1e6),
}


class Group(BaseModel):
    model_config = ConfigDict(**STRICT, validate_assignment=True, frozen=False)

    @model_validator(mode="after")
    def _within_plausible_span(self) -> Group:
        """Every quantity inside :data:`PLAUSIBLE_SPAN` of its unit (magnitude; the lower end for positive-only fields)."""
        for name, field in type(self).model_fields.items():
            extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
            value = getattr(self, name)
            if not isinstance(value, float) or math.isinf(value) or str(extra.get("unit")) not in PLAUSIBLE_SPAN:
                continue
            low, high = PLAUSIBLE_SPAN[str(extra["unit"])]
            positive = any(getattr(m, "gt", None) is not None for m in field.metadata)
            if abs(value) > high or (positive and value < low):
                span = f"{low:g} to {high:g}" if positive else f"-{high:g} to {high:g}"
                raise KeyedError(name, f"expected a value from {span} {extra['unit']} (a rig of any sensible build), got {value:.6g} {extra['unit']}")
        return self


class CarrierParams(Group):
    mass: Mass = param(229.6, "kg", "thesis Table 3.1 (carrier + steel plates, ~506 lb)", gt=0)
    guide_friction: Force = param(6.0, "N", "assumed: linear ball bushings in pillow blocks (Coulomb, on the carrier's absolute motion)", ge=0)


class SpringParams(Group):
    aeff0: Area = param(0.0058, "m^2", "thesis Table 3.1, Aeff at nominal height", gt=0)
    aeff_slope: Length = param(
        -0.021, "m", "dAeff/dXr: one geometric slope that gives both Table 2.3 stiffnesses (closed 2.5e4, open 0.93e4 N/m); twin reading"
    )
    volume0: Volume = param(1.33e-3, "m^3", "thesis Table 3.1, Vs at nominal height", gt=0)
    dvdx: Area = param(0.0058, "m^2", "dVs/dXr = Aeff (piston relation; twin reading). Table 3.1 says 0.0042, Table 2.2 0.0050", gt=0)
    stroke: Length = param(2 * INCH, "m", "Firestone 1102-0074 datasheet: +-2 in from nominal", gt=0)
    nominal_height: Length = param(4 * INCH, "m", "Firestone 1102-0074 datasheet: 4 in design height", gt=0)
    bag_damping: Damping = param(186.0, "N*s/m", "Table 5.2 fit C(A) = c0 + k/A: c0 * m_s (viscous bag loss, on Xr)", ge=0)
    bag_friction: Force = param(
        12.0,
        "N",
        "Table 5.2 fit C(A) = c0 + k/A: total Coulomb force 18 N (k = 16 Ff wn / (pi K), settling-time reading) less the guide friction; bag hysteresis on Xr",
        ge=0,
    )
    max_pressure_gauge: Pressure = param(125 * PSI, "Pa", "Firestone datasheet: 125 psi maximum", gt=0)


class AccumulatorParams(Group):
    volume: Volume = param(5 * GALLON, "m^3", "thesis §4.2.1: 5 gal (Table 3.1: 0.0189 m^3)", gt=0)


class PipeParams(Group):
    length: Length = param(47 * INCH, "m", "thesis §4.2.1: 47 in PVC pipe", gt=0)
    diameter: Length = param(0.0095, "m", "thesis Table 3.1: Dp", gt=0)
    friction_factor: Dimensionless = param(0.02, "1", "assumed: Darcy factor of smooth pipe at Re ~ 1e5", ge=0)
    minor_loss: Dimensionless = param(1.5, "1", "assumed: entry + exit loss coefficients", ge=0)
    valve_position: Dimensionless = param(0.5, "1", "assumed: fraction of the pipe volume on the air-spring side of the valve", ge=0, le=1)


class ValveParams(Group):
    orifice_diameter: Length = param(0.375 * INCH, "m", "IQ Valves 203319: orifice 0 to 0.375 in", gt=0)
    discharge_coefficient: Dimensionless = param(
        0.02,
        "1",
        "built-in value (calibration off): keeps the 10.5-11 rad/s resonance at 5-8 V as Fig. 4.11 shows (a bare sharp-edged bore, 0.6, would not)",
        gt=0,
        le=1,
    )
    laminar_resistance: LaminarResistance = param(
        0.0,
        "Pa*s/m^3",
        "valve passage's loss linear in the volume flow at full opening, in series with the orifice, scaled 1/opening (empirical: the gap's Reynolds number is ~1e4, not laminar); 0 = none (the calibration fits it to the swept-sine ID)",
        ge=0,
    )
    crack_voltage: Voltage = param(4.0, "V", "thesis §2.1.4: starts to open at 4 V")
    full_voltage: Voltage = param(9.0, "V", "thesis §2.1.4: fully open at 9 V")
    bandwidth: Frequency = param(5.0, "Hz", "assumed: first-order lag of the solenoid and driver (thesis §7.3 bandwidth limit)", gt=0)
    rate_limit: PerSecond = param(20.0, "1/s", "assumed: full stroke in 50 ms", gt=0)
    max_pressure_gauge: Pressure = param(120 * PSI, "Pa", "IQ Valves 203319: 120 psi maximum", gt=0)


class GasParams(Group):
    gas_constant: SpecificGasConstant = param(287.058, "J/(kg*K)", "thesis Table 3.1", gt=0)
    gamma: Dimensionless = param(1.4, "1", "air, heat-capacity ratio", gt=1)
    temperature: Temperature = param(293.15, "K", "thesis Table 3.1; also the wall temperature", gt=0)
    ambient_pressure: AbsolutePressure = param(101325.0, "Pa", "standard atmosphere (Table 3.1: 71.2 - 56.5 = 14.7 psi)", gt=0)
    viscosity: Viscosity = param(1.8e-5, "Pa*s", "air at 20 degC", gt=0)


class ThermalParams(Group):
    time_constant: TimeOrInfinite = param(
        10.0, "s", "assumed: wall heat-exchange time constant; 0 = isothermal, inf = adiabatic", ge=0, allow_inf_nan=True
    )


class ShakerParams(Group):
    table_mass: Mass = param(45.0, "kg", "assumed: platen + rod", gt=0)
    bandwidth: Frequency = param(20.0, "Hz", "assumed: -3 dB of the servo-hydraulic position loop", gt=0)
    force_limit: Force = param(20000.0, "N", "assumed: supply pressure x piston area", gt=0)
    servo_damping: Damping = param(
        2.0e5, "N*s/m", "assumed: servo valve + cylinder force per velocity error (position gain = this x 2 pi bandwidth)", gt=0
    )
    velocity_feedforward: Dimensionless = param(0.0, "1", "assumed: 0 = pure position loop (achieved motion lags the command)", ge=0, le=1)
    stroke: Length = param(
        3 * INCH,
        "m",
        "assumed: +-3 in from mid-stroke, a typical servo cylinder of a single-axis rig of this class (the thesis gives none; its tests "
        "command at most 1.1 in); a commanded base motion beyond it is refused",
        gt=0,
    )


class SensorParams(Group):
    position_sensitivity: VoltsPerMetre = param(0.2 / INCH, "V/m", "thesis §4.2.1: Celesco PT1DC, 0.2 V/in", gt=0)
    pressure_sensitivity: VoltsPerPascal = param(0.016 / PSI, "V/Pa", "thesis §4.2.1: MSP-300, 0.016 V/psi (gauge)", gt=0)
    noise_rms: Voltage = param(0.002, "V", "assumed: transducer + cable noise", ge=0)
    adc_bits: int = Field(16, description="[1] dSPACE DS1105 A/D resolution (0 = no quantization)", ge=0, le=32)
    adc_range: Voltage = param(10.0, "V", "dSPACE DS1105: +-10 V input range", gt=0)


class ThesisModelParams(Group):
    """Parameters used only by the ``thesis`` model (Eq. 3.25 family)."""

    volume0: Volume = param(
        1.33e-3, "m^3", "thesis Table 3.1: Vs at nominal height (the thesis model's own, as published; spring.volume0 is the physical model's)", gt=0
    )
    ab: Area = param(0.0042, "m^2", "thesis Table 3.1: dVs/dXr", gt=0)
    lc: Length = param(-0.0093, "m", "thesis §2.1.4: dAeff/dXr, valve closed")
    lo: Length = param(-0.025, "m", "thesis §2.1.4: dAeff/dXr, valve open")
    viscosity: Viscosity = param(0.17e-5 * KGF, "Pa*s", "thesis Table 3.1: 0.17e-5 kgf s/m^2 read as 1.67e-5 Pa s", gt=0)
    kcr_slope: PerVolt = param((0.55 + 0.53 + 0.49) / 3, "1/V", "thesis Table 7.1: mean slope of Kcr = g(V)")
    kcr_offset: Dimensionless = param((-2.2 - 2.5 - 2.2) / 3, "1", "thesis Table 7.1: mean offset of Kcr = g(V)")


class OperatingParams(Group):
    spring_pressure: AbsolutePressure | None = param(None, "Pa", "None: solved for equilibrium at nominal height (height-control valve, §4.2.1)")
    accumulator_pressure: AbsolutePressure | None = param(None, "Pa", "None: equal to the spring pressure (Table 3.1)")


CALIBRATED_FILE = Path(__file__).resolve().parents[1] / "data" / "calibrated.toml"


@lru_cache(maxsize=4)
def _read_calibrated(path: str, mtime: float) -> dict[str, Any]:
    with open(path, "rb") as fh:
        return tomllib.load(fh)


def calibrated_file(path: Path | None = None) -> dict[str, Any]:
    """The parsed calibration file (default :data:`CALIBRATED_FILE`; {} if there is none)."""
    path = Path(path) if path is not None else CALIBRATED_FILE
    try:
        return _read_calibrated(str(path), path.stat().st_mtime)
    except FileNotFoundError:
        return {}


GROUPS: dict[str, type[Group]] = {
    "carrier": CarrierParams,
    "spring": SpringParams,
    "accumulator": AccumulatorParams,
    "pipe": PipeParams,
    "valve": ValveParams,
    "gas": GasParams,
    "thermal": ThermalParams,
    "shaker": ShakerParams,
    "sensors": SensorParams,
    "thesis": ThesisModelParams,
    "operating": OperatingParams,
}
"""The rig's parameter groups by their key in a ``[rig]`` table."""


def _ship_defaults() -> dict[str, dict[str, Any]]:
    """Make the shipped calibration's values the fields' defaults (when twin/data/calibrated.toml says ``enabled =
    true``); each field keeps its built-in value as ``built_in`` beside its unit and source. Read once, at import,
    from the package's own data file (no environment): the entries made defaults, ``{group: {name: entry}}``."""
    shipped = calibrated_file()
    entries = shipped.get("rig", {}) if shipped.get("enabled", False) else {}
    for group, cls in GROUPS.items():
        for name, field in cls.model_fields.items():
            extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
            field.json_schema_extra = {**extra, "built_in": field.default}
            if name in entries.get(group, {}):
                field.default = float(entries[group][name]["value"])
        cls.model_rebuild(force=True)
    return {group: dict(values) for group, values in entries.items()}


SHIPPED_CALIBRATION = _ship_defaults()
"""The entries of twin/data/calibrated.toml that are the code's defaults ({} when it is not enabled)."""


Calibration = bool | str | os.PathLike | None
"""A parameter-set choice: True calibrated (:data:`CALIBRATED_FILE`), False built-in, a parameter file's path, None as configured."""
BASES = ("built-in", "calibrated")
"""What a parameter file's values sit on (its ``[meta] base``; default built-in): the built-in defaults or :data:`CALIBRATED_FILE`'s."""


def calibration_choice(calibration: Calibration = None) -> bool | Path:
    """The parameter set in effect: True (the calibrated set), False (the built-in one) or a parameter file (checked: :func:`parameter_file`).

    ``calibration`` if given (a ``str`` or path: a parameter file), else ``TWIN_CALIBRATION`` (on, off or a file) if set,
    else :data:`CALIBRATED_FILE`'s ``enabled`` flag. A file that cannot be used raises ScenarioError naming it and the key.
    """
    if calibration is None:
        calibration = environment.calibration_override()
    if calibration is None:
        return bool(calibrated_file().get("enabled", False))
    if isinstance(calibration, bool):
        return calibration
    path = Path(calibration).expanduser().resolve()
    parameter_file(path)
    return path


def calibration_enabled(calibration: Calibration = None) -> bool:
    """Whether the rig starts from fitted values (:func:`calibration_choice`: the calibrated set or a parameter file)."""
    return calibration_choice(calibration) is not False


def calibrated_entries(calibration: Calibration = None) -> dict[str, dict[str, dict[str, Any]]]:
    """``{group: {name: {value, unit, target, date, cost, ...}}}`` of the chosen set (:func:`calibration_choice`), {} for the built-in one.

    A parameter file's entries sit on its base (``[meta] base``): the calibrated set's entries under them, or none.
    """
    choice = calibration_choice(calibration)
    if choice is False:
        return {}
    if choice is True:
        return calibrated_file().get("rig", {})
    data = parameter_file(choice)
    merged = calibrated_entries(True) if data.get("meta", {}).get("base") == "calibrated" else {}
    merged = {group: dict(entries) for group, entries in merged.items()}
    for group, entries in data.get("rig", {}).items():
        merged.setdefault(group, {}).update(entries)
    return merged


def _built_in(group: str, name: str) -> Any:
    field = GROUPS[group].model_fields[name]
    return cast("dict[str, Any]", field.json_schema_extra)["built_in"]


def starting_values(calibration: Calibration = None) -> dict[str, dict[str, Any]]:
    """``{group: {name: value}}`` that turn the code's defaults (the shipped set) into the chosen set
    (:func:`calibration_choice`): the built-in values where the shipped defaults are calibrated, then the chosen
    set's fitted values (:func:`calibrated_entries`; for the shipped set, the same values as its defaults)."""
    choice = calibration_choice(calibration)
    values: dict[str, dict[str, Any]] = {group: {name: _built_in(group, name) for name in entries} for group, entries in SHIPPED_CALIBRATION.items()}
    for group, entries in calibrated_entries(choice).items():
        values.setdefault(group, {}).update({name: entry["value"] for name, entry in entries.items()})
    return values


def on_parameter_set(rig: dict[str, Any], calibration: Calibration = None, described: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """A ``[rig]`` table over the chosen parameter set (:func:`starting_values`): the table's values win.

    ``described``: the values a rig description sets (as groups, :func:`twin.rig.description.single.parameter_groups`).
    They sit over the built-in and shipped values (a description states its own rig) and under a parameter file's
    (an explicit fit of that rig) and the table's.
    """
    choice = calibration_choice(calibration)
    layers = [starting_values(choice), described or {}]
    if isinstance(choice, Path):
        layers.append(
            {group: {name: entry["value"] for name, entry in entries.items()} for group, entries in parameter_file(choice).get("rig", {}).items()}
        )
    merged: dict[str, Any] = {}
    for layer in layers:
        for group, values in layer.items():
            merged[group] = {**merged.get(group, {}), **values}
    for key, value in rig.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = {**merged[key], **value}
        else:
            merged[key] = value
    return merged


def parameter_file(path: str | os.PathLike) -> dict[str, Any]:
    """A parameter file (the format of :data:`CALIBRATED_FILE`; ``twin fit`` writes them), parsed and checked.

    Every ``[rig.<group>.<name>]`` table must name a rig parameter and hold a ``value`` it accepts (its SI unit);
    ``[meta] base`` one of :data:`BASES`. ScenarioError (one line naming the file and the key) otherwise.
    """
    path = Path(path)
    try:
        stat = path.stat()
    except OSError as err:
        raise _file_error(
            path, "", "no such parameter file" if isinstance(err, FileNotFoundError) else f"cannot read it: {err.strerror or err}"
        ) from None
    if not path.is_file():
        raise _file_error(path, "", "expected a parameter file (TOML), got a folder")
    return _checked_parameter_file(str(path), stat.st_mtime_ns, stat.st_size)


@lru_cache(maxsize=8)
def _checked_parameter_file(path: str, mtime_ns: int, size: int) -> dict[str, Any]:
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as err:
        raise _file_error(path, "", f"cannot read it: {err.strerror or err}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise _file_error(path, "", f"not a TOML parameter file: {err}") from None
    base = data.get("meta", {}).get("base", "built-in") if isinstance(data.get("meta", {}), dict) else None
    if base not in BASES:
        raise _file_error(path, "meta.base", f"expected one of {', '.join(BASES)}, got {base!r}")
    rig = data.get("rig")
    if not isinstance(rig, dict) or not rig:
        raise _file_error(path, "rig", "expected [rig.<group>.<name>] tables with a value each (the format of twin/data/calibrated.toml)")
    values: dict[str, dict[str, Any]] = {}
    for group, entries in rig.items():
        fields = RigParams.model_fields.get(group)
        if fields is None or not isinstance(entries, dict):
            raise _file_error(path, f"rig.{group}", f"expected one of the rig's groups {', '.join(RigParams.model_fields)}")
        known = cast("type[Group]", fields.annotation).model_fields
        for name, entry in entries.items():
            if name not in known:
                raise _file_error(path, f"rig.{group}.{name}", f"no such parameter; {group} has {', '.join(known)}")
            value = entry.get("value") if isinstance(entry, dict) else None
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                unit = cast("dict[str, Any]", known[name].json_schema_extra or {}).get("unit", "its SI unit")
                raise _file_error(path, f"rig.{group}.{name}.value", f"expected a finite number in {unit}, got {value!r}")
            values.setdefault(group, {})[name] = float(value)
    try:
        RigParams.build(values, calibration=False)
    except ValidationError as err:
        from ..util.errors import explain

        complaint = explain(RigParams, values, err.errors(include_url=False)[0])
        raise _file_error(path, f"rig.{complaint.key}.value" if "." in complaint.key else f"rig.{complaint.key}", complaint.message) from None
    return data


def _file_error(path: str | os.PathLike, key: str, message: str) -> ValueError:
    from ..util.errors import ScenarioError, line, shown_path

    return ScenarioError(line(str(path), key, message, None) if key else " ".join(f"{shown_path(path)}: {message}".split()))


def calibration_state(calibration: Calibration = None) -> str:
    """One line saying which parameter set is in effect (:func:`calibration_choice`)."""
    choice = calibration_choice(calibration)
    if isinstance(choice, Path):
        meta = parameter_file(choice).get("meta", {})
        return f"parameter file {choice} ({meta.get('date', 'undated')}, cost {meta.get('cost', '?')}, on the {meta.get('base', 'built-in')} set)"
    data = calibrated_file()
    if not data:
        return "defaults (no calibration file)"
    meta = data.get("meta", {})
    what = f"twin/data/{CALIBRATED_FILE.name} ({meta.get('date', 'undated')}, cost {meta.get('cost', '?')})"
    return f"calibrated: {what}" if choice else f"defaults (calibration {what} present but not enabled)"


class RigParams(Group):
    """The whole rig, a group per part. Built with no data it is the shipped parameter set: the values of
    twin/data/calibrated.toml where that file is enabled, the built-in ones elsewhere (:func:`_ship_defaults`), so
    ``RigParams()`` is what a default run uses. :meth:`build` starts from another set when asked."""

    carrier: CarrierParams = Field(default_factory=CarrierParams)
    spring: SpringParams = Field(default_factory=SpringParams)
    accumulator: AccumulatorParams = Field(default_factory=AccumulatorParams)
    pipe: PipeParams = Field(default_factory=PipeParams)
    valve: ValveParams = Field(default_factory=ValveParams)
    gas: GasParams = Field(default_factory=GasParams)
    thermal: ThermalParams = Field(default_factory=ThermalParams)
    shaker: ShakerParams = Field(default_factory=ShakerParams)
    sensors: SensorParams = Field(default_factory=SensorParams)
    thesis: ThesisModelParams = Field(default_factory=ThesisModelParams)
    operating: OperatingParams = Field(default_factory=OperatingParams)

    @classmethod
    def build(cls, data: dict[str, Any] | None = None, *, calibration: Calibration = None) -> RigParams:
        """Validate ``data`` (a ``[rig]`` table) on top of the chosen set: calibrated (True), built-in (False), a parameter file, or as configured (None: :func:`calibration_choice`)."""
        return cls.model_validate(on_parameter_set(data or {}, calibration))

    @model_validator(mode="after")
    def _physically_possible(self) -> RigParams:
        """Pressures above ambient (they are absolute), and a spring with positive area and volume over its whole stroke."""
        pa = self.gas.ambient_pressure
        for name in ("spring_pressure", "accumulator_pressure"):
            value = getattr(self.operating, name)
            if value is not None and value <= pa:
                raise ValueError(
                    f"operating.{name}: expected an absolute pressure above the ambient {pa:.6g} Pa "
                    f"({pa / PSI:.1f} psi), got {value:.6g} Pa ({value / PSI:.1f} psi); for a gauge reading add the ambient"
                )
        sp, stroke = self.spring, self.spring.stroke
        for xr in (-stroke, stroke):
            area = sp.aeff0 + sp.aeff_slope * xr
            volume = sp.volume0 + xr * (sp.dvdx + 0.5 * sp.aeff_slope * xr)
            if area <= 0.0 or volume <= 0.0:
                raise ValueError(
                    f"spring: at Xr = {xr * 1000:+.1f} mm (the stroke's end) the effective area would be {area:.4g} m^2 and the "
                    f"volume {volume:.4g} m^3; both must stay positive (check aeff0, aeff_slope, volume0, dvdx, stroke)"
                )
        return self

    def equilibrium_pressure(self) -> float:
        """Absolute spring pressure [Pa] that holds the carrier at nominal height."""
        if self.operating.spring_pressure is not None:
            return self.operating.spring_pressure
        return self.gas.ambient_pressure + self.carrier.mass * STANDARD_GRAVITY / self.spring.aeff0

    def accumulator_start_pressure(self) -> float:
        """Absolute accumulator pressure [Pa] at the start of a run."""
        if self.operating.accumulator_pressure is not None:
            return self.operating.accumulator_pressure
        return self.equilibrium_pressure()

    def pipe_volume(self) -> float:
        """Internal volume of the pipe [m^3]."""
        return math.pi / 4 * self.pipe.diameter**2 * self.pipe.length


def parameter_table(params: RigParams | None = None, *, calibration: Calibration = None) -> str:
    """Markdown table of every parameter: scenario key, value, SI unit, source.

    ``params``: default the set ``calibration`` chooses (:meth:`RigParams.build`); a value equal to the
    calibrated one is shown with its calibration provenance when ``calibration`` chooses the file.
    """
    calibration = calibration_choice(calibration)
    params = params or RigParams.build(calibration=calibration)
    calibrated = calibrated_entries(calibration)
    lines = ["| key | value | unit | source |", "| --- | --- | --- | --- |"]
    for group_name in RigParams.model_fields:
        group = getattr(params, group_name)
        for name, field in type(group).model_fields.items():
            extra = field.json_schema_extra or {}
            unit = extra.get("unit", "1")
            source = extra.get("source") or (field.description or "").split("] ", 1)[-1]
            value = getattr(group, name)
            entry = calibrated.get(group_name, {}).get(name)
            if entry is not None and isinstance(value, float) and math.isclose(value, float(entry["value"]), rel_tol=1e-12):
                source = f"calibrated ({entry.get('date', '')}, cost {entry.get('cost', '?')}) against {entry.get('target', '?')}; default was {entry.get('default', '?')} ({source})"
            shown = "solved" if value is None else (f"{value:.6g}" if isinstance(value, float) else str(value))
            lines.append(f"| `rig.{group_name}.{name}` | {shown} | {unit} | {source} |")
    return "\n".join(lines)


TABLE_MARKERS = ("<!-- parameter-table:start -->", "<!-- parameter-table:end -->")
TABLE_PAGE = Path(__file__).resolve().parents[2] / "docs" / "thesis.md"  # the docs page that holds the table (a source checkout)


def write_docs_table(path: Path = TABLE_PAGE) -> None:
    """Replace the table between :data:`TABLE_MARKERS` in ``path`` (default :data:`TABLE_PAGE`) with :func:`parameter_table`."""
    text = path.read_text()
    start = text.index(TABLE_MARKERS[0]) + len(TABLE_MARKERS[0])
    end = text.index(TABLE_MARKERS[1])
    write_text(path, text[:start] + "\n" + parameter_table() + "\n" + text[end:])


if __name__ == "__main__":
    import sys

    if sys.argv[1:] in (["--docs"], ["--readme"]):  # python -m twin.rig.params --docs (old name --readme): update docs/thesis.md in place
        write_docs_table()
    else:
        print(parameter_table())
