"""Scenario files (TOML): typed, validated description of one test.

A scenario names the excitation, the controller, rig/model overrides, rates,
duration, seed and expectations (bounds on metrics). Quantities are bare SI
numbers or strings with units (``"0.3 in"``, ``"71.2 psi"``, ``"5 gal"``,
``"11 rad/s"``). ``--set key=value`` overrides use the same dotted keys.

Errors are raised as :class:`ScenarioError`, one line naming the file, the
dotted key and what was expected (``<file>: <key>: <expected>``); a problem
caused by a ``--set`` item names that item too. Entries of arrays are shown
1-based, e.g. ``expect[2].max`` for the second ``[[expect]]`` table.
"""

from __future__ import annotations

import copy
import difflib
import re
import tomllib
import types
import typing
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic.fields import FieldInfo

from . import excitation as exc
from .control import ControllerConfig, ClosedConfig
from .record.config import RecordConfig
from .params import Frequency, Length, RigParams, Time, quantity
from .units import UnitError, to_si

AngularFrequency = quantity("rad/s")
Angle = quantity("rad")
Speed = quantity("m/s")
SpatialFrequency = quantity("1/m")

METRIC_NAMES = (
    "rms_xd_m", "rms_xs_m", "rms_xr_m", "isolation_ratio", "max_abs_xr_m", "bumpstop_hits",
    "ps_min_pa", "ps_max_pa", "pr_min_pa", "pr_max_pa", "valve_voltage_mean_v", "valve_voltage_rms_v",
    "shaker_tracking_rms_m", "sim_time_s", "wall_time_s", "realtime_factor",
)


class ScenarioError(ValueError):
    """Invalid scenario input; the message is one line: file: key: what was expected."""


class KeyedError(ValueError):
    """A validator's complaint about ``key`` (dotted, relative to the model that raises it).

    ``related`` lists other keys (absolute) whose ``--set`` may have caused it.
    """

    def __init__(self, key: str, message: str, related: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.key = key
        self.message = message
        self.related = related


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# --------------------------------------------------------------------------- excitations
class _Excitation(_Strict):
    ramp_time: Time = Field(0.0, ge=0, description="[s] cosine fade-in of the command")

    def generate(self, t: np.ndarray, seed: int, base_dir: Path) -> tuple[np.ndarray, np.ndarray]:
        x, v = self._generate(t, seed, base_dir)
        return exc.apply_taper(t, x, v, self.ramp_time)

    def _generate(self, t, seed, base_dir):
        """(x [m], v [m/s]) at times t [s]; every excitation type defines it (pydantic models cannot be ABCs)."""
        raise TypeError(f"{type(self).__name__} does not define _generate")


class NoExcitation(_Excitation):
    """Table held still at nominal position."""

    type: Literal["none"]

    def _generate(self, t, seed, base_dir):
        return np.zeros_like(t), np.zeros_like(t)


class SineExcitation(_Excitation):
    type: Literal["sine"]
    amplitude: Length = Field(..., description="[m] displacement amplitude")
    frequency: AngularFrequency = Field(..., gt=0, description="[rad/s] (Hz accepted)")
    phase: Angle = Field(0.0, description="[rad]")

    def _generate(self, t, seed, base_dir):
        return exc.sine(t, self.amplitude, self.frequency, self.phase)


class SineComponentConfig(_Strict):
    amplitude: Length = Field(..., description="[m]")
    frequency: AngularFrequency = Field(..., gt=0, description="[rad/s] (Hz accepted)")
    phase: Angle = Field(0.0, description="[rad]")


class SumOfSinesExcitation(_Excitation):
    """Eq. 5.20 / 6.27: either a thesis table row or explicit components."""

    type: Literal["sum_of_sines"]
    table: Literal["5.1", "6.1", "7.2", "7.3"] | None = None
    row: int | None = Field(None, ge=1, le=3)
    components: list[SineComponentConfig] | None = None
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

    def components_si(self) -> tuple[exc.SineComponent, ...]:
        if self.components is not None:
            base = tuple(exc.SineComponent(c.amplitude, c.frequency, c.phase) for c in self.components)
        else:
            base = exc.thesis_components(self.table, self.row)
        return tuple(exc.SineComponent(c.amplitude * self.scale, c.omega, c.phase) for c in base)

    def _generate(self, t, seed, base_dir):
        return exc.sum_of_sines(t, self.components_si())


class SweptSineExcitation(_Excitation):
    type: Literal["swept_sine"]
    amplitude: Length = Field(..., description="[m] displacement amplitude")
    f_start: Frequency = Field(0.5, gt=0, description="[Hz]")
    f_stop: Frequency = Field(6.5, gt=0, description="[Hz]")
    sweep_time: Time = Field(..., gt=0, description="[s]")
    spacing: Literal["log", "linear"] = "log"

    def _generate(self, t, seed, base_dir):
        return exc.swept_sine(t, self.amplitude, self.f_start, self.f_stop, self.sweep_time, self.spacing)


class StepExcitation(_Excitation):
    type: Literal["step"]
    amplitude: Length = Field(..., description="[m] step height")
    time: Time = Field(0.5, ge=0, description="[s] start of the step")
    rise_time: Time = Field(0.0, ge=0, description="[s] raised-cosine rise (0 = ideal step)")

    def _generate(self, t, seed, base_dir):
        return exc.step(t, self.amplitude, self.time, self.rise_time)


class RideFileExcitation(_Excitation):
    type: Literal["ride_file"]
    path: str = Field(..., description="CSV time,displacement; relative to the scenario file")
    scale: float = Field(1.0, description="[1] multiplies the file's displacement")
    time_offset: Time = Field(0.0, description="[s] file time played at t = 0")

    def _generate(self, t, seed, base_dir):
        path = Path(self.path)
        if not path.is_absolute():
            path = base_dir / path
        return exc.ride_file(path, t, self.scale, self.time_offset)


class RoadExcitation(_Excitation):
    """ISO 8608 random road profile driven over at ``speed``."""

    type: Literal["iso8608"]
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"]
    speed: Speed = Field(..., gt=0, description="[m/s] vehicle speed")
    n_min: SpatialFrequency = Field(0.011, gt=0, description="[cycles/m]")
    n_max: SpatialFrequency = Field(2.83, gt=0, description="[cycles/m]")
    waviness: float = Field(2.0, gt=0, description="[1] PSD exponent w")

    @model_validator(mode="after")
    def _band(self):
        if self.n_max <= self.n_min:
            raise KeyedError("n_max", f"expected a spatial frequency above n_min ({self.n_min:g} cycles/m), got {self.n_max:g} cycles/m")
        return self

    def _generate(self, t, seed, base_dir):
        return exc.iso8608_road(t, self.road_class, self.speed, seed, self.n_min, self.n_max, self.waviness)


ExcitationConfig = Annotated[
    Union[NoExcitation, SineExcitation, SumOfSinesExcitation, SweptSineExcitation, StepExcitation, RideFileExcitation, RoadExcitation],
    Field(discriminator="type"),
]


# --------------------------------------------------------------------------- scenario
MIN_PHYSICS_RATE = 500.0  # Hz: at 200 Hz a 1 in / 11 rad/s run breaks down; 500 Hz is 5 %, 1 kHz 2 %, 2 kHz 0.1 % from 4 kHz


class PhysicsConfig(_Strict):
    rate: Frequency = Field(2000.0, gt=0, description="[Hz] physics step rate (at least 500 Hz)")
    model: Literal["physical", "thesis"] = "physical"

    @field_validator("rate")
    @classmethod
    def _resolves_the_rig(cls, value: float) -> float:
        if value < MIN_PHYSICS_RATE:
            raise ValueError(f"expected at least {MIN_PHYSICS_RATE:g} Hz: slower steps do not resolve the bump stops and the shaker's "
                             f"servo loop (a 1 in sine breaks down at 200 Hz), got {value:g} Hz")
        return value


METRIC_UNITS = {"_m": "m", "_pa": "Pa", "_v": "V", "_s": "s"}
"""SI unit of a metric by its name's suffix (no suffix: a count or a ratio)."""


class Expectation(_Strict):
    """A bound on one metric: ``min <= metric <= max``; bounds in the metric's SI unit or as quantities (``"5 mm"``)."""

    metric: str
    min: float | None = None
    max: float | None = None

    @model_validator(mode="before")
    @classmethod
    def _bounds_with_units(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not isinstance(data.get("metric"), str):
            return data
        unit = next((u for suffix, u in METRIC_UNITS.items() if data["metric"].endswith(suffix)), "1")
        out = dict(data)
        for key in ("min", "max"):
            if isinstance(out.get(key), str):
                try:
                    out[key] = to_si(out[key], unit, absolute=unit == "Pa")  # pressure metrics are absolute
                except UnitError as err:
                    raise KeyedError(key, f"expected a bound in {unit} for {data['metric']}: {err}") from None
        return out

    @model_validator(mode="after")
    def _check(self):
        if self.metric not in METRIC_NAMES:
            close = difflib.get_close_matches(self.metric, METRIC_NAMES, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise KeyedError("metric", f"expected one of {', '.join(METRIC_NAMES)}; got {self.metric!r}{hint}")
        if self.min is None and self.max is None:
            raise KeyedError("max", "expected a bound: 'min', 'max' or both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise KeyedError("max", f"expected max >= min ({self.min:g}), got {self.max:g}")
        return self


class Scenario(_Strict):
    name: str = ""
    description: str = ""
    duration: Time = Field(..., gt=0, description="[s] simulated time")
    settle_time: Time = Field(0.0, ge=0, description="[s] metrics ignore the start of the run")
    seed: int = 0
    physics: PhysicsConfig = PhysicsConfig()
    excitation: ExcitationConfig
    controller: ControllerConfig = ClosedConfig()
    rig: RigParams = RigParams()
    expect: list[Expectation] = []
    record: RecordConfig = RecordConfig()

    @model_validator(mode="after")
    def _consistent(self):
        ratio = self.physics.rate / self.controller.rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise KeyedError(
                "physics.rate",
                f"expected a whole multiple of controller.rate ({self.controller.rate:g} Hz), got {self.physics.rate:g} Hz",
                related=("controller.rate",),
            )
        if self.settle_time >= self.duration:
            raise KeyedError("settle_time", f"expected less than duration ({self.duration:g} s), got {self.settle_time:g} s", related=("duration",))
        valve = self.rig.valve
        if valve.full_voltage <= valve.crack_voltage:
            raise KeyedError(
                "rig.valve.full_voltage",
                f"expected a voltage above rig.valve.crack_voltage ({valve.crack_voltage:g} V), got {valve.full_voltage:g} V",
                related=("rig.valve.crack_voltage",),
            )
        for name in ("spring_pressure", "accumulator_pressure"):
            value = getattr(self.rig.operating, name)
            if value is not None and not value > 0:
                raise KeyedError(f"rig.operating.{name}", f"expected an absolute pressure > 0 Pa (e.g. '71.2 psi'), got {value:g} Pa")
        problem = self.record.rate_problem(self.controller.rate)
        if problem:
            raise KeyedError("record.rate", problem, related=("controller.rate",))
        return self

    @property
    def dt(self) -> float:
        """Physics step [s]."""
        return 1.0 / self.physics.rate

    @property
    def control_ratio(self) -> int:
        """Physics steps per control period."""
        return int(round(self.physics.rate / self.controller.rate))


class LoadedScenario(BaseModel):
    """A validated scenario with the file it came from and the raw table after overrides."""

    model_config = ConfigDict(arbitrary_types_allowed=True)
    scenario: Scenario
    path: Path | None
    raw: dict[str, Any]
    text: str
    overrides: list[str] = []

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else Path.cwd()

    @property
    def source(self) -> str:
        """How error messages name this scenario: its file, or ``<scenario>``."""
        return str(self.path) if self.path else "<scenario>"

    def error(self, key: str, message: str) -> ScenarioError:
        """A :class:`ScenarioError` about ``key``, naming the ``--set`` item that set it, if any."""
        return ScenarioError(_line(self.source, key, message, _blame(self.overrides, key.split("."), ())))


# --------------------------------------------------------------------------- loading
def parse_override(item: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"``; the value is read as TOML (number, string, bool, table) or a bare string."""
    if "=" not in item:
        raise ScenarioError(f"--set {item}: expected key=value (e.g. rig.accumulator.volume='10 gal')")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key or any(not part.strip() for part in key.split(".")):
        raise ScenarioError(f"--set {item}: expected a dotted key before '=' such as rig.carrier.mass")
    if not text.strip():
        raise ScenarioError(f"--set {item}: expected a value after '=' (a number, or a quantity such as '10 gal')")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return [part.strip() for part in key.split(".")], value


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Set each ``key=value`` of ``overrides`` into a copy of the raw scenario table."""
    out = copy.deepcopy(raw)
    for item in overrides:
        keys, value = parse_override(item)
        node = out
        for i, part in enumerate(keys[:-1]):
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                where = ".".join(keys[: i + 1])
                raise ScenarioError(f"--set {item}: {where}: expected a table to set {keys[i + 1]!r} in, but {where} is {_show(child)}")
            node = child
        node[keys[-1]] = value
    return out


def _line(source: str, key: str, message: str, blame: str | None) -> str:
    line = f"{source}: {key}: {message}"
    if blame:
        line += f" (from --set {blame})"
    return " ".join(line.split())  # one line, whatever the parts contain


def _blame(overrides: list[str], parts: list[str], related: tuple[str, ...]) -> str | None:
    """The last ``--set`` item that set ``parts`` (or a table above it, or a related key)."""
    targets = [parts] + [r.split(".") for r in related]
    for item in reversed(overrides):
        try:
            keys, _ = parse_override(item)
        except ScenarioError:
            continue
        for target in targets:
            n = min(len(keys), len(target))
            if keys[:n] == target[:n]:
                return item
    return None


_UNIONS = (Union, types.UnionType)


def _strip(annotation: Any) -> Any:
    """Drop ``Annotated`` and ``Optional`` wrappers."""
    while True:
        origin = typing.get_origin(annotation)
        if origin is Annotated:
            annotation = typing.get_args(annotation)[0]
        elif origin in _UNIONS:
            args = [a for a in typing.get_args(annotation) if a is not type(None)]
            if len(args) == 1:
                annotation = args[0]
            else:
                return annotation
        else:
            return annotation


def _pick_model(annotation: Any, node: Any) -> type[BaseModel] | None:
    """The model class an annotation stands for (a tagged union picks by ``node['type']``)."""
    annotation = _strip(annotation)
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if typing.get_origin(annotation) in _UNIONS and isinstance(node, dict):
        for member in typing.get_args(annotation):
            if isinstance(member, type) and issubclass(member, BaseModel):
                tag = member.model_fields.get("type")
                if tag is not None and node.get("type") in typing.get_args(tag.annotation):
                    return member
    return None


def _walk(raw: dict[str, Any], loc: tuple) -> tuple[list[str | int], type[BaseModel] | None, FieldInfo | None, Any]:
    """Follow a pydantic error location through the raw table and the model classes.

    Returns the location without the tags pydantic inserts for tagged unions,
    the model that holds the last key, that key's field (None if unknown) and
    the annotation of the last element.
    """
    parts: list[str | int] = []
    node: Any = raw
    model: type[BaseModel] | None = Scenario
    field: FieldInfo | None = None
    annotation: Any = Scenario
    for element in loc:
        if isinstance(element, str) and isinstance(node, dict) and element not in node and node.get("type") == element:
            continue  # the discriminator tag of a tagged union
        parts.append(element)
        if isinstance(element, int):
            item = typing.get_args(_strip(annotation))
            annotation = item[0] if item else Any
            model, field = _pick_model(annotation, node[element] if isinstance(node, list) and element < len(node) else None), None
            node = node[element] if isinstance(node, list) and element < len(node) else None
            continue
        holder = model
        node = node.get(element) if isinstance(node, dict) else None
        field = holder.model_fields.get(element) if holder is not None else None
        annotation = field.annotation if field is not None else Any
        model = _pick_model(annotation, node)
        if field is None:
            model = holder  # unknown key: report the keys its table accepts
            break
    return parts, model, field, annotation


def _dotted(parts: list[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p + 1}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


_UNIT_NAMES = {"m": "a length", "m^2": "an area", "m^3": "a volume", "kg": "a mass", "N": "a force", "Pa": "a pressure",
               "K": "a temperature", "s": "a time", "Hz": "a frequency", "rad/s": "an angular frequency", "V": "a voltage",
               "rad": "an angle", "m/s": "a speed", "1/m": "a spatial frequency"}
_UNIT_EXAMPLES = {"m": "0.3 in", "m^3": "5 gal", "Pa": "71.2 psi", "s": "20 s", "Hz": "2 kHz", "rad/s": "11 rad/s",
                  "V": "6.5 V", "kg": "229.6 kg", "N": "72 N", "m/s": "10 m/s", "rad": "90 deg"}


def _unit(field: FieldInfo | None) -> str | None:
    match = re.match(r"\[([^\]]+)\]", (field.description or "") if field is not None else "")
    if not match or match.group(1) == "1":
        return None
    return match.group(1).replace("**", "^")


def _show(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return "an array"
    return repr(value)


def _describe(error: dict[str, Any], model: type[BaseModel] | None, field: FieldInfo | None, annotation: Any) -> str:
    """What was expected, in words, for one pydantic error."""
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    unit = _unit(field)
    in_unit = f" {unit}" if unit else ""
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind == "extra_forbidden":
        known = sorted(model.model_fields) if model is not None else []
        key = str(error["loc"][-1])
        close = difflib.get_close_matches(key, known, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        return f"unknown key; {hint}expected one of: {', '.join(known)}" if known else "unknown key"
    if kind == "missing":
        target = _pick_model(annotation, None)
        if target is None and typing.get_origin(_strip(annotation)) in _UNIONS:
            return f"missing required table; expected a table with 'type' = {_tags(annotation)}"
        if unit:
            example = _UNIT_EXAMPLES.get(unit)
            what = _UNIT_NAMES.get(unit, "a quantity")
            return f"missing required key; expected {what} in {unit} or with a unit" + (f" (e.g. '{example}')" if example else "")
        return "missing required key"
    if kind in bounds:
        limit = next(iter(ctx.values()))
        return f"expected a value {bounds[kind]} {_show(float(limit))}{in_unit}, got {_show(value)}{in_unit}"
    if kind == "union_tag_invalid":
        return f"expected one of {_tags(annotation)}, got {_show(value.get('type')) if isinstance(value, dict) else _show(value)}"
    if kind == "union_tag_not_found":
        return f"missing required key; expected one of {_tags(annotation)}"
    if kind == "literal_error":
        return f"expected one of {ctx.get('expected')}, got {_show(value)}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        target = model if model is not None else _pick_model(annotation, None)
        keys = f" with keys {', '.join(sorted(target.model_fields))}" if target is not None else ""
        return f"expected a table{keys}, got {_show(value)}"
    if kind == "list_type":
        return f"expected an array (e.g. [[{error['loc'][-1]}]] tables), got {_show(value)}"
    if kind.startswith("int_"):
        return f"expected a whole number, got {_show(value)}"
    if kind.startswith("float_"):
        return f"expected a number{in_unit}, got {_show(value)}"
    if kind.startswith("bool_"):
        return f"expected true or false, got {_show(value)}"
    if kind == "string_type":
        return f"expected a string, got {_show(value)}"
    message = error["msg"].removeprefix("Value error, ").replace("**", "^")
    if isinstance(ctx.get("error"), UnitError) and unit and not message.startswith(("expected a finite", "expected an absolute")):
        example = _UNIT_EXAMPLES.get(unit)
        what = _UNIT_NAMES.get(unit, "a quantity")
        reason = re.search(r"\('([^']*)' is not defined in the unit registry\)", message)
        got = f"{_show(value)}" + (f" (unknown unit {reason.group(1)!r})" if reason else "")
        dims = re.search(r"\(\[(\w+)\][^)]*\)$", message)
        if dims and not reason:
            got += f" (a {dims.group(1)})" if "/" not in dims.group(0) and "*" not in dims.group(0) else f" ({dims.group(0)[1:-1]})"
        return f"expected {what} (a number in {unit}, or with a unit" + (f" such as '{example}'" if example else "") + f"), got {got}"
    return message


def _tags(annotation: Any) -> str:
    """The ``type`` values a tagged union accepts, quoted and comma separated."""
    tags = [typing.get_args(m.model_fields["type"].annotation)[0] for m in typing.get_args(_strip(annotation))
            if isinstance(m, type) and issubclass(m, BaseModel) and "type" in m.model_fields]
    return ", ".join(repr(t) for t in tags) or "a known type"


def _format_error(source: str, raw: dict[str, Any], error: dict[str, Any], overrides: list[str] | None = None) -> str:
    """One line ``<source>: <dotted.key>: <what was expected>`` for a pydantic error."""
    parts, model, field, annotation = _walk(raw, tuple(error["loc"]))
    related: tuple[str, ...] = ()
    cause = (error.get("ctx") or {}).get("error")
    if isinstance(cause, KeyedError):
        parts = parts + cause.key.split(".")
        related = cause.related
        message = cause.message
    else:
        message = _describe(error, model, field, annotation)
    if error["type"] in ("union_tag_invalid", "union_tag_not_found"):
        parts = parts + ["type"]
    blame_parts = [p for p in parts if isinstance(p, str)]
    return _line(source, _dotted(parts), message, _blame(overrides or [], blame_parts, related))


def validate(raw: dict[str, Any], source: str, overrides: list[str] | None = None) -> Scenario:
    """Validate a raw scenario table; raise :class:`ScenarioError` on the first problem.

    ``overrides``: the ``--set`` items already applied to ``raw``, so a message
    can name the one that caused it.
    """
    try:
        return Scenario.model_validate(raw)
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        raise ScenarioError(_format_error(source, raw, first, overrides)) from None


def read_toml(path: Path, kind: str, error: type[ScenarioError] = ScenarioError) -> tuple[str, dict[str, Any]]:
    """The text and parsed table of a TOML ``kind`` file ("scenario", "sweep"); one-line ``error`` if unreadable."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise error(f"{path}: expected an existing {kind} file (TOML), not found") from None
    except (OSError, UnicodeDecodeError) as err:
        reason = err.strerror if isinstance(err, OSError) else "not UTF-8 text"
        raise error(f"{path}: expected a readable {kind} file (TOML), {reason}") from None
    try:
        return text, tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        where = re.search(r"\(at (line \d+, column \d+)\)", str(err))
        what = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
        raise error(_line(str(path), where.group(1) if where else "(file)", f"expected valid TOML ({what})", None)) from None


def load(path: str | Path, overrides: list[str] | None = None) -> LoadedScenario:
    """Read, override and validate a scenario file."""
    path = Path(path)
    overrides = list(overrides or [])
    text, raw = read_toml(path, "scenario")
    if "base" in raw and "parameter" in raw and "excitation" not in raw:
        raise ScenarioError(f"{path}: a sweep file (it has 'base' and [[parameter]]), not a scenario: run it with twin sweep {path}")
    raw = apply_overrides(raw, overrides)
    raw.setdefault("name", path.stem)
    scenario = validate(raw, str(path), overrides)
    loaded = LoadedScenario(scenario=scenario, path=path, raw=raw, text=text, overrides=overrides)
    check_inputs(loaded)
    return loaded


def check_inputs(loaded: LoadedScenario) -> None:
    """Checks that need the file system (e.g. that a ride file exists and covers the run)."""
    ex = loaded.scenario.excitation
    if isinstance(ex, RideFileExcitation):
        path = Path(ex.path)
        if not path.is_absolute():
            path = loaded.base_dir / path
        if not path.is_file():
            raise loaded.error("excitation.path", f"expected a ride file (CSV time,displacement; relative paths start at the scenario's folder), {path} not found")
        t = np.array([0.0, loaded.scenario.duration])
        try:
            ex._generate(t, loaded.scenario.seed, loaded.base_dir)
        except exc.RideFileError as err:
            raise loaded.error("excitation.path", str(err)) from None


def command_signal(loaded: LoadedScenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commanded base displacement [m] and velocity [m/s] at times ``t`` [s]."""
    s = loaded.scenario
    try:
        x, v = s.excitation.generate(t, s.seed, loaded.base_dir)
    except exc.RideFileError as err:
        raise loaded.error("excitation.path", str(err)) from None
    except ValueError as err:
        raise loaded.error("excitation", f"expected a valid excitation: {err}") from None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise loaded.error("excitation", "expected a finite command; this one is not finite")
    return x, v


def dump_resolved(loaded: LoadedScenario) -> dict[str, Any]:
    """The fully resolved scenario (every default filled in, SI units) as plain data."""
    return loaded.scenario.model_dump(mode="json")


__all__ = ["Scenario", "ScenarioError", "LoadedScenario", "load", "validate", "apply_overrides", "command_signal", "METRIC_NAMES"]
