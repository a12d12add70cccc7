"""The stepping loop: MuJoCo mechanics + pneumatic model + valve, shaker, sensors, controller.

Per physics step (dt = 1 / physics.rate), before ``mj_step``:

1. the bump-stop check on the stroke Xr = Xs - Xd;
2. the valve opening moves one step towards its commanded value;
3. the pneumatic model advances the gas to the current stroke Xr and through
   dt of valve flow and returns the spring force, applied along the ``stroke``
   tendon as actuator control;
4. the shaker's servo input is set from the commanded motion (its position
   loop runs inside ``mj_step``, see :mod:`twin.rig.shaker`).

These run compiled, many steps per call (:mod:`twin.rig.stepping`), and so does
the physical side of the control sample every ``control_ratio`` steps: the
transducers are sampled, the interlocks checked and a row of every physical
channel filled. Then, in Python, the controller sets the valve voltage
(zero-order hold) from the transducer volts and its own channels are recorded.
Interlocks end the run as the rig's safety chain would, with a named event:
``spring_overpressure`` (> 125 psig), ``valve_overpressure`` (> 120 psig),
``stroke_overrun`` (beyond the bump stops by more than 5 mm),
``non_finite_state`` and ``non_positive_pressure``; a controller that loses
convergence ends it with ``diverged``, one whose ``update`` raises or returns anything but a finite number
with ``controller_error`` (status ``controller_error``; the detail names the exception or the value); Ctrl-C ends it with ``interrupted``, SIGTERM and SIGHUP with
``terminated`` (status ``interrupted`` for the three; :mod:`twin.util.stop_signals`). Whatever happens, the samples up to the stop are returned.
"""

from __future__ import annotations

import math
import numbers
import struct
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import cast

import numpy as np
from tqdm import tqdm

from ..control import build_spring_law
from ..control.base import Controller
from ..control.errors import ControllerDiverged, ControllerFault
from ..control.external import ExternalController
from ..excitation.base import BLOCK
from ..rig.channels import CHANNEL_NAMES, COL
from ..rig.description.single import is_single_circuit
from ..rig.model import Rig
from ..rig.pneumatics import make_model
from ..rig.sensors import Transducers
from ..rig.shaker import ShakerServo
from ..rig.stepping import REASONS, WHY, LoopArrays, advance_physics, loop_record, probe_step, warm_up
from ..rig.valve import Valve
from ..scenario import Command, LoadedScenario
from ..util.stop_signals import Handlers, signal_of, stop_event, stop_exception
from ..util.units import PSI

STROKE_OVERRUN_MARGIN = 0.005  # m beyond the bump stops that trips the interlock
MAX_LOGGED_HITS = 200  # bump-stop hits logged individually as events (all are counted)
CHUNK_S = 5.0
"""Simulated time [s] of the chunks a :data:`Sink` is handed: a SIGKILLed run's streamed files hold all but at most this much."""


@dataclass
class Event:
    """Something that happened during a run, at simulation time ``time_s``."""

    time_s: float
    name: str
    detail: str
    terminal: bool = False

    def as_dict(self) -> dict:
        return {"time_s": round(self.time_s, 6), "name": self.name, "detail": self.detail, "terminal": self.terminal}


@dataclass
class RunResult:
    """Everything a run produced: recorded channels, events and counters."""

    channels: dict[str, np.ndarray]
    events: list[Event]
    status: str  # "completed", "interlock", "diverged", "controller_error" or "interrupted"
    sim_time_s: float
    wall_time_s: float
    bumpstop_hits: int
    max_abs_xr_m: float
    settle_time_s: float
    warnings: list[str] = field(default_factory=list)
    controller_timing: dict[str, float] = field(
        default_factory=dict
    )  # an external controller's timing metrics (twin.scenario.metric_names.TIMING_METRICS)


Sink = Callable[[dict[str, np.ndarray], list[Event]], None]
"""What :meth:`Simulation.run` hands each chunk of samples to: ``sink(channels, events)`` (see there)."""


class BadCommand(ValueError):
    """A controller's :meth:`~twin.control.base.Controller.update` returned something that is not a finite number of volts."""


def command_volts(value: object) -> float:
    """``value`` (what ``update`` returned, not a finite float) as a float voltage [V]; :class:`BadCommand` if it is not a finite real number."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        volts = float(value)
        if math.isfinite(volts):
            return volts
        raise BadCommand(f"update returned {volts!r} V, expected a finite voltage")
    raise BadCommand(f"update returned {value!r} ({type(value).__name__}), expected a number of volts")


def _failure(err: Exception) -> str:
    """The detail of a controller's failure: its exception, or what its ``outputs()`` got wrong (a struct error packing it)."""
    if isinstance(err, struct.error):
        return f"outputs() returned values that are not one float per signal ({err})"
    return f"{type(err).__name__}: {err}"


class Simulation:
    """One run of a scenario. Build, then :meth:`run`."""

    def __init__(self, loaded: LoadedScenario, carrier_load: np.ndarray | None = None, controller: Controller | None = None) -> None:
        """``carrier_load``: optional extra downward force on the carrier [N], one value per
        physics step (``n_steps + 1`` values, e.g. weights laid on it in a static test);
        applied through ``qfrc_applied`` on the carrier joint at each control sample (held in
        between: loads are quasi-static). None (default) costs nothing.

        ``controller``: a :class:`~twin.control.base.Controller` to run instead of the one the
        scenario's ``[controller]`` table builds; it is called at the scenario's
        ``controller.rate``, so its own ``rate`` must equal it (:func:`twin.api.build` checks)."""
        described = loaded.rig_description
        if described is not None and not is_single_circuit(described):
            raise ValueError(
                f"rig {described.name!r} is a network rig: twin.run.network runs it (twin.run_scenario does), not the single circuit's Simulation"
            )
        self.loaded = loaded
        s = loaded.scenario
        self.scenario = s
        self.params = s.rig
        self.dt = s.dt
        self.n_steps = int(round(s.duration / self.dt))
        self.rig = Rig(s.rig, self.dt, free_stroke=s.physics.free_stroke)
        self.model = make_model(s.physics.model, s.rig)
        self.valve = Valve(s.rig.valve, self.dt)
        self.shaker = ShakerServo(s.rig.shaker, self.rig.static_table_load)
        self.controller = controller if controller is not None else build_spring_law(s.controller, loaded.base_dir)
        self.ratio = s.control_ratio
        n_control = self.n_steps // self.ratio + 2
        rng = np.random.default_rng(s.seed)
        self.sensors = Transducers(s.rig.sensors, n_control, rng)
        self.command = Command(loaded, self.n_steps)  # generated block by block as the run goes (a ride file's: whole)
        self.command.check()
        self.channel_names = CHANNEL_NAMES + tuple(f"ctrl_{n}" for n in self.controller.signals)
        warm_up()  # load (or compile) the stepping kernel now, not inside run()'s wall time
        self.carrier_load = None
        if carrier_load is not None:
            load = np.asarray(carrier_load, dtype=float)
            if load.shape != (self.n_steps + 1,) or not np.all(np.isfinite(load)):
                raise ValueError(f"carrier_load must be {self.n_steps + 1} finite values [N] (one per physics step), got shape {load.shape}")
            self.carrier_load = load

    def _chunk_channels(self, rows: np.ndarray, signals: bytearray, j: int) -> dict[str, np.ndarray]:
        """The first ``j`` samples of ``rows`` and of the packed controller ``signals`` as ``{channel: view}``."""
        channels = {name: rows[:j, i] for i, name in enumerate(CHANNEL_NAMES)}
        n = len(self.controller.signals)
        if n:
            data = np.frombuffer(signals, dtype=float, count=j * n).reshape(j, n).copy()  # a copy: the buffer grows and is cleared
            channels.update((f"ctrl_{name}", data[:, i]) for i, name in enumerate(self.controller.signals))
        if j:
            self._last_time = rows[j - 1, COL.t_s]
        return channels

    def _interlock(self, why: int, row: np.ndarray) -> str:
        """Event detail of the interlock ``why`` a control sample tripped (a :data:`twin.rig.stepping.WHY` code), from its ``row``."""
        p, pa = self.params, self.params.gas.ambient_pressure
        xs, xd, ps, pr = (float(row[c]) for c in (COL.xs_m, COL.xd_m, COL.ps_pa, COL.pr_pa))
        if why == WHY.non_finite:
            return f"Xs={xs}, Xd={xd}, Ps={ps}, Pr={pr}"
        if why == WHY.spring_overpressure:
            return f"Ps gauge {(ps - pa) / PSI:.1f} psi > {p.spring.max_pressure_gauge / PSI:.0f} psi rating"
        if why == WHY.valve_overpressure:
            return f"{(max(ps, pr) - pa) / PSI:.1f} psi gauge at the valve > {p.valve.max_pressure_gauge / PSI:.0f} psi rating"
        if why == WHY.non_positive_pressure:
            return f"Ps={ps} Pa, Pr={pr} Pa"
        raise ValueError(f"unknown interlock code {why}")

    def loop_record(self, **limits: float) -> np.ndarray:
        """The compiled loop's record (:func:`twin.rig.stepping.loop_record`) for this run: its constants and fresh bookkeeping.

        ``limits`` replace the rig's own (``stroke``, ``overrun`` [m], ``spring_limit``, ``valve_limit`` [Pa abs]),
        e.g. to test the loop's checks.
        """
        p, rig, sensors = self.params, self.rig, self.sensors
        pa = p.gas.ambient_pressure
        stroke = math.inf if self.scenario.physics.free_stroke else p.spring.stroke  # free stroke: no hit, no overrun
        constants = {
            "stroke": stroke,
            "overrun": stroke + STROKE_OVERRUN_MARGIN,
            "spring_limit": pa + p.spring.max_pressure_gauge,
            "valve_limit": pa + p.valve.max_pressure_gauge,
            **limits,
        }
        return loop_record(
            dt=self.dt,
            ambient_pressure=pa,
            sx=sensors.sx,
            sp=sensors.sp,
            lsb=sensors.lsb,
            adc_range=sensors.range,
            kind=self.model.kind,
            model_address=rig.model._address,
            data_address=rig.data._address,
            qpos_carrier=rig.qpos_carrier,
            qpos_table=rig.qpos_table,
            dof_carrier=rig.dof_carrier,
            dof_table=rig.dof_table,
            act_spring=rig.act_spring,
            act_shaker=rig.act_shaker,
            **constants,
        )

    def run(self, progress: bool | Callable[[float, float], None] | None = None, sink: Sink | None = None, chunk_s: float | None = None) -> RunResult:
        """Step the whole scenario.

        ``progress``: a bar on stderr (None = only on a terminal, True, False), or a function
        called as ``progress(sim_time_s, duration_s)`` about every 0.1 s of simulated time
        (from the control sample loop: it may raise KeyboardInterrupt to stop the run as Ctrl-C does).

        ``sink``: None keeps every sample in memory (``RunResult.channels``). A :data:`Sink` is handed the samples
        in chunks of :data:`CHUNK_S` of simulated time as the run goes, and once more at its end (the samples since,
        possibly none), each time with the events since the last call; the arrays are views of a buffer used again
        for the next chunk (copy what you keep). ``RunResult.channels`` is then empty: the sink has the samples.
        An exception of the sink (a full disk) ends the run and propagates. ``chunk_s``: the chunks' simulated time [s]
        instead of :data:`CHUNK_S` (a live run's smaller chunks: :data:`twin.files.record.live.LIVE_CHUNK_S`; the samples are the same).

        Ctrl-C, SIGTERM and SIGHUP (their default handlers, in the main thread) stop the run at the next
        control sample; the handlers are restored on return.
        """
        stepping = Stepping(self, progress, sink, chunk_s)
        stepping.handlers.install()
        try:
            stepping.start()
            stepping.loop()
        except KeyboardInterrupt as err:  # also twin.util.stop_signals.Terminated (SIGTERM, SIGHUP)
            stepping.interrupted(err)
        finally:
            stepping.stop()
        return stepping.result()


class Stepping:
    """One :meth:`Simulation.run`, in three parts with named state: the set-up (this constructor and :meth:`start`:
    the sample buffer, the counters, the compiled loop's arrays, the progress bar), the loop (:meth:`loop`: the
    compiled physics between control samples, the controller at each, events and chunks as they come) and the
    ending (:meth:`stop` and :meth:`result`). A new input of the loop is a field of
    :class:`twin.rig.stepping.LoopArrays`; a new channel a column of the rows (:mod:`twin.rig.channels`)."""

    def __init__(self, sim: Simulation, progress, sink: Sink | None, chunk_s: float | None) -> None:
        self.sim, self.sink = sim, sink
        n_samples = sim.n_steps // sim.ratio + 1
        self.chunk = (
            n_samples
            if sink is None
            else max(1, min(n_samples, int(round((CHUNK_S if chunk_s is None else chunk_s) * sim.scenario.controller.rate))))
        )
        self.rows = np.zeros((self.chunk, len(CHANNEL_NAMES)))  # the physical channels, one row per control sample (of this chunk)
        self.record = sim.loop_record()
        self.track = self.record[0]  # the loop's bookkeeping: hits, largest |Xr|, Xr of the last hit
        self.events: list[Event] = []
        self.signals = bytearray()  # the controller's channels of every control sample, packed float64
        self.status = "completed"
        self.k = 0  # physics steps taken
        self.j = 0  # control samples recorded in this chunk
        self.j0 = 0  # control samples of the chunks handed to the sink
        self.e0 = 0  # events handed to the sink
        self.report = progress if callable(progress) else None
        self.show = self.report is not None or (sys.stderr.isatty() if progress is None else bool(progress))
        self.bar: tqdm | None = None
        self.stops: list[int] = []  # a stop signal's number (Ctrl-C, SIGTERM, SIGHUP): stop at the next control sample, between compiled calls
        self.handlers = Handlers(self.stops.append)
        self.wall0 = time.perf_counter()

    def start(self) -> None:
        """Reset the rig, the gas model, the controller and the valve; the compiled loop's first arrays; the progress bar."""
        sim = self.sim
        probe_step(sim.rig.model)  # a MuJoCo error raises here, not inside the compiled loop
        sim.rig.reset()
        sim.model.reset()
        self.k_next, inputs = self.inputs_from(0)
        self.noise = sim.sensors.noise_chunks(self.chunk) if self.sink is not None else iter([sim.sensors.noise])
        d = sim.rig.data
        self.arrays = LoopArrays(
            self.record, d.qpos, d.qvel, d.qacc, d.ctrl, d.actuator_force, sim.model.state, sim.model.constants(sim.dt),
            sim.valve.state, inputs, next(self.noise), self.rows,
        )  # fmt: skip
        sim.controller.reset()
        sim.valve.settle(0.0)
        self.bar = tqdm(
            total=round(sim.n_steps * sim.dt, 3),
            unit="sim s",
            disable=not self.show or self.report is not None,
            delay=2.0,
            leave=False,
            file=sys.stderr,
            bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]",
        )

    def inputs_from(self, k: int) -> tuple[int, np.ndarray]:
        """The shaker's inputs (drive, commanded Xd [m]) of the command's block holding steps ``k`` .. ``k + ratio``,
        from the multiple of BLOCK at or below ``k`` (the loop told where they start); the step after the block."""
        sim, command = self.sim, self.sim.command
        k0 = 0 if command.kept is not None else k - k % BLOCK
        k1 = min(k0 + command.block_steps(sim.ratio), sim.n_steps + 1)
        self.track["input_step"] = k0
        return k1, sim.shaker.servo_inputs(*command.block(k0, k1))

    def hand_over(self, j: int) -> None:
        """The chunk's ``j`` samples and the new events to the sink."""
        assert self.sink is not None
        self.sink(self.sim._chunk_channels(self.rows, self.signals, j), self.events[self.e0 :])
        self.e0 = len(self.events)
        del self.signals[:]

    def loop(self) -> None:
        """Step to the end or to the first stop: the compiled physics up to each control sample, then the controller.

        The names the loop reads at every control sample are locals (an attribute costs a lookup at 1 kHz); the
        counters go back to ``self`` however the loop ends."""
        sim, sink, events, stops = self.sim, self.sink, self.events, self.stops
        dt, ratio, n_steps = sim.dt, sim.ratio, sim.n_steps
        sx, sp = sim.sensors.sx, sim.sensors.sp
        ctrl_law, valve = sim.controller, sim.valve
        update, outputs = ctrl_law.update, ctrl_law.outputs
        sensor_volts = getattr(ctrl_law, "sensor_volts", None)  # a controller that also takes the transducer volts (the external one)
        inf = math.inf
        rows, chunk, track = self.rows, self.chunk, self.track
        row_values = cast("memoryview[float]", rows.reshape(-1).data)  # element access gives Python floats (typeshed types every memoryview as int)
        width = rows.shape[1]
        xs_col, xd_col, ps_col, volts_col = COL.sensor_xs_v, COL.sensor_xd_v, COL.sensor_ps_v, COL.valve_voltage_v
        sampled, new_hit, overrun, reached = WHY.sampled, WHY.new_hit, WHY.overrun, WHY.reached
        pack = struct.Struct(f"{len(ctrl_law.signals)}d").pack
        record = self.signals.extend if ctrl_law.signals else None
        loads = sim.carrier_load.tolist() if sim.carrier_load is not None else None
        qfrc = memoryview(sim.rig.data.qfrc_applied)
        jc = sim.rig.dof_carrier
        report, show, bar = self.report, self.show, self.bar
        bar_every = max(1, int(round(0.1 / dt)))
        arrays, k_next = self.arrays, self.k_next
        k = j = next_control = 0
        try:
            while True:
                k, why = advance_physics(k, min(next_control, n_steps), next_control, j, *arrays)
                if why == sampled:
                    if stops:
                        raise stop_exception(stops[0])
                    next_control += ratio
                    if next_control >= k_next and k_next <= n_steps:  # the command's next block, from the one of step k
                        k_next, inputs = self.inputs_from(k)
                        arrays = arrays._replace(inputs=inputs)
                    t = k * dt
                    b = j * width
                    try:
                        if sensor_volts is not None:
                            sensor_volts(row_values[b + xs_col], row_values[b + xd_col], row_values[b + ps_col])
                        volts = update(t, row_values[b + xs_col] / sx, row_values[b + xd_col] / sx, row_values[b + ps_col] / sp)
                        if not (isinstance(volts, float) and -inf < volts < inf):  # NaN fails both comparisons; ~60 ns a sample
                            volts = command_volts(volts)
                        signals = pack(*outputs()) if record is not None else b""
                    except ControllerDiverged as err:
                        events.append(Event(t, "diverged", str(err), True))
                        self.status = "diverged"
                        break
                    except ControllerFault as err:  # e.g. an external controller that does not answer (controller_timeout)
                        events.append(Event(t, err.event, " ".join(str(err).split()), True))
                        self.status = "controller_error"
                        break
                    except Exception as err:  # noqa: BLE001 - a controller's failure ends the run with an event, never a traceback
                        detail = str(err) if isinstance(err, BadCommand) else _failure(err)
                        events.append(Event(t, "controller_error", " ".join(detail.split()), True))
                        self.status = "controller_error"
                        break
                    except SystemExit as err:  # a law that calls sys.exit: the run ends as for any failure of the law
                        events.append(Event(t, "controller_error", f"the controller exited (SystemExit: {err.code!r}) in update or outputs", True))
                        self.status = "controller_error"
                        break
                    valve.command(volts)
                    row_values[b + volts_col] = volts
                    if loads is not None:
                        qfrc[jc] = -loads[k]
                    if record is not None:
                        record(signals)
                    j += 1
                    if j == chunk and sink is not None and k < n_steps:
                        self.hand_over(j)
                        self.j0 += j
                        j = 0
                        arrays = arrays._replace(noise=next(self.noise))  # the noise of the next chunk, its first sample's at row 0
                    if show and k % bar_every == 0:
                        if report is not None:
                            report(t, n_steps * dt)
                        elif bar is not None:
                            bar.update(round(bar_every * dt, 3))
                    if k >= n_steps:
                        break
                elif why == new_hit:
                    if track["hits"] <= MAX_LOGGED_HITS:
                        xr = float(track["event_xr"])
                        events.append(
                            Event(k * dt, REASONS[why].event, f"Xr = {xr * 1000:+.1f} mm ({'extension' if xr > 0 else 'compression'} stop)")
                        )
                elif why == overrun:
                    detail = f"|Xr| = {abs(track['event_xr']) * 1000:.1f} mm > stops + {STROKE_OVERRUN_MARGIN * 1000:.0f} mm"
                    events.append(Event(k * dt, REASONS[why].event, detail, True))
                    self.status = "interlock"
                    break
                elif why == reached:  # the end, between control samples
                    break
                else:
                    events.append(Event(k * dt, REASONS[why].event, sim._interlock(why, rows[j]), True))
                    self.status = "interlock"
                    break
        finally:
            self.k, self.j = k, j

    def interrupted(self, err: KeyboardInterrupt) -> None:
        """Ctrl-C, SIGTERM or SIGHUP ended the loop (or its set-up): the event that says which."""
        self.status = "interrupted"
        self.events.append(Event(self.k * self.sim.dt, *stop_event(signal_of(err)), True))

    def stop(self) -> None:
        """The signal handlers restored, a controller's connection ended (the external one's), the bar closed."""
        self.handlers.restore()
        close = getattr(self.sim.controller, "close", None)
        if close is not None:
            try:
                close()
            except (Exception, SystemExit) as err:  # noqa: BLE001 - the run has finished: its close() failing is a warning, not a traceback
                detail = f"the controller's close() raised {type(err).__name__}: {err} (after its last sample)"
                self.events.append(Event(self.k * self.sim.dt, "controller_close_error", " ".join(detail.split())))
        if self.bar is not None:
            self.bar.close()

    def result(self) -> RunResult:
        """The run's :class:`RunResult`: the last chunk handed over (or every sample, without a sink), its counters."""
        sim, events, k, j = self.sim, self.events, self.k, self.j
        hits, max_abs_xr = int(self.track["hits"]), float(self.track["max_abs_xr"])
        wall = time.perf_counter() - self.wall0
        if hits > MAX_LOGGED_HITS:
            events.append(Event(k * sim.dt, "bumpstop_hits_truncated", f"{hits} hits in all; the first {MAX_LOGGED_HITS} are listed"))
        signals = sim.controller.signals
        if signals:  # an interrupt between a sample's signals and its count: the complete samples only
            j = min(j, len(self.signals) // (8 * len(signals)))
        sim_time = float(self.rows[j - 1, COL.t_s]) if j else (float(sim._last_time) if self.j0 else 0.0)
        if self.sink is not None:
            self.hand_over(j)
            channels = {name: np.empty(0) for name in sim.channel_names}
        else:
            channels = {name: values.copy() for name, values in sim._chunk_channels(self.rows, self.signals, j).items()}
        return RunResult(
            channels=channels,
            events=events,
            status=self.status,
            sim_time_s=sim_time,
            wall_time_s=wall,
            bumpstop_hits=hits,
            max_abs_xr_m=max_abs_xr,
            settle_time_s=sim.scenario.settle_time,
            warnings=sim.rig.warnings(),
            controller_timing=sim.controller.timing() if isinstance(sim.controller, ExternalController) else {},
        )
