"""The rig description's tables: the carrier, the shaker posts, the pneumatic elements and the shared gas/sensor groups.

Every element is a named table (``[springs.front]``, ``[volumes.tank]``) whose keys are the parameters of the
thesis rig's part of that kind (:mod:`twin.rig.params`), plus where it sits and what it joins. A key an element
leaves unset is the thesis rig's value of that part (the shipped calibration's where it is calibrated), so a
description states only what differs from Wang's rig, and ``twin rig show`` prints every value in effect.

Positions are on the carrier's footprint, ``[x, y]`` in metres from its centre of mass: x forward (pitch: the
front goes down for positive pitch), y to the left (roll: the left goes up for positive roll).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from ...util.schema import KeyedError, Strict
from ...util.units import UnitError, to_si
from ..params import (
    AbsolutePressure,
    AccumulatorParams,
    Area,
    CarrierParams,
    Frequency,
    GasParams,
    Group,
    Length,
    PipeParams,
    Pressure,
    SensorParams,
    ShakerParams,
    SpringParams,
    ThermalParams,
    ThesisModelParams,
    Time,
    ValveParams,
    in_si,
    param,
)

Inertia = Annotated[float, in_si("kg*m**2")]
Speed = Annotated[float, in_si("m/s")]
Position = Annotated[list[Length], Field(min_length=2, max_length=2)]
DOFS = ("heave", "heave_pitch", "heave_pitch_roll")
"""The carrier's degrees of freedom: heave only (between vertical guides), heave + pitch (a beam), heave + pitch + roll (a body)."""
MAX_POSTS = 4
ATMOSPHERE = "atmosphere"
"""The name of the ambient air, a chamber of fixed pressure (``rig.gas.ambient_pressure``) every description has."""


class Meta(Strict):
    title: str = ""
    source: str = ""
    notes: str = ""


class CarrierSpec(CarrierParams):
    """The sprung body: its mass and guide friction (the thesis carrier's unless set), its freedoms and inertia."""

    dof: Literal["heave", "heave_pitch", "heave_pitch_roll"] = Field("heave", description="degrees of freedom of the carrier")
    inertia: Annotated[list[Inertia], Field(min_length=3, max_length=3)] = param(
        [5.98, 8.08, 11.67],
        "kg*m^2",
        "principal moments about the centre of mass (roll x, pitch y, yaw z); the thesis carrier's: plates 0.56 x 0.40 m",
    )
    size: Annotated[list[Length], Field(min_length=3, max_length=3)] = param(
        [0.8, 0.44, 0.2], "m", "drawn size (x length, y width, z height) of the carrier's frame and plates"
    )


class PostSpec(ShakerParams):
    """A shaker post (servo-hydraulic cylinder and table) under one or more springs."""

    position: Position = param([0.0, 0.0], "m", "x, y of the post's axis on the footprint")
    delay: Time = param(0.0, "s", "the post plays the scenario's excitation this much later (a road: the wheelbase over the speed)", ge=0)


class SpringSpec(SpringParams):
    """An air spring between a post's table and the carrier (the thesis's parametric sleeve unless set)."""

    post: str = Field("", description="the post the spring stands on ('' when the rig has one post)")
    table: str = Field(
        "",
        description="a datasheet table (CSV: force against height at gauge pressures, volume against height), relative to the description; '' for the parametric sleeve",
    )
    position: Position = param([0.0, 0.0], "m", "x, y of the spring's axis on the footprint")
    pressure: AbsolutePressure | None = param(None, "Pa", "absolute gas pressure at the start; None: trimmed to carry the load at nominal height")


TABLE_GIVES = ("aeff0", "aeff_slope", "volume0", "dvdx")
"""A datasheet spring's keys its table gives (at nominal height)."""


class VolumeSpec(AccumulatorParams):
    """A volume: an accumulator, a tank, a reservoir; fixed, or with a piston moved by an actuator (``piston_area`` > 0).

    A piston volume is ``volume + piston_area * x`` with the piston at ``x`` [m] between ``-piston_stroke`` and
    ``+piston_stroke`` (``volume`` at ``x = 0``, where it starts). Its actuator follows a position command through a
    first-order lag (``piston_bandwidth``) and a rate limit (``piston_rate_limit``), as the valve's opening follows its
    voltage; a controller commands the position (the volume's name is its actuator), else it holds ``x = 0``."""

    pressure: AbsolutePressure | None = param(None, "Pa", "absolute pressure at the start; None: that of the spring it is joined to")
    piston_area: Area = param(0.0, "m^2", "area of a piston that moves a wall of the volume (0: a fixed volume)", ge=0)
    piston_stroke: Length = param(0.1, "m", "the piston moves this far either way of x = 0", gt=0)
    piston_bandwidth: Frequency = param(5.0, "Hz", "-3 dB bandwidth of the piston actuator's position loop", gt=0)
    piston_rate_limit: Speed = param(0.5, "m/s", "the piston's largest speed", gt=0)

    @model_validator(mode="after")
    def _keeps_a_volume(self) -> VolumeSpec:
        if self.piston_area * self.piston_stroke >= self.volume:
            raise KeyedError(
                "piston_area",
                f"the piston at -piston_stroke would leave no volume: piston_area x piston_stroke = {self.piston_area * self.piston_stroke:.4g} m^3 "
                f">= volume {self.volume:.4g} m^3",
            )
        return self

    @property
    def is_piston(self) -> bool:
        """Whether a piston moves a wall of this volume (an actuator of the rig)."""
        return self.piston_area > 0.0


class PipeSpec(PipeParams):
    """A pipe between two chambers, with an optional valve inline (at ``valve_position`` of its volume from ``between[0]``)."""

    between: Annotated[list[str], Field(min_length=2, max_length=2)] = Field(..., description="the two chambers the pipe joins")
    valve: str = Field("", description="a valve sitting in the pipe ('' for none)")


VALVE_KINDS = ("proportional", "on_off", "check", "levelling")
KIND_KEYS = {
    "check": ("cracking_pressure", "full_open_pressure"),
    "levelling": ("spring", "supply", "exhaust", "dead_band", "delay", "full_flow_error"),
}
"""The keys only a valve of that kind takes."""


class ValveSpec(ValveParams):
    """A valve (the thesis's proportional solenoid valve unless set): its orifice, lag and ratings are the thesis valve's keys.

    ``kind``: ``proportional`` (opening linear in the driver voltage from ``crack_voltage`` to ``full_voltage``),
    ``on_off`` (fully open at or above ``crack_voltage``, else shut; through the same lag), ``check`` (opens by the
    pressure difference from ``between[0]`` to ``between[1]``: shut below ``cracking_pressure``, fully open at
    ``full_open_pressure``, never backwards), ``levelling`` (a height-control valve on ``spring``: it fills the spring
    from ``supply`` when the spring stands lower than its trim height by more than half the ``dead_band``, exhausts it
    to ``exhaust`` when higher, fully open ``full_flow_error`` beyond the band's edge; it acts on the height averaged
    over ``delay``, a first-order lag, as delay valves and electronic levelling do so road motion does not pump air).
    """

    kind: Literal["proportional", "on_off", "check", "levelling"] = "proportional"
    between: Annotated[list[str], Field(min_length=2, max_length=2)] | None = Field(None, description="the two chambers a valve not in a pipe joins")
    cracking_pressure: Pressure = param(0.2e5, "Pa", "check valve: the pressure difference it starts to open at", ge=0)
    full_open_pressure: Pressure = param(0.5e5, "Pa", "check valve: the pressure difference it is fully open at", gt=0)
    spring: str = Field("", description="levelling valve: the spring whose height it holds")
    supply: str = Field("", description="levelling valve: the chamber it fills from (a supply or a tank)")
    exhaust: str = Field(ATMOSPHERE, description="levelling valve: the chamber it exhausts to")
    dead_band: Length = param(0.006, "m", "levelling valve: total width of the band of height error it does not act in", ge=0)
    delay: Time = param(1.0, "s", "levelling valve: time constant of the height average it acts on (0: the height itself)", ge=0)
    full_flow_error: Length = param(0.01, "m", "levelling valve: height error beyond the band's edge at which it is fully open", gt=0)

    @model_validator(mode="after")
    def _keys_of_its_kind(self) -> ValveSpec:
        for kind, keys in KIND_KEYS.items():
            for key in keys:
                if kind != self.kind and key in self.model_fields_set:
                    raise KeyedError(key, f"only a {kind} valve takes it; this valve's kind is {self.kind!r}")
        if self.kind == "levelling":
            for key in ("spring", "supply"):
                if not getattr(self, key):
                    raise KeyedError(key, "expected the name of the " + ("spring it holds" if key == "spring" else "chamber it fills from"))
            if self.between is not None:
                raise KeyedError("between", "a levelling valve is joined by its spring, supply and exhaust; remove 'between'")
        if self.kind == "check" and self.full_open_pressure <= self.cracking_pressure:
            raise KeyedError(
                "full_open_pressure", f"expected more than cracking_pressure ({self.cracking_pressure:g} Pa), got {self.full_open_pressure:g} Pa"
            )
        return self


class SupplySpec(Group):
    """A supply of air at a fixed pressure (a compressor and regulator)."""

    pressure: AbsolutePressure = param(..., "Pa", "absolute supply pressure", gt=0)


class InstrumentSpec(Strict):
    """A transducer: ``position`` on a spring (the carrier above it) or a post (its table), or ``pressure`` of a
    chamber (gauge); volts = ``sensitivity`` x the quantity, with the ``[sensors]`` noise and A/D."""

    kind: Literal["position", "pressure"]
    on: str = Field(..., description="the spring or post (position), the spring or volume (pressure) it measures")
    sensitivity: float | str | None = Field(None, description="[V/m or V/Pa] default: [sensors] position_sensitivity or pressure_sensitivity")

    @model_validator(mode="after")
    def _sensitivity_in_its_unit(self) -> InstrumentSpec:
        if self.sensitivity is not None:
            unit = "V/m" if self.kind == "position" else "V/Pa"
            try:
                value = to_si(self.sensitivity, unit)
            except UnitError as err:
                raise KeyedError("sensitivity", f"expected a sensitivity in {unit} for a {self.kind} transducer: {err}") from None
            if not value > 0:
                raise KeyedError("sensitivity", f"expected a sensitivity above 0 {unit}, got {value:g}")
            object.__setattr__(self, "sensitivity", value)
        return self


class RigDescription(Strict):
    """A whole rig: ``[meta]``, ``[carrier]``, ``[posts.*]``, ``[springs.*]``, ``[volumes.*]``, ``[pipes.*]``, ``[valves.*]``,
    ``[supplies.*]`` and the shared ``[gas]``, ``[thermal]``, ``[sensors]``, ``[thesis]`` groups of :mod:`twin.rig.params`."""

    meta: Meta = Meta()
    carrier: CarrierSpec = Field(default_factory=CarrierSpec)
    posts: dict[str, PostSpec] = Field(..., min_length=1)
    springs: dict[str, SpringSpec] = Field(..., min_length=1)
    volumes: dict[str, VolumeSpec] = {}
    pipes: dict[str, PipeSpec] = {}
    valves: dict[str, ValveSpec] = {}
    supplies: dict[str, SupplySpec] = {}
    gas: GasParams = Field(default_factory=GasParams)
    thermal: ThermalParams = Field(default_factory=ThermalParams)
    sensors: SensorParams = Field(default_factory=SensorParams)
    thesis: ThesisModelParams = Field(default_factory=ThesisModelParams)
    instruments: dict[str, InstrumentSpec] = Field(
        default_factory=dict,
        description="the transducers by name; none given: a position transducer above each spring (xs_<spring>) and on each post (xd_<post>), a pressure transducer on each spring (p_<spring>)",
    )

    @field_validator("posts")
    @classmethod
    def _at_most_four_posts(cls, posts: dict[str, PostSpec]) -> dict[str, PostSpec]:
        if len(posts) > MAX_POSTS:
            raise KeyedError(list(posts)[MAX_POSTS], f"expected at most {MAX_POSTS} shaker posts, got {len(posts)}: {', '.join(posts)}")
        return posts
