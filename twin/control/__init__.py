"""Valve controllers and their scenario configuration.

Each controller type has a config model (the ``[controller]`` table of a
scenario, discriminated by ``type``) and a class implementing
:class:`~twin.control.base.Controller`. Add a controller by adding both here.

=============  =============================================================  ==========================
``type``       law                                                            module
=============  =============================================================  ==========================
``closed``     valve shut                                                     :mod:`.passive`
``fixed``      valve held at a voltage                                        :mod:`.passive`
``hybrid``     Fig. 7.1: H-infinity reference, sliding-mode force, V = f(C)   :mod:`.hybrid`
``hinf``       H-infinity force alone, V = f(C)                               :mod:`.hinf`
``skyhook``    skyhook, on/off or continuous                                  :mod:`.semiactive`
``groundhook`` groundhook, on/off or continuous                               :mod:`.semiactive`
``python``     a user's :class:`Controller` subclass (a file, a module, an entry point)  :mod:`.plugins`
``external``   another process's answer at every sample (ZeroMQ, lock-step or real time)  :mod:`.external`
``decentral``  ``decentralized``: one single-spring law per spring of a network rig      :mod:`.rig_controller`
``modal_sky``  ``modal_skyhook``: skyhook of the body's heave, pitch, roll, every valve   :mod:`.modal_skyhook`
=============  =============================================================  ==========================

:class:`RigController` is the interface of many valves on a described rig (readings and commands by name); every
:class:`Controller` runs on a single-spring network rig through :class:`~.rig_controller.SpringLaw`, unchanged.

:class:`Controller` is the public, stable interface a user's law implements (docs/controllers-yours.md).

Every quantity takes a bare SI number or a string with units
(``velocity_bandwidth = "20 Hz"``, ``phi = "0.05 m/s"``, ``row_hysteresis = "0.02 in"``).

It may import :mod:`twin.rig` (the parameters) and :mod:`twin.util`; neither the rig's MuJoCo model, its loop nor
its pneumatics (an import contract), nor :mod:`twin.excitation`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import ConfigDict, Field, field_validator, model_validator

from ..rig.params import Damping, Force, Frequency, Length, Mass, PerSecond, Time, Voltage, in_si
from ..util.realtime_priority import DEFAULT_PRIORITY, HIGHEST
from ..util.schema import NO_BOOL, STRICT, Strict
from ..util.units import INCH
from .base import Controller
from .errors import ControllerDiverged
from .passive import ClosedValve, FixedVoltage
from .rig_controller import Readings, RigController, RigView, SpringUnit

Speed = Annotated[float, in_si("m/s")]
Stiffness = Annotated[float, in_si("N/m")]

CONTROLLER_NAMES = ("synthesized", "thesis", "thesis_corrected")


class _ControllerConfig(Strict):
    rate: Frequency = Field(1000.0, ge=1, description="[Hz] sample rate, at least 1 Hz; the physics rate must be a whole multiple")


class ClosedConfig(_ControllerConfig):
    """Valve shut for the whole run."""

    type: Literal["closed"] = "closed"

    def build(self) -> Controller:
        return ClosedValve(self.rate)


class FixedConfig(_ControllerConfig):
    """Valve held at ``voltage``."""

    type: Literal["fixed"]
    voltage: Voltage = Field(..., ge=0, le=10, description="[V] driver voltage, 0-10 V (opens at 4 V, full at 9 V)")

    def build(self) -> Controller:
        return FixedVoltage(self.rate, self.voltage)


class _ValveChainConfig(_ControllerConfig):
    """Shared by every controller that turns a force demand into a valve voltage."""

    velocity_bandwidth: Frequency = Field(20.0, gt=0, description="[Hz] -3 dB corner of the position/velocity state-variable filters")
    mapping: Annotated[Literal[1, 2], NO_BOOL] = Field(
        2, description="[1] Appendix D V = f(C) set: 1 (about 5-7 V) or 2 (5.75-8 V, the thesis's choice)"
    )
    amplitude_time_constant: Time = Field(2.0, gt=0, description="[s] window of the online excitation-amplitude estimate (row selection)")
    row_hysteresis: Length = Field(0.02 * INCH, ge=0, description="[m] the amplitude estimate must pass a row midpoint by this much to change rows")
    velocity_deadband: Speed = Field(0.02, ge=0, description="[m/s] below this relative speed C = F/v is held at its last value")
    fit: Literal["printed", "endpoints"] = Field(
        "printed", description="V = f(C): the printed Appendix D polynomials, or the line through each row's C/V range corners"
    )

    def _damper(self):
        from .mapping import DampingToVoltage

        return DampingToVoltage(self.rate, self.mapping, self.amplitude_time_constant, self.row_hysteresis, self.velocity_deadband, self.fit)

    @model_validator(mode="after")
    def _bandwidth_below_nyquist(self):
        if not self.velocity_bandwidth < self.rate / 2:
            raise ValueError(f"velocity_bandwidth: {self.velocity_bandwidth:g} Hz must be below half the controller rate ({self.rate / 2:g} Hz)")
        return self


def _controller_spec(value: str, allow_passive: bool) -> str:
    names = CONTROLLER_NAMES + (("passive",) if allow_passive else ())
    if value in names:
        return value
    try:
        is_file = Path(value).is_file()
    except (OSError, ValueError):  # a name too long for the file system, a NUL character
        is_file = False
    if not is_file:
        raise ValueError(f"expected one of {', '.join(names)} or the path of a controller file written by `twin design hinf`, got {value!r}")
    from .hinf_design import read_controller

    read_controller(value)  # a file that cannot be read as a controller is this key's error, not the rig's
    return value


class HybridConfig(_ValveChainConfig):
    """Thesis Fig. 7.1: H-infinity reference -> sliding mode (6.25) -> C = F/v -> V = f(C)."""

    type: Literal["hybrid"]
    reference: str = Field(
        "synthesized",
        description="H-infinity K(s) of the reference: synthesized, thesis (Eq. 5.29 as printed), thesis_corrected, passive (no H-infinity), or a controller JSON file",
    )
    m: PerSecond = Field(200.0, gt=0, description="[1/s] sliding-surface slope (Eq. 6.15)")
    rho: Force = Field(-2000.0, lt=0, description="[N] switching gain (Eq. 6.25), negative")
    phi: Speed = Field(0.05, gt=0, description="[m/s] boundary-layer thickness (Eq. 6.26)")
    k_r: Stiffness = Field(22180.0, gt=0, description="[N/m] reference-model stiffness K_r (§6.4.1)")
    mass: Mass = Field(230.0, gt=0, description="[kg] reference-model and law mass M (Gn, Eq. 5.12)")
    c_dr: Damping = Field(5.22 * 230.0, ge=0, description="[N*s/m] reference-model damping C_dr (Gn's 5.22 x 230; not given in the thesis)")
    gamma_tol: float = Field(1e-3, gt=0, lt=0.5, description="[1] relative gamma tolerance of the synthesis (reference = synthesized)")

    @field_validator("reference")
    @classmethod
    def _reference(cls, value: str) -> str:
        return _controller_spec(value, allow_passive=True)

    def build(self) -> Controller:
        from .hinf import controller_matrices
        from .hybrid import HybridController
        from .smc import SlidingModeLaw

        k = None if self.reference == "passive" else controller_matrices(self.reference, self.gamma_tol)
        law = SlidingModeLaw(m=self.m, rho=self.rho, phi=self.phi, k_r=self.k_r, mass=self.mass)
        return HybridController(self.rate, law, k, self.c_dr, self._damper(), self.velocity_bandwidth)


class HinfConfig(_ValveChainConfig):
    """H-infinity force ``F_d = K(s)(0 - Xs)`` alone, realized by C = F/v -> V = f(C)."""

    type: Literal["hinf"]
    controller: str = Field("synthesized", description="K(s): synthesized, thesis (Eq. 5.29 as printed), thesis_corrected, or a controller JSON file")
    gamma_tol: float = Field(1e-3, gt=0, lt=0.5, description="[1] relative gamma tolerance of the synthesis (controller = synthesized)")

    @field_validator("controller")
    @classmethod
    def _controller(cls, value: str) -> str:
        return _controller_spec(value, allow_passive=False)

    def build(self) -> Controller:
        from .hinf import HinfController, controller_matrices

        return HinfController(self.rate, controller_matrices(self.controller, self.gamma_tol), self._damper(), self.velocity_bandwidth)


class _HookConfig(_ValveChainConfig):
    mode: Literal["on_off", "continuous"] = Field("on_off", description="on_off: v_on / v_off; continuous: C = F/v through the mapping")
    v_on: Voltage | None = Field(
        None, ge=0, le=10, description="[V] on/off 'on' voltage; default: the peak-damping voltage of the amplitude row (5.75-7 V)"
    )
    v_off: Voltage = Field(0.0, ge=0, le=10, description="[V] on/off 'off' voltage (0 V: valve shut, least damping)")


class SkyhookConfig(_HookConfig):
    """Skyhook: ``F = c_sky Xs'`` where a valve can make it."""

    type: Literal["skyhook"]
    c_sky: Damping = Field(1500.0, gt=0, description="[N*s/m] skyhook damping coefficient")

    def build(self) -> Controller:
        from .semiactive import Skyhook

        return Skyhook(self.rate, self.mode, self.c_sky, self._damper(), self.velocity_bandwidth, self.v_on, self.v_off)


class GroundhookConfig(_HookConfig):
    """Groundhook: ``F = -c_gnd Xd'`` where a valve can make it."""

    type: Literal["groundhook"]
    c_gnd: Damping = Field(1500.0, gt=0, description="[N*s/m] groundhook damping coefficient")

    def build(self) -> Controller:
        from .semiactive import Groundhook

        return Groundhook(self.rate, self.mode, self.c_gnd, self._damper(), self.velocity_bandwidth, self.v_on, self.v_off)


class PythonConfig(_ControllerConfig):
    """A user's controller class (:mod:`.plugins`), built as ``cls(rate, **params)``.

    The config holds the class's name, never the class: a sweep or compare worker, which gets the scenario
    pickled, loads it again from its file.
    """

    model_config = ConfigDict(**STRICT, serialize_by_alias=True)
    type: Literal["python"]
    class_: str = Field(
        ...,
        alias="class",
        min_length=1,
        description="file.py:Class (relative to the scenario's folder), module:Class, or a 'twin.controllers' entry-point name",
    )
    params: dict[str, Any] = Field(
        default_factory=dict, description="keyword arguments of the constructor; quantities in the units the class's param_units declares"
    )

    @field_validator("params")
    @classmethod
    def _names(cls, value: dict[str, Any]) -> dict[str, Any]:
        bad = [name for name in value if not name.isidentifier() or name == "rate"]
        if bad:
            raise ValueError(f"expected parameter names that are Python identifiers other than 'rate' (set rate in [controller]), got {bad[0]!r}")
        return value

    def build(self, base_dir: Path | None = None) -> Controller | RigController:
        """Load the class and build it; :class:`~.plugins.PluginError` (naming the key) when that fails."""
        from .plugins import build_plugin

        return build_plugin(self.class_, self.rate, self.params, base_dir if base_dir is not None else Path.cwd())


class ExternalConfig(_ControllerConfig):
    """Another process's controller (:mod:`.external`, :func:`twin.client.serve`), one request and reply per sample."""

    type: Literal["external"]
    address: str = Field(
        "tcp://127.0.0.1:5555", description="ZeroMQ endpoint the controller binds (tcp://host:port or ipc://path); loopback unless you write another"
    )
    timeout: Time = Field(
        2.0, gt=0, description="[s] how long to wait for each answer (and for the peer to appear, at the first sample); in real time: for any answer"
    )
    realtime: bool = Field(
        False, description="pace the samples to the wall clock; an answer that misses the next sample's time is not applied (hold), and counted"
    )
    realtime_priority: int = Field(
        DEFAULT_PRIORITY,
        ge=0,
        le=HIGHEST,
        description="real time: SCHED_FIFO priority (1-99) the twin's pacing thread asks for while the run goes (Linux; needs root, CAP_SYS_NICE "
        "or an rtprio limit, else the run goes on at normal priority with a warning); 0: normal scheduling",
    )

    @field_validator("address")
    @classmethod
    def _address(cls, value: str) -> str:
        scheme, sep, rest = value.partition("://")
        if not (sep and scheme in ("tcp", "ipc") and rest):
            raise ValueError(f"expected a ZeroMQ endpoint tcp://host:port or ipc://path, got {value!r}")
        return value

    inputs: list[str] = Field(
        default_factory=list, description="on a network rig (wire format 2): the transducers it gets, by name; empty: every one"
    )
    commands: list[str] = Field(
        default_factory=list, description="on a network rig (wire format 2): the actuators it answers for, by name; empty: every one"
    )

    def build(self) -> Controller:
        from .external import ExternalController

        return ExternalController(self.rate, self.address, self.timeout, self.realtime, self.realtime_priority)

    def build_for_rig(self) -> Any:
        """The wire-format-2 controller of a network rig (:class:`~.external.ExternalRigController`)."""
        from .external import ExternalRigController

        settings = (self.address, self.timeout, self.realtime, self.realtime_priority)
        return ExternalRigController(self.rate, *settings, inputs=tuple(self.inputs), commands=tuple(self.commands))


SingleSpringLawConfig = Annotated[
    ClosedConfig | FixedConfig | HybridConfig | HinfConfig | SkyhookConfig | GroundhookConfig | PythonConfig,
    Field(discriminator="type"),
]
"""A single-spring law a :class:`DecentralizedConfig` runs once per spring."""


class DecentralizedConfig(_ControllerConfig):
    """One instance of a single-spring law per spring of a described rig, each on its own spring's readings and valve.

    ``law`` is the law's table (any ``[controller]`` type but ``external``, without ``rate``: the instances run at
    ``controller.rate``); ``springs.<name>`` changes keys of the law for one spring (``[controller.springs.front_left]
    c_sky = "2 kN*s/m"``). Every spring of the rig runs an instance; :mod:`.rig_controller`."""

    type: Literal["decentralized"]
    law: SingleSpringLawConfig = Field(..., description="the single-spring law each spring runs (its [controller] table, without rate)")
    springs: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="per spring, keys of the law that differ on that spring (the rest as in law)"
    )

    @model_validator(mode="after")
    def _per_spring(self):
        if "rate" in self.law.model_fields_set:
            raise ValueError("law.rate: the instances run at controller.rate; set it there")
        for name in self.springs:
            self.law_of(name)
        return self

    def law_of(self, spring: str) -> Any:
        """The law of ``spring``: ``law`` with its ``springs.<spring>`` keys, at ``rate``; ValueError naming the key of a bad one."""
        from pydantic import TypeAdapter, ValidationError

        given = self.springs.get(spring, {})
        if "type" in given or "rate" in given:
            raise ValueError(f"springs.{spring}: every spring runs the same law at controller.rate; it may change the law's other keys only")
        table = {**self.law.model_dump(by_alias=True, exclude_unset=True), **given, "rate": self.rate}
        try:
            return TypeAdapter(SingleSpringLawConfig).validate_python(table)
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(part) for part in first["loc"][1:])
            raise ValueError(f"springs.{spring}.{where}: {first['msg']}") from None

    def build(self, springs: Sequence[str], base_dir: Path) -> Controller | Any:
        """The :class:`~.rig_controller.Decentralized` law over ``springs``; ValueError naming a ``springs.<name>`` the rig lacks."""
        from .rig_controller import Decentralized

        unknown = [name for name in self.springs if name not in springs]
        if unknown:
            raise ValueError(f"springs.{unknown[0]}: the rig has no spring {unknown[0]!r} (its springs: {', '.join(springs)})")
        return Decentralized(self.rate, {name: build_spring_law(self.law_of(name), base_dir) for name in springs})


class ModalSkyhookConfig(_HookConfig):
    """Skyhook on the body's heave, pitch and roll, shared out to every spring's valve (:mod:`.modal_skyhook`)."""

    type: Literal["modal_skyhook"]
    c_corner: Damping = Field(1500.0, gt=0, description="[N*s/m] the skyhook damping each corner would have; the modal gains' defaults")
    c_heave: Damping | None = Field(None, gt=0, description="[N*s/m] heave skyhook gain; default: number of springs x c_corner")
    c_pitch: Annotated[float, in_si("N*m*s/rad")] | None = Field(
        None, gt=0, description="[N*m*s/rad] pitch skyhook gain; default: c_corner x sum of x^2"
    )
    c_roll: Annotated[float, in_si("N*m*s/rad")] | None = Field(
        None, gt=0, description="[N*m*s/rad] roll skyhook gain; default: c_corner x sum of y^2"
    )

    def build(self) -> Any:
        from .modal_skyhook import ModalSkyhook

        gains = {"heave": self.c_heave, "pitch": self.c_pitch, "roll": self.c_roll}
        return ModalSkyhook(self.rate, self.mode, self.c_corner, gains, self._damper, self.velocity_bandwidth, self.v_on, self.v_off)


RIG_LAWS = ("decentralized", "modal_skyhook")
"""The ``[controller]`` types that control a described rig's many valves (and run only on one)."""

ControllerConfig = Annotated[
    ClosedConfig
    | FixedConfig
    | HybridConfig
    | HinfConfig
    | SkyhookConfig
    | GroundhookConfig
    | PythonConfig
    | ExternalConfig
    | DecentralizedConfig
    | ModalSkyhookConfig,
    Field(discriminator="type"),
]


def build_controller(config: Any, base_dir: Path) -> Controller | RigController:
    """The controller a scenario's ``[controller]`` config describes (a plugin's relative file starting at ``base_dir``)."""
    return config.build(base_dir) if isinstance(config, PythonConfig) else config.build()


def build_spring_law(config: Any, base_dir: Path) -> Controller:
    """:func:`build_controller` of a law of one spring; ValueError if it is a :class:`RigController` (scenario loading refuses those first)."""
    law = build_controller(config, base_dir)
    if not isinstance(law, Controller):
        raise ValueError(f"{type(law).__name__} is a RigController, not a single-spring Controller")
    return law


__all__ = [
    "Controller",
    "RigController",
    "Readings",
    "RigView",
    "SpringUnit",
    "ControllerConfig",
    "DecentralizedConfig",
    "ModalSkyhookConfig",
    "ControllerDiverged",
    "ClosedConfig",
    "FixedConfig",
    "HybridConfig",
    "HinfConfig",
    "SkyhookConfig",
    "GroundhookConfig",
    "PythonConfig",
    "ExternalConfig",
    "build_controller",
    "build_spring_law",
    "ClosedValve",
    "FixedVoltage",
]
