"""The pictures of an optimization (:mod:`twin.sweep.optimize`): the objectives' history, the Pareto front of two
objectives, the parameters' importances. Axes in the metrics' display units (:func:`twin.sweep.labels.metric_label`)."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

from .labels import metric_label


def plot_study(folder: Path, spec, study, rows: list[dict], display: dict[str, tuple[str, float]]) -> list[Path]:
    """Write ``history.png``, ``pareto.png`` (two objectives) and ``importances.png`` into ``folder``; their paths."""
    import matplotlib

    matplotlib.use("Agg")
    folder.mkdir(parents=True, exist_ok=True)
    objectives = spec.study.objectives
    paths = [_history(folder / "history.png", spec, rows)]
    if len(objectives) == 2:
        paths.append(_pareto(folder / "pareto.png", spec, rows))
    importances = _importances(folder / "importances.png", spec, study)
    return paths + ([importances] if importances else [])


def _value(row: dict, metric: str) -> float | None:
    v = row.get(metric)
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None


def _feasible(row: dict, spec) -> bool:
    if row.get("status") != "completed":
        return False
    for c in spec.study.constraints:
        v = _value(row, c.metric)
        if v is None or c.violation(v) > 0:
            return False
    return True


def _title(spec) -> str:
    constraints = "; ".join(c.text for c in spec.study.constraints)
    return f"{spec.name}: {spec.study.sampler}, {len(spec.parameters)} parameters" + (f", subject to {constraints}" if constraints else "")


def _history(path: Path, spec, rows: list[dict]) -> Path:
    import matplotlib.pyplot as plt

    from ..util.atomic import save_figure

    objectives = spec.study.objectives
    fig, axes = plt.subplots(len(objectives), 1, figsize=(9, 3.2 * len(objectives) + 0.6), squeeze=False, sharex=True)
    for ax, o in zip(axes[:, 0], objectives):
        label = metric_label(o.metric)
        best, line = math.inf if o.direction == "minimize" else -math.inf, []
        for r in rows:
            v = _value(r, o.metric)
            if v is not None and _feasible(r, spec):
                best = min(best, v) if o.direction == "minimize" else max(best, v)
            line.append(best * label.per_si if math.isfinite(best) else math.nan)
        valued = [(r, v) for r in rows if (v := _value(r, o.metric)) is not None]
        ok = [(r["variant"], v * label.per_si) for r, v in valued if _feasible(r, spec)]
        bad = [(r["variant"], v * label.per_si) for r, v in valued if not _feasible(r, spec)]
        if ok:
            ax.plot(*zip(*ok), "o", color="C0", ms=4, label="feasible trial")
        if bad:
            ax.plot(*zip(*bad), "x", color="C3", ms=5, label="infeasible (a constraint broken, or stopped)")
        ax.step([r["variant"] for r in rows], line, where="post", color="k", lw=1.2, label=f"best feasible so far ({o.direction})")
        failed = sum(1 for r in rows if _value(r, o.metric) is None)
        ax.set_ylabel(label.text, fontsize=9)
        ax.set_title(
            f"{o.direction} {o.metric}" + (f" ({failed} trials without a value: invalid, error, crashed)" if failed else ""), fontsize=9, loc="left"
        )
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("trial")
    fig.suptitle(_title(spec), fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def _pareto(path: Path, spec, rows: list[dict]) -> Path:
    import matplotlib.pyplot as plt

    from ..util.atomic import save_figure

    (a, b) = spec.study.objectives
    la, lb = metric_label(a.metric), metric_label(b.metric)
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    points = [(r, x, y) for r in rows if (x := _value(r, a.metric)) is not None and (y := _value(r, b.metric)) is not None]
    dominated = [(x * la.per_si, y * lb.per_si) for r, x, y in points if _feasible(r, spec) and not r.get("pareto")]
    front = sorted((x * la.per_si, y * lb.per_si) for r, x, y in points if r.get("pareto"))
    bad = [(x * la.per_si, y * lb.per_si) for r, x, y in points if not _feasible(r, spec)]
    if dominated:
        ax.plot(*zip(*dominated), "o", color="C0", alpha=0.25, ms=4, label="feasible, dominated")
    if bad:
        ax.plot(*zip(*bad), "x", color="C3", alpha=0.35, ms=5, label="infeasible")
    if front:
        ax.plot(*zip(*front), "o-", color="C0", ms=6, lw=1.2, label="feasible Pareto front")
    ax.set_xlabel(f"{la.text} ({a.direction})")
    ax.set_ylabel(f"{lb.text} ({b.direction})")
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    ax.set_title(_title(spec), fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


def _importances(path: Path, spec, study) -> Path | None:
    """Optuna's PED-ANOVA importances per objective (no scikit-learn needed, unlike fANOVA); None with fewer than
    four finished trials or one parameter."""
    import matplotlib.pyplot as plt
    import optuna

    from ..util.atomic import save_figure

    finished = study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
    if len(finished) < 4 or len(spec.parameters) < 2:
        return None
    objectives = spec.study.objectives
    fig, axes = plt.subplots(1, len(objectives), figsize=(6 * len(objectives), 0.5 * len(spec.parameters) + 2), squeeze=False)
    for i, (ax, o) in enumerate(zip(axes[0], objectives)):
        sign = 1.0 if o.direction == "minimize" else -1.0  # PED-ANOVA ranks what makes the target low
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # its note that it ranks low targets: the sign above sees to it

            def target(trial, i: int = i, sign: float = sign) -> float:
                return sign * trial.values[i]

            found = optuna.importance.get_param_importances(
                study, target=target, evaluator=optuna.importance.PedAnovaImportanceEvaluator(), normalize=True
            )
        names = list(found)[::-1]
        ax.barh(names, [found[n] for n in names], color="C0")
        ax.set_xlabel("importance (PED-ANOVA, normalized to sum 1)")
        loose = " (the best 10 % against all: below ~50 trials a rough ranking)" if len(finished) < 50 else ""
        ax.set_title(f"{o.metric}, over {len(finished)} finished trials{loose}", fontsize=9)
        ax.set_xlim(0, 1)
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(_title(spec), fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
