"""PNG plots of the characterizations, each titled with the thesis figure it mirrors."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..util.atomic import save_figure
from ..util.units import INCH


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _plain_log_ticks(ax) -> None:
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    ax.xaxis.set_major_locator(FixedLocator([3, 5, 7, 10, 15, 20, 30, 40]))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    _plt().close(fig)
    return path


def static(results, path: Path) -> Path:
    """Force-deflection and Aeff(Xr), as thesis Figs. 2.2-2.3."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for r in results:
        if r.xr is None:
            continue
        label = f"{r.model}, valve {r.valve}: K = {r.k_load / 1e3:.1f} kN/m (analytic {r.k_analytic / 1e3:.1f})"
        axes[0].plot(-r.xr * 1e3, r.load, lw=1, label=label)
        axes[1].plot(r.xr * 1e3, r.force / r.psg * 1e4, lw=1, label=f"{r.model}, {r.valve}: dAeff/dXr = {r.aeff_slope:.4f} m")
    axes[0].set(xlabel="compression -Xr [mm]", ylabel="load on the spring [N]", title="Static stiffness (thesis Fig. 2.3, Table 2.3)")
    axes[1].set(xlabel="Xr [mm]", ylabel="Aeff = F / Psg [cm²]", title="Effective area (thesis Fig. 2.2: l_c = -0.0093, l_o = -0.025)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def dynamic_loops(results, path: Path, amplitude_in: float = 0.15) -> Path:
    """Force-deflection loops at one amplitude, one panel per frequency (thesis Figs. 2.4-2.5)."""
    plt = _plt()
    freqs = sorted({r.frequency for r in results})
    fig, axes = plt.subplots(1, len(freqs), figsize=(3.4 * len(freqs), 3.6), squeeze=False)
    cmap = plt.get_cmap("viridis")
    volts = sorted({r.voltage for r in results})
    for ax, w in zip(axes[0], freqs):
        for r in results:
            if r.frequency != w or r.amplitude_in != amplitude_in or r.xr is None:
                continue
            c = cmap(volts.index(r.voltage) / max(1, len(volts) - 1))
            ax.plot(r.xr * 1e3, r.force, color=c, lw=1, label=("closed" if r.voltage == 0 else f"{r.voltage:g} V") + ("" if r.valid else " (stops)"))
        ax.set(title=f"{amplitude_in:g} in, {w:g} rad/s", xlabel="Xr [mm]", ylabel="F [N]")
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=6)
    fig.suptitle("Force vs deformation (thesis Figs. 2.4-2.5)", fontsize=10)
    return _save(fig, path)


def dynamic_stiffness(results, path: Path) -> Path:
    """Kd vs voltage: per amplitude with curves per frequency (Fig. 2.10) and per frequency with curves per amplitude (Figs. 2.11-2.12)."""
    plt = _plt()
    amps = sorted({r.amplitude_in for r in results})
    freqs = sorted({r.frequency for r in results})
    fig, axes = plt.subplots(2, max(len(amps), len(freqs)), figsize=(3.5 * max(len(amps), len(freqs)), 7), squeeze=False)

    def volt(r):
        return 4.0 if r.voltage == 0 else r.voltage  # closed plotted at 4 V (the thesis: 4 V ~ closed)

    for ax, a in zip(axes[0], amps):
        for w in freqs:
            pts = sorted((volt(r), r.kd) for r in results if r.amplitude_in == a and r.frequency == w and r.valid)
            if pts:
                ax.plot(*zip(*pts), "o-", ms=3, label=f"{w:g} rad/s")
        ax.set(title=f"Kd, {a:g} in (Fig. 2.10)", xlabel="valve voltage [V] (4 = closed)", ylabel="Kd [N/m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for ax, w in zip(axes[1], freqs):
        for a in amps:
            pts = sorted((volt(r), r.kd) for r in results if r.amplitude_in == a and r.frequency == w and r.valid)
            if pts:
                ax.plot(*zip(*pts), "o-", ms=3, label=f"{a:g} in")
        ax.set(title=f"Kd, {w:g} rad/s (Figs. 2.11-2.12)", xlabel="valve voltage [V] (4 = closed)", ylabel="Kd [N/m]")
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    for row in axes:
        for ax in row[len(amps) if row is axes[0] else len(freqs) :]:
            ax.axis("off")
    return _save(fig, path)


def sysid_bode(results, path: Path, amplitudes: Sequence[float] | None = None) -> Path:
    """Bode plots of Xs/Xd per amplitude, curves per voltage, data and fit (thesis Figs. 4.5-4.7)."""
    from .frf import second_order, smooth_response

    plt = _plt()
    amps = sorted({r.amplitude_in for r in results}) if amplitudes is None else list(amplitudes)
    amps = [a for a in amps if any(r.amplitude_in == a and r.h is not None for r in results)]
    if not amps:
        amps = [0.0]
    fig, axes = plt.subplots(2, len(amps), figsize=(4.2 * len(amps), 6.5), squeeze=False)
    volts = sorted({r.voltage for r in results})
    cmap = plt.get_cmap("plasma")
    for j, a in enumerate(amps):
        for r in results:
            if r.amplitude_in != a or r.h is None:
                continue
            c = cmap(volts.index(r.voltage) / max(1, len(volts) - 1) * 0.9)
            f, h = smooth_response(r.f_hz, r.h)
            w = 2 * math.pi * f
            style = "-" if r.valid else ":"
            axes[0][j].semilogx(w, 20 * np.log10(np.abs(h)), style, color=c, lw=1, label=f"{r.voltage:g} V" + ("" if r.valid else " (stops)"))
            axes[1][j].semilogx(w, np.degrees(np.unwrap(np.angle(h))), style, color=c, lw=1)
            hf = second_order(w, r.wn, r.zeta)
            axes[0][j].semilogx(w, 20 * np.log10(np.abs(hf)), "--", color=c, lw=0.7)
            axes[1][j].semilogx(w, np.degrees(np.unwrap(np.angle(hf))), "--", color=c, lw=0.7)
        axes[0][j].set(title=f"Xs/Xd, {a:g} in (Figs. 4.5-4.7)", ylabel="magnitude [dB]")
        axes[1][j].set(xlabel="frequency [rad/s]", ylabel="phase [deg]")
        axes[0][j].legend(fontsize=6, ncol=2)
        for ax in (axes[0][j], axes[1][j]):
            ax.grid(alpha=0.3, which="both")
            _plain_log_ticks(ax)
    models = sorted({r.model for r in results})
    fig.suptitle(
        f"{', '.join(models)} model: solid, the twin's swept-sine response Xs/Xd (dotted: a run that hit the bump stops); "
        "dashed, its Eq. 4.5 second-order fit",
        fontsize=9,
    )
    return _save(fig, path)


def sysid_maps(results, path: Path, linear: dict | None = None) -> Path:
    """wn and zeta against voltage, one curve per amplitude (thesis Figs. 4.11, 4.12)."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    amps = sorted({r.amplitude_in for r in results})
    cmap = plt.get_cmap("viridis")
    for i, a in enumerate(amps):
        c = cmap(i / max(1, len(amps) - 1))
        pts = sorted((r.voltage, r.wn, r.zeta) for r in results if r.amplitude_in == a and r.valid)
        bad = sorted((r.voltage, r.wn, r.zeta) for r in results if r.amplitude_in == a and not r.valid and math.isfinite(r.wn))
        if pts:
            v, wn, z = zip(*pts)
            axes[0].plot(v, wn, "o-", color=c, ms=3, label=f"{a:g} in")
            axes[1].plot(v, z, "o-", color=c, ms=3, label=f"{a:g} in")
        if bad:
            v, wn, z = zip(*bad)
            axes[0].plot(v, wn, "x", color=c, ms=5)
            axes[1].plot(v, z, "x", color=c, ms=5)
    if linear:
        volts = sorted(linear)
        axes[0].plot(volts, [linear[k][0] for k in volts], "k--", lw=1, label="linearization")
        axes[1].plot(volts, [linear[k][1] for k in volts], "k--", lw=1, label="linearization")
    axes[0].axhspan(8.5, 12.5, color="g", alpha=0.06, label="target band 8.5-12.5")
    axes[0].axhspan(9.8, 11.6, color="b", alpha=0.06, label="thesis 9.8-11.6")
    axes[1].axhspan(0.05, 0.4, color="g", alpha=0.06, label="target band 0.05-0.4")
    axes[0].set(xlabel="valve voltage [V]", ylabel="wn [rad/s]", title="Natural frequency (thesis Fig. 4.11); x = hit the stops")
    axes[1].set(xlabel="valve voltage [V]", ylabel="zeta [1]", title="Damping ratio (thesis Fig. 4.12)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def steps(results, path: Path) -> Path:
    """Closed-valve step responses (thesis Fig. 5.11) and wn, C against Table 5.2."""
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for r in results:
        if r.t is not None:
            axes[0].plot(r.t, r.xs / (r.amplitude_in * INCH), lw=1, label=f"{r.amplitude_in:g} in")
    axes[0].set(xlabel="t [s]", ylabel="Xs / step height", title="Closed-valve steps (thesis Fig. 5.11)")
    a = [r.amplitude_in for r in results]
    axes[1].plot(a, [r.wn for r in results], "o-", label="twin")
    axes[1].plot(a, [r.thesis_wn for r in results], "s--", label="Table 5.2")
    axes[1].fill_between(a, [0.9 * r.thesis_wn for r in results], [1.1 * r.thesis_wn for r in results], alpha=0.1, label="±10 %")
    axes[2].plot(a, [r.c for r in results], "o-", label="twin")
    axes[2].plot(a, [r.thesis_c for r in results], "s--", label="Table 5.2")
    axes[2].fill_between(a, [0.65 * r.thesis_c for r in results], [1.35 * r.thesis_c for r in results], alpha=0.1, label="±35 %")
    axes[1].set(xlabel="step [in]", ylabel="wn [rad/s]", title="wn (Eqs. 5.23-5.24)")
    axes[2].set(xlabel="step [in]", ylabel="C = 2 zeta wn [1/s]", title="C (Eq. 5.25)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def closed_loop(rows, path: Path) -> Path:
    """RMS Xs [mm] against frequency for the 1 in sines, closed valve, 7 V and hybrid, RMS Xd dotted (thesis Fig. 7.23);
    the runs that hit the bump stops circled, those that stopped early crossed."""
    plt = _plt()
    mm = INCH * 1e3  # the rows hold inches
    fig, ax = plt.subplots(figsize=(7.0, 4.4))
    hits: list[tuple[float, float]] = []
    stopped: list[tuple[float, float]] = []
    for ctrl, marker, name in (("closed", "o-", "closed valve"), ("fixed7v", "^-", "fixed 7 V"), ("hybrid", "s-", "hybrid")):
        pts = sorted(
            (r["frequency"], r["rms_xs_in"] * mm, r["bumpstop_hits"], r["status"])
            for r in rows
            if r["controller"] == ctrl and math.isfinite(r["rms_xs_in"])
        )
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], marker, ms=5, label=f"RMS Xs, {name}")
            hits += [(w, x) for w, x, h, status in pts if h and status == "completed"]
            stopped += [(w, x) for w, x, _, status in pts if status != "completed"]
    xd_pts = sorted((r["frequency"], r["rms_xd_in"] * mm) for r in rows if r["controller"] == "closed")
    if xd_pts:
        ax.plot(*zip(*xd_pts), "k:", label="RMS Xd (base)")
    if hits:
        ax.scatter(
            [w for w, _ in hits], [x for _, x in hits], s=150, facecolors="none", edgecolors="red", lw=1.4, zorder=5, label="hit the bump stops"
        )
    if stopped:
        ax.scatter([w for w, _ in stopped], [x for _, x in stopped], s=70, marker="x", color="red", zorder=5, label="stopped early")
    ax.set(xlabel="excitation frequency [rad/s] (1 in sines)", ylabel="RMS Xs [mm]", title="1 in sines: vibration isolation (thesis Fig. 7.23)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
