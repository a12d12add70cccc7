"""Frequency responses and the second-order fit of Eq. 4.5 (thesis §4.2.3), for any record: numpy and scipy only.

:func:`frequency_response` is the whole-record DFT ratio Xs/Xd, :func:`fit_second_order` the least-squares
fit of Eq. 4.5 to it, :func:`smooth_response` its log-band averages for Bode plots. Used by the swept-sine
identification (:mod:`.sysid`), the linearization (:mod:`.linearize`) and the plots (:mod:`.plots`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares


def frequency_response(t: np.ndarray, xd: np.ndarray, xs: np.ndarray, band: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """H = DFT(Xs) / DFT(Xd) at the bins inside ``band`` [Hz]: frequencies [Hz], complex H.

    Both records are first corrected by the straight line through their start
    and end values (a carrier held off-centre by dry friction at the end
    otherwise leaks a step into the spectrum; for signals that start and end
    at zero this does nothing).
    """
    dt = float(t[1] - t[0])
    xd = _endpoint_detrend(np.asarray(xd, dtype=float))
    xs = _endpoint_detrend(np.asarray(xs, dtype=float))
    X = np.fft.rfft(xd)
    Y = np.fft.rfft(xs)
    f = np.fft.rfftfreq(len(xd), dt)
    sel = (f >= band[0]) & (f <= band[1]) & (np.abs(X) > 0)
    return f[sel], Y[sel] / X[sel]


def _endpoint_detrend(x: np.ndarray, n: int = 50) -> np.ndarray:
    a, b = x[:n].mean(), x[-n:].mean()
    return x - (a + (b - a) * np.linspace(0.0, 1.0, len(x)))


def second_order(omega: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Eq. 4.5 at s = j omega: (2 zeta wn s + wn^2) / (s^2 + 2 zeta wn s + wn^2)."""
    s = 1j * np.asarray(omega)
    return (2 * zeta * wn * s + wn**2) / (s**2 + 2 * zeta * wn * s + wn**2)


@dataclass
class Fit:
    """Second-order fit of a frequency response (Eq. 4.5)."""

    wn: float  # rad/s
    zeta: float  # 1
    rms_log_error: float  # RMS of the complex-log residual (ln-magnitude and phase [rad])
    peak_frequency: float  # rad/s, where |H| of the data is largest
    peak_magnitude: float  # 1

    @property
    def c(self) -> float:
        """C / M = 2 zeta wn [1/s] (the thesis's C of Table 5.2)."""
        return 2 * self.zeta * self.wn


def fit_second_order(f_hz: np.ndarray, h: np.ndarray) -> Fit:
    """Least-squares fit of Eq. 4.5 to ``h`` at ``f_hz`` (complex log, 1/f weights)."""
    omega = 2 * math.pi * np.asarray(f_hz, dtype=float)
    h = np.asarray(h, dtype=complex)
    weight = np.sqrt(1.0 / omega)
    weight /= np.sqrt(np.sum(weight**2))
    mag = np.abs(h)
    i_peak = int(np.argmax(mag))
    w0 = float(omega[i_peak])
    z0 = float(np.clip(1.0 / (2.0 * max(mag[i_peak], 1.01)), 0.02, 0.9))

    def residual(p):
        r = np.log(second_order(omega, math.exp(p[0]), math.exp(p[1])) / h)
        return np.concatenate([weight * r.real, weight * r.imag])

    def solve(zeta_start: float):
        return least_squares(
            residual,
            [math.log(w0), math.log(zeta_start)],
            bounds=([math.log(0.5), math.log(1e-3)], [math.log(200.0), math.log(5.0)]),
            x_scale=1.0,
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
        )

    best = min((solve(zeta_start) for zeta_start in (z0, 0.1, 0.3)), key=lambda sol: sol.cost)  # the first of equal costs
    return Fit(
        wn=math.exp(best.x[0]),
        zeta=math.exp(best.x[1]),
        rms_log_error=math.sqrt(best.cost),  # weights sum to 1 per component: sqrt(mean of |ln H_fit/H|^2 / 2)
        peak_frequency=w0,
        peak_magnitude=float(mag[i_peak]),
    )


def smooth_response(f: np.ndarray, h: np.ndarray, bands: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """Log-spaced band averages of a response (for Bode plots)."""
    edges = np.geomspace(f[0], f[-1] * (1 + 1e-9), bands + 1)
    idx = np.digitize(f, edges) - 1
    fc, hc = [], []
    for i in range(bands):
        sel = idx == i
        if sel.any():
            fc.append(float(np.exp(np.mean(np.log(f[sel])))))
            hc.append(complex(np.mean(h[sel])))
    return np.array(fc), np.array(hc)
