"""Drawing many runs' :class:`~.response.Response` on shared axes: :func:`draw_transmissibility` (|Xs/Xd| against
frequency, one curve per run) and :func:`draw_window` (Xs, Xr and As against time, one line per run), used by
``compare.png`` (:mod:`twin.compare_bars`) and a sweep's ``frf.png`` (:mod:`twin.sweep.frf`).

A transmissibility is drawn solid over its coherent bins (:data:`.response.COHERENCE_MIN`) and faint elsewhere; one
taken at a sine's own frequencies (``method == "lines"``) as markers joined by a thin line; a Welch estimate coherent
at fewer than :data:`CURVE_BINS` bins (bins that pass by chance) not at all, its legend entry saying so.
The magnitude axis is scaled to the coherent values, never to the faint ones (a bin of noise would blow it up);
frequency is in Hz with rad/s on a second axis above.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from .response import COHERENCE_MIN, TWO_PI, Transmissibility, Window

CURVE_BINS = 3
"""A Welch estimate coherent at fewer bins than this is not drawn."""


def plain_log_ticks(axis) -> None:
    """Tick labels of a log ``axis`` as plain numbers (0.5, 1, 2, 5, 10), the minor ones at 2 and 5 of each decade."""
    from matplotlib.ticker import FuncFormatter, LogLocator

    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(LogLocator(subs=(2.0, 5.0)))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}"))


def rad_s_axis(ax) -> None:
    """A second frequency axis above ``ax`` (in Hz) in rad/s."""
    top = ax.secondary_xaxis("top", functions=(lambda f: f * TWO_PI, lambda w: w / TWO_PI))
    top.set_xlabel("frequency [rad/s]", fontsize=8)
    top.tick_params(labelsize=7, which="both")
    plain_log_ticks(top.xaxis)


def _limits(values: list[np.ndarray], log: bool, pad: float) -> tuple[float, float] | None:
    data = np.concatenate([v[np.isfinite(v) & ((v > 0) if log else True)] for v in values]) if values else np.empty(0)
    if not data.size:
        return None
    low, high = float(data.min()), float(data.max())
    if log:
        return (low / pad, high * pad) if high > low else (low / 2, high * 2)
    span = (high - low) or max(abs(high), 1.0)
    return low - pad * span, high + pad * span


def draw_transmissibility(ax, curves: Sequence[tuple[str, Any, Transmissibility]], *, legend: bool = True) -> int:
    """|Xs/Xd| of each ``(label, colour, transmissibility)`` (a colour matplotlib takes) on log axes (module docstring); returns how many had a
    coherent bin. The axes are labelled; a curve without any coherent bin is left out and its label says so."""
    solid: list[np.ndarray] = []
    at: list[np.ndarray] = []
    drawn = 0
    for label, colour, h in curves:
        f, m, ok = np.asarray(h.f_hz), np.asarray(h.magnitude), np.asarray(h.coherent, dtype=bool)
        if not ok.any():
            ax.plot([], [], color=colour, label=f"{label}: no coherent bin")
            continue
        drawn += 1
        if h.method == "lines":
            ax.plot(f[ok], m[ok], "o-", color=colour, ms=5, lw=0.8, label=label)
        elif ok.sum() < CURVE_BINS:  # a Welch bin or two that pass by chance: no curve to believe
            ax.plot([], [], color=colour, label=f"{label}: {int(ok.sum())} coherent bin{'s' if ok.sum() != 1 else ''}, not drawn")
            drawn -= 1
            continue
        else:
            if h.method == "welch":  # the bins of noise, faint (a sweep's have been left out)
                ax.plot(f, m, color=colour, lw=0.6, alpha=0.25)
            ax.plot(f, np.where(ok, m, np.nan), color=colour, lw=1.5, label=label)
        solid.append(m[ok])
        at.append(f[ok])
    if not drawn:
        ax.text(
            0.5,
            0.5,
            "no band where Xd and Xs are coherent:\na longer run, or a broadband excitation (a swept sine, a road)",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=8,
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ylim = _limits(solid, log=True, pad=1.6)
    if ylim is not None:
        ax.set_ylim(min(ylim[0], 0.8), max(ylim[1], 1.25))
        xlim = _limits(at, log=True, pad=1.5)
        assert xlim is not None
        ax.set_xlim(*xlim)
    ax.axhline(1.0, color="0.4", ls=":", lw=1, label="|Xs/Xd| = 1")
    ax.set_xlabel("frequency [Hz]", fontsize=8)
    first = curves[0][2] if curves else None
    what = f"{first.output} / {first.input}" if first else "Xs/Xd"
    ax.set_ylabel(f"|{what}| [1]", fontsize=8)
    ax.tick_params(labelsize=7, which="both")
    plain_log_ticks(ax.xaxis)
    plain_log_ticks(ax.yaxis)
    ax.grid(True, which="both", alpha=0.25)
    rad_s_axis(ax)
    if legend:
        ax.legend(fontsize=7, loc="best")
    return drawn


METHOD_WORDS = {
    "lines": "at the excitation's own frequencies",
    "sweep": "swept sine, 1/24 octave bands",
    "welch": f"Welch H1, solid where coherence >= {COHERENCE_MIN:g}",
}


def method_note(estimates: Sequence[Transmissibility]) -> str:
    """How ``estimates`` were made, in words (``at the excitation's own frequencies``)."""
    return "; ".join(METHOD_WORDS.get(m, m) for m in dict.fromkeys(h.method for h in estimates))


WINDOW_PANELS = (("xs_m", "Xs (carrier) [mm]", 1e3), ("xr", "Xr = Xs - Xd (stroke) [mm]", 1e3), ("as_m_s2", "As (carrier) [m/s²]", 1.0))


def stroke_channel(windows: Sequence[Window]) -> str | None:
    """The Xr trace the stroke panel shows: ``xr_m``, or on a network rig the spring whose |Xr| is largest in any run."""
    best, name = -1.0, None
    for w in windows:
        for key, values in w.traces.items():
            if key.startswith("xr_") and values and (peak := float(np.max(np.abs(values)))) > best:
                best, name = peak, key
    return name


def draw_window(axes: Sequence, runs: Sequence[tuple[str, str, Window]], stroke_m: float | None = None) -> None:
    """Xs, Xr and As of each ``(label, colour, window)`` on three ``axes`` sharing time; the bump stops at
    ±``stroke_m`` on the stroke panel when the data come within 30 % of them."""
    xr = stroke_channel([w for _, _, w in runs])
    for ax, (key, text, scale) in zip(axes, WINDOW_PANELS):
        name = xr if key == "xr" else key
        peak = 0.0
        for label, colour, w in runs:
            values = w.traces.get(name or "")
            if values:
                y = np.asarray(values) * scale
                ax.plot(w.t_s, y, color=colour, lw=1.0, label=label if key == "xs_m" else None)
                peak = max(peak, float(np.max(np.abs(y))))
        if key == "xr":
            if name and name != "xr_m":
                text = f"Xr {name.removeprefix('xr_').removesuffix('_m')} (largest stroke) [mm]"
            if stroke_m and peak >= 0.3 * stroke_m * 1e3:
                for sign in (1, -1):
                    ax.axhline(sign * stroke_m * 1e3, color="red", ls="--", lw=0.9)
                ax.plot([], [], color="red", ls="--", lw=0.9, label=f"bump stops ±{stroke_m * 1e3:.1f} mm")
        ax.set_ylabel(text, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    seconds = max((w.t_s[-1] - w.t_s[0] for _, _, w in runs if w.t_s), default=0.0)
    axes[-1].set_xlabel(f"time [s] (the last {seconds:.3g} s of each run)", fontsize=8)


__all__ = ["CURVE_BINS", "draw_transmissibility", "draw_window", "method_note", "rad_s_axis", "stroke_channel"]
