"""``mode = "sobol"`` and ``mode = "morris"``: global sensitivity of a sweep's metrics to its ranged parameters
(SALib), computed from the sweep's own runs once they are done.

The points are SALib's (:func:`twin.sweep.variants.unit_samples`: Saltelli's scheme, N (d + 2) runs for first-order
and total Sobol' indices; Morris trajectories, N (d + 1) runs on ``levels`` levels) in the unit cube, mapped onto the
ranges (log-uniformly with ``log = true``), so the indices are of the ranges as written: Morris's mu* and sigma are in
the metric's SI unit per full range of the parameter. The runs are an ordinary sweep's (workers, the Dask cluster,
the cache, resume). :func:`write_indices` then writes ``sensitivity.json`` and ``sensitivity.csv`` (per metric and
parameter: S1, ST and their 95 % bootstrap intervals, or mu*, its interval and sigma), a bar chart per metric with
the intervals drawn (``plots/sensitivity_<metric>.png``), and says whether the sample was enough: a metric whose
widest interval is wider than :data:`ENOUGH` needs more samples (double ``samples``). A metric some run did not
give (an interlock, an error: SALib's estimators need every point) is reported, not estimated.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .labels import metric_label
from .spec import SweepSpec

ENOUGH = 0.1
"""The widest 95 % interval (of S1 or ST, in index units; of mu*, relative to the largest mu*) that still ranks the
parameters: wider, and the output says to double ``samples``."""


def indices(spec: SweepSpec, rows: list[dict]) -> dict[str, dict[str, Any]]:
    """Per metric of ``spec.metrics``: ``{"computed": True, "parameters": {key: {...}}, "widest_interval": w,
    "enough": bool}`` or ``{"computed": False, "why": ...}`` (see the module's description)."""
    from .variants import unit_samples

    x = unit_samples(spec)
    keys = [p.key for p in spec.parameters]
    problem = {"num_vars": len(keys), "names": keys, "bounds": [[0.0, 1.0]] * len(keys)}
    out: dict[str, dict[str, Any]] = {}
    for metric in spec.metrics:
        y = np.array([_number(r.get(metric)) if r.get("status") == "completed" else math.nan for r in rows], dtype=float)
        missing = int(np.sum(~np.isfinite(y)))
        if missing:
            out[metric] = {
                "computed": False,
                "why": f"{missing} of {y.size} runs gave no value (not completed, or undefined): the estimator needs every point",
            }
            continue
        if np.ptp(y) == 0:
            out[metric] = {"computed": False, "why": f"the metric is {y[0]:.6g} in every run: no parameter moves it"}
            continue
        out[metric] = _sobol(problem, y, spec.seed) if spec.mode == "sobol" else _morris(problem, x, y, spec.levels, spec.seed)
    return out


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else math.nan


def _sobol(problem: dict, y: np.ndarray, seed: int) -> dict[str, Any]:
    from SALib.analyze import sobol

    found = sobol.analyze(problem, y, calc_second_order=False, seed=seed)
    parameters = {
        key: {"S1": float(found["S1"][i]), "S1_conf": float(found["S1_conf"][i]), "ST": float(found["ST"][i]), "ST_conf": float(found["ST_conf"][i])}
        for i, key in enumerate(problem["names"])
    }
    widest = max(max(v["S1_conf"], v["ST_conf"]) for v in parameters.values())
    return {"computed": True, "parameters": parameters, "widest_interval": widest, "enough": widest <= ENOUGH}


def _morris(problem: dict, x: np.ndarray, y: np.ndarray, levels: int, seed: int) -> dict[str, Any]:
    from SALib.analyze import morris

    found = morris.analyze(problem, x, y, num_levels=levels, seed=seed)
    parameters = {
        key: {"mu_star": float(found["mu_star"][i]), "mu_star_conf": float(found["mu_star_conf"][i]), "sigma": float(found["sigma"][i])}
        for i, key in enumerate(problem["names"])
    }
    largest = max(v["mu_star"] for v in parameters.values()) or 1.0
    widest = max(v["mu_star_conf"] for v in parameters.values()) / largest
    return {"computed": True, "parameters": parameters, "widest_interval": widest, "enough": widest <= ENOUGH}


def write_indices(out: Path, spec: SweepSpec, rows: list[dict], say) -> list[Path]:
    """``sensitivity.json``, ``sensitivity.csv`` and the pictures into ``out``; the table and the verdict through ``say``."""
    from ..util.atomic import write_text

    found = indices(spec, rows)
    runs = len(rows)
    document = {"mode": spec.mode, "samples": spec.samples, "runs": runs, "levels": spec.levels if spec.mode == "morris" else None, "metrics": found}
    paths = [write_text(out / "sensitivity.json", json.dumps(document, indent=2) + "\n")]
    columns = ["metric", "parameter", *(("S1", "S1_conf", "ST", "ST_conf") if spec.mode == "sobol" else ("mu_star", "mu_star_conf", "sigma"))]
    lines = [",".join(columns)]
    for metric, result in found.items():
        for key, values in result.get("parameters", {}).items():
            lines.append(",".join([metric, key, *(f"{values[c]:.6g}" for c in columns[2:])]))
    paths.append(write_text(out / "sensitivity.csv", "\n".join(lines) + "\n"))
    for metric, result in found.items():
        if not result["computed"]:
            say(f"  {metric}: not estimated: {result['why']}")
            continue
        say(f"  {metric} ({'first-order S1 / total ST, 95 % intervals' if spec.mode == 'sobol' else 'mu* and sigma, SI per full range'}):")
        ranked = sorted(result["parameters"].items(), key=lambda kv: -(kv[1]["ST"] if spec.mode == "sobol" else kv[1]["mu_star"]))
        for key, v in ranked:
            if spec.mode == "sobol":
                say(f"    {key:<36} S1 {v['S1']:+.3f} ± {v['S1_conf']:.3f}   ST {v['ST']:+.3f} ± {v['ST_conf']:.3f}")
            else:
                say(f"    {key:<36} mu* {v['mu_star']:.4g} ± {v['mu_star_conf']:.3g}   sigma {v['sigma']:.4g}")
        verdict = "enough to rank the parameters" if result["enough"] else f"too few: double samples (now {spec.samples})"
        say(f"    {runs} runs (samples = {spec.samples}); widest interval {result['widest_interval']:.3f}: {verdict}")
        paths.append(_plot(out / "plots" / f"sensitivity_{metric}.png", spec, metric, result, runs))
    return paths


def _plot(path: Path, spec: SweepSpec, metric: str, result: dict, runs: int) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..util.atomic import save_figure

    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(result["parameters"])
    values = result["parameters"]
    fig, ax = plt.subplots(figsize=(8, 0.45 * len(keys) + 1.8))
    rows = np.arange(len(keys))
    if spec.mode == "sobol":
        ax.barh(
            rows - 0.2, [values[k]["S1"] for k in keys], 0.4, xerr=[values[k]["S1_conf"] for k in keys], color="C0", label="first order S1", capsize=3
        )
        ax.barh(rows + 0.2, [values[k]["ST"] for k in keys], 0.4, xerr=[values[k]["ST_conf"] for k in keys], color="C1", label="total ST", capsize=3)
        ax.set_xlabel("Sobol' index (share of the metric's variance), 95 % bootstrap intervals")
        ax.axvline(0.0, color="0.5", lw=0.8)
    else:
        label = metric_label(metric)
        ax.barh(
            rows,
            [values[k]["mu_star"] * label.per_si for k in keys],
            0.6,
            xerr=[values[k]["mu_star_conf"] * label.per_si for k in keys],
            color="C0",
            capsize=3,
            label="mu*",
        )
        ax.plot([values[k]["sigma"] * label.per_si for k in keys], rows, "kD", ms=5, label="sigma (interaction, nonlinearity)")
        ax.set_xlabel(f"Morris elementary effect per full range: {label.text}")
    ax.set_yticks(rows, keys, fontsize=8)
    ax.invert_yaxis()
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    enough = "enough" if result["enough"] else "too few: double samples"
    ax.set_title(
        f"{spec.name}: {metric}\n{runs} runs (samples = {spec.samples}); widest interval {result['widest_interval']:.2f}: {enough}", fontsize=9
    )
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path
