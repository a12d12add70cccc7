"""The scenario's schema: the top-level table, ``[physics]``, ``[[expect]]``, and a loaded scenario."""

from __future__ import annotations

import difflib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from ..control import ClosedConfig, ControllerConfig
from ..excitation import ExcitationConfig
from ..rig.params import Frequency, RigParams, Time, in_si
from ..util.errors import ScenarioError, line, shown_path
from ..util.schema import KeyedError, Strict
from ..util.units import UnitError, to_si
from .baseline_table import BaselineConfig
from .metric_names import METRIC_NAMES, metric_unit
from .overrides import blame
from .record_table import RecordConfig

MIN_PHYSICS_RATE = 500.0  # Hz: at 200 Hz a 1 in / 11 rad/s run breaks down; 500 Hz is 5 %, 1 kHz 2 %, 2 kHz 0.1 % from 4 kHz
MAX_PHYSICS_RATE = 1e6  # Hz: 500 x the default; the results converge by 4 kHz, faster steps only cost time


class PhysicsConfig(Strict):
    rate: Frequency = Field(2000.0, gt=0, le=MAX_PHYSICS_RATE, description="[Hz] physics step rate (at least 500 Hz, at most 1 MHz)")
    model: Literal["physical", "thesis"] = "physical"
    free_stroke: bool = Field(
        False,
        description="move the bump stops out of the way (no stop hits, no stroke_overrun; the pressure interlocks stay): "
        "stroke_needed_m is then the stroke the test needs",
    )

    @field_validator("rate")
    @classmethod
    def _resolves_the_rig(cls, value: float) -> float:
        if value < MIN_PHYSICS_RATE:
            raise ValueError(
                f"expected at least {MIN_PHYSICS_RATE:g} Hz: slower steps do not resolve the bump stops and the shaker's "
                f"servo loop (a 1 in sine breaks down at 200 Hz), got {value:g} Hz"
            )
        return value


class Expectation(Strict):
    """A bound on one metric: ``min <= metric <= max``; bounds in the metric's SI unit or as quantities (``"5 mm"``).

    The metric is one of :data:`METRIC_NAMES`, or of the names the validation's context gives (``context={"metric_names":
    ...}``: the metrics of a described network rig, :func:`twin.rig.description.channels.metric_names`)."""

    metric: str
    min: float | None = None
    max: float | None = None

    @model_validator(mode="before")
    @classmethod
    def _bounds_with_units(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not isinstance(data.get("metric"), str):
            return data
        unit = metric_unit(data["metric"])
        out = dict(data)
        for key in ("min", "max"):
            if isinstance(out.get(key), str):
                try:
                    out[key] = to_si(out[key], unit, absolute=unit == "Pa")  # pressure metrics are absolute
                except UnitError as err:
                    raise KeyedError(key, f"expected a bound in {unit} for {data['metric']}: {err}") from None
        return out

    @model_validator(mode="after")
    def _check(self, info: ValidationInfo):
        names = tuple((info.context or {}).get("metric_names", METRIC_NAMES))
        if self.metric not in names:
            close = difflib.get_close_matches(self.metric, names, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise KeyedError("metric", f"expected one of {', '.join(names)}; got {self.metric!r}{hint}")
        if self.min is None and self.max is None:
            raise KeyedError("max", "expected a bound: 'min', 'max' or both")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise KeyedError("max", f"expected max >= min ({self.min:g}), got {self.max:g}")
        return self


class LoadEvent(Strict):
    """``[[events]]``: at ``time``, ``add_mass`` laid on the carrier at its centre of mass (negative: taken off)."""

    time: Time = Field(..., ge=0, description="[s] when, from the start of the run")
    add_mass: Annotated[float, in_si("kg")] = Field(..., description="[kg] mass laid on the carrier (negative: taken off)")

    @field_validator("add_mass")
    @classmethod
    def _not_zero(cls, value: float) -> float:
        if value == 0.0 or abs(value) > 1e6:
            raise ValueError(f"expected a mass change from -1e6 to 1e6 kg other than 0, got {value:g} kg")
        return value


class Scenario(Strict):
    name: str = ""
    description: str = ""
    duration: Time = Field(..., gt=0, description="[s] simulated time")
    settle_time: Time = Field(0.0, ge=0, description="[s] metrics ignore the start of the run")
    seed: int = Field(0, ge=0, description="[1] seed of the random road's phases and the sensor noise (a whole number >= 0)")
    physics: PhysicsConfig = PhysicsConfig()
    excitation: ExcitationConfig
    excitations: dict[str, ExcitationConfig] = Field(
        default_factory=dict,
        description="a network rig's posts that play their own excitation instead of [excitation] (by post name; their delay still applies)",
    )
    controller: ControllerConfig = ClosedConfig()
    rig: RigParams = Field(default_factory=RigParams)  # the loader puts the table on the chosen parameter set (scenario/loading.py)
    expect: list[Expectation] = []
    events: list[LoadEvent] = []
    record: RecordConfig = RecordConfig()
    baseline: BaselineConfig = BaselineConfig()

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
        for i, event in enumerate(self.events):
            if event.time >= self.duration:
                raise KeyedError(
                    f"events[{i + 1}].time",
                    f"expected a time before the end of the run ({self.duration:g} s), got {event.time:g} s",
                    related=("duration",),
                )
        problem = self.record.rate_problem(self.controller.rate)
        if problem:
            raise KeyedError(*problem, related=("controller.rate",))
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
    """A validated scenario with the file it came from (None for a text or a table) and the raw table after overrides."""

    model_config = ConfigDict(arbitrary_types_allowed=True)
    scenario: Scenario
    path: Path | None
    raw: dict[str, Any]
    text: str
    overrides: list[str] = []
    calibration: bool | Path | None = None
    """The parameter set the rig was built from: True calibrated (twin/data/calibrated.toml), False built-in, a parameter file; None: not recorded."""
    folder: Path | None = None
    """Where relative paths (a ride file) start when there is no ``path``; None: the working folder."""
    origin: str = "<scenario>"
    """How error messages name a scenario that has no ``path``."""
    rig_description: Any = None
    """The rig's description (:class:`twin.rig.description.Described`) the rig's values were read from; None: not recorded."""
    warnings: list[str] = []
    """One line each about a value accepted but perhaps not meant (:func:`~.bare_numbers.bare_number_warnings`)."""
    plugin_params: dict[str, dict[str, float]] = {}
    """A plugin controller's parameters that its class's ``param_units`` declares, in SI as its constructor got them,
    by the key of their table (``controller``, ``controller.law``): :func:`~.command.check_inputs` builds the plugin,
    :func:`dump_resolved` writes them so. Empty: no plugin, or a scenario not loaded from a file or a text."""

    @property
    def is_network(self) -> bool:
        """Whether it runs on a described network rig (:mod:`twin.run.network`), not the single circuit's layout."""
        from ..rig.description.single import is_single_circuit

        return self.rig_description is not None and not is_single_circuit(self.rig_description)

    @property
    def base_dir(self) -> Path:
        """Where the scenario's relative paths start: the file's folder, else :attr:`folder` or the working folder."""
        if self.path:
            return self.path.parent
        return self.folder if self.folder is not None else Path.cwd()

    @property
    def source(self) -> str:
        """How error messages name this scenario: its file, or :attr:`origin` (control characters escaped, :func:`~.errors.shown_path`)."""
        return shown_path(self.path) if self.path else shown_path(self.origin)

    def error(self, key: str, message: str) -> ScenarioError:
        """A :class:`ScenarioError` about ``key``, naming the ``--set`` item that set it, if any."""
        return ScenarioError(line(self.source, key, message, blame(self.overrides, key.split("."), ())))


def dump_resolved(loaded: LoadedScenario) -> dict[str, Any]:
    """The fully resolved scenario (every default filled in, SI units; a plugin controller's ``params`` in SI where its
    class's ``param_units`` declares a unit, the others as written: :attr:`LoadedScenario.plugin_params`) as plain data; on a network rig with its
    description as it runs (``rig_description``: every element's values, the datasheet tables' SHA-256) instead of
    the single circuit's parameter groups."""
    resolved = loaded.scenario.model_dump(mode="json")
    for key, params in loaded.plugin_params.items():  # a plugin's quantities in SI, the others as written
        table = resolved
        for part in key.split("."):
            table = table[part]
        table["params"].update(params)
    if loaded.is_network:
        import hashlib

        described = loaded.rig_description
        tables = {name: hashlib.sha256(table.path.read_bytes()).hexdigest() for name, table in described.tables.items()}
        resolved.pop("rig", None)
        resolved["rig_description"] = {
            "name": described.name,
            "path": str(described.path),
            **described.description.model_dump(mode="json"),
            "tables_sha256": tables,
        }
    return resolved
