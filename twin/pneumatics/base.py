"""The interface every pneumatic model implements."""

from __future__ import annotations

from abc import ABC, abstractmethod

from ..params import RigParams


class PneumaticModel(ABC):
    """Air spring + accumulator gas states and the spring force they give.

    The simulator calls :meth:`advance` once per physics step, before
    ``mj_step``, with the stroke reached at the start of that step and the
    valve opening; the model moves its gas states over ``dt`` and returns the
    air-spring force for the coming step.

    Attributes (read after :meth:`advance`)
    ----------------------------------------
    ps, pr : float
        Absolute spring and accumulator pressures [Pa].
    ts, tr : float
        Gas temperatures [K].
    ms, mr : float
        Gas masses [kg] (the ``thesis`` model reports the isothermal ideal-gas
        equivalent).
    mdot : float
        Mass flow from spring to accumulator over the last step [kg/s].
    """

    name: str = ""
    ps: float
    pr: float
    ts: float
    tr: float
    ms: float
    mr: float
    mdot: float

    def __init__(self, params: RigParams) -> None:
        self.params = params
        self.ambient = params.gas.ambient_pressure

    @abstractmethod
    def reset(self, xr: float = 0.0) -> None:
        """Set the gas to the operating point with the spring at stroke ``xr`` [m]."""

    @abstractmethod
    def advance(self, xr: float, opening: float, dt: float) -> float:
        """Move the gas states to stroke ``xr`` [m] and through ``dt`` [s] of valve flow.

        ``opening`` is the valve's opening fraction 0..1 (of its full flow
        area). Returns the air-spring force (Ps - Pa) * Aeff(xr) [N],
        positive pushing the carrier up.
        """

    def stepper(self, dt: float):
        """``(step, read)`` for a run at a fixed physics step ``dt`` [s].

        ``step(xr, opening)`` does what :meth:`advance` does and returns the
        force [N]; ``read()`` returns ``(ps, pr, ts, tr, ms, mr, mdot)`` and
        leaves the attributes up to date. Models may keep their state in the
        closure between ``read()`` calls for speed; this default just wraps
        :meth:`advance`.
        """

        def step(xr: float, opening: float) -> float:
            return self.advance(xr, opening, dt)

        def read() -> tuple[float, float, float, float, float, float, float]:
            return self.ps, self.pr, self.ts, self.tr, self.ms, self.mr, self.mdot

        return step, read

    @abstractmethod
    def force(self, xr: float) -> float:
        """Air-spring force [N] at stroke ``xr`` with the current gas state."""

    @abstractmethod
    def area(self, xr: float) -> float:
        """Effective area [m^2] used for the force at stroke ``xr``."""

    @property
    def total_mass(self) -> float:
        """Air mass in spring plus accumulator [kg]."""
        return self.ms + self.mr
