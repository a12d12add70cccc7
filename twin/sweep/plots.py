"""Sweep plots (PNG, matplotlib's Agg canvas; no global backend is changed).

* ``metrics_vs_<key>.png`` for every swept key: each metric against that key
  (one line per value of the other key when the sweep is a two-key grid);
  completed variants as dots, those that hit the bump stops as triangles,
  stopped ones (interlock, diverged) as red crosses at the value they reached
  before the stop. The timing metrics (wall time, real-time factor, simulated
  time, an external controller's latencies) are left out unless asked for
  (``timing``: the sweep file's ``plot_timing``, ``twin sweep --plot-timing``);
  a panel whose values are all equal says "constant" and gets a small margin
  around the value instead of a scale blown up from rounding noise;
* ``heatmap.png`` for a grid over exactly two keys: isolation ratio, peak
  stroke, RMS carrier motion and bump-stop hits over the grid, with stopped
  cells greyed and named; a panel with one value in every cell says so in its
  title and has no colour bar;
* ``pareto.png``: isolation ratio against peak stroke used, and
  ``comfort_vs_stroke.png``: ride comfort (ISO 2631-1 Wk-weighted RMS carrier
  acceleration) against peak stroke used. Both draw every variant with
  metrics, mark those that hit the stops (triangles) or stopped on an
  interlock or diverged (red crosses), and keep them off the Pareto front
  (:func:`twin.sweep.pareto.clear_front`).

Stroke axes (peak stroke, stroke needed) show the bump stops at the rig's
``rig.spring.stroke`` when the data reach 30 % of it (else the legend says
"off scale"), as the run plots do. Axes are labelled in words and units
(:mod:`.labels`): parameters in the unit the sweep file wrote them in, else
the usual unit of the key; metrics in mm, kPa, V, s and m/s².

A variant with no value to draw (invalid: no resolved parameters; error,
crashed, pending: no metrics; a metric that is NaN, e.g. the isolation ratio
of a run stopped before its settle time) is left out of a plot, never the
plot: each figure counts what it leaves out, by status, and
:func:`plot_all` logs one line with the count (or, when no variant has
anything to draw, why there are no plots).
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from ..scenario.metric_names import METRIC_NAMES, TIMING_METRICS
from ..util.atomic import save_figure
from ..util.units import INCH
from .labels import STROKE_METRICS, metric_label, parameter_label
from .pareto import STOPPED, clear_front, clear_of_stops, hit_stops

MEASURED = ("completed", *STOPPED)  # the statuses whose rows carry metrics
GROUP_COLOURS = tuple(f"C{i}" for i in range(10) if i != 3)  # the default cycle without its red: red marks the stopped variants
HEATMAP_METRICS = ("rms_as_wk_m_s2", "vdv_m_s1_75", "isolation_ratio", "max_abs_xr_m", "rms_xs_m", "bumpstop_hits")
"""The heat map's panels, comfort first (ISO 2631-1 Wk-weighted RMS and VDV of the carrier acceleration)."""
COMFORT_FIRST = ("rms_as_wk_m_s2", "vdv_m_s1_75", "rms_as_m_s2")
"""The metrics ``metrics_vs_*`` draws first: ride comfort (ISO 2631-1), then the carrier's plain RMS acceleration."""
MIN_RELATIVE_SPAN = 10.0
"""Per cent: a heat map's colour scale spans at least this much above its lowest value."""
CONSTANT_SPREAD = 1e-3
"""Values whose spread is at most this fraction of their magnitude are one value (:func:`is_constant`): rounding,
a shaker's micrometre of tracking noise, not a result."""
RUN_TIMING = ("sim_time_s", "wall_time_s", "realtime_factor")
"""How long the runs took, not what the rig did: off the metric plots unless asked for (with :data:`TIMING_METRICS`)."""
STOPS_SHOWN = 0.3  # the stop line is drawn when the data reach this fraction of the stroke (else it would squash them), as in the run plots
STOPPED_LABEL = "stopped: interlock, diverged"
HIT_LABEL = "hit the bump stops"


def metric_axis(name: str) -> tuple[str, float]:
    """Axis label (words and unit) and factor from SI for a metric."""
    label = metric_label(name)
    return label.text, label.per_si


def stop_text(stroke_m: float) -> str:
    """``bump stops 50.8 mm (2 in)``."""
    return f"bump stops {stroke_m * 1e3:.1f} mm ({stroke_m / INCH:.3g} in)"


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _placed(row: dict, dims: list[str]) -> bool:
    """Whether the row has a value for every swept key (an invalid variant has none)."""
    return all(row.get(d) is not None for d in dims)


def _partition(rows: list[dict], keep: Callable[[dict], bool]) -> tuple[list[dict], Counter]:
    """The rows ``keep`` accepts, and the others counted by status."""
    shown: list[dict] = []
    left: Counter[str] = Counter()
    for r in rows:
        if keep(r):
            shown.append(r)
        else:
            status = r.get("status") or "no status"
            left["completed without a value" if status == "completed" else status] += 1
    return shown, left


def tally(left: Counter) -> str:
    """``2 invalid, 1 error``: a count of left-out variants by status ('' for none)."""
    return ", ".join(f"{n} {status}" for status, n in sorted(left.items()))


def _safe(key: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", key)


def _figure(w: float, h: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return save_figure(fig, path)


class _Axis:
    """How one swept key maps to a plot axis: numeric (in its display unit, :mod:`.labels`) or categorical."""

    def __init__(self, key: str, rows: list[dict], units: dict[str, tuple[str, float]]) -> None:
        self.key = key
        values = [r.get(key) for r in rows]
        self.numeric = all(_num(v) for v in values if v is not None) and any(v is not None for v in values)
        label = parameter_label(key, units.get(key))
        self.factor = label.per_si if self.numeric else 1.0
        self.label = label.text if self.numeric else label.words
        self.categories = list(dict.fromkeys(str(v) for v in values if v is not None))

    def x(self, value: Any) -> float | None:
        """Axis coordinate of ``value``; None for a missing value."""
        return None if value is None else self.position(value)

    def position(self, value: Any) -> float:
        """Axis coordinate of a value that is not None."""
        if self.numeric:
            return float(value) * self.factor
        return float(self.categories.index(str(value)))

    def text(self, value: Any) -> str:
        return f"{float(value) * self.factor:.4g}" if self.numeric else str(value)

    def dress(self, ax, which: str = "x") -> None:
        if not self.numeric:
            ticks = range(len(self.categories))
            if which == "x":
                ax.set_xticks(list(ticks), self.categories, rotation=20, ha="right", fontsize=7)
            else:
                ax.set_yticks(list(ticks), self.categories, fontsize=7)


def plotted_metrics(rows: list[dict], timing: bool = False, metrics: Sequence[str] = METRIC_NAMES) -> list[str]:
    """The metrics ``metrics_vs_*`` draws of ``metrics`` (a network rig's own, its chambers' pressure extremes left out):
    all but the timing ones (:data:`RUN_TIMING`, :data:`TIMING_METRICS`) unless ``timing``, and of those only the ones
    some variant has (an external controller's)."""
    metrics = [m for m in metrics if not (m.startswith(("p_min_", "p_max_")) and m.endswith("_pa"))]
    if not timing:
        return [m for m in metrics if m not in RUN_TIMING and m not in TIMING_METRICS]
    return [m for m in metrics if m not in TIMING_METRICS or any(_num(r.get(m)) for r in rows)]


def is_constant(values: list[float]) -> bool:
    """Whether ``values`` (at least two) differ by no more than :data:`CONSTANT_SPREAD` of their magnitude (all equal
    for zeros and counts)."""
    if len(values) < 2:
        return False
    low, high = min(values), max(values)
    return high - low <= CONSTANT_SPREAD * max(abs(low), abs(high))


def constant_limits(values: list[float]) -> tuple[float, float] | None:
    """Axis limits for values that are all equal (to rounding, 1e-9 relative): the value +-5 % (+-1 for zero); None otherwise."""
    if not values:
        return None
    low, high = min(values), max(values)
    size = max(abs(low), abs(high))
    if high - low > 1e-9 * size:
        return None
    centre = (low + high) / 2
    margin = 0.05 * abs(centre) if centre else 1.0
    return centre - margin, centre + margin


def _stop_line(ax, stroke_m: float | None, peak_mm: float, vertical: bool = False) -> None:
    """The bump stops on a stroke axis [mm] when the data reach :data:`STOPS_SHOWN` of them; else a legend entry saying off scale."""
    if not stroke_m:
        return
    at = stroke_m * 1e3
    if peak_mm >= STOPS_SHOWN * at:
        (ax.axvline if vertical else ax.axhline)(at, color="red", ls="--", lw=1.0, zorder=1, label=stop_text(stroke_m))
        lim = ax.get_xlim() if vertical else ax.get_ylim()
        (ax.set_xlim if vertical else ax.set_ylim)(lim[0], max(lim[1], at * 1.04))
    else:
        ax.plot([], [], color="red", ls="--", lw=1.0, label=stop_text(stroke_m) + ": off scale")


def metrics_vs(
    folder: Path,
    key: str,
    dims: list[str],
    rows: list[dict],
    units,
    stroke_m: float | None = None,
    timing: bool = False,
    metrics: Sequence[str] = METRIC_NAMES,
    title: str = "",
) -> Path:
    """Every metric against ``key``: the variants with metrics (completed or stopped); the others counted in the title.
    A metric with one value in every completed variant (:func:`is_constant`) gets no panel: the title lists it."""
    axis = _Axis(key, [r for r in rows if _placed(r, dims)], units)  # a failed variant keeps its place on the axis, empty
    rows, left = _partition(rows, lambda r: r.get("status") in MEASURED and _placed(r, dims))
    others = [d for d in dims if d != key]
    group_key = None
    if len(others) == 1:
        distinct = list(dict.fromkeys(str(r.get(others[0])) for r in rows))
        if len(distinct) <= 10:
            group_key = others[0]
    group_axis = _Axis(group_key, rows, units) if group_key else None
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(group_axis.text(r.get(group_key)) if group_axis else "", []).append(r)
    cols = 4
    shown = plotted_metrics(rows, timing, metrics)
    done = [r for r in rows if r.get("status") == "completed"]
    constant = [m for m in shown if is_constant([r[m] for r in done if _num(r.get(m))])]
    shown = [m for m in shown if m not in constant] or shown
    constant = [m for m in constant if m not in shown]
    shown = [m for m in COMFORT_FIRST if m in shown] + [m for m in shown if m not in COMFORT_FIRST]
    nrows = math.ceil(len(shown) / cols)
    fig = _figure(4.2 * cols, 3.0 * nrows + 0.7)
    n_hit = sum(1 for r in rows if hit_stops(r))
    for k, metric in enumerate(shown):
        ax = fig.add_subplot(nrows, cols, k + 1)
        ylabel, scale = metric_axis(metric)
        drawn: list[float] = []
        for g, (name, members) in enumerate(groups.items()):
            colour = GROUP_COLOURS[g % len(GROUP_COLOURS)]
            ok = sorted(
                (
                    (at, r[metric] * scale, hit_stops(r))
                    for r in members
                    if r.get("status") == "completed" and (at := axis.x(r.get(key))) is not None and _num(r.get(metric))
                ),
                key=lambda p: p[0],
            )
            label = f"{group_axis.label} = {name}" if group_axis else None
            connect = axis.numeric and (group_axis is not None or len(others) == 0)  # no lines between categories
            if ok:
                if connect:
                    ax.plot([p[0] for p in ok], [p[1] for p in ok], "-", lw=1.0, color=colour)
                clear = [p for p in ok if not p[2]]
                ax.plot([p[0] for p in clear], [p[1] for p in clear], "o", ms=3.5, color=colour)
                ax.plot([], [], "o-" if connect else "o", ms=3.5, lw=1.0, color=colour, label=label)
                hit = [p for p in ok if p[2]]
                if hit:
                    ax.plot([p[0] for p in hit], [p[1] for p in hit], "^", ms=6, color=colour, mec="black", mew=0.6)
            stopped = [
                (at, r[metric] * scale)
                for r in members
                if r.get("status") in STOPPED and (at := axis.x(r.get(key))) is not None and _num(r.get(metric))
            ]
            if stopped:
                ax.plot([p[0] for p in stopped], [p[1] for p in stopped], "x", ms=6, mew=1.5, color="red")
            drawn += [p[1] for p in ok] + [p[1] for p in stopped]
        missing = sum(1 for r in rows if not _num(r.get(metric)))
        panel = ylabel + (f"  ({missing} without a value)" if missing else "")
        ax.ticklabel_format(axis="y", useOffset=False)
        flat = constant_limits(drawn)
        if flat is not None:
            ax.set_ylim(*flat)
            panel += f"  — constant {drawn[0]:.4g}"
        if metric in STROKE_METRICS and drawn:
            _stop_line(ax, stroke_m, max(drawn))
        ax.set_title(panel, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        axis.dress(ax)
        if k >= len(shown) - cols:
            ax.set_xlabel(axis.label, fontsize=8)
    handles, labels = [], []
    for ax in fig.axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if n_hit:  # one entry for the triangles, whatever their group colour
        (h,) = fig.axes[0].plot([], [], "^", ms=6, color="0.6", mec="black", mew=0.6)
        handles.append(h)
        labels.append(f"{HIT_LABEL} (completed; {n_hit})")
    n_stopped = sum(1 for r in rows if r.get("status") in STOPPED)
    if n_stopped:
        (h,) = fig.axes[0].plot([], [], "x", ms=6, mew=1.5, color="red")
        handles.append(h)
        labels.append(f"{STOPPED_LABEL} ({n_stopped}; value at the stop)")
    if handles:
        below = 1 - (0.1 + 0.2 * (2 if constant else 1)) / fig.get_figheight()  # under the title's lines
        fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, below), ncol=min(len(labels), 5), fontsize=8, frameon=False)
    note = f"; not shown (no metrics): {tally(left)}" if left else ""
    heading = [f"{title + ': ' if title else ''}metrics against {axis.label}{note}"]
    if constant:
        heading.append("the same in every variant: " + "; ".join(f"{metric_label(m).words} {constant_value(done, m)}" for m in constant))
    fig.suptitle("\n".join(heading), y=0.997, fontsize=10)
    legend_rows = math.ceil(len(handles) / 5) if handles else 0
    top = 1 - (0.45 + 0.2 * len(heading) + 0.18 * legend_rows) / fig.get_figheight()
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.06, top=top, wspace=0.22, hspace=0.42)  # tight_layout costs ~1 s here
    return _save(fig, folder / f"metrics_vs_{_safe(key)}.png")


def _relative(finite, grid):
    """The colour values of a heat map panel: per cent above the panel's lowest value when that is above zero (the
    scale spans at least :data:`MIN_RELATIVE_SPAN`), else the values themselves; and the colour limits."""
    import numpy as np

    low = float(finite.min())
    if low > 0:
        rel = (grid / low - 1.0) * 100.0
        return rel, (0.0, max(float(np.nanmax(rel)), MIN_RELATIVE_SPAN)), True
    return grid, (low, float(finite.max())), False


def heatmap(
    folder: Path, dims: list[str], rows: list[dict], units, title: str = "", stroke_m: float | None = None, metrics: Sequence[str] = HEATMAP_METRICS
) -> Path:
    """Key metrics over a two-key grid (rows: the first key, columns: the second), comfort first.

    Each panel's colour is the per cent above its lowest (best) variant on a scale of at least
    :data:`MIN_RELATIVE_SPAN`, so that a 3 % spread does not look like a 300 % one; the cells give the values, the
    colour bar the absolute range. A metric with one value in every variant (:func:`is_constant`) gets no panel and is
    listed in the title. A variant without metrics is a grey cell named by its status; one without values of the keys
    (invalid) has no cell and is counted in the title.
    """
    import numpy as np
    from matplotlib.patches import Rectangle

    rows, left = _partition(rows, lambda r: _placed(r, dims))
    ya, xa = _Axis(dims[0], rows, units), _Axis(dims[1], rows, units)
    yv = sorted({r.get(dims[0]) for r in rows if r.get(dims[0]) is not None}, key=ya.position)
    xv = sorted({r.get(dims[1]) for r in rows if r.get(dims[1]) is not None}, key=xa.position)
    done = [r for r in rows if r.get("status") == "completed"]
    present = [m for m in metrics if any(_num(r.get(m)) for r in done)]
    constant = [m for m in present if is_constant([r[m] for r in done if _num(r.get(m))])]
    shown = [m for m in present if m not in constant] or present
    columns = 2 if len(shown) <= 4 else 3
    lines = -(-len(shown) // columns)
    fig = _figure(6.4 * columns, 4.6 * lines + 0.8)
    for k, metric in enumerate(shown):
        ax = fig.add_subplot(lines, columns, k + 1)
        label, scale = metric_axis(metric)
        grid = np.full((len(yv), len(xv)), np.nan)
        status = [["" for _ in xv] for _ in yv]
        on_stops = np.zeros((len(yv), len(xv)), dtype=bool)
        for r in rows:
            if r.get(dims[0]) not in yv or r.get(dims[1]) not in xv:
                continue
            i, j = yv.index(r.get(dims[0])), xv.index(r.get(dims[1]))
            status[i][j] = r.get("status", "")
            on_stops[i, j] = hit_stops(r)
            if r.get("status") == "completed" and _num(r.get(metric)):
                grid[i, j] = r[metric] * scale
        ax.set_facecolor("0.85")
        finite = grid[np.isfinite(grid)]
        colours, limits, relative = _relative(finite, grid) if finite.size else (grid, (0.0, 1.0), False)
        im = ax.imshow(colours, origin="lower", aspect="auto", cmap="viridis", vmin=limits[0], vmax=limits[1])
        unit = metric_label(metric).unit
        span = f"{finite.min():.3g}-{finite.max():.3g}{' ' + unit if unit else ''}" if finite.size else ""
        bar = fig.colorbar(im, ax=ax, shrink=0.9)
        bar.set_label(f"% above the lowest ({span})" if relative else f"{label}", fontsize=8)
        bar.ax.tick_params(labelsize=7)
        if metric in STROKE_METRICS and stroke_m and finite.size:
            at = stroke_m * 1e3
            level = (at / finite.min() - 1) * 100 if relative else at
            if limits[0] <= level <= limits[1]:
                bar.ax.axhline(level, color="red", lw=2)
            label += f"  ({stop_text(stroke_m)}{'' if limits[0] <= level <= limits[1] else ': beyond the scale'})"
        for i in range(len(yv)):
            for j in range(len(xv)):
                if status[i][j] == "completed" and np.isfinite(grid[i, j]):
                    dark = (colours[i, j] - limits[0]) < 0.5 * (limits[1] - limits[0])
                    text, color = f"{grid[i, j]:.3g}", ("white" if dark else "black")
                    if on_stops[i, j]:
                        text += "\nhit the stops"
                        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="orange", lw=2.5))
                else:
                    text, color = status[i][j] or "-", "black"
                ax.text(j, i, text, ha="center", va="center", fontsize=7 if len(xv) <= 8 else 5, color=color)
        ax.set_xticks(range(len(xv)), [xa.text(v) for v in xv], fontsize=7, rotation=0 if xa.numeric else 20)
        ax.set_yticks(range(len(yv)), [ya.text(v) for v in yv], fontsize=7)
        ax.set_xlabel(xa.label, fontsize=8)
        ax.set_ylabel(ya.label, fontsize=8)
        ax.set_title(label, fontsize=10)
    stopped = sum(1 for r in rows if r.get("status") != "completed")
    note = f"grey: {stopped} variant{'s' if stopped != 1 else ''} stopped or failed, named in the cell" if stopped else ""
    hits = sum(1 for r in rows if hit_stops(r))
    note += ("; " if note else "") + f"orange frame: {hits} hit the bump stops" if hits else ""
    note += ("; " if note else "") + f"no cell: {tally(left)}" if left else ""
    flat = "; ".join(f"{metric_label(m).words} {constant_value(done, m)}" for m in constant if m not in shown)
    lines_of_title = [title or "sweep heat map", *([f"the same in every variant: {flat}"] if flat else []), *([note] if note else [])]
    fig.suptitle("\n".join(lines_of_title), fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.16 * len(lines_of_title) / fig.get_figheight()))
    return _save(fig, folder / "heatmap.png")


def constant_value(rows: list[dict], metric: str) -> str:
    """``0`` or ``2.78 mm``: the one value of ``metric`` in ``rows``, in its display unit."""
    lab = metric_label(metric)
    value = next(r[metric] for r in rows if _num(r.get(metric))) * lab.per_si
    return f"{value:.4g}" + (f" {lab.unit}" if lab.unit else "")


COMFORT = "rms_as_wk_m_s2"
STROKE = "max_abs_xr_m"
ISOLATION = "isolation_ratio"


def _comfort_point(r: dict) -> bool:
    return _num(r.get(COMFORT)) and _num(r.get(STROKE))


def comfort_front(rows: list[dict]) -> list[dict]:
    """The rows on the comfort-versus-stroke Pareto front (both minimized): completed, no bump-stop hit, both values finite."""
    return clear_front(rows, STROKE, COMFORT)


def isolation_front(rows: list[dict]) -> list[dict]:
    """The rows on the isolation-versus-stroke Pareto front (both minimized): completed, no bump-stop hit, both values finite."""
    return clear_front(rows, STROKE, ISOLATION)


def _front_plot(folder: Path, name: str, metric: str, dims: list[str], rows: list[dict], units, stroke_m: float | None, title: str) -> Path:
    """``metric`` against peak stroke used: every variant with both values, marked by how it ended; the front among those clear of the stops."""
    fig = _figure(8.0, 6.0)
    ax = fig.add_subplot(1, 1, 1)
    shown, left = _partition(rows, lambda r: r.get("status") in MEASURED and _placed(r, dims) and _num(r.get(metric)) and _num(r.get(STROKE)))
    clear = [r for r in shown if clear_of_stops(r)]
    hit = [r for r in shown if r.get("status") == "completed" and not clear_of_stops(r)]
    stopped = [r for r in shown if r.get("status") in STOPPED]
    front = sorted(clear_front(shown, STROKE, metric), key=lambda r: r[STROKE])

    def xy(group: list[dict]) -> tuple[list[float], list[float]]:
        return [r[STROKE] * 1e3 for r in group], [r[metric] for r in group]

    colour_key = next(
        (d for d in dims if _Axis(d, clear, units).numeric and len({r.get(d) for r in clear}) > 1), None
    )  # a colour scale needs 2 values
    if clear and colour_key:
        cax = _Axis(colour_key, clear, units)
        sc = ax.scatter(
            *xy(clear),
            c=[cax.x(r.get(colour_key)) for r in clear],
            cmap="viridis",
            s=28,
            zorder=2,
            label=f"completed inside the stops ({len(clear)})",
        )
        fig.colorbar(sc, ax=ax).set_label(cax.label, fontsize=8)
    elif clear:
        ax.scatter(*xy(clear), s=28, color="C0", zorder=2, label=f"completed inside the stops ({len(clear)})")
    if hit:
        ax.scatter(
            *xy(hit),
            s=46,
            marker="^",
            color="orange",
            edgecolors="black",
            linewidths=0.6,
            zorder=2,
            label=f"{HIT_LABEL} ({len(hit)}; not on the front)",
        )
    if stopped:
        ax.scatter(
            *xy(stopped), s=50, marker="x", color="red", zorder=2, label=f"{STOPPED_LABEL} ({len(stopped)}; value at the stop, not on the front)"
        )
    if front:
        ax.plot(*xy(front), "-", color="darkred", lw=1.2, zorder=1)
        ax.scatter(
            *xy(front), s=90, facecolors="none", edgecolors="darkred", lw=1.5, zorder=3, label=f"Pareto front ({len(front)}, clear of the stops)"
        )
        axes = [_Axis(d, shown, units) for d in dims]
        xs, ys = xy(shown)
        span_x, span_y = (max(xs) - min(xs)) or 1.0, (max(ys) - min(ys)) or 1.0
        placed: list[tuple[float, float]] = []
        ends = {id(front[0]), id(front[-1])}
        for r in front:  # label the ends of the front and any point not crowded by a labelled one
            x, y = r[STROKE] * 1e3, r[metric]
            crowded = any(abs(x - px) / span_x < 0.08 and abs(y - py) / span_y < 0.05 for px, py in placed)
            if (crowded and id(r) not in ends) or len(placed) >= 12:
                continue
            placed.append((x, y))
            ax.annotate(
                ", ".join(a.text(r.get(a.key)) for a in axes),
                (x, y),
                fontsize=7,
                xytext=(6, 6 + 9 * (len(placed) % 2)),
                textcoords="offset points",
                color="darkred",
                arrowprops={"arrowstyle": "-", "color": "darkred", "lw": 0.5},
            )
    if shown:
        _stop_line(ax, stroke_m, max(xy(shown)[0]), vertical=True)
    if metric == ISOLATION:
        ylim = ax.get_ylim()
        if ylim[0] * 0.8 <= 1.0 <= ylim[1] * 1.25:
            ax.axhline(1.0, color="0.6", ls=":", lw=1, label="isolation ratio 1 (no isolation)")
            ax.set_ylim(min(ylim[0], 0.97), max(ylim[1], 1.03))
    ax.set_xlabel(metric_label(STROKE).text)
    ax.set_ylabel(metric_label(metric).text + (" (ISO 2631-1)" if metric == COMFORT else ""))
    ax.set_title(
        title
        + f"\n{len(shown)} variant{'s' if len(shown) != 1 else ''} shown"
        + (f"; not shown: {tally(left)}" if left else "")
        + (f"\nfront labels: {', '.join(_Axis(d, shown, units).label for d in dims)}" if dims and front else ""),
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _save(fig, folder / name)


def pareto(folder: Path, dims: list[str], rows: list[dict], units, stroke_m: float | None = None, title: str = "") -> Path:
    """Isolation ratio against peak stroke used; the Pareto front among the variants clear of the stops (:func:`isolation_front`)."""
    return _front_plot(folder, "pareto.png", ISOLATION, dims, rows, units, stroke_m, title or "isolation versus stroke use")


def comfort_vs_stroke(folder: Path, dims: list[str], rows: list[dict], units, stroke_m: float | None = None, title: str = "") -> Path:
    """Wk-weighted RMS carrier acceleration against peak stroke used; the front among the variants clear of the stops (:func:`comfort_front`)."""
    return _front_plot(folder, "comfort_vs_stroke.png", COMFORT, dims, rows, units, stroke_m, title or "ride comfort versus stroke use")


def plot_all(
    folder: Path,
    spec,
    dims: list[str],
    rows: list[dict],
    units,
    stroke_m: float | None = None,
    log: Callable[[str], None] | None = None,
    timing: bool = False,
    metrics: Sequence[str] = METRIC_NAMES,
    words: str = "",
) -> list[Path]:
    """Every plot the sweep calls for; returns the paths written (``metrics``: the table's, a network rig's own;
    ``words``: the excitation and controller the variants share, :func:`.labels.scenario_words`, in every title).

    ``stroke_m``: the rig's stroke to the bump stops (drawn on the stroke axes; None when the variants differ in it).
    ``log`` gets one line when variants are left out (how many, by status) or when nothing can be plotted (why).
    ``timing``: also draw the timing metrics in ``metrics_vs_*`` (:func:`plotted_metrics`).
    """
    say = log or (lambda _msg: None)
    drawable, left = _partition(rows, lambda r: r.get("status") in MEASURED and _placed(r, dims) and any(_num(r.get(m)) for m in metrics))
    if not drawable:
        say(f"plots: none written, no variant has metrics to plot ({tally(left) or 'no variants'})")
        return []
    if left:
        say(f"plots: {sum(left.values())} of {len(rows)} variants not shown, having no metrics ({tally(left)}; see results.csv)")
    name = f"{spec.name} ({words})" if words else spec.name
    paths = [metrics_vs(folder, key, dims, rows, units, stroke_m=stroke_m, timing=timing, metrics=metrics, title=name) for key in dims]
    varying = [d for d in dims if len({str(r.get(d)) for r in rows if _placed(r, dims)}) > 1]
    if spec.mode == "grid" and len(varying) == 2:
        paths.append(heatmap(folder, varying, rows, units, title=f"{spec.name}: {words}" if words else spec.name, stroke_m=stroke_m))
    paths.append(
        pareto(folder, dims, rows, units, stroke_m=stroke_m, title=f"{spec.name}: isolation versus stroke use" + (f"\n{words}" if words else ""))
    )
    if any(_comfort_point(r) for r in drawable):
        title = f"{spec.name}: ride comfort versus stroke use" + (f"\n{words}" if words else "")
        paths.append(comfort_vs_stroke(folder, dims, rows, units, stroke_m=stroke_m, title=title))
    return paths
