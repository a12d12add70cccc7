"""The linear modes of a described rig at its trim: the whole step (mechanics and gas network) linearized numerically.

The state is every joint's position and velocity, every gas chamber's mass and temperature and every spring's
stroke of the last step (its gas volume: a step compresses the gas from it to the new stroke); one physics step
(the network's gas step, the springs' forces, ``mj_step``) maps it to the next. Central differences about the trim
give the step's Jacobian A; its eigenvalues mu are the discrete poles, ``lambda = ln(mu) / dt`` the continuous
ones, and the modes are those with an oscillating pair: natural frequency ``|lambda|``, damping ratio
``-Re(lambda) / |lambda|``, the shape read on the carrier's heave, pitch and roll.

Dry friction (the guides', the bags') is a constraint MuJoCo switches on and off, not a linear element: it is
set to zero for the linearization (a mode's frequency and its viscous damping are what remain). The posts are part
of the state (their servo loops are stiff, 20 Hz by default: their own modes lie above the carrier's).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..rig.description import Described
from ..rig.description.gas import network_gas
from ..rig.description.trim import trim
from ..rig.network_model import NetworkRig
from ..rig.params import STANDARD_GRAVITY
from ..rig.pneumatics.network import C_FIXED_PRESSURE, C_MASS, C_TEMPERATURE, C_VOLUME, S_CHAMBER, S_XR, spring_volume
from ..rig.shaker import ShakerServo
from ..rig.valve import Valve

CARRIER_FREEDOMS = ("heave", "pitch", "roll")


@dataclass(frozen=True)
class Mode:
    frequency_hz: float
    """Undamped natural frequency |lambda| / 2 pi [Hz]."""
    damping_ratio: float
    shape: dict[str, float]
    """The mode's amplitude on the carrier's freedoms (heave [m], pitch and roll [rad]), largest 1 in magnitude."""

    @property
    def dominant(self) -> str:
        return max(self.shape, key=lambda k: abs(self.shape[k]))


def network_modes(described: Described, rate: float = 2000.0, voltages: dict[str, float] | None = None, below_hz: float = 10.0) -> list[Mode]:
    """The carrier's oscillating modes below ``below_hz`` at the trim, valves held at ``voltages`` [V] (default 0: closed)."""
    dt = 1.0 / rate
    t = trim(described)
    rig = NetworkRig(described, t, dt)
    m = rig.model
    m.dof_frictionloss[:] = 0.0
    m.tendon_frictionloss[:] = 0.0
    gas = network_gas(described, dt, t)
    spec = described.description
    for i, (name, valve_spec) in enumerate(spec.valves.items()):
        valve = Valve(valve_spec, dt)
        valve.settle((voltages or {}).get(name, 0.0))
        gas.openings[i] = valve.opening
    posts_of = described.network.posts_of
    offsets = [
        ShakerServo(post, post.table_mass * STANDARD_GRAVITY + sum(t.springs[s].load for s, p in posts_of.items() if p == name)).offset
        for name, post in spec.posts.items()
    ]
    nq, nv = m.nq, m.nv
    gas_rows = np.flatnonzero(gas.ch[:, C_FIXED_PRESSURE] <= 0.0)
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, rig.home)
    n_springs, n_gas = len(spec.springs), len(gas_rows)
    x0 = np.concatenate([data.qpos, data.qvel, gas.ch[gas_rows, C_MASS], gas.ch[gas_rows, C_TEMPERATURE], np.zeros(n_springs)])
    ch0, sp0, paths0 = gas.ch.copy(), gas.sp.copy(), gas.paths.copy()

    def strokes(qpos: np.ndarray) -> np.ndarray:
        return np.array([sum(rig.stroke_coef[s, w] * qpos[q] for w, q in enumerate(rig.stroke_qpos[s]) if q >= 0) for s in range(len(spec.springs))])

    def step(x: np.ndarray) -> np.ndarray:
        gas.ch[:], gas.sp[:], gas.paths[:] = ch0, sp0, paths0
        data.qpos[:], data.qvel[:] = x[:nq], x[nq : nq + nv]
        data.qacc_warmstart[:] = 0.0
        gas.ch[gas_rows, C_MASS] = x[nq + nv : nq + nv + n_gas]
        gas.ch[gas_rows, C_TEMPERATURE] = x[nq + nv + n_gas : nq + nv + 2 * n_gas]
        last = x[nq + nv + 2 * n_gas :]
        for s in range(n_springs):  # the gas volume at the last step's stroke: this step compresses it to the new one
            gas.ch[int(gas.sp[s, S_CHAMBER]), C_VOLUME] = spring_volume(gas.sp, s, gas.tables, float(last[s]))
            gas.sp[s, S_XR] = last[s]
        xr = strokes(data.qpos)
        force = gas.advance(np.concatenate([xr, np.zeros(len(gas.pistons))]))  # a piston held where it starts
        data.ctrl[rig.spring_actuator] = force[:n_springs]
        data.ctrl[rig.post_actuator] = offsets
        mujoco.mj_step(m, data)
        return np.concatenate([data.qpos, data.qvel, gas.ch[gas_rows, C_MASS], gas.ch[gas_rows, C_TEMPERATURE], xr])

    scale = np.concatenate([np.full(nq, 1e-5), np.full(nv, 1e-4), np.abs(x0[nq + nv : nq + nv + 2 * n_gas]) * 1e-6, np.full(n_springs, 1e-5)])
    a = np.empty((len(x0), len(x0)))
    for i, h in enumerate(scale):
        e = np.zeros(len(x0))
        e[i] = h
        a[:, i] = (step(x0 + e) - step(x0 - e)) / (2 * h)
    mu, vectors = np.linalg.eig(a)
    modes = []
    carrier = [int(q) for q in rig.carrier_qpos]
    for k in np.flatnonzero(mu.imag > 1e-12):
        lam = np.log(mu[k]) / dt
        wn = abs(lam)
        if wn / (2 * math.pi) > below_hz:
            continue
        shape = {name: vectors[q, k] for name, q in zip(CARRIER_FREEDOMS, carrier, strict=True) if q >= 0}
        big = max(shape.values(), key=abs)
        modes.append(Mode(wn / (2 * math.pi), -lam.real / wn, {name: float((v / big).real) for name, v in shape.items()}))
    return sorted(modes, key=lambda mode: mode.frequency_hz)
