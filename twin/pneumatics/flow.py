"""Mass flow through the valve orifice and the pipe in series.

The path spring -> pipe -> valve -> pipe -> accumulator is treated as one
restriction:

* turbulent losses (orifice, pipe friction at a fixed Darcy factor, entry/exit)
  combine into one equivalent flow area, ``1/A^2 = 1/(Cd*Av)^2 + K/Ap^2``;
* that area passes the isentropic (compressible) orifice flow, subsonic above
  the critical pressure ratio b = (2/(gamma+1))^(gamma/(gamma-1)) ~ 0.528 and
  choked (independent of downstream pressure) below it;
* laminar pipe friction (Hagen-Poiseuille, dP = R_lam * mdot) is added in
  series, which keeps the conductance finite as the pressure difference goes
  to zero (the pure orifice law has infinite slope there);
* optionally (``rig.valve.laminar_resistance`` > 0) a laminar resistance of the
  valve's own passage, R_v / opening at the opening's share of the full area:
  at small lifts the gap flow of a proportional poppet valve is viscous
  (Reynolds number of the gap ~1e3), so it conducts in proportion to dP
  rather than sqrt(dP) and loses less of its conductance at large pressure
  swings than a sharp orifice does.

Combining the two: with the turbulent law written as ``dP = a * mdot^2`` (``a``
taken from the compressible flow at the actual pressures), the series flow
solves ``a mdot^2 + R_lam mdot = dP``.
"""

from __future__ import annotations

import math


def critical_pressure_ratio(gamma: float) -> float:
    """Downstream/upstream pressure ratio below which an orifice chokes."""
    return (2.0 / (gamma + 1.0)) ** (gamma / (gamma - 1.0))


def orifice_mass_flow(p_up: float, t_up: float, p_down: float, area: float, gamma: float, gas_constant: float) -> float:
    """Isentropic orifice mass flow [kg/s], upstream to downstream, >= 0.

    Parameters
    ----------
    p_up, p_down : float
        Absolute upstream and downstream pressures [Pa], ``p_up >= p_down``.
    t_up : float
        Upstream stagnation temperature [K].
    area : float
        Effective flow area (discharge coefficient included) [m^2].
    """
    if area <= 0.0 or p_up <= p_down:
        return 0.0
    ratio = p_down / p_up
    g = gamma
    if ratio <= critical_pressure_ratio(g):
        return area * p_up * math.sqrt(g / (gas_constant * t_up)) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
    psi = ratio ** (2.0 / g) - ratio ** ((g + 1.0) / g)
    return area * p_up * math.sqrt(2.0 * g / ((g - 1.0) * gas_constant * t_up) * psi)


class FlowPath:
    """Valve + pipe between the air spring and the accumulator.

    Parameters
    ----------
    valve_area_full : float
        Cd * pi/4 * d_orifice^2 at full opening [m^2].
    pipe_area : float
        Pipe bore area [m^2].
    pipe_loss : float
        Turbulent loss coefficient of the pipe, f L/D + minor losses [1].
    laminar_resistance_mu : float
        32 mu L / (D^2 Ap) [Pa s / m^3 * ...]; the laminar resistance is this
        divided by the gas density [Pa / (kg/s)].
    valve_laminar_resistance : float
        Volumetric laminar resistance of the valve passage at full opening
        [Pa s / m^3], scaled by valve_area_full / area (1 / opening); 0 = none.
    """

    def __init__(self, valve_area_full: float, pipe_area: float, pipe_loss: float, laminar_resistance_mu: float, gamma: float, gas_constant: float,
                 valve_laminar_resistance: float = 0.0) -> None:
        self.valve_area_full = valve_area_full
        self.pipe_area = pipe_area
        self.pipe_loss = pipe_loss
        self.laminar_resistance_mu = laminar_resistance_mu
        self.gamma = gamma
        self.gas_constant = gas_constant
        g = gamma
        self.critical_ratio = critical_pressure_ratio(g)
        self._choked = math.sqrt(g / gas_constant) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
        self._subsonic = 2.0 * g / ((g - 1.0) * gas_constant)
        self._inv_gamma = 1.0 / g
        self._laminar_rt = laminar_resistance_mu * gas_constant
        self._valve_laminar_rt = valve_laminar_resistance * valve_area_full * gas_constant  # / area gives R_v / opening
        self.equivalent_area = self.area_function()
        self.mass_flow = self.flow_function()

    @classmethod
    def from_params(cls, params) -> "FlowPath":
        """Build from a :class:`twin.params.RigParams`."""
        v, p, gas = params.valve, params.pipe, params.gas
        pipe_area = math.pi / 4 * p.diameter**2
        return cls(
            valve_area_full=v.discharge_coefficient * math.pi / 4 * v.orifice_diameter**2,
            pipe_area=pipe_area,
            pipe_loss=p.friction_factor * p.length / p.diameter + p.minor_loss,
            laminar_resistance_mu=32.0 * gas.viscosity * p.length / (p.diameter**2 * pipe_area),
            gamma=gas.gamma,
            gas_constant=gas.gas_constant,
            valve_laminar_resistance=v.laminar_resistance,
        )

    def area_function(self):
        """The turbulent series area as a function ``equivalent_area(opening)`` [m^2] of the valve opening (0..1).

        ``1/A^2 = 1/(Cd Av u)^2 + K/Ap^2``, written ``A = a / sqrt(1 + a^2 K/Ap^2)``
        with ``a = Cd Av u``. The valve's effective area is linear in the
        opening (and so in the driver voltage between 4 and 9 V), as the
        thesis's Kcr = g(V) of Table 7.1, a conductance factor linear in
        voltage, suggests. A closure: with a moving valve it runs every
        physics step.
        """
        full, pipe = self.valve_area_full, self.pipe_loss / self.pipe_area**2
        sqrt = math.sqrt

        def equivalent_area(opening: float) -> float:
            a = full * opening
            return 0.0 if a <= 0.0 else a / sqrt(1.0 + pipe * a * a)  # a NaN opening stays NaN

        return equivalent_area

    def flow_function(self):
        """The series mass flow as a function ``mass_flow(p_up, t_up, p_down, area)`` [kg/s] >= 0.

        From the upstream to the downstream chamber; ``area`` is
        :meth:`equivalent_area` for the current opening. Same law as
        :func:`orifice_mass_flow`, written as a closure over the path's
        constants: it runs every physics step, where attribute look-ups and a
        method call would cost a noticeable share of the step.
        """
        laminar_rt, valve_laminar_rt = self._laminar_rt, self._valve_laminar_rt
        critical_ratio, choked, subsonic, inv_gamma = self.critical_ratio, self._choked, self._subsonic, self._inv_gamma
        sqrt = math.sqrt

        def mass_flow(p_up: float, t_up: float, p_down: float, area: float) -> float:
            dp = p_up - p_down
            if area <= 0.0 or dp <= 0.0:
                return 0.0
            b = (laminar_rt + valve_laminar_rt / area) * t_up / p_up
            ratio = p_down / p_up
            if ratio <= critical_ratio:
                turbulent = area * p_up * choked / sqrt(t_up)
            else:
                root = ratio**inv_gamma
                psi = root * (root - ratio)  # ratio^(2/gamma) - ratio^((gamma+1)/gamma)
                if psi <= 0.0:  # pressure ratio rounds to 1: purely laminar
                    return dp / b
                turbulent = area * p_up * sqrt(subsonic * psi / t_up)
            a = dp / (turbulent * turbulent)
            return 2.0 * dp / (b + sqrt(b * b + 4.0 * a * dp))

        return mass_flow
