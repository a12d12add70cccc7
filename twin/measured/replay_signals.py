"""The signals a replay plays and the frequency response it scores: :func:`drive` (the measured base motion as the
shaker's command), :func:`write_ride` (a ride file of it), :func:`transmissibility` (the twin's Xs/Xd and the
record's) and :func:`frf_errors` (the one against the other), shared by the single-spring replay (:mod:`.replay`) and a network rig's (:mod:`.network_replay`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .channel_map import Measured

COHERENCE_MIN = 0.9
"""The FRF errors are taken over the frequencies where the measured Xd -> Xs coherence is at least this."""


EXCITED = 1e-3
"""... and the measured Xd's power is at least this fraction of its peak (and below half :data:`DRIVE_LOWPASS`)."""


@dataclass(frozen=True)
class Transmissibility:
    """Xs/Xd of the record and of the twin against frequency (Welch H1 estimates, see :func:`transmissibility`)."""

    f_hz: np.ndarray
    measured: np.ndarray  # complex, H1 of the record's own Xd and Xs
    twin: np.ndarray  # complex, H1 of the twin's own Xd and Xs
    coherence: np.ndarray  # measured Xd -> Xs magnitude-squared coherence
    keep: np.ndarray  # bool: the band the two are compared over
    resolution_hz: float
    power_share: float  # of the measured Xd's power below half DRIVE_LOWPASS, the share inside the compared band


def transmissibility(
    twin: dict[str, np.ndarray], measured: dict[str, np.ndarray], rate: float, xd: str = "xd_m", xs: str = "xs_m"
) -> Transmissibility | None:
    """The twin's and the record's Xs/Xd (channels ``xs`` over ``xd``): H = P_xd,xs / P_xd,xd of each side's own
    channels (Hann segments of up to 4 s, half overlap), and the band they are compared over: where the base motion is
    excited (its power at least :data:`EXCITED` of its peak, below half :data:`DRIVE_LOWPASS`) and the measured
    coherence is at least :data:`COHERENCE_MIN`. None when the record lacks either channel or is too short."""
    from scipy.signal import coherence, csd, welch

    n = min(twin["t_s"].size, measured["t_s"].size)
    if xs not in measured or xd not in measured or xs not in twin or n < 64:
        return None
    nperseg = int(min(4 * rate, max(64, n // 4)))
    xd_m, xs_m = measured[xd][:n], measured[xs][:n]
    xd_t, xs_t = twin[xd][:n], twin[xs][:n]
    f, coh = coherence(xd_m, xs_m, fs=rate, nperseg=nperseg)
    _, pxy_m = csd(xd_m, xs_m, fs=rate, nperseg=nperseg)
    _, pxx_m = welch(xd_m, fs=rate, nperseg=nperseg)
    _, pxy_t = csd(xd_t, xs_t, fs=rate, nperseg=nperseg)
    _, pxx_t = welch(xd_t, fs=rate, nperseg=nperseg)
    excited = pxx_m >= EXCITED * np.max(pxx_m)  # where the base motion has power: elsewhere a high coherence of few segments is chance
    keep = (f > 0) & (f <= DRIVE_LOWPASS / 2) & excited & (coh >= COHERENCE_MIN) & (pxx_t > 0)
    below = (f > 0) & (f <= DRIVE_LOWPASS / 2)
    share = float(np.sum(pxx_m[keep]) / np.sum(pxx_m[below])) if np.sum(pxx_m[below]) > 0 else 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        return Transmissibility(f, pxy_m / pxx_m, pxy_t / pxx_t, coh, keep, float(rate / nperseg), share)


def frf_errors(twin: dict[str, np.ndarray], measured: dict[str, np.ndarray], rate: float, xd: str = "xd_m", xs: str = "xs_m") -> dict[str, Any]:
    """Xs/Xd of the twin against the record's (:func:`transmissibility`): magnitude and phase error over its band.

    Returns ``band_hz`` (the lowest and highest frequency of the band), ``bins``, ``resolution_hz``, ``power_share``
    (the share of the measured base motion's power inside the band: near 1 for a swept sine or a random road, small for
    a step, whose power sits where short Welch segments see no coherence),
    ``magnitude_rms_db`` / ``magnitude_max_db`` (20 log10 |H_twin / H_measured|) and ``phase_rms_deg`` /
    ``phase_max_deg`` (the wrapped phase difference); ``{"bins": 0, "note": ...}`` when the record has no such band
    (no Xs, a base at rest).
    """
    h = transmissibility(twin, measured, rate, xd, xs)
    if h is None:
        return {"bins": 0, "note": "the record has no Xs and Xd to compare"}
    if not h.keep.any():
        return {"bins": 0, "note": f"no frequency with a measured Xd -> Xs coherence >= {COHERENCE_MIN:g}"}
    ratio = h.twin[h.keep] / h.measured[h.keep]
    mag_db = 20 * np.log10(np.abs(ratio))
    phase = np.degrees(np.angle(ratio))
    return {
        "band_hz": [float(h.f_hz[h.keep][0]), float(h.f_hz[h.keep][-1])],
        "bins": int(h.keep.sum()),
        "resolution_hz": h.resolution_hz,
        "power_share": h.power_share,
        "magnitude_rms_db": float(np.sqrt(np.mean(mag_db**2))),
        "magnitude_max_db": float(np.max(np.abs(mag_db))),
        "phase_rms_deg": float(np.sqrt(np.mean(phase**2))),
        "phase_max_deg": float(np.max(np.abs(phase))),
    }


DRIVE_LOWPASS = 40.0
"""Hz: the measured Xd is low-passed (zero phase, 4th-order Butterworth) before it drives the shaker: above the rig's
motion (a 20 Hz servo) a displacement transducer's record is its noise, and played as motion that noise, differentiated
into the velocity feed-forward, would shake the table and dither the bag's dry friction as the rig's table never was."""


def drive(measured: Measured, name: str = "xd_m") -> np.ndarray:
    """The shaker's command [m]: the measured ``name`` (Xd; a post's ``xd_<post>_m``) low-passed at :data:`DRIVE_LOWPASS`
    (zero phase), unfiltered for a record too short to filter."""
    from scipy.signal import butter, sosfiltfilt

    xd = measured.channels[name]
    sos = butter(4, DRIVE_LOWPASS, fs=measured.rate, output="sos")
    return sosfiltfilt(sos, xd) if DRIVE_LOWPASS < measured.rate / 2 and xd.size > 60 else xd


def write_ride(path: Path, t_s: np.ndarray, x_m: np.ndarray, comment: str) -> None:
    """A ride file (what a ``ride_file`` excitation plays): ``# comment``, the header ``time_s,displacement_m``, one row per sample."""
    from ..util.atomic import write_bytes

    rows = "".join(f"{t!r},{x!r}\n" for t, x in zip(np.asarray(t_s).tolist(), np.asarray(x_m).tolist()))
    write_bytes(path, ("# " + comment.replace("\n", " ") + "\ntime_s,displacement_m\n" + rows).encode())
