"""The H-infinity valve controller: ``F_d = K(s)(0 - Xs)`` every control sample.

:class:`HinfController` drives the valve with the H-infinity force alone, from
the measured carrier displacement, made a voltage by
:class:`~twin.control.mapping.DampingToVoltage`. K(s) (designed in
:mod:`twin.control.hinf_design`) is Tustin-discretized at the controller rate
once, at construction; the per-sample step is plain Python floats
(:class:`~twin.control.discrete.DiscreteLTI`). Importing this module does not
import python-control or slycot; ``controller_matrices("synthesized")`` imports
slycot for the synthesis.
"""

from __future__ import annotations

import math

from .base import Controller
from .discrete import DiscreteLTI
from .errors import ControllerDiverged
from .estimators import StateVariableFilter
from .hinf_design import read_controller, synthesized_matrices, thesis_matrices
from .lti import ABCD, abcd
from .mapping import DampingToVoltage


def controller_matrices(spec: str, gamma_tol: float = 1e-3) -> ABCD:
    """(A, B, C, D) of a controller by name or file, as float arrays.

    ``spec``: ``"synthesized"`` (designed now, cached per process),
    ``"thesis"`` (Eq. 5.29 as printed), ``"thesis_corrected"``, or the path of
    a file written by :func:`~twin.control.hinf_design.save_controller` / ``twin design hinf``.
    """
    if spec == "synthesized":
        return synthesized_matrices(gamma_tol)
    if spec in ("thesis", "thesis_corrected"):
        return thesis_matrices(spec == "thesis_corrected")
    return read_controller(spec)


class HinfController(Controller):
    """H-infinity force ``F_d = K(s)(0 - Xs)`` realized through the valve.

    Parameters
    ----------
    rate : float
        Sample rate [Hz].
    matrices : system
        Continuous K(s): a StateSpace or (A, B, C, D) (see :func:`controller_matrices`).
    damper : DampingToVoltage
        Force -> voltage chain.
    velocity_bandwidth : float
        Bandwidth of the velocity estimate [Hz].
    """

    name = "hinf"
    signals = ("fd_n", "vr_m_s", "c_demand_n_s_m", "c_n_s_m", "amp_m", "row_amp_m")  # the commanded V is the valve_voltage_v channel

    def __init__(self, rate: float, matrices, damper: DampingToVoltage, velocity_bandwidth: float) -> None:
        super().__init__(rate)
        self.k = DiscreteLTI.from_continuous(*abcd(matrices), self.dt, modal=True)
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


__all__ = ["HinfController", "controller_matrices"]
