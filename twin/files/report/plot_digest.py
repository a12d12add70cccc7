"""What a run's pictures need, gathered chunk by chunk as the run goes (:class:`PlotDigest`), so drawing them at the
end reads nothing back and holds no whole channel, whatever the run's duration.

* The **min/max envelope** of each plotted line (:class:`Envelope`), a two-level reduction: the samples are cut
  into blocks of a size fixed before the run (from its scheduled sample count: :func:`block_size`), each block
  kept as its minimum and maximum (value, time, first occurrence); at the end the blocks are grouped into
  :data:`ENVELOPE_BINS` bins of whole blocks (fewer when the run stopped early) and each bin gives its minimum and
  maximum in time order, with the samples of the last, incomplete block as one more bin. Every peak is kept, and the
  result does not depend on how the samples were chunked (:func:`envelope` is the same reduction of a whole array).
* The **Welch averages** of Xd and Xs after the settle time (:class:`WelchSums`): the samples are kept while
  there are fewer than ``4 * MAX_SEGMENT`` (then the segment length depends on their count:
  :func:`segment_length`); past that the segment length is :data:`MAX_SEGMENT`
  for good, and each complete segment's periodogram is added to running sums, the samples dropped. The result is
  :func:`welch`'s estimate of the whole window (same segments, window, overlap) to floating-point rounding.
* The **bump-stop hits**: the time and Xr [m] of the first sample at or after each ``bumpstop_hit`` event.
* The count of samples and the last sample's time [s].

Units are the channels' own (SI); the pictures scale them for display.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

ENVELOPE_BINS = 1500  # min/max pairs per line: about two per pixel column of the summary's panels
OVERSAMPLE = 4  # blocks per bin of a run that lasts its scheduled duration: a run stopped at a quarter still gets every bin
MIN_SPECTRUM_SAMPLES = 256  # fewer samples after the settle time give no useful Welch estimate
MAX_SEGMENT = 2**14  # Welch segment cap [samples]: 0.06 Hz resolution at 1 kHz
LINES = ("xd_cmd_m", "xd_m", "xs_m", "xr_m", "as_m_s2", "ps_pa", "pr_pa", "valve_voltage_v", "valve_opening")
"""The channels the summary draws as lines."""


def block_size(samples: int, bins: int = ENVELOPE_BINS) -> int:
    """Samples per envelope block of a run scheduled to record ``samples`` samples: ``OVERSAMPLE`` blocks per bin."""
    return max(1, samples // (bins * OVERSAMPLE))


class Envelope:
    """Per-block minima and maxima of one or more channels sharing a time axis, added chunk by chunk (:meth:`add`)."""

    def __init__(self, names: Iterable[str], block: int) -> None:
        self.names, self.block = list(names), int(block)
        self.samples = 0
        self.tail_t = np.empty(0)  # the samples of the incomplete block
        self.tail = {name: np.empty(0) for name in self.names}
        # per channel, per complete block: (min value, its time, max value, its time), in per-chunk arrays
        self.blocks: dict[str, list[tuple[np.ndarray, ...]]] = {name: [] for name in self.names}

    def add(self, t: np.ndarray, channels: dict[str, np.ndarray]) -> None:
        """One chunk: times ``t`` [s] and the values of every channel of :attr:`names`."""
        if not t.size:
            return
        self.samples += t.size
        tt = np.concatenate([self.tail_t, t])
        whole = tt.size // self.block * self.block
        rows = np.arange(whole // self.block)[:, None]
        tb = tt[:whole].reshape(-1, self.block)
        for name in self.names:
            y = np.concatenate([self.tail[name], channels[name]])
            if whole:
                yb = y[:whole].reshape(-1, self.block)
                i, k = yb.argmin(axis=1)[:, None], yb.argmax(axis=1)[:, None]
                self.blocks[name].append((yb[rows, i][:, 0], tb[rows, i][:, 0], yb[rows, k][:, 0], tb[rows, k][:, 0]))
            self.tail[name] = y[whole:].copy()
        self.tail_t = tt[whole:].copy()

    def line(self, name: str, bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
        """Times [s] and values of ``name``'s envelope: each bin's minimum and maximum in time order, no time twice."""
        parts = self.blocks[name]
        vmin, tmin, vmax, tmax = (np.concatenate([p[c] for p in parts]) if parts else np.empty(0) for c in range(4))
        group = max(1, vmin.size // bins)  # blocks per bin
        full = vmin.size // group * group
        pieces = [
            _pairs(*(a[:full].reshape(-1, group) for a in (vmin, tmin, vmax, tmax))),
            _pairs(*(a[full:].reshape(1, -1) for a in (vmin, tmin, vmax, tmax))),  # the blocks after the last whole bin
            _pairs(*(a.reshape(1, -1) for a in (self.tail[name], self.tail_t) * 2)),  # the incomplete block's samples
        ]
        t, y = np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])
        keep = np.concatenate([[True], np.diff(t) > 0]) if t.size else np.empty(0, dtype=bool)
        return t[keep], y[keep]


def _pairs(vmin: np.ndarray, tmin: np.ndarray, vmax: np.ndarray, tmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row's (bin's) minimum and maximum (first occurrences), in time order: times and values, two per row."""
    if not vmin.size:
        return np.empty(0), np.empty(0)
    rows = np.arange(vmin.shape[0])
    i, k = vmin.argmin(axis=1), vmax.argmax(axis=1)
    t_lo, y_lo, t_hi, y_hi = tmin[rows, i], vmin[rows, i], tmax[rows, k], vmax[rows, k]
    first = t_lo <= t_hi
    t = np.stack([np.where(first, t_lo, t_hi), np.where(first, t_hi, t_lo)], axis=1).ravel()
    y = np.stack([np.where(first, y_lo, y_hi), np.where(first, y_hi, y_lo)], axis=1).ravel()
    return t, y


def envelope(t: np.ndarray, y: np.ndarray, bins: int = ENVELOPE_BINS, block: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` thinned to the minimum and maximum of each bin, in time order (every peak kept): :class:`Envelope`'s
    reduction of the whole array at once (``block``: samples per block, default :func:`block_size` of ``y.size``)."""
    env = Envelope(["y"], block_size(y.size, bins) if block is None else block)
    env.add(np.asarray(t, dtype=float), {"y": np.asarray(y, dtype=float)})
    return env.line("y", bins)


def segment_length(samples: int) -> int:
    """Welch segment length for ``samples`` samples after the settle time: the largest power of two up to a quarter of
    them, at most :data:`MAX_SEGMENT` (at least :data:`MIN_SPECTRUM_SAMPLES` samples: 64)."""
    return min(MAX_SEGMENT, 2 ** int(math.log2(samples // 4)))


def periodograms(x: np.ndarray, y: np.ndarray, nperseg: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Sums over the Welch segments of ``x`` and ``y`` (``nperseg`` samples, 50 % overlap, from the first sample; Hann
    window, each segment's mean removed) of ``|X|²``, ``|Y|²`` and ``conj(X) Y``, and the number of segments."""
    starts = np.arange(0, x.size - nperseg + 1, nperseg // 2)
    if not starts.size:
        bins = nperseg // 2 + 1
        return np.zeros(bins), np.zeros(bins), np.zeros(bins, dtype=complex), 0
    window = np.hanning(nperseg + 1)[:-1]  # periodic Hann, as scipy's default
    index = starts[:, None] + np.arange(nperseg)
    segments_x, segments_y = x[index], y[index]
    fx = np.fft.rfft((segments_x - segments_x.mean(axis=1, keepdims=True)) * window, axis=1)
    fy = np.fft.rfft((segments_y - segments_y.mean(axis=1, keepdims=True)) * window, axis=1)
    return np.sum(np.abs(fx) ** 2, axis=0), np.sum(np.abs(fy) ** 2, axis=0), np.sum(np.conj(fx) * fy, axis=0), starts.size


def densities(sums: tuple[np.ndarray, np.ndarray, np.ndarray, int], fs: float, nperseg: int):
    """Frequencies [Hz] and the one-sided densities Pxx, Pyy [unit²/Hz], Pxy from :func:`periodograms`' sums (scipy's scaling)."""
    sxx, syy, sxy, count = sums
    window = np.hanning(nperseg + 1)[:-1]
    scale = np.full(sxx.size, 2.0 / (fs * np.sum(window**2)))
    scale[0] /= 2
    if nperseg % 2 == 0:
        scale[-1] /= 2
    return np.fft.rfftfreq(nperseg, 1.0 / fs), sxx / count * scale, syy / count * scale, sxy / count * scale


def welch(x: np.ndarray, y: np.ndarray, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Frequencies [Hz] and the one-sided Welch densities Pxx, Pyy [unit²/Hz] and Pxy (Hann window, 50 % overlap, each segment's
    mean removed), as ``scipy.signal.welch`` / ``csd`` give them with their defaults (``tests/test_run_report.py`` holds
    them to it). NumPy only: every run with pictures draws a spectrum, and scipy.signal costs 0.95 s to import on
    scipy 1.17 (it pulls in scipy.stats, measured), more than drawing both pictures."""
    return densities(periodograms(x, y, nperseg), fs, nperseg)


class WelchSums:
    """The Welch estimate of Xd and Xs [m] after the settle time, added chunk by chunk (:meth:`add`) in bounded memory."""

    KEEP = 4 * MAX_SEGMENT
    """Samples after the settle time kept whole: from there on the segment length is :data:`MAX_SEGMENT` whatever follows."""

    def __init__(self) -> None:
        self.samples = 0  # after the settle time
        self.x: list[np.ndarray] = []  # the samples not yet in a summed segment (all of them below KEEP)
        self.y: list[np.ndarray] = []
        self.sums: tuple[np.ndarray, np.ndarray, np.ndarray, int] | None = None  # once past KEEP

    def add(self, x: np.ndarray, y: np.ndarray) -> None:
        """The chunk's samples after the settle time (copied)."""
        if not x.size:
            return
        self.samples += x.size
        self.x.append(np.array(x, dtype=float))
        self.y.append(np.array(y, dtype=float))
        if self.samples < self.KEEP:
            return
        xx, yy = np.concatenate(self.x), np.concatenate(self.y)
        sums = periodograms(xx, yy, MAX_SEGMENT)
        done = sums[3] * (MAX_SEGMENT // 2)  # the samples before the next segment's start
        self.x, self.y = [xx[done:]], [yy[done:]]
        if self.sums is None:
            self.sums = sums
        else:
            self.sums = (self.sums[0] + sums[0], self.sums[1] + sums[1], self.sums[2] + sums[2], self.sums[3] + sums[3])

    def estimate(self, fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """Frequencies [Hz], Pxx, Pyy [m²/Hz], Pxy and the segment length, for at least :data:`MIN_SPECTRUM_SAMPLES` samples."""
        if self.sums is None:
            nperseg = segment_length(self.samples)
            return (*welch(np.concatenate(self.x), np.concatenate(self.y), fs, nperseg), nperseg)
        return (*densities(self.sums, fs, MAX_SEGMENT), MAX_SEGMENT)


class PlotDigest:
    """Everything :mod:`twin.files.report.run_plots` draws of a run, from its chunks (:meth:`add`, a run's :data:`twin.run.simulation.Sink`
    shape); ``samples``: the run's scheduled sample count (sets the envelope's block size), ``settle_time_s`` [s]."""

    def __init__(self, samples: int, settle_time_s: float, bins: int = ENVELOPE_BINS) -> None:
        self.settle, self.bins = settle_time_s, bins
        self.envelope = Envelope(LINES, block_size(samples, bins))
        self.welch = WelchSums()
        self.first_t: list[float] = []  # the times of the run's first two samples (its sample rate)
        self.t_end = 0.0
        self.hits: list[tuple[float, float]] = []  # (time [s], Xr [m]) of the sample at or after each bump-stop hit
        self.pending: list[float] = []  # hits after the samples so far
        self.previous: tuple[np.ndarray, np.ndarray] | None = None  # the last chunk's t and Xr (a hit handed over a chunk late)

    @property
    def samples(self) -> int:
        return self.envelope.samples

    def add(self, channels: dict[str, np.ndarray], events: Iterable = ()) -> None:
        """One chunk of the run's samples (``{name: values}``, SI) and the events handed over with it."""
        t = channels["t_s"]
        xr = channels["xr_m"]
        for event in events:
            if event.name != "bumpstop_hit":
                continue
            if self.previous is not None and event.time_s <= self.previous[0][-1]:
                at = int(np.searchsorted(self.previous[0], event.time_s))
                self.hits.append((float(self.previous[0][at]), float(self.previous[1][at])))
            else:
                self.pending.append(event.time_s)
        if not t.size:
            return
        while self.pending and self.pending[0] <= t[-1]:
            at = int(np.searchsorted(t, self.pending.pop(0)))
            self.hits.append((float(t[at]), float(xr[at])))
        if len(self.first_t) < 2:
            self.first_t += [float(v) for v in t[: 2 - len(self.first_t)]]
        self.t_end = float(t[-1])
        self.envelope.add(t, channels)
        w = t >= self.settle
        self.welch.add(channels["xd_m"][w], channels["xs_m"][w])
        self.previous = (t.copy(), xr.copy())

    def hit_marks(self) -> tuple[np.ndarray, np.ndarray]:
        """Times [s] and Xr [m] of the bump-stop hits (a hit after the last sample: at the last sample)."""
        last = [] if self.previous is None else [(float(self.previous[0][-1]), float(self.previous[1][-1]))] * len(self.pending)
        marks = self.hits + last
        return np.array([m[0] for m in marks]), np.array([m[1] for m in marks])

    def line(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The envelope of the channel ``name`` (one of :data:`LINES`): times [s] and values (SI)."""
        return self.envelope.line(name, self.bins)

    def spectra(self) -> dict[str, np.ndarray] | str:
        """Welch PSDs of Xd and Xs [m²/Hz], H1 |Xs/Xd| [1] and its phase [deg] (of the cross spectrum P_xd,xs: negative,
        Xs lagging Xd; wrapped to ±180°) and the coherence after the settle time; a reason (str) when too few samples."""
        if self.welch.samples < MIN_SPECTRUM_SAMPLES:
            return f"{self.welch.samples} samples after the settle time, fewer than the {MIN_SPECTRUM_SAMPLES} a spectrum needs"
        fs = 1.0 / (self.first_t[1] - self.first_t[0])
        f, pxx, pyy, pxy, nperseg = self.welch.estimate(fs)
        with np.errstate(divide="ignore", invalid="ignore"):
            h1 = np.abs(pxy) / pxx
            coherence = np.abs(pxy) ** 2 / (pxx * pyy)
        phase_deg = np.degrees(np.angle(pxy))
        return {
            "f_hz": f,
            "pxx": pxx,
            "pyy": pyy,
            "h1": h1,
            "phase_deg": phase_deg,
            "coherence": coherence,
            "fs_hz": np.array(fs),
            "nperseg": np.array(nperseg),
        }


def digest_of(channels, events, settle_time_s: float, bins: int = ENVELOPE_BINS) -> PlotDigest:
    """The :class:`PlotDigest` of a run whose channels are whole (in memory): one chunk of them all."""
    digest = PlotDigest(len(channels["t_s"]), settle_time_s, bins)
    digest.add({name: channels[name] for name in ("t_s", *LINES)}, events)
    return digest


__all__ = ["PlotDigest", "Envelope", "WelchSums", "envelope", "welch", "digest_of", "block_size", "segment_length", "LINES"]
