"""Sweep files (``SWEEP.toml``): a base scenario and the parameters to vary.

A sweep names a base scenario, ``--set`` overrides for every variant, and the
parameters to vary, each over any scenario key (the dotted keys and units of
``twin run --set``)::

    name = "accumulator_voltage"      # default: the file's stem
    base = "../default.toml"          # base scenario, relative to this file
    set = ["duration='30 s'"]         # applied to every variant (optional)
    mode = "grid"                     # grid (default) | zip | random | lhs | optimize | sobol | morris
    # samples = 40                    # random / lhs: number of points
    # seed = 1                        # random / lhs: sampler seed
    # controllers = [{type = "closed"}, {type = "fixed", voltage = "6.5 V"}]
    # record = false                  # each variant's run folder (also: twin sweep --record)
    # plot_timing = false             # wall time, real-time factor, ... in metrics_vs_* (also: --plot-timing)
    # frf = false                     # each variant's Xs/Xd against frequency: frf.csv, plots/frf.png (also: --frf)

    [[parameter]]
    key = "rig.accumulator.volume"
    values = ["1 gal", "5 gal", "20 gal"]     # an explicit list ...

    [[parameter]]
    key = "controller.voltage"
    min = "5 V"                               # ... or a range:
    max = "8 V"
    num = 7                                   # grid / zip: evenly spaced points
    # log = true                              # geometric spacing / log-uniform
    # tie = ["other.key"]                     # further keys that take the same value

Modes: ``grid`` runs every combination of the parameters' values; ``zip``
takes the i-th value of every parameter together (equal lengths); ``random``
draws ``samples`` points uniformly (log-uniformly with ``log = true``) from
the ranges; ``lhs`` draws a Latin hypercube (``scipy.stats.qmc``). In the
sampling modes a ``values`` list is sampled as a discrete choice. Integer
``min``/``max`` give integer values. ``controllers`` (optional) lists
controller tables, each replacing the base scenario's ``[controller]`` (or an
array of ``--set`` strings applied on top of it); every point runs with every
controller, so controllers are compared on the same points.

Errors are :class:`SweepError` (a :class:`~twin.scenario.ScenarioError`), one
line: ``<file>: <key>: <what was expected>``.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..scenario import ScenarioError, parse_override, read_toml
from ..util.toml_files import parse_toml
from ..util.units import NUMBER_UNIT, registry
from .study import STUDY_KEYS, Study, parse_study

MODES = ("grid", "zip", "random", "lhs", "optimize", "sobol", "morris")
SAMPLED = ("random", "lhs", "sobol", "morris")  # the modes that draw points from ranges: samples = N
SENSITIVITY = ("sobol", "morris")
SENSITIVITY_KEYS = ("metrics", "levels")
DEFAULT_SENSITIVITY_METRICS = ("rms_as_wk_m_s2", "rms_xs_m", "max_abs_xr_m")
TOP_KEYS = (
    "name", "description", "base", "set", "mode", "samples", "seed", "controllers", "parameter", "record", "plot_timing", "frf", *STUDY_KEYS, "metrics", "levels"
)  # fmt: skip
PARAMETER_KEYS = ("key", "values", "min", "max", "num", "log", "tie")
MAX_VARIANTS = 100_000  # refuse sweeps larger than this before generating them


class SweepError(ScenarioError):
    """Invalid sweep input; one line: file: key: what was expected."""


@dataclass(frozen=True)
class Range:
    """A parameter range ``[low, high]`` in ``unit`` (``""``: a bare number, i.e. SI)."""

    low: float
    high: float
    unit: str
    log: bool
    integer: bool

    def value(self, x: float) -> Any:
        """The override value at ``x`` (a number, or a quantity string in the range's unit)."""
        if self.integer:
            return int(round(x))
        x = float(f"{x:.6g}")
        return f"{x:g} {self.unit}" if self.unit else x

    def points(self, num: int) -> list[Any]:
        """``num`` evenly spaced (geometrically with ``log``) values from low to high."""
        if num == 1:
            xs = [self.low]
        elif self.log:
            a, b = math.log(self.low), math.log(self.high)
            xs = [math.exp(a + (b - a) * i / (num - 1)) for i in range(num)]
        else:
            xs = [self.low + (self.high - self.low) * i / (num - 1) for i in range(num)]
        return list(dict.fromkeys(self.value(x) for x in xs))  # integer ranges may repeat

    def at(self, u: float) -> Any:
        """The value at the unit-interval coordinate ``u`` (uniform, or log-uniform with ``log``)."""
        if self.integer:  # equal probability for each whole number in [low, high]
            n = int(self.high) - int(self.low) + 1
            return int(self.low) + min(int(u * n), n - 1)
        if self.log:
            return self.value(math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))))
        return self.value(self.low + u * (self.high - self.low))


@dataclass(frozen=True)
class Parameter:
    """One swept scenario key: an explicit list of values or a range."""

    key: str
    values: tuple[Any, ...] | None = None
    range: Range | None = None
    num: int | None = None
    tie: tuple[str, ...] = ()
    """Further keys that take the same value in every variant (``tie = ["rig.springs.front_right.volume0"]``: both
    front springs' volumes as one parameter); the results table's column is ``key``'s."""

    def assignments(self, value: Any) -> list[tuple[str, Any]]:
        """``(key, value)`` of the parameter's key and of every tied one."""
        return [(k, value) for k in (self.key, *self.tie)]

    @property
    def unit(self) -> str:
        """The unit the user wrote the values in (``""`` if bare numbers or mixed)."""
        if self.range is not None:
            return self.range.unit
        units = {u for v in self.values or () if isinstance(v, str) and (u := _split_quantity(v)[1]) is not None}
        return units.pop() if len(units) == 1 else ""

    def grid_values(self) -> list[Any]:
        if self.values is not None:
            return list(self.values)
        if self.range is None or self.num is None:
            raise ValueError(f"parameter {self.key}: a grid needs values or a range with num")
        return self.range.points(self.num)


@dataclass
class SweepSpec:
    """A validated sweep file."""

    name: str
    path: Path | None
    base: Path
    description: str = ""
    set: list[str] = field(default_factory=list)
    mode: str = "grid"
    samples: int | None = None  # random / lhs: points; sobol: base samples N (N (D + 2) runs); morris: trajectories (N (D + 1) runs)
    seed: int = 0
    controllers: list[Any] | None = None
    study: Study | None = None  # mode optimize: objectives, constraints, budget, sampler (:mod:`twin.sweep.study`)
    metrics: tuple[str, ...] = DEFAULT_SENSITIVITY_METRICS  # sobol / morris: the metrics whose indices are computed
    levels: int = 4  # morris: grid levels of each parameter
    parameters: list[Parameter] = field(default_factory=list)
    record: bool = False
    plot_timing: bool = False  # metrics_vs_* also draws the timing metrics (wall time, real-time factor, simulated time, latencies)
    frf: bool = False  # each variant's transmissibility Xs/Xd: frf.csv and plots/frf.png (:mod:`twin.sweep.frf`)
    text: str = ""

    @property
    def source(self) -> str:
        return str(self.path) if self.path else "<sweep>"

    def error(self, key: str, message: str) -> SweepError:
        return SweepError(" ".join(f"{self.source}: {key}: {message}".split()))


def _split_quantity(value: str) -> tuple[float | None, str | None]:
    match = NUMBER_UNIT.match(value)
    if not match:
        return None, None
    return float(match["number"]), (match["unit"] or "").strip() or None


def _fail(source: str, key: str, message: str) -> SweepError:
    return SweepError(" ".join(f"{source}: {key}: {message}".split()))


def _unknown(source: str, where: str, key: str, known: tuple[str, ...]) -> SweepError:
    close = difflib.get_close_matches(key, known, n=1)
    hint = f"did you mean {close[0]!r}? " if close else ""
    return _fail(source, f"{where}{key}", f"unknown key; {hint}expected one of: {', '.join(known)}")


def _bound(source: str, where: str, table: dict, name: str) -> int | float | str:
    v = table.get(name)
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise _fail(source, f"{where}.{name}", f"expected a number or a quantity string such as '5 gal', got {v!r}")
    return v


def _range(source: str, where: str, table: dict) -> Range:
    log = table.get("log", False)
    if not isinstance(log, bool):
        raise _fail(source, f"{where}.log", f"expected true or false, got {log!r}")
    low, high = _bound(source, where, table, "min"), _bound(source, where, table, "max")
    integer = isinstance(low, int) and isinstance(high, int)
    if isinstance(low, str) or isinstance(high, str):
        if not (isinstance(low, str) and isinstance(high, str)):
            raise _fail(source, f"{where}.max", f"expected min and max both with units or both bare numbers, got {low!r} and {high!r}")
        lo_mag, unit = _split_quantity(low)
        if lo_mag is None:
            raise _fail(source, f"{where}.min", f"expected a quantity such as '1 gal', got {low!r}")
        hi_mag, hi_unit = _split_quantity(high)
        if hi_mag is None:
            raise _fail(source, f"{where}.max", f"expected a quantity such as '20 gal', got {high!r}")
        unit = unit or ""
        try:
            hi_in_unit = float(registry().Quantity(hi_mag, hi_unit or "").to(unit).magnitude)
        except Exception as err:  # pint raises several unrelated types
            raise _fail(source, f"{where}.max", f"expected a quantity in the unit of min ({unit or 'no unit'}), got {high!r} ({err})") from None
        low, high = lo_mag, hi_in_unit
    else:
        unit = ""
    low, high = float(low), float(high)
    if not (math.isfinite(low) and math.isfinite(high)):
        raise _fail(source, f"{where}.min", "expected finite bounds")
    if high < low:
        raise _fail(source, f"{where}.max", f"expected max >= min ({low:g}), got {high:g}")
    if log and low <= 0:
        raise _fail(source, f"{where}.min", f"expected min > 0 with log = true, got {low:g}")
    return Range(low, high, unit, log, integer)


def _parameter(source: str, i: int, table: Any, mode: str) -> Parameter:
    where = f"parameter[{i + 1}]"
    if not isinstance(table, dict):
        raise _fail(source, where, "expected a table ([[parameter]] with key and values, or key, min and max)")
    for k in table:
        if k not in PARAMETER_KEYS:
            raise _unknown(source, f"{where}.", k, PARAMETER_KEYS)
    key = table.get("key")
    if not isinstance(key, str) or not key.strip():
        raise _fail(source, f"{where}.key", "missing required key; expected a dotted scenario key such as 'rig.accumulator.volume'")
    try:
        parse_override(f"{key}=0")
    except ScenarioError:
        raise _fail(source, f"{where}.key", f"expected a dotted scenario key such as 'rig.carrier.mass', got {key!r}") from None
    key = ".".join(part.strip() for part in key.split("."))
    has_values = "values" in table
    has_range = "min" in table or "max" in table
    if has_values == has_range:
        raise _fail(
            source, f"{where}", f"expected either 'values' (a list) or 'min' and 'max' (a range) for {key}, not {'both' if has_values else 'neither'}"
        )
    if has_values:
        values = table["values"]
        if not isinstance(values, list) or not values:
            raise _fail(source, f"{where}.values", f"expected a non-empty array of values for {key}, got {values!r}")
        for name in ("num", "log"):
            if name in table:
                raise _fail(source, f"{where}.{name}", "expected only with a range (min, max), not with values")
        return Parameter(key, values=tuple(values), tie=_tie(source, where, table, key))
    for name in ("min", "max"):
        if name not in table:
            raise _fail(source, f"{where}.{name}", "missing required key; a range needs both min and max")
    rng = _range(source, where, table)
    num = table.get("num")
    if mode in ("grid", "zip"):
        if num is None:
            raise _fail(source, f"{where}.num", f"missing required key; a range in mode {mode!r} needs the number of points (e.g. num = 5)")
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise _fail(source, f"{where}.num", f"expected a whole number >= 1, got {num!r}")
    elif num is not None:
        raise _fail(
            source,
            f"{where}.num",
            f"expected no 'num' in mode {mode!r} (the sweep's {'trials' if mode == 'optimize' else 'samples'} set the number of points)",
        )
    return Parameter(key, range=rng, num=num, tie=_tie(source, where, table, key))


def _tie(source: str, where: str, table: dict, key: str) -> tuple[str, ...]:
    tie = table.get("tie", [])
    tie = [tie] if isinstance(tie, str) else tie
    if not isinstance(tie, list) or not all(isinstance(k, str) and k.strip() for k in tie):
        raise _fail(source, f"{where}.tie", f"expected an array of dotted scenario keys that take {key}'s value, got {tie!r}")
    for other in tie:
        try:
            parse_override(f"{other}=0")
        except ScenarioError:
            raise _fail(source, f"{where}.tie", f"expected a dotted scenario key, got {other!r}") from None
        if other == key:
            raise _fail(source, f"{where}.tie", f"{key} is the parameter's own key")
    return tuple(k.strip() for k in tie)


def _sensitivity(raw: dict[str, Any], source: str, mode: str, parameters: list[Parameter], controllers) -> tuple[tuple[str, ...], int]:
    """``metrics`` and ``levels`` of a sobol / morris sweep (refused in the other modes); ranges only."""
    if mode not in SENSITIVITY:
        extra = next((k for k in SENSITIVITY_KEYS if k in raw), None)
        if extra is not None:
            raise _fail(source, extra, f"expected only in mode 'sobol' or 'morris', not {mode!r}")
        return DEFAULT_SENSITIVITY_METRICS, 4
    if controllers is not None:
        raise _fail(source, "controllers", f"mode {mode!r} varies ranges; run it once per controller (a controller has no derivative)")
    for i, p in enumerate(parameters):
        if p.range is None:
            raise _fail(source, f"parameter[{i + 1}].values", f"mode {mode!r} needs a range (min, max) for {p.key}, not a list of values")
    metrics = raw.get("metrics", list(DEFAULT_SENSITIVITY_METRICS))
    if not isinstance(metrics, list) or not metrics or not all(isinstance(m, str) and m for m in metrics):
        raise _fail(source, "metrics", f"expected a non-empty array of metric names (e.g. ['rms_as_wk_m_s2']), got {metrics!r}")
    levels = raw.get("levels", 4)
    if isinstance(levels, bool) or not isinstance(levels, int) or levels < 2 or levels % 2:
        raise _fail(source, "levels", f"expected an even whole number >= 2 (Morris grid levels), got {levels!r}")
    if mode == "sobol" and raw.get("samples") and raw["samples"] & (raw["samples"] - 1):
        raise _fail(source, "samples", f"expected a power of 2 for Sobol' sampling (Saltelli's scheme keeps its balance there), got {raw['samples']}")
    return tuple(metrics), levels


def parse(raw: dict[str, Any], source: str, base_dir: Path) -> SweepSpec:
    """Validate a sweep table (as read from TOML); raise :class:`SweepError` on the first problem."""
    for k in raw:
        if k not in TOP_KEYS:
            raise _unknown(source, "", k, TOP_KEYS)
    name = raw.get("name", Path(source).stem if source != "<sweep>" else "sweep")
    if not isinstance(name, str) or not name.strip() or "/" in name or name in (".", ".."):
        raise _fail(source, "name", f"expected a non-empty name usable as a folder name, got {name!r}")
    description = raw.get("description", "")
    if not isinstance(description, str):
        raise _fail(source, "description", f"expected a string, got {description!r}")
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise _fail(source, "base", "missing required key; expected the base scenario file, relative to the sweep file (e.g. '../default.toml')")
    base_path = Path(base)
    if not base_path.is_absolute():
        base_path = base_dir / base_path
    if not base_path.is_file():
        raise _fail(source, "base", f"expected an existing scenario file, {base_path} not found")
    sets = raw.get("set", [])
    if isinstance(sets, str):
        sets = [sets]
    if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
        raise _fail(source, "set", f"expected an array of --set strings such as \"duration='20 s'\", got {sets!r}")
    for item in sets:
        try:
            parse_override(item)
        except ScenarioError as err:
            raise _fail(source, "set", str(err)) from None
    mode = raw.get("mode", "grid")
    if mode not in MODES:
        raise _fail(source, "mode", f"expected one of {', '.join(repr(m) for m in MODES)}, got {mode!r}")
    samples = raw.get("samples")
    if mode in SAMPLED:
        if samples is None:
            raise _fail(source, "samples", f"missing required key; mode {mode!r} needs the number of points (e.g. samples = 40)")
        if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
            raise _fail(source, "samples", f"expected a whole number >= 1, got {samples!r}")
    elif samples is not None:
        raise _fail(source, "samples", f"expected only in mode {', '.join(repr(m) for m in SAMPLED)}, not {mode!r}")
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise _fail(source, "seed", f"expected a whole number >= 0, got {seed!r}")
    record = raw.get("record", False)
    if not isinstance(record, bool):
        raise _fail(source, "record", f"expected true or false, got {record!r}")
    plot_timing = raw.get("plot_timing", False)
    if not isinstance(plot_timing, bool):
        raise _fail(source, "plot_timing", f"expected true or false, got {plot_timing!r}")
    frf = raw.get("frf", False)
    if not isinstance(frf, bool):
        raise _fail(source, "frf", f"expected true or false, got {frf!r}")
    controllers = raw.get("controllers")
    if controllers is not None:
        if not isinstance(controllers, list) or not controllers:
            raise _fail(
                source, "controllers", "expected a non-empty array of controller tables (e.g. [{type = 'closed'}, {type = 'fixed', voltage = '6 V'}])"
            )
        for i, entry in enumerate(controllers):
            ok = isinstance(entry, dict) or isinstance(entry, str) or (isinstance(entry, list) and all(isinstance(s, str) for s in entry))
            if not ok:
                raise _fail(source, f"controllers[{i + 1}]", f"expected a controller table or an array of --set strings, got {entry!r}")
            if isinstance(entry, dict) and "type" not in entry:
                raise _fail(source, f"controllers[{i + 1}].type", "missing required key; expected the controller type (e.g. 'closed', 'fixed')")
            for item in [entry] if isinstance(entry, str) else entry if isinstance(entry, list) else []:
                try:
                    parse_override(item)
                except ScenarioError as err:
                    raise _fail(source, f"controllers[{i + 1}]", str(err)) from None
    tables = raw.get("parameter", [])
    if isinstance(tables, dict):
        tables = [tables]
    if not isinstance(tables, list):
        raise _fail(source, "parameter", "expected [[parameter]] tables")
    parameters = [_parameter(source, i, t, mode) for i, t in enumerate(tables)]
    seen: set[str] = set()
    for i, p in enumerate(parameters):
        for key in (p.key, *p.tie):
            if key in seen:
                raise _fail(source, f"parameter[{i + 1}].key", f"expected each key once, {key!r} is swept twice")
            seen.add(key)
        if controllers is not None and (p.key == "controller"):
            raise _fail(source, f"parameter[{i + 1}].key", "expected either 'controllers' or a 'controller' parameter, not both")
    if not parameters and controllers is None:
        raise _fail(source, "parameter", "missing required key; expected at least one [[parameter]] (or a 'controllers' list)")
    if mode == "zip":
        lengths = {p.key: len(p.grid_values()) for p in parameters}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{k}: {n}" for k, n in lengths.items())
            raise _fail(source, "parameter", f"expected equally many values for every parameter in mode 'zip', got {shown}")
    if mode in (*SAMPLED, "optimize") and not parameters:
        raise _fail(source, "parameter", f"expected at least one [[parameter]] to sample in mode {mode!r}")
    metrics, levels = _sensitivity(raw, source, mode, parameters, controllers)
    study = None
    if mode == "optimize":
        if controllers is not None:
            raise _fail(
                source, "controllers", "mode 'optimize' chooses among controllers as a parameter: [[parameter]] key = 'controller', values = [...]"
            )
        study = parse_study(raw, source, _fail)
    else:
        extra = next((k for k in STUDY_KEYS if k in raw), None)
        if extra is not None:
            raise _fail(source, extra, f"expected only in mode 'optimize', not {mode!r}")
    spec = SweepSpec(
        name=name.strip(),
        path=None if source == "<sweep>" else Path(source),
        base=base_path,
        description=description,
        set=list(sets),
        mode=mode,
        samples=samples,
        seed=seed,
        controllers=controllers,
        parameters=parameters,
        record=record,
        plot_timing=plot_timing,
        frf=frf,
        study=study,
        metrics=metrics,
        levels=levels,
    )
    n = count(spec)
    if n > MAX_VARIANTS:
        raise _fail(source, "parameter", f"expected at most {MAX_VARIANTS} variants, this sweep has {n}")
    return spec


def count(spec: SweepSpec) -> int:
    """Number of variants the sweep generates."""
    n_ctrl = len(spec.controllers) if spec.controllers else 1
    if spec.mode == "grid":
        n = 1
        for p in spec.parameters:
            n *= len(p.grid_values())
    elif spec.mode == "zip":
        n = len(spec.parameters[0].grid_values()) if spec.parameters else 1
    elif spec.mode == "optimize":
        assert spec.study is not None
        n = spec.study.trials or 1
    elif spec.mode in SENSITIVITY:
        assert spec.samples is not None
        n = spec.samples * (len(spec.parameters) + (2 if spec.mode == "sobol" else 1))
    elif spec.samples is None:
        raise ValueError(f"sweep {spec.name}: mode {spec.mode!r} needs samples")
    else:
        n = spec.samples
    return n * n_ctrl


def load(source: str | Path | Mapping[str, Any]) -> SweepSpec:
    """A validated sweep from a file (a path), TOML text (a string with a newline or an ``=``) or a table (a dict, as the
    file's TOML would parse: ``{"base": "scenarios/default.toml", "parameter": [{"key": ..., "values": [...]}]}``).
    Relative paths of text or a table (``base``) start at the current directory. SweepError (one line) as for a file."""
    import tomli_w

    if isinstance(source, Mapping):
        raw = {k: (str(v) if k == "base" and isinstance(v, Path) else v) for k, v in source.items()}
        raw.setdefault("name", "sweep")
        spec = parse(raw, "<sweep table>", Path.cwd())
        try:
            spec.text = tomli_w.dumps(raw)
        except (TypeError, ValueError):
            spec.text = ""
        return spec
    if isinstance(source, str) and ("\n" in source or "=" in source):
        raw = parse_toml(source, "<sweep text>", SweepError)
        raw.setdefault("name", "sweep")
        spec = parse(raw, "<sweep text>", Path.cwd())
        spec.text = source
        return spec
    path = Path(source)
    text, raw = read_toml(path, "sweep", SweepError)
    raw.setdefault("name", path.stem)
    spec = parse(raw, str(path), path.parent)
    spec.text = text
    return spec
