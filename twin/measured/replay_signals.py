"""The signals a replay plays and the frequency response it scores: :func:`drive` (the measured base motion as the
shaker's command), :func:`write_ride` (a ride file of it) and :func:`frf_errors` (the twin's Xs/Xd against the
record's), shared by the single-spring replay (:mod:`.replay`) and a network rig's (:mod:`.network_replay`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .channel_map import Measured

COHERENCE_MIN = 0.9
"""The FRF errors are taken over the frequencies where the measured Xd -> Xs coherence is at least this."""


EXCITED = 1e-3
"""... and the measured Xd's power is at least this fraction of its peak (and below half :data:`DRIVE_LOWPASS`)."""


def frf_errors(twin: dict[str, np.ndarray], measured: dict[str, np.ndarray], rate: float) -> dict[str, Any]:
    """Xs/Xd of the twin against the record's: magnitude and phase error over the band where the measured coherence >= :data:`COHERENCE_MIN`.

    Both FRFs are Welch estimates H = P_xd,xs / P_xd,xd (Hann segments of up to 4 s, half overlap) of each side's own
    Xd and Xs, compared where the base motion is excited (its power at least :data:`EXCITED` of its peak, below half
    :data:`DRIVE_LOWPASS`). Returns ``band_hz`` (the lowest and highest such frequency), ``bins``, ``magnitude_rms_db`` /
    ``magnitude_max_db`` (20 log10 |H_twin / H_measured|) and ``phase_rms_deg`` / ``phase_max_deg`` (the wrapped
    phase difference); ``{"bins": 0, "note": ...}`` when the record has no such band (no Xs, a base at rest).
    """
    from scipy.signal import coherence, csd, welch

    n = min(twin["t_s"].size, measured["t_s"].size)
    if "xs_m" not in measured or "xd_m" not in measured or n < 64:
        return {"bins": 0, "note": "the record has no Xs and Xd to compare"}
    nperseg = int(min(4 * rate, max(64, n // 4)))
    xd_m, xs_m = measured["xd_m"][:n], measured["xs_m"][:n]
    xd_t, xs_t = twin["xd_m"][:n], twin["xs_m"][:n]
    f, coh = coherence(xd_m, xs_m, fs=rate, nperseg=nperseg)
    _, pxy_m = csd(xd_m, xs_m, fs=rate, nperseg=nperseg)
    _, pxx_m = welch(xd_m, fs=rate, nperseg=nperseg)
    _, pxy_t = csd(xd_t, xs_t, fs=rate, nperseg=nperseg)
    _, pxx_t = welch(xd_t, fs=rate, nperseg=nperseg)
    excited = pxx_m >= EXCITED * np.max(pxx_m)  # where the base motion has power: elsewhere a high coherence of few segments is chance
    keep = (f > 0) & (f <= DRIVE_LOWPASS / 2) & excited & (coh >= COHERENCE_MIN) & (pxx_t > 0)
    if not keep.any():
        return {"bins": 0, "note": f"no frequency with a measured Xd -> Xs coherence >= {COHERENCE_MIN:g}"}
    ratio = (pxy_t[keep] / pxx_t[keep]) / (pxy_m[keep] / pxx_m[keep])
    mag_db = 20 * np.log10(np.abs(ratio))
    phase = np.degrees(np.angle(ratio))
    return {
        "band_hz": [float(f[keep][0]), float(f[keep][-1])],
        "bins": int(keep.sum()),
        "resolution_hz": float(rate / nperseg),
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
