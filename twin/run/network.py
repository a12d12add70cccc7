"""A run of a described network rig: its posts following given base motions, its valves at given voltages.

The compiled loop (:func:`twin.rig.network_stepping.advance_network`) steps the mechanics, every valve and the
whole pneumatic network; this object builds its arrays from the description and its trim, runs it control sample
by control sample and returns every channel of :mod:`twin.rig.description.channels` with the run's events.
:func:`from_scenario` builds it from a loaded scenario: each post plays the scenario's excitation ``delay`` later
(a road's wheelbase over the speed), or its own ``[excitations.<post>]``, on its wheel track's road (posts at one lateral position y share a track, the
left one first: an ``iso8608`` road's ``coherence`` sets how alike the others are to it); every valve holds the voltage of the scenario's ``closed`` (0 V) or
``fixed`` controller (the loop then runs 0.1 s of samples a call), or a rig controller
(:class:`~twin.control.rig_controller.RigController`: a ``decentralized`` or ``modal_skyhook`` law, a user's, or a
single-spring law on a single-spring rig through :class:`~twin.control.rig_controller.SpringLaw`) commands them at
every control sample from the transducers' readings. Ctrl-C, SIGTERM and SIGHUP stop it at the next control sample
(status ``interrupted``); a controller that raises or answers nonsense ends it with ``controller_error`` (``diverged``
for :class:`~twin.control.errors.ControllerDiverged`), the samples before kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..control.errors import ControllerDiverged, ControllerFault
from ..control.rig_controller import BindingError, Readings, RigController, RigView, SpringUnit, check_binding, command_volts
from ..excitation.base import BLOCK
from ..rig.channels import unit_of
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
    I_ROW,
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
from ..rig.valve import TARGET, Valve
from ..scenario.command import COMMAND_BLOCKS, Command
from ..util.stop_signals import Handlers, stop_event
from ..util.units import PSI
from .simulation import CHUNK_S, MAX_LOGGED_HITS, STROKE_OVERRUN_MARGIN, Event, Sink


@dataclass
class NetworkResult:
    channels: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[Event]
    status: str  # "completed", "interlock", "interrupted", "controller_error" or "diverged"
    hits: dict[str, int]
    """Bump-stop hits per spring."""
    max_abs_xr_m: dict[str, float]
    sim_time_s: float
    wall_time_s: float
    warnings: list[str]
    moved_kg: dict[str, tuple[float, float]]
    """The gas mass each path moved over the run [kg]: from its first end to its second, and back."""
    piston_work_j: dict[str, tuple[float, float]] = field(default_factory=dict)
    """Per piston volume, the work its actuator did on the gas over the run [J]: net, and where it pushed (spent)."""


class NetworkRun:
    """One run of ``described`` at physics ``rate`` [Hz], sampled at ``control_rate`` [Hz], valves at ``voltages`` [V] by
    name (default 0 V, closed) or commanded by ``controller`` (bound to the rig and checked here: :class:`BindingError`)."""

    def __init__(
        self,
        described: Described,
        *,
        rate: float = 2000.0,
        control_rate: float = 1000.0,
        voltages: dict[str, float] | None = None,
        seed: int = 0,
        free_stroke: bool = False,
        controller: RigController | None = None,
    ) -> None:
        self.described = d = described
        spec = d.description
        self.dt = 1.0 / rate
        self.ratio = int(round(rate / control_rate))
        self.trim = t = trim(d)
        self.rig = NetworkRig(d, t, self.dt, free_stroke)
        self.gas = network_gas(d, self.dt, t)
        self.columns: Columns = columns(d, self.gas.chambers, self.gas.path_names, self.gas.valves, self.gas.automatic, self.gas.pistons)
        self.pistons = np.array([piston_state(spec.volumes[name], self.dt) for name in self.gas.pistons]).reshape(-1, 4)
        self.piston_geom = np.array([[-spec.volumes[n].piston_stroke, 2.0 * spec.volumes[n].piston_stroke] for n in self.gas.pistons]).reshape(-1, 2)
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
        self.controller = controller
        if controller is not None:
            self.view = rig_view(d, t, self.gas.valves)
            controller.bind(self.view)
            check_binding(controller, self.view)
            if controller.rate != control_rate:
                raise BindingError("controller.rate", f"the controller runs at {controller.rate:g} Hz, the run samples at {control_rate:g} Hz")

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
        base: np.ndarray | Sequence[Command],
        velocity: np.ndarray | None = None,
        progress: Callable[[float, float], None] | None = None,
        loads: Sequence[tuple[float, float]] = (),
        sink: Sink | None = None,
        chunk_s: float | None = None,
    ) -> NetworkResult:
        """Step the rig with post ``p`` commanded to ``base[p]``: an array of its displacement [m] at every physics step
        (``base``: (posts, steps + 1); ``velocity`` [m/s] likewise, default the gradient of ``base``), or its
        :class:`~twin.scenario.command.Command` (generated block by block as the run goes: :func:`from_scenario`'s);
        ``progress(sim_time_s, duration_s)`` about every 0.1 s; ``loads``: ``(time [s], mass [kg])`` laid on the carrier
        at its centre of mass at that time (negative: taken off), its weight and its inertia both (the carrier body's
        mass changes).

        ``sink``: None keeps every sample in memory (``NetworkResult.channels``). A :data:`~twin.run.simulation.Sink` is
        handed the samples in chunks of :data:`~twin.run.simulation.CHUNK_S` of simulated time (``chunk_s``: another)
        as the run goes, with the events since the last chunk, and once more at its end; its arrays are reused for the
        next chunk (copy what you keep), and ``NetworkResult.channels`` holds empty arrays: the run's memory does not
        grow with its duration. The samples are the same either way, bit for bit."""
        wall0 = time.perf_counter()
        d = self.described.description
        motion = _Motion.of(base, velocity, self.dt, len(d.posts))
        n_steps = motion.size - 1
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
        n_samples = n_steps // self.ratio + 1
        chunk = n_samples if sink is None else max(1, min(n_samples, int(round((CHUNK_S if chunk_s is None else chunk_s) * self.sample_rate))))
        a = _Arrays.for_run(self, motion, n_samples, chunk)
        commands = _Commands(self, chunk) if self.controller is not None else None
        stops: list[int] = []
        events: list[Event] = []
        try:
            with Handlers(stops.append):
                k, j, status = self._loop(
                    a, motion, n_steps, sorted((int(round(t / self.dt)), m) for t, m in loads), events, stops, progress, commands, sink
                )
        finally:
            close = getattr(self.controller, "close", None)
            if close is not None:
                try:
                    close()
                except (Exception, SystemExit) as err:  # noqa: BLE001 - the run has finished: a failing close() is an event, not a traceback
                    detail = f"the controller's close() raised {type(err).__name__}: {err} (after its last sample)"
                    events.append(Event(float(self.rig.data.time), "controller_close_error", " ".join(detail.split())))
        cols = self.columns
        units = {name: cols.unit(name) for name in cols.names}
        if commands is not None:
            units.update({name: unit_of(name) for name in commands.signal_names})
        if sink is not None:
            self._hand_over(a, j, events, sink, commands)
            channels = {name: np.empty(0) for name in units}
        else:
            channels = {name: values.copy() for name, values in self._chunk(a, j, commands).items()}
        return NetworkResult(
            channels,
            units,
            events,
            status,
            dict(zip(d.springs, (int(h) for h in a.hits), strict=True)),
            dict(zip(d.springs, (float(m) for m in a.max_abs), strict=True)),
            float(a.rows[j - 1 - a.j0, 0]) if j > a.j0 else a.last_t,
            time.perf_counter() - wall0,
            rig.warnings(),
            {name: (float(f), float(b)) for name, (f, b) in zip(self.gas.path_names, a.moved, strict=True)},
            {name: (float(w), float(e)) for name, (w, e) in zip(self.gas.pistons, a.piston_work, strict=True)},
        )

    @property
    def sample_rate(self) -> float:
        """Control samples per second [Hz]."""
        return 1.0 / (self.dt * self.ratio)

    def _chunk(self, a: _Arrays, j: int, commands: _Commands | None) -> dict[str, np.ndarray]:
        """The channels of the chunk's samples up to sample ``j`` (views of its rows), every held valve at its voltage."""
        n, cols = j - a.j0, self.columns
        if commands is None:
            a.rows[:n, cols.valves[:, 0]] = self.voltages  # every commanded valve held its voltage
        channels = {name: a.rows[:n, i] for i, name in enumerate(cols.names)}
        if commands is not None:
            channels.update({name: commands.signals[:n, i] for i, name in enumerate(commands.signal_names)})
        return channels

    def _hand_over(self, a: _Arrays, j: int, events: list[Event], sink: Sink, commands: _Commands | None) -> None:
        """The chunk's samples up to sample ``j`` and the events since the last chunk to ``sink``; the next chunk starts at ``j``."""
        if j > a.j0:
            a.last_t = float(a.rows[j - 1 - a.j0, 0])
        sink(self._chunk(a, j, commands), events[a.e0 :])
        a.e0 = len(events)
        a.next_chunk(j)
        if commands is not None:
            commands.signals.fill(0.0)

    def _loop(
        self,
        a: _Arrays,
        motion: _Motion,
        n_steps: int,
        loads: list[tuple[int, float]],
        events: list[Event],
        stops: list[int],
        progress,
        commands: _Commands | None,
        sink: Sink | None,
    ) -> tuple[int, int, str]:
        """The control samples of :meth:`run`, 0.1 s of them a call (stop signals, progress and load changes between)
        or, with a controller (``commands``), one a call and the controller after it; each full chunk to ``sink``:
        ``(k, j, status)``."""
        d, rig, cols, g = self.described.description, self.rig, self.columns, self.gas
        data = rig.data
        n_samples = a.n_samples
        every = max(1, int(round(0.1 / (self.dt * self.ratio))))
        per_call = every if commands is None else 1
        status = "completed"
        k = j = 0
        for step, mass in loads:
            if step == 0:
                rig.add_mass(mass)
                events.append(Event(0.0, "load_change", f"{mass:+g} kg on the carrier (now {rig.model.body_mass[rig.carrier_body]:g} kg)"))
        while True:
            if sink is not None and j - a.j0 == a.chunk:
                self._hand_over(a, j, events, sink, commands)
            k_end = min([n_steps] + [step for step, _ in loads if step > k])
            j_end = min(j + per_call, n_samples, a.j0 + a.chunk)
            k_last = min(k_end, (j_end - 1) * self.ratio)  # the last step this call may reach: its servo inputs ready
            if k_last >= a.inputs_end:
                a.inputs_for(self, motion, k, k_last)
            k, j, why = advance_network(
                k, k_end, self.ratio, j, j_end, self.lp, a.li, a.ev, data.qpos, data.qvel, data.qacc, data.ctrl,
                data.actuator_force, g.ch, g.sp, g.paths, g.openings, g.constants, a.valves, g.lev, g.chk, a.moved, g.tables, a.xr, a.force,
                a.at_stop, a.hits, a.max_abs, rig.stroke_qpos, rig.stroke_dof, rig.stroke_coef, rig.stroke_limit, rig.spring_actuator,
                self.spring_post, self.chamber_limit, rig.post_qpos, rig.post_actuator, rig.carrier_qpos,
                rig.carrier_dof, a.inputs, a.noise, a.rows, cols.posts, cols.carrier, cols.springs, cols.chambers, cols.paths,
                cols.valves, cols.sensors, cols.automatic, cols.levelling, self.inst, a.pistons, self.piston_geom, a.piston_work, cols.pistons,
            )  # fmt: skip
            if why in (WHY_NETWORK.sampled, WHY_NETWORK.reached):
                if commands is not None and why == WHY_NETWORK.sampled:
                    stopped = commands.sample(j - 1 - a.j0, k * self.dt, a.rows[j - 1 - a.j0], a.valves, a.pistons)
                    if stopped is not None:
                        status, event = stopped
                        events.append(event)
                        break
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
                if progress is not None and why == WHY_NETWORK.sampled and (commands is None or j % every == 0):
                    progress(k * self.dt, n_steps * self.dt)
            elif why == WHY_NETWORK.new_hit:
                spring = list(d.springs)[int(a.ev[E_WHICH])]
                if a.hits.sum() <= MAX_LOGGED_HITS:
                    events.append(Event(k * self.dt, "bumpstop_hit", f"springs.{spring}: Xr = {a.ev[E_XR] * 1000:+.1f} mm"))
            else:
                which = list(d.springs)[int(a.ev[E_WHICH])] if why == WHY_NETWORK.overrun else self.gas.chambers[int(a.ev[E_WHICH])]
                events.append(Event(k * self.dt, *self._interlock(why, which, a.rows[max(j - 1 - a.j0, 0)]), True))
                status = "interlock"
                break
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


def piston_state(volume, dt: float) -> list[float]:
    """A piston actuator's state in the valve's layout (:data:`twin.rig.valve.OPENING` ...), its position a fraction of its
    travel: at mid travel (x = 0), its lag (``piston_bandwidth``) and its rate limit (``piston_rate_limit``) per step ``dt``."""
    span = 2.0 * volume.piston_stroke
    return [0.5, 0.5, 1.0 - math.exp(-2.0 * math.pi * volume.piston_bandwidth * dt), volume.piston_rate_limit * dt / span]


class _Commands:
    """A rig controller at the control samples of one run: its readings from each sample row (volts over the
    transducer's sensitivity), its commands into the valves' targets and the rows' voltage columns, its signals."""

    def __init__(self, run: NetworkRun, n_samples: int) -> None:
        ctl = run.controller
        assert ctl is not None
        d = run.described.description
        names = [name for name, _, _ in instruments(run.described)]
        at = [names.index(name) for name in ctl.inputs]
        self.controller, self.commands = ctl, ctl.commands
        self.sensor_cols = run.columns.sensors[at]
        self.per_volt = 1.0 / run.inst[at, 2]
        self.readings = Readings(ctl.inputs)
        valves = [name for name in ctl.commands if name in run.gas.valves]
        self.valve_rows = [run.gas.valves.index(name) for name in valves]
        self.volt_cols = [int(run.columns.valves[v, 0]) for v in self.valve_rows]
        self.laws = [(d.valves[n].crack_voltage, d.valves[n].full_voltage - d.valves[n].crack_voltage, d.valves[n].kind == "on_off") for n in valves]
        self.valve_at = [ctl.commands.index(name) for name in valves]  # where each valve's command is in what update returns
        pistons = [name for name in ctl.commands if name in run.gas.pistons]
        self.piston_rows = [run.gas.pistons.index(name) for name in pistons]
        self.piston_cols = [int(run.columns.pistons[p, 0]) for p in self.piston_rows]
        self.piston_travel = [d.volumes[name].piston_stroke for name in pistons]
        self.piston_at = [ctl.commands.index(name) for name in pistons]
        self.signal_names = tuple(f"ctrl_{name}" for name in ctl.signals)
        self.sensor_volts = getattr(ctl, "sensor_volts", None)
        self.signals = np.zeros((n_samples, len(self.signal_names)))
        ctl.reset()

    def sample(self, j: int, t: float, row: np.ndarray, valves: np.ndarray, pistons: np.ndarray) -> tuple[str, Event] | None:
        """The controller at sample ``j`` (time ``t`` [s], its ``row``): the valves' and pistons' new targets; the status
        and the terminal event if the controller failed (the sample's commands then stay as before)."""
        readings, ctl = self.readings, self.controller
        np.take(row, self.sensor_cols, out=readings.array)
        if self.sensor_volts is not None:  # a law that also takes the transducers' volts (the external one)
            self.sensor_volts(readings.array.tolist())
        readings.array *= self.per_volt
        try:
            out = ctl.update(t, readings)
            if len(out) != len(self.commands):
                raise ValueError(f"update returned {len(out)} commands, expected {len(self.commands)} ({', '.join(self.commands)})")
            volts = [
                value if type(value) is float and math.isfinite(value) else command_volts(value, name)
                for value, name in zip(out, self.commands, strict=True)
            ]
            if self.signal_names:
                signals = ctl.outputs()
                if len(signals) != len(self.signal_names):
                    raise ValueError(f"outputs() returned {len(signals)} values, expected {len(self.signal_names)} (its signals)")
                self.signals[j] = signals
        except ControllerDiverged as err:
            return "diverged", Event(t, "diverged", str(err), True)
        except ControllerFault as err:
            return "controller_error", Event(t, err.event, " ".join(str(err).split()), True)
        except Exception as err:  # noqa: BLE001 - a controller's failure ends the run with an event, never a traceback
            return "controller_error", Event(t, "controller_error", " ".join(f"{type(err).__name__}: {err}".split()), True)
        except SystemExit as err:  # a law that calls sys.exit: the run ends as for any failure of the law
            return "controller_error", Event(t, "controller_error", f"the controller exited (SystemExit: {err.code!r}) in update or outputs", True)
        for p, col, travel, at in zip(self.piston_rows, self.piston_cols, self.piston_travel, self.piston_at, strict=True):
            x = volts[at]  # metres: a piston's command is its position
            u = (x + travel) / (2.0 * travel)
            pistons[p, TARGET] = 0.0 if u <= 0.0 else (1.0 if u >= 1.0 else u)
            row[col] = x
        for v, col, (crack, span, on_off), at in zip(self.valve_rows, self.volt_cols, self.laws, self.valve_at, strict=True):
            value = volts[at]
            if on_off:
                valves[v, TARGET] = 1.0 if value >= crack else 0.0
            else:
                u = (value - crack) / span
                valves[v, TARGET] = 0.0 if u <= 0.0 else (1.0 if u >= 1.0 else u)
            row[col] = value
        return None


def rig_view(described: Described, trimmed, valves: tuple[str, ...]) -> RigView:
    """What a rig controller is told of ``described`` (:class:`RigView`): its springs' positions, trim loads [N],
    transducers, and its actuators: ``valves`` (the commanded ones, the network model's order), then its piston
    volumes (commanded in metres from the position where the volume is its ``volume``)."""
    d, net = described.description, described.network
    found = instruments(described)

    def transducer(kind: str, element: str) -> str | None:
        return next((name for name, k, e in found if k == kind and e == element), None)

    units = []
    for name, spring in d.springs.items():
        on_paths = [p.valve for p in net.paths_at(name) if p.role == "valve" and p.valve in valves]
        units.append(
            SpringUnit(
                name,
                (float(spring.position[0]), float(spring.position[1])),
                float(trimmed.springs[name].load),
                transducer("above_spring", name),
                transducer("on_post", net.posts_of[name]),
                transducer("pressure", name),
                on_paths[0] if len(on_paths) == 1 else None,
            )
        )
    pistons = tuple(name for name, v in d.volumes.items() if v.is_piston)
    return RigView(described.name, d.carrier.dof, float(d.carrier.mass), tuple(n for n, _, _ in found), tuple(valves) + pistons, tuple(units))


class _Motion:
    """The posts' commanded motion [m, m/s], a block of physics steps at a time: arrays given whole (one block, the
    run's every step) or each post's :class:`~twin.scenario.command.Command` (blocks from multiples of
    :data:`~twin.excitation.base.BLOCK`, as the single circuit's: the values of the whole grid, bit for bit)."""

    def __init__(self, size: int, commands: list[Command] | None, whole: tuple[np.ndarray, np.ndarray] | None) -> None:
        self.size, self.commands, self.whole = size, commands, whole

    @classmethod
    def of(cls, base, velocity, dt: float, n_posts: int) -> _Motion:
        """The motion of :meth:`NetworkRun.run`'s ``base`` and ``velocity`` on a rig of ``n_posts`` posts (ValueError if it does not fit)."""
        if velocity is not None or not (len(base) and all(isinstance(c, Command) for c in base)):  # arrays, or nested lists of numbers
            x = np.asarray(base, dtype=float)
            if x.ndim != 2 or x.shape[0] != n_posts or x.shape[1] < 2:
                raise ValueError(f"base: expected ({n_posts}, steps + 1) commanded displacements [m], got shape {x.shape}")
            v = np.gradient(x, dt, axis=1) if velocity is None else np.asarray(velocity, dtype=float)
            return cls(x.shape[1], None, (x, v))
        commands = list(base)
        if len(commands) != n_posts or len({c.size for c in commands}) != 1 or commands[0].size < 2:
            raise ValueError(f"base: expected a Command of at least 2 steps per post ({n_posts}), all of one length")
        return cls(commands[0].size, commands, None)

    def block(self, k: int, k_last: int) -> tuple[int, np.ndarray, np.ndarray]:
        """``(k0, x, v)``: the commanded displacement and velocity (posts, steps) from step ``k0`` (at or before ``k``)
        through step ``k_last`` at least."""
        if self.whole is not None:
            return 0, *self.whole
        k0 = k - k % BLOCK
        k1 = min(self.size, k0 + BLOCK * (COMMAND_BLOCKS + -(-(k_last + 1 - k0) // BLOCK)))
        parts = [c.block(k0, k1) for c in self.commands or ()]
        return k0, np.array([x for x, _ in parts]), np.array([v for _, v in parts])


@dataclass
class _Arrays:
    """The arrays one :meth:`NetworkRun.run` hands the compiled loop: the posts' servo inputs (of a block of steps), the
    transducer noise and the sample rows (of a chunk of samples), the loop's addresses and event record, the springs'
    strokes, forces and stop bookkeeping, the valves' states, the mass each path moved; where the chunk starts (``j0``,
    also ``li[I_ROW]``), where the block of inputs starts (``li[I_INPUT_STEP]``) and ends (``inputs_end``), the events
    handed over (``e0``), the time of the last sample handed over (``last_t``)."""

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
    pistons: np.ndarray
    piston_work: np.ndarray
    noises: Iterator[np.ndarray]
    n_samples: int
    chunk: int
    j0: int = 0
    e0: int = 0
    inputs_end: int = 0
    last_t: float = 0.0

    @classmethod
    def for_run(cls, run: NetworkRun, motion: _Motion, n_samples: int, chunk: int) -> _Arrays:
        n_springs = len(run.described.description.springs)
        n_rows = n_springs + len(run.gas.pistons)  # the spring table's rows: the springs, then the piston volumes
        noises = _noise_chunks(run.seed, run.noise_rms, chunk, len(run.columns.sensors))
        assert (I_MODEL, I_DATA, I_INPUT_STEP, I_ROW) == (0, 1, 2, 3)
        li = np.array([run.rig.model._address, run.rig.data._address, 0, 0], dtype=np.int64)
        a = cls(
            np.empty((2 * len(run.servos), 0)), next(noises), np.zeros((chunk, len(run.columns.names))), li, np.zeros(2), np.zeros(n_rows),
            np.zeros(n_rows), np.zeros(n_springs, dtype=np.bool_), np.zeros(n_springs, dtype=np.int64), np.zeros(n_springs),
            np.array([v.state for v in run.valves]).reshape(-1, 4), np.zeros((len(run.gas.path_names), 2)),
            run.pistons.copy(), np.zeros((len(run.gas.pistons), 2)), noises, n_samples, chunk,
        )  # fmt: skip
        a.inputs_for(run, motion, 0, 0)
        return a

    def inputs_for(self, run: NetworkRun, motion: _Motion, k: int, k_last: int) -> None:
        """The posts' servo inputs (drive, commanded Xd [m]) of the block holding steps ``k`` .. ``k_last``."""
        k0, x, v = motion.block(k, k_last)
        inputs = np.empty((2 * len(run.servos), x.shape[1]))
        for p, servo in enumerate(run.servos):
            inputs[2 * p : 2 * p + 2] = servo.servo_inputs(x[p], v[p])
        self.inputs, self.inputs_end = inputs, k0 + x.shape[1]
        self.li[I_INPUT_STEP] = k0

    def next_chunk(self, j: int) -> None:
        """Start the next chunk of samples at sample ``j``: its rows cleared, its noise drawn."""
        self.j0 = j
        self.li[I_ROW] = j
        self.rows.fill(0.0)
        self.noise = next(self.noises)


def _noise_chunks(seed: int, rms: float, size: int, n_sensors: int) -> Iterator[np.ndarray]:
    """The transducers' noise [V], ``size`` samples at a time (normal draws in pieces are the draws at once)."""
    rng = np.random.default_rng(seed)
    while True:
        yield rng.normal(0.0, rms, size=(size, n_sensors)) if rms > 0 else np.zeros((size, n_sensors))


def from_scenario(loaded, controller=None) -> tuple[NetworkRun, list[Command]]:
    """The run of a loaded scenario on a network rig, and each post's commanded motion (a
    :class:`~twin.scenario.command.Command`, checked: module docstring); ScenarioError on ``excitation`` for a command
    beyond a post's stroke. ``controller``: a :class:`RigController` (or a single-spring Controller) instead of the
    scenario's ``[controller]``."""
    s, described = loaded.scenario, loaded.rig_description
    spec = described.description
    config = s.controller
    held = controller is None and config.type in ("closed", "fixed")
    volts = config.voltage if config.type == "fixed" else 0.0
    try:
        run = NetworkRun(
            described,
            rate=s.physics.rate,
            control_rate=config.rate,
            voltages={name: volts for name, valve in spec.valves.items() if valve.kind in COMMANDED} if held else None,
            seed=s.seed,
            free_stroke=s.physics.free_stroke,
            controller=None
            if held
            else given_controller(controller)
            if controller is not None
            else rig_controller(config, list(spec.springs), loaded.base_dir),
        )
    except BindingError as err:
        raise loaded.error(err.key, err.message) from None
    n_steps = int(round(s.duration / run.dt))
    tracks = sorted({float(post.position[1]) for post in spec.posts.values()}, reverse=True)  # the left one first (y left positive)
    commands = [Command(loaded, n_steps, post=name, track=tracks.index(float(post.position[1]))) for name, post in spec.posts.items()]
    for command in commands:
        command.check()
    return run, commands


def loads_of(loaded) -> list[tuple[float, float]]:
    """The scenario's ``[[events]]`` as ``(time [s], mass [kg])`` for :meth:`NetworkRun.run`."""
    return [(e.time, e.add_mass) for e in loaded.scenario.events]


def rig_controller(config, springs: list[str], base_dir) -> RigController:
    """The rig controller of a scenario's ``[controller]`` config (not ``closed`` or ``fixed``) on a rig with ``springs``:
    a ``decentralized`` or ``modal_skyhook`` law, a user's :class:`RigController`, or a single-spring law through
    :class:`~twin.control.rig_controller.SpringLaw`; :class:`BindingError` naming the key of what cannot be built."""
    from ..control import build_controller
    from ..control.plugins import PluginError
    from ..control.rig_controller import SpringLaw

    if config.type == "decentralized":
        try:
            return config.build(springs, base_dir)
        except PluginError as err:
            raise BindingError(f"controller.law.{err.key.removeprefix('controller.')}", err.message) from None
        except ValueError as err:
            raise BindingError("controller", str(err)) from None
    if config.type == "external":
        return config.build_for_rig()
    try:
        law = build_controller(config, base_dir)
    except PluginError as err:
        raise BindingError(err.key, err.message) from None
    return law if isinstance(law, RigController) else SpringLaw(law)


def given_controller(controller) -> RigController:
    """A controller instance given to the run: a RigController as it is, a single-spring Controller through SpringLaw."""
    from ..control.base import Controller
    from ..control.rig_controller import SpringLaw

    if isinstance(controller, RigController):
        return controller
    if isinstance(controller, Controller):
        return SpringLaw(controller)
    raise BindingError("controller", f"expected a twin.control.RigController or Controller instance, got {type(controller).__name__}")
