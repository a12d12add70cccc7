"""Linear state-space model of the twin about its operating point (python-control).

The ``physical`` model's continuous-time equations, linearized at static
equilibrium (carrier at nominal height, Ps = Pr = Ps°, gas at wall temperature)
with the base displacement Xd as input and the carrier displacement Xs as
output:

    m Xs''  = (Ps - Pa) Aeff(Xr) - m g - c_bag Xr' - c_eq,guide Xs' - c_eq,bag Xr'
    ms'     = -mdot,        mdot = G (Ps - Pr)     (spring -> accumulator)
    Ts'     = -(gamma-1) Ts (Vs'/Vs + mdot/ms) + (Tw - Ts)/tau
    Tr'     =  (gamma-1) Tr mdot/mr               + (Tw - Tr)/tau
    Ps = ms R Ts / Vs(Xr),  Pr = (M - ms) R Tr / Vr,  Vs = Vs° + dVs/dXr Xr + (dAeff/dXr) Xr^2 / 2

(states Xs, Xs', ms, Ts, Tr; temperatures dropped when tau = 0, the gas
states when the valve is shut). The flow law is not differentiable in a useful
way at Ps = Pr: the orifice's slope there is infinite and only the linear
parts in series (the pipe's laminar friction and, when ``valve.laminar_resistance`` > 0,
the valve passage's linear loss) keep it finite, so the *tangent* conductance (what a
textbook Jacobian gives) overstates what the path passes at any real swing;
with the pipe alone it makes any opening act wide open. Two conductances are
offered:

* ``pressure_amplitude=None``: the tangent, dmdot/d(dP) at dP -> 0;
* ``pressure_amplitude=D``: the describing-function (equivalent) conductance
  of the valve path for a sinusoidal pressure difference of amplitude D [Pa],
  the first-harmonic gain of mdot(D sin theta). The swept-sine runs record the
  pressure swing at their resonance, so the linearization can be taken at the
  amplitude the sysid test had.

Dry friction has no linearization; with ``stroke_amplitude`` [m] it enters as
the equivalent viscous damping of a Coulomb force F at that amplitude and the
natural frequency, 4 F / (pi wn X), otherwise it is left out.

Terms in Xd' (bag damping, the volume change) are absorbed by the standard
change of state z -> z - B1 Xd, so the model has the single input Xd.

The equations themselves (:func:`plant`, :func:`valve_opening`, :func:`path_conductance`) live in
:mod:`twin.rig.linear_plant`, so that a run's reports can ask the rig's natural frequency without this package.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..rig.linear_plant import Plant, make_closed_stiffness, path_conductance, plant, valve_opening
from ..rig.params import RigParams
from .frf import fit_second_order


@dataclass
class LinearModel:
    """A linearization and its second-order summary."""

    ss: object  # control.StateSpace, input Xd [m], output Xs [m]
    states: tuple[str, ...]
    conductance: float  # kg/(s Pa)
    wn: float  # rad/s, Eq. 4.5 fitted to the model's response over the sysid band
    zeta: float
    poles: np.ndarray
    dominant_wn: float  # rad/s, |p| of the dominant complex pole pair
    dominant_zeta: float


def linearize(
    params: RigParams,
    voltage: float,
    pressure_amplitude: float | None = None,
    stroke_amplitude: float | None = None,
    band_hz: tuple[float, float] = (0.6, 6.0),
) -> LinearModel:
    """Linearize the ``physical`` twin at its operating point with the valve held at ``voltage`` [V]."""
    import control

    pl = plant(params, voltage, pressure_amplitude, stroke_amplitude)
    a, b0, b1 = pl.a, pl.b[:, 0], pl.b[:, 1]
    n = a.shape[0]
    c = pl.c[:1]
    b = (a @ b1 + b0).reshape(n, 1)
    d = (c @ b1).reshape(1, 1)
    ss = control.ss(a, b, c, d, inputs=["xd"], outputs=["xs"], states=list(pl.states))
    f = np.geomspace(band_hz[0], band_hz[1], 400)
    h = np.array([complex((c @ np.linalg.solve(2j * math.pi * fi * np.eye(n) - a, b) + d)[0, 0]) for fi in f])
    fit = fit_second_order(f, h)
    poles = np.linalg.eigvals(a)
    osc = [p for p in poles if p.imag > 1e-6]
    dom = min(osc, key=lambda p: abs(p.real)) if osc else None
    return LinearModel(
        ss,
        pl.states,
        pl.conductance,
        fit.wn,
        fit.zeta,
        poles,
        abs(dom) if dom is not None else math.nan,
        -dom.real / abs(dom) if dom is not None else math.nan,
    )


__all__ = ["LinearModel", "Plant", "linearize", "make_closed_stiffness", "path_conductance", "plant", "valve_opening"]
