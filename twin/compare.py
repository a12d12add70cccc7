"""Run one scenario under several controllers and compare their metrics.

``twin compare SCENARIO --controllers closed,fixed:7V,hybrid,skyhook`` runs the
scenario once per controller (in parallel processes) and prints one table of
metrics side by side. ``--frequencies`` instead runs the thesis §7.3.1 set —
1-inch sines at 5, 8.5, 11, 14.1, 25 and 30 rad/s on the scenario's rig — and
draws RMS(Xs) against frequency per controller with RMS(Xd) for reference, as
the thesis's Fig. 7.23.

Controller specs: ``TYPE`` or ``TYPE:VALUE`` or ``TYPE:key=value+key=value``.
``VALUE`` is the voltage for ``fixed`` (``fixed:7V``), the mode for
``skyhook``/``groundhook`` (``skyhook:continuous``), the mapping for
``hybrid``/``hinf`` (``hybrid:1``) and the address for ``external``
(``external:tcp://127.0.0.1:5556``); ``key=value`` pairs set any key of the
controller's ``[controller]`` table (``hybrid:mapping=1+m=100``). A plugin controller is
``python:CLASS`` with ``CLASS`` as its ``class`` key (``python:controllers/my_law.py:MyLaw``,
a relative file starting at the current directory, like the scenario's own path; ``python:module:Class``;
``python:entry-point-name``), then ``+key=value`` items for its ``[controller.params]``
(``+rate=500`` sets ``controller.rate``).

Splitting: a ``,`` starts the next spec only where a spec can start (a name, then ``:``, ``,`` or the end),
and a ``+`` starts the next setting only before ``key=``, so values and paths may hold both
(``+gain=1e+3``, ``python:runs/a,b/law.py:Law``); a ``python:`` class ends at the first ``:Name``
followed by ``+`` or the end, so a path may hold ``:`` (``python:C:/laws/law.py:Law``).
"""

from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .metrics import METRIC_NAMES
from .output import json_safe
from .scenario import LoadedScenario, ScenarioError, load_dict

FREQUENCIES_RAD_S = (5.0, 8.5, 11.0, 14.1, 25.0, 30.0)  # thesis §7.3.1
SINE_AMPLITUDE = "1 in"
SHORTHAND = {"fixed": "voltage", "skyhook": "mode", "groundhook": "mode", "hybrid": "mapping", "hinf": "mapping", "external": "address"}
SPEC_START = re.compile(r"\s*[A-Za-z_][\w-]*\s*(?::|$)")  # where a spec can start: TYPE, then ":" or the end
SETTING = re.compile(r"\+(?=\s*[A-Za-z_]\w*\s*=)")  # a "+" that starts a key=value setting
PLUGIN_CLASS = re.compile(r".*?:[A-Za-z_]\w*(?=\+|$)|[^+:]*(?=\+|$)")  # a python: spec's class: up to the first ":Name" before "+" or the end
TABLE_METRICS = (
    ("rms_xd_m", "RMS Xd [mm]", 1e3),
    ("rms_xs_m", "RMS Xs [mm]", 1e3),
    ("rms_xr_m", "RMS Xr [mm]", 1e3),
    ("isolation_ratio", "RMS Xs/Xd", 1.0),
    ("max_abs_xr_m", "max |Xr| [mm]", 1e3),
    ("bumpstop_hits", "bump-stop hits", 1.0),
    ("rms_as_wk_m_s2", "RMS As,wk [m/s²]", 1.0),
    ("ps_min_pa", "Ps min [kPa abs]", 1e-3),
    ("ps_max_pa", "Ps max [kPa abs]", 1e-3),
    ("valve_voltage_mean_v", "mean V [V]", 1.0),
    ("valve_voltage_rms_v", "RMS V [V]", 1.0),
    ("realtime_factor", "real-time x", 1.0),
)


def split_specs(text: str) -> list[str]:
    """``"closed,fixed:7V"`` -> ``["closed", "fixed:7V"]``: a comma starts a spec only where one can start (module docstring)."""
    specs: list[str] = []
    for piece in text.split(","):
        if specs and not (SPEC_START.match(piece) or not piece.strip()):
            specs[-1] += "," + piece
        else:
            specs.append(piece)
    return [spec.strip() for spec in specs if spec.strip()]


def parse_controller(spec: str) -> dict:
    """``"fixed:7V"`` -> ``{"type": "fixed", "voltage": "7V"}`` (see the module docstring)."""
    spec = spec.strip()
    kind, _, rest = spec.partition(":")
    if kind == "python":
        return _python_controller(spec, rest)
    if not kind:
        raise ScenarioError(f"--controllers {spec!r}: expected TYPE, TYPE:VALUE or TYPE:key=value+key=value")
    table: dict = {"type": kind}
    if not rest:
        return table
    for part in SETTING.split(rest):
        key, eq, value = part.partition("=")
        if not eq:
            if kind not in SHORTHAND:
                raise ScenarioError(f"--controllers {spec!r}: {kind} takes key=value settings, not a bare value")
            key, value = SHORTHAND[kind], part
        value = value.strip()
        try:
            table[key.strip()] = int(value) if key.strip() == "mapping" else float(value)
        except ValueError:
            table[key.strip()] = value
    return table


def _python_controller(spec: str, rest: str) -> dict:
    """``python:CLASS+key=value+...`` -> a ``type = "python"`` table: ``rate`` sets ``controller.rate``, other keys its ``params``."""
    found = PLUGIN_CLASS.match(rest)
    where = found.group(0) if found else ""
    if not where.strip():
        raise ScenarioError(f"--controllers {spec!r}: expected python:file.py:Class, python:module:Class or python:entry-point-name")
    first, *settings = SETTING.split(rest[len(where) :])
    if first:
        raise ScenarioError(f"--controllers {spec!r}: expected +key=value after the class, got {first!r}")
    table: dict = {"type": "python", "class": where.strip()}
    params: dict = {}
    for part in settings:
        key, _, value = part.partition("=")
        value = value.strip()
        try:
            number: float | str = float(value)
        except ValueError:
            number = value
        if key.strip() == "rate":
            table["rate"] = number
        else:
            params[key.strip()] = number
    if params:
        table["params"] = params
    return table


def from_current_directory(table: dict, cwd: Path) -> dict:
    """A ``python:`` table whose class is a relative file, with the file made absolute from ``cwd`` (the scenario's folder plays no part)."""
    from .control.plugins import is_file_spec, split_spec

    parts = split_spec(table["class"]) if table.get("type") == "python" else None
    if parts is None or not is_file_spec(parts[0]) or Path(parts[0]).is_absolute():
        return table
    return {**table, "class": f"{cwd / parts[0]}:{parts[1]}"}


@dataclass
class Variant:
    label: str  # controller spec as given
    frequency: float | None  # rad/s for --frequencies, else None
    loaded: LoadedScenario  # the scenario with this controller (and excitation), validated


def run_variant(loaded: LoadedScenario) -> dict:
    """Worker: run and measure one variant through the run API (returns plain data)."""
    from .api import run_scenario

    run = run_scenario(loaded, progress=False)
    return {**run.metrics, "status": run.status, "events": [e.name for e in run.events if e.terminal], "error": ""}


def variants(loaded: LoadedScenario, controllers: list[str], frequencies: bool) -> list[Variant]:
    """One variant per controller (and per §7.3.1 frequency with ``frequencies``), each validated here before any runs,
    with the base scenario's calibration choice and folder (ride files)."""
    tables: list[tuple[str, float | None, dict[str, Any]]] = []
    base = dict(loaded.raw)
    for spec in controllers:
        raw = {**base, "controller": from_current_directory(parse_controller(spec), Path.cwd())}
        if not frequencies:
            tables.append((spec, None, raw))
            continue
        ramp = 2.0
        for w in FREQUENCIES_RAD_S:
            sine = {"type": "sine", "amplitude": SINE_AMPLITUDE, "frequency": w, "ramp_time": ramp}
            tables.append((spec, w, {**raw, "excitation": sine, "duration": max(20.0, loaded.scenario.duration), "settle_time": 5.0}))
    return [
        Variant(label, w, load_dict(raw, calibration=loaded.calibration, source=f"{loaded.source} (controller {label})", folder=loaded.base_dir))
        for label, w, raw in tables
    ]


def run(loaded: LoadedScenario, controllers: list[str], frequencies: bool = False, workers: int | None = None) -> list[tuple[Variant, dict]]:
    """Run every variant on the batch runner (:func:`twin.batch.map_items`); results in variant order.

    A variant whose run raised is a row with ``status`` ``error`` and the message in ``error``; the others still finish.
    """
    from .batch import Failed, map_items

    todo = variants(loaded, controllers, frequencies)
    results = map_items(run_variant, [v.loaded for v in todo], workers=workers, desc="compare")
    failed = {name: math.nan for name in METRIC_NAMES}
    return [(v, {**failed, "status": "error", "events": [], "error": r.error} if isinstance(r, Failed) else r) for v, r in zip(todo, results)]


def _fmt(value, scale: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value * scale:.3g}"


def table(results: list[tuple[Variant, dict]]) -> str:
    """Metrics side by side, one column per controller."""
    labels = [v.label for v, _ in results]
    width = max(len(name) for _, name, _ in TABLE_METRICS)
    colw = [max(10, len(label)) for label in labels]  # each column as wide as its own label
    lines = [" " * (width + 2) + "".join(f"{label:>{w + 2}}" for label, w in zip(labels, colw))]
    lines.append(f"  {'status':<{width}}" + "".join(f"{r['status']:>{w + 2}}" for (_, r), w in zip(results, colw)))
    for key, name, scale in TABLE_METRICS:
        lines.append(f"  {name:<{width}}" + "".join(f"{_fmt(r[key], scale):>{w + 2}}" for (_, r), w in zip(results, colw)))
    return "\n".join(lines)


def frequency_table(results: list[tuple[Variant, dict]]) -> str:
    """RMS Xs [mm] per controller (rows) and frequency (columns), RMS Xd for reference; '*' marks bump-stop hits."""
    labels = list(dict.fromkeys(v.label for v, _ in results))
    colw = 9
    width = max(14, *(len("RMS Xs " + label) for label in labels))  # whole labels: hybrid:1 and hybrid:2 must stay apart
    head = f"  {'rad/s':<{width}}" + "".join(f"{w:>{colw}g}" for w in FREQUENCIES_RAD_S)
    lines = [head]
    xd = {v.frequency: r["rms_xd_m"] for v, r in results if v.label == labels[0]}
    lines.append(f"  {'RMS Xd':<{width}}" + "".join(f"{xd[w] * 1e3:>{colw}.2f}" for w in FREQUENCIES_RAD_S))
    for label in labels:
        row = {v.frequency: r for v, r in results if v.label == label}
        cells = "".join(f"{row[w]['rms_xs_m'] * 1e3:>{colw - 1}.2f}{'*' if row[w]['bumpstop_hits'] else ' '}" for w in FREQUENCIES_RAD_S)
        lines.append(f"  {'RMS Xs ' + label:<{width}}" + cells)
    lines.append("  (mm; * = the run hit the bump stops)")
    return "\n".join(lines)


def _by_frequency(results: list[tuple[Variant, dict]], label: str) -> list[tuple[float, dict]]:
    """(excitation frequency [rad/s], metrics) of the variants of controller ``label``, by frequency."""
    pts = []
    for v, r in results:
        if v.label == label:
            if v.frequency is None:
                raise ValueError(f"variant {label}: no excitation frequency to plot against")
            pts.append((v.frequency, r))
    return sorted(pts, key=lambda p: p[0])


def plot_frequencies(results: list[tuple[Variant, dict]], path: Path) -> None:
    """RMS(Xs) vs excitation frequency per controller, RMS(Xd) dashed (thesis Fig. 7.23)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    labels = list(dict.fromkeys(v.label for v, _ in results))
    for label in labels:
        pts = _by_frequency(results, label)
        ws = [w for w, _ in pts]
        ax.plot(ws, [r["rms_xs_m"] * 1e3 for _, r in pts], marker="o", label=f"RMS Xs, {label}")
        hit = [(w, r["rms_xs_m"] * 1e3) for w, r in pts if r["bumpstop_hits"]]
        if hit:
            ax.scatter(*zip(*hit), marker="x", color="k", zorder=5)
    pts = _by_frequency(results, labels[0])
    ax.plot([w for w, _ in pts], [r["rms_xd_m"] * 1e3 for _, r in pts], "k--", label="RMS Xd (base)")
    ax.set_xlabel("excitation frequency [rad/s] (1 in sine)")
    ax.set_ylabel("RMS displacement [mm]")
    ax.set_title("Vibration isolation vs frequency (cf. thesis Fig. 7.23); x = bump-stop hits")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write(results: list[tuple[Variant, dict]], folder: Path) -> list[Path]:
    """compare.csv and compare.json (one row per variant) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = [{"controller": v.label, "frequency_rad_s": v.frequency, **r} for v, r in results]  # events: the terminal events' names
    csv_path, json_path = folder / "compare.csv", folder / "compare.json"
    with open(csv_path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows({**row, "events": ";".join(row["events"])} for row in rows)
    json_path.write_text(json.dumps(json_safe(rows), indent=2, default=str))  # NaN (a run stopped early) as null
    return [csv_path, json_path]
