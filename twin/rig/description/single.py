"""The single-circuit rig: one post, one spring, one pipe with its valve, one volume, heave only — the thesis's layout.

A description of that layout is run by the twin's single-circuit model, whose parameters are the groups of
:class:`twin.rig.params.RigParams` (``rig.spring.*``, ``rig.valve.*``, ...): :func:`parameter_groups` gives the
values the description sets, as those groups, and the scenario's ``[rig]`` keys address its one element of each
kind by the group's name (``rig.spring.volume0``) or by the element's own (``rig.springs.bag.volume0``,
:func:`element_keys_as_groups`).
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel

from ...util.schema import KeyedError
from ..params import (
    AccumulatorParams,
    CarrierParams,
    GasParams,
    PipeParams,
    SensorParams,
    ShakerParams,
    SpringParams,
    ThermalParams,
    ThesisModelParams,
    ValveParams,
)
from .catalogue import Described

ELEMENT_GROUPS = {"springs": "spring", "volumes": "accumulator", "pipes": "pipe", "valves": "valve", "posts": "shaker"}
"""Element table -> the RigParams group of its one element in a single-circuit rig."""


def is_single_circuit(described: Described) -> bool:
    """Whether the description is the thesis's layout (module docstring), which the single-circuit model steps."""
    d, net = described.description, described.network
    if described.tables or any(v.kind != "proportional" for v in d.valves.values()) or any(v.is_piston for v in d.volumes.values()):
        return False  # a datasheet spring, another valve kind, a piston volume: the network model's
    if d.carrier.dof != "heave" or d.supplies or (len(d.posts), len(d.springs), len(d.volumes), len(d.pipes), len(d.valves)) != (1, 1, 1, 1, 1):
        return False
    (spring_name, spring), (volume_name,) = next(iter(d.springs.items())), tuple(d.volumes)
    post = next(iter(d.posts.values()))
    (path,) = net.paths
    return path.pipe is not None and path.valve is not None and set(path.ends) == {spring_name, volume_name} and spring.position == post.position


def _set_values(element: BaseModel, group: type[BaseModel]) -> dict[str, Any]:
    """The keys ``element`` sets (not its defaults) that are fields of ``group``."""
    return {name: getattr(element, name) for name in element.model_fields_set if name in group.model_fields}


def parameter_groups(described: Described) -> dict[str, dict[str, Any]]:
    """The values a single-circuit description sets, as ``[rig]`` groups of RigParams (SI floats); unset keys are absent."""
    d = described.description
    spring = next(iter(d.springs.values()))
    volume = next(iter(d.volumes.values()))
    pipe = next(iter(d.pipes.values()))
    groups: dict[str, dict[str, Any]] = {
        "carrier": _set_values(d.carrier, CarrierParams),
        "shaker": _set_values(next(iter(d.posts.values())), ShakerParams),
        "spring": _set_values(spring, SpringParams),
        "accumulator": _set_values(volume, AccumulatorParams),
        "pipe": _set_values(pipe, PipeParams),
        "valve": _set_values(next(iter(d.valves.values())), ValveParams),
        "gas": _set_values(d.gas, GasParams),
        "thermal": _set_values(d.thermal, ThermalParams),
        "sensors": _set_values(d.sensors, SensorParams),
        "thesis": _set_values(d.thesis, ThesisModelParams),
    }
    if "valve_position" in groups["pipe"] and pipe.between[0] != next(iter(d.springs)):
        groups["pipe"]["valve_position"] = 1.0 - pipe.valve_position  # the group's is the spring side's share
    operating = {}
    if spring.pressure is not None:
        operating["spring_pressure"] = spring.pressure
    if volume.pressure is not None:
        operating["accumulator_pressure"] = volume.pressure
    groups["operating"] = operating
    return {group: values for group, values in groups.items() if values}


def element_keys_as_groups(described: Described, table: dict[str, Any]) -> dict[str, Any]:
    """A scenario's ``[rig]`` table with its element keys (``springs.<name>``) written as the group of that one element;
    KeyedError (key relative to ``[rig]``) for an element the rig does not have."""
    out = {k: v for k, v in table.items() if k not in ELEMENT_GROUPS}
    d = described.description
    for plural, group in ELEMENT_GROUPS.items():
        entries = table.get(plural, {})
        if not isinstance(entries, dict):
            raise KeyedError(plural, f"expected a table of {plural} by name ({', '.join(getattr(d, plural))})")
        for name, values in entries.items():
            if name not in getattr(d, plural):
                raise KeyedError(f"{plural}.{name}", f"rig {described.name!r} has no such element; its {plural}: {', '.join(getattr(d, plural))}")
            if not isinstance(values, dict):
                raise KeyedError(f"{plural}.{name}", f"expected a table of the element's keys, got {values!r}")
            out[group] = {**out.get(group, {}), **values}
    return out


def shared_groups(described: Described) -> dict[str, dict[str, Any]]:
    """The values a network description sets in the groups it shares with the single circuit (gas, thermal, sensors)."""
    d = described.description
    groups = {"gas": _set_values(d.gas, GasParams), "thermal": _set_values(d.thermal, ThermalParams), "sensors": _set_values(d.sensors, SensorParams)}
    return {group: values for group, values in groups.items() if values}
