"""``twin fit``: estimate rig parameters from measured records, with standard errors and an identifiability verdict.

The estimate minimizes the time-domain output error of the chosen channels (default Xs and Ps) over one or
several records jointly: residual = (twin - measured) / RMS(measured - its mean), per record and channel, every
sample of the control grid. Each residual evaluation replays every record on the twin through
:func:`twin.measured.replay.replay_measured` (so :func:`twin.run_scenario`) with the trial values as ``--set``
items on the base scenario; the records are read and mapped once, and the shaker commands that make the twin's base
follow each record's are found once, at the start values (:func:`twin.measured.replay.track`). The optimizer is scipy ``least_squares``
(trust-region reflective, bounds) through :func:`twin.analysis.estimate.bounded_least_squares`, the plumbing
``twin calibrate`` uses too, in variables scaled by each parameter's start value, from several starts (the
current values, then log-uniform draws inside the bounds, seeded), run in parallel through
:func:`twin.batch.map_items`. The best start's Jacobian gives the standard errors and correlations
(:func:`twin.analysis.estimate.uncertainty`, J^T J scaled by the residual variance, inflated by the residuals'
correlation time), and the findings in plain words (correlations above 0.95, a collinearity index above 15: a
near-zero singular value and the combination it leaves undetermined, an estimate on its bound).

The result is a parameter file in the format of twin/data/calibrated.toml (``[rig.<group>.<name>]`` with value,
unit, standard error, the start value as ``default``, ...), with the provenance in ``[meta]``: the records and
their SHA-256, the channels, the cost, the date, the twin version and the set the values sit on (``base``).
Any command takes it with ``--calibration FILE``.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.estimate import Uncertainty, bounded_least_squares, correlation_time, rig_tables, uncertainty
from ..rig.params import PLAUSIBLE_SPAN, RigParams, calibration_choice, parameter_file
from ..scenario import ScenarioError
from .channel_map import QUANTITIES, ChannelMap, Measured

DEFAULT_CHANNELS = ("xs", "ps")
DEFAULT_SPAN = 3.0
"""Bounds when none are given: the start value divided and multiplied by this (inside the parameter's own limits)."""
DIFF_STEP = 1e-2
"""Finite-difference step of the Jacobian, relative to the scaled variables (a relative change of 1 %: smaller steps see the
simulation's switching (dry friction, the valve's thresholds) more than the parameter)."""
STANDARD_ERROR_METHOD = (
    "linearized at the optimum: covariance s^2 (J^T J)^-1, s^2 the residual variance times the residuals' correlation time "
    "(pooled over the records' and channels' blocks); coverage of the 95 % intervals checked on synthetic records in tests/test_fit_coverage.py"
)
"""How the standard errors are made (``fit.json`` and the parameter file say it)."""
Z95 = 1.959963984540054
"""The two-sided 95 % point of the normal distribution: ``interval_95`` = estimate -+ this x the standard error."""
INTERRUPTED = 10.0
"""Residual of every sample after a replay that stopped early (an interlock: the trial values drive the rig to its stops)."""


@dataclass(frozen=True)
class FitParameter:
    """A parameter to estimate: its scenario key (``rig.valve.discharge_coefficient``), SI unit, what it is, start and bounds [SI]."""

    key: str
    unit: str
    what: str
    start: float
    lower: float
    upper: float
    given_unit: str = ""
    """The unit the bounds were given in (``gal`` for ``2 gal:8 gal``; "" for bare SI numbers or default bounds)."""
    channel: str = ""
    """A channel map's offset (``map.xs.offset``): the twin channel it shifts (``xs_m``); "" for a rig parameter."""
    si_per_unit: float = 0.0
    """... and how much that channel's SI value moves per unit of the offset (-scale / sensitivity, or -scale)."""

    @property
    def scale(self) -> float:
        return abs(self.start) if self.start != 0 else self.upper - self.lower

    def in_given_unit(self, value: float) -> tuple[float, str] | None:
        """``value`` [SI] in :attr:`given_unit`, with it; None without one."""
        from ..util.units import to_si

        if not self.given_unit:
            return None
        return value / to_si(f"1 {self.given_unit}", self.unit.replace("^", "**")), self.given_unit


@dataclass
class StartResult:
    """One start of the optimizer: where it began and ended."""

    start: list[float]
    x: list[float]
    cost: float  # sum of squared residuals / 2 (scipy's)
    evaluations: int
    status: str
    jac: np.ndarray | None = None
    residuals: np.ndarray | None = None
    error: str = ""


@dataclass
class FitResult:
    """The best estimate over the starts, its uncertainty, and every start."""

    parameters: list[FitParameter]
    x: np.ndarray
    cost: float
    uncertainty: Uncertainty
    starts: list[StartResult]
    records: list[dict[str, Any]]
    channels: list[str]
    base: str  # built-in or calibrated
    inherited: dict[str, dict[str, Any]] = field(default_factory=dict)  # entries of a parameter file the fit started from
    network: bool = False  # fitted on a described network rig: element keys, given as --set (not a parameter file)

    @property
    def standard_errors(self) -> np.ndarray:
        return self.uncertainty.standard_errors


def parse_parameters(text: str, loaded, channel_map: ChannelMap | None = None) -> list[FitParameter]:
    """``--params``: comma-separated ``rig.<group>.<name>`` keys, each optionally ``=LOW:HIGH`` (quantities, e.g. ``2 gal:8 gal``),
    or ``map.<quantity>.offset`` (the zero of a channel of ``channel_map``, :func:`_map_offset`).

    Start values come from ``loaded`` (the base scenario); without bounds the span is the start value / and x
    :data:`DEFAULT_SPAN`, inside the parameter's limits and its plausible span. ScenarioError (one line naming
    ``--params`` and the key) for an unknown key, a bad bound, or a start of 0 without bounds.
    """

    out: list[FitParameter] = []
    items = [item.strip() for item in text.split(",") if item.strip()]
    if not items:
        raise _error("", "expected one or more rig.<group>.<name> keys, comma-separated")
    for item in items:
        key, _, bounds = (part.strip() for part in item.partition("="))
        if key.startswith("map."):
            if key in (p.key for p in out):
                raise _error(key, "given twice")
            out.append(_map_offset(key, bounds, channel_map))
            continue
        info, value = _element_field(key, loaded) if loaded.is_network else _group_field(key, loaded)
        if not isinstance(value, float) or not math.isfinite(value):
            raise _error(key, f"expected a finite real parameter to estimate, got {value!r}")
        if key in (p.key for p in out):
            raise _error(key, "given twice")
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        unit = str(extra.get("unit", "1"))
        low, high = _limits(info, unit)
        if bounds:
            lower, upper = _parse_bounds(key, bounds, unit, f"{key}=0.5:2 or with units")
            if lower < low or upper > high:
                raise _error(key, f"bounds {lower:.6g}:{upper:.6g} {unit} leave the parameter's possible values {low:.6g} to {high:.6g} {unit}")
        elif value == 0.0:
            raise _error(key, f"its value is 0 {unit}: give bounds, {key}=LOW:HIGH")
        else:
            lower, upper = sorted((value / DEFAULT_SPAN, value * DEFAULT_SPAN))
            lower, upper = max(lower, low), min(upper, high)
        start = min(max(value, lower), upper)
        given = _given_unit(bounds.partition(":")[0]) if bounds else ""
        out.append(FitParameter(key, unit, (info.description or "").split("] ", 1)[-1], start, lower, upper, given))
    return out


def _map_offset(key: str, bounds: str, channel_map: ChannelMap | None) -> FitParameter:
    """``map.<quantity>.offset``: the offset of the map's channel for ``quantity`` (in V where the map gives a
    sensitivity, else in the quantity's SI unit), started at the map's value. Without bounds they are set from the
    record (:func:`_offset_bounds`). ScenarioError naming the key for a quantity the map lacks or one that drives the replay."""

    parts = key.split(".")
    if channel_map is None or len(parts) != 3 or parts[2] != "offset":
        raise _error(key, "expected map.<quantity>.offset (the zero of one of the channel map's channels)")
    quantity = parts[1]
    spec = channel_map.channels.get(quantity)
    if spec is None:
        raise _error(key, f"the map has no channel {quantity!r} (it maps {', '.join(channel_map.channels)})")
    if _drives(quantity):
        raise _error(key, f"{quantity} drives the replay; an offset can be fitted on a channel the fit compares (--channels)")
    name, si, _ = channel_map.quantities[quantity]
    unit = "V" if spec.sensitivity is not None else si
    per_unit = -spec.scale / spec.sensitivity if spec.sensitivity is not None else -spec.scale
    lower = upper = math.nan
    if bounds:
        lower, upper = _parse_bounds(key, bounds, unit, f"{key}=-0.2 {unit}:0.2 {unit}")
    start = spec.offset if not bounds else min(max(spec.offset, lower), upper)
    given = _given_unit(bounds.partition(":")[0]) if bounds else ""
    what = f"the zero offset of the map's channel {spec.channel!r} ({quantity}), subtracted from the recorded value"
    return FitParameter(key, unit, what, start, lower, upper, given, channel=name, si_per_unit=per_unit)


def _offset_bounds(p: FitParameter, measured: Sequence[Measured]) -> FitParameter:
    """An offset without bounds: its start -+ half the largest peak-to-peak its channel has in the records (in its unit)."""
    from dataclasses import replace

    if math.isfinite(p.lower):
        return p
    span = max(float(np.ptp(m.channels[p.channel])) for m in measured if p.channel in m.channels) / abs(p.si_per_unit)
    return replace(p, lower=p.start - span / 2, upper=p.start + span / 2)


def _group_field(key: str, loaded) -> tuple[Any, Any]:
    """The field and the value of ``rig.<group>.<name>`` on the single-spring rig; ScenarioError naming ``key``."""
    parts = key.split(".")
    if len(parts) != 3 or parts[0] != "rig" or parts[1] not in RigParams.model_fields:
        raise _error(key, f"expected rig.<group>.<name> with a group among {', '.join(RigParams.model_fields)}")
    group_type = RigParams.model_fields[parts[1]].annotation
    fields = group_type.model_fields if group_type is not None and hasattr(group_type, "model_fields") else {}
    info = fields.get(parts[2])
    if info is None:
        raise _error(key, f"no such parameter; {parts[1]} has {', '.join(fields)}")
    return info, getattr(getattr(loaded.scenario.rig, parts[1]), parts[2])


def _element_field(key: str, loaded) -> tuple[Any, Any]:
    """The field and the value of ``rig.<table>.<element>.<name>`` (or ``rig.carrier.<name>``) of a network rig's
    description; ScenarioError naming ``key``."""
    from ..rig.description.network import ELEMENT_TABLES

    d = loaded.rig_description.description
    parts = key.split(".")
    if len(parts) == 3 and parts[:2] == ["rig", "carrier"]:
        element, name = d.carrier, parts[2]
    elif len(parts) == 4 and parts[0] == "rig" and parts[1] in ELEMENT_TABLES:
        table = getattr(d, parts[1])
        if parts[2] not in table:
            raise _error(
                key, f"rig {loaded.rig_description.name!r} has no {parts[1][:-1]} {parts[2]!r} (its {parts[1]}: {', '.join(table) or 'none'})"
            )
        element, name = table[parts[2]], parts[3]
    else:
        raise _error(
            key, f"expected rig.<table>.<element>.<name> on a network rig, a table among {', '.join(ELEMENT_TABLES)} (or rig.carrier.<name>)"
        )
    info = type(element).model_fields.get(name)
    if info is None:
        raise _error(key, f"no such parameter; {'.'.join(parts[1:-1])} has {', '.join(type(element).model_fields)}")
    return info, getattr(element, name)


def _given_unit(text: str) -> str:
    """The unit of a bound written as a quantity (``"2 gal"`` -> ``gal``), "" for a bare number."""
    number, _, unit = text.strip().partition(" ")
    try:
        float(number)
    except ValueError:
        return ""
    return unit.strip()


def _parse_bounds(key: str, bounds: str, unit: str, example: str) -> tuple[float, float]:
    """``LOW:HIGH`` of ``--params`` (bare SI numbers or quantities) in ``unit`` [SI]; ScenarioError naming ``key``."""
    from ..util.units import UnitError

    text_low, sep, text_high = bounds.partition(":")
    if not sep:
        raise _error(key, f"expected bounds LOW:HIGH (e.g. {example}), got {bounds!r}")
    try:
        lower, upper = (_bound(v.strip(), unit) for v in (text_low, text_high))
    except (UnitError, ValueError) as err:
        raise _error(key, f"bounds: {err}") from None
    if not (lower < upper):
        raise _error(key, f"expected LOW < HIGH, got {lower:.6g} and {upper:.6g} {unit}")
    return lower, upper


def _bound(text: str, unit: str) -> float:
    """A bound: a bare number (SI) or a quantity with its unit."""
    from ..util.units import to_si

    try:
        return float(text)
    except ValueError:
        return to_si(text, unit.replace("^", "**"))


def _limits(info, unit: str) -> tuple[float, float]:
    """The values a field accepts: its gt/ge/le/lt constraints inside the plausible span of its unit."""
    low, high = PLAUSIBLE_SPAN.get(unit, (0.0, math.inf))
    lower, upper = -high, high
    for m in info.metadata:
        if getattr(m, "gt", None) is not None:
            lower = max(lower, float(m.gt) * (1 + 1e-9) if m.gt else low)
        if getattr(m, "ge", None) is not None:
            lower = max(lower, float(m.ge))
        if getattr(m, "le", None) is not None:
            upper = min(upper, float(m.le))
        if getattr(m, "lt", None) is not None:
            upper = min(upper, float(m.lt))
    return lower, upper


def _error(key: str, message: str) -> ScenarioError:
    from ..util.errors import line

    return ScenarioError(line("--params", key, message, None) if key else f"--params: {message}")


def _drives(quantity: str) -> bool:
    """Whether ``quantity`` drives a replay (a base or post motion, a valve voltage) rather than being fitted."""
    return quantity == "xd" or quantity.startswith(("xd_", "valve_voltage"))


def channel_names(text: str | Sequence[str] | None, quantities: dict[str, tuple[str, str, str]] | None = None) -> list[str]:
    """``--channels`` (quantities of the channel map: xs, ps, pr, xr, as; a network rig's ``xs_<spring>``, ``p_<chamber>``
    ...: ``quantities``) as twin channel names; ScenarioError for an unknown one. Default: xs and ps (on a network rig
    :func:`fit` defaults to every quantity the map names that does not drive the replay)."""
    known = dict(QUANTITIES) if quantities is None else quantities
    if text is None:
        items = list(DEFAULT_CHANNELS)
    else:
        items = [t.strip() for t in text.split(",") if t.strip()] if isinstance(text, str) else list(text)
    names = []
    for item in items:
        if item not in known or _drives(item):
            choices = ", ".join(q for q in known if not _drives(q))
            raise ScenarioError(f"--channels: {item}: expected some of {choices} (the base motion and the valve voltages drive the replay)")
        names.append(known[item][0])
    if not names:
        raise ScenarioError("--channels: expected one or more channels")
    return names


def residuals(x: Sequence[float], task: dict[str, Any]) -> np.ndarray:
    """The normalized output error of every record and channel at the parameter values ``x`` (one replay per record)."""
    from ..api import load_scenario
    from .replay import replay_measured

    overrides = [f"{p.key}={float(v)!r}" for p, v in zip(task["parameters"], x) if not p.channel]
    shifts: dict[str, float] = {}  # twin channel -> SI shift of the measured one: a fitted map offset moved from its start
    for p, v in zip(task["parameters"], x):
        if p.channel:
            shifts[p.channel] = shifts.get(p.channel, 0.0) + p.si_per_unit * (float(v) - p.start)
    base = load_scenario(task["scenario"], overrides, calibration=task["calibration"])
    blocks = []
    for measured, norms, drive in zip(task["measured"], task["norms"], task["drives"]):
        run = replay_measured(measured, base, drive, controller=task["controller"]).run
        for name in task["channels"]:
            target = measured.channels[name] + shifts.get(name, 0.0)
            twin = run.channels[name][: target.size]
            error = np.full(target.size, INTERRUPTED)
            error[: twin.size] = (twin - target[: twin.size]) / norms[name]
            blocks.append(error)
    return np.concatenate(blocks)


def pooled_correlation_time(residuals: np.ndarray, sizes: Sequence[int], taus: Sequence[float]) -> float:
    """The correlation time [samples] that inflates the pooled residual variance as each block's own does: the blocks'
    (``sizes``: one per record and channel, in :func:`residuals`' order) times ``taus`` weighted by their sums of
    squares, so ``tau * sum(r^2) = sum_b tau_b * sum(r_b^2)`` (records of any lengths; a block counts by its size)."""
    blocks = np.split(np.asarray(residuals, dtype=float), np.cumsum(sizes)[:-1])
    squares = np.array([float(np.sum(np.square(b))) for b in blocks])
    total = float(squares.sum())
    return float(np.dot(squares, taus) / total) if total > 0 else float(np.mean(taus)) if len(taus) else 1.0


def fit_start(task: dict[str, Any]) -> StartResult:
    """One start (``task["start"]``, SI): least_squares from there (the function :func:`fit` maps over its starts), with a
    progress bar of its evaluations and the lowest cost so far (``task["progress"]``: None on a terminal only)."""
    import sys

    from tqdm import tqdm

    params: list[FitParameter] = task["parameters"]
    count = [0]
    progress = task.get("progress")
    bar = tqdm(
        desc=f"start {task.get('index', 0) + 1}/{task.get('starts', 1)}",
        unit="eval",
        position=task.get("index", 0) + 1,  # under the starts' bar
        leave=False,
        file=sys.stderr,
        disable=not (sys.stderr.isatty() if progress is None else progress),
    )
    lowest = [math.inf]

    def fun(x):
        count[0] += 1
        r = residuals(x, task)
        lowest[0] = min(lowest[0], float(np.sum(np.square(r))))
        bar.set_postfix_str(f"cost {lowest[0]:.6g}", refresh=False)
        bar.update(1)
        return r

    try:
        sol = bounded_least_squares(
            fun,
            np.array(task["start"]),
            np.array([p.lower for p in params]),
            np.array([p.upper for p in params]),
            np.array([p.scale for p in params]),
            diff_step=DIFF_STEP,
            x_scale=1.0,
            xtol=task["xtol"],
            ftol=task["ftol"],
            max_nfev=task["max_evaluations"],
        )
    except ScenarioError as err:  # trial values the rig refuses (a spring volume that turns negative over its stroke)
        return StartResult(list(task["start"]), list(task["start"]), math.inf, count[0], "refused", error=str(err))
    finally:
        bar.close()
    return StartResult(list(task["start"]), [float(v) for v in sol.x], float(sol.cost), count[0], str(sol.message), sol.jac, sol.fun)


def starts(parameters: Sequence[FitParameter], n: int, seed: int) -> list[list[float]]:
    """``n`` start points: the start values, then log-uniform (uniform for a span through 0) draws inside the bounds."""
    rng = np.random.default_rng(seed)
    out = [[p.start for p in parameters]]
    for _ in range(n - 1):
        point = []
        for p in parameters:
            if p.lower > 0:
                point.append(float(math.exp(rng.uniform(math.log(p.lower), math.log(p.upper)))))
            elif p.upper < 0:
                point.append(float(-math.exp(rng.uniform(math.log(-p.upper), math.log(-p.lower)))))
            else:
                point.append(float(rng.uniform(p.lower, p.upper)))
        out.append(point)
    return out


def fit(
    records: Sequence[str | Path],
    channel_map: ChannelMap,
    params: str | Sequence[FitParameter],
    *,
    scenario=None,
    overrides: Sequence[str] = (),
    channels: str | Sequence[str] | None = None,
    calibration=None,
    controller: bool = False,
    n_starts: int = 1,
    seed: int = 1,
    workers: int | None = None,
    progress: bool | None = False,
    max_evaluations: int = 60,
    xtol: float = 1e-4,
    ftol: float = 1e-6,
) -> FitResult:
    """Estimate ``params`` (``--params`` text or :class:`FitParameter`) from ``records`` jointly; see the module's description.

    ``scenario``, ``overrides``, ``calibration``, ``controller``: as for :func:`twin.measured.replay.replay` (the
    base the trial values are set on). ``n_starts`` starts (seeded by ``seed``) on ``workers`` processes.
    RecordError / ScenarioError (one line) for records, a map, keys or channels that cannot be used.
    """
    from ..api import load_scenario
    from ..batch import Failed, map_items
    from .replay import DEFAULT_SCENARIO, prepare, track

    base = load_scenario(DEFAULT_SCENARIO if scenario is None else scenario, overrides, calibration=calibration)
    parameters = parse_parameters(params, base, channel_map) if isinstance(params, str) else list(params)
    if base.is_network and channels is None:
        channels = [q for q in channel_map.channels if not _drives(q)]
    names = channel_names(channels, channel_map.quantities if base.is_network else None)
    rate = base.scenario.controller.rate
    measured: list[Measured] = []
    norms: list[dict[str, float]] = []
    for path in records:
        m = prepare(path, channel_map, rate, controller=controller, loaded=base)
        for name in names:
            if name not in m.channels:
                quantity = next(q for q, spec in channel_map.quantities.items() if spec[0] == name)
                raise ScenarioError(
                    f"{channel_map.source}: channels.{quantity}: --channels fits {quantity}, but the map does not say which channel of {path} it is"
                )
        measured.append(m)
        norms.append({name: _norm(m.channels[name], path, name) for name in names})
    for p in parameters:
        if p.channel and p.channel not in names:
            raise _error(p.key, f"the fit compares {', '.join(names)}; add the offset's channel to --channels")
    parameters = [_offset_bounds(p, measured) if p.channel else p for p in parameters]
    choice = calibration_choice(base.calibration)
    task = {
        "scenario": base,
        "calibration": choice,
        "parameters": parameters,
        "measured": measured,
        "norms": norms,
        "drives": [track(m, base, controller=controller) for m in measured],  # once, at the start values: the load they give way to hardly moves
        "channels": names,
        "controller": controller,
        "max_evaluations": max_evaluations,
        "xtol": xtol,
        "ftol": ftol,
    }
    points = starts(parameters, n_starts, seed)
    tasks = [{**task, "start": p, "index": i, "starts": len(points), "progress": progress} for i, p in enumerate(points)]
    outcomes = map_items(fit_start, tasks, workers=workers, progress=progress, desc="twin fit starts")
    results = [
        o if not isinstance(o, Failed) else StartResult(list(p), list(p), math.inf, 0, "failed", error=o.error) for o, p in zip(outcomes, points)
    ]
    usable = [r for r in results if r.jac is not None and math.isfinite(r.cost)]
    if not usable:
        raise RuntimeError("twin fit: no start finished: " + "; ".join(r.error or r.status for r in results))
    best = min(usable, key=lambda r: r.cost)
    assert best.jac is not None and best.residuals is not None
    x = np.array(best.x)
    sizes = [m.channels[name].size for m in measured for name in names]  # the blocks residuals() makes, by record and channel
    taus = [correlation_time(block) for block in np.split(best.residuals, np.cumsum(sizes)[:-1])]
    tau = pooled_correlation_time(best.residuals, sizes, taus)
    at_bound = [bool(np.isclose(v, p.lower, rtol=1e-6, atol=0) or np.isclose(v, p.upper, rtol=1e-6, atol=0)) for v, p in zip(x, parameters)]
    unc = uncertainty(
        best.jac, best.residuals, x, np.array([p.scale for p in parameters]), [p.key for p in parameters], correlation_time=tau, at_bound=at_bound
    )
    inherited: dict[str, dict[str, Any]] = {}
    base_set = "calibrated" if choice is True else "built-in"
    if isinstance(choice, Path):  # fitting on a parameter file: its other entries and its base go on
        data = parameter_file(choice)
        base_set = data.get("meta", {}).get("base", "built-in")
        fitted = {p.key for p in parameters}
        inherited = {f"{g}.{n}": dict(e) for g, es in data.get("rig", {}).items() for n, e in es.items() if f"rig.{g}.{n}" not in fitted}
    return FitResult(parameters, x, best.cost, unc, results, [m.source for m in measured], names, base_set, inherited, base.is_network)


def _norm(values: np.ndarray, path, name: str) -> float:
    rms = float(np.std(values))
    if not rms > 0:
        raise ScenarioError(f"{path}: {name}: the channel is constant over the record; it cannot be fitted (drop it with --channels)")
    return rms


def set_items(result: FitResult) -> list[str]:
    """The fitted values as ``--set`` items (``rig.springs.front.volume0=0.000998554``, SI)."""
    return [f"{p.key}={float(v):.9g}" for p, v in zip(result.parameters, result.x, strict=True) if not p.channel]


def map_offsets(result: FitResult) -> list[str]:
    """The fitted map offsets as the map's lines: ``[channels.xs] offset = "0.14983 V"``, for the user to write into the map."""
    return [f'[channels.{p.key.split(".")[1]}] offset = "{float(v):.6g} {p.unit}"' for p, v in zip(result.parameters, result.x) if p.channel]


def write_parameters(path: Path, result: FitResult, command: str) -> Path:
    """The parameter file of ``result`` (the format of twin/data/calibrated.toml, provenance in ``[meta]``) at ``path``."""
    from ..util.atomic import write_bytes
    from ..version import __version__

    today = _dt.date.today().isoformat()
    unc = result.uncertainty
    names = [p.key for p in result.parameters]
    short = [Path(str(r.get("record", ""))).name for r in result.records]
    target = f"records {', '.join(short)}: time-domain output error of {', '.join(result.channels)} (each / its measured RMS)"
    use = (
        [
            "# Values of a described network rig's elements fitted to measured records by `twin fit` (twin/measured/fit.py). A parameter",
            "# file of the single-spring rig's groups this is not: give them to a run as --set (meta.set lists them) or write them into",
            "# the rig description.",
        ]
        if result.network
        else [
            "# Rig parameters fitted to measured records by `twin fit` (twin/measured/fit.py), in the format of twin/data/calibrated.toml.",
            "# Use it with --calibration FILE (run, check, compare, sweep, characterize, validate, replay) or calibration=Path(...) in Python:",
            "# the rig starts from the set named by meta.base, these values over it; scenario [rig] tables and --set still win.",
        ]
    )
    lines = [
        *use,
        "",
        "[meta]",
        f"date = {_toml(today)}",
        f"cost = {2 * result.cost:.6g}  # sum of squared normalized residuals",
        f"command = {_toml(command)}",
        f"twin_version = {_toml(__version__)}",
        f"base = {_toml(result.base)}",
        f"channels = {_toml(result.channels)}",
        f"records = {_toml([str(r.get('record', '')) for r in result.records])}",
        f"record_sha256 = {_toml([str(r.get('sha256', '')) for r in result.records])}",
        f"synthetic = {'true' if any(r.get('synthetic') for r in result.records) else 'false'}",
        f"parameters = {_toml(names)}",
        f"correlation = [{', '.join(_toml([round(float(v), 4) for v in row]) for row in unc.correlation)}]",
        f"condition_number = {unc.condition_number:.6g}",
        f"collinearity_index = {unc.collinearity_index:.6g}",
        f"residual_correlation_time = {unc.correlation_time:.4g}  # samples; the standard errors include it",
        f"standard_error_method = {_toml(STANDARD_ERROR_METHOD)}",
        f"starts = {len(result.starts)}",
        f"evaluations = {sum(s.evaluations for s in result.starts)}",
        f"identifiable = {'true' if unc.identifiable else 'false'}",
        f"findings = {_toml(unc.findings)}",
        *([f"set = {_toml(set_items(result))}"] if result.network else []),
        *([f"map_offsets = {_toml(map_offsets(result))}  # write these into the channel map"] if map_offsets(result) else []),
    ]
    entries: dict[str, dict[str, object]] = {key: dict(entry) for key, entry in result.inherited.items()}
    for p, value, se in zip(result.parameters, result.x, unc.standard_errors):
        if p.channel:  # a map's offset: not the rig's (meta.map_offsets above)
            continue
        entries[p.key.removeprefix("rig.")] = {
            "value": float(value),
            "unit": p.unit,
            "what": p.what,
            "target": target,
            "stage": "fit",
            "date": today,
            "cost": float(f"{2 * result.cost:.4g}"),
            "default": float(p.start),
            "standard_error": float(se),
            "lower": float(p.lower),
            "upper": float(p.upper),
        }
    lines += rig_tables(entries, digits=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_bytes(path, ("\n".join(lines) + "\n").encode())
    return path


def _toml(value: object) -> str:
    from ..analysis.estimate import toml_value

    return toml_value(value, 9)


def _given(p: FitParameter, value: float, se: float) -> dict[str, Any]:
    """The estimate and its standard error in the unit the bounds were given in (``given_unit``), when they were."""
    shown = p.in_given_unit(value)
    if shown is None or value == 0:
        return {}
    return {"given_unit": shown[1], "value_in_given_unit": shown[0], "standard_error_in_given_unit": se * shown[0] / value}


def report(result: FitResult) -> dict[str, Any]:
    """``fit.json``: the estimates, standard errors, correlation, findings and every start."""
    unc = result.uncertainty
    return {
        "parameters": {
            p.key: {
                "value": float(v),
                "standard_error": float(se),
                "unit": p.unit,
                "interval_95": [float(v - Z95 * se), float(v + Z95 * se)],
                "start": p.start,
                "lower": p.lower,
                "upper": p.upper,
                **_given(p, float(v), float(se)),
            }
            for p, v, se in zip(result.parameters, result.x, unc.standard_errors)
        },
        "correlation": unc.correlation.tolist(),
        "condition_number": unc.condition_number,
        "collinearity_index": unc.collinearity_index,
        "singular_values": unc.singular_values.tolist(),
        "residual_correlation_time": unc.correlation_time,
        "standard_error_method": STANDARD_ERROR_METHOD,
        "identifiable": unc.identifiable,
        "findings": unc.findings,
        "cost": 2 * result.cost,
        "channels": result.channels,
        "records": result.records,
        "base": result.base,
        "starts": [
            {"start": s.start, "x": s.x, "cost": 2 * s.cost, "evaluations": s.evaluations, "status": s.status, "error": s.error}
            for s in result.starts
        ],
    }
