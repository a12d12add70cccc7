"""The controller interface: sampled, sensor-driven valve voltage commands."""

from __future__ import annotations

from abc import ABC, abstractmethod


class Controller(ABC):
    """A valve controller running at its own sample rate on transducer signals.

    The simulator calls :meth:`update` every control period with the A/D
    readings converted to SI (carrier and base displacement from nominal [m],
    spring gauge pressure [Pa]) and applies the returned driver voltage [V]
    until the next sample (zero-order hold). Controllers never see the
    simulator's true state.

    ``signals`` names the internal signals the controller exposes (e.g.
    reference, force, damping); :meth:`outputs` returns their current values in
    the same order, in SI units. They are recorded as ``ctrl_<name>`` channels.
    """

    name: str = ""
    signals: tuple[str, ...] = ()

    def __init__(self, rate: float) -> None:
        self.rate = rate  # Hz
        self.dt = 1.0 / rate

    def reset(self) -> None:  # noqa: B027 - an optional hook: stateless laws need not override it
        """Clear internal state before a run."""

    @abstractmethod
    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        """Return the valve driver voltage [V] for the sample at time ``t`` [s]."""

    def outputs(self) -> tuple[float, ...]:
        """Current values of :attr:`signals`."""
        return ()
