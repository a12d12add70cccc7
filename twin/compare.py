"""Run one scenario under several controllers and compare their metrics.

``twin compare SCENARIO --controllers closed,fixed:7V,hybrid,skyhook`` runs the
scenario once per controller (in parallel processes) and prints one table of
metrics side by side. ``--frequencies`` instead runs 1-inch sines on the
scenario's rig — the thesis §7.3.1 set, 5, 8.5, 11, 14.1, 25 and 30 rad/s, or a
list of its own (:func:`parse_frequencies`: ``"5,11,2 Hz"``, bare numbers in
rad/s) — and draws RMS(Xs) against frequency per controller with RMS(Xd) for
reference, as the thesis's Fig. 7.23. Where a controller's isolation ratio
RMS(Xs)/RMS(Xd) crosses 1 between two neighbouring frequencies (the crossover,
where isolation starts), :func:`run` adds ``crossover_points`` evenly spaced
frequencies between them in a second round, for every controller
(:func:`crossover_frequencies`), so the plot resolves the crossing. With
``record`` each variant keeps its run folder (the files of ``twin run``) under
``OUT/runs/`` (:func:`record_folders`).

Controller specs: ``TYPE`` or ``TYPE:VALUE`` or ``TYPE:key=value+key=value``.
``VALUE`` is the voltage for ``fixed`` (``fixed:7V``), the mode for
``skyhook``/``groundhook`` (``skyhook:continuous``), the mapping for
``hybrid``/``hinf`` (``hybrid:1``) and the address for ``external``
(``external:tcp://127.0.0.1:5556``), the law for ``decentralized`` (``decentralized:skyhook``: every spring of a
network rig runs its own); ``key=value`` pairs set any key of the controller's ``[controller]`` table
(``hybrid:mapping=1+m=100``; ``+label=NAME`` names the variant in the table, the files and the pictures instead of
its spec: ``python:laws/my_long_law.py:Law+gain=2+label=mine``), a dotted key one inside a table of it (``decentralized:hybrid+law.mapping=1``,
``decentralized:fixed+springs.front_left.voltage=6``). On one scenario (not ``--frequencies``)
:func:`twin.compare_bars.plot_metrics` draws the main metrics side by side (``compare.png``). A plugin controller is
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
import io
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .control.specs import Controllers, controller_entries
from .scenario import LoadedScenario, ScenarioError, load_dict
from .scenario.metric_names import METRIC_NAMES
from .util.atomic import save_figure, write_text
from .util.json_values import json_safe

FREQUENCIES_RAD_S = (5.0, 8.5, 11.0, 14.1, 25.0, 30.0)  # thesis §7.3.1
MAX_FREQUENCIES = 60  # a longer --frequencies list is a typing error, not a study
CROSSOVER_POINTS = 3  # frequencies added between the two around each crossing of RMS Xs/Xd = 1 (twin compare's default)
SINE_AMPLITUDE = "1 in"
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


def from_current_directory(table: dict, cwd: Path) -> dict:
    """A ``python:`` table whose class is a relative file, with the file made absolute from ``cwd`` (the scenario's folder plays no part)."""
    from .control.plugins import is_file_spec, split_spec

    parts = split_spec(table["class"]) if table.get("type") == "python" else None
    if parts is None or not is_file_spec(parts[0]) or Path(parts[0]).is_absolute():
        return table
    return {**table, "class": f"{cwd / parts[0]}:{parts[1]}"}


@dataclass
class Variant:
    label: str  # controller spec as given (or the label of a controller object)
    frequency: float | None  # rad/s for --frequencies, else None
    loaded: LoadedScenario  # the scenario with this controller (and excitation), validated
    refined: bool = False  # a frequency added around a crossover (:func:`crossover_frequencies`)
    controller: Any = None  # a Controller / RigController instance or a zero-argument factory of one, run in this process


class Comparison(list):
    """What :func:`run` returns: a list of ``(Variant, row)`` pairs, by controller then frequency, and :meth:`table`."""

    def table(self):
        """The rows as a ``pyarrow.Table`` (``.to_pandas()`` with pandas installed): ``label``, ``frequency_rad_s``,
        ``status``, ``error``, then every metric; each field's SI unit in its metadata (``field.metadata[b"unit"]``)."""
        import pyarrow as pa

        from .scenario.metric_names import metric_unit

        columns = {
            "label": pa.array([v.label for v, _ in self], pa.string()),
            "frequency_rad_s": pa.array([v.frequency for v, _ in self], pa.float64()),
            "status": pa.array([str(r.get("status", "")) for _, r in self], pa.string()),
            "error": pa.array([str(r.get("error", "")) for _, r in self], pa.string()),
        }
        names = [n for n in METRIC_NAMES if any(n in r for _, r in self)]
        for name in names:
            columns[name] = pa.array([_number(r.get(name)) for _, r in self], pa.float64())
        units = {"frequency_rad_s": "rad/s"} | {name: metric_unit(name) for name in names}
        fields = [pa.field(name, array.type, metadata={"unit": units[name]} if name in units else None) for name, array in columns.items()]
        return pa.Table.from_arrays(list(columns.values()), schema=pa.schema(fields))


def _number(value: Any) -> float | None:
    try:
        return float(value) if value is not None else None
    except (TypeError, ValueError):
        return None


def parse_frequencies(text: str) -> tuple[float, ...]:
    """``"5, 8.5, 2 Hz"`` -> excitation frequencies [rad/s], sorted, each once; bare numbers are rad/s.

    Raises :class:`ScenarioError` (one line, naming ``--frequencies``) for an empty list, an item that is not a
    frequency, a value that is not finite and positive, or more than :data:`MAX_FREQUENCIES` items.
    """
    from .util.units import UnitError, to_si

    items = [item.strip() for item in text.split(",")]
    if not any(items) or not all(items):
        raise ScenarioError(f"--frequencies {text!r}: expected a comma-separated list of frequencies, e.g. 5,8.5,11 (rad/s) or '1 Hz,2 Hz'")
    if len(items) > MAX_FREQUENCIES:
        raise ScenarioError(f"--frequencies: expected at most {MAX_FREQUENCIES} frequencies, got {len(items)}")
    values = []
    for item in items:
        try:
            w = to_si(float(item), "rad/s") if _is_number(item) else to_si(item, "rad/s")
        except UnitError as err:
            raise ScenarioError(f"--frequencies {item!r}: {err}") from None
        if not w > 0:
            raise ScenarioError(f"--frequencies {item!r}: expected a frequency above 0, got {w:g} rad/s")
        values.append(w)
    return tuple(sorted(set(values)))


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def run_variant(loaded: LoadedScenario) -> dict:
    """Worker: run and measure one variant through the run API (returns plain data)."""
    return run_recorded((loaded, None))


def run_recorded(task: tuple[LoadedScenario, str | None]) -> dict:
    """Worker: run one variant through the run API, writing its run folder (with recordings) when a folder is given."""
    from .api import run_scenario

    loaded, folder = task
    return _row(run_scenario(loaded, progress=False, out=folder), folder)


def _row(run, folder: str | None) -> dict:
    """A variant's row: its metrics, status, terminal events, ``response`` (:func:`twin.files.report.response.response_of`)
    and, when recorded, ``run_folder``."""
    from .files.report.response import response_of

    scenario = run.loaded.scenario
    row = {**run.metrics, "status": run.status, "events": [e.name for e in run.events if e.terminal], "error": ""}
    row["response"] = response_of(run.channels, scenario.settle_time, getattr(scenario, "excitation", None))
    return {**row, "run_folder": folder} if folder is not None else row


def _frequency_list(frequencies: bool | Sequence[float]) -> tuple[float, ...]:
    """``True`` -> the §7.3.1 set; a sequence -> itself; ``False`` -> none (one run per controller on the scenario's excitation)."""
    if frequencies is True:
        return FREQUENCIES_RAD_S
    return tuple(frequencies) if frequencies else ()


def variants(loaded: LoadedScenario, controllers: Controllers, frequencies: bool | Sequence[float]) -> list[Variant]:
    """One variant per controller (and per frequency with ``frequencies``: True for the §7.3.1 set, or a list [rad/s]),
    each validated here before any runs, with the base scenario's calibration choice and folder (ride files). A
    controller object keeps the scenario's ``[controller]`` table (its rate) and runs in its place."""
    tables: list[tuple[str, float | None, dict[str, Any], Any]] = []
    base = dict(loaded.raw)
    ws = _frequency_list(frequencies)
    labels: list[str] = []
    for label, table, obj in controller_entries(controllers):
        if label in labels:
            raise ScenarioError(f"--controllers: two variants are labelled {label!r}: give each its own +label=...")
        labels.append(label)
        raw = {**base, "controller": from_current_directory(table, Path.cwd())} if table is not None else base
        if not ws:
            tables.append((label, None, raw, obj))
            continue
        ramp = 2.0
        for w in ws:
            sine = {"type": "sine", "amplitude": SINE_AMPLITUDE, "frequency": w, "ramp_time": ramp}
            tables.append((label, w, {**raw, "excitation": sine, "duration": max(20.0, loaded.scenario.duration), "settle_time": 5.0}, obj))
    return [
        Variant(
            label,
            w,
            load_dict(raw, calibration=loaded.calibration, source=f"{loaded.source} (controller {label})", folder=loaded.base_dir),
            controller=obj,
        )
        for label, w, raw, obj in tables
    ]


def run(
    loaded: Any,
    controllers: Controllers,
    frequencies: bool | Sequence[float] = False,
    workers: int | None = None,
    *,
    crossover_points: int = 0,
    record: Path | None = None,
    overrides: Any = (),
    calibration: Any = None,
) -> Comparison:
    """Run every variant on the batch runner (:func:`twin.batch.map_items`); results by controller, then frequency
    (a :class:`Comparison`: ``(Variant, row)`` pairs, ``.table()`` a ``pyarrow.Table`` with units).

    Parameters
    ----------
    loaded : the scenario: anything :func:`twin.load_scenario` takes (a path, TOML text, a dict, a LoadedScenario),
        with ``overrides`` and ``calibration`` as there
    controllers : :data:`Controllers`; specs and tables run on the workers, controller objects (instances, factories)
        in this process, one after another (a notebook's class need not be importable by a worker)
    frequencies : False: the scenario's own excitation; True: the §7.3.1 1 in sines; a list: 1 in sines at those [rad/s]
    crossover_points : with frequencies, this many more between the neighbours where a controller's isolation ratio crosses 1
        (:func:`crossover_frequencies`), run for every controller in a second round; 0: none
    record : a folder: each variant writes its run folder (and recordings) there (:func:`record_folders`); its path is the row's ``run_folder``

    A variant whose run raised is a row with ``status`` ``error`` and the message in ``error``; the others still finish.
    """
    from .api import load_scenario

    loaded = load_scenario(loaded, overrides, calibration=calibration)
    todo = variants(loaded, controllers, frequencies)
    results = _run_all(todo, workers, record)
    ws = _frequency_list(frequencies)
    extra = crossover_frequencies(results, crossover_points) if ws and crossover_points > 0 else ()
    if extra:
        more = [Variant(v.label, v.frequency, v.loaded, refined=True, controller=v.controller) for v in variants(loaded, controllers, extra)]
        results += _run_all(more, workers, record, taken={str(p) for _, r in results if (p := r.get("run_folder"))})
        order = {label: i for i, label in enumerate(dict.fromkeys(v.label for v in todo))}
        results.sort(key=lambda vr: (order.get(vr[0].label, len(order)), vr[0].frequency or 0.0))
    return Comparison(results)


def _run_all(todo: list[Variant], workers: int | None, record: Path | None, taken: set[str] | None = None) -> list[tuple[Variant, dict]]:
    from .batch import Failed, map_items

    folders: list[str | None] = [str(f) for f in record_folders(todo, record, taken)] if record is not None else [None] * len(todo)
    tasks = [(v.loaded, folder) for v, folder in zip(todo, folders)]
    on_workers = [i for i, v in enumerate(todo) if v.controller is None]
    results: list[Any] = [None] * len(todo)
    for i, outcome in zip(on_workers, map_items(run_recorded, [tasks[i] for i in on_workers], workers=workers, desc="compare")):
        results[i] = outcome
    for i, v in enumerate(todo):
        if v.controller is not None:
            results[i] = _run_object(v, folders[i])
    failed = {name: math.nan for name in METRIC_NAMES}
    return [(v, {**failed, "status": "error", "events": [], "error": r.error} if isinstance(r, Failed) else r) for v, r in zip(todo, results)]


def _run_object(variant: Variant, folder: str | None) -> Any:
    """One variant with a controller object, in this process: a fresh instance from a factory, a ScenarioError for an
    object the run cannot take (as ``run_scenario(controller=...)`` names it), any other failure a Failed row."""
    from .api import run_scenario
    from .batch import Failed
    from .control.base import Controller
    from .control.rig_controller import RigController

    obj = variant.controller
    try:
        instance = obj if isinstance(obj, (Controller, RigController)) else obj()
        run = run_scenario(variant.loaded, progress=False, out=folder, controller=instance)
    except ScenarioError:
        raise
    except Exception as err:  # noqa: BLE001 - the variant's failure is its row, as on a worker
        return Failed((variant.label, folder), f"{type(err).__name__}: {err}")
    return _row(run, folder)


def record_folders(todo: list[Variant], root: Path, taken: set[str] | None = None) -> list[Path]:
    """Run folder of each variant: ``root/<controller>`` or ``root/<controller>-<w>rad_s`` (safe names; ``-2`` ... for repeats)."""
    from .util.naming import safe_name

    seen = set(taken or ())
    out = []
    for v in todo:
        base = safe_name(v.label + (f"-{v.frequency:g}rad_s" if v.frequency is not None else ""))
        name, n = base, 1
        while str(root / name) in seen:
            n += 1
            name = f"{base}-{n}"
        seen.add(str(root / name))
        out.append(root / name)
    return out


def crossover_frequencies(results: list[tuple[Variant, dict]], points: int) -> tuple[float, ...]:
    """Frequencies [rad/s] to add: ``points`` evenly spaced (3 significant digits) between each two neighbouring frequencies of a
    controller where its isolation ratio RMS(Xs)/RMS(Xd) goes from one side of 1 to the other; not already run, sorted."""
    done = {v.frequency for v, _ in results}
    added: set[float] = set()
    for label in dict.fromkeys(v.label for v, _ in results):
        pts = _ratios(results, label)
        for (w1, q1), (w2, q2) in zip(pts, pts[1:]):
            if (q1 - 1.0) * (q2 - 1.0) < 0:
                added.update(float(f"{w1 + (w2 - w1) * k / (points + 1):.3g}") for k in range(1, points + 1))
    return tuple(sorted(added - done))


def _ratios(results: list[tuple[Variant, dict]], label: str) -> list[tuple[float, float]]:
    """(frequency [rad/s], finite isolation ratio) of controller ``label``'s variants, by frequency."""
    out = []
    for w, r in _by_frequency(results, label):
        q = r.get("isolation_ratio")
        if isinstance(q, (int, float)) and math.isfinite(q):
            out.append((w, float(q)))
    return out


def crossovers(results: list[tuple[Variant, dict]], label: str) -> list[float]:
    """Where controller ``label``'s isolation ratio crosses 1 [rad/s], linearly interpolated between neighbouring frequencies."""
    pts = _ratios(results, label)
    return [w1 + (w2 - w1) * (q1 - 1.0) / (q1 - q2) for (w1, q1), (w2, q2) in zip(pts, pts[1:]) if (q1 - 1.0) * (q2 - 1.0) < 0]


def _fmt(value, scale: float) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value * scale:.3g}"


def _table_rows(results: list[tuple[Variant, dict]]) -> list[tuple[str, str, float]]:
    """The table's rows: :data:`TABLE_METRICS` the results have, then (a network rig's) every other metric they have,
    labelled in display units from its name (:func:`twin.sweep.labels.metric_label`), its pressure extremes left out."""
    from .sweep.labels import metric_label

    present = [m for m in TABLE_METRICS if any(m[0] in r for _, r in results)]
    known = {m[0] for m in TABLE_METRICS} | {"status", "events", "error"}
    extra: dict[str, None] = {}
    for _, r in results:
        for key, value in r.items():
            if key not in known and isinstance(value, (int, float)) and not key.startswith(("p_min_", "p_max_")):
                extra[key] = None
    return present + [(key, metric_label(key).text, metric_label(key).per_si) for key in extra]


def table(results: list[tuple[Variant, dict]]) -> str:
    """Metrics side by side, one column per controller (a network rig's: :func:`_table_rows`)."""
    labels = [v.label for v, _ in results]
    rows = _table_rows(results)
    width = max(len(name) for _, name, _ in rows)
    colw = [max(10, len(label)) for label in labels]  # each column as wide as its own label
    lines = [" " * (width + 2) + "".join(f"{label:>{w + 2}}" for label, w in zip(labels, colw))]
    lines.append(f"  {'status':<{width}}" + "".join(f"{r['status']:>{w + 2}}" for (_, r), w in zip(results, colw)))
    for key, name, scale in rows:
        lines.append(f"  {name:<{width}}" + "".join(f"{_fmt(r.get(key), scale):>{w + 2}}" for (_, r), w in zip(results, colw)))
    return "\n".join(lines)


def frequency_table(results: list[tuple[Variant, dict]]) -> str:
    """RMS Xs [mm] per controller (rows) and frequency (columns), RMS Xd for reference; '*' marks bump-stop hits, '!' a stopped run;
    then where each controller's isolation ratio crosses 1."""
    labels = list(dict.fromkeys(v.label for v, _ in results))
    ws = sorted({v.frequency for v, _ in results if v.frequency is not None})
    colw = 9
    width = max(14, *(len("RMS Xs " + label) for label in labels))  # whole labels: hybrid:1 and hybrid:2 must stay apart
    head = f"  {'rad/s':<{width}}" + "".join(f"{w:>{colw}g}" for w in ws)
    lines = [head]
    xd = {v.frequency: r["rms_xd_m"] for v, r in results if v.label == labels[0]}
    lines.append(f"  {'RMS Xd':<{width}}" + "".join(f"{_fmt(xd.get(w), 1e3):>{colw}}" for w in ws))
    for label in labels:
        row = {v.frequency: r for v, r in results if v.label == label}
        cells = "".join(f"{_fmt(row[w]['rms_xs_m'], 1e3):>{colw - 1}}{_flag(row[w])}" if w in row else f"{'-':>{colw}}" for w in ws)
        lines.append(f"  {'RMS Xs ' + label:<{width}}" + cells)
    lines.append("  (mm; * = the run hit the bump stops, ! = it stopped early: interlock, diverged, error)")
    for label in labels:
        found = crossovers(results, label)
        where = ", ".join(f"{w:.3g}" for w in found) + " rad/s" if found else "none in the range"
        lines.append(f"  {label}: RMS Xs = RMS Xd (isolation starts or ends) at {where}")
    return "\n".join(lines)


def _flag(row: dict) -> str:
    if row.get("status") != "completed":
        return "!"
    return "*" if row.get("bumpstop_hits") else " "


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
    """RMS(Xs) vs excitation frequency per controller, RMS(Xd) dashed (thesis Fig. 7.23); bump-stop hits and stopped runs marked,
    the points added around a crossover smaller, each crossover (RMS Xs = RMS Xd) a diamond on the RMS Xd line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    labels = list(dict.fromkeys(v.label for v, _ in results))
    hits: list[tuple[float, float]] = []
    stopped: list[tuple[float, float]] = []
    ref = _by_frequency(results, labels[0])
    xd_w, xd_mm = [w for w, _ in ref], [r["rms_xd_m"] * 1e3 for _, r in ref]
    crossed = False
    for k, label in enumerate(labels):
        colour = f"C{k % 10}"
        pts = [(v.frequency, v.refined, r) for v, r in results if v.label == label and v.frequency is not None]
        pts.sort(key=lambda p: p[0])
        ws, xs = [w for w, _, _ in pts], [r["rms_xs_m"] * 1e3 for _, _, r in pts]
        ax.plot(ws, xs, "-", color=colour, label=f"RMS Xs, {label}")
        ax.plot([w for w, refined, _ in pts if not refined], [r["rms_xs_m"] * 1e3 for _, refined, r in pts if not refined], "o", color=colour)
        ax.plot(
            [w for w, refined, _ in pts if refined], [r["rms_xs_m"] * 1e3 for _, refined, r in pts if refined], "o", ms=4.5, mfc="white", color=colour
        )
        hits += [(w, r["rms_xs_m"] * 1e3) for w, _, r in pts if r.get("bumpstop_hits") and r.get("status") == "completed"]
        stopped += [(w, r["rms_xs_m"] * 1e3) for w, _, r in pts if r.get("status") != "completed"]
        for wc in crossovers(results, label):
            ax.plot([wc], [float(np.interp(wc, xd_w, xd_mm))], "D", ms=6, color=colour, mec="black", zorder=5)
            crossed = True
    ax.plot(xd_w, xd_mm, "k--", label="RMS Xd (base)")
    if any(v.refined for v, _ in results):
        ax.plot([], [], "o", ms=4.5, mfc="white", color="0.4", label="open: points added around the crossover")
    if crossed:
        ax.plot([], [], "D", ms=6, color="0.7", mec="black", label="crossover RMS Xs = RMS Xd (interpolated)")
    if hits:
        ax.scatter(
            [w for w, _ in hits], [x for _, x in hits], s=110, facecolors="none", edgecolors="black", lw=1.2, zorder=6, label="hit the bump stops"
        )
    if stopped:
        ax.scatter(
            [w for w, _ in stopped], [x for _, x in stopped], marker="x", s=60, color="red", zorder=6, label="stopped early (value at the stop)"
        )
    ax.set_xlabel("excitation frequency [rad/s] (1 in sines)")
    ax.set_ylabel("RMS displacement [mm]")
    ax.set_title("Vibration isolation against frequency (cf. thesis Fig. 7.23)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)


def write(results: list[tuple[Variant, dict]], folder: Path) -> list[Path]:
    """compare.csv and compare.json (one row per variant) into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    rows = [  # events: the terminal events' names
        {
            "controller": v.label,
            "frequency_rad_s": v.frequency,
            **({"added_near_crossover": v.refined} if v.frequency is not None else {}),
            **{k: value for k, value in r.items() if k != "response"},
        }
        for v, r in results
    ]
    csv_path, json_path = folder / "compare.csv", folder / "compare.json"
    text = io.StringIO(newline="")
    writer = csv.DictWriter(text, fieldnames=list(dict.fromkeys(k for row in rows for k in row)), restval="")
    writer.writeheader()
    writer.writerows({**row, "events": ";".join(row["events"])} for row in rows)
    write_text(csv_path, text.getvalue())
    write_text(json_path, json.dumps(json_safe(rows), indent=2, default=str))  # NaN (a run stopped early) as null
    return [csv_path, json_path]
