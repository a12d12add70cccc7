"""What a sweep file in ``mode = "optimize"`` asks: objectives, constraints, a budget and a sampler (parsed here, run
by :mod:`twin.sweep.optimize`)::

    mode = "optimize"
    trials = 40                     # the budget: this many trials ...
    # time_limit = "20 min"         # ... and/or a wall-time limit (new trials stop being asked after it)
    # sampler = "tpe"               # tpe (default for one objective), nsga2 (default for several), cmaes, random
    # seed = 1

    [[objective]]
    metric = "rms_as_wk_m_s2"       # any metric of metrics.json
    direction = "minimize"          # or "maximize"

    [[constraint]]
    metric = "bumpstop_hits"
    max = 0                         # and/or min = ...; a quantity in any unit of the metric's ("1.5 in")

Every ``[[parameter]]`` needs a range (``min``/``max``, ``log = true`` for log-uniform; integer bounds give whole
numbers) or a ``values`` list (a choice, e.g. whole controller tables under ``key = "controller"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

STUDY_KEYS = ("objective", "constraint", "trials", "time_limit", "sampler")
SAMPLERS = ("tpe", "nsga2", "cmaes", "random")
DIRECTIONS = ("minimize", "maximize")


@dataclass(frozen=True)
class Objective:
    metric: str
    direction: str  # minimize | maximize


@dataclass(frozen=True)
class Constraint:
    """``metric`` kept at or below ``high`` and at or above ``low`` (SI; None: no such side); ``text`` as written."""

    metric: str
    low: float | None
    high: float | None
    text: str

    def violation(self, value: float) -> float:
        """How far ``value`` is outside (> 0), or inside (<= 0): Optuna's convention for a constraint."""
        sides = [value - self.high] if self.high is not None else []
        sides += [self.low - value] if self.low is not None else []
        return max(sides)


@dataclass(frozen=True)
class Study:
    objectives: tuple[Objective, ...]
    constraints: tuple[Constraint, ...]
    trials: int | None
    time_limit_s: float | None
    sampler: str


def parse_study(raw: dict[str, Any], source: str, fail) -> Study:
    """The study of a sweep table in mode ``optimize``; ``fail(source, key, message)`` makes the one-line SweepError."""
    objectives = tuple(_objective(source, i, t, fail) for i, t in enumerate(_tables(raw, "objective", source, fail)))
    if not objectives:
        raise fail(source, "objective", "missing required key; mode 'optimize' needs at least one [[objective]] (metric, direction)")
    if len({o.metric for o in objectives}) < len(objectives):
        raise fail(source, "objective", "expected each metric once")
    constraints = tuple(_constraint(source, i, t, fail) for i, t in enumerate(_tables(raw, "constraint", source, fail)))
    trials = raw.get("trials")
    if trials is not None and (isinstance(trials, bool) or not isinstance(trials, int) or trials < 1):
        raise fail(source, "trials", f"expected a whole number >= 1, got {trials!r}")
    limit = raw.get("time_limit")
    limit_s = None if limit is None else _seconds(source, limit, fail)
    if trials is None and limit_s is None:
        raise fail(source, "trials", "missing required key; mode 'optimize' needs a budget: trials = N and/or time_limit = '20 min'")
    sampler = raw.get("sampler", "tpe" if len(objectives) == 1 else "nsga2")
    if sampler not in SAMPLERS:
        raise fail(source, "sampler", f"expected one of {', '.join(SAMPLERS)}, got {sampler!r}")
    if sampler == "cmaes" and len(objectives) > 1:
        raise fail(source, "sampler", "cmaes optimizes one objective; for several take nsga2")
    return Study(objectives, constraints, trials, limit_s, sampler)


def _tables(raw: dict[str, Any], key: str, source: str, fail) -> list[dict]:
    tables = raw.get(key, [])
    tables = [tables] if isinstance(tables, dict) else tables
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise fail(source, key, f"expected [[{key}]] tables")
    return tables


def _objective(source: str, i: int, table: dict, fail) -> Objective:
    where = f"objective[{i + 1}]"
    unknown = set(table) - {"metric", "direction"}
    if unknown:
        raise fail(source, f"{where}.{sorted(unknown)[0]}", "unknown key; expected metric, direction")
    metric = table.get("metric")
    if not isinstance(metric, str) or not metric:
        raise fail(source, f"{where}.metric", "missing required key; expected a metric of metrics.json (e.g. 'rms_as_wk_m_s2')")
    direction = table.get("direction", "minimize")
    if direction not in DIRECTIONS:
        raise fail(source, f"{where}.direction", f"expected minimize or maximize, got {direction!r}")
    return Objective(metric, direction)


def _constraint(source: str, i: int, table: dict, fail) -> Constraint:
    from ..scenario.metric_names import metric_unit
    from ..util.units import UnitError, to_si

    where = f"constraint[{i + 1}]"
    unknown = set(table) - {"metric", "max", "min"}
    if unknown:
        raise fail(source, f"{where}.{sorted(unknown)[0]}", "unknown key; expected metric, max, min")
    metric = table.get("metric")
    if not isinstance(metric, str) or not metric:
        raise fail(source, f"{where}.metric", "missing required key; expected a metric of metrics.json (e.g. 'bumpstop_hits')")
    if "max" not in table and "min" not in table:
        raise fail(source, where, "expected a bound: max = ... and/or min = ...")
    bounds: dict[str, float | None] = {"max": None, "min": None}
    for side in ("max", "min"):
        if side not in table:
            continue
        value = table[side]
        try:
            number = float(value) if not isinstance(value, str) else to_si(value, metric_unit(metric).replace("^", "**"))
        except (ValueError, TypeError, UnitError) as err:
            raise fail(
                source, f"{where}.{side}", f"expected a number or a quantity in a unit of {metric_unit(metric)}, got {value!r} ({err})"
            ) from None
        if isinstance(value, bool) or not math.isfinite(number):
            raise fail(source, f"{where}.{side}", f"expected a finite bound, got {value!r}")
        bounds[side] = number
    text = " and ".join(f"{metric} {'<=' if side == 'max' else '>='} {table[side]}" for side in ("max", "min") if side in table)
    return Constraint(metric, bounds["min"], bounds["max"], text)


def _seconds(source: str, value: Any, fail) -> float:
    from ..util.units import UnitError, to_si

    try:
        seconds = float(value) if not isinstance(value, str) else to_si(value, "s")
    except (ValueError, TypeError, UnitError) as err:
        raise fail(source, "time_limit", f"expected a duration ('20 min', or seconds), got {value!r} ({err})") from None
    if isinstance(value, bool) or not seconds > 0 or not math.isfinite(seconds):
        raise fail(source, "time_limit", f"expected a positive duration, got {value!r}")
    return seconds
