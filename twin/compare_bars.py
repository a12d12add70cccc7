"""``compare.png``: one scenario under several controllers, side by side.

Above, when the runs carry their :class:`~twin.files.report.response.Response` (``row["response"]``): the last
seconds of Xs, Xr and the carrier acceleration overlaid, one colour per controller, and |Xs/Xd| against frequency
for every controller (:mod:`twin.files.report.response_plots`: solid where coherent, points for a sine). Below, one
panel per metric, one bar per controller in the order given, its value written at the bar's end, in display units
(:func:`twin.sweep.labels.metric_label`). A network rig's panels are comfort first -- the body's heave acceleration
(RMS, ISO 2631-1 Wk-weighted RMS, VDV), its pitch and roll rates -- then the largest stroke; the single-spring rig's
are RMS Xs, the isolation ratio, RMS Xr, the largest stroke and the Wk-weighted acceleration. A controller whose run
hit the bump stops has its bar hatched and the count in its label; a run that stopped early (interlock, diverged,
controller error) is drawn grey and labelled with its status.
"""

from __future__ import annotations

import math
from pathlib import Path

from .files.report.response import Response
from .sweep.labels import metric_label
from .util.atomic import save_figure

NETWORK_METRICS = ("rms_as_m_s2", "rms_as_wk_m_s2", "vdv_m_s1_75", "rms_pitch_rate_rad_s", "rms_roll_rate_rad_s", "max_abs_xr_m")
SINGLE_METRICS = ("rms_xs_m", "isolation_ratio", "rms_xr_m", "max_abs_xr_m", "rms_as_wk_m_s2")
RESPONSE_HEIGHT = 6.0  # inches of the time and frequency block above the bars


def plot_metrics(rows: list[tuple[str, dict]], path: Path, title: str, stroke_m: float | None = None) -> bool:
    """Draw ``compare.png`` of ``rows`` (controller label, its row: metrics and, optionally, ``response``) into
    ``path`` (module docstring; ``stroke_m``: the bump stops on the stroke trace); False (nothing drawn) when no run
    has a finite value of any of its metrics."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = SINGLE_METRICS if any("isolation_ratio" in r for _, r in rows) else NETWORK_METRICS
    shown = [m for m in names if any(_finite(r.get(m)) for _, r in rows)]
    if not shown:
        return False
    responses = [(label, f"C{k % 10}", _response(r)) for k, (label, r) in enumerate(rows)]
    windows = [(label, colour, resp.window) for label, colour, resp in responses if resp is not None and resp.window is not None]
    curves = [(label, colour, resp.transmissibility) for label, colour, resp in responses if resp is not None and resp.transmissibility]
    columns = min(3, len(shown))
    lines = -(-len(shown) // columns)
    bars_height = 0.45 * len(rows) * lines + 1.6 * lines
    top = RESPONSE_HEIGHT if windows or curves else 0.0
    fig = Figure(figsize=(max(4.2 * columns, 12.6), bars_height + top + 0.6))
    FigureCanvasAgg(fig)
    outer = fig.add_gridspec(2 if top else 1, 1, height_ratios=[top, bars_height] if top else [1], hspace=0.3)
    if top:
        _draw_responses(fig, outer[0], windows, curves, stroke_m)
    grid = outer[-1].subgridspec(lines, columns, hspace=0.55, wspace=0.25)
    axes = [fig.add_subplot(grid[i // columns, i % columns]) for i in range(len(shown))]
    labels = [_label(label, r) for label, r in rows]
    for k, (ax, metric) in enumerate(zip(axes, shown, strict=True)):
        lab = metric_label(metric)
        values = [r.get(metric) for _, r in rows]
        heights = [float(v) * lab.per_si if _finite(v) else 0.0 for v in values]  # type: ignore[arg-type]
        colours = [f"C{j % 10}" if r.get("status") == "completed" else "0.7" for j, (_, r) in enumerate(rows)]
        bars = ax.barh(range(len(rows)), heights, color=colours)
        for bar, (_, r) in zip(bars, rows, strict=True):
            if r.get("bumpstop_hits"):
                bar.set_hatch("//")
        for y, (h, v) in enumerate(zip(heights, values, strict=True)):
            ax.text(h, y, f" {h:.3g}" if _finite(v) else " -", va="center", fontsize=8)
        ax.set_yticks(range(len(rows)), labels if k % columns == 0 else [""] * len(rows), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(lab.text, fontsize=9)
        ax.set_xlim(0, max(heights + [1e-12]) * 1.3)
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(title, fontsize=10, y=1 - 0.12 / fig.get_figheight())
    fig.subplots_adjust(left=0.09, right=0.98, top=1 - (1.25 if top else 0.6) / fig.get_figheight(), bottom=0.35 / fig.get_figheight())
    save_figure(fig, path, dpi=110)
    return True


def _response(row: dict) -> Response | None:
    value = row.get("response")
    if isinstance(value, Response):
        return value
    return Response.from_dict(value) if isinstance(value, dict) else None


def _draw_responses(fig, cell, windows, curves, stroke_m: float | None) -> None:
    """The time overlay (left, three panels) and the transmissibilities (right) in ``cell`` of ``fig``'s grid."""
    from .files.report.response_plots import draw_transmissibility, draw_window, method_note

    block = cell.subgridspec(3, 2, width_ratios=[1.7, 1.0], wspace=0.22, hspace=0.12)
    if windows:
        first = fig.add_subplot(block[0, 0])
        axes = [first, fig.add_subplot(block[1, 0], sharex=first), fig.add_subplot(block[2, 0], sharex=first)]
        draw_window(axes, windows, stroke_m)
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        axes[0].legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=6, frameon=False)
        if axes[1].get_legend_handles_labels()[0]:
            axes[1].legend(fontsize=7, loc="upper right")
    if curves:
        ax = fig.add_subplot(block[:, 1])
        draw_transmissibility(ax, curves)
        ax.set_title(f"transmissibility after the settle time\n({method_note([h for _, _, h in curves])})", fontsize=8)


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _label(label: str, metrics: dict) -> str:
    """The bar's label: the controller, with its bump-stop hits or the status of a run that stopped early."""
    if metrics.get("status") != "completed":
        return f"{label} ({metrics.get('status', 'failed')})"
    hits = metrics.get("bumpstop_hits")
    return f"{label} ({hits} hits)" if hits else label
