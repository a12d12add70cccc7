"""``compare.png``: the main metrics of one scenario under several controllers, side by side.

One panel per metric, one bar per controller in the order given, its value written at the bar's end, in display
units (:func:`twin.sweep.labels.metric_label`). A network rig's panels are comfort first -- the body's heave
acceleration (RMS, ISO 2631-1 Wk-weighted RMS, VDV), its pitch and roll rates -- then the largest stroke; the
single-spring rig's are RMS Xs, the isolation ratio, RMS Xr, the largest stroke and the Wk-weighted acceleration.
A controller whose run hit the bump stops has its bar hatched and the count in its label; a run that stopped early
(interlock, diverged, controller error) is drawn grey and labelled with its status.
"""

from __future__ import annotations

import math
from pathlib import Path

from .sweep.labels import metric_label
from .util.atomic import save_figure

NETWORK_METRICS = ("rms_as_m_s2", "rms_as_wk_m_s2", "vdv_m_s1_75", "rms_pitch_rate_rad_s", "rms_roll_rate_rad_s", "max_abs_xr_m")
SINGLE_METRICS = ("rms_xs_m", "isolation_ratio", "rms_xr_m", "max_abs_xr_m", "rms_as_wk_m_s2")


def plot_metrics(rows: list[tuple[str, dict]], path: Path, title: str) -> bool:
    """Draw ``compare.png`` of ``rows`` (controller label, its metrics) into ``path`` (module docstring); False (nothing
    drawn) when no run has a finite value of any of its metrics."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = SINGLE_METRICS if any("isolation_ratio" in r for _, r in rows) else NETWORK_METRICS
    shown = [m for m in names if any(_finite(r.get(m)) for _, r in rows)]
    if not shown:
        return False
    columns = min(3, len(shown))
    lines = -(-len(shown) // columns)
    fig, axes = plt.subplots(lines, columns, figsize=(4.2 * columns, 0.45 * len(rows) * lines + 1.6 * lines), squeeze=False)
    labels = [_label(label, r) for label, r in rows]
    for ax, metric in zip(axes.flat, shown, strict=False):
        lab = metric_label(metric)
        values = [r.get(metric) for _, r in rows]
        heights = [float(v) * lab.per_si if _finite(v) else 0.0 for v in values]  # type: ignore[arg-type]
        colours = [f"C{k % 10}" if r.get("status") == "completed" else "0.7" for k, (_, r) in enumerate(rows)]
        bars = ax.barh(range(len(rows)), heights, color=colours)
        for bar, (_, r) in zip(bars, rows, strict=True):
            if r.get("bumpstop_hits"):
                bar.set_hatch("//")
        for y, (h, v) in enumerate(zip(heights, values, strict=True)):
            ax.text(h, y, f" {h:.3g}" if _finite(v) else " -", va="center", fontsize=8)
        ax.set_yticks(range(len(rows)), labels if ax in axes[:, 0] else [""] * len(rows), fontsize=8)
        ax.invert_yaxis()
        ax.set_title(lab.text, fontsize=9)
        ax.set_xlim(0, max(heights + [1e-12]) * 1.3)
        ax.grid(axis="x", alpha=0.3)
    for ax in list(axes.flat)[len(shown) :]:
        ax.axis("off")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=120)
    plt.close(fig)
    return True


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _label(label: str, metrics: dict) -> str:
    """The bar's label: the controller, with its bump-stop hits or the status of a run that stopped early."""
    if metrics.get("status") != "completed":
        return f"{label} ({metrics.get('status', 'failed')})"
    hits = metrics.get("bumpstop_hits")
    return f"{label} ({hits} hits)" if hits else label
