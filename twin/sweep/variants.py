"""Variant generation: a sweep's points as lists of ``--set`` overrides.

Each variant is the base scenario plus ``--set`` items (the sweep's ``set``,
then its controller, then one item per swept parameter), so any row of a
sweep can be re-run alone with ``twin run BASE --set ...``.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .spec import Parameter, SweepSpec

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass(frozen=True)
class NamedController:
    """A controller dimension's entry given from Python (``twin.sweep.run(spec, controllers=[...])``) with its label:
    a controller ``table``, or ``make``, a :class:`~twin.control.Controller` (or ``RigController``) instance or a
    zero-argument factory of one, run in the sweep's own process in place of the base scenario's controller (whose
    table, its rate, stays)."""

    label: str
    table: dict | None = None
    make: Any = None


@dataclass
class Variant:
    """One point of a sweep."""

    index: int  # 1-based, in generation order
    overrides: list[str]  # --set items applied to the base scenario, in order
    values: dict[str, Any] = field(default_factory=dict)  # swept key -> value as written
    controller: str | None = None  # label of the controller entry, if the sweep lists controllers
    controller_object: Any = None  # the entry's object (NamedController.make), run in the sweep's process

    @property
    def label(self) -> str:
        parts = [f"{k}={_show(v)}" for k, v in self.values.items()]
        if self.controller is not None:
            parts.insert(0, f"controller={self.controller}")
        return ", ".join(parts)


def toml_value(value: Any) -> str:
    """``value`` as a TOML inline value (what ``--set key=...`` reads back to the same value)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON string escapes are TOML basic-string escapes
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = (f"{k if _BARE_KEY.match(k) else json.dumps(k)} = {toml_value(v)}" for k, v in value.items())
        return "{" + ", ".join(items) + "}"
    raise TypeError(f"cannot write {value!r} as TOML")


def _show(value: Any) -> str:
    if isinstance(value, dict):
        return controller_label(value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def controller_label(entry: Any) -> str:
    """Short text for a controller entry: ``fixed voltage=6 V``, ``closed``, its --set items or an object's label."""
    if isinstance(entry, NamedController):
        return entry.label
    if isinstance(entry, dict):
        rest = " ".join(f"{k}={_show(v)}" for k, v in entry.items() if k != "type")
        return f"{entry.get('type', '?')} {rest}".strip()
    items = [entry] if isinstance(entry, str) else list(entry)
    return " ".join(item.removeprefix("controller.") for item in items)


def _controller_overrides(entry: Any) -> list[str]:
    if isinstance(entry, NamedController):  # an object: the base's [controller] table stays, the object runs at its rate
        return [] if entry.table is None else [f"controller={toml_value(entry.table)}"]
    if isinstance(entry, dict):
        return [f"controller={toml_value(entry)}"]
    return [entry] if isinstance(entry, str) else list(entry)


def _points(spec: SweepSpec) -> list[dict[str, Any]]:
    """The parameter assignments of every point (before the controller dimension)."""
    params = spec.parameters
    if not params:
        return [{}]
    if spec.mode == "grid":
        lists = [p.grid_values() for p in params]
        return [dict(zip((p.key for p in params), combo)) for combo in itertools.product(*lists)]
    if spec.mode == "zip":
        lists = [p.grid_values() for p in params]
        return [dict(zip((p.key for p in params), combo)) for combo in zip(*lists)]
    if spec.mode == "optimize":  # the search space's two corners (first values, lower bounds; last, upper): checked before a trial
        return [{p.key: _corner(p, end) for p in params} for end in (0, -1)]
    u = unit_samples(spec)
    return [{p.key: _at(p, u[i, j]) for j, p in enumerate(params)} for i in range(u.shape[0])]


def _corner(p: Parameter, end: int) -> Any:
    if p.values is not None:
        return p.values[end]
    assert p.range is not None
    return p.range.value(p.range.low if end == 0 else p.range.high)


def unit_samples(spec: SweepSpec) -> np.ndarray:
    """The sampled modes' points in the unit cube [0, 1]^d (one row per point, ``d`` parameters; a range maps a
    coordinate through :meth:`twin.sweep.spec.Range.at`, log-uniformly with ``log``): uniform random, a Latin
    hypercube, Saltelli's scheme for Sobol' indices (N (d + 2) points, first and total order) or Morris trajectories
    (N (d + 1) points on ``levels`` levels), SALib's, seeded."""
    n, d, seed = spec.samples, len(spec.parameters), spec.seed
    if n is None:
        raise ValueError(f"sweep {spec.name}: mode {spec.mode!r} needs samples")
    if spec.mode in ("sobol", "morris"):
        problem = {"num_vars": d, "names": [p.key for p in spec.parameters], "bounds": [[0.0, 1.0]] * d}
        if spec.mode == "sobol":
            from SALib.sample import sobol

            return sobol.sample(problem, n, calc_second_order=False, seed=seed)
        from SALib.sample import morris

        return morris.sample(problem, n, num_levels=spec.levels, seed=seed)
    rng = np.random.default_rng(seed)
    if spec.mode == "random":
        return rng.random((n, d))
    from scipy.stats import qmc

    try:
        engine = qmc.LatinHypercube(d=d, rng=rng)
    except TypeError:  # SciPy < 1.15 takes the generator as ``seed``
        engine = qmc.LatinHypercube(d=d, seed=rng)
    return engine.random(n)


def _at(p: Parameter, u: float) -> Any:
    if p.values is not None:
        n = len(p.values)
        return p.values[min(int(u * n), n - 1)]
    if p.range is None:
        raise ValueError(f"parameter {p.key}: neither values nor a range")
    return p.range.at(float(u))


def generate(spec: SweepSpec) -> list[Variant]:
    """Every variant of the sweep, in a deterministic order (controllers vary slowest)."""
    points = _points(spec)
    controllers = spec.controllers if spec.controllers else [None]
    variants: list[Variant] = []
    for entry in controllers:
        for point in points:
            overrides = list(spec.set)
            if entry is not None:
                overrides += _controller_overrides(entry)
            by_key = {q.key: q for q in spec.parameters}
            overrides += [f"{k}={toml_value(v)}" for key, value in point.items() for k, v in by_key[key].assignments(value)]
            label = controller_label(entry) if entry is not None else None
            obj = entry.make if isinstance(entry, NamedController) else None
            variants.append(Variant(len(variants) + 1, overrides, dict(point), label, obj))
    return variants


def with_controllers(spec: SweepSpec, controllers: Any) -> SweepSpec:
    """``spec`` with its controller dimension replaced by ``controllers``: what :func:`twin.compare.run` takes (specs
    such as ``"fixed:7V"``, controller tables, instances or zero-argument factories, or a dict from labels to them;
    :func:`twin.control.specs.controller_entries`), each a :class:`NamedController` with its label."""
    from dataclasses import replace

    from ..control.specs import controller_entries
    from ..util.errors import ScenarioError
    from .spec import SENSITIVITY, SweepError

    if spec.mode in SENSITIVITY or spec.mode == "optimize":
        raise SweepError(f"{spec.source}: controllers: mode {spec.mode!r} takes no controller dimension (run it once per controller)")
    if any(p.key == "controller" for p in spec.parameters):
        raise SweepError(f"{spec.source}: controllers: the sweep already varies 'controller' as a parameter; give one or the other")
    try:
        entries = controller_entries(controllers)
    except ScenarioError as err:
        raise SweepError(str(err)) from None
    if not entries:
        raise SweepError(f"{spec.source}: controllers: expected at least one controller")
    labels = [label for label, _, _ in entries]
    if len(set(labels)) != len(labels):
        raise SweepError(f"{spec.source}: controllers: two entries are labelled alike ({', '.join(labels)}): give each its own label")
    return replace(spec, controllers=[NamedController(label, table, obj) for label, table, obj in entries])


def dimensions(spec: SweepSpec) -> list[str]:
    """Names of the swept dimensions (``controller`` first if the sweep lists controllers)."""
    dims = [p.key for p in spec.parameters]
    if spec.controllers and len(spec.controllers) > 1:
        dims.insert(0, "controller")
    return dims
