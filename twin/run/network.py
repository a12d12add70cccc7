"""A run of a described network rig: its posts following given base motions, its valves at given voltages.

The compiled loop (:func:`twin.rig.network_stepping.advance_network`) steps the mechanics, every valve and the
whole pneumatic network; this object builds its arrays from the description and its trim, runs it control sample
by control sample and returns every channel of :mod:`twin.rig.description.channels` with the run's events.
:func:`from_scenario` builds it from a loaded scenario: each post plays the scenario's excitation ``delay`` later
(a road's wheelbase over the speed), every valve holds the voltage of the scenario's ``closed`` (0 V) or
``fixed`` controller. Ctrl-C, SIGTERM and SIGHUP stop it at the next control sample (status ``interrupted``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..rig.description import Described
from ..rig.description.channels import Columns, columns, instruments
from ..rig.description.gas import COMMANDED, network_gas
from ..rig.description.trim import trim
from ..rig.network_model import NetworkRig
from ..rig.network_stepping import (
    E_WHICH,
    E_XR,
    I_DATA,
    I_INPUT_STEP,
    I_MODEL,
    INSTRUMENT_ABOVE_SPRING,
    INSTRUMENT_ON_POST,
    INSTRUMENT_PRESSURE,
    L_DT,
    L_LSB,
    L_MARGIN,
    L_PA,
    L_RANGE,
    WHY_NETWORK,
    advance_network,
)
from ..rig.params import STANDARD_GRAVITY
from ..rig.shaker import ShakerServo
from ..rig.stepping import probe_step
from ..rig.valve import Valve
from ..util.stop_signals import Handlers, stop_event
from ..util.units import PSI
from .simulation import MAX_LOGGED_HITS, STROKE_OVERRUN_MARGIN, Event


@dataclass
class NetworkResult:
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[Event]
    status: str  # "completed", "interlock" or "interrupted"
    hits: dict[str, int]
    """Bump-stop hits per spring."""
    max_abs_xr_m: dict[str, float]
    sim_time_s: float
    wall_time_s: float
    warnings: list[str]
    moved_kg: dict[str, tuple[float, float]]
    """The gas mass each path moved over the run [kg]: from its first end to its second, and back."""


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
        self.columns: Columns = columns(d, self.gas.chambers, self.gas.path_names, self.gas.valves, self.gas.automatic)
        unknown = set(voltages or {}) - set(self.gas.valves)
        if unknown:
            raise ValueError(f"no commanded valve named {', '.join(sorted(unknown))}; the rig's: {', '.join(self.gas.valves) or 'none'}")
        self.valves = [Valve(spec.valves[name], self.dt) for name in self.gas.valves]
        self.voltages = np.array([(voltages or {}).get(name, 0.0) for name in self.gas.valves])
        posts_of = d.network.posts_of
        self.servos = [
            ShakerServo(post, post.table_mass * STANDARD_GRAVITY + sum(t.springs[s].load for s, p in posts_of.items() if p == name))
            for name, post in spec.posts.items()
        ]
        post_names = list(spec.posts)
        self.spring_post = np.array([post_names.index(posts_of[s]) for s in spec.springs], dtype=np.int64)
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
        lsb = 2.0 * sensors.adc_range / 2**sensors.adc_bits if sensors.adc_bits else 0.0
        self.lp = np.array([self.dt, pa, lsb, sensors.adc_range, STROKE_OVERRUN_MARGIN])
        assert (L_DT, L_PA, L_LSB, L_RANGE, L_MARGIN) == tuple(range(5))
        self.inst = self._instruments()
        self.seed, self.noise_rms = seed, sensors.noise_rms

    def _instruments(self) -> np.ndarray:
        """The instrument table of the compiled loop (:data:`twin.rig.network_stepping.INST_KIND` ...)."""
        d, sensors = self.described.description, self.described.description.sensors
        springs, posts = list(d.springs), list(d.posts)
        rows = []
        for name, kind, element in instruments(self.described):
            given = d.instruments[name].sensitivity if name in d.instruments else None
            if kind == "above_spring":
                row = [INSTRUMENT_ABOVE_SPRING, springs.index(element), sensors.position_sensitivity]
            elif kind == "on_post":
                row = [INSTRUMENT_ON_POST, posts.index(element), sensors.position_sensitivity]
            else:
                row = [INSTRUMENT_PRESSURE, self.gas.chambers.index(element), sensors.pressure_sensitivity]
            if given is not None:
                row[2] = float(given)
            rows.append(row)
        return np.array(rows, dtype=float).reshape(-1, 3)

    def run(
        self,
        base: np.ndarray,
        velocity: np.ndarray | None = None,
        progress: Callable[[float, float], None] | None = None,
        loads: Sequence[tuple[float, float]] = (),
    ) -> NetworkResult:
        """Step the rig with post ``p`` commanded to ``base[p, k]`` [m] at physics step ``k`` (``base``: (posts, steps + 1)),
        at velocity ``velocity[p, k]`` [m/s] (default: the gradient of ``base``); ``progress(sim_time_s, duration_s)`` about
        every 0.1 s; ``loads``: ``(time [s], mass [kg])`` laid on the carrier at its centre of mass at that time (negative:
        taken off), its weight and its inertia both (the carrier body's mass changes)."""
        wall0 = time.perf_counter()
        d = self.described.description
        base = np.asarray(base, dtype=float)
        n_posts = len(d.posts)
        if base.ndim != 2 or base.shape[0] != n_posts or base.shape[1] < 2:
            raise ValueError(f"base: expected ({n_posts}, steps + 1) commanded displacements [m], got shape {base.shape}")
        n_steps = base.shape[1] - 1
        velocity = np.gradient(base, self.dt, axis=1) if velocity is None else np.asarray(velocity, dtype=float)
        rig = self.rig
        probe_step(rig.model)
        rig.model.body_mass[rig.carrier_body], rig.model.body_inertia[rig.carrier_body] = rig.carrier_mass, rig.carrier_inertia
        rig.reset()
        self.gas = network_gas(self.described, self.dt, self.trim)  # every run from the trim
        for name, valve, volts in zip(self.gas.valves, self.valves, self.voltages, strict=True):
            if d.valves[name].kind == "on_off":  # fully open at or above the crack voltage, else shut
                valve.settle_opening(1.0 if volts >= d.valves[name].crack_voltage else 0.0)
            else:
                valve.settle(float(volts))
        a = _Arrays.for_run(self, base, velocity, n_steps)
        stops: list[int] = []
        events: list[Event] = []
        with Handlers(stops.append):
            k, j, status = self._loop(a, n_steps, sorted((int(round(t / self.dt)), m) for t, m in loads), events, stops, progress)
        cols = self.columns
        channels = {name: a.rows[:j, i].copy() for i, name in enumerate(cols.names)}
        return NetworkResult(
            channels,
            {name: cols.unit(name) for name in cols.names},
            events,
            status,
            dict(zip(d.springs, (int(h) for h in a.hits), strict=True)),
            dict(zip(d.springs, (float(m) for m in a.max_abs), strict=True)),
            float(a.rows[j - 1, 0]) if j else 0.0,
            time.perf_counter() - wall0,
            rig.warnings(),
            {name: (float(f), float(b)) for name, (f, b) in zip(self.gas.path_names, a.moved, strict=True)},
        )

    def _loop(
        self, a: _Arrays, n_steps: int, loads: list[tuple[int, float]], events: list[Event], stops: list[int], progress
    ) -> tuple[int, int, str]:
        """The control samples of :meth:`run`, 0.1 s of them a call (stop signals, progress and load changes between): ``(k, j, status)``."""
        d, rig, cols, g = self.described.description, self.rig, self.columns, self.gas
        data = rig.data
        n_samples = a.rows.shape[0]
        every = max(1, int(round(0.1 / (self.dt * self.ratio))))
        status = "completed"
        k = j = 0
        for step, mass in loads:
            if step == 0:
                rig.add_mass(mass)
                events.append(Event(0.0, "load_change", f"{mass:+g} kg on the carrier (now {rig.model.body_mass[rig.carrier_body]:g} kg)"))
        while True:
            k_end = min([n_steps] + [step for step, _ in loads if step > k])
            k, j, why = advance_network(
                k, k_end, self.ratio, j, min(j + every, n_samples), self.lp, a.li, a.ev, data.qpos, data.qvel, data.qacc, data.ctrl,
                data.actuator_force, g.ch, g.sp, g.paths, g.openings, g.constants, a.valves, g.lev, g.chk, a.moved, g.tables, a.xr, a.force,
                a.at_stop, a.hits, a.max_abs, rig.stroke_qpos, rig.stroke_dof, rig.stroke_coef, rig.stroke_limit, rig.spring_actuator,
                self.spring_post, self.chamber_limit, rig.post_qpos, rig.post_actuator, rig.carrier_qpos,
                rig.carrier_dof, a.inputs, a.noise, a.rows, cols.posts, cols.carrier, cols.springs, cols.chambers, cols.paths,
                cols.valves, cols.sensors, cols.automatic, cols.levelling, self.inst,
            )  # fmt: skip
            if why in (WHY_NETWORK.sampled, WHY_NETWORK.reached):
                for step, mass in loads:
                    if step == k and k > 0:
                        rig.add_mass(mass)
                        events.append(
                            Event(k * self.dt, "load_change", f"{mass:+g} kg on the carrier (now {rig.model.body_mass[rig.carrier_body]:g} kg)")
                        )
                if k >= n_steps or j >= n_samples:
                    break
                if stops:
                    events.append(Event(k * self.dt, *stop_event(stops[0]), True))
                    status = "interrupted"
                    break
                if progress is not None and why == WHY_NETWORK.sampled:
                    progress(k * self.dt, n_steps * self.dt)
            elif why == WHY_NETWORK.new_hit:
                spring = list(d.springs)[int(a.ev[E_WHICH])]
                if a.hits.sum() <= MAX_LOGGED_HITS:
                    events.append(Event(k * self.dt, "bumpstop_hit", f"springs.{spring}: Xr = {a.ev[E_XR] * 1000:+.1f} mm"))
            else:
                which = list(d.springs)[int(a.ev[E_WHICH])] if why == WHY_NETWORK.overrun else self.gas.chambers[int(a.ev[E_WHICH])]
                events.append(Event(k * self.dt, *self._interlock(why, which, a.rows[max(j - 1, 0)]), True))
                status = "interlock"
                break
        a.rows[:j, cols.valves[:, 0]] = self.voltages  # every commanded valve held its voltage
        return k, j, status

    def _interlock(self, why: int, which: str, row: np.ndarray) -> tuple[str, str]:
        """The event name and detail of interlock ``why`` on element ``which`` (the row that tripped it)."""
        d, pa = self.described.description, self.described.description.gas.ambient_pressure
        if why == WHY_NETWORK.overrun:
            return "stroke_overrun", f"springs.{which}: beyond its stops by more than {STROKE_OVERRUN_MARGIN * 1000:.0f} mm"
        if why == WHY_NETWORK.overpressure:
            limit = self.chamber_limit[self.gas.chambers.index(which)]
            name = "spring_overpressure" if which in d.springs else "valve_overpressure"
            return (
                name,
                f"{which}: {(row[self.columns.chambers[self.gas.chambers.index(which), 0]] - pa) / PSI:.1f} psi gauge > its {(limit - pa) / PSI:.0f} psi rating",
            )
        if why == WHY_NETWORK.non_positive_pressure:
            return "non_positive_pressure", f"{which}: pressure at or below zero absolute"
        return "non_finite_state", "a position or pressure is NaN or infinite"


@dataclass
class _Arrays:
    """The arrays one :meth:`NetworkRun.run` hands the compiled loop: the posts' servo inputs, the transducer noise, the
    sample rows, the loop's addresses and event record, the springs' strokes, forces and stop bookkeeping, the valves'
    states, the mass each path moved."""

    inputs: np.ndarray
    noise: np.ndarray
    rows: np.ndarray
    li: np.ndarray
    ev: np.ndarray
    xr: np.ndarray
    force: np.ndarray
    at_stop: np.ndarray
    hits: np.ndarray
    max_abs: np.ndarray
    valves: np.ndarray
    moved: np.ndarray

    @classmethod
    def for_run(cls, run: NetworkRun, base: np.ndarray, velocity: np.ndarray, n_steps: int) -> _Arrays:
        n_posts, n_springs = base.shape[0], len(run.described.description.springs)
        inputs = np.empty((2 * n_posts, n_steps + 1))
        for p, servo in enumerate(run.servos):
            inputs[2 * p : 2 * p + 2] = servo.servo_inputs(base[p], velocity[p])
        n_samples = n_steps // run.ratio + 1
        n_sensors = len(run.columns.sensors)
        rng = np.random.default_rng(run.seed)
        noise = rng.normal(0.0, run.noise_rms, size=(n_samples, n_sensors)) if run.noise_rms > 0 else np.zeros((n_samples, n_sensors))
        assert (I_MODEL, I_DATA, I_INPUT_STEP) == (0, 1, 2)
        li = np.array([run.rig.model._address, run.rig.data._address, 0], dtype=np.int64)
        return cls(
            inputs, noise, np.zeros((n_samples, len(run.columns.names))), li, np.zeros(2), np.zeros(n_springs), np.zeros(n_springs),
            np.zeros(n_springs, dtype=np.bool_), np.zeros(n_springs, dtype=np.int64), np.zeros(n_springs),
            np.array([v.state for v in run.valves]).reshape(-1, 4), np.zeros((len(run.gas.path_names), 2)),
        )  # fmt: skip


def from_scenario(loaded) -> tuple[NetworkRun, np.ndarray, np.ndarray]:
    """The run of a loaded scenario on a network rig, and each post's commanded displacement [m] and velocity [m/s]
    per physics step (module docstring); ScenarioError on ``excitation`` for a command beyond a post's stroke."""
    from ..scenario.command import command_signal

    s, described = loaded.scenario, loaded.rig_description
    spec = described.description
    volts = s.controller.voltage if s.controller.type == "fixed" else 0.0
    run = NetworkRun(
        described,
        rate=s.physics.rate,
        control_rate=s.controller.rate,
        voltages={name: volts for name, valve in spec.valves.items() if valve.kind in COMMANDED},
        seed=s.seed,
        free_stroke=s.physics.free_stroke,
    )
    n_steps = int(round(s.duration / run.dt))
    t = np.arange(n_steps + 1) * run.dt
    base, velocity = np.zeros((len(spec.posts), n_steps + 1)), np.zeros((len(spec.posts), n_steps + 1))
    for p, (name, post) in enumerate(spec.posts.items()):
        x, v = command_signal(loaded, np.maximum(t - post.delay, 0.0), (post.stroke, f"posts.{name}.stroke"))
        base[p], velocity[p] = x, np.where(t >= post.delay, v, 0.0)
    return run, base, velocity


def loads_of(loaded) -> list[tuple[float, float]]:
    """The scenario's ``[[events]]`` as ``(time [s], mass [kg])`` for :meth:`NetworkRun.run`."""
    return [(e.time, e.add_mass) for e in loaded.scenario.events]
