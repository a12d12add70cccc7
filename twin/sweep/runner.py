"""Run a sweep: resolve its variants, reuse finished ones, run the rest, write table and plots.

The output folder (default ``sweeps/<name>``) holds ``results.parquet`` and
``results.csv`` (one row per variant), ``sweep.json`` (what ran, where, how
long, counts by status), ``plots/`` and ``cache/`` (finished variants, for
resume). With recording on, ``variants/<id>/`` holds each variant's run folder
(the files of ``twin run``). Because the default folder does not depend on the
time, running the same sweep again resumes it.
"""

from __future__ import annotations

import difflib
import json
import math
import os
import shlex
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..batch import BatchError
from ..rig.params import Calibration
from ..scenario import LoadedScenario, ScenarioError, dump_resolved
from ..scenario import load as load_scenario
from ..scenario.metric_names import METRIC_NAMES
from ..util.atomic import write_text
from ..version import __version__
from . import table
from .backends import TaskFn
from .backends import backend as make_backend
from .cache import Cache, source_fingerprint, variant_key
from .labels import scenario_words
from .pareto import clear_front
from .spec import SENSITIVITY, SweepError, SweepSpec, _split_quantity
from .variants import Variant, dimensions, generate, with_controllers
from .worker import make_task, run_variant

FAILED_STATUSES = ("error", "controller_error", "invalid", "crashed", "pending")  # the twin gave no answer for these


@dataclass
class SweepRun:
    """What a sweep produced."""

    spec: SweepSpec
    out: Path
    dims: list[str]
    rows: list[dict]
    backend: str
    executed: int = 0  # variants run this time (unique scenarios)
    reused: int = 0  # variants taken from the cache
    wall_s: float = 0.0
    interrupted: bool = False
    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def counts(self) -> Counter:
        return Counter(r["status"] for r in self.rows)

    @property
    def failed(self) -> int:
        """Variants without an answer (error, invalid, crashed, pending)."""
        return sum(self.counts[s] for s in FAILED_STATUSES)


def _lookup(resolved: dict, key: str) -> Any:
    node: Any = resolved
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _param_cell(value: Any) -> Any:
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True)
    if isinstance(value, list):
        return json.dumps(value)
    return value


def _command(spec: SweepSpec, overrides: list[str]) -> str:
    argv = ["twin", "run", os.path.normpath(spec.base)]
    for item in overrides:
        argv += ["--set", item]
    return shlex.join(argv)


def display_units(spec: SweepSpec, variants: list[Variant], rows: list[dict]) -> dict[str, tuple[str, float]]:
    """Per swept key: (unit the user wrote, factor from the SI column to that unit), where it can be told."""
    out: dict[str, tuple[str, float]] = {}
    for p in spec.parameters:
        unit = p.unit
        if not unit:
            continue
        for v, r in zip(variants, rows):
            written, si = v.values.get(p.key), r.get(p.key)
            if not isinstance(written, str) or not isinstance(si, (int, float)) or isinstance(si, bool) or si == 0:
                continue
            magnitude, u = _split_quantity(written)
            if magnitude and u == unit:
                out[p.key] = (unit, magnitude / si)
                break
    return out


def _resolved_value(resolved: dict, key: str):
    """Swept ``key``'s resolved value; a network rig's ``rig.<element key>`` is in its ``rig_description``."""
    if key.startswith("rig.") and "rig_description" in resolved:
        return _lookup(resolved["rig_description"], key.removeprefix("rig."))
    return _lookup(resolved, key)


def _check_objects(variants: list[Variant], loaded: list[LoadedScenario | None]) -> None:
    """A controller object the runs could not take, named before any run (:func:`twin.api.given_controller_problem`:
    the class itself, no ``rate``, another rate than the scenario's), as a SweepError; each object checked once."""
    from ..api import given_controller_problem
    from .worker import instance_of

    seen: set[str] = set()
    for v, ls in zip(variants, loaded):
        if v.controller_object is None or ls is None or v.controller in seen:
            continue
        seen.add(str(v.controller))
        try:
            given_controller_problem(instance_of(v.controller_object), ls)
        except ScenarioError as err:
            raise SweepError(f"controllers: {v.controller}: {err}") from None


def object_key(loaded: LoadedScenario, variant: Variant) -> str:
    """The key of a variant whose controller is a Python object: its scenario's and the object's label (never cached)."""
    import hashlib

    return "object-" + hashlib.sha256(f"{variant_key(loaded)}|{variant.controller}".encode()).hexdigest()


def sweep_metrics(loaded: list) -> list[str]:
    """The metrics of the results table: the single circuit's (:data:`twin.scenario.metric_names.METRIC_NAMES`), or,
    when variants run on network rigs, theirs (:func:`twin.rig.description.channels.metric_names`, in order, each once)."""
    from ..rig.description.channels import metric_names

    networks = [ls for ls in loaded if ls is not None and ls.is_network]
    if not networks:
        return list(METRIC_NAMES)
    names: dict[str, None] = {}
    for ls in networks:
        names.update(dict.fromkeys(metric_names(ls.rig_description)))
    return list(names)


def run(
    spec: SweepSpec,
    out: str | Path | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    fresh: bool = False,
    record: bool | None = None,
    progress: bool | None = None,
    plots: bool = True,
    plot_timing: bool | None = None,
    frf: bool | None = None,
    controllers: Any = None,
    log: Callable[[str], None] | None = None,
    task_fn: TaskFn = run_variant,
    calibration: Calibration = None,
) -> SweepRun:
    """Run ``spec``; return the rows (also written to ``out``).

    Parameters
    ----------
    out : output folder; default ``sweeps/<spec.name>``
    workers : local worker processes; default :func:`twin.batch.default_workers` (TWIN_WORKERS, else the cores; ignored with ``scheduler``)
    scheduler : Dask scheduler address (``tcp://HOST:8786``); default: local processes
    fresh : ignore (and overwrite) cached results
    record : write each variant's run folder (and recordings); default the sweep file's ``record``
    progress : progress bar on stderr; None = only on a terminal
    plot_timing : also plot the timing metrics in ``metrics_vs_*`` (wall time, real-time factor, ...); default the sweep file's ``plot_timing``
    frf : also each variant's transmissibility Xs/Xd (``frf.csv``, ``plots/frf.png``: :mod:`twin.sweep.frf`); default the sweep file's ``frf``
    controllers : the controller dimension instead of the sweep file's (:func:`.variants.with_controllers`): specs,
        tables, controller instances or zero-argument factories, or a dict from labels to them; objects run in this
        process one after another (a notebook's class need not pickle) and are never cached (an object in memory is
        not a key)
    log : called with one-line messages (default: silent)
    task_fn : runs one task (tests inject failures here)
    calibration : the rig parameter set of every variant: True calibrated, False built-in, a parameter file, None as
        ``TWIN_CALIBRATION`` or the calibration file say now (resolved here: workers run what was resolved)
    """
    say = log or (lambda _msg: None)
    t0 = time.perf_counter()
    started = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    out = Path(out) if out is not None else Path("sweeps") / spec.name
    record = spec.record if record is None else record
    frf = spec.frf if frf is None else frf
    if controllers is not None:
        spec = with_controllers(spec, controllers)
    variants = generate(spec)
    dims = dimensions(spec)

    # resolve every variant in this process: invalid ones never reach a worker
    loaded: list[LoadedScenario | None] = []
    keys: list[str | None] = []
    rows: list[dict] = []
    errors: list[str] = []
    for v in variants:
        row: dict[str, Any] = {
            "variant": v.index,
            "label": v.label,
            "command": _command(spec, v.overrides),
            "cached": False,
            "attempts": 0,
            "error": "",
            "run_folder": "",
        }
        try:
            ls = load_scenario(spec.base, v.overrides, calibration=calibration)
            key = variant_key(ls) if v.controller_object is None else object_key(ls, v)
            resolved = dump_resolved(ls)
        except ScenarioError as err:
            ls, key, resolved = None, None, None
            row.update(status="invalid", error=str(err))
            errors.append(str(err))
        for d in dims:
            row[d] = (
                v.controller
                if d == "controller" and spec.controllers
                else (_param_cell(_resolved_value(resolved, d)) if resolved is not None else None)
            )
        if key is not None:
            row.update(key=key, id=key[:12])
        loaded.append(ls)
        keys.append(key)
        rows.append(row)
    _check_objects(variants, loaded)
    if variants and len(errors) == len(variants):
        raise SweepError(f"{spec.source}: every variant is invalid; the first: {errors[0]}")
    if spec.mode in SENSITIVITY:  # the metrics to analyse: names the runs give, checked before any runs
        known = sweep_metrics(loaded)
        for name in spec.metrics:
            if name not in known:
                near = difflib.get_close_matches(name, known, 1)
                raise SweepError(
                    f"{spec.source}: metrics: {name!r} is not a metric of these runs" + (f" (did you mean {near[0]!r}?)" if near else "")
                )

    out.mkdir(parents=True, exist_ok=True)
    cache = Cache(out / "cache")
    record_root = out / "variants"

    def folder_of(key: str) -> Path:
        return record_root / key[:12]

    # reuse finished variants; one task per distinct scenario still to run
    source = source_fingerprint()
    todo: dict[str, list[int]] = {}
    frfs: dict[str, dict] = {}  # variant key -> its outcome's frf / frf_note
    reused = 0
    stale = 0
    for i, key in enumerate(keys):
        if key is None:
            continue
        hit = None if fresh or variants[i].controller_object is not None else cache.get(key)
        if hit is not None and record and not (folder_of(key) / "metrics.json").exists():
            hit = None  # recording asked for, and this variant has none yet
        if hit is not None and frf and "frf" not in hit and "frf_note" not in hit:
            hit = None  # a transmissibility asked for, and this variant ran without one
        if hit is not None:
            stale += hit.get("source") != source
            _fill(rows[i], hit, loaded[i], cached=True)
            frfs[key] = {k: hit[k] for k in ("frf", "frf_note") if k in hit}
            if record:
                rows[i]["run_folder"] = str(folder_of(key).relative_to(out))
            reused += 1
        else:
            todo.setdefault(key, []).append(i)
    task_keys = list(todo)
    objects = {k: variants[todo[k][0]].controller_object for k in task_keys if variants[todo[k][0]].controller_object is not None}
    task_keys = [k for k in task_keys if k not in objects] + list(objects)  # the objects' tasks last, run here
    tasks = [make_task(loaded[todo[k][0]], k, str(folder_of(k)) if record else None, frf, objects.get(k)) for k in task_keys]
    on_workers = len(task_keys) - len(objects)

    backend = make_backend(task_fn, workers, scheduler)
    result = SweepRun(spec=spec, out=out, dims=dims, rows=rows, backend=backend.name, reused=reused)
    if stale:
        result.warnings.append(
            f"{stale} reused variant{'s were' if stale != 1 else ' was'} computed by other source code of twin "
            f"{__version__} (an edited working copy); run with --fresh to recompute"
        )
    n_invalid = len(errors)
    say(
        f"twin {__version__}: sweep {spec.name}: {len(variants)} variant{'s' if len(variants) != 1 else ''}"
        + (f", {reused} reused from {out / 'cache'}" if reused else "")
        + (f", {n_invalid} invalid" if n_invalid else "")
        + (f", {len(tasks)} to run on {backend.describe() if backend.name == 'local' else f'Dask at {scheduler}'}" if tasks else ", nothing to run")
        + f" -> {out}"
    )

    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=len(tasks), unit="variant", desc=spec.name, disable=not show or not tasks, file=sys.stderr, smoothing=0.05, dynamic_ncols=True)
    tally: Counter = Counter()

    def on_outcome(t: int, outcome: dict, attempts: int) -> None:
        outcome.setdefault("attempts", attempts)
        key = task_keys[t]
        for i in todo[key]:
            _fill(rows[i], outcome, loaded[i], cached=False)
            if record and (folder_of(key) / "metrics.json").exists():
                rows[i]["run_folder"] = str(folder_of(key).relative_to(out))
        if key not in objects:
            cache.put(key, {**outcome, "source": source})
        frfs[key] = {k: outcome[k] for k in ("frf", "frf_note") if k in outcome}
        version = outcome.get("twin_version")
        if version and version != __version__ and not any("twin version" in w for w in result.warnings):
            result.warnings.append(f"variants ran on twin version {version} while this is {__version__}; install the same version on every worker")
        result.executed += 1
        tally[outcome["status"]] += 1
        bar.set_postfix_str(", ".join(f"{s} {n}" for s, n in sorted(tally.items())), refresh=False)
        bar.update(1)

    try:
        backend.run(tasks[:on_workers], on_outcome)
        for t in range(on_workers, len(tasks)):  # controller objects, in this process
            on_outcome(t, task_fn(tasks[t]), 1)
    except KeyboardInterrupt:
        result.interrupted = True
    except BatchError as err:  # workers that cannot start, an unreachable scheduler: invalid set-up, one line
        raise SweepError(str(err)) from None
    finally:
        bar.close()
    result.warnings += getattr(backend, "warnings", [])
    for row in rows:
        if "status" not in row:
            row.update(status="pending", error="the sweep was interrupted before this variant finished; run it again to resume")
    _mark_pareto(rows)
    result.wall_s = time.perf_counter() - t0
    units = display_units(spec, variants, rows)
    meta = {
        "name": spec.name,
        "description": spec.description,
        "sweep_file": spec.source,
        "base": str(spec.base),
        "mode": spec.mode,
        "samples": spec.samples,
        "seed": spec.seed,
        "set": spec.set,
        "dimensions": dims,
        "display_units": {k: {"unit": u, "per_si": f} for k, (u, f) in units.items()},
        "variants": len(rows),
        "counts": dict(result.counts),
        "executed": result.executed,
        "reused": reused,
        "backend": backend.name,
        "scheduler": scheduler,
        "workers": getattr(backend, "workers", None),
        "record": record,
        "frf": frf,
        "fresh": fresh,
        "interrupted": result.interrupted,
        "started_utc": started,
        "wall_s": round(result.wall_s, 3),
        "twin_version": __version__,
        "note": "parameter columns hold resolved values in SI units (and, named '<key> [<unit>]', in the unit the sweep file used); metrics carry their unit in the name",
    }
    metrics = sweep_metrics(loaded)
    result.files += table.write(out, dims, rows, meta, metrics, units)
    base = next((ls for ls in loaded if ls is not None), None)
    words = scenario_words(base, dims) if base is not None else ""
    if frf:
        from .frf import write_frf

        result.files += write_frf(out, spec, dims, rows, units, frfs, title=f"{spec.name}: {words}", plots=plots, log=say)
    if spec.mode in SENSITIVITY and not result.interrupted:
        from .sensitivity import write_indices

        result.files += write_indices(out, spec, rows, say)
    meta_path = out / "sweep.json"
    write_text(meta_path, json.dumps(meta, indent=2, default=str))
    result.files.append(meta_path)
    if plots:
        from . import plots as plots_mod

        strokes = {ls.scenario.rig.spring.stroke if not ls.is_network else -1.0 for ls in loaded if ls is not None}
        strokes.discard(-1.0)  # a network rig's springs have strokes of their own
        try:
            result.files += plots_mod.plot_all(
                out / "plots",
                spec,
                dims,
                rows,
                units,
                stroke_m=strokes.pop() if len(strokes) == 1 else None,
                log=say,
                timing=spec.plot_timing if plot_timing is None else plot_timing,
                metrics=metrics,
                words=words,
            )
        except Exception as err:  # noqa: BLE001 - a plot problem must not lose the table
            result.warnings.append(f"plots not written: {type(err).__name__}: {err}")
    return result


def _fill(row: dict, outcome: dict, loaded: LoadedScenario | None, cached: bool) -> None:
    """Copy a worker outcome into a table row; judge the scenario's expectations."""
    from ..run import metrics as metrics_mod

    metrics = outcome.get("metrics") or {}
    row.update({m: metrics.get(m) for m in metrics})
    row["status"] = outcome["status"]
    row["error"] = outcome.get("error", "")
    row["stop_time_s"] = outcome.get("stop_time_s")
    row["elapsed_s"] = outcome.get("elapsed_s")
    row["worker"] = outcome.get("worker", "")
    row["twin_version"] = outcome.get("twin_version", "")
    row["attempts"] = 0 if cached else outcome.get("attempts", 1)
    row["cached"] = cached
    if outcome["status"] == "completed" and loaded is not None:
        verdicts = metrics_mod.judge({k: (math.nan if v is None else v) for k, v in metrics.items()}, loaded.scenario.expect)
        row["passed"] = all(v["passed"] for v in verdicts)
    else:
        row["passed"] = None


def _mark_pareto(rows: list[dict]) -> None:
    """``pareto``: on the front of isolation ratio versus peak stroke among the variants completed clear of the stops
    (:func:`.pareto.clear_front`); None for a variant that did not complete."""
    front = {id(r) for r in clear_front(rows, "max_abs_xr_m", "isolation_ratio")}
    for r in rows:
        r["pareto"] = None if r.get("status") != "completed" else id(r) in front
