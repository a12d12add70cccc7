"""The rig's frequency response from drive to response: the random identification drive, the H1 estimate with its
coherence, and the regularized inverse applied to a time signal.

* Identification drive: pink noise (PSD proportional to 1/f) in a band, random phases from a seed, faded in and out.
* H1 estimator (Welch, :func:`scipy.signal.welch` and :func:`scipy.signal.csd`: Hann window, 50 % overlap, mean
  removed per segment): ``H(f) = Pxy(f) / Pxx(f)`` (x the drive, y the response), coherence
  ``gamma2(f) = |Pxy|^2 / (Pxx Pyy)``.
* Inverse (Tikhonov): ``Hinv(f) = conj(H) / (|H|^2 + eps)`` inside the band where ``gamma2 >= min_coherence``, zero
  elsewhere; ``eps = regularization * max |H|^2`` over that part of the band (below the estimate's first bin above
  0 Hz, H and gamma2 are that bin's). Applied to a signal by an FFT of twice
  its length (zero padded: the inverse is non-causal, the padding keeps its pre-ringing from wrapping round), ``H``
  interpolated linearly (real and imaginary parts) onto the FFT's frequencies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft
from scipy import signal

MIN_SEGMENT = 256
MAX_SEGMENT = 16384


def segment_length(n: int) -> int:
    """Welch segment length for ``n`` samples: the largest power of two <= n / 4 (at least 7 averages at 50 % overlap),
    within [:data:`MIN_SEGMENT`, :data:`MAX_SEGMENT`] (and at most ``n``)."""
    length = MIN_SEGMENT
    while length * 2 <= n / 4 and length * 2 <= MAX_SEGMENT:
        length *= 2
    return min(length, n)


def fade(n: int, rate: float, ramp: float, end: bool = False) -> np.ndarray:
    """Half-cosine window over ``n`` samples at ``rate`` [Hz]: 0 to 1 over the first ``ramp`` [s] (with ``end``, also 1 to 0 over the last)."""
    t = np.arange(n) / rate
    w = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / ramp, 0.0, 1.0)) if ramp > 0 else np.ones(n)
    if end:
        w = w * w[::-1]
    return w


def pink_noise(n: int, rate: float, band: tuple[float, float], rms: float, seed: int, ramp: float) -> np.ndarray:
    """``n`` samples of pink noise (PSD proportional to 1/f) in ``band`` [Hz], RMS ``rms`` before the fades, random
    phases from ``np.random.default_rng(seed)``, faded in and out over ``ramp`` [s]."""
    f = sfft.rfftfreq(n, 1.0 / rate)
    amplitude = np.where((f >= band[0]) & (f <= band[1]) & (f > 0), 1.0 / np.sqrt(np.maximum(f, 1e-12)), 0.0)
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, f.size)
    x = sfft.irfft(amplitude * np.exp(1j * phases), n)
    x *= rms / float(np.sqrt(np.mean(x**2)))
    return x * fade(n, rate, ramp, end=True)


@dataclass(frozen=True)
class Frf:
    """An H1 estimate: frequencies [Hz], the complex response per unit drive, the coherence [1], how it was averaged."""

    f_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray
    nperseg: int
    averages: int


def estimate(drive: np.ndarray, response: np.ndarray, rate: float, nperseg: int) -> Frf:
    """H1 = Pxy / Pxx and the coherence of ``response`` on ``drive`` (both at ``rate`` [Hz]), Welch segments of ``nperseg``."""
    options = {"fs": rate, "window": "hann", "nperseg": nperseg, "noverlap": nperseg // 2, "detrend": "constant"}
    f, pxx = signal.welch(drive, **options)
    _, pyy = signal.welch(response, **options)
    _, pxy = signal.csd(drive, response, **options)
    with np.errstate(invalid="ignore", divide="ignore"):
        h = np.where(pxx > 0, pxy / pxx, 0.0)
        coherence = np.where((pxx > 0) & (pyy > 0), np.abs(pxy) ** 2 / (pxx * pyy), 0.0)
    averages = 1 + (drive.size - nperseg) // (nperseg - nperseg // 2)
    return Frf(f, h, np.clip(coherence, 0.0, 1.0), nperseg, averages)


def band_of(x: np.ndarray, rate: float, nperseg: int, floor: float) -> tuple[float, float]:
    """The band [Hz] of ``x``: from the lowest to the highest Welch frequency above 0 whose PSD is at least ``floor``
    times the peak PSD, widened by one bin on each side; from 0 Hz when the lowest is the first bin (content down to
    the resolution: a finite record, a fade-in)."""
    f, p = signal.welch(x, fs=rate, window="hann", nperseg=nperseg, noverlap=nperseg // 2, detrend="constant")
    above = np.flatnonzero((p >= floor * p[1:].max()) & (f > 0)) if p.size > 1 and p[1:].max() > 0 else np.array([], dtype=int)
    if above.size == 0:
        return 0.0, float(f[-1])
    return float(f[above[0] - 1]), float(f[min(above[-1] + 1, f.size - 1)])


@dataclass(frozen=True)
class Inverse:
    """The regularized inverse of an :class:`Frf` (see the module's description)."""

    frf: Frf
    band: tuple[float, float]
    min_coherence: float
    regularization: float
    epsilon: float

    def used(self, f: np.ndarray) -> np.ndarray:
        """Where the inverse is not zero, at frequencies ``f`` [Hz]: inside the band, coherence at least ``min_coherence``
        (below the first bin above 0 Hz, the first bin's)."""
        coherence = np.interp(f, self.frf.f_hz[1:], self.frf.coherence[1:])
        return (f >= self.band[0]) & (f <= self.band[1]) & (coherence >= self.min_coherence)

    def apply(self, x: np.ndarray, rate: float) -> np.ndarray:
        """``Hinv`` applied to the signal ``x`` (sampled at ``rate`` [Hz]): a drive [m] from a response. ``H`` below
        the first bin above 0 Hz is that bin's (the DC bin of a mean-removed estimate holds nothing)."""
        n = x.size
        m = sfft.next_fast_len(2 * n, real=True)
        f = sfft.rfftfreq(m, 1.0 / rate)
        fh, hh = self.frf.f_hz[1:], self.frf.h[1:]
        h = np.interp(f, fh, hh.real) + 1j * np.interp(f, fh, hh.imag)
        h_inv = np.where(self.used(f), np.conj(h) / (np.abs(h) ** 2 + self.epsilon), 0.0)
        return sfft.irfft(sfft.rfft(x, m) * h_inv, m)[:n]


def inverse(frf: Frf, band: tuple[float, float], regularization: float, min_coherence: float) -> Inverse:
    """The :class:`Inverse` of ``frf`` in ``band`` [Hz]; ValueError when no frequency of the band has the coherence."""
    used = (frf.f_hz > 0) & (frf.f_hz >= band[0]) & (frf.f_hz <= band[1]) & (frf.coherence >= min_coherence)
    if not used.any():
        raise ValueError(f"no frequency in {band[0]:g} to {band[1]:g} Hz has a coherence of at least {min_coherence:g}")
    epsilon = regularization * float(np.max(np.abs(frf.h[used]) ** 2))
    return Inverse(frf, band, min_coherence, regularization, epsilon)
