"""The ``physical`` model: two gas chambers, wall heat exchange, valve + pipe flow.

States: gas mass and temperature of the air spring (plus the pipe volume on its
side of the valve) and of the accumulator (plus the rest of the pipe). A call
:meth:`PhysicalModel.advance` takes the state from the previous stroke
Xr_{k-1} to the new one Xr_k over one step dt, split symmetrically (Strang) so
the result is second-order accurate in dt:

1. **Volume change** of the spring to the mid-step stroke, isentropic:
   ``T *= (V_old / V_new)^(gamma - 1)`` (exact for a reversible adiabatic
   compression, so a closed valve with no heat exchange keeps ``P V^gamma``
   constant).
2. **Valve flow** over dt. The flow is stiff (with the valve open the pressures
   can equalize in a fraction of a millisecond), so the transferred mass is
   exponential in the pressure difference: with the secant conductance
   ``G = mdot(dP)/dP`` and ``kappa = d(dP)/d(dm)`` the difference relaxes as
   ``dP' = -G kappa dP`` over the step, so ``dm = dP (1 - exp(-G kappa dt)) /
   kappa`` (exact for a linear path, L-stable). It never overshoots equal
   pressures and tends to equalization when the path is wide open. Mass leaves
   one chamber and enters the other, so the total is conserved to rounding;
   the upstream gas expands isentropically and the incoming enthalpy mixes
   into the downstream gas.
3. **Volume change** from the mid-step stroke to Xr_k, isentropic.
4. **Heat exchange** with walls at the initial gas temperature, Newtonian with
   time constant tau: ``T = Tw + (T - Tw) exp(-dt / tau)`` (tau = 0 is
   isothermal, tau = inf adiabatic).

The returned force is then the state at the time of stroke Xr_k.
Per-step arithmetic is on plain Python floats: this runs every physics step.
"""

from __future__ import annotations

import math
from math import expm1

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
        # flat copies for the per-step code (attribute chains cost time there)
        self.volume0, self.dvdx = self.geometry.volume0, self.geometry.dvdx
        self.aeff0, self.aeff_slope = self.geometry.aeff0, self.geometry.aeff_slope
        self.gamma_minus_one = self.gamma - 1.0
        self.path = FlowPath.from_params(params)
        self._mass_flow = self.path.mass_flow
        self.tau = params.thermal.time_constant
        self._decay_dt = -1.0
        self._decay = 1.0
        self.reset()

    def reset(self, xr: float = 0.0) -> None:
        p = self.params
        t0 = self.wall_temperature
        self.vs = self.geometry.volume(xr)
        self.xr = xr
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
        step, read = self.stepper(dt)
        force = step(xr, opening)
        read()
        return force

    def stepper(self, dt: float):
        """Per-step function of this model at a fixed step ``dt`` [s] (see :meth:`PneumaticModel.stepper`).

        The gas state lives in the closure's local variables while a run steps
        (attribute access would cost about a third of the step); ``read()``
        returns it and writes it back to the attributes.
        """
        r = self.gas_constant
        g = self.gamma
        g1 = self.gamma_minus_one
        v0, dvdx, vr = self.volume0, self.dvdx, self.vr
        aeff0, slope, pa = self.aeff0, self.aeff_slope, self.ambient
        mass_flow, equivalent_area = self._mass_flow, self.path.equivalent_area
        decay = self._heat_decay(dt)
        tw = self.wall_temperature
        ms, ts, mr, tr = self.ms, self.ts, self.mr, self.tr
        vs_start, xr_start = self.vs, self.xr
        last_opening, area, dm = self._opening, self._area, 0.0

        def step(xr: float, opening: float) -> float:
            nonlocal ms, ts, mr, tr, vs_start, xr_start, last_opening, area, dm
            vs_end = v0 + dvdx * xr
            dm = 0.0  # spring -> accumulator
            if opening > 0.0:
                vs = v0 + dvdx * 0.5 * (xr_start + xr)  # mid-step volume
                ts *= (vs_start / vs) ** g1
                if opening != last_opening:
                    area = equivalent_area(opening)
                    last_opening = opening
                ps = ms * r * ts / vs
                pr = mr * r * tr / vr
                if ps > pr:
                    dp = ps - pr
                    kappa = g * (ps / ms + r * ts / vr)
                    dm = -dp * expm1(-mass_flow(ps, ts, pr, area) / dp * kappa * dt) / kappa
                    ms_new = ms - dm
                    tr = (mr * tr + g * dm * ts) / (mr + dm)
                    # isentropic outflow and the second half of the volume change in one power
                    ts *= (ms_new * vs / (ms * vs_end)) ** g1
                    ms, mr = ms_new, mr + dm
                else:
                    if pr > ps:
                        dp = pr - ps
                        kappa = g * (pr / mr + r * tr / vs)
                        back = -dp * expm1(-mass_flow(pr, tr, ps, area) / dp * kappa * dt) / kappa
                        mr_new = mr - back
                        ts = (ms * ts + g * back * tr) / (ms + back)
                        tr *= (mr_new / mr) ** g1
                        mr, ms = mr_new, ms + back
                        dm = -back
                    ts *= (vs / vs_end) ** g1
            elif vs_end != vs_start:
                ts *= (vs_start / vs_end) ** g1  # closed: the whole volume change at once (exact)
            vs_start, xr_start = vs_end, xr
            if decay != 1.0:
                ts = tw + (ts - tw) * decay
                tr = tw + (tr - tw) * decay
            return (ms * r * ts / vs_end - pa) * (aeff0 + slope * xr)

        def read() -> tuple[float, float, float, float, float, float, float]:
            self.ms, self.ts, self.mr, self.tr = ms, ts, mr, tr
            self.vs, self.xr, self._opening, self._area = vs_start, xr_start, last_opening, area
            self.mdot = dm / dt
            self.ps = ms * r * ts / vs_start
            self.pr = mr * r * tr / vr
            return self.ps, self.pr, ts, tr, ms, mr, self.mdot

        return step, read

    def stiffness(self, valve_open: bool, polytropic_index: float) -> float:
        """Analytic static stiffness -dF/dXr [N/m] at the operating point (thesis Eqs. 2.12-2.18).

        K = n Ps Ab Aeff / V + (-dAeff/dXr) Psg with V = Vs (closed) or Vs + Vr
        (open), Ab = dVs/dXr and this model's own parameters.
        """
        geo = self.geometry
        ps = self.params.equilibrium_pressure()
        volume = geo.volume0 + (self.vr if valve_open else 0.0)
        return polytropic_index * ps * geo.dvdx * geo.aeff0 / volume - geo.aeff_slope * (ps - self.ambient)
