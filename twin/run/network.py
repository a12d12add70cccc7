"""A run of a described network rig: its posts following given base motions, its valves at given voltages.

The compiled loop (:func:`twin.rig.network_stepping.advance_network`) steps the mechanics, every valve and the
whole pneumatic network; this object builds its arrays from the description and its trim, runs it control sample
by control sample and returns every channel of :mod:`twin.rig.description.channels` with the run's events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..rig.description import Described
from ..rig.description.channels import Columns, columns
from ..rig.description.gas import network_gas
from ..rig.description.trim import trim
from ..rig.network_model import NetworkRig
from ..rig.network_stepping import (
    E_WHICH,
    E_XR,
    I_DATA,
    I_INPUT_STEP,
    I_MODEL,
    L_DT,
    L_LSB,
    L_MARGIN,
    L_PA,
    L_RANGE,
    L_SP,
    L_SX,
    WHY_NETWORK,
    advance_network,
)
from ..rig.params import STANDARD_GRAVITY
from ..rig.shaker import ShakerServo
from ..rig.stepping import probe_step
from ..rig.valve import Valve
from .simulation import MAX_LOGGED_HITS, STROKE_OVERRUN_MARGIN, Event


@dataclass
class NetworkResult:
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[Event]
    status: str  # "completed" or "interlock"
    hits: dict[str, int]
    """Bump-stop hits per spring."""
    max_abs_xr_m: dict[str, float]


class NetworkRun:
    """One run of ``described`` at physics ``rate`` [Hz], sampled at ``control_rate`` [Hz], valves at ``voltages`` [V] by name (default 0 V, closed)."""

    def __init__(
        self,
        described: Described,
        *,
        rate: float = 2000.0,
        control_rate: float = 1000.0,
        voltages: dict[str, float] | None = None,
        seed: int = 0,
        free_stroke: bool = False,
    ) -> None:
        self.described = d = described
        spec = d.description
        self.dt = 1.0 / rate
        self.ratio = int(round(rate / control_rate))
        self.trim = t = trim(d)
        self.rig = NetworkRig(d, t, self.dt, free_stroke)
        self.gas = network_gas(d, self.dt, t)
        self.columns: Columns = columns(d, self.gas.chambers, self.gas.path_names)
        unknown = set(voltages or {}) - set(spec.valves)
        if unknown:
            raise ValueError(f"no valve named {', '.join(sorted(unknown))}; the rig's valves: {', '.join(spec.valves) or 'none'}")
        self.valves = []
        for name, valve_spec in spec.valves.items():
            valve = Valve(valve_spec, self.dt)
            valve.settle((voltages or {}).get(name, 0.0))
            self.valves.append(valve)
        self.voltages = np.array([(voltages or {}).get(name, 0.0) for name in spec.valves])
        posts_of = d.network.posts_of
        self.servos = [
            ShakerServo(post, post.table_mass * STANDARD_GRAVITY + sum(t.springs[s].load for s, p in posts_of.items() if p == name))
            for name, post in spec.posts.items()
        ]
        post_names = list(spec.posts)
        self.spring_post = np.array([post_names.index(posts_of[s]) for s in spec.springs], dtype=np.int64)
        self.spring_chamber = np.array([self.gas.chambers.index(s) for s in spec.springs], dtype=np.int64)
        pa = spec.gas.ambient_pressure
        limit = dict.fromkeys(self.gas.chambers, math.inf)
        for s, spring in spec.springs.items():
            limit[s] = pa + spring.max_pressure_gauge
        for path in d.network.paths:
            if path.valve:
                for end in path.ends:
                    limit[end] = min(limit[end], pa + spec.valves[path.valve].max_pressure_gauge)
        self.chamber_limit = np.array([limit[c] for c in self.gas.chambers])
        sensors = spec.sensors
        self.lp = np.array([self.dt, pa, sensors.position_sensitivity, sensors.pressure_sensitivity,
                            2.0 * sensors.adc_range / 2**sensors.adc_bits if sensors.adc_bits else 0.0, sensors.adc_range, STROKE_OVERRUN_MARGIN])  # fmt: skip
        assert (L_DT, L_PA, L_SX, L_SP, L_LSB, L_RANGE, L_MARGIN) == tuple(range(7))
        self.rng = np.random.default_rng(seed)
        self.noise_rms = sensors.noise_rms

    def run(self, base: np.ndarray) -> NetworkResult:
        """Step the rig with post ``p`` commanded to ``base[p, k]`` [m] at physics step ``k`` (``base``: (posts, steps + 1))."""
        d = self.described.description
        base = np.asarray(base, dtype=float)
        n_posts, n_springs = len(d.posts), len(d.springs)
        if base.ndim != 2 or base.shape[0] != n_posts or base.shape[1] < 2:
            raise ValueError(f"base: expected ({n_posts}, steps + 1) commanded displacements [m], got shape {base.shape}")
        n_steps = base.shape[1] - 1
        velocity = np.gradient(base, self.dt, axis=1)
        inputs = np.empty((2 * n_posts, n_steps + 1))
        for p, servo in enumerate(self.servos):
            inputs[2 * p : 2 * p + 2] = servo.servo_inputs(base[p], velocity[p])
        rig = self.rig
        probe_step(rig.model)
        rig.reset()
        n_samples = n_steps // self.ratio + 1
        cols = self.columns
        rows = np.zeros((n_samples, len(cols.names)))
        n_sensors = len(cols.sensors)
        noise = self.rng.normal(0.0, self.noise_rms, size=(n_samples, n_sensors)) if self.noise_rms > 0 else np.zeros((n_samples, n_sensors))
        li = np.array([rig.model._address, rig.data._address, 0], dtype=np.int64)
        assert (I_MODEL, I_DATA, I_INPUT_STEP) == (0, 1, 2)
        ev = np.zeros(2)
        xr, force = np.zeros(n_springs), np.zeros(n_springs)
        at_stop, hits, max_abs = np.zeros(n_springs, dtype=np.bool_), np.zeros(n_springs, dtype=np.int64), np.zeros(n_springs)
        valves = np.array([v.state for v in self.valves]).reshape(-1, 4)
        g, data = self.gas, rig.data
        events: list[Event] = []
        status = "completed"
        k = j = 0
        while True:
            k, why = advance_network(
                k, min(j * self.ratio, n_steps), j * self.ratio, j, self.lp, li, ev, data.qpos, data.qvel, data.qacc, data.ctrl,
                data.actuator_force, g.ch, g.sp, g.paths, g.openings, g.constants, valves, xr, force, at_stop, hits, max_abs,
                rig.stroke_qpos, rig.stroke_dof, rig.stroke_coef, rig.stroke_limit, rig.spring_actuator, self.spring_post,
                self.spring_chamber, self.chamber_limit, rig.post_qpos, rig.post_actuator, rig.carrier_qpos, rig.carrier_dof, inputs,
                noise, rows, cols.posts, cols.carrier, cols.springs, cols.chambers, cols.paths, cols.valves, cols.sensors,
            )  # fmt: skip
            if why == WHY_NETWORK.sampled:
                for v, column in enumerate(cols.valves[:, 0]):
                    rows[j, column] = self.voltages[v]
                j += 1
                if k >= n_steps or j >= n_samples:
                    break
            elif why == WHY_NETWORK.new_hit:
                spring = list(d.springs)[int(ev[E_WHICH])]
                if hits.sum() <= MAX_LOGGED_HITS:
                    events.append(Event(k * self.dt, "bumpstop_hit", f"springs.{spring}: Xr = {ev[E_XR] * 1000:+.1f} mm"))
            elif why == WHY_NETWORK.reached:
                break
            else:
                which = list(d.springs)[int(ev[E_WHICH])] if why == WHY_NETWORK.overrun else self.gas.chambers[int(ev[E_WHICH])]
                events.append(Event(k * self.dt, WHY_NETWORK._fields[why], which, True))
                status = "interlock"
                break
        channels = {name: rows[:j, i].copy() for i, name in enumerate(cols.names)}
        return NetworkResult(
            channels,
            {name: cols.unit(name) for name in cols.names},
            events,
            status,
            dict(zip(d.springs, (int(h) for h in hits), strict=True)),
            dict(zip(d.springs, (float(m) for m in max_abs), strict=True)),
        )
