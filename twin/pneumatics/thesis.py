"""The ``thesis`` model: Eq. 3.25 with Eqs. 3.11, 3.14 and 3.22-3.24, as published.

    dPr/dt = -gamma Cr / (2 Vr) (Pr^2 - Ps^2)                   (3.14)
    dPs/dt = -dPr/dt Vr / Vs - Ps / Vs * Ab * dXr/dt            (3.22, 3.24)
    F      = (Ps - Pa) * (Aeff0 + l * Xr)                       (3.19, 3.23)
    Cr     = Kcr * pi Dp^4 / (128 mu lp)                        (3.11)

Reading notes (SPEC §8):

* the "r" in Eqs. 3.10 and 3.14 is gamma lost in transcription;
* Eq. 3.21 is the time derivative of the force balance 3.20 (a jerk
  equation); the twin uses the force F itself with the MuJoCo mechanics;
* Table 3.1 gives mu = 0.17e-5 kgf s/m^2, read as 1.67e-5 Pa s (air);
* Kcr = g(V) is the mean of the three lines of Table 7.1,
  Kcr = 0.523 V - 2.30, clipped at zero; the valve is closed below 4 V;
* the Aeff slope is l_c = -0.0093 with the valve closed (Kcr = 0) and
  l_o = -0.025 with it open (§2.1.4), dVs/dXr = Ab = 0.0042 m^2 (Table 3.1);
* the process is isothermal (the model holds T constant); Kamp (Table 3.2)
  is an excitation fudge with no physics and is not used.

With these numbers the laminar conductance equalizes the two pressures in
about 0.2 ms, i.e. the valve acts fully open at every excitation frequency once
Kcr > 0. The flow term is linear in Pr - Ps for a given Pr + Ps, so each step
relaxes the difference exactly (exponential) while keeping Vs Ps + Vr Pr (the
isothermal air mass) constant.
"""

from __future__ import annotations

import math

from ..params import RigParams
from .base import PneumaticModel


class ThesisModel(PneumaticModel):
    """Isothermal spring + accumulator with the thesis's laminar pipe and Kcr(V)."""

    name = "thesis"

    def __init__(self, params: RigParams) -> None:
        super().__init__(params)
        th, gas, pipe, valve = params.thesis, params.gas, params.pipe, params.valve
        self.gamma = gas.gamma
        self.rt = gas.gas_constant * gas.temperature
        self.aeff0 = params.spring.aeff0
        self.vs0 = th.volume0
        self.ab = th.ab
        self.lc = th.lc
        self.lo = th.lo
        self.vr = params.accumulator.volume
        self.laminar = math.pi * pipe.diameter**4 / (128.0 * th.viscosity * pipe.length)  # m^3/(Pa s)
        self.kcr_slope = th.kcr_slope
        self.kcr_offset = th.kcr_offset
        self.crack_voltage = valve.crack_voltage
        self.voltage_span = valve.full_voltage - valve.crack_voltage
        self.reset()

    def kcr(self, opening: float) -> float:
        """Tuning factor Kcr for a valve opening 0..1 (via its equivalent voltage)."""
        if opening <= 0.0:
            return 0.0
        voltage = self.crack_voltage + opening * self.voltage_span
        return max(0.0, self.kcr_slope * voltage + self.kcr_offset)

    def reset(self, xr: float = 0.0) -> None:
        p = self.params
        self.vs = self.vs0 + self.ab * xr
        self.ps = p.equilibrium_pressure()
        self.pr = p.accumulator_start_pressure()
        self.ts = self.tr = p.gas.temperature
        self.ms = self.ps * self.vs / self.rt
        self.mr = self.pr * self.vr / self.rt
        self.mdot = 0.0
        self.slope = self.lc

    def area(self, xr: float) -> float:
        return self.aeff0 + self.slope * xr

    def force(self, xr: float) -> float:
        return (self.ps - self.ambient) * (self.aeff0 + self.slope * xr)

    def advance(self, xr: float, opening: float, dt: float) -> float:
        vs = self.vs0 + self.ab * xr
        ps = self.ps * self.vs / vs  # isothermal volume change (3.22 second term)
        self.vs = vs
        pr = self.pr
        vr = self.vr
        kcr = self.kcr(opening)
        pr_old = pr
        if kcr > 0.0:
            cr = kcr * self.laminar
            rate = self.gamma * cr * (pr + ps) / (2.0 * vr) * (1.0 + vr / vs)
            diff = (pr - ps) * math.exp(-rate * dt)
            held = vr * pr + vs * ps
            pr = (held + vs * diff) / (vr + vs)
            ps = pr - diff
            self.slope = self.lo
        else:
            self.slope = self.lc
        self.ps, self.pr = ps, pr
        self.ms = ps * vs / self.rt
        self.mr = pr * vr / self.rt
        self.mdot = (pr - pr_old) * vr / (self.rt * dt)
        return (ps - self.ambient) * (self.aeff0 + self.slope * xr)
