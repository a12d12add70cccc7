"""``summary.png`` of a described network rig's run: one panel per part, not every spring on one.

Rows, top to bottom: the posts' commanded and achieved motion; the carrier (heave at its centre of mass, and its
pitch and roll where it has them, on a second axis in mrad); one panel per spring (its stroke with the bump stops
drawn, a levelling valve's dead band and the averaged height error it acts on, and the carrier above it); every gas
chamber's gauge pressure; every valve's opening. Time in seconds, the settle time shaded (the metrics ignore it),
load changes as dash-dotted lines, the verdict and the main metrics in the title.

Drawn from a :class:`SummaryDigest`: every n-th sample of the channels it draws (at most :data:`MAX_POINTS` per line),
gathered chunk by chunk as a streamed run goes, so the picture reads nothing back and holds a few thousand samples.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...util.atomic import save_figure
from ...util.units import PSI
from ..record.budget import decimated
from ..run_record import Run

MAX_POINTS = 4000
"""Samples drawn per line at most (every n-th: about four per pixel of the 1100-pixel-wide figure)."""


DRAWN = ("t_s", "xd_", "xs_", "xr_", "pitch_rad", "roll_rad", "levelling_error_", "p_", "valve_opening_")
"""The channel name prefixes the picture draws (``xd_`` also ``xd_cmd_``)."""


class SummaryDigest:
    """What the picture draws of a run handed over in chunks (:meth:`add`; ``before``: the run's samples before the
    chunk), in bounded memory: every n-th sample from t = 0 of the channels it draws, n = ceil(``n_samples`` /
    :data:`MAX_POINTS`) for the planned ``n_samples`` (a run that completes: the picture of its whole channels, bit for
    bit), and every 2^m-th, m growing as the samples come so that at most 2 x :data:`MAX_POINTS` are kept (a run that
    stops early: its samples at a few points per pixel, not the planned run's handful). ``samples``: how many came."""

    def __init__(self, n_samples: int) -> None:
        self.planned = n_samples
        self.stride = max(1, -(-n_samples // MAX_POINTS))
        self.parts: dict[str, list[np.ndarray]] = {}
        self.fine_stride = 1
        self.fine: dict[str, np.ndarray] = {}
        self.samples = 0

    @classmethod
    def of(cls, channels) -> SummaryDigest:
        """The digest of a run's whole ``channels``."""
        digest = cls(len(channels["t_s"]))
        digest.add(channels)
        return digest

    def add(self, channels, before: int | None = None) -> None:
        start = self.samples if before is None else before
        drawn = {name: np.asarray(values) for name, values in channels.items() if name.startswith(DRAWN)}
        for name, values in decimated(drawn, self.stride, start).items():
            self.parts.setdefault(name, []).append(values.copy())
        for name, values in decimated(drawn, self.fine_stride, start).items():
            self.fine[name] = np.concatenate([self.fine[name], values]) if name in self.fine else values.copy()
        while len(self.fine.get("t_s", ())) > 2 * MAX_POINTS:  # every other one kept: every 2^(m+1)-th sample from t = 0
            self.fine_stride *= 2
            self.fine = {name: values[::2] for name, values in self.fine.items()}
        self.samples = start + len(channels["t_s"])

    def channels(self) -> dict[str, np.ndarray]:
        if self.samples == self.planned:
            return {name: np.concatenate(parts) for name, parts in self.parts.items()}
        return dict(self.fine)


def draw_summary(run: Run, path: Path, digest: SummaryDigest | None = None) -> list[str]:
    """Draw ``run``'s ``summary.png`` into ``path`` from ``digest`` (default: that of its channels in memory); returns
    notes (why it was not drawn), [] when it was."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    digest = digest if digest is not None else SummaryDigest.of(run.result.channels)
    if digest.samples < 2:
        return [f"no summary.png: {digest.samples} sample(s), too few to draw"]
    ch = digest.channels()
    t = ch["t_s"]
    described = run.loaded.rig_description
    d = described.description
    springs = list(d.springs)
    chambers = [c for c, kind in described.network.chambers.items() if kind in ("springs", "volumes")]
    openings = [name for name in ch if name.startswith("valve_opening_")]
    rows = 2 + len(springs) + 1 + (1 if openings else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(11, 2.0 * rows + 0.8), sharex=True)
    settle = run.loaded.scenario.settle_time
    ax = axes[0]
    for p in d.posts:
        (line,) = ax.plot(t, ch[f"xd_{p}_m"] * 1e3, lw=1.0, label=f"{p} achieved")
        ax.plot(t, ch[f"xd_cmd_{p}_m"] * 1e3, lw=0.8, ls="--", color=line.get_color(), label=f"{p} commanded")
    ax.set_ylabel("post [mm]")
    ax.legend(fontsize=7, ncol=min(4, 2 * len(d.posts)), loc="upper right")
    ax = axes[1]
    ax.plot(t, ch["xs_m"] * 1e3, color="black", lw=1.0, label="heave (centre of mass)")
    ax.set_ylabel("carrier heave [mm]")
    angles = [name for name in ("pitch_rad", "roll_rad") if name in ch]
    if angles:
        twin_ax = ax.twinx()
        for name, colour in zip(angles, ("tab:red", "tab:purple"), strict=False):
            twin_ax.plot(t, ch[name] * 1e3, lw=0.9, color=colour, label=name.split("_")[0])
        low, high = twin_ax.get_ylim()
        if high - low < 0.1:  # an angle that stays at rounding noise: a scale of 0.1 mrad, not of 1e-11
            middle = 0.5 * (low + high)
            twin_ax.set_ylim(middle - 0.05, middle + 0.05)
        twin_ax.set_ylabel("angle [mrad]")
        twin_ax.legend(fontsize=7, loc="lower right")
    ax.legend(fontsize=7, loc="upper right")
    for i, s in enumerate(springs):
        ax = axes[2 + i]
        stroke = d.springs[s].stroke * 1e3
        ax.plot(t, ch[f"xr_{s}_m"] * 1e3, lw=1.0, color="tab:orange", label="stroke Xr")
        ax.plot(t, ch[f"xs_{s}_m"] * 1e3, lw=0.8, color="gray", label="carrier above it")
        for level in (-stroke, stroke):
            ax.axhline(level, color="tab:red", lw=0.8, ls=":")
        for v, spec in d.valves.items():
            if spec.kind == "levelling" and spec.spring == s:
                for level in (-spec.dead_band / 2 * 1e3, spec.dead_band / 2 * 1e3):
                    ax.axhline(level, color="tab:green", lw=0.8, ls="--")
                ax.plot(t, ch[f"levelling_error_{v}_m"] * 1e3, lw=0.8, color="tab:green", label=f"{v}: averaged error")
        hits = run.metrics.get(f"bumpstop_hits_{s}", 0)
        ax.set_ylabel(f"{s} [mm]")
        ax.text(0.01, 0.9, f"spring {s}: bump stops +-{stroke:.1f} mm (dotted), {hits} hit(s)", transform=ax.transAxes, fontsize=7, va="top")
        ax.legend(fontsize=7, loc="upper right")
    ax = axes[2 + len(springs)]
    pa = d.gas.ambient_pressure
    for c in chambers:
        ax.plot(t, (ch[f"p_{c}_pa"] - pa) / PSI, lw=0.9, label=c)
    ax.set_ylabel("pressure [psig]")
    ax.legend(fontsize=7, ncol=min(4, len(chambers)), loc="upper right")
    if openings:
        ax = axes[-1]
        for channel in openings:
            ax.plot(t, ch[channel] * 100, lw=0.9, label=channel.removeprefix("valve_opening_"))
        ax.set_ylabel("valve opening [%]")
        ax.set_ylim(-5, 105)
        ax.legend(fontsize=7, ncol=min(4, len(openings)), loc="upper right")
    loads = [e for e in run.result.events if e.name == "load_change"]
    for ax in axes:
        if settle > 0:
            ax.axvspan(t[0], min(settle, t[-1]), color="0.9", zorder=0)
        for event in loads:
            ax.axvline(event.time_s, color="tab:brown", lw=0.8, ls="-.")
        ax.grid(alpha=0.3)
    for event in loads:
        axes[1].annotate(
            event.detail.split(" on ")[0], (event.time_s, 1.0), xycoords=("data", "axes fraction"), fontsize=7, color="tab:brown", va="top"
        )
    axes[-1].set_xlabel("time [s]")
    m = run.metrics
    verdict = "PASSED" if run.passed else "FAILED"
    title = (
        f"{run.loaded.scenario.name} on rig {described.name} ({d.carrier.dof}), {run.loaded.scenario.controller.type}: {verdict}, "
        f"status {run.status}\nRMS heave {m['rms_xs_m'] * 1e3:.2f} mm, Wk-weighted acceleration {m['rms_as_wk_m_s2']:.3f} m/s^2, "
        f"{m['bumpstop_hits']} bump-stop hit(s)"
    )
    if settle > 0:
        title += f"; grey: settle time {settle:g} s (not in the metrics)"
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    plt.close(fig)
    if not np.isfinite(m["rms_xs_m"]):
        return ["summary.png: no sample after the settle time, the metrics are NaN"]
    return []
