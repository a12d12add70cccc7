"""Continuous LTI helpers: realization, interconnection, norms, frequency response.

Systems are python-control :class:`control.StateSpace` objects at the public
surface. Every function here takes any *system*: a StateSpace, anything else
with ``A``, ``B``, ``C``, ``D`` attributes, or an ``(A, B, C, D)`` sequence
(read with :func:`abcd`). The numerical work is plain NumPy/SciPy, and the
``*_abcd`` variants return the four arrays, so code on the run path (the
synthesis a scenario triggers, the controllers' construction) does not pay for
importing python-control, which pulls in matplotlib and scipy.signal.
"""

from __future__ import annotations

import math

import numpy as np

ABCD = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def abcd(sys) -> ABCD:
    """``(A, B, C, D)`` of a system as 2-D float arrays."""
    m = (sys.A, sys.B, sys.C, sys.D) if hasattr(sys, "A") else tuple(sys)
    return tuple(np.atleast_2d(np.asarray(x, dtype=float)) for x in m)  # type: ignore[return-value]


def statespace(sys):
    """python-control StateSpace of a system (imports python-control)."""
    import control

    return control.ss(*abcd(sys))


def nstates(sys) -> int:
    return abcd(sys)[0].shape[0]


def poles(sys) -> np.ndarray:
    """Poles, sorted (:func:`numpy.sort_complex`)."""
    a = abcd(sys)[0]
    return np.sort_complex(np.linalg.eigvals(a)) if a.shape[0] else np.zeros(0, complex)


def is_stable(sys) -> bool:
    a = abcd(sys)[0]
    return bool(np.all(np.real(np.linalg.eigvals(a)) < 0)) if a.size else True


def frequency_response(sys, s: complex) -> np.ndarray:
    """Frequency response matrix ``C (sI - A)^-1 B + D`` at the complex frequency ``s``."""
    a, b, c, d = abcd(sys)
    return c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b) + d


def realize_abcd(model) -> ABCD:
    """Balanced controllable-canonical realization of a proper SISO ``(num, den)``."""
    from scipy.linalg import matrix_balance

    num, den = (np.asarray(x, dtype=float) for x in model)
    num, den = num / den[0], den / den[0]
    n = len(den) - 1
    if len(num) > n + 1:
        raise ValueError("improper transfer function")
    b = np.concatenate([np.zeros(n + 1 - len(num)), num])
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    bb = np.zeros((n, 1))
    bb[0, 0] = 1.0
    c = (b[1:] - den[1:] * b[0]).reshape(1, n)
    d = np.array([[b[0]]])
    m = np.block([[a, bb], [c, d]])
    _, (scale, _) = matrix_balance(m, permute=False, separate=True)
    t, ti = scale[:n], 1.0 / scale[:n]
    return ti[:, None] * a * t[None, :], ti[:, None] * bb, c * t[None, :], d


def realize(model):
    """StateSpace of :func:`realize_abcd`."""
    return statespace(realize_abcd(model))


def transfer_function(sys) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a SISO system, den monic: ``num = det(sI - A + BC) - det(sI - A) + D det(sI - A)``."""
    a, b, c, d = abcd(sys)
    den = np.real(np.poly(a))
    num = np.real(np.poly(a - b @ c)) - den + d[0, 0] * den
    num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
    return num, den


def closed_loop_abcd(p, k, n_meas: int = 1, n_con: int = 1) -> ABCD:
    """Lower linear fractional transformation ``F_l(P, K)`` (u = K v), written out; requires ``D22 = 0``."""
    a, b, c, d = abcd(p)
    nw, nz = b.shape[1] - n_con, c.shape[0] - n_meas
    b1, b2 = b[:, :nw], b[:, nw:]
    c1, c2 = c[:nz], c[nz:]
    d11, d12, d21, d22 = d[:nz, :nw], d[:nz, nw:], d[nz:, :nw], d[nz:, nw:]
    if np.any(d22 != 0):
        raise ValueError("closed_loop needs D22 = 0")
    ak, bk, ck, dk = abcd(k)
    acl = np.block([[a + b2 @ dk @ c2, b2 @ ck], [bk @ c2, ak]])
    bcl = np.vstack([b1 + b2 @ dk @ d21, bk @ d21])
    ccl = np.hstack([c1 + d12 @ dk @ c2, d12 @ ck])
    dcl = d11 + d12 @ dk @ d21
    return acl, bcl, ccl, dcl


def closed_loop(p, k, n_meas: int = 1, n_con: int = 1):
    """StateSpace of :func:`closed_loop_abcd` (independent of SB10AD's own closed loop)."""
    return statespace(closed_loop_abcd(p, k, n_meas, n_con))


def feedback_loop(plant, k):
    """Closed loop of a SISO plant (input F_d, output Xs) with ``F_d = K (0 - Xs)``; input r, output Xs."""
    ga, gb, gc, gd = abcd(plant)
    ka, kb, kc, kd = abcd(k)
    if np.any(gd != 0):
        raise ValueError("plant must be strictly proper")
    a = np.block([[ga - gb @ kd @ gc, gb @ kc], [-kb @ gc, ka]])
    b = np.vstack([gb @ kd, kb])
    c = np.hstack([gc, np.zeros((1, ka.shape[0]))])
    return statespace((a, b, c, np.zeros((1, 1))))


def scale_output(k, factor: float) -> ABCD:
    """``factor`` times the system's output (C and D scaled)."""
    a, b, c, d = abcd(k)
    return a, b, c * factor, d * factor


def hinf_norm(sys, tol: float = 1e-10) -> float:
    """H-infinity norm of a stable continuous system (slycot AB13DD, as python-control's ``norm``)."""
    from slycot import ab13dd

    a, b, c, d = abcd(sys)
    n = a.shape[0]
    return float(ab13dd("C", "I", "N", "D", n, b.shape[1], c.shape[0], a, np.eye(n), b, c, d, tol)[0])


def sweep_norm(sys, w_min: float = 1e-3, w_max: float = 1e5, n: int = 4000) -> tuple[float, float]:
    """Peak of the largest singular value on a log frequency grid, refined around the peak.

    An independent check of :func:`hinf_norm`: ``(peak, frequency [rad/s])``.
    """
    from scipy.optimize import minimize_scalar

    s = abcd(sys)

    def sigma(w: float) -> float:
        return float(np.linalg.svd(frequency_response(s, 1j * w), compute_uv=False)[0])

    grid = np.logspace(math.log10(w_min), math.log10(w_max), n)
    values = np.array([sigma(w) for w in grid])
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]
    res = minimize_scalar(lambda lw: -sigma(10.0**lw), bounds=(math.log10(lo), math.log10(hi)), method="bounded", options={"xatol": 1e-10})
    peak, w_peak = max((values[i], grid[i]), (-res.fun, 10.0**res.x))
    return float(peak), float(w_peak)


def tustin_poles(sys, dt: float) -> np.ndarray:
    """Poles (z-plane) of the Tustin discretization of ``sys`` at period ``dt`` [s]."""
    from .discrete import tustin

    return np.linalg.eigvals(tustin(*abcd(sys), dt)[0])


__all__ = [
    "ABCD",
    "abcd",
    "statespace",
    "nstates",
    "poles",
    "is_stable",
    "frequency_response",
    "realize",
    "realize_abcd",
    "transfer_function",
    "closed_loop",
    "closed_loop_abcd",
    "feedback_loop",
    "scale_output",
    "hinf_norm",
    "sweep_norm",
    "tustin_poles",
]
