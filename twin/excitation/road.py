"""ISO 8608 random road profiles, driven over at a constant speed."""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from ..rig.params import in_si
from ..util.schema import KeyedError
from .base import BLOCK, Excitation, Signal

Speed = Annotated[float, in_si("m/s")]
SpatialFrequency = Annotated[float, in_si("1/m")]

ISO8608_N0 = 0.1  # reference spatial frequency [cycles/m]
# Geometric-mean displacement PSD Gd(n0) of each road class [m^3]
ISO8608_GD_N0: dict[str, float] = {
    "A": 16e-6,
    "B": 64e-6,
    "C": 256e-6,
    "D": 1024e-6,
    "E": 4096e-6,
    "F": 16384e-6,
    "G": 65536e-6,
    "H": 262144e-6,
}
_ISO8608_DEFAULT_COMPONENTS = 2000


def iso8608_road(
    t,
    road_class: str,
    speed: float,
    seed,
    n_min: float = 0.011,
    n_max: float = 2.83,
    waviness: float = 2.0,
    n_components: int | None = None,
) -> Signal:
    """ISO 8608 random road profile as seen by a wheel driving at ``speed``.

    The displacement PSD is ``Gd(n) = Gd(n0) (n / n0)^(-waviness)`` with
    n0 = 0.1 cycles/m and ``Gd(n0)`` from :data:`ISO8608_GD_N0`. The profile
    is a sum of cosines ``sqrt(2 Gd(n_i) dn) cos(2 pi n_i speed t + phi_i)``
    at the midpoints n_i of ``n_components`` equal bins of width dn over
    [n_min, n_max], with phases phi_i uniform on [0, 2 pi) from
    ``np.random.default_rng(seed)``. Its variance is therefore
    ``sum Gd(n_i) dn``, the midpoint rule for the integral of Gd.

    Parameters
    ----------
    t : array_like
        Time [s]; the wheel is at road position ``speed * t``.
    road_class : str
        ISO 8608 class ``"A"`` to ``"H"`` (case-insensitive).
    speed : float
        Vehicle speed [m/s], > 0.
    seed : int or numpy seed
        Seed for the phases; the same seed gives the same road.
    n_min, n_max : float, optional
        Spatial frequency band [cycles/m], 0 < n_min < n_max.
    waviness : float, optional
        PSD exponent w [-].
    n_components : int, optional
        Number of cosines; default 2000. The profile repeats every
        ``n_components / (n_max - n_min)`` m (about 710 m by default).

    Returns
    -------
    x, v : ndarray
        Displacement [m] and analytic velocity [m/s].

    Raises
    ------
    ValueError
        On an unknown class (message lists the valid ones), ``speed <= 0``,
        ``n_min <= 0``, ``n_min >= n_max`` or ``n_components < 1``.
    """
    return iso8608_signal(road_class, speed, seed, n_min, n_max, waviness, n_components)(np.asarray(t, dtype=float))


def iso8608_signal(
    road_class: str,
    speed: float,
    seed,
    n_min: float = 0.011,
    n_max: float = 2.83,
    waviness: float = 2.0,
    n_components: int | None = None,
    track: int = 0,
    coherence: float = 1.0,
) -> Callable[[np.ndarray], Signal]:
    """:func:`iso8608_road` as a function of time ``t`` [s] -> (x [m], v [m/s]), its spectrum and phases drawn once
    (so a long run's road is generated block by block, the same values). Parameters and errors as there.

    ``track`` > 0 with ``coherence`` < 1: another wheel track of the same road, its coherence with track 0 equal to
    ``coherence`` (gamma, 0..1, at every spatial frequency): each cosine keeps its amplitude (the same PSD) and its
    phase moves by ``delta_i`` drawn uniform on [-D, D] with ``sin(D) / D = gamma`` (so ``E[exp(j delta)] = gamma``;
    D = pi: an independent track), from ``np.random.default_rng((seed, track))``."""
    key = str(road_class).upper()
    if key not in ISO8608_GD_N0:
        raise ValueError(f"unknown ISO 8608 road class {road_class!r}; valid classes: {', '.join(ISO8608_GD_N0)}")
    if speed <= 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    if not 0 < n_min < n_max:
        raise ValueError(f"need 0 < n_min < n_max [cycles/m], got n_min={n_min}, n_max={n_max}")
    n = _ISO8608_DEFAULT_COMPONENTS if n_components is None else int(n_components)
    if n < 1:
        raise ValueError(f"n_components must be >= 1, got {n_components}")
    dn = (n_max - n_min) / n
    n_i = n_min + dn * (np.arange(n) + 0.5)
    gd = ISO8608_GD_N0[key] * (n_i / ISO8608_N0) ** (-waviness)
    phases = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, n)
    if track > 0 and coherence < 1.0:
        if not 0.0 <= coherence:
            raise ValueError(f"coherence must lie in 0..1, got {coherence}")
        from scipy.optimize import brentq  # here: twin check loads no scipy.optimize (tests/test_startup_imports.py)

        half_width = np.pi if coherence == 0.0 else float(brentq(lambda d: np.sinc(d / np.pi) - coherence, 1e-12, np.pi))
        phases = phases + np.random.default_rng((int(seed), int(track))).uniform(-half_width, half_width, n)
    return EquispacedCosines(
        omega0=2.0 * np.pi * n_i[0] * speed,
        d_omega=2.0 * np.pi * dn * speed,
        amplitude=np.sqrt(2.0 * gd * dn),
        phase=phases,
    )


class EquispacedCosines:
    """``x = sum_i a_i cos(w_i t + phi_i)`` with ``w_i = omega0 + i d_omega``, and dx/dt, at times ``t``: call it.

    Splitting the index as i = p K + q (K ~ sqrt(N)) factors
    ``exp(j w_i t) = exp(j (omega0 + p K d_omega) t) * exp(j q d_omega t)``, so
    each time sample needs only about 2 sqrt(N) complex powers (``np.vander``)
    and the O(N) remainder is a matrix product, instead of N cosines. The
    coefficients are set up once; the times are taken :data:`~.base.BLOCK` at a time.
    """

    def __init__(self, omega0: float, d_omega: float, amplitude: np.ndarray, phase: np.ndarray) -> None:
        n = amplitude.size
        self.omega0, self.d_omega = omega0, d_omega
        self.k = k = int(np.ceil(np.sqrt(n)))
        self.p = p = -(-n // k)
        c = np.zeros(p * k, dtype=complex)
        c[:n] = amplitude * np.exp(1j * phase)
        omega = omega0 + d_omega * np.arange(p * k)
        # Columns: p blocks of displacement coefficients, then p blocks for the
        # velocity (d/dt multiplies each term by j w_i); Re(...) gives x and v.
        self.coef = np.concatenate([c, 1j * omega * c]).reshape(2 * p, k).T  # (k, 2p)

    def __call__(self, t: np.ndarray) -> Signal:
        k, p, d_omega, omega0, coef = self.k, self.p, self.d_omega, self.omega0, self.coef
        flat = np.asarray(t, dtype=float).ravel()
        x = np.empty_like(flat)
        v = np.empty_like(flat)
        for start in range(0, flat.size, BLOCK):
            tc = flat[start : start + BLOCK]
            inner = np.vander(np.exp(1j * d_omega * tc), k, increasing=True)  # (L, k)
            outer = np.exp(1j * omega0 * tc)[:, None] * np.vander(np.exp(1j * k * d_omega * tc), p, increasing=True)  # (L, p)
            blocks = (inner @ coef).reshape(tc.size, 2, p)
            xv = np.einsum("lsp,lp->sl", blocks, outer).real
            x[start : start + BLOCK] = xv[0]
            v[start : start + BLOCK] = xv[1]
        return x.reshape(np.shape(t)), v.reshape(np.shape(t))


class RoadExcitation(Excitation):
    """ISO 8608 random road profile driven over at ``speed``."""

    type: Literal["iso8608"]
    road_class: Literal["A", "B", "C", "D", "E", "F", "G", "H"] = Field(
        ..., description="ISO 8608 class A-H: Gd(n0) = 16·4^k × 10⁻⁶ m³ at n0 = 0.1 cycles/m (k = 0 for A)"
    )
    speed: Speed = Field(..., gt=0, description="[m/s] vehicle speed")
    n_min: SpatialFrequency = Field(0.011, gt=0, description="[cycles/m] lowest spatial frequency of the profile")
    n_max: SpatialFrequency = Field(2.83, gt=0, description="[cycles/m] highest spatial frequency of the profile")
    waviness: float = Field(2.0, gt=0, description="[1] PSD exponent w: Gd(n) = Gd(n0) (n / n0)^-w")
    coherence: float = Field(
        1.0, ge=0, le=1, description="[1] coherence of a network rig's other wheel tracks with its left one (1: one road under every track)"
    )

    @model_validator(mode="after")
    def _band(self):
        if self.n_max <= self.n_min:
            raise KeyedError("n_max", f"expected a spatial frequency above n_min ({self.n_min:g} cycles/m), got {self.n_max:g} cycles/m")
        return self

    def _signal(self, seed, base_dir):
        return iso8608_signal(self.road_class, self.speed, seed, self.n_min, self.n_max, self.waviness)

    def _track_signal(self, seed, base_dir, track: int):
        return iso8608_signal(self.road_class, self.speed, seed, self.n_min, self.n_max, self.waviness, track=track, coherence=self.coherence)

    def words(self) -> str:
        return f"ISO 8608 class {self.road_class} road at {self.speed:g} m/s"
