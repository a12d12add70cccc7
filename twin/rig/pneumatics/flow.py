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
* optionally (``rig.valve.laminar_resistance`` > 0) a loss of the valve's own
  passage linear in the volume flow, dP = (R_v / opening) Q. It is an
  empirical term, not a laminar-flow model: at the rig's flows (a few g/s)
  the Reynolds number of the valve gap is ~1e4, so the gap itself is not
  viscous. It stands for whatever makes the measured path lose less of its
  conductance at large pressure swings than a sharp orifice (sqrt(dP)) does:
  without it no orifice size fits the swept-sine identification at 0.2 and
  0.7 in at once (:mod:`twin.analysis.calibrate`), and the calibration sets it.

Combining the two: with the turbulent law written as ``dP = a * mdot^2`` (``a``
taken from the compressible flow at the actual pressures), the series flow
solves ``a mdot^2 + R_lam mdot = dP``.
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel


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


NO_VALVE_AREA = 1e12
"""The orifice area [m^2] of a path without a valve: ``1/A^2 = 1/a^2 + K/Ap^2`` is then ``K/Ap^2`` to rounding."""

# Layout of FlowPath.constants, the flat array the compiled kernels read.
FULL_AREA, PIPE_LOSS_PER_AREA2, LAMINAR_RT, VALVE_LAMINAR_RT, CRITICAL_RATIO, CHOKED, SUBSONIC, INV_GAMMA = range(8)
N_FLOW_CONSTANTS = 8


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
        Volumetric linear-loss resistance R_v of the valve passage at full
        opening [Pa s / m^3], scaled 1 / opening; 0 = none.
    """

    def __init__(
        self,
        valve_area_full: float,
        pipe_area: float,
        pipe_loss: float,
        laminar_resistance_mu: float,
        gamma: float,
        gas_constant: float,
        valve_laminar_resistance: float = 0.0,
    ) -> None:
        self.valve_area_full = valve_area_full
        self.pipe_area = pipe_area
        self.pipe_loss = pipe_loss
        self.laminar_resistance_mu = laminar_resistance_mu
        self.gamma = gamma
        self.gas_constant = gas_constant
        g = gamma
        self.critical_ratio = critical_pressure_ratio(g)
        c = self.constants = np.empty(N_FLOW_CONSTANTS)  # read by the compiled kernels
        c[FULL_AREA] = valve_area_full
        c[PIPE_LOSS_PER_AREA2] = pipe_loss / pipe_area**2
        c[LAMINAR_RT] = laminar_resistance_mu * gas_constant
        c[VALVE_LAMINAR_RT] = valve_laminar_resistance * gas_constant  # / opening gives R_v / opening
        c[CRITICAL_RATIO] = self.critical_ratio
        c[CHOKED] = math.sqrt(g / gas_constant) * (2.0 / (g + 1.0)) ** ((g + 1.0) / (2.0 * (g - 1.0)))
        c[SUBSONIC] = 2.0 * g / ((g - 1.0) * gas_constant)
        c[INV_GAMMA] = 1.0 / g

    @classmethod
    def from_params(cls, params) -> FlowPath:
        """Build from a :class:`twin.rig.params.RigParams` (its one pipe and valve)."""
        return cls.from_parts(params.pipe, params.valve, params.gas)

    @classmethod
    def from_parts(cls, pipe, valve, gas) -> FlowPath:
        """Build from a pipe (:class:`~twin.rig.params.PipeParams`, or None: no pipe, the valve alone), a valve
        (:class:`~twin.rig.params.ValveParams`, or None: the pipe alone, always open) and the gas (``GasParams``).

        Without a valve the path's orifice area is :data:`NO_VALVE_AREA`, so large that the series area is the
        pipe's own to rounding; without a pipe there is neither pipe loss nor laminar resistance (the orifice alone).
        """
        if valve is not None:
            valve_area = valve.discharge_coefficient * math.pi / 4 * valve.orifice_diameter**2
            valve_laminar = valve.laminar_resistance
        else:
            valve_area, valve_laminar = NO_VALVE_AREA, 0.0
        if pipe is None:
            return cls(valve_area, 1.0, 0.0, 0.0, gas.gamma, gas.gas_constant, valve_laminar)
        pipe_area = math.pi / 4 * pipe.diameter**2
        return cls(
            valve_area_full=valve_area,
            pipe_area=pipe_area,
            pipe_loss=pipe.friction_factor * pipe.length / pipe.diameter + pipe.minor_loss,
            laminar_resistance_mu=32.0 * gas.viscosity * pipe.length / (pipe.diameter**2 * pipe_area),
            gamma=gas.gamma,
            gas_constant=gas.gas_constant,
            valve_laminar_resistance=valve_laminar,
        )

    def equivalent_area(self, opening: float) -> float:
        """The turbulent series area [m^2] at valve opening ``opening`` (0..1); see :func:`series_area`."""
        return series_area(opening, self.constants)

    def mass_flow(self, p_up: float, t_up: float, p_down: float, opening: float) -> float:
        """The series mass flow [kg/s] >= 0 from the upstream to the downstream chamber at valve ``opening``; see :func:`series_mass_flow`."""
        return series_mass_flow(p_up, t_up, p_down, opening, series_area(opening, self.constants), self.constants)


@kernel
def series_area(opening: float, f: np.ndarray) -> float:
    """The turbulent series area [m^2] of the valve (opening 0..1) and the pipe.

    ``1/A^2 = 1/(Cd Av u)^2 + K/Ap^2``, written ``A = a / sqrt(1 + a^2 K/Ap^2)``
    with ``a = Cd Av u``. The valve's effective area is linear in the
    opening (and so in the driver voltage between 4 and 9 V), as the
    thesis's Kcr = g(V) of Table 7.1, a conductance factor linear in
    voltage, suggests. ``f`` is :attr:`FlowPath.constants`. A NaN opening
    gives NaN.
    """
    a = f[FULL_AREA] * opening
    return 0.0 if a <= 0.0 else a / math.sqrt(1.0 + f[PIPE_LOSS_PER_AREA2] * a * a)


@kernel
def series_mass_flow(p_up: float, t_up: float, p_down: float, opening: float, area: float, f: np.ndarray) -> float:
    """Mass flow [kg/s] >= 0 through the path from the upstream to the downstream chamber.

    ``p_up``, ``p_down``: absolute pressures [Pa]; ``t_up``: upstream
    temperature [K]; ``opening``: valve opening 0..1 and ``area`` its
    :func:`series_area` [m^2]; ``f``: :attr:`FlowPath.constants`. Same
    compressible law as :func:`orifice_mass_flow`, in series with the
    pipe's laminar resistance and the valve's linear loss (module
    docstring). Compiled: it runs every physics step.
    """
    dp = p_up - p_down
    if area <= 0.0 or dp <= 0.0:
        return 0.0
    b = (f[LAMINAR_RT] + f[VALVE_LAMINAR_RT] / opening) * t_up / p_up
    ratio = p_down / p_up
    if ratio <= f[CRITICAL_RATIO]:
        turbulent = area * p_up * f[CHOKED] / math.sqrt(t_up)
    else:
        root = ratio ** f[INV_GAMMA]
        psi = root * (root - ratio)  # ratio^(2/gamma) - ratio^((gamma+1)/gamma)
        if psi <= 0.0:  # pressure ratio rounds to 1: purely laminar
            return dp / b
        turbulent = area * p_up * math.sqrt(f[SUBSONIC] * psi / t_up)
    if turbulent <= 0.0:  # an area so small that the orifice flow underflows: nothing passes
        return 0.0
    a = dp / (turbulent * turbulent)
    return 2.0 * dp / (b + math.sqrt(b * b + 4.0 * a * dp))
