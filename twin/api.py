"""The run API: one function that runs a scenario the way ``twin run`` does, for scripts, notebooks and studies.

:func:`run_scenario` owns the whole run contract, in this order: load and validate
the scenario (a file, TOML text, a table or an already loaded scenario, plus
``--set``-style overrides), refuse a run that cannot fit in memory, build the
simulation, step it (Ctrl-C stops it at the next control sample with an
``interrupted`` event, SIGTERM and SIGHUP with a ``terminated`` one), compute the
metrics and the expectations' verdicts, and, when given a folder, write the run
folder and the recordings (the folder locked against a second run from before
stepping until its files are complete: :mod:`twin.util.folder_lock`). ``twin run``, the
sweep workers and ``twin compare`` all call it, so a run started from Python gives
exactly what the command line gives.

    >>> import twin
    >>> run = twin.run_scenario("scenarios/default.toml", overrides=["duration='5 s'"])
    >>> run.status, run.passed, run.metrics["isolation_ratio"]
    >>> run.channels["xs_m"], run.units["xs_m"]          # numpy arrays, SI units

Invalid input raises :class:`twin.scenario.ScenarioError` (one line: file, key, what
was expected). A run that stops early (an interlock, a diverging controller, Ctrl-C,
SIGTERM) is not an error: it returns with ``status`` saying why, and its samples up to
the stop. A run folder that cannot be used raises before stepping: an ``OSError``
naming it (read-only, no permission) or :class:`twin.util.folder_lock.RunFolderBusy`; a file
that cannot be written after the run raises :class:`twin.util.atomic.OutputError` (an
``OSError``: a full disk), the files completed before it left in place.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .files.run_record import Run
from .rig.params import Calibration
from .scenario import LoadedScenario, ScenarioError, load, load_dict, load_text
from .util import stop_signals
from .util.folder_lock import lock_run_folder

if TYPE_CHECKING:
    from .control.base import Controller
    from .control.rig_controller import RigController
    from .files.baseline.store import Baseline
    from .files.folder import FolderWriter
    from .files.network_folder import NetworkFolderWriter
    from .files.report.plot_digest import PlotDigest
    from .files.report.run_plots import Picture
    from .run.metrics import MetricInputs
    from .run.simulation import RunResult, Simulation

ScenarioSource = str | Path | Mapping[str, Any] | LoadedScenario
"""What :func:`run_scenario` runs: a path, TOML text (a string containing ``=`` or a newline), a table, or a loaded scenario."""

ProgressSpec = bool | Callable[[float, float], None] | None
"""A progress bar on stderr (None: only on a terminal; True; False) or a function ``progress(sim_time_s, duration_s)``."""

# Bytes a run holds per recorded control sample (~25 float64 channels) and per physics step (command arrays and
# their temporaries, for a command kept whole: a ride file); used to refuse runs that cannot fit in memory before spending time on them.
BYTES_PER_SAMPLE = 200
BYTES_PER_STEP = 80
MAX_STEPS = 1e9
"""Most physics steps a run may take (5.8 days of simulated time at the default 2 kHz): more is a typing error, not a run."""


Overrides = str | Sequence[str] | Mapping[str, Any]
"""``--set``-style overrides as Python gives them: ``"duration='8 s'"`` (one), a list of such, or ``{"duration": "8 s"}``."""


def override_items(overrides: Overrides) -> list[str]:
    """``overrides`` as ``key=value`` items (:data:`Overrides`): a string is one item, a mapping's values are written as TOML."""
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, Mapping):
        bad_key = next((key for key in overrides if not isinstance(key, str)), None)
        if bad_key is not None:
            raise ScenarioError(f"overrides: expected keys that are scenario keys (strings), got {bad_key!r}")
        return [f"{key}={_toml(value)}" for key, value in overrides.items()]
    items = list(overrides)
    bad = next((item for item in items if not isinstance(item, str)), None)
    if bad is not None:
        raise ScenarioError(f"overrides: expected key=value strings (or a dict of keys and values), got {bad!r}")
    return items


def _toml(value: Any) -> str:
    """``value`` as a TOML value on one line (a table inline)."""
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + "}"
    import tomli_w

    return tomli_w.dumps({"v": value}).partition("=")[2].strip()


def load_scenario(scenario: ScenarioSource, overrides: Overrides = (), *, calibration: Calibration = None) -> LoadedScenario:
    """A validated scenario from a path, TOML text, a table or a loaded scenario, with ``overrides`` (``key=value``
    items, one such string, or a dict of keys and values: :data:`Overrides`) applied.

    ``calibration``: True / False force the calibrated or the built-in rig parameters, a path (str or Path) the
    parameter file there (``twin fit`` writes them); None (default) takes the calibration file's choice unless
    ``TWIN_CALIBRATION`` says otherwise, read now.
    """
    overrides = override_items(overrides)
    if isinstance(scenario, LoadedScenario):
        if not overrides and (calibration is None or calibration == scenario.calibration):
            return scenario
        source, folder = scenario.source, scenario.base_dir
        if scenario.path is not None:
            return load(scenario.path, scenario.overrides + overrides, calibration=calibration)
        if scenario.text:
            return load_text(scenario.text, scenario.overrides + overrides, calibration=calibration, source=source, folder=folder)
        # raw has the earlier overrides applied already; applying them again is a no-op and keeps them on record
        return load_dict(scenario.raw, scenario.overrides + overrides, calibration=calibration, source=source, folder=folder)
    if isinstance(scenario, Mapping):
        return load_dict(dict(scenario), overrides, calibration=calibration)
    if isinstance(scenario, str) and ("\n" in scenario or "=" in scenario):
        return load_text(scenario, overrides, calibration=calibration)
    if isinstance(scenario, (str, Path)):
        return load(scenario, overrides, calibration=calibration)
    raise TypeError(f"run_scenario: expected a scenario path, TOML text, a table or a LoadedScenario, got {type(scenario).__name__}")


def in_real_time(loaded: LoadedScenario) -> LoadedScenario:
    """``loaded`` with its external controller in real time (the override ``controller.realtime=true`` on record);
    ScenarioError on ``controller.type`` when the controller is not external (only an external one is paced)."""
    kind = loaded.scenario.controller.type
    if kind != "external":
        raise loaded.error("controller.type", f"expected type = 'external' for real time (--realtime paces an external controller), got {kind!r}")
    return load_scenario(loaded, ["controller.realtime=true"])


def available_memory() -> int | None:
    """Available physical memory [bytes] (Linux ``MemAvailable``), None if unknown."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return None


def check_steps(loaded: LoadedScenario) -> None:
    """Refuse (ScenarioError on ``duration``) a run of more than :data:`MAX_STEPS` physics steps."""
    s = loaded.scenario
    steps = s.duration * s.physics.rate
    if steps > MAX_STEPS:
        raise loaded.error(
            "duration",
            f"expected at most {MAX_STEPS:.0e} physics steps (duration x physics.rate): {s.duration:g} s at {s.physics.rate:g} Hz "
            f"is {steps:.3g} steps; shorten duration or lower physics.rate",
        )


def check_runnable(loaded: LoadedScenario) -> None:
    """Everything a run of ``loaded`` refuses before stepping, without building it (what ``twin check`` adds to loading).

    The step count (:func:`check_steps`), the memory (:func:`check_memory`) and the commanded base motion (finite,
    within the shaker's stroke: :meth:`twin.scenario.Command.check`, on the run's time grid a block at a time); on a
    network rig what :func:`twin.run.network.from_scenario` refuses (the posts' commands, the controller's binding).
    ScenarioError naming the key, as the run would raise it.
    """
    from .scenario import Command

    check_steps(loaded)
    check_memory(loaded)
    s = loaded.scenario
    if loaded.is_network:  # its trim, its model, its posts' commands and its controller bound to the rig, as the run builds them
        from .run.network import from_scenario

        from_scenario(loaded)
        return
    Command(loaded, int(round(s.duration / s.dt))).check()


def check_memory(loaded: LoadedScenario) -> None:
    """Refuse (ScenarioError on ``duration``) a run whose arrays would not fit in the available memory."""
    s = loaded.scenario
    steps = s.duration * s.physics.rate if s.excitation.whole else 0.0  # other commands are generated block by block
    need = steps * BYTES_PER_STEP + s.duration * s.controller.rate * BYTES_PER_SAMPLE
    available = available_memory()
    if available is not None and need > available:
        raise loaded.error(
            "duration",
            f"expected a run that fits in memory: {s.duration:g} s at {s.physics.rate:g} Hz physics / "
            f"{s.controller.rate:g} Hz recording needs about {need / 1e9:.1f} GB, {available / 1e9:.1f} GB available; "
            "shorten duration or lower the rates",
        )


def build(loaded: LoadedScenario, controller: Controller | None = None, carrier_load: np.ndarray | None = None) -> Simulation:
    """The :class:`~twin.run.simulation.Simulation` of ``loaded`` (memory checked); a part that refuses its parameters is a ScenarioError."""
    from .run.simulation import Simulation

    check_steps(loaded)
    check_memory(loaded)
    try:
        return Simulation(loaded, carrier_load=carrier_load, controller=controller)
    except ScenarioError:
        raise
    except MemoryError:
        raise loaded.error("duration", "expected a run that fits in memory; shorten duration or lower the rates") from None
    except (ValueError, ArithmeticError) as err:  # a component refused its parameters, or they overflow its arithmetic
        raise ScenarioError(f"{loaded.source}: rig: expected parameters the rig can be built with: {err}") from None


def _interrupted_before_stepping(sim: Simulation, err: KeyboardInterrupt) -> RunResult:
    """The result of a run stopped by Ctrl-C (or SIGTERM, SIGHUP: ``err``) before its first step (no samples)."""
    from .run.simulation import Event, RunResult

    event, detail = stop_signals.stop_event(stop_signals.signal_of(err))
    return RunResult(
        channels={name: np.empty(0) for name in sim.channel_names},
        events=[Event(0.0, event, f"{detail} before it started stepping", True)],
        status="interrupted",
        sim_time_s=0.0,
        wall_time_s=0.0,
        bumpstop_hits=0,
        max_abs_xr_m=0.0,
        settle_time_s=sim.scenario.settle_time,
    )


@contextmanager
def files_before_interrupts(notice: Callable[[], None] | None = None):
    """Hold Ctrl-C, SIGTERM and SIGHUP while files are written; re-raise the first as KeyboardInterrupt (or
    :class:`twin.util.stop_signals.Terminated`) once they are complete.

    ``notice`` is called at the first signal (e.g. to say "finishing the output files first").
    In a thread other than the main one (where signals cannot be caught) this does nothing.
    """
    with stop_signals.held(notice):
        yield


def run_scenario(
    scenario: ScenarioSource,
    *,
    overrides: Overrides = (),
    out: str | Path | None = None,
    record: bool = True,
    plots: bool = True,
    progress: ProgressSpec = False,
    controller: Controller | RigController | None = None,
    calibration: Calibration = None,
    spawn: bool = False,
    on_writing: Callable[[], None] | None = None,
    realtime: bool = False,
    live: bool | str | None = None,
    baseline: str | Path | Baseline | None = None,
    carrier_load: np.ndarray | None = None,
) -> Run:
    """Run one scenario end to end and return its :class:`Run`.

    Parameters
    ----------
    scenario : a scenario file (path), TOML text, a table (dict, as parsed from TOML) or a
        :class:`~twin.scenario.LoadedScenario`; quantities with units as in a file
    overrides : ``key=value`` items applied on top, as ``twin run --set`` (e.g. ``["duration='5 s'"]``); one such
        string, or a dict (``{"duration": "5 s", "controller": {"type": "fixed", "voltage": 6}}``)
    out : run folder to write (created; what an earlier run wrote there is replaced). None: nothing
        is written, the run lives in memory only
    record : with ``out``, also write the Rerun recording and the MCAP log the scenario's ``[record]`` asks for
    plots : with ``out``, also draw ``summary.png`` and ``spectra.png`` (:mod:`twin.files.report.run_plots`; independent of ``record``)
    progress : bar on stderr (None = only on a terminal), or ``progress(sim_time_s, duration_s)``
        called about every 0.1 s of simulated time
    controller : a :class:`~twin.control.base.Controller` instance to run instead of the scenario's
        ``[controller]`` (its ``rate`` must equal the scenario's ``controller.rate``); on a network rig a
        :class:`~twin.control.rig_controller.RigController` (or a Controller, on a rig with one spring)
    calibration : True / False force the calibrated or the built-in rig parameters, a path the parameter file there; None = the
        calibration file's choice unless ``TWIN_CALIBRATION`` says otherwise
    spawn : after writing, open the recording in a Rerun viewer (needs a display; see :func:`twin.files.record.can_spawn`)
    on_writing : called once if Ctrl-C (SIGTERM, SIGHUP) arrives while the files are written
    realtime : run the scenario's external controller in real time whatever its ``controller.realtime`` says
        (``twin run --realtime``); a ScenarioError on ``controller.type`` for any other controller
    live : also stream the Rerun recording to a viewer while the run goes (``twin run --live``, :mod:`twin.files.record.live`):
        True for the local viewer (``rerun+http://127.0.0.1:9876/proxy``), an address (``HOST:PORT`` or a
        ``rerun+http://HOST:PORT/proxy`` URL), or ``"serve"`` for a web viewer on this machine (its URL printed on
        stderr). Needs ``out``, ``record`` and the scenario's ``record.rerun``; the saved recording is the same.
        ``metrics.json`` (and ``Run.metrics``) then holds ``live_dropped``: the samples the viewer did not get.
    baseline : hold the run against a baseline (:mod:`twin.baseline`): a baseline file, a folder holding
        ``<scenario name>.baseline.parquet``, or a :class:`~twin.files.baseline.store.Baseline`; read and its channels checked
        before stepping (:class:`twin.files.baseline.store.BaselineError`, a ValueError, naming the file and field). The verdict
        is ``Run.baseline``, the ``baseline`` entry of ``metrics.json``, and part of ``passed``; with ``out`` the folder
        also gets ``baseline.json`` and, with ``plots``, a picture per failing channel.
    carrier_load : an extra downward force on the carrier [N] at each physics step (one value per step, the first at
        t = 0): a load test on the rig, as ``twin characterize``'s static stiffness applies it

    Ctrl-C, SIGTERM and SIGHUP (where their handlers are Python's defaults, in the main thread; restored
    on return) are handled alike. Before and while stepping, they end the run at the next control sample
    (before the first one when they arrive while it is set up: ``status == "interrupted"``, the event
    ``interrupted`` or ``terminated``), and the folder is written as for any run. After stepping (while
    the run is measured and its files written) they are held until the files are complete, then raised
    as KeyboardInterrupt (:class:`twin.util.stop_signals.Terminated` for SIGTERM, SIGHUP; the folder is
    complete; the caller decides what it means: ``twin run`` exits 1).

    With ``out``, the folder is created and locked before the simulation is built: an ``OSError`` naming
    it if it cannot hold files (read-only, no permission), :class:`twin.util.folder_lock.RunFolderBusy` if
    another run holds it; nothing has run then. A file that cannot be written after the run raises
    :class:`twin.util.atomic.OutputError` (e.g. no space left on device).
    """
    stops: list[int] = []  # stop signals outside stepping (while stepping, the simulation takes them)
    with stop_signals.Handlers(stops.append):
        loaded = load_scenario(scenario, overrides, calibration=calibration)
        if is_network(loaded):
            unsupported = {"realtime": realtime or None, "carrier_load": carrier_load}
            return _run_network(
                loaded,
                out=out,
                plots=plots,
                record=record,
                progress=progress,
                baseline=baseline,
                controller=controller,
                live=live,
                unsupported=unsupported,
            )
        from .control.base import Controller as SpringController

        if controller is not None:
            given_controller_problem(controller, loaded)
        if controller is not None and not isinstance(controller, SpringController):
            raise loaded.error(
                "controller", f"{type(controller).__name__} is a RigController: it runs on a network rig (rig.description), not the single-spring rig"
            )
        if realtime:
            loaded = in_real_time(loaded)
        target = _live_target(loaded, live, out=out, record=record)
        held = _held(loaded, baseline)
        with lock_run_folder(out) if out is not None else nullcontext():
            sim = build(loaded, controller, carrier_load)
            collector = _collector(held, loaded, sim.channel_names)
            writer = None
            if out is not None:
                from .files.folder import FolderWriter

                writer = FolderWriter(Path(out), loaded, list(sim.channel_names), record=record, live=target)
            try:
                if stops:  # before stepping: the run stops before its first step
                    signum = stops[0]
                    stops.clear()
                    raise stop_signals.stop_exception(signum)
                result = sim.run(progress=progress, sink=_sink(writer, collector), **_live_chunk(target))
            except KeyboardInterrupt as err:
                result = _interrupted_before_stepping(sim, err)
            except BaseException:
                if writer is not None:
                    writer.discard()
                raise
            with files_before_interrupts(on_writing):
                dropped = writer.finish_live(result.status) if writer is not None else None
                run = _measure(loaded, result, writer.inputs if writer is not None else None, live_dropped=dropped)
                if held is not None:
                    _judge(run, held, collector.channels() if writer is not None and collector is not None else result.channels)
                if writer is not None:
                    _close_folder(run, writer, record=record, plots=plots, spawn=spawn)
    if stops:  # between stepping and writing: now that the files are complete
        raise stop_signals.stop_exception(stops[0])
    return run


def given_controller_problem(controller: Any, loaded: LoadedScenario) -> None:
    """ScenarioError on ``controller`` for a controller given to :func:`run_scenario` that is not a built one: the class
    itself, an object of neither interface, one whose ``__init__`` did not call the base class's (no ``rate``), one
    built for another rate than the scenario's controller's."""
    from .control.base import Controller as SpringController
    from .control.rig_controller import RigController

    if isinstance(controller, type):
        raise loaded.error(
            "controller", f"expected a controller instance, got the class {controller.__name__}: build it, {controller.__name__}(rate, ...)"
        )
    if not isinstance(controller, (SpringController, RigController)):
        raise loaded.error("controller", f"expected a twin.control.Controller (or RigController) instance, got {type(controller).__name__}")
    if not isinstance(getattr(controller, "rate", None), (int, float)):
        base = "RigController" if isinstance(controller, RigController) else "Controller"
        raise loaded.error("controller", f"{type(controller).__name__} must call {base}.__init__(self, rate) (it has no rate)")
    rate = loaded.scenario.controller.rate
    if abs(controller.rate - rate) > 1e-9 * rate:
        raise loaded.error(
            "controller.rate",
            f"expected the rate of the controller given ({type(controller).__name__}, "
            f"{controller.rate:g} Hz), got {rate:g} Hz; build the controller with the scenario's rate",
        )


def is_network(loaded: LoadedScenario) -> bool:
    """Whether ``loaded`` runs on a described network rig (:attr:`twin.scenario.LoadedScenario.is_network`)."""
    return loaded.is_network


def _run_network(
    loaded: LoadedScenario, *, out, plots: bool, record: bool, progress: ProgressSpec, baseline, controller, live, unsupported: dict
) -> Run:
    """:func:`run_scenario` of a network rig (:mod:`twin.run.network`): held against ``baseline`` if given; with ``out``
    streamed into its folder as it runs (:class:`twin.files.network_folder.NetworkFolderWriter`: the run's memory does
    not grow with its duration; with a baseline its ``baseline.json`` and pictures too), else held in memory.
    ``controller``: a :class:`~twin.control.rig_controller.RigController` (or a single-spring Controller, on a rig
    with one spring) to run instead of the scenario's; ``live``: as for :func:`run_scenario`, its recording streamed to a viewer."""
    from .files.folder import metrics_document
    from .run import metrics as metrics_mod
    from .run.network import from_scenario, loads_of
    from .run.network_metrics import compute_network
    from .run.simulation import RunResult

    given = [name for name, value in unsupported.items() if value is not None]
    if given:
        raise loaded.error("rig.description", f"a network rig's run takes no {', '.join(given)} yet (the single circuit's does)")
    check_steps(loaded)
    held = _held(loaded, baseline)
    if controller is not None:
        given_controller_problem(controller, loaded)
    network, commands = from_scenario(loaded, controller)
    names = list(network.columns.names) + [f"ctrl_{name}" for name in (network.controller.signals if network.controller is not None else ())]
    collector = _collector(held, loaded, names)
    loads = loads_of(loaded)
    target = _live_target(loaded, live, out=out, record=record)
    with lock_run_folder(out) if out is not None else nullcontext():
        writer = None
        if out is not None:
            from .files.network_folder import NetworkFolderWriter

            writer = NetworkFolderWriter(
                Path(out), loaded, names, network.rig.xml, rerun=record and loaded.scenario.record.rerun, mcap=record and loaded.scenario.record.mcap,
                n_samples=(commands[0].size - 1) // network.ratio + 1,
                rate=network.sample_rate, live=target,
            )  # fmt: skip
        try:
            result = network.run(
                commands,
                progress=progress if callable(progress) else None,
                loads=loads,
                sink=_sink(writer, collector),
                chunk_s=_live_chunk(target).get("chunk_s"),
            )
        except BaseException:
            if writer is not None:
                writer.discard()
            raise
        with files_before_interrupts():
            dropped = writer.finish_live(result.status) if writer is not None else None
            metrics = compute_network(loaded.rig_description, result, loaded.scenario.settle_time, writer.inputs if writer is not None else None)
            if dropped is not None:
                metrics["live_dropped"] = dropped
            verdicts = metrics_mod.judge(metrics, loaded.scenario.expect)
            run_result = RunResult(
                channels=result.channels,
                events=result.events,
                status=result.status,
                sim_time_s=result.sim_time_s,
                wall_time_s=result.wall_time_s,
                bumpstop_hits=int(metrics["bumpstop_hits"]),
                max_abs_xr_m=float(metrics["max_abs_xr_m"]),
                settle_time_s=loaded.scenario.settle_time,
                warnings=result.warnings,
            )
            document = {"rig": loaded.rig_description.name, **metrics_document(loaded, run_result, metrics, verdicts)}
            run = Run(loaded=loaded, result=run_result, metrics=metrics, document=document)
            if held is not None:
                _judge(run, held, collector.channels() if writer is not None and collector is not None else result.channels)
            if writer is not None:
                _close_network_folder(run, writer, plots=plots)
    return run


def _close_network_folder(run: Run, writer, *, plots: bool) -> None:
    """End the folder ``writer`` streamed the network ``run`` into (its verdict first when held against a baseline,
    ``metrics.json`` last), then the pictures; ``run.channels`` are then read from the folder when asked for."""
    from .files.folder import StoredChannels
    from .files.network_folder import draw_network_summary

    if run.baseline is not None:
        from .files.baseline.judging import write_verdict

        write_verdict(run.baseline, writer.folder)
    writer.close(run.result, run.document)
    run.result.channels = StoredChannels(writer.folder, writer.names)  # type: ignore[assignment]
    run.notes = draw_network_summary(run, writer.folder, writer.digest) if plots else []
    if plots and run.baseline is not None:
        from .files.baseline.judging import draw_verdict

        run.notes += draw_verdict(run.baseline, writer.folder)
    run.folder = writer.folder


def _held(loaded: LoadedScenario, baseline) -> Baseline | None:
    """The baseline the run is held against (read now, before anything runs), None without one."""
    if baseline is None:
        return None
    from .files.baseline.judging import held_baseline

    return held_baseline(loaded, baseline)


def _collector(held: Baseline | None, loaded: LoadedScenario, names):
    """What gathers the judged channels of a run streamed to disk (:class:`twin.files.baseline.judging.Collector`); the channels
    checked against the baseline's first (a refusal before stepping)."""
    if held is None:
        return None
    from .files.baseline.judging import Collector, check_channels

    check_channels(held, names, loaded)
    return Collector(held, loaded.scenario.controller.rate)


def _sink(writer: FolderWriter | NetworkFolderWriter | None, collector):
    """The run's :data:`twin.run.simulation.Sink`: the folder's writer and the baseline's collector, either, or None (samples kept in memory)."""
    if writer is None:
        return None  # the samples stay in memory: the verdict reads them there
    if collector is None:
        return writer.add

    def both(channels, events) -> None:
        writer.add(channels, events)
        collector.add(channels, events)

    return both


def _judge(run: Run, held: Baseline, channels) -> None:
    """Hold ``run`` against ``held``: ``run.baseline``, the ``baseline`` entry of its document, ``passed`` with it."""
    from .files.baseline.judging import verdict_of

    if run.result.sim_time_s <= 0 or len(channels["t_s"]) < 2:
        from .files.baseline.store import BaselineError

        raise BaselineError(f"{run.loaded.source}: the run stopped before it had samples to hold against {held.where}")
    verdict = verdict_of(held, channels, run.metrics, run.status, run.loaded)
    run.baseline = verdict
    run.document["baseline"] = verdict.summary()
    run.document["passed"] = bool(run.document["passed"] and verdict.passed)


def _live_target(loaded: LoadedScenario, live: bool | str | None, *, out, record: bool):
    """The :class:`twin.files.record.live.LiveTarget` of ``run_scenario(live=...)``, None without one; ValueError for an address
    that is none or a run without the recording it streams, ScenarioError on ``record.rerun`` when the scenario writes none."""
    if live is None or live is False:
        return None
    from .files.record.live import parse_address

    target = parse_address(None if live is True else live)
    if out is None or not record:
        raise ValueError("live: streams the run's Rerun recording as it is written: give out (a run folder) and record=True")
    if not loaded.scenario.record.rerun:
        raise loaded.error("record.rerun", "expected true for a live view (it streams the Rerun recording), got false")
    return target


def _live_chunk(target) -> dict[str, float]:
    """``Simulation.run``'s ``chunk_s`` for a live run (:data:`twin.files.record.live.LIVE_CHUNK_S`); none otherwise."""
    if target is None:
        return {}
    from .files.record.live import LIVE_CHUNK_S

    return {"chunk_s": LIVE_CHUNK_S}


def _measure(loaded: LoadedScenario, result: RunResult, inputs: MetricInputs | None = None, live_dropped: int | None = None) -> Run:
    """The :class:`Run` of ``result``: its metrics (from ``inputs`` for a run streamed to disk; with a live view its
    ``live_dropped``) and the expectations' verdicts."""
    from .files.folder import metrics_document
    from .run import metrics as metrics_mod

    metrics = metrics_mod.compute(result, inputs)
    if live_dropped is not None:
        metrics["live_dropped"] = live_dropped
    verdicts = metrics_mod.judge(metrics, loaded.scenario.expect)
    return Run(loaded=loaded, result=result, metrics=metrics, document=metrics_document(loaded, result, metrics, verdicts))


def write_folder(
    run: Run, folder: str | Path, *, record: bool = True, plots: bool = True, spawn: bool = False, on_writing: Callable[[], None] | None = None
) -> Path:
    """Write ``run``'s folder (scenario, resolved scenario, time series, metrics.json; with ``plots`` summary.png and
    spectra.png; with ``record`` the recordings its ``[record]`` asks for; held against a baseline its ``baseline.json``) and set ``run.folder``. Files already there from an earlier run are replaced; each
    file appears complete or not at all. Ctrl-C meanwhile: see :func:`files_before_interrupts`.

    The folder is locked meanwhile (:func:`twin.util.folder_lock.lock_run_folder`: RunFolderBusy if another run holds it);
    a file that cannot be written raises :class:`twin.util.atomic.OutputError`, the files before it left complete."""
    folder = Path(folder)
    with lock_run_folder(folder), files_before_interrupts(on_writing):
        _write_folder(run, folder, record=record, plots=plots, spawn=spawn)
    return folder


def _write_folder(run: Run, folder: Path, *, record: bool, plots: bool, spawn: bool) -> None:
    """:func:`write_folder` into a folder whose lock this process holds, stop signals held (the pictures drawn here)."""
    from .files.folder import write_run

    digest = write_run(folder, run.loaded, run.result, run.document, record=record)
    if run.baseline is not None:  # (after metrics.json here: the run's files were written whole, not streamed)
        from .files.baseline.judging import write_verdict

        write_verdict(run.baseline, folder)
    _finished(run, folder, record=record, spawn=spawn, picture=_picture(run, digest) if plots else None)


def _close_folder(run: Run, writer: FolderWriter, *, record: bool, plots: bool, spawn: bool) -> None:
    """End the folder ``writer`` streamed ``run`` into; ``run.channels`` are then read from it when asked for.

    With ``plots`` the pictures are drawn after ``metrics.json`` is written."""
    from .files.folder import StoredChannels

    picture = _picture(run, writer.digest) if plots else None
    if run.baseline is not None:
        from .files.baseline.judging import write_verdict

        write_verdict(run.baseline, writer.folder)
    writer.close(run.result, run.document)
    run.result.channels = StoredChannels(writer.folder, writer.names)  # type: ignore[assignment]
    _finished(run, writer.folder, record=record, spawn=spawn, picture=picture)


def _picture(run: Run, digest: PlotDigest):
    """What ``run``'s pictures draw (:class:`twin.files.report.run_plots.Picture`), from ``digest``."""
    from .files.report.run_plots import picture_of

    return picture_of(run, digest)


def _finished(run: Run, folder: Path, *, record: bool, spawn: bool, picture: Picture | None) -> None:
    """After ``metrics.json``: the pictures (given ``picture``),
    ``run.folder``, the viewer (with ``spawn``).

    A figure that cannot be drawn (a bug, not a full disk) is a note in ``run.notes``, never a run folder without
    its metrics or recordings."""
    run.notes = []
    if picture is not None:
        from .files.report.run_plots import write_plots
        from .util.atomic import OutputError

        try:
            run.notes += write_plots(picture, folder)[1]
        except OutputError:
            raise
        except Exception as err:  # noqa: BLE001 - a figure must not cost the run its folder
            run.notes.append(f"plots not written: {type(err).__name__}: {' '.join(str(err).split())}")
    if run.baseline is not None and picture is not None:
        from .files.baseline.judging import draw_verdict

        run.notes += draw_verdict(run.baseline, folder)
    run.folder = folder
    if spawn and record and run.loaded.scenario.record.rerun:
        from .files.record import RRD_NAME, open_in_viewer

        open_in_viewer(folder / RRD_NAME)


__all__ = [
    "Run",
    "run_scenario",
    "write_folder",
    "load_scenario",
    "in_real_time",
    "build",
    "check_steps",
    "check_memory",
    "check_runnable",
    "files_before_interrupts",
]
