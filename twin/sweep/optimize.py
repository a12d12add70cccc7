"""``mode = "optimize"``: the sweep's parameters searched by Optuna for its objectives under its constraints
(:mod:`twin.sweep.study` reads them), every trial a variant run on the sweep's batch runner.

Optuna's ask-and-tell interface: :func:`run_study` asks as many trials as there are workers, runs them together
(local worker processes or the Dask cluster, :func:`twin.batch.map_items`), tells each its objective values and
its constraint violations (``Trial.set_constraint``, which Optuna's samplers read), and asks again until
the budget (``trials`` and/or ``time_limit``) is spent. A trial whose variant the twin refuses (``invalid``),
that ends in an error or a crash, or whose objective is not finite is told *failed*; one that an interlock or a
divergence stopped is told its values but infeasible (a violation of 1 beyond its constraints): recorded with its
status, never counted as good. The study lives in ``study.journal`` in the sweep folder (Optuna's journal
storage, each trial's table row in its ``user_attrs["row"]``), so an interrupted optimization resumes where it
stopped (``--fresh`` starts over).

Results as a sweep's: ``results.parquet`` / ``results.csv`` (one row per trial, ``variant`` its number from 1, the
parameters in SI and in the file's unit, the status, every metric; ``pareto``: the best feasible trial of one
objective, the feasible Pareto front of several), ``sweep.json`` (with ``best`` or ``front``), and pictures:
``plots/history.png`` (each objective per trial, infeasible and failed marked, best so far), ``plots/pareto.png``
(two objectives: the front over the dominated trials, faded) and ``plots/importances.png`` (Optuna's PED-ANOVA
importance of each parameter for each objective).
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Any

from ..scenario import ScenarioError
from .spec import SweepError, SweepSpec

JOURNAL = "study.journal"
INFEASIBLE = 1.0
"""The constraint violation a trial that an interlock or a divergence stopped is told (beyond its constraints' own)."""


def run_study(
    spec: SweepSpec,
    out: Path,
    *,
    workers: int | None,
    scheduler: str | None,
    fresh: bool,
    progress: bool | None,
    plots: bool,
    log,
    task_fn,
    calibration,
):
    """Run the optimization ``spec`` into ``out``; return a :class:`twin.sweep.runner.SweepRun` (see the module's description)."""
    import optuna

    from ..api import load_scenario
    from ..batch import Failed, default_workers, map_items
    from ..version import __version__
    from . import table
    from .runner import SweepRun, _fill, sweep_metrics
    from .variants import generate
    from .worker import make_task

    assert spec.study is not None
    study_spec = spec.study
    say = log or (lambda _msg: None)
    t0 = time.perf_counter()
    base = load_scenario(spec.base, spec.set, calibration=calibration)
    metrics = sweep_metrics([base])
    for what, metric in [*(("objective", o.metric) for o in study_spec.objectives), *(("constraint", c.metric) for c in study_spec.constraints)]:
        if metric not in metrics:
            import difflib

            near = difflib.get_close_matches(metric, metrics, 1)
            raise SweepError(
                f"{spec.source}: {what}: {metric!r} is not a metric of this scenario's runs"
                + (f" (did you mean {near[0]!r}?)" if near else "; see metrics.json for the names")
            )
    for corner in generate(spec):  # a key the scenario does not have is a typing error: one line before any trial
        try:
            load_scenario(spec.base, corner.overrides, calibration=calibration)
        except ScenarioError as err:
            if "unknown key" in str(err) or "expected a table" in str(err):
                raise SweepError(f"{spec.source}: parameter {next(k for k in corner.values if k in str(err))}: {err}") from None
    out.mkdir(parents=True, exist_ok=True)
    journal = out / JOURNAL
    if fresh and journal.exists():
        journal.unlink()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    from optuna.storages.journal import JournalFileBackend

    storage = optuna.storages.JournalStorage(JournalFileBackend(str(journal)))
    study = optuna.create_study(
        study_name=spec.name,
        storage=storage,
        sampler=_sampler(study_spec, spec.seed),
        directions=[
            optuna.study.StudyDirection.MINIMIZE if o.direction == "minimize" else optuna.study.StudyDirection.MAXIMIZE for o in study_spec.objectives
        ],
        load_if_exists=True,
    )
    for stale in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):  # a run stopped mid-trial
        study.tell(stale.number, state=optuna.trial.TrialState.FAIL)
    distributions = {p.key: _distribution(p) for p in spec.parameters}
    lanes = max(1, workers or default_workers())
    done = len(study.trials)
    reused = done
    result = SweepRun(spec=spec, out=out, dims=[p.key for p in spec.parameters], rows=[], backend="dask" if scheduler else "local", reused=reused)
    budget = " or ".join(
        ([f"{study_spec.trials} trials"] if study_spec.trials else []) + ([f"{study_spec.time_limit_s:g} s"] if study_spec.time_limit_s else [])
    )
    say(
        f"twin {__version__}: sweep {spec.name}: optimize {', '.join(f'{o.direction} {o.metric}' for o in study_spec.objectives)}"
        + (f" subject to {'; '.join(c.text for c in study_spec.constraints)}" if study_spec.constraints else "")
        + f" with {study_spec.sampler}, {budget}, {lanes} in flight"
        + (f", {done} trials resumed from {journal}" if done else "")
        + f" -> {out}"
    )
    try:
        while study_spec.trials is None or done < study_spec.trials:
            if study_spec.time_limit_s is not None and time.perf_counter() - t0 >= study_spec.time_limit_s:
                break
            n = lanes if study_spec.trials is None else min(lanes, study_spec.trials - done)
            asked = [study.ask(distributions) for _ in range(n)]
            rows: list[tuple[Any, dict[str, Any], Any]] = []
            tasks, runs = [], []
            for trial in asked:
                values = {p.key: _value(p, trial.params[p.key]) for p in spec.parameters}
                by_key = {q.key: q for q in spec.parameters}
                overrides = list(spec.set) + [f"{k}={_toml(v)}" for key, value in values.items() for k, v in by_key[key].assignments(value)]
                row: dict[str, Any] = {
                    "variant": trial.number + 1,
                    "label": _label(values),
                    "cached": False,
                    "attempts": 0,
                    "error": "",
                    "run_folder": "",
                }
                row["command"] = f"twin run {spec.base} " + " ".join(f"--set {o!r}" for o in overrides)
                try:
                    loaded = load_scenario(spec.base, overrides, calibration=calibration)
                except ScenarioError as err:
                    row.update(status="invalid", error=str(err), **_si(values, None))
                    rows.append((trial, row, None))
                    continue
                row.update(_si(values, loaded))
                rows.append((trial, row, loaded))
                tasks.append(make_task(loaded, f"trial-{trial.number}", None))
                runs.append(len(rows) - 1)
            outcomes = map_items(
                task_fn, tasks, workers=lanes, scheduler=scheduler, progress=progress, desc=f"{spec.name} trials {done + 1}-{done + n}"
            )
            for index, outcome in zip(runs, outcomes):
                trial, row, loaded = rows[index]
                if isinstance(outcome, Failed):
                    row.update(status="crashed", error=outcome.error)
                else:
                    _fill(row, outcome, loaded, cached=False)
            for trial, row, _ in rows:
                _tell(study, trial, row, study_spec)
            done += n
            best = _best_text(study, study_spec)
            say(
                f"  trials {done - n + 1}-{done}: "
                + ", ".join(f"{row['variant']} {row['status']}" for _, row, _ in rows)
                + (f"; {best}" if best else "")
            )
    except KeyboardInterrupt:
        result.interrupted = True
    result.rows = [dict(t.user_attrs["row"]) for t in study.get_trials(deepcopy=False) if "row" in t.user_attrs]
    result.executed = len(result.rows) - reused
    _mark(result.rows, study, study_spec)
    result.wall_s = time.perf_counter() - t0
    display = _display(spec, calibration)
    meta = {
        "name": spec.name,
        "description": spec.description,
        "sweep_file": spec.source,
        "base": str(spec.base),
        "mode": "optimize",
        "objectives": [{"metric": o.metric, "direction": o.direction} for o in study_spec.objectives],
        "constraints": [c.text for c in study_spec.constraints],
        "sampler": study_spec.sampler,
        "seed": spec.seed,
        "trials": len(result.rows),
        "budget": {"trials": study_spec.trials, "time_limit_s": study_spec.time_limit_s},
        "best" if len(study_spec.objectives) == 1 else "front": [r["variant"] for r in result.rows if r.get("pareto")],
        "counts": dict(result.counts),
        "journal": JOURNAL,
        "set": spec.set,
        "dimensions": result.dims,
        "display_units": {k: {"unit": u, "per_si": f} for k, (u, f) in display.items()},
        "wall_s": round(result.wall_s, 3),
        "interrupted": result.interrupted,
        "twin_version": __version__,
    }
    result.files += table.write(out, result.dims, result.rows, meta, metrics, display)
    from ..util.atomic import write_text

    write_text(out / "sweep.json", json.dumps(meta, indent=2, default=str))
    result.files.append(out / "sweep.json")
    if plots:
        from .optimize_plots import plot_study

        try:
            result.files += plot_study(out / "plots", spec, study, result.rows, display)
        except Exception as err:  # noqa: BLE001 - a plot problem must not lose the table
            result.warnings.append(f"plots not written: {type(err).__name__}: {err}")
    return result


def _sampler(study_spec, seed: int):
    import optuna

    if study_spec.sampler == "tpe":  # several trials in flight: the constant liar keeps them apart
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
    if study_spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed)
    if study_spec.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)


def _distribution(p):
    import optuna

    if p.values is not None:  # a choice: by its index (Optuna's choices must be plain values; a controller table is not)
        return optuna.distributions.CategoricalDistribution(list(range(len(p.values))))
    r = _range(p)
    if r.integer:
        return optuna.distributions.IntDistribution(int(r.low), int(r.high), log=r.log)
    return optuna.distributions.FloatDistribution(r.low, r.high, log=r.log)


def _value(p, suggested):
    """The override value of a trial's suggestion for ``p``: the chosen value, or the number in the range's unit."""
    if p.values is not None:
        return p.values[int(suggested)]
    return _range(p).value(suggested)


def _range(p) -> Any:
    """``p``'s range (a parameter has values or a range: :func:`twin.sweep.spec._parameter`)."""
    assert p.range is not None
    return p.range


def _toml(value: Any) -> str:
    from .variants import toml_value

    return toml_value(value)


def _label(values: dict[str, Any]) -> str:
    from .variants import _show

    return ", ".join(f"{k}={_show(v)}" for k, v in values.items())


def _si(values: dict[str, Any], loaded) -> dict[str, Any]:
    """The swept keys' resolved SI values (None where the variant did not load)."""
    from ..scenario import dump_resolved
    from .runner import _param_cell, _resolved_value

    if loaded is None:
        return {k: None for k in values}
    resolved = dump_resolved(loaded)
    return {k: _param_cell(_resolved_value(resolved, k)) for k in values}


def _tell(study, trial, row: dict, study_spec) -> None:
    """Tell Optuna the trial's outcome (see the module's description) and keep its row in the journal."""
    import optuna

    trial.set_user_attr("row", json.loads(json.dumps(row, default=str)))
    values = [row.get(o.metric) for o in study_spec.objectives]
    finite = all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)
    if row["status"] not in ("completed", "interlock", "diverged") or not finite:
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
        return
    stopped = 0.0 if row["status"] == "completed" else INFEASIBLE
    violations = []
    for c in study_spec.constraints:
        value = row.get(c.metric)
        violations.append((c.violation(float(value)) if isinstance(value, (int, float)) and math.isfinite(value) else INFEASIBLE) + stopped)
    for c, violation in zip(study_spec.constraints, violations):
        trial.set_constraint(c.text, violation)  # what Optuna's samplers read (<= 0: satisfied)
    trial.set_user_attr("feasible", row["status"] == "completed" and all(v <= 0 for v in violations))
    study.tell(trial, [float(v) for v in values if v is not None])


def _feasible(study) -> list:
    import optuna

    return [t for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)) if t.user_attrs.get("feasible")]


def _front(study, study_spec) -> list:
    """The best feasible trial (one objective) or the feasible Pareto front (several)."""
    trials = _feasible(study)
    if not trials:
        return []
    signs = [1.0 if o.direction == "minimize" else -1.0 for o in study_spec.objectives]
    if len(signs) == 1:
        return [min(trials, key=lambda t: signs[0] * t.values[0])]
    points = [[s * v for s, v in zip(signs, t.values)] for t in trials]
    return [t for t, p in zip(trials, points) if not any(all(a <= b for a, b in zip(q, p)) and q != p for q in points)]


def _mark(rows: list[dict], study, study_spec) -> None:
    front = {t.number + 1 for t in _front(study, study_spec)}
    for r in rows:
        r["pareto"] = r["variant"] in front if r.get("status") == "completed" else None


def _best_text(study, study_spec) -> str:
    front = _front(study, study_spec)
    if not front:
        return "no feasible trial yet"
    if len(study_spec.objectives) == 1:
        (t,) = front
        return f"best so far trial {t.number + 1}: {study_spec.objectives[0].metric} = {t.values[0]:.6g}"
    return f"{len(front)} trials on the feasible front"


def _display(spec: SweepSpec, calibration) -> dict[str, tuple[str, float]]:
    """Per ranged key written with a unit: (that unit, factor from the SI column to it), from the base scenario with
    the key at its lower bound (the scenario's own SI, rad/s for a frequency, whatever pint calls base units)."""
    from ..api import load_scenario
    from ..scenario import dump_resolved
    from .runner import _resolved_value

    out: dict[str, tuple[str, float]] = {}
    for p in spec.parameters:
        if p.range is None or not p.range.unit or p.range.low == 0:
            continue
        try:
            si = _resolved_value(
                dump_resolved(load_scenario(spec.base, [*spec.set, f"{p.key}={_toml(p.range.value(p.range.low))}"], calibration=calibration)), p.key
            )
        except ScenarioError:
            continue
        if isinstance(si, (int, float)) and si:
            out[p.key] = (p.range.unit, float(str(p.range.value(p.range.low)).split()[0]) / float(si))
    return out
