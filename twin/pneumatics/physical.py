"""The ``physical`` model: two gas chambers, wall heat exchange, valve + pipe flow.

States: gas mass and temperature of the air spring (plus the pipe volume on its
side of the valve) and of the accumulator (plus the rest of the pipe). One
physics step of length dt is split into three exact or unconditionally stable
parts, in this order:

1. **Volume change** of the spring from the previous stroke to the new one,
   isentropic: ``T *= (V_old / V_new)^(gamma - 1)`` (exact for a reversible
   adiabatic compression, so a closed valve with no heat exchange keeps
   ``P V^gamma`` constant).
2. **Valve flow** over dt. The flow is stiff (with the valve open the pressures
   can equalize in a fraction of a millisecond), so the transferred mass is
   semi-implicit: with the secant conductance ``G = mdot(dP)/dP`` at the start
   of the step and ``kappa = d(dP)/d(dm)``, ``dm = G dP dt / (1 + G kappa dt)``.
   This never overshoots equal pressures and tends to exact equalization when
   the path is wide open. Mass leaves one chamber and enters the other, so the
   total is conserved to rounding; the upstream gas expands isentropically and
   the incoming enthalpy mixes into the downstream gas.
3. **Heat exchange** with walls at the initial gas temperature, Newtonian with
   time constant tau: ``T = Tw + (T - Tw) exp(-dt / tau)`` (tau = 0 is
   isothermal, tau = inf adiabatic).

Per-step arithmetic is on plain Python floats: this runs every physics step.
"""

from __future__ import annotations

import math

from ..params import RigParams
from .base import PneumaticModel
from .flow import FlowPath
from .geometry import SpringGeometry


class PhysicalModel(PneumaticModel):
    """Mass/energy balance air spring + accumulator with compressible valve flow."""

    name = "physical"

    def __init__(self, params: RigParams) -> None:
        super().__init__(params)
        gas = params.gas
        self.gas_constant = gas.gas_constant
        self.gamma = gas.gamma
        self.wall_temperature = gas.temperature
        pipe_volume = params.pipe_volume()
        spring_side = params.pipe.valve_position
        self.geometry = SpringGeometry(
            aeff0=params.spring.aeff0,
            aeff_slope=params.spring.aeff_slope,
            volume0=params.spring.volume0 + spring_side * pipe_volume,
            dvdx=params.spring.dvdx,
        )
        self.vr = params.accumulator.volume + (1.0 - spring_side) * pipe_volume
        self.path = FlowPath.from_params(params)
        self.tau = params.thermal.time_constant
        self._decay_dt = -1.0
        self._decay = 1.0
        self.reset()

    def reset(self, xr: float = 0.0) -> None:
        p = self.params
        t0 = self.wall_temperature
        self.vs = self.geometry.volume(xr)
        self.ps = p.equilibrium_pressure()
        self.pr = p.accumulator_start_pressure()
        self.ts = self.tr = t0
        self.ms = self.ps * self.vs / (self.gas_constant * t0)
        self.mr = self.pr * self.vr / (self.gas_constant * t0)
        self.mdot = 0.0
        self._opening = 0.0
        self._area = 0.0

    def area(self, xr: float) -> float:
        return self.geometry.aeff0 + self.geometry.aeff_slope * xr

    def force(self, xr: float) -> float:
        return (self.ps - self.ambient) * (self.geometry.aeff0 + self.geometry.aeff_slope * xr)

    def _heat_decay(self, dt: float) -> float:
        if dt != self._decay_dt:
            tau = self.tau
            self._decay = 0.0 if tau == 0.0 else (1.0 if math.isinf(tau) else math.exp(-dt / tau))
            self._decay_dt = dt
        return self._decay

    def advance(self, xr: float, opening: float, dt: float) -> float:
        r = self.gas_constant
        g = self.gamma
        geo = self.geometry
        ms, ts, mr, tr = self.ms, self.ts, self.mr, self.tr
        vs = geo.volume0 + geo.dvdx * xr
        if vs != self.vs:
            ts *= (self.vs / vs) ** (g - 1.0)
            self.vs = vs
        vr = self.vr
        dm = 0.0  # spring -> accumulator
        if opening > 0.0:
            if opening != self._opening:
                self._area = self.path.equivalent_area(opening)
                self._opening = opening
            ps = ms * r * ts / vs
            pr = mr * r * tr / vr
            if ps > pr:
                dp = ps - pr
                conductance = self.path.mass_flow(ps, ts, pr, self._area) / dp
                kappa = g * (ps / ms + r * ts / vr)
                dm = conductance * dp * dt / (1.0 + conductance * kappa * dt)
                ms_new = ms - dm
                tr = (mr * tr + g * dm * ts) / (mr + dm)
                ts *= (ms_new / ms) ** (g - 1.0)
                ms, mr = ms_new, mr + dm
            elif pr > ps:
                dp = pr - ps
                conductance = self.path.mass_flow(pr, tr, ps, self._area) / dp
                kappa = g * (pr / mr + r * tr / vs)
                back = conductance * dp * dt / (1.0 + conductance * kappa * dt)
                mr_new = mr - back
                ts = (ms * ts + g * back * tr) / (ms + back)
                tr *= (mr_new / mr) ** (g - 1.0)
                mr, ms = mr_new, ms + back
                dm = -back
        decay = self._decay if dt == self._decay_dt else self._heat_decay(dt)
        if decay != 1.0:
            tw = self.wall_temperature
            ts = tw + (ts - tw) * decay
            tr = tw + (tr - tw) * decay
        self.ms, self.ts, self.mr, self.tr = ms, ts, mr, tr
        self.mdot = dm / dt
        ps = ms * r * ts / vs
        self.ps = ps
        self.pr = mr * r * tr / vr
        return (ps - self.ambient) * (geo.aeff0 + geo.aeff_slope * xr)

    def stiffness(self, valve_open: bool, polytropic_index: float) -> float:
        """Analytic static stiffness -dF/dXr [N/m] at the operating point (thesis Eqs. 2.12-2.18).

        K = n Ps Ab Aeff / V + (-dAeff/dXr) Psg with V = Vs (closed) or Vs + Vr
        (open), Ab = dVs/dXr and this model's own parameters.
        """
        geo = self.geometry
        ps = self.params.equilibrium_pressure()
        volume = geo.volume0 + (self.vr if valve_open else 0.0)
        return polytropic_index * ps * geo.dvdx * geo.aeff0 / volume - geo.aeff_slope * (ps - self.ambient)
