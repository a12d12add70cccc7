"""Classic semi-active baselines: skyhook and groundhook, on/off and continuous.

Sign convention as the thesis's Eq. 6.10: the valve makes a damping force
``F = C (Xs' - Xd')`` that pushes the carrier down when positive, and ``C``
can only be positive (a valve dissipates).

* **Skyhook** wants a damper from the carrier to the sky, force
  ``F = c_sky Xs'``. It is realizable when ``Xs' (Xs' - Xd') > 0``.
* **Groundhook** wants a damper from the base to the ground, force on the
  base ``-c_gnd Xd'``, i.e. ``F = -c_gnd Xd'``; realizable when
  ``-Xd' (Xs' - Xd') > 0``. (On this rig the base is position controlled, so
  groundhook cannot change the base motion; it is here so every scenario can
  run every baseline.)

**On/off**: the valve goes to ``v_on`` while the condition holds and to
``v_off`` otherwise; within ``|v| < v_eps`` of either velocity the last state
is kept (no chatter on noise). ``v_on`` defaults to the voltage of peak
damping of the Appendix D row for the estimated excitation amplitude (where
mapping 1 meets mapping 2, 5.75-7 V); ``v_off`` to 0 V (valve shut: no flow,
the least damping). **Continuous**: the demanded force goes through the same
damping-to-voltage chain as the hybrid controller (``C = F / (Xs' - Xd')``,
clipped to the row's range, ``V = f(C)``), so a non-realizable demand gets the
row's least damping.

Velocities come from the same kind of state-variable filters as the hybrid (``velocity_bandwidth``, 20 Hz default).
"""

from __future__ import annotations

from abc import abstractmethod

from .base import Controller
from .estimators import StateVariableFilter
from .mapping import PEAK_DAMPING_VOLTAGE_IN, DampingToVoltage


def realize(
    mode: str, damper: DampingToVoltage, f: float, vr: float, v_ref: float, xd: float, on: bool, v_on: float | None, v_off: float
) -> tuple[float, bool]:
    """The valve voltage [V] that makes the demanded force ``f`` [N] where a valve can, and the new on/off state.

    ``vr``: the relative velocity ``Xs' - Xd'`` [m/s] across the valve's spring; ``v_ref``: the velocity whose
    magnitude must pass the damper's dead band before an on/off law switches (the skyhook's ``Xs'``); ``xd``: the
    base displacement [m] whose amplitude picks the Appendix D row; ``on``: the on/off state so far (module notes)."""
    if mode == "continuous":
        return damper.command(f, vr, xd), f * vr > 0.0
    row = damper.track_amplitude(xd)
    eps = damper.v_eps
    if (vr > eps or vr < -eps) and (v_ref > eps or v_ref < -eps):
        on = f * vr > 0.0
    volts_on = PEAK_DAMPING_VOLTAGE_IN[row.amplitude_in] if v_on is None else v_on
    return (volts_on if on else v_off), on


class _SemiActive(Controller):
    signals = ("vs_m_s", "vr_m_s", "f_demand_n", "on", "c_n_s_m", "amp_m")  # the commanded V is the valve_voltage_v channel

    def __init__(
        self, rate: float, mode: str, gain: float, damper: DampingToVoltage, velocity_bandwidth: float, v_on: float | None, v_off: float
    ) -> None:
        super().__init__(rate)
        if mode not in ("on_off", "continuous"):
            raise ValueError(f"mode must be 'on_off' or 'continuous', got {mode!r}")
        self.mode, self.gain = mode, gain
        self.damper = damper
        self.v_on, self.v_off = v_on, v_off
        self.filter_s = StateVariableFilter(rate, velocity_bandwidth)
        self.filter_d = StateVariableFilter(rate, velocity_bandwidth)
        self.reset()

    def reset(self) -> None:
        self.damper.reset()
        self.filter_s.reset()
        self.filter_d.reset()
        self.vs = self.vr = self.f = 0.0
        self.on = False
        self.volts = self.v_off

    @abstractmethod
    def _demand(self, vs: float, vd: float) -> tuple[float, float]:
        """(desired force F [N], the velocity whose sign with vr decides realizability)."""

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        _, vs = self.filter_s.update(xs)
        _, vd = self.filter_d.update(xd)
        vr = vs - vd
        self.vs, self.vr = vs, vr
        f, v_ref = self._demand(vs, vd)
        self.f = f
        self.volts, self.on = realize(self.mode, self.damper, f, vr, v_ref, xd, self.on, self.v_on, self.v_off)
        return self.volts

    def outputs(self) -> tuple[float, ...]:
        d = self.damper
        return (self.vs, self.vr, self.f, 1.0 if self.on else 0.0, d.c if self.mode == "continuous" else 0.0, d.amplitude)


class Skyhook(_SemiActive):
    """Skyhook damping ``F = c_sky Xs'``, on/off or continuous (see module notes)."""

    name = "skyhook"

    def _demand(self, vs: float, vd: float) -> tuple[float, float]:
        return self.gain * vs, vs


class Groundhook(_SemiActive):
    """Groundhook damping ``F = -c_gnd Xd'``, on/off or continuous (see module notes)."""

    name = "groundhook"

    def _demand(self, vs: float, vd: float) -> tuple[float, float]:
        return -self.gain * vd, vd
