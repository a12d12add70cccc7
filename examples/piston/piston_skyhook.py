"""Skyhook force from the accumulator's piston: a variable-volume accumulator used as an active actuator.

Run it with the scenario next to this file (the thesis rig with a piston accumulator, ``wang2012_piston``)::

    twin run examples/piston/piston_skyhook.toml

With the valve open the spring and the accumulator share one gas pressure; the piston changing the volume by
``dV`` changes it by ``dP = -gamma P dV / V`` (quick motion: adiabatic) and the spring's force by ``Aeff dP``.
The law asks for the skyhook force ``F = -c_sky Xs'`` (pushing the carrier down when it rises) and moves the
piston to ``x = dV / A_piston`` with ``dV = c_sky Xs' V / (gamma P Aeff)``, clipped to the piston's travel: zero
on average, so the carrier's height does not drift. ``Xs'`` comes from the position transducer above the spring
through the twin's state-variable filter; ``P`` from the spring's pressure transducer. The valve is held at
``volts``. The geometry (piston area, Aeff, the gas volume at x = 0) defaults to ``wang2012_piston``'s.
"""

from __future__ import annotations

from twin.control import RigController
from twin.control.estimators import StateVariableFilter

GAMMA = 1.4
AMBIENT = 101325.0  # Pa


class PistonSkyhook(RigController):
    """Skyhook force ``-c_sky Xs'`` made by the accumulator's piston, the valve at ``volts``."""

    name = "piston_skyhook"
    inputs = ("xs_spring", "p_spring")
    commands = ("valve", "accumulator")
    signals = ("vs_m_s", "f_demand_n", "x_demand_m")
    param_units = {"c_sky": "N*s/m", "volts": "V", "velocity_bandwidth": "Hz", "piston_area": "m^2", "aeff": "m^2", "volume": "m^3", "stroke": "m"}

    def __init__(
        self,
        rate: float,
        c_sky: float = 3000.0,
        volts: float = 9.0,
        velocity_bandwidth: float = 20.0,
        piston_area: float = 0.05,
        aeff: float = 0.0058,
        volume: float = 0.0203,
        stroke: float = 0.15,
    ) -> None:
        super().__init__(rate)
        self.c_sky, self.volts, self.area, self.aeff, self.volume, self.stroke = c_sky, volts, piston_area, aeff, volume, stroke
        self.filter = StateVariableFilter(rate, velocity_bandwidth)
        self.vs = self.force = self.x = 0.0

    def reset(self) -> None:
        self.filter.reset()
        self.vs = self.force = self.x = 0.0

    def update(self, t: float, readings) -> list[float]:
        _, self.vs = self.filter.update(readings["xs_spring"])
        pressure = readings["p_spring"] + AMBIENT  # the transducer reads gauge
        self.force = -self.c_sky * self.vs
        dv = -self.force * self.volume / (GAMMA * pressure * self.aeff)
        self.x = max(-self.stroke, min(self.stroke, dv / self.area))
        return [self.volts, self.x]

    def outputs(self) -> tuple[float, ...]:
        return (self.vs, self.force, self.x)
