"""A run's response in a few kilobytes, for the pictures that hold many runs side by side (``compare.png``, a
sweep's ``frf.png``): :func:`response_of` gives the transmissibility Xs/Xd against frequency and the last seconds of
Xs, Xr and the carrier acceleration, as plain data that travels from a worker and into a JSON cache unchanged.

* **Transmissibility** (:class:`Transmissibility`): the Welch H1 estimate H = P_xd,xs / P_xd,xd of the samples after
  the settle time, with the segments of ``spectra.png`` (:func:`.plot_digest.segment_length`, Hann, half overlap),
  up to :data:`F_MAX_HZ`. A bin is *coherent* where the Xd -> Xs magnitude-squared coherence is at least
  :data:`COHERENCE_MIN` and the base motion has at least :data:`EXCITED` of its peak power there: elsewhere the
  ratio is of noise. A sine or a sum of sines is coherent at its own frequencies only (a point each); a swept sine or
  a random road gives a curve. On a network rig Xs is the body's heave ``xs_m`` and Xd the mean of the posts'
  ``xd_<post>_m`` (equal motions of every post: the heave transmissibility; a road with a wheelbase delay mixes in
  pitch, and the coherence says how much).
* **Window** (:class:`Window`): the last :data:`WINDOW_S` of Xs [m], Xr [m] (on a network rig every spring's) and
  the carrier's (body's) acceleration As [m/s²], every ``stride``-th sample so that a trace has at most
  :data:`WINDOW_POINTS` points.

Units are SI throughout (the pictures scale them); sign conventions those of the channels (Xr = Xs - Xd, extension
positive).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .plot_digest import MIN_SPECTRUM_SAMPLES, segment_length, welch

COHERENCE_MIN = 0.9
"""A transmissibility bin counts (is drawn solid, is compared) where the Xd -> Xs coherence is at least this ..."""
EXCITED = 1e-3
"""... and the base motion's power is at least this fraction of its peak."""
BANDS_PER_OCTAVE = 24
"""A swept sine's ratio is averaged over bands this fine (the whole window's bins are 0.02-0.03 Hz apart)."""
F_MAX_HZ = 20.0
"""The highest frequency kept [Hz]: the shaker's servo bandwidth (SPEC: a 20 Hz servo); above it the base barely moves."""
WINDOW_S = 3.0
"""The time window kept of each run [s]: the last seconds, a few periods of the rig's 1-2 Hz resonance."""
TWO_PI = 2 * math.pi
WINDOW_POINTS = 1500
"""At most this many samples per trace of the window (about two per pixel column of a picture)."""


@dataclass(frozen=True)
class Transmissibility:
    """Xs/Xd against frequency: ``f_hz`` [Hz], ``magnitude`` [1], ``phase_deg`` [deg] (Xs lagging: negative),
    ``coherence`` [1] and ``coherent`` (the bins to believe: module docstring), ``resolution_hz`` [Hz]."""

    f_hz: list[float]
    magnitude: list[float]
    phase_deg: list[float]
    coherence: list[float]
    coherent: list[bool]
    resolution_hz: float
    output: str  # what Xs is: "Xs" or "body heave Xs"
    input: str  # what Xd is: "Xd" or "mean of the posts' Xd"
    method: str = "welch"  # "welch" or "sweep" (a curve over the bins), "lines" (at a sine's own frequencies)

    @property
    def coherent_bins(self) -> int:
        return sum(self.coherent)


@dataclass(frozen=True)
class Window:
    """The last seconds of a run: ``t_s`` [s] and ``traces`` {channel name: values (SI)}: ``xs_m``, ``as_m_s2`` and
    ``xr_m`` (a network rig: ``xr_<spring>_m`` of each spring)."""

    t_s: list[float]
    traces: dict[str, list[float]]


@dataclass(frozen=True)
class Response:
    """What :func:`response_of` keeps of one run; :meth:`as_dict` / :meth:`from_dict` for JSON."""

    transmissibility: Transmissibility | None
    window: Window | None
    why: str = ""  # why there is no transmissibility (too few samples, no base motion)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Response:
        h, w = data.get("transmissibility"), data.get("window")
        return cls(Transmissibility(**h) if h else None, Window(**w) if w else None, str(data.get("why", "")))


def _input_output(channels: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, str, str] | None:
    """(Xd, Xs, what Xs is, what Xd is) of a single-spring run or of a network rig (the mean of its posts' Xd)."""
    if "xd_m" in channels and "xs_m" in channels:
        return channels["xd_m"], channels["xs_m"], "Xs", "Xd"
    posts = [name for name in channels if name.startswith("xd_") and name.endswith("_m") and not name.startswith("xd_cmd_")]
    if posts and "xs_m" in channels:
        return np.mean([channels[name] for name in posts], axis=0), channels["xs_m"], "body heave Xs", "mean of the posts' Xd"
    return None


def excitation_lines_hz(excitation: Any) -> tuple[float, ...]:
    """The frequencies [Hz] of a sine or a sum of sines (``scenario.excitation``); () for any other excitation."""
    from ...excitation.sines import SineExcitation, SumOfSinesExcitation

    if isinstance(excitation, SineExcitation):
        return (excitation.frequency / TWO_PI,)
    if isinstance(excitation, SumOfSinesExcitation):
        return tuple(sorted({c.omega / TWO_PI for c in excitation.components_si()}))
    return ()


def _lines(xd: np.ndarray, xs: np.ndarray, t: np.ndarray, lines_hz: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Xs/Xd at each of ``lines_hz`` from Hann-windowed Fourier sums over the whole window, and each line's share of Xd's
    amplitude at the largest line (for :data:`EXCITED`)."""
    window = np.hanning(t.size)
    f = np.asarray(lines_hz)
    kernel = np.exp(-2j * np.pi * f[:, None] * (t - t[0])[None, :]) * window
    dx, ds = kernel @ (xd - xd.mean()), kernel @ (xs - xs.mean())
    with np.errstate(divide="ignore", invalid="ignore"):
        return f, ds / dx, np.abs(dx) / np.max(np.abs(dx))


def transmissibility(channels: dict[str, np.ndarray], settle_time_s: float, excitation: Any = None) -> Transmissibility | str:
    """Xs/Xd of a run's channels after ``settle_time_s``, or why there is none (str); ``excitation`` (the scenario's)
    chooses the estimate:

    * a sine or a sum of sines (:func:`excitation_lines_hz`): the ratio at each of its frequencies from Hann-windowed
      Fourier sums over every sample after the settle time (``method = "lines"``), free of the Welch bins' spacing,
      which would smear three sines 0.16 Hz apart into one curve; a line counts when Xd's amplitude there is at least
      sqrt(:data:`EXCITED`) of its largest line's;
    * a swept sine: the ratio of the whole window's spectra (Tukey window, ``method = "sweep"``; a sweep is not
      stationary, so Welch segments would each see other frequencies) over the bins where Xd's power is at least
      :data:`EXCITED` of its peak, averaged as an H1 over 1/:data:`BANDS_PER_OCTAVE` octave bands;
    * anything else (a road, a ride file, none given): the Welch H1 estimate (``method = "welch"``, module docstring).

    ``coherence`` is the Welch coherence for ``welch`` and NaN for the other two (one deterministic record has none).
    """
    from ...excitation.sines import SweptSineExcitation

    pair = _input_output(channels)
    if pair is None or "t_s" not in channels:
        return "the run has no Xd and Xs channels"
    xd, xs, output, given = pair
    t = channels["t_s"]
    after = t >= settle_time_s
    n = int(np.count_nonzero(after))
    if n < MIN_SPECTRUM_SAMPLES:
        return f"{n} samples after the settle time, fewer than the {MIN_SPECTRUM_SAMPLES} a transmissibility needs"
    xd, xs, t = xd[after], xs[after], t[after]
    if not np.ptp(xd) > 0:
        return "the base does not move after the settle time"
    fs = 1.0 / float(t[1] - t[0])
    lines = tuple(f for f in excitation_lines_hz(excitation) if f <= F_MAX_HZ)
    if lines:
        at, h, share = _lines(xd, xs, t, lines)
        ok = (share >= math.sqrt(EXCITED)) & np.isfinite(h)
        return _made(at, h, np.full(at.size, math.nan), ok, 1.0 / float(t[-1] - t[0]), output, given, "lines")
    if isinstance(excitation, SweptSineExcitation):
        from scipy.signal.windows import tukey

        taper = tukey(t.size, 0.1)
        dx, ds = np.fft.rfft((xd - xd.mean()) * taper), np.fft.rfft((xs - xs.mean()) * taper)
        f = np.fft.rfftfreq(t.size, 1.0 / fs)
        power = np.abs(dx) ** 2
        excited = (f > 0) & (f <= F_MAX_HZ) & (power >= EXCITED * np.max(power[(f > 0) & (f <= F_MAX_HZ)]))
        centres, h = _bands(f[excited], ds[excited] * np.conj(dx[excited]), power[excited])
        return _made(centres, h, np.full(centres.size, math.nan), np.isfinite(h), fs / t.size, output, given, "sweep")
    nperseg = segment_length(n)
    f, pxx, pyy, pxy = welch(xd, xs, fs, nperseg)
    keep = (f > 0) & (f <= F_MAX_HZ)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = pxy / pxx
        coherence = np.where(pxx * pyy > 0, np.abs(pxy) ** 2 / (pxx * pyy), 0.0)
    coherent = (coherence >= COHERENCE_MIN) & (pxx >= EXCITED * np.max(pxx)) & np.isfinite(h)
    return _made(f[keep], h[keep], coherence[keep], coherent[keep], fs / nperseg, output, given, "welch")


def _bands(f: np.ndarray, cross: np.ndarray, power: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """H1 over each 1/:data:`BANDS_PER_OCTAVE` octave band holding bins: sum(Xs conj(Xd)) / sum(|Xd|^2) of its bins, at
    the band's geometric centre [Hz]."""
    if not f.size:
        return np.empty(0), np.empty(0, dtype=complex)
    index = np.floor(np.log2(f / f[0]) * BANDS_PER_OCTAVE).astype(int)
    used = np.unique(index)
    centres = f[0] * 2.0 ** ((used + 0.5) / BANDS_PER_OCTAVE)
    h = np.array([cross[index == k].sum() / power[index == k].sum() for k in used])
    return centres, h


def _made(f, h, coherence, coherent, resolution: float, output: str, given: str, method: str) -> Transmissibility:
    finite = np.isfinite(h)
    magnitude = np.where(finite, np.abs(h), math.nan)
    phase = np.degrees(np.angle(np.where(finite, h, 0.0)))
    return Transmissibility(
        np.asarray(f, dtype=float).tolist(),
        magnitude.tolist(),
        phase.tolist(),
        np.asarray(coherence, dtype=float).tolist(),
        np.asarray(coherent, dtype=bool).tolist(),
        float(resolution),
        output,
        given,
        method,
    )


def window(channels: dict[str, np.ndarray], seconds: float = WINDOW_S, points: int = WINDOW_POINTS) -> Window | None:
    """The last ``seconds`` of Xs, Xr (every spring's on a network rig) and As, at most ``points`` samples each; None
    for a run without those channels."""
    t = channels.get("t_s")
    if t is None or not t.size or "xs_m" not in channels:
        return None
    names = [
        "xs_m",
        *(["xr_m"] if "xr_m" in channels else sorted(n for n in channels if n.startswith("xr_") and n.endswith("_m") and "dot" not in n)),
    ]
    names += ["as_m_s2"] if "as_m_s2" in channels else []
    start = int(np.searchsorted(t, t[-1] - seconds))
    stride = max(1, -(-(t.size - start) // points))
    return Window(t[start::stride].tolist(), {name: channels[name][start::stride].tolist() for name in names})


def response_of(channels: dict[str, np.ndarray], settle_time_s: float, excitation: Any = None) -> Response:
    """The :class:`Response` of a run's channels (``Run.channels``; ``excitation``: as :func:`transmissibility`)."""
    h = transmissibility(channels, settle_time_s, excitation)
    return Response(h if isinstance(h, Transmissibility) else None, window(channels), h if isinstance(h, str) else "")


__all__ = ["COHERENCE_MIN", "EXCITED", "excitation_lines_hz", "Response", "Transmissibility", "Window", "response_of", "transmissibility", "window"]
