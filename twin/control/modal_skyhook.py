"""Modal skyhook: skyhook damping of the body's heave, pitch and roll, shared out to the valves of its springs.

The body's modal velocities are estimated from the corner position transducers: each corner's velocity (the
state-variable filter of :mod:`.estimators`) is, for a rigid body, ``vs_i = vz - x_i wp + y_i wr`` (heave up,
pitch front down, roll left up; ``(x_i, y_i)`` the spring's position from the centre of mass, x forward, y left),
so ``v = G^+ vs`` in the least-squares sense (``G`` the n x m matrix of those rows for the body's m freedoms).
The demanded modal forces are ``F = diag(c_heave, c_pitch, c_roll) v`` (N, N m), realized by corner forces
``f = (G^T)^+ F`` (the smallest set that makes them), each pushing the body down when positive as the single
skyhook's (:mod:`.semiactive`). Each corner's valve then makes its ``f_i`` where it can (``f_i (vs_i - vd_i) > 0``),
on/off or continuously through the Appendix D chain, exactly as the single-spring skyhook does with its one force.

The default gains are the single skyhook's ``c_corner`` at every corner, in modal terms: ``c_heave = n c``,
``c_pitch = c sum x_i^2``, ``c_roll = c sum y_i^2``; with them the law is per-corner skyhook on the rigid-body part
of the corner velocities (a four-corner body's warp left out). Raising one modal gain damps that mode alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from .estimators import StateVariableFilter
from .mapping import DampingToVoltage
from .rig_controller import BindingError, Readings, RigController, RigView
from .semiactive import realize

MODES = ("heave", "pitch", "roll")


class ModalSkyhook(RigController):
    """Skyhook on the body's heave, pitch and roll (module notes); ``damper``: a new V = f(C) chain per corner."""

    name = "modal_skyhook"

    def __init__(
        self,
        rate: float,
        mode: str,
        c_corner: float,
        gains: dict[str, float | None],
        damper: Callable[[], DampingToVoltage],
        velocity_bandwidth: float,
        v_on: float | None,
        v_off: float,
    ) -> None:
        super().__init__(rate)
        if mode not in ("on_off", "continuous"):
            raise ValueError(f"mode must be 'on_off' or 'continuous', got {mode!r}")
        self.mode, self.c_corner, self.given = mode, c_corner, gains
        self.new_damper, self.bandwidth, self.v_on, self.v_off = damper, velocity_bandwidth, v_on, v_off
        self.gains: dict[str, float] = {}

    def bind(self, rig: RigView) -> None:
        freedoms = {"heave": 1, "heave_pitch": 2, "heave_pitch_roll": 3}[rig.dof]
        for unit in rig.units:
            for what, name in (("a position transducer above it", unit.xs), ("one on its post", unit.xd)):
                if name is None:
                    raise BindingError("controller", f"spring {unit.name!r} has no {what}: the modal skyhook reads every corner's xs and xd")
            if unit.valve is None:
                raise BindingError(
                    "controller", f"spring {unit.name!r} has not exactly one commanded valve on its paths: the modal skyhook needs one per spring"
                )
        x = np.array([u.position[0] for u in rig.units])
        y = np.array([u.position[1] for u in rig.units])
        g = np.column_stack([np.ones_like(x), -x, y])[:, :freedoms]
        if np.linalg.matrix_rank(g) < freedoms:
            raise BindingError("controller", f"rig {rig.name!r}: its springs' positions cannot tell its {rig.dof.replace('_', ', ')} apart")
        default = {"heave": len(x) * self.c_corner, "pitch": self.c_corner * float(np.sum(x * x)), "roll": self.c_corner * float(np.sum(y * y))}
        self.gains = {m: (default[m] if self.given.get(m) is None else float(self.given[m])) for m in MODES[:freedoms]}  # type: ignore[arg-type]
        self.estimate = np.linalg.pinv(g)  # corner velocities -> modal velocities
        self.share = np.linalg.pinv(g.T) @ np.diag(list(self.gains.values()))  # modal forces -> corner forces
        self.g = g
        self.units = rig.units
        self.inputs = tuple(n for u in rig.units for n in (u.xs, u.xd))  # type: ignore[misc]
        self.commands = tuple(u.valve for u in rig.units)  # type: ignore[misc]
        self.filters = [(StateVariableFilter(self.rate, self.bandwidth), StateVariableFilter(self.rate, self.bandwidth)) for _ in rig.units]
        self.dampers = [self.new_damper() for _ in rig.units]
        self.signals = tuple(f"v_{m}_{'m_s' if m == 'heave' else 'rad_s'}" for m in self.gains) + tuple(f"f_demand_{u.name}_n" for u in rig.units)
        self.reset()

    def reset(self) -> None:
        if not self.gains:
            return
        for fs, fd in self.filters:
            fs.reset()
            fd.reset()
        for d in self.dampers:
            d.reset()
        n = len(self.units)
        self.on = [False] * n
        self.volts = [self.v_off] * n
        self.vs, self.vr, self.xd = np.zeros(n), np.zeros(n), np.zeros(n)
        self.modal, self.f = np.zeros(self.g.shape[1]), np.zeros(n)

    def update(self, t: float, readings: Readings) -> Sequence[float]:
        v = readings.array
        vs, vr, xd = self.vs, self.vr, self.xd
        for i, (fs, fd) in enumerate(self.filters):
            _, vs[i] = fs.update(float(v[2 * i]))
            _, vd = fd.update(float(v[2 * i + 1]))
            vr[i] = vs[i] - vd
            xd[i] = v[2 * i + 1]
        self.modal = self.estimate @ vs
        self.f = f = self.share @ self.modal
        rigid = self.g @ self.modal  # each corner's velocity as the rigid body moves it
        for i, damper in enumerate(self.dampers):
            self.volts[i], self.on[i] = realize(
                self.mode, damper, float(f[i]), float(vr[i]), float(rigid[i]), float(xd[i]), self.on[i], self.v_on, self.v_off
            )
        return self.volts

    def outputs(self) -> tuple[float, ...]:
        return (*self.modal.tolist(), *self.f.tolist())
