"""Each variant's transmissibility Xs/Xd against frequency (``twin sweep --frf``, ``frf = true``).

The workers return it with the metrics (:func:`twin.files.report.response.transmissibility`: a Welch H1 curve for
a swept sine or a random road, the ratio at the sine's own frequencies for a sine or a sum of sines), the cache
keeps it, and :func:`write_frf` writes

* ``frf.csv``: one row per variant and frequency: ``variant``, ``label``, the swept keys (SI, and ``<key> [<unit>]``
  in the unit the sweep file wrote), ``f_hz``, ``f_rad_s``, ``magnitude`` [1], ``phase_deg`` [deg], ``coherence``
  [1], ``coherent`` (the bins to believe) and ``method`` (``welch`` or ``lines``);
* ``plots/frf.png``: |Xs/Xd| of every variant overlaid, coloured by the first swept key that varies (a colour bar in
  its unit), one panel per value of a second one (at most :data:`MAX_PANELS`), solid where coherent
  (:mod:`twin.files.report.response_plots`); its title names the excitation and the controller.

A variant without a transmissibility (it did not run, or too few samples after the settle time) is counted in the
picture's title and has no rows.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..files.report.response import Transmissibility
from ..util.atomic import write_text
from .plots import _Axis, _figure, _save

MAX_PANELS = 9
"""A second swept key with more values than this is drawn in its first :data:`MAX_PANELS` panels (the CSV holds all)."""


def _curve(frfs: dict[str, dict], row: dict) -> Transmissibility | None:
    data = frfs.get(row.get("key") or "", {}).get("frf")
    return Transmissibility(**data) if data else None


def write_frf(
    out: Path,
    spec,
    dims: list[str],
    rows: list[dict],
    units: dict[str, tuple[str, float]],
    frfs: dict[str, dict],
    *,
    title: str = "",
    plots: bool = True,
    log: Callable[[str], None] | None = None,
) -> list[Path]:
    """``frf.csv`` and (with ``plots``) ``plots/frf.png`` of the variants' transmissibilities (module docstring);
    ``frfs``: variant key -> the worker's ``frf`` / ``frf_note``; returns the paths written."""
    say = log or (lambda _msg: None)
    curves = [(r, h) for r in rows if (h := _curve(frfs, r)) is not None]
    if not curves:
        notes = sorted({n for r in rows if (n := frfs.get(r.get("key") or "", {}).get("frf_note"))})
        say("frf: no variant has a transmissibility" + (f" ({notes[0]})" if notes else ""))
        return []
    paths = [_write_csv(out / "frf.csv", dims, units, curves)]
    if plots:
        paths.append(plot_frf(out / "plots", dims, rows, units, curves, title or spec.name))
    return paths


def _write_csv(path: Path, dims: list[str], units: dict[str, tuple[str, float]], curves: list[tuple[dict, Transmissibility]]) -> Path:
    shown = [f"{d} [{units[d][0]}]" for d in dims if d in units]
    fields = ["variant", "label", *dims, *shown, "f_hz", "f_rad_s", "magnitude", "phase_deg", "coherence", "coherent", "method"]
    text = io.StringIO(newline="")
    writer = csv.writer(text)
    writer.writerow(fields)
    for row, h in curves:
        keys = [row.get(d) for d in dims]
        written = [row[d] * units[d][1] if isinstance(row.get(d), (int, float)) else row.get(d) for d in dims if d in units]
        for f, m, p, c, ok in zip(h.f_hz, h.magnitude, h.phase_deg, h.coherence, h.coherent, strict=True):
            writer.writerow([row.get("variant"), row.get("label"), *keys, *written, f, f * 2 * math.pi, m, p, c, ok, h.method])
    return write_text(path, text.getvalue())


def _varying(dims: list[str], rows: list[dict]) -> list[str]:
    return [d for d in dims if len({str(r.get(d)) for r in rows}) > 1]


def plot_frf(folder: Path, dims: list[str], rows: list[dict], units, curves: list[tuple[dict, Transmissibility]], title: str) -> Path:
    """``frf.png`` (module docstring)."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import LogNorm, Normalize

    from ..files.report.response_plots import draw_transmissibility, method_note

    varying = _varying(dims, [r for r, _ in curves])
    colour_key = next((d for d in varying if _Axis(d, [r for r, _ in curves], units).numeric), varying[0] if varying else None)
    panel_key = next((d for d in varying if d != colour_key), None)
    members = [r for r, _ in curves]
    caxis = _Axis(colour_key, members, units) if colour_key else None
    paxis = _Axis(panel_key, members, units) if panel_key else None
    panel_values = sorted({r.get(panel_key) for r in members}, key=paxis.position)[:MAX_PANELS] if paxis else [None]
    columns = min(3, len(panel_values))
    lines = -(-len(panel_values) // columns)
    fig = _figure(5.2 * columns + 1.2, 4.2 * lines + 1.0)
    norm = None
    if caxis is not None and caxis.numeric:
        values = [caxis.position(r.get(colour_key)) for r in members]
        positive = min(values) > 0
        norm = LogNorm(min(values), max(values)) if positive and max(values) / min(values) >= 8 else Normalize(min(values), max(values))
    cmap = colormaps["viridis"]
    axes = []
    for k, value in enumerate(panel_values):
        ax = fig.add_subplot(lines, columns, k + 1)
        axes.append(ax)
        chosen = [(r, h) for r, h in curves if panel_key is None or r.get(panel_key) == value]
        drawn: list[tuple[str, Any, Transmissibility]] = []
        for j, (r, h) in enumerate(chosen):
            colour: Any
            if norm is not None and caxis is not None:
                colour = cmap(norm(caxis.position(r.get(colour_key))))
                label = ""
            else:
                colour = f"C{j % 10}"
                label = caxis.text(r.get(colour_key)) if caxis else str(r.get("label", ""))
            drawn.append((label, colour, h))
        draw_transmissibility(ax, drawn, legend=norm is None)
        if paxis is not None:
            ax.set_title(f"{paxis.label} = {paxis.text(value)}", fontsize=9)
    limits = [ax.get_ylim() for ax in axes]
    for ax in axes:  # one magnitude scale in every panel, so that panels compare by eye
        ax.set_ylim(min(lo for lo, _ in limits), max(hi for _, hi in limits))
    fig.subplots_adjust(left=0.07, right=0.86 if norm is not None else 0.98, bottom=0.08, top=1 - 1.3 / fig.get_figheight(), hspace=0.6, wspace=0.25)
    if norm is not None and caxis is not None:
        from matplotlib.ticker import FuncFormatter

        bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=axes, shrink=0.9, pad=0.02, fraction=0.04)
        bar.set_label(caxis.label, fontsize=9)
        bar.set_ticks(sorted({caxis.position(r.get(colour_key)) for r in members}))
        bar.ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        bar.ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
        bar.ax.tick_params(labelsize=8)
    missing = len(rows) - len(curves)
    more = len({r.get(panel_key) for r in members}) - len(panel_values) if panel_key else 0
    note = (f"; {missing} variant{'s' if missing != 1 else ''} without one (see results.csv)" if missing else "") + (
        f"; first {len(panel_values)} of {len(panel_values) + more} panels (all in frf.csv)" if more else ""
    )
    how = method_note([h for _, h in curves])
    fig.suptitle(f"{title}\ntransmissibility of {len(curves)} variant{'s' if len(curves) != 1 else ''} ({how}){note}", fontsize=10)
    return _save(fig, folder / "frf.png")
