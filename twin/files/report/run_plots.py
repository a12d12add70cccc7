"""The pictures of a run folder: ``summary.png`` (time series) and ``spectra.png`` (Welch spectra, H1 and coherence).

Drawn on matplotlib's Agg canvas without pyplot (no global backend is changed; matplotlib is imported when the
first figure is drawn). Displacements are shown in mm, pressures in
kPa absolute, as the console summary and the Rerun plots show them.

* ``summary.png``: commanded and achieved base motion Xd and the carrier Xs; the stroke Xr with the bump
  stops (drawn when the stroke comes within reach of them, else named as off scale) and each bump-stop hit;
  Ps and Pr; the valve command voltage and its opening. The time before the settle time (not in the metrics)
  is shaded and a terminal event (interlock, divergence, Ctrl-C) is a vertical line on every panel. The title
  names the scenario, the controller and the verdict (PASS, FAIL, or no expectations) and the headline metrics, with
  what an isolation ratio above 1 means on a line of its own (:func:`twin.files.report.cautions.isolation_note`).
* ``spectra.png``: Welch PSDs of Xd and Xs [mm²/Hz], the H1 estimate |Xs/Xd| = |P_xd,xs| / P_xd,xd, its phase
  [deg] and the coherence, after the settle time, with the §4.2 test band (0.5-6.5 Hz) shaded; frequency in Hz,
  rad/s on the top axis. H1 is drawn where the base is excited, solid where it is coherent too; every panel's
  limits come from its data in the test band (H1's from its coherent part), so no bin of noise sets them.

Both are drawn from a :class:`Picture` of the run (:func:`picture_of`): plain values and the arrays of its
:class:`twin.files.report.plot_digest.PlotDigest`, gathered chunk by chunk while it ran (the lines as min/max envelopes of
about two values per pixel column, every peak kept; the Welch sums), so drawing costs the same for a run of a minute
or of an hour and reads nothing back. :func:`summary` and :func:`spectra` turn a Picture into PNG bytes and
:func:`write_plots` writes them, after the run's ``metrics.json`` (0.5-0.7 s at the end of a 60 s run, measured:
docs/performance.md). A run with too few samples gets no picture, and :func:`write_plots` says why.
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ...util.atomic import atomic_file
from ...util.units import INCH
from .plot_digest import LINES, PlotDigest, digest_of

if TYPE_CHECKING:
    from ..run_record import Run

SUMMARY_NAME = "summary.png"
SPECTRA_NAME = "spectra.png"
PLOT_FILES = (SUMMARY_NAME, SPECTRA_NAME)
"""The pictures a run folder holds."""

TEST_BAND_HZ = (0.5, 6.5)
"""The rig's test band (thesis §4.2.2 swept sine), shaded on the spectra."""
FREQUENCY_TICKS = (0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50)
RAD_S_TICKS = (0.5, 1, 2, 5, 10, 20, 50, 100, 200)
"""The spectra's secondary frequency axis [rad/s] (the thesis's unit)."""
RAD_S_LIFT = 24.0  # [pt] the top panel's legend sits above the rad/s axis's tick labels and name
EXCITED = 1e-6  # H1 is drawn where the base PSD is within 60 dB of its peak (elsewhere a ratio of noise) ...
COHERENT = 0.5  # ... and solid where the coherence is at least this too
H1_REACH = 3.0  # the incoherent part of |H1| widens its panel's limits by at most this factor beyond the coherent part's

STOPS_SHOWN = 0.3  # the stop lines are drawn when max |Xr| reaches this fraction of the stroke (else they would squash the data)
DPI = 90


@dataclass(frozen=True)
class Picture:
    """What the pictures of one run draw, as plain values and arrays. Units SI (the figures scale them for display).

    document : the content of ``metrics.json`` (verdict, headline metrics, bump-stop hit count)
    scenario, controller, model : the scenario's name, ``controller.type`` and ``physics.model``
    settle_s : the settle time [s]; stroke_m : the air spring's stroke to the bump stops [m]; full_voltage_v : the valve's full command [V]
    stops : (time [s], name) of each terminal event; hits : times [s] and Xr [m] of the bump-stop hit marks
    lines : each of :data:`twin.files.report.plot_digest.LINES` as (times [s], values) of its min/max envelope; t_end : the last sample's time [s]
    samples : the run's sample count; spectra : :meth:`PlotDigest.spectra`'s arrays, or why there is no spectrum (str)
    isolation_note : what an isolation ratio above 1 means (:func:`twin.files.report.cautions.isolation_note`; empty up to 1)
    """

    document: dict[str, Any]
    scenario: str
    controller: str
    model: str
    settle_s: float
    stroke_m: float
    full_voltage_v: float
    stops: tuple[tuple[float, str], ...]
    hits: tuple[np.ndarray, np.ndarray]
    lines: dict[str, tuple[np.ndarray, np.ndarray]]
    t_end: float
    samples: int
    spectra: dict[str, np.ndarray] | str
    isolation_note: str = ""


def picture_of(run: Run, digest: PlotDigest | None = None) -> Picture:
    """The :class:`Picture` of ``run`` from ``digest`` (gathered as the run went; None: from the run's channels, whole)."""
    from .cautions import isolation_note

    if digest is None:
        digest = digest_of(run.channels, run.events, run.result.settle_time_s)
    s = run.loaded.scenario
    return Picture(
        document=run.document,
        scenario=s.name,
        controller=s.controller.type,
        model=s.physics.model,
        settle_s=s.settle_time,
        stroke_m=s.rig.spring.stroke,
        full_voltage_v=s.rig.valve.full_voltage,
        stops=tuple((e.time_s, e.name) for e in run.events if e.terminal),
        hits=digest.hit_marks(),
        lines={name: digest.line(name) for name in LINES},
        t_end=digest.t_end,
        samples=digest.samples,
        spectra=digest.spectra(),
        isolation_note=isolation_note(run.loaded, run.document),
    )


def _figure(w: float, h: float, panels: int, height_ratios: list[float]):
    """A figure ``w`` x ``h`` [in] on an Agg canvas with ``panels`` panels, one above the other, over one shared axis."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(panels, 1, sharex=True, gridspec_kw={"height_ratios": height_ratios})
    return fig, list(axes)


def _style(panels, twins) -> None:
    """The panels' grid and the tick labels' size."""
    for ax in panels:
        ax.grid(alpha=0.3)
    for ax in [*panels, *twins]:
        ax.tick_params(labelsize=8)


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


def verdict(document: dict[str, Any]) -> str:
    """``PASS``, ``FAIL`` or ``no expectations``, with the status of a run that stopped early and the expectation count."""
    expectations = document["expectations"]
    held = sum(1 for v in expectations if v["passed"])
    if document["status"] != "completed":
        return f"FAIL ({document['status']})"
    if not expectations:
        return "no expectations"
    return f"{'PASS' if document['passed'] else 'FAIL'} ({held}/{len(expectations)} expectations held)"


def _value(document: dict[str, Any], name: str, scale: float = 1.0, digits: str = ".3g") -> str:
    value = document.get(name)
    return "n/a" if value is None else format(value * scale, digits)


def headline(document: dict[str, Any], isolation_note: str = "") -> str:
    """The headline metrics in one line: isolation ratio, RMS Xs, the Wk-weighted RMS carrier acceleration and its VDV
    (ISO 2631-1), peak stroke, bump-stop hits; a ratio above 1 with what it means (``isolation_note``, :func:`twin.files.report.cautions.isolation_note`)
    on a second line, or without one what to hold it against."""
    ratio = document.get("isolation_ratio")
    above = isinstance(ratio, float) and ratio > 1
    short = " (> 1: compare the passive valve)" if above and not isolation_note else ""
    line = (
        f"isolation ratio {_value(document, 'isolation_ratio', digits='.3f')}{short}   RMS Xs {_value(document, 'rms_xs_m', 1e3, '.2f')} mm   "
        f"Wk RMS As {_value(document, 'rms_as_wk_m_s2', digits='.3f')} m/s²   VDV {_value(document, 'vdv_m_s1_75', digits='.3g')} m/s^1.75   "
        f"max |Xr| {_value(document, 'max_abs_xr_m', 1e3, '.1f')} mm   bump-stop hits {document['bumpstop_hits']}"
    )
    if above and isolation_note:
        line += f"\nisolation ratio {isolation_note.removeprefix('(').removesuffix(')')}"
    return line


def log_ticks(lo: float, hi: float, most: int = 7) -> list[float]:
    """Tick values for a log axis from ``lo`` to ``hi``: 1-2-5 steps, else whole decades (every n-th), at most ``most``."""
    if not (0 < lo < hi and math.isfinite(hi)):
        return []
    first, last = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    steps = [m * 10.0**k for k in range(first, last + 1) for m in (1, 2, 5)]
    ticks = [x for x in steps if lo <= x <= hi]
    if len(ticks) <= most:
        return ticks
    decades = [10.0**k for k in range(first, last + 1) if lo <= 10.0**k <= hi]
    every = math.ceil(len(decades) / most)
    return decades[::every]


def _dress(ax, handles: list, labels: list[str], lift: float = 0.0) -> None:
    """The y ticks of a linear axis (unless already placed) and the panel's legend in a row above it (never over the
    data), ``lift`` [pt] higher (above a secondary axis on top)."""
    from matplotlib.ticker import AutoLocator, MaxNLocator

    if ax.get_yscale() == "linear" and isinstance(ax.yaxis.get_major_locator(), AutoLocator):
        ax.yaxis.set_major_locator(MaxNLocator(6))
    if not labels:
        return
    ncol = min(len(labels), 4) if sum(map(len, labels)) < 120 else 2  # long labels: two columns, two rows
    where = ax.transAxes
    if lift:
        from matplotlib.transforms import ScaledTranslation

        where = where + ScaledTranslation(0.0, lift / 72.0, ax.figure.dpi_scale_trans)
    ax.legend(
        handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0), bbox_transform=where, ncol=ncol, fontsize=7, frameon=False, borderaxespad=0.1
    )


def _mark_run(ax, settle_s: float, t_end: float, stops: list[tuple[float, str]], first: bool) -> None:
    """The settle time shaded and each terminal event as a vertical line (labelled on the ``first`` panel)."""
    if settle_s > 0:
        ax.axvspan(0.0, min(settle_s, t_end), color="0.92", zorder=0, label="before settle time (not in the metrics)" if first else None)
    for time_s, name in stops:
        ax.axvline(time_s, color="red", lw=1.2, ls="-", zorder=5, label=f"{name} at {time_s:.3f} s" if first else None)


def summary(p: Picture) -> bytes:
    """``summary.png`` of ``p`` (PNG bytes): displacements, stroke with stops and hits, the carrier's acceleration
    (what an accelerometer on it reads, its Wk-weighted RMS and VDV in the legend), pressures, valve (its opening on a
    second axis); title with verdict and headline metrics."""
    doc = p.document
    stroke_mm = p.stroke_m * 1e3
    fig, axes = _figure(10.0, 10.0, 5, [1.2, 1.2, 0.9, 1.0, 0.9])
    opening = axes[4].twinx()
    _style(axes, [opening])

    def line(ax, name: str, scale: float, **style):
        tt, yy = p.lines[name]
        return ax.plot(tt, yy * scale, lw=0.8, antialiased=False, **style)  # aliased: a third of the file size and of the encoding time

    ax = axes[0]
    line(ax, "xd_cmd_m", 1e3, color="0.45", ls="--", label="Xd commanded (base)")
    line(ax, "xd_m", 1e3, color="C0", label="Xd achieved (base)")
    line(ax, "xs_m", 1e3, color="C1", label="Xs (carrier)")
    ax.set_ylabel("displacement [mm]")

    ax = axes[1]
    line(ax, "xr_m", 1e3, color="C2", label="Xr = Xs - Xd (stroke)")
    peak = float(np.max(np.abs(p.lines["xr_m"][1]))) * 1e3
    stop_label = f"bump stops ±{stroke_mm:.1f} mm ({stroke_mm / (INCH * 1e3):.3g} in)"
    if peak >= STOPS_SHOWN * stroke_mm:
        for sign in (1, -1):
            ax.axhline(sign * stroke_mm, color="red", ls="--", lw=1.0, label=stop_label if sign > 0 else None)
        reach = max(peak, stroke_mm) * 1.12
        ax.set_ylim(-reach, reach)
    else:
        ax.plot([], [], color="red", ls="--", lw=1.0, label=stop_label + ": off scale")
    hit_t, hit_xr = p.hits
    if hit_t.size:
        ax.plot(hit_t, hit_xr * 1e3, "v", color="red", ms=5, label=f"bump-stop hits ({doc['bumpstop_hits']})")
    ax.set_ylabel("stroke Xr [mm]")

    ax = axes[2]
    comfort = f"Wk RMS {_value(doc, 'rms_as_wk_m_s2', digits='.3f')} m/s², VDV {_value(doc, 'vdv_m_s1_75', digits='.3f')} m/s^1.75 (ISO 2631-1)"
    line(ax, "as_m_s2", 1.0, color="C6", label=f"As (carrier acceleration, unweighted); {comfort}")
    ax.set_ylabel("acceleration [m/s²]")

    ax = axes[3]
    line(ax, "ps_pa", 1e-3, color="C3", label="Ps (air spring)")
    line(ax, "pr_pa", 1e-3, color="C4", label="Pr (accumulator)")
    ax.set_ylabel("pressure [kPa abs]")
    ax.ticklabel_format(axis="y", useOffset=False)

    ax = axes[4]
    line(ax, "valve_voltage_v", 1.0, color="C5", label="valve voltage command [V]")
    top = max(p.full_voltage_v, float(np.max(p.lines["valve_voltage_v"][1])))
    ax.set_ylim(-0.04 * top, 1.04 * top)  # the valve's whole range, so a constant command reads as what it is
    ax.set_ylabel("valve command [V]")
    tt, yy = p.lines["valve_opening"]
    opening.plot(tt, yy * 100, lw=0.8, antialiased=False, color="C9", label="valve opening [%]")
    opening.set_ylabel("valve opening [%]")
    opening.set_ylim(-4, 104)  # the same fractions of the panel as the voltage's range
    ax.set_xlabel("time [s]")

    t_end = p.t_end
    for k, ax in enumerate(axes):
        _mark_run(ax, p.settle_s, t_end, list(p.stops), first=k == 0)
        handles, labels = ax.get_legend_handles_labels()
        if k == 4:
            more = opening.get_legend_handles_labels()
            handles, labels = handles + more[0], labels + more[1]
        _dress(ax, handles, labels)
    axes[0].set_xlim(0.0, t_end or 1.0)
    title = headline(doc, p.isolation_note)
    fig.suptitle(f"{p.scenario}: {p.controller} controller, {p.model} model   {verdict(doc)}\n{title}", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.92, bottom=0.05, top=0.915 - 0.017 * title.count("\n"), hspace=0.34)
    return _png(fig)


def rad_s(f_hz):
    """Hz to rad/s (the spectra's secondary frequency axis)."""
    return 2 * np.pi * np.asarray(f_hz, dtype=float)


def hz(w_rad_s):
    """rad/s to Hz (:func:`rad_s`'s inverse)."""
    return np.asarray(w_rad_s, dtype=float) / (2 * np.pi)


def reliable(data: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per bin of ``data`` (:meth:`PlotDigest.spectra`): whether the base is excited (its PSD within 60 dB of its peak:
    elsewhere H1 is a ratio of numerical noise and is not drawn) and whether H1 is coherent there too (coherence >= 0.5)."""
    pxx = data["pxx"]
    with np.errstate(invalid="ignore"):
        excited = np.isfinite(data["h1"]) & (pxx > 0) & (pxx >= EXCITED * (pxx.max() if pxx.size else 0.0))
        return excited, excited & (data["coherence"] >= COHERENT)


def h1_limits(h1: np.ndarray, coherent: np.ndarray, excited: np.ndarray, in_band: np.ndarray) -> tuple[float, float] | None:
    """The |H1| panel's limits: every coherent value (in the test band if any is, else anywhere) and the line
    |H1| = 1, widened to the middle 80 % of the excited but incoherent values in the band by at most
    :data:`H1_REACH` each way (so no bin of noise sets them), then 1.5 times wider each way and at least a decade;
    None when nothing is excited."""
    core = h1[coherent & in_band] if np.any(coherent & in_band) else h1[coherent]
    core = core[core > 0]
    rest = h1[excited & ~coherent & in_band]
    rest = rest[rest > 0]
    if not core.size and not rest.size:
        return None
    lo, hi = min(float(core.min()), 1.0) if core.size else 1.0, max(float(core.max()), 1.0) if core.size else 1.0
    if rest.size:
        low, high = np.percentile(rest, [10, 90])
        lo, hi = min(lo, max(float(low), lo / H1_REACH)), max(hi, min(float(high), hi * H1_REACH))
    lo, hi = lo / 1.5, hi * 1.5
    if hi / lo < 10:
        mid = math.sqrt(lo * hi)
        lo, hi = mid / math.sqrt(10), mid * math.sqrt(10)
    return lo, hi


def coherent_phase(phase_deg: np.ndarray, coherent: np.ndarray) -> np.ndarray:
    """The phase [deg] unwrapped along the coherent bins (in frequency order), shifted by whole turns so that its
    first coherent bin lies within ±180°; NaN elsewhere."""
    out = np.full(phase_deg.shape, np.nan)
    if np.any(coherent):
        unwrapped = np.unwrap(phase_deg[coherent], period=360.0)
        out[coherent] = unwrapped - 360.0 * np.round(unwrapped[0] / 360.0)
    return out


def phase_limits(phase_deg: np.ndarray) -> tuple[float, float]:
    """The phase panel's limits [deg]: the finite values' range rounded out to multiples of 45° (at least 90°: one
    more 45° on the side with less room); ±180° without any."""
    values = phase_deg[np.isfinite(phase_deg)]
    if not values.size:
        return -180.0, 180.0
    low, high = float(values.min()), float(values.max())
    lo, hi = 45.0 * math.floor(low / 45.0), 45.0 * math.ceil(high / 45.0)
    if hi - lo < 90.0:
        if hi - high < low - lo:
            hi += 45.0
        else:
            lo -= 45.0
    return lo, hi


def spectra(p: Picture) -> bytes:
    """``spectra.png`` of ``p`` (PNG bytes; ``p.spectra`` holds the arrays): :func:`spectra_figure`."""
    return _png(spectra_figure(p))


def spectra_figure(p: Picture):
    """The figure of ``spectra.png``: PSDs, |H1| and its phase (solid where the base is excited and the coherence is at
    least 0.5, faint where only excited), coherence; frequency in Hz with rad/s on the top axis (a secondary axis of the
    top panel). Each panel's limits come from its data in the test band (:func:`h1_limits`, :func:`phase_limits`)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, MultipleLocator, NullLocator

    data = p.spectra
    assert not isinstance(data, str), data
    f = data["f_hz"]
    fs, nperseg = float(data["fs_hz"]), int(data["nperseg"])
    top = min(50.0, fs / 2)
    shown = (f > 0) & (f <= top)
    f = f[shown]
    in_band = (f >= TEST_BAND_HZ[0]) & (f <= TEST_BAND_HZ[1])
    fig, axes = _figure(9.0, 9.0, 4, [1.2, 1.1, 0.9, 0.7])
    _style(axes, [])
    band = f"§4.2 test band {TEST_BAND_HZ[0]:g}-{TEST_BAND_HZ[1]:g} Hz"

    ax = axes[0]
    psds = {key: data[key][shown] * 1e6 for key in ("pxx", "pyy")}
    for key, colour, label in (("pxx", "C0", "Xd (base)"), ("pyy", "C1", "Xs (carrier)")):
        ax.loglog(f, np.where(psds[key] > 0, psds[key], np.nan), color=colour, lw=0.9, label=label)
    ax.set_ylabel("PSD [mm²/Hz]")
    both = np.concatenate([psds["pxx"], psds["pyy"]])
    peak = float(both.max()) if both.size else 0.0
    if peak > 0:  # from the peak to the lowest of the lines in the test band (not below the numerical floor, 1e-12 of the peak)
        floor = np.concatenate([psds["pxx"][in_band], psds["pyy"][in_band]])
        floor = floor[floor > 0]
        low = float(np.percentile(floor, 1)) / 2 if floor.size else peak * 1e-9
        ax.set_ylim(max(low, peak * 1e-12), peak * 5)

    excited, coherent = reliable({key: data[key][shown] for key in ("pxx", "h1", "coherence")})
    h1, coherence = data["h1"][shown], data["coherence"][shown]
    ax = axes[1]
    limits = h1_limits(h1, coherent, excited, in_band)
    if limits is not None:
        ax.loglog(f, np.where(excited & ~coherent, h1, np.nan), color="C2", lw=0.7, alpha=0.4, label=f"|H1| where the coherence < {COHERENT:g}")
        ax.loglog(f, np.where(coherent, h1, np.nan), color="C2", lw=1.5, marker=".", ms=3, label=f"|H1| where coherent (>= {COHERENT:g})")
        ax.axhline(1.0, color="0.4", ls=":", lw=1, label="|Xs/Xd| = 1")
        ax.set_ylim(*limits)
    else:
        ax.set_yscale("log")
        ax.text(0.5, 0.5, "no base motion: H1 undefined", transform=ax.transAxes, ha="center", va="center")
    ax.set_ylabel("|H1| = |Xs/Xd| [1]")

    ax = axes[2]
    phase = coherent_phase(data["phase_deg"][shown], coherent)
    lo, hi = phase_limits(phase[in_band] if np.any(coherent & in_band) else phase)
    wrapped = data["phase_deg"][shown]
    if np.any(np.isfinite(phase)):  # the incoherent bins by whole turns nearest the coherent curve's middle
        wrapped = wrapped + 360.0 * np.round((0.5 * (lo + hi) - wrapped) / 360.0)
    ax.semilogx(f, np.where(excited & ~coherent, wrapped, np.nan), color="C3", lw=0.7, alpha=0.4, label=f"phase where the coherence < {COHERENT:g}")
    ax.semilogx(f, phase, color="C3", lw=1.5, marker=".", ms=3, label="phase of H1 (of P_xd,xs) where coherent; negative: Xs lags Xd")
    ax.set_ylim(lo, hi)
    ax.yaxis.set_major_locator(MultipleLocator(15.0 if hi - lo <= 90.0 else 45.0 if hi - lo <= 180.0 else 90.0))
    ax.set_ylabel("phase of H1 [°]")

    ax = axes[3]
    ax.semilogx(f, np.where(excited, coherence, np.nan), color="C4", lw=0.9, label="coherence Xd -> Xs where the base is excited")
    ax.semilogx(f, np.where(excited, np.nan, coherence), color="C4", lw=0.6, alpha=0.35, label="elsewhere (H1 not drawn)")
    ax.axhline(COHERENT, color="0.4", ls=":", lw=1, label=f"{COHERENT:g}: H1 drawn solid above")
    ax.set_ylim(-0.02, 1.05)
    ax.set_ylabel("coherence [1]")
    ax.set_xlabel("frequency [Hz]")

    ticks = [x for x in FREQUENCY_TICKS if f.size and f[0] <= x <= top]
    for k, ax in enumerate(axes):
        ax.axvspan(*TEST_BAND_HZ, color="C0", alpha=0.08, zorder=0, label=band if k == 0 else None)
        ax.xaxis.set_major_locator(FixedLocator(ticks))
        ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _pos: f"{x:g}"))
        ax.xaxis.set_minor_locator(NullLocator())
        if ax.get_yscale() == "log":  # plain labels: the default 10^n ones go through mathtext, a third of the figure's cost
            ax.yaxis.set_major_locator(FixedLocator(log_ticks(*ax.get_ylim())))
            ax.yaxis.set_major_formatter(FuncFormatter(lambda y, _pos: f"{y:g}"))
            ax.yaxis.set_minor_locator(NullLocator())
        handles, labels = ax.get_legend_handles_labels()
        _dress(ax, handles, labels, lift=RAD_S_LIFT if k == 0 else 0.0)
    axes[0].set_xlim(max(f[0] if f.size else 0.1, 0.1), top)
    secondary = axes[0].secondary_xaxis("top", functions=(rad_s, hz))
    secondary.xaxis.set_major_locator(FixedLocator([w for w in RAD_S_TICKS if f.size and rad_s(f[0]) <= w <= rad_s(top)]))
    secondary.xaxis.set_major_formatter(FuncFormatter(lambda w, _pos: f"{w:g}"))
    secondary.xaxis.set_minor_locator(NullLocator())
    secondary.tick_params(labelsize=8)
    secondary.set_xlabel("angular frequency [rad/s]", fontsize=8, labelpad=2)
    fig.suptitle(
        f"{p.scenario}: spectra after the settle time ({p.settle_s:g} s)   {verdict(p.document)}\n"
        f"Welch, {nperseg} samples per segment ({fs / nperseg:.3g} Hz resolution), Hann window, 50 % overlap\n"
        "H1 = P_xd,xs / P_xd,xd: drawn where the base PSD is within 60 dB of its peak, solid where coherent (>= 0.5)",
        fontsize=10,
    )
    fig.subplots_adjust(left=0.1, right=0.97, bottom=0.06, top=0.845, hspace=0.38)
    return fig


DRAW = {SUMMARY_NAME: summary, SPECTRA_NAME: spectra}
"""How each picture is drawn: a :class:`Picture` to PNG bytes."""


def drawable(p: Picture) -> tuple[list[str], list[str]]:
    """The pictures ``p`` has enough samples for, in the order of :data:`PLOT_FILES`, and why any other is left out:
    a run without samples (stopped before its first control sample) gets neither, one too short for a spectrum only the summary."""
    if p.samples < 2:
        return [], [f"no plots: the run recorded {p.samples} samples"]
    if isinstance(p.spectra, str):
        return [SUMMARY_NAME], [f"no {SPECTRA_NAME}: {p.spectra}"]
    return [SUMMARY_NAME, SPECTRA_NAME], []


def write_plots(p: Picture, folder: Path) -> tuple[list[Path], list[str]]:
    """Draw and write ``summary.png`` and ``spectra.png`` of ``p`` into ``folder``; the files written and why any was not.

    A file that cannot be written raises :class:`twin.util.atomic.OutputError` (the files after it are not written).
    """
    names, skipped = drawable(p)
    written: list[Path] = []
    for name in names:
        png = DRAW[name](p)
        with atomic_file(folder / name) as fh:
            fh.write(png)
        written.append(folder / name)
    return written, skipped


__all__ = [
    "PLOT_FILES",
    "SUMMARY_NAME",
    "SPECTRA_NAME",
    "TEST_BAND_HZ",
    "Picture",
    "picture_of",
    "verdict",
    "headline",
    "summary",
    "spectra",
    "spectra_figure",
    "h1_limits",
    "phase_limits",
    "coherent_phase",
    "reliable",
    "rad_s",
    "hz",
    "drawable",
    "write_plots",
]
