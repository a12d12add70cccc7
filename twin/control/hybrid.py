"""The hybrid sliding-mode / H-infinity valve controller of thesis Fig. 7.1 and §7.3.

Per sample, from the transducer readings only:

1. **Estimates**: carrier and base positions pass through identical
   state-variable filters (:class:`~twin.control.estimators.StateVariableFilter`,
   20 Hz default) that give filtered positions and velocities. The whole
   chain uses the filtered pair, so reference and plant carry the same filter
   lag (LTI filters commute with the linear reference), and the position
   noise (0.25 mm rms at the default 2 mV) is not multiplied by ``m`` in
   ``s = m e1 + e2``.
2. **H-infinity block**: the reference ``Xsr`` is the H-infinity closed loop
   of the reference model (6.8) with K(s) (synthesized, or the thesis's
   (5.29)), driven by the measured base motion; it also gives ``F_d`` and
   ``F_r = F_d + C_dr (Xsr' - Xd')`` (:func:`~twin.control.smc.reference_system`).
3. **Sliding-mode block**: ``F_adj`` from law (6.25)
   (:class:`~twin.control.smc.SlidingModeLaw`).
4. **Valve block**: ``C = F_adj / (Xs' - Xd')`` held near zero relative
   velocity, limited to what the valve can dissipate, and turned into a
   voltage by the Appendix D mapping of the row chosen by the online
   amplitude estimate (:class:`~twin.control.mapping.DampingToVoltage`).

Steps 1-3 are linear up to the ``sat`` of (6.25): filters, reference and the
linear part of the law, ``s = m e1 + e2`` and
``F_r - K_r e1 + M m e2``, are one state-space system from (Xs, Xd),
Tustin-discretized and stepped in modal coordinates (a few microseconds per
sample); :class:`~twin.control.smc.SlidingModeTracker` computes the same
force from the same filtered signals (checked in the tests).

A valve cannot make an arbitrary force, so ``s`` often leaves the boundary
layer here without any instability; the hybrid reports divergence
(:class:`~twin.control.errors.ControllerDiverged`) when its force is not
finite or its reference Xsr leaves +-:data:`REFERENCE_LIMIT` (an unstable
reference block, e.g. a bad controller file, or an undamped one driven at its
resonance grows without bound long before it overflows).
"""

from __future__ import annotations

import math

import numpy as np

from .base import Controller
from .discrete import DiscreteLTI, StateSpace
from .errors import ControllerDiverged
from .estimators import BUTTERWORTH_DAMPING
from .mapping import DampingToVoltage
from .smc import SlidingModeLaw, reference_system

REFERENCE_LIMIT = 10.0  # m: |Xsr| beyond this is divergence (40 times the carrier's +-0.25 m guide range)


def linear_part(k_matrices: tuple | None, law: SlidingModeLaw, c_dr: float, bandwidth: float) -> StateSpace:
    """Continuous system from (Xs, Xd) [m] to ``[vr, s_lin, F_lin, Xsr, F_d]``.

    ``vr = Xs' - Xd'`` (estimated), ``s_lin = m e1 + e2`` [m/s] and
    ``F_lin = F_r - K_r e1 + M m e2`` [N], so that (6.25) is
    ``F_adj = F_lin - rho sat(s_lin / phi)``; ``Xsr`` [m] and ``F_d`` [N] for
    the record. States: the two state-variable filters (filtered position,
    velocity) and the reference (:func:`~twin.control.smc.reference_system`,
    driven by the filtered base position).
    """
    wc = 2.0 * math.pi * bandwidth
    a_f = np.array([[0.0, 1.0], [-wc * wc, -2.0 * BUTTERWORTH_DAMPING * wc]])
    b_f = np.array([[0.0], [wc * wc]])
    a_r, b_r, c_r, d_r = (np.atleast_2d(np.asarray(m, dtype=float)) for m in reference_system(k_matrices, law.mass, law.k_r, c_dr))
    nr = a_r.shape[0]
    n = 4 + nr
    a = np.zeros((n, n))
    b = np.zeros((n, 2))
    a[0:2, 0:2] = a_f
    a[2:4, 2:4] = a_f
    a[4:, 4:] = a_r
    a[4:, 2:3] = b_r  # reference input: filtered base position (state 2)
    b[0:2, 0:1] = b_f
    b[2:4, 1:2] = b_f
    # rows of the state vector giving each signal
    e = np.eye(n)
    xs_f, vs_f, vd_f = e[0], e[1], e[3]  # row 2 (filtered base position) feeds the reference
    ref = np.zeros((3, n))
    ref[:, 4:] = c_r
    ref[:, 2] += d_r[:, 0]
    xsr, vsr, fd = ref
    e1 = xs_f - xsr
    e2 = vs_f - vsr
    fr = fd + c_dr * (vsr - vd_f)
    c = np.vstack([vs_f - vd_f, law.m * e1 + e2, fr - law.k_r * e1 + law.mass * law.m * e2, xsr, fd])
    return a, b, c, np.zeros((5, 2))


class HybridController(Controller):
    """Fig. 7.1: H-infinity reference -> sliding-mode force -> damping -> valve voltage.

    Parameters
    ----------
    rate : float
        Sample rate [Hz].
    law : SlidingModeLaw
        Sliding-mode gains and reference mass/stiffness.
    k_matrices : tuple or None
        Continuous (A, B, C, D) of K(s); None: passive reference model only.
    c_dr : float
        Reference damping [N s/m].
    damper : DampingToVoltage
        Force -> voltage chain (mapping 1 or 2).
    velocity_bandwidth : float
        Bandwidth of the position/velocity estimates [Hz].
    """

    name = "hybrid"
    signals = (
        "xsr_m",
        "fd_n",
        "f_adj_n",
        "s_m_s",
        "vr_m_s",
        "c_demand_n_s_m",
        "c_n_s_m",
        "amp_m",
        "row_amp_m",
    )  # the commanded V is the valve_voltage_v channel

    def __init__(
        self, rate: float, law: SlidingModeLaw, k_matrices: tuple | None, c_dr: float, damper: DampingToVoltage, velocity_bandwidth: float
    ) -> None:
        super().__init__(rate)
        if not 0.0 < velocity_bandwidth < rate / 2.0:
            raise ValueError(f"velocity bandwidth {velocity_bandwidth:g} Hz must lie between 0 and {rate / 2:g} Hz")
        self.law = law
        self.block = DiscreteLTI.from_continuous(*linear_part(k_matrices, law, c_dr, velocity_bandwidth), self.dt, modal=True)
        self._lin = self.block.step
        self._inv_phi = 1.0 / law.phi
        self._neg_rho = -law.rho
        self.damper = damper
        self.reset()

    def reset(self) -> None:
        self.block.reset()
        self.damper.reset()
        self._started = False
        self.vr = self.s = self.force = self.xsr = self.fd = 0.0

    def _start(self, xs: float, xd: float) -> None:
        # rest at the first readings: filters settled on them, reference at rest at the base position
        self.block.reset((xs, xd))
        self._started = True

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        if not self._started:
            self._start(xs, xd)
        vr, s, f, xsr, fd = self._lin(xs, xd)
        x = s * self._inv_phi
        f += self._neg_rho * (x if -1.0 <= x <= 1.0 else (1.0 if x > 0.0 else -1.0))
        if f - f != 0.0:  # NaN or infinite
            raise ControllerDiverged(t, "F_adj", f, math.inf, f"hybrid force not finite (Xs = {xs}, Xd = {xd})")
        if not -REFERENCE_LIMIT <= xsr <= REFERENCE_LIMIT:
            raise ControllerDiverged(
                t,
                "Xsr",
                xsr,
                REFERENCE_LIMIT,
                "reference Xsr beyond any motion the carrier can make: the reference block is unstable, or undamped and driven at its resonance",
            )
        self.vr, self.s, self.force, self.xsr, self.fd = vr, s, f, xsr, fd
        return self.damper.command(f, vr, xd)

    def outputs(self) -> tuple[float, ...]:
        d = self.damper
        return (self.xsr, self.fd, self.force, self.s, self.vr, d.c_demand, d.c, d.amplitude, d.row.amplitude)
