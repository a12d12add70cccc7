"""Scenario files (TOML): typed, validated description of one test.

A scenario names the excitation, the controller, rig/model overrides, rates,
duration, seed and expectations (bounds on metrics). Quantities are bare SI
numbers or strings with units (``"0.3 in"``, ``"71.2 psi"``, ``"5 gal"``,
``"11 rad/s"``). ``--set key=value`` overrides use the same dotted keys.

Errors are raised as :class:`ScenarioError`, one line naming the file, the key
and what was expected.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import excitation as exc
from .control import ControllerConfig, ClosedConfig
from .params import Frequency, Length, RigParams, Time, quantity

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


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# --------------------------------------------------------------------------- excitations
class _Excitation(_Strict):
    ramp_time: Time = Field(0.0, ge=0, description="[s] cosine fade-in of the command")

    def generate(self, t: np.ndarray, seed: int, base_dir: Path) -> tuple[np.ndarray, np.ndarray]:
        x, v = self._generate(t, seed, base_dir)
        return exc.apply_taper(t, x, v, self.ramp_time)

    def _generate(self, t, seed, base_dir):  # pragma: no cover - abstract
        raise NotImplementedError


class NoExcitation(_Excitation):
    """Table held still at nominal position."""

    type: Literal["none"]

    def _generate(self, t, seed, base_dir):
        return np.zeros_like(t), np.zeros_like(t)


class SineExcitation(_Excitation):
    type: Literal["sine"]
    amplitude: Length = Field(..., description="[m] displacement amplitude")
    frequency: AngularFrequency = Field(..., gt=0, description="[rad/s] (Hz accepted)")
    phase: Angle = 0.0

    def _generate(self, t, seed, base_dir):
        return exc.sine(t, self.amplitude, self.frequency, self.phase)


class SineComponentConfig(_Strict):
    amplitude: Length
    frequency: AngularFrequency = Field(..., gt=0)
    phase: Angle = 0.0


class SumOfSinesExcitation(_Excitation):
    """Eq. 5.20 / 6.27: either a thesis table row or explicit components."""

    type: Literal["sum_of_sines"]
    table: Literal["5.1", "6.1", "7.2", "7.3"] | None = None
    row: int | None = Field(None, ge=1, le=3)
    components: list[SineComponentConfig] | None = None
    scale: float = Field(1.0, description="[1] multiplies every amplitude")

    @model_validator(mode="after")
    def _one_source(self):
        if self.components is None and (self.table is None or self.row is None):
            raise ValueError("give either 'table' and 'row' (thesis Tables 5.1, 6.1, 7.2, 7.3) or 'components'")
        if self.components is not None and self.table is not None:
            raise ValueError("give either 'table'/'row' or 'components', not both")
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
    amplitude: Length
    f_start: Frequency = Field(0.5, gt=0, description="[Hz]")
    f_stop: Frequency = Field(6.5, gt=0, description="[Hz]")
    sweep_time: Time = Field(..., gt=0, description="[s]")
    spacing: Literal["log", "linear"] = "log"

    def _generate(self, t, seed, base_dir):
        return exc.swept_sine(t, self.amplitude, self.f_start, self.f_stop, self.sweep_time, self.spacing)


class StepExcitation(_Excitation):
    type: Literal["step"]
    amplitude: Length
    time: Time = Field(0.5, ge=0, description="[s] start of the step")
    rise_time: Time = Field(0.0, ge=0, description="[s] raised-cosine rise (0 = ideal step)")

    def _generate(self, t, seed, base_dir):
        return exc.step(t, self.amplitude, self.time, self.rise_time)


class RideFileExcitation(_Excitation):
    type: Literal["ride_file"]
    path: str = Field(..., description="CSV time,displacement; relative to the scenario file")
    scale: float = 1.0
    time_offset: Time = 0.0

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
    waviness: float = Field(2.0, gt=0)

    def _generate(self, t, seed, base_dir):
        return exc.iso8608_road(t, self.road_class, self.speed, seed, self.n_min, self.n_max, self.waviness)


ExcitationConfig = Annotated[
    Union[NoExcitation, SineExcitation, SumOfSinesExcitation, SweptSineExcitation, StepExcitation, RideFileExcitation, RoadExcitation],
    Field(discriminator="type"),
]


# --------------------------------------------------------------------------- scenario
class PhysicsConfig(_Strict):
    rate: Frequency = Field(2000.0, gt=0, description="[Hz] physics step rate")
    model: Literal["physical", "thesis"] = "physical"


class Expectation(_Strict):
    """A bound on one metric: ``min <= metric <= max``."""

    metric: str
    min: float | None = None
    max: float | None = None

    @model_validator(mode="after")
    def _check(self):
        if self.metric not in METRIC_NAMES:
            raise ValueError(f"unknown metric {self.metric!r}; expected one of {', '.join(METRIC_NAMES)}")
        if self.min is None and self.max is None:
            raise ValueError("give 'min', 'max' or both")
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

    @model_validator(mode="after")
    def _rates(self):
        ratio = self.physics.rate / self.controller.rate
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"controller.rate: the physics rate ({self.physics.rate:g} Hz) must be a whole multiple of the controller rate ({self.controller.rate:g} Hz)"
            )
        if self.settle_time >= self.duration:
            raise ValueError(f"settle_time: must be shorter than duration ({self.duration:g} s)")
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

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path else Path.cwd()


# --------------------------------------------------------------------------- loading
def parse_override(item: str) -> tuple[list[str], Any]:
    """Split ``"a.b.c=value"``; the value is read as TOML (number, string, bool) or a bare string."""
    if "=" not in item:
        raise ScenarioError(f"--set {item}: expected key=value (e.g. rig.accumulator.volume='10 gal')")
    key, text = item.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"--set {item}: expected a dotted key such as rig.carrier.mass")
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        value = text.strip()
    return key.split("."), value


def apply_overrides(raw: dict[str, Any], overrides: list[str]) -> dict[str, Any]:
    """Set each ``key=value`` of ``overrides`` into a copy of the raw scenario table."""
    out = copy.deepcopy(raw)
    for item in overrides:
        keys, value = parse_override(item)
        node = out
        for part in keys[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ScenarioError(f"--set {item}: {part} is a value, not a table")
            node = child
        node[keys[-1]] = value
    return out


def _format_error(source: str, raw: dict[str, Any], error: dict[str, Any]) -> str:
    parts: list[str] = []
    node: Any = raw
    for element in error["loc"]:
        if isinstance(node, dict) and element not in node and node.get("type") == element:
            continue  # the discriminator tag pydantic inserts for tagged unions
        parts.append(str(element))
        node = node.get(element) if isinstance(node, dict) else (node[element] if isinstance(node, list) and isinstance(element, int) and element < len(node) else None)
    key = ".".join(parts) or "(top level)"
    kind = error["type"]
    msg = error["msg"].removeprefix("Value error, ")
    if kind == "extra_forbidden":
        msg = "unknown key"
    elif kind == "missing":
        msg = "missing required key"
    elif kind == "union_tag_invalid":
        msg = f"unknown type {error['input'].get('type')!r}; expected one of {error['ctx']['expected_tags']}" if isinstance(error.get("input"), dict) else msg
    elif kind == "union_tag_not_found":
        msg = "missing 'type'"
    if not parts and kind == "value_error" and ": " in msg:
        return f"{source}: {msg}"  # model-level checks name their own key
    return f"{source}: {key}: {msg}"


def validate(raw: dict[str, Any], source: str) -> Scenario:
    """Validate a raw scenario table; raise :class:`ScenarioError` on the first problem."""
    try:
        return Scenario.model_validate(raw)
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        raise ScenarioError(_format_error(source, raw, first)) from None


def load(path: str | Path, overrides: list[str] | None = None) -> LoadedScenario:
    """Read, override and validate a scenario file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ScenarioError(f"{path}: cannot read scenario file ({err.strerror})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: not valid TOML ({err})") from None
    raw = apply_overrides(raw, overrides or [])
    raw.setdefault("name", path.stem)
    scenario = validate(raw, str(path))
    loaded = LoadedScenario(scenario=scenario, path=path, raw=raw, text=text)
    check_inputs(loaded)
    return loaded


def check_inputs(loaded: LoadedScenario) -> None:
    """Checks that need the file system (e.g. that a ride file exists and covers the run)."""
    ex = loaded.scenario.excitation
    if isinstance(ex, RideFileExcitation):
        t = np.array([0.0, loaded.scenario.duration])
        try:
            ex._generate(t, loaded.scenario.seed, loaded.base_dir)
        except exc.RideFileError as err:
            raise ScenarioError(f"{loaded.path}: excitation.path: {err}") from None


def command_signal(loaded: LoadedScenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commanded base displacement [m] and velocity [m/s] at times ``t`` [s]."""
    s = loaded.scenario
    try:
        x, v = s.excitation.generate(t, s.seed, loaded.base_dir)
    except exc.RideFileError as err:
        raise ScenarioError(f"{loaded.path}: excitation.path: {err}") from None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise ScenarioError(f"{loaded.path}: excitation: the command is not finite")
    return x, v


def dump_resolved(loaded: LoadedScenario) -> dict[str, Any]:
    """The fully resolved scenario (every default filled in, SI units) as plain data."""
    return loaded.scenario.model_dump(mode="json")


__all__ = ["Scenario", "ScenarioError", "LoadedScenario", "load", "validate", "apply_overrides", "command_signal", "METRIC_NAMES"]
