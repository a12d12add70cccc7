"""Continuous skyhook written as a user's controller plugin (the built-in ``[controller] type = "skyhook"``, ``mode = "continuous"``).

Run it with the scenario next to this file::

    twin run examples/controllers/skyhook_plugin.toml

It uses the twin's own building blocks, as a user may: the state-variable filters that turn the displacement
transducers into velocities, and the Appendix D chain that turns a damping force demand into a valve voltage
(``C = F / (Xs' - Xd')`` clipped to the amplitude row's range, ``V = f(C)``). Its run equals the built-in skyhook's,
bit for bit.
"""

from __future__ import annotations

from twin.control import Controller
from twin.control.estimators import StateVariableFilter
from twin.control.mapping import DampingToVoltage

INCH = 0.0254  # m


class SkyhookPlugin(Controller):
    """Skyhook damping ``F = c_sky Xs'``, realized by the valve where it can be (``Xs' (Xs' - Xd') > 0``)."""

    name = "skyhook_plugin"
    signals = ("vs_m_s", "vr_m_s", "f_demand_n", "c_n_s_m")  # recorded as ctrl_vs_m_s ... (units from the suffixes)
    param_units = {  # [controller.params] quantities: name -> the SI unit the constructor gets
        "c_sky": "N*s/m",
        "velocity_bandwidth": "Hz",
        "amplitude_time_constant": "s",
        "row_hysteresis": "m",
        "velocity_deadband": "m/s",
    }

    def __init__(
        self,
        rate: float,
        c_sky: float = 1500.0,
        velocity_bandwidth: float = 20.0,
        mapping: int = 2,
        amplitude_time_constant: float = 2.0,
        row_hysteresis: float = 0.02 * INCH,
        velocity_deadband: float = 0.02,
        fit: str = "printed",
    ) -> None:
        super().__init__(rate)
        if not c_sky > 0:
            raise ValueError(f"c_sky must be positive, got {c_sky:g} N*s/m")
        self.c_sky = c_sky
        self.damper = DampingToVoltage(rate, mapping, amplitude_time_constant, row_hysteresis, velocity_deadband, fit)
        self.filter_s = StateVariableFilter(rate, velocity_bandwidth)
        self.filter_d = StateVariableFilter(rate, velocity_bandwidth)
        self.reset()

    def reset(self) -> None:
        self.damper.reset()
        self.filter_s.reset()
        self.filter_d.reset()
        self.vs = self.vr = self.f = 0.0

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        _, self.vs = self.filter_s.update(xs)
        _, vd = self.filter_d.update(xd)
        self.vr = self.vs - vd
        self.f = self.c_sky * self.vs
        return self.damper.command(self.f, self.vr, xd)

    def outputs(self) -> tuple[float, ...]:
        return (self.vs, self.vr, self.f, self.damper.c)
