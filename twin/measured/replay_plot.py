"""``replay.png``: the twin over the record, the error under each channel and, where the record excites a band, Xs/Xd.

Left, one panel per channel (:data:`PANELS` the record holds; a network rig's: every channel both hold): the
measured trace dashed under the twin's, the scores in the title, and under it the error (twin - measured, in the
channel's unit, its RMS in the label): a 60 s swept sine drawn as a time trace is a solid band, its error is not.
Right, where the measured Xd -> Xs coherence leaves a band of at least :data:`FRF_MIN_BINS` frequencies holding most of
the base motion's power (:data:`FRF_MIN_POWER_SHARE`: a swept sine, a random road; not a step): the transmissibility |Xs/Xd| and its phase against frequency [Hz], measured and twin, over
that band (:func:`twin.measured.replay_signals.transmissibility`), one pair of curves per spring on a network rig.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..util.atomic import save_figure
from .channel_map import Measured
from .replay_signals import COHERENCE_MIN, Transmissibility, transmissibility

PANELS = (
    ("xd_m", "base Xd", 1e3, "mm"),
    ("xs_m", "carrier Xs", 1e3, "mm"),
    ("ps_pa", "spring Ps (abs.)", 1e-3, "kPa"),
    ("valve_voltage_v", "valve voltage", 1.0, "V"),
)
FRF_MIN_BINS = 3
"""The transmissibility panels are drawn when the compared band holds at least this many frequencies ..."""
FRF_MIN_POWER_SHARE = 0.25
"""... and at least this share of the measured base motion's power: 0.999 on a 30 s swept sine or sum-of-sines road,
0.46 on an 8 s swept sine (whose resonance falls between coherent bins), 0.03 on a step, whose power sits below the band
its short Welch segments find coherent (a transmissibility of its tail would mislead)."""


def plot(
    twin: dict[str, np.ndarray],
    measured: Measured,
    table: dict[str, dict[str, float]],
    path: Path,
    title: str = "",
    pairs: Sequence[tuple[str, str, str]] = (("Xs/Xd", "xd_m", "xs_m"),),
) -> None:
    """Write ``path`` (see the module's description). ``table``: :func:`twin.measured.replay.scores`; ``pairs``: the
    transmissibilities to draw, ``(label, xd channel, xs channel)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [p for p in PANELS if p[0] in measured.channels and p[0] in twin]
    if not panels:  # a network rig's record: every channel both hold, by element
        from .overlay import shared

        panels = [(name, label, scale, unit) for name, _, label, scale, unit in shared(twin, measured)[0]]
    frfs = [(label, h) for label, xd, xs in pairs if (h := transmissibility(twin, measured.channels, measured.rate, xd, xs)) is not None]
    frfs = [(label, h) for label, h in frfs if int(h.keep.sum()) >= FRF_MIN_BINS and h.power_share >= FRF_MIN_POWER_SHARE]
    height = 2.0 if len(panels) <= 6 else 1.4
    fig = plt.figure(figsize=(14 if frfs else 10, (height + 0.75) * len(panels) + 0.8))
    grid = fig.add_gridspec(2 * len(panels), 2 if frfs else 1, height_ratios=[height, 0.75] * len(panels), width_ratios=[2.2, 1] if frfs else None)
    n = min(twin["t_s"].size, measured.t_s.size)
    t = measured.t_s[:n]
    first = None
    for row, (name, label, scale, unit) in enumerate(panels):
        ax = fig.add_subplot(grid[2 * row, 0], sharex=first)
        first = first or ax
        err = fig.add_subplot(grid[2 * row + 1, 0], sharex=first)
        values, simulated = measured.channels[name][:n] * scale, twin[name][:n] * scale
        ax.plot(t, values, color="C3", lw=0.9, ls="--", label="measured", zorder=2)
        ax.plot(t, simulated, color="C0", lw=0.9, label="twin", zorder=3, alpha=0.85)
        ax.ticklabel_format(axis="y", useOffset=False)
        middle, half = float(np.mean(values)), max(float(np.ptp(values)), float(np.ptp(simulated))) * 0.55
        if half < 0.05 * max(abs(middle), 1.0):  # a (nearly) constant channel: show it as constant, not its ripple magnified
            ax.set_ylim(middle - 0.05 * max(abs(middle), 1.0), middle + 0.05 * max(abs(middle), 1.0))
        ax.set_ylabel(f"{label} [{unit}]" if len(label) <= 14 else f"[{unit}]")  # a long element name: in the title only
        ax.set_title(f"{label}: {_verdict(table.get(name, {}), scale, unit)}", fontsize=9, loc="left")
        ax.tick_params(labelbottom=False)
        ax.grid(alpha=0.3)
        error = simulated - values
        err.plot(t, error, color="0.25", lw=0.6)
        err.axhline(0.0, color="C3", lw=0.6, ls="--")
        err.set_ylabel(f"error [{unit}]", fontsize=8)
        err.tick_params(labelsize=7, labelbottom=row == len(panels) - 1)
        err.ticklabel_format(axis="y", useOffset=False)
        err.text(0.005, 0.92, f"twin - measured, RMS {float(np.sqrt(np.mean(error**2))):.3g} {unit}", transform=err.transAxes, fontsize=7, va="top")
        err.grid(alpha=0.3)
    assert first is not None
    first.legend(loc="upper right", fontsize=8)
    err.set_xlabel("time [s]")
    if frfs:
        half = len(panels)
        _transmissibility(fig.add_subplot(grid[:half, 1]), fig.add_subplot(grid[half:, 1]), frfs, named=len(pairs) > 1)
    fig.suptitle(f"replay of {title}" if title else "replay", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def _verdict(score: dict, scale: float, unit: str) -> str:
    nrmse, r = score.get("nrmse"), score.get("correlation")
    if nrmse is not None and r is not None:
        return f"NRMSE {100 * nrmse:.2f} %, r = {r:.4f}, R² = {score['r2']:.4f}, bias {score['bias'] * scale:+.3g} {unit}"
    return f"constant in the record: RMS error {score.get('rms_error', float('nan')) * scale:.3g} {unit}"


def _transmissibility(magnitude, phase, frfs: Sequence[tuple[str, Transmissibility]], named: bool) -> None:
    """|Xs/Xd| (log-log) and its phase [deg] against frequency [Hz], measured dashed and twin solid, over each compared
    band; ``named``: the legend names each curve's spring (a network rig's)."""
    from matplotlib.ticker import FormatStrFormatter, FuncFormatter

    several = len(frfs) > 1
    for k, (label, h) in enumerate(frfs):
        inside = np.flatnonzero(h.keep)
        span = slice(inside[0], inside[-1] + 1)  # the band, its gaps (coherence below the limit) left blank
        f, keep = h.f_hz[span], h.keep[span]
        colour_m, colour_t = (f"C{k}", f"C{k}") if several else ("C3", "C0")
        name = f"{label}: " if named else ""
        marker = "." if inside.size < 40 else None
        for values, colour, style, who in ((h.measured[span], colour_m, "--", "measured"), (h.twin[span], colour_t, "-", "twin")):
            degrees = np.degrees(np.unwrap(np.angle(values)))
            magnitude.loglog(f, np.where(keep, np.abs(values), np.nan), color=colour, ls=style, lw=1.1, marker=marker, label=f"{name}{who}")
            phase.semilogx(f, np.where(keep, degrees, np.nan), color=colour, ls=style, lw=1.1, marker=marker)
    band = np.concatenate([h.f_hz[h.keep] for _, h in frfs])
    resolution = min(h.resolution_hz for _, h in frfs)
    magnitude.set_title(
        f"transmissibility |Xs/Xd| where the measured coherence ≥ {COHERENCE_MIN:g}\n({band.min():.3g}-{band.max():.3g} Hz, resolution {resolution:.3g} Hz)",
        fontsize=9,
        loc="left",
    )
    magnitude.set_ylabel("|Xs/Xd| [-]")
    magnitude.axhline(1.0, color="0.6", lw=0.7, ls=":")
    magnitude.legend(fontsize=7, loc="best")
    magnitude.tick_params(which="both", labelbottom=False)
    for axis in (magnitude.xaxis, magnitude.yaxis, phase.xaxis):  # plain numbers (Hz, ratio), not powers of ten; minor ticks at 2 and 5 only
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(FuncFormatter(_two_and_five))
    magnitude.grid(alpha=0.3, which="both")
    phase.set_ylabel("phase of Xs/Xd [deg]")
    phase.set_xlabel("frequency [Hz]")
    phase.grid(alpha=0.3, which="both")
    phase.sharex(magnitude)


def _two_and_five(value: float, _position) -> str:
    """A minor log tick's label: the value at 2 and 5 times a power of ten, none elsewhere (0.6, 0.7, 0.8 crowd)."""
    if value <= 0:
        return ""
    leading = value / 10 ** np.floor(np.log10(value))
    return f"{value:g}" if np.isclose(leading, 2) or np.isclose(leading, 5) else ""
