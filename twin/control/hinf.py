"""H-infinity mixed-sensitivity design of thesis §5.1, and the H-infinity valve controller.

Models and weights, exactly as printed (SI: displacements in m, force in N):

* nominal plant, Xs/F_d (Eq. 5.12): ``Gn = (-1/230) / (s^2 + 5.22 s + 96.43)``
* bounding plants (Eqs. 5.13-5.14): ``Gu = (-2.8/230) / (s^2 + 5.2 s + 134)``,
  ``Gl = (-0.75/230) / (s^2 + 6 s + 109.4)``
* disturbance model Xs/Xd, closed valve, 0.7 in (Eq. 5.28):
  ``Gd = (2.74 s + 131.9) / (s^2 + 2.74 s + 131.9)``
* performance weight (Eq. 5.21, Eq. 5.19 with n = 3, M = 10, A = 0.015,
  w_b = 2 pi 10 rad/s): ``W1 = (0.1 s^3 + 40.61 s^2 + 5497 s + 248100) /
  (s^3 + 46.49 s^2 + 720.3 s + 3721)``
* control weight (§5.1.3): ``W2 = 1/287`` (287 N, the largest valve force).

Generalized plant (Eq. 5.5): inputs ``[r, w = Xd, u = F_d]``, outputs
``[z1 = W1 e, z2 = W2 u, v = e]`` with ``e = r - Xs``, ``Xs = Gn u + Gd w``;
the controller closes ``u = K(s) v``, so the weighted closed loop is Eq. 5.11,
``[[W1 S, -W1 S Gd], [W2 K S, -W2 K S Gd]]`` with ``S = 1/(1 + Gn K)``.
Realization: Gn (2 states) + Gd (2) + W1 (3) = 7 states, so the controller is
7th order, as the thesis's K(s) (5.29).

Synthesis (:func:`synthesize`), with python-control's ``hinfsyn`` (slycot
SB10AD) and a certified gamma iteration:

1. ``control.hinfsyn(P, 1, 1)`` (:func:`hinfsyn_check`). For this plant its
   gamma (about 73) is *not* achieved: SB10AD's built-in bisection (JOB = 3)
   accepts a level when the closed loop is stable, and near the optimum the
   X-Riccati equation is nearly singular (reciprocal condition ~1e-18), so it
   accepts inadmissible levels. Its controller is still good: the closed-loop
   norm, recomputed, is 133.6.
2. Certified bisection (:func:`synthesize`, the controller used): SB10AD in
   its fixed-gamma mode (JOB = 4) at trial levels, a level accepted only if the
   controller exists, the closed loop is stable and its H-infinity norm,
   recomputed independently (AB13DD), does not exceed the level. It starts
   from the bound below and ends at gamma = 131.89 for ``gamma_tol = 1e-3``
   (closed-loop norm 131.83).
3. A pointwise lower bound (:func:`gamma_lower_bound`): the closed loop of
   (5.11) is rank one at every frequency, so no controller does better than
   ``max_w sqrt(1 + |Gd|^2) |W1| |W2/Gn| / sqrt(|W1|^2 + |W2/Gn|^2)`` =
   131.79 (at 11.34 rad/s, the Gd resonance). The certified gamma is within
   0.1 % of it: the design is optimal, and the peak of the weighted closed loop
   is set by the fixed Gd resonance, not by the controller.

The thesis's K(s) (5.29) is this design: synthesized at gamma = 131.84 (0.04 %
above the optimum) every printed coefficient is reproduced within 0.3 %
except two. The s^2 coefficient of N_k (printed -9.452e7, re-synthesized
-1.0e8) passes through zero near the optimum and moves by tens of percent per
0.01 of gamma. The constant term is printed 7.01e11 and re-synthesized
7.03e10: a factor-ten misprint. With 7.01e10 the thesis's controller gives a
closed-loop norm of 131.81 (optimal); as printed, 229, with |S Gd| above the
open-loop |Gd| (it still stabilizes Gn, Gu and Gl). Both are selectable:
``"thesis"`` (as printed) and ``"thesis_corrected"``.

Sign convention: ``F_d = K(s) e``, ``e = r - Xs``, r = 0 (Eqs. 5.2-5.4), with
``F_d`` positive pushing the carrier down (Eq. 4.4, hence Gn's negative gain).

Run time: :class:`HinfController` drives the valve with the H-infinity force
alone, ``F_d = K(s) (0 - Xs)`` from the measured carrier displacement, made a
voltage by :class:`~twin.control.mapping.DampingToVoltage`. K(s) is
Tustin-discretized at the controller rate.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .base import Controller
from .discrete import DiscreteLTI
from .errors import ControllerDiverged
from .estimators import StateVariableFilter
from .mapping import DampingToVoltage

# --------------------------------------------------------------------------- thesis numbers, as printed
GN = ((-1 / 230,), (1.0, 5.22, 96.43))  # Eq. 5.12
GU = ((-2.8 / 230,), (1.0, 5.2, 134.0))  # Eq. 5.13
GL = ((-0.75 / 230,), (1.0, 6.0, 109.4))  # Eq. 5.14
GD = ((2.74, 131.9), (1.0, 2.74, 131.9))  # Eq. 5.28
W1 = ((0.1, 40.61, 5497.0, 248100.0), (1.0, 46.49, 720.3, 3721.0))  # Eq. 5.21
W2 = 1.0 / 287.0  # §5.1.3
THESIS_K = (  # Eq. 5.29, N_k and D_k
    (-8.77e4, -3.45e6, -4.3e7, -1.95e8, -9.452e7, 2.23e10, 7.01e11),
    (1.0, 67.73, 2138.0, 4.211e4, 5.677e5, 5.311e6, 3.375e7, 1.13e8),
)
THESIS_K_CORRECTED = (THESIS_K[0][:-1] + (7.01e10,), THESIS_K[1])  # constant term read as 7.01e10 (see module notes)
PLANTS = {"Gn": GN, "Gu": GU, "Gl": GL}
CONTROLLER_FORMAT = "twin-hinf-controller"


class SS(NamedTuple):
    """A continuous state-space system ``(A, B, C, D)`` as NumPy arrays."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def nstates(self) -> int:
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        return self.D.shape[1]

    @property
    def noutputs(self) -> int:
        return self.D.shape[0]

    def poles(self) -> np.ndarray:
        return np.sort_complex(np.linalg.eigvals(self.A)) if self.nstates else np.zeros(0, complex)

    def __call__(self, s: complex) -> np.ndarray:
        """Frequency response matrix at the complex frequency ``s``."""
        return self.C @ np.linalg.solve(s * np.eye(self.nstates) - self.A, self.B) + self.D


def as_ss(sys) -> SS:
    """:class:`SS` of anything with A, B, C, D (e.g. a python-control StateSpace)."""
    return SS(*(np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys.A, sys.B, sys.C, sys.D)))


def to_control(sys):
    """python-control StateSpace of an :class:`SS`."""
    import control

    return control.ss(sys.A, sys.B, sys.C, sys.D)


def realize(model) -> SS:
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
    return SS(ti[:, None] * a * t[None, :], ti[:, None] * bb, c * t[None, :], d)


def transfer_function(sys: SS) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a SISO system, den monic: ``num = det(sI - A + BC) - det(sI - A) + D det(sI - A)``."""
    den = np.real(np.poly(sys.A))
    num = np.real(np.poly(sys.A - sys.B @ sys.C)) - den + sys.D[0, 0] * den
    num = np.trim_zeros(num, "f") if np.any(num) else np.zeros(1)
    return num, den


def tf(model):
    """python-control TransferFunction of a ``(num, den)`` pair."""
    import control

    num, den = model
    return control.tf(list(num), list(den))


# --------------------------------------------------------------------------- generalized plant and closed loop
def generalized_plant(gn=GN, gd=GD, w1=W1, w2: float = W2, u_scale: float = 1.0) -> SS:
    """State-space generalized plant of Eq. 5.5 (inputs r, w, u; outputs z1, z2, v).

    Parameters
    ----------
    gn, gd, w1 : (num, den)
        Plant, disturbance model and performance weight.
    w2 : float
        Constant control weight [1/N].
    u_scale : float
        The control input is ``u = u_scale * u'``; 287 (= 1/W2) makes z2 = u'
        and conditions the synthesis (the design is unchanged; undo with
        :func:`unscale`).

    Returns
    -------
    SS
        7 states ``[Gn (2), Gd (2), W1 (3)]``.
    """
    n, d, w = realize(gn), realize(gd), realize(w1)
    nn, nd, nw = n.nstates, d.nstates, w.nstates
    ns = nn + nd + nw
    a = np.zeros((ns, ns))
    b = np.zeros((ns, 3))
    c = np.zeros((3, ns))
    dd = np.zeros((3, 3))
    i_n, i_d, i_w = slice(0, nn), slice(nn, nn + nd), slice(nn + nd, ns)
    a[i_n, i_n] = n.A
    a[i_d, i_d] = d.A
    a[i_w, i_w] = w.A
    # e = r - y, y = Cn xn + Dn u + Cd xd + Dd w (Gn strictly proper; the D terms kept for generality)
    a[i_w, i_n] = -w.B @ n.C
    a[i_w, i_d] = -w.B @ d.C
    b[i_n, 2:3] = n.B * u_scale
    b[i_d, 1:2] = d.B
    b[i_w, 0:1] = w.B
    b[i_w, 1:2] = -w.B @ d.D
    b[i_w, 2:3] = -w.B @ n.D * u_scale
    c[0, i_n] = (-w.D @ n.C)[0]
    c[0, i_d] = (-w.D @ d.C)[0]
    c[0, i_w] = w.C[0]
    dd[0] = [w.D[0, 0], -(w.D @ d.D)[0, 0], -(w.D @ n.D)[0, 0] * u_scale]
    dd[1, 2] = w2 * u_scale
    c[2, i_n] = -n.C[0]
    c[2, i_d] = -d.C[0]
    dd[2] = [1.0, -d.D[0, 0], -n.D[0, 0] * u_scale]
    return SS(a, b, c, dd)


def closed_loop(p, k, n_meas: int = 1, n_con: int = 1) -> SS:
    """Lower linear fractional transformation ``F_l(P, K)`` (u = K v), written out.

    Independent of SB10AD's own closed loop; requires ``D22 = 0``.
    """
    p, k = as_ss(p), as_ss(k)
    a, b, c, d = p
    nw, nz = b.shape[1] - n_con, c.shape[0] - n_meas
    b1, b2 = b[:, :nw], b[:, nw:]
    c1, c2 = c[:nz], c[nz:]
    d11, d12, d21, d22 = d[:nz, :nw], d[:nz, nw:], d[nz:, :nw], d[nz:, nw:]
    if np.any(d22 != 0):
        raise ValueError("closed_loop needs D22 = 0")
    ak, bk, ck, dk = k
    acl = np.block([[a + b2 @ dk @ c2, b2 @ ck], [bk @ c2, ak]])
    bcl = np.vstack([b1 + b2 @ dk @ d21, bk @ d21])
    ccl = np.hstack([c1 + d12 @ dk @ c2, d12 @ ck])
    dcl = d11 + d12 @ dk @ d21
    return SS(acl, bcl, ccl, dcl)


def feedback_loop(plant, k) -> SS:
    """Closed loop of a SISO plant (input F_d, output Xs) with ``F_d = K (0 - Xs)``; input r, output Xs."""
    g, k = as_ss(plant), as_ss(k)
    if np.any(g.D != 0):
        raise ValueError("plant must be strictly proper")
    a = np.block([[g.A - g.B @ k.D @ g.C, g.B @ k.C], [-k.B @ g.C, k.A]])
    b = np.vstack([g.B @ k.D, k.B])
    c = np.hstack([g.C, np.zeros((1, k.nstates))])
    return SS(a, b, c, np.zeros((1, 1)))


def hinf_norm(sys, tol: float = 1e-10) -> float:
    """H-infinity norm of a stable continuous system (slycot AB13DD, as python-control's ``norm``)."""
    from slycot import ab13dd

    s = as_ss(sys)
    n = s.nstates
    return float(ab13dd("C", "I", "N", "D", n, s.ninputs, s.noutputs, s.A, np.eye(n), s.B, s.C, s.D, tol)[0])


def sweep_norm(sys, w_min: float = 1e-3, w_max: float = 1e5, n: int = 4000) -> tuple[float, float]:
    """Peak of the largest singular value on a log frequency grid, refined around the peak.

    An independent check of :func:`hinf_norm`: ``(peak, frequency [rad/s])``.
    """
    from scipy.optimize import minimize_scalar

    s = as_ss(sys)

    def sigma(w: float) -> float:
        return float(np.linalg.svd(s(1j * w), compute_uv=False)[0])

    grid = np.logspace(math.log10(w_min), math.log10(w_max), n)
    values = np.array([sigma(w) for w in grid])
    i = int(np.argmax(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]
    res = minimize_scalar(lambda lw: -sigma(10.0**lw), bounds=(math.log10(lo), math.log10(hi)), method="bounded", options={"xatol": 1e-10})
    peak, w_peak = max((values[i], grid[i]), (-res.fun, 10.0**res.x))
    return float(peak), float(w_peak)


def gamma_lower_bound(gn=GN, gd=GD, w1=W1, w2: float = W2, n: int = 200001) -> tuple[float, float]:
    """Smallest achievable gamma of Eq. 5.11, frequency by frequency.

    At each frequency the closed loop is the outer product of
    ``[W1 S, W2 K S]^T`` and ``[1, -Gd]``; with ``T = 1 - S`` free,
    ``|W1 (1 - T)|^2 + |W2 T / Gn|^2`` is at least ``a^2 b^2 / (a^2 + b^2)``
    (``a = |W1|, b = |W2/Gn|``). Returns ``(bound, frequency [rad/s])``.
    """
    w = np.logspace(-2, 4, n)
    s = 1j * w
    a = np.abs(np.polyval(w1[0], s) / np.polyval(w1[1], s))
    b = np.abs(w2 * np.polyval(gn[1], s) / np.polyval(gn[0], s))
    g = np.abs(np.polyval(gd[0], s) / np.polyval(gd[1], s))
    lb = np.sqrt(1.0 + g**2) * a * b / np.sqrt(a**2 + b**2)
    i = int(np.argmax(lb))
    return float(lb[i]), float(w[i])


def tustin_poles(sys, dt: float) -> np.ndarray:
    """Poles (z-plane) of the Tustin discretization of ``sys`` at period ``dt`` [s]."""
    from .discrete import tustin

    s = as_ss(sys)
    return np.linalg.eigvals(tustin(s.A, s.B, s.C, s.D, dt)[0])


def is_stable(sys) -> bool:
    a = np.asarray(sys.A)
    return bool(np.all(np.real(np.linalg.eigvals(a)) < 0)) if a.size else True


def unscale(k, u_scale: float) -> SS:
    """Controller for the unscaled plant from one designed with ``u = u_scale u'``."""
    k = as_ss(k)
    return SS(k.A, k.B, k.C * u_scale, k.D * u_scale)


# --------------------------------------------------------------------------- synthesis
@dataclass
class HinfDesign:
    """Result of :func:`synthesize`.

    Attributes
    ----------
    controller : SS
        K(s): input e = r - Xs [m], output F_d [N] (Eq. 5.2, u = K e).
    gamma : float
        Certified level: the closed-loop H-infinity norm is at most gamma.
    achieved_norm : float
        The closed-loop norm of ``controller``, recomputed.
    lower_bound : float
        Pointwise lower bound (:func:`gamma_lower_bound`).
    lower_bound_frequency : float
        Where it is attained [rad/s].
    method : str
        ``"certified"`` or ``"hinfsyn"``.
    rcond : list of float
        SB10AD's reciprocal condition estimates for the final controller.
    iterations : int
        Certified bisection steps.
    gamma_hinfsyn, hinfsyn_achieved_norm : float or None
        What ``control.hinfsyn`` reported, and the recomputed closed-loop norm
        of its controller (filled by :func:`hinfsyn_check` or ``method="hinfsyn"``).
    """

    controller: SS
    gamma: float
    achieved_norm: float
    lower_bound: float
    lower_bound_frequency: float
    method: str = "certified"
    rcond: list = field(default_factory=list)
    iterations: int = 0
    gamma_hinfsyn: float | None = None
    hinfsyn_achieved_norm: float | None = None

    @property
    def order(self) -> int:
        return int(self.controller.nstates)


def _fixed_gamma(ps: SS, gamma: float):
    """SB10AD at a fixed level (JOB = 4); None unless the result is certified at that level."""
    from slycot import sb10ad
    from slycot.exceptions import SlycotError

    n, m, q = ps.nstates, ps.ninputs, ps.noutputs
    try:
        out = sb10ad(n, m, q, 1, 1, gamma, ps.A, ps.B, ps.C, ps.D, job=4)
    except (SlycotError, ValueError, np.linalg.LinAlgError):
        return None
    k = SS(*(np.atleast_2d(np.asarray(x, dtype=float)) for x in out[1:5]))
    cl = closed_loop(ps, k)
    if not is_stable(cl):
        return None
    achieved = hinf_norm(cl)
    if not achieved <= gamma * (1.0 + 1e-9):
        return None
    return k, achieved, [float(x) for x in out[9]]


def hinfsyn_check(u_scale: float = 1.0 / W2) -> tuple[SS, float, float]:
    """``control.hinfsyn`` on the plant of Eq. 5.5: (controller, its gamma, recomputed closed-loop norm)."""
    import control

    ps = generalized_plant(u_scale=u_scale)
    k0, _, g0, _ = control.hinfsyn(to_control(ps), 1, 1)
    cl0 = closed_loop(ps, k0)
    n0 = hinf_norm(cl0) if is_stable(cl0) else math.inf
    return unscale(k0, u_scale), float(g0), float(n0)


def synthesize(gamma_tol: float = 1e-3, method: str = "certified", u_scale: float = 1.0 / W2, gamma: float | None = None) -> HinfDesign:
    """Mixed-sensitivity H-infinity controller of §5.1.

    Parameters
    ----------
    gamma_tol : float
        Relative width of the final bracket of the certified gamma iteration.
    gamma : float, optional
        Synthesize at this level instead of iterating (``method="certified"``
        only); raises ``ValueError`` if no controller is certified there.
    method : str
        ``"certified"``: bisection from the pointwise lower bound with SB10AD at
        fixed gamma, each level verified (the default; needs only slycot).
        ``"hinfsyn"``: the controller of ``control.hinfsyn`` as returned, with
        gamma set to its recomputed closed-loop norm.
    u_scale : float
        Control-input scaling used during synthesis (see :func:`generalized_plant`).
    """
    lb, w_lb = gamma_lower_bound()
    if method == "hinfsyn":
        k0, g0, n0 = hinfsyn_check(u_scale)
        return HinfDesign(k0, n0, n0, lb, w_lb, "hinfsyn", gamma_hinfsyn=g0, hinfsyn_achieved_norm=n0)
    if method != "certified":
        raise ValueError(f"unknown synthesis method {method!r}")
    ps = generalized_plant(u_scale=u_scale)
    if gamma is not None:
        fixed = _fixed_gamma(ps, gamma)
        if fixed is None:
            raise ValueError(f"no controller certified at gamma = {gamma:g} (the lower bound is {lb:.4f})")
        k, achieved, rcond = fixed
        return HinfDesign(unscale(k, u_scale), float(gamma), float(achieved), lb, w_lb, "certified", rcond, 1)
    lo, hi = lb, lb * 1.05
    best = _fixed_gamma(ps, hi)
    iterations = 1
    while best is None:
        lo, hi = hi, hi * 1.5
        best = _fixed_gamma(ps, hi)
        iterations += 1
        if iterations > 40:
            raise RuntimeError("H-infinity synthesis: no certified controller found")
    while hi / lo - 1.0 > gamma_tol:
        mid = math.sqrt(lo * hi)
        trial = _fixed_gamma(ps, mid)
        iterations += 1
        if trial is None:
            lo = mid
        else:
            hi, best = mid, trial
    k, achieved, rcond = best
    return HinfDesign(unscale(k, u_scale), float(hi), float(achieved), lb, w_lb, "certified", rcond, iterations)


@functools.lru_cache(maxsize=4)
def _synthesized_matrices(gamma_tol: float) -> tuple:
    k = synthesize(gamma_tol).controller
    return tuple(np.asarray(m).tolist() for m in k)


def thesis_controller(corrected: bool = False) -> SS:
    """The thesis's K(s) of Eq. 5.29 as printed (``corrected``: constant term 7.01e10)."""
    return realize(THESIS_K_CORRECTED if corrected else THESIS_K)


def controller_matrices(spec: str, gamma_tol: float = 1e-3) -> tuple:
    """(A, B, C, D) of a controller by name or file.

    ``spec``: ``"synthesized"`` (designed now, cached per process),
    ``"thesis"`` (Eq. 5.29 as printed), ``"thesis_corrected"``, or the path of
    a file written by :func:`save_controller` / ``twin design hinf``.
    """
    if spec == "synthesized":
        return _synthesized_matrices(gamma_tol)
    if spec in ("thesis", "thesis_corrected"):
        k = thesis_controller(spec == "thesis_corrected")
    else:
        k = load_controller(spec)
    return tuple(np.asarray(m).tolist() for m in k)


# --------------------------------------------------------------------------- files
def _matrix(m) -> list:
    return np.atleast_2d(np.asarray(m, dtype=float)).tolist()


def controller_document(k, *, dt: float | None = None, meta: dict | None = None) -> dict:
    """JSON-ready description of controller ``k`` (continuous, plus Tustin at ``dt``)."""
    from .discrete import tustin

    k = as_ss(k)
    num, den = transfer_function(k)
    doc = {
        "format": CONTROLLER_FORMAT,
        "version": 1,
        "signals": {"input": "e = r - Xs [m], r = 0", "output": "F_d [N], thesis Eq. 5.1/5.2 sign (u = K e)"},
        "continuous": {"A": _matrix(k.A), "B": _matrix(k.B), "C": _matrix(k.C), "D": _matrix(k.D)},
        "transfer_function": {"num": num.tolist(), "den": (den / den[0]).tolist()},
        "order": int(k.nstates),
        "poles": [[float(p.real), float(p.imag)] for p in np.sort_complex(np.linalg.eigvals(np.asarray(k.A)))],
    }
    if dt is not None:
        ad, bd, cd, dd = tustin(k.A, k.B, k.C, k.D, dt)
        doc["discrete"] = {"method": "tustin", "dt": dt, "A": _matrix(ad), "B": _matrix(bd), "C": _matrix(cd), "D": _matrix(dd)}
    if meta:
        doc["meta"] = meta
    return doc


def save_controller(path: str | Path, k, *, dt: float | None = None, meta: dict | None = None) -> Path:
    """Write controller ``k`` as JSON (readable back with :func:`load_controller`)."""
    path = Path(path)
    path.write_text(json.dumps(controller_document(k, dt=dt, meta=meta), indent=1))
    return path


def load_controller(path: str | Path) -> SS:
    """Read a controller file written by :func:`save_controller` (its continuous part)."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a readable controller file ({err})") from None
    if doc.get("format") != CONTROLLER_FORMAT:
        raise ValueError(f"{path}: not a {CONTROLLER_FORMAT} file")
    c = doc["continuous"]
    try:
        return SS(*(np.atleast_2d(np.array(c[k], dtype=float)) for k in ("A", "B", "C", "D")))
    except (KeyError, TypeError, ValueError) as err:
        raise ValueError(f"{path}: malformed controller matrices ({err})") from None


# --------------------------------------------------------------------------- valve controller
class HinfController(Controller):
    """H-infinity force ``F_d = K(s)(0 - Xs)`` realized through the valve.

    Parameters
    ----------
    rate : float
        Sample rate [Hz].
    matrices : tuple
        Continuous (A, B, C, D) of K(s) (see :func:`controller_matrices`).
    damper : DampingToVoltage
        Force -> voltage chain.
    velocity_bandwidth : float
        Bandwidth of the velocity estimate [Hz].
    """

    name = "hinf"
    signals = ("fd_n", "vr_m_s", "c_demand_n_s_m", "c_n_s_m", "amp_m", "row_amp_m")  # the commanded V is the valve_voltage_v channel

    def __init__(self, rate: float, matrices: tuple, damper: DampingToVoltage, velocity_bandwidth: float) -> None:
        super().__init__(rate)
        self.k = DiscreteLTI.from_continuous(*matrices, self.dt, modal=True)
        self.damper = damper
        self.fs = StateVariableFilter(rate, velocity_bandwidth)
        self.fd_ = StateVariableFilter(rate, velocity_bandwidth)
        self.reset()

    def reset(self) -> None:
        self.k.reset()
        self.damper.reset()
        self.fs.reset()
        self.fd_.reset()
        self.force = 0.0
        self.vr = 0.0

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        _, vs = self.fs.update(xs)
        _, vd = self.fd_.update(xd)
        f = self.k.step(-xs)
        if not math.isfinite(f):
            raise ControllerDiverged(t, "F_d", f, math.inf, "H-infinity controller state is not finite")
        self.force = f
        self.vr = vs - vd
        return self.damper.command(f, self.vr, xd)

    def outputs(self) -> tuple[float, ...]:
        d = self.damper
        return (self.force, self.vr, d.c_demand, d.c, d.amplitude, d.row.amplitude)
