"""Command-line interface: ``twin run``, ``twin check``, ``twin sweep`` (and the subcommands other packages add).

Exit codes: 0 every expectation holds, 1 an expectation failed, the run left its baseline or the run
stopped on an interlock, Ctrl-C, SIGTERM or SIGHUP, or its files could not
be written (a full disk), 2 invalid input or a run folder refused before the
run (read-only, no permission, in use by another twin run); with several
scenarios, the worst of theirs. Ctrl-C, SIGTERM and SIGHUP are handled alike
(:mod:`twin.util.stop_signals`): while stepping they stop the run at the next control
sample and its folder is written (event ``interrupted``, or ``terminated`` naming
the signal; status ``interrupted``); while the run folder is written they are
held until its files are complete, then end the command with 1, whatever the
run's own verdict was. Invalid input and failing files are reported as one
line on stderr, ``twin: error: <file>: <dotted.key>: <what was expected>`` or
``twin: error: <path>: <why>`` (e.g. no space left on device), without a traceback. ``twin sweep`` exits 0 when every variant
gave an answer (ok, or stopped by an interlock or divergence: outcomes of the
design), 1 when a variant errored, was invalid or crashed, or the sweep was
interrupted, 2 on invalid input.
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from .scenario import LoadedScenario, ScenarioError, load
from .util import stop_signals
from .util.arguments import UsageError, add_calibration, calibration_of, point_count, positive_float, relative_tolerance, worker_count
from .util.atomic import OutputError
from .util.folder_lock import RunFolderBusy
from .version import __version__

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


_PROGRESS = {"auto": None, "on": True, "off": False}
FREE_STROKE_OVERRIDE = "physics.free_stroke=true"
"""What ``twin run --free-stroke`` adds to the ``--set`` overrides (so it is recorded with them)."""


def _calibration(args: argparse.Namespace) -> bool | Path | None:
    """The ``--calibration`` choice (a parameter file's path too), else ``TWIN_CALIBRATION`` (read once, here at the entry point); None: the calibration file decides."""
    return calibration_of(args.calibration)


def _spawn_viewer(args: argparse.Namespace, folder: Path, rerun: bool) -> bool:
    """Whether ``--spawn`` can open a viewer here (``rerun``: the scenario writes a Rerun recording); says why not in one line."""
    if not args.spawn:
        return False
    if args.no_record:
        print("twin: --spawn ignored: --no-record writes no recording", file=sys.stderr)
        return False
    if not rerun:
        print("twin: --spawn ignored: the scenario's [record] rerun = false writes no Rerun recording", file=sys.stderr)
        return False
    from .files.record import RRD_NAME, spawn_unavailable_reason

    reason = spawn_unavailable_reason()
    if reason:
        print(f"twin: not spawning a viewer: {reason}; the recording is saved to {folder / RRD_NAME}", file=sys.stderr)
        return False
    return True


def _notice_writing() -> None:
    print("twin: finishing the output files first (a few seconds)...", file=sys.stderr, flush=True)


def _warn(lines: list[str]) -> None:
    for text in lines:
        print(f"twin: warning: {text}", file=sys.stderr, flush=True)


def _run_one(args: argparse.Namespace, loaded: LoadedScenario, out: Path | None, cases: list | None = None) -> tuple[int, str]:
    """Run one loaded scenario into its folder, print its summary (and its warnings); the exit code it earns and the run's status.

    ``cases``: the JUnit report's cases so far, to which this run's (or its error's) is added."""
    from .api import run_scenario
    from .files.folder import run_folder, summary_table
    from .files.report.cautions import isolation_note

    made = out is None or not Path(out).exists()  # the folder is this run's own (a refusal below takes it away again)
    folder = run_folder(loaded, out, getattr(args, "name", None))
    s = loaded.scenario
    print(
        f"twin {__version__}: {s.name} ({s.duration:g} s, {s.physics.model} model, {s.controller.type} controller, "
        f"{s.physics.rate:g} Hz physics) -> {folder}",
        flush=True,
    )
    spawn = _spawn_viewer(args, folder, s.record.rerun)
    try:
        run = run_scenario(
            loaded,
            out=folder,
            record=not args.no_record,
            plots=not args.no_plots,
            progress=_PROGRESS[args.progress],
            spawn=spawn,
            on_writing=_notice_writing,
            live=args.live,
            baseline=args.baseline,
        )
    except (ScenarioError, UsageError, RunFolderBusy, OSError, KeyboardInterrupt) as err:
        if cases is not None:
            _add_error_case(cases, s.name, err)
        if made and isinstance(err, (ScenarioError, UsageError)) and not any(folder.iterdir()):
            folder.rmdir()  # refused before it ran (e.g. a baseline that does not fit): no empty run folder left behind
        raise
    summary = summary_table(run.document, isolation_note(loaded, run.document))
    print(summary, flush=True)
    if run.baseline is not None:
        print(run.baseline.table(), flush=True)
    for note in run.notes:  # what the folder leaves out on purpose (a spectrum of a run too short for one)
        print(f"  note: {note}", flush=True)
    _warn(run.warnings)  # the scenario's own (bare numbers far from their defaults), then the verdict's; after a run that could be built
    if cases is not None:
        from .files.report import junit

        cases.append(junit.run_case(run, summary))
        if run.baseline is not None:
            cases += junit.baseline_cases(run.baseline)
    if args.save_baseline is not None:
        from .baseline.commands import save_after_run

        save_after_run(folder, args.save_baseline, args.force)
    if run.status != "completed":
        terminal = [e for e in run.events if e.terminal]
        what = f"{terminal[-1].name} at {terminal[-1].time_s:.3f} s" if terminal else run.status
        print(f"twin: run stopped: {what}; outputs written to {folder}", file=sys.stderr)
    return (EXIT_OK if run.passed else EXIT_FAILED), run.status


def _add_error_case(cases: list, name: str, err: BaseException) -> None:
    """A JUnit error case for a scenario that did not give a run (invalid, its folder refused, interrupted while writing)."""
    from .files.report import junit

    if isinstance(err, KeyboardInterrupt):
        cases.append(junit.error_case(name, "interrupted while its files were written", "interrupted"))
    else:
        cases.append(junit.error_case(name, " ".join(str(err).split()), type(err).__name__))


def _load_run(args: argparse.Namespace, path: Path) -> LoadedScenario:
    """The scenario ``path`` as ``twin run`` runs it: ``--set``, ``--calibration`` and ``--realtime`` applied."""
    from .api import in_real_time

    loaded = load(path, args.set, calibration=_calibration(args))
    return in_real_time(loaded) if args.realtime else loaded


def _run(args: argparse.Namespace) -> int:
    """``twin run A.toml [B.toml ...]``: one folder each (under ``--out`` when several); the exit code is the worst.

    With ``--junit FILE``, one JUnit report of every scenario, written at the end (also when a scenario's error ends the command)."""
    if args.free_stroke:
        args.set = [*args.set, FREE_STROKE_OVERRIDE]
    if args.tol:
        from .baseline.commands import tolerance_overrides

        args.set = [*args.set, *tolerance_overrides(args.tol)]
    if args.junit is not None:
        from .util.output_paths import unwritable

        why = unwritable(args.junit, folder=False)
        if why is not None:
            raise UsageError(f"--junit {args.junit}: expected a file the JUnit XML report can be written to: {why}")
    if args.live is not None and args.no_record:
        raise UsageError("--live streams the run's Rerun recording as it is written: drop --no-record")
    cases: list | None = [] if args.junit is not None else None
    try:
        return _run_all(args, cases)
    finally:
        if cases is not None:
            from .files.report import junit

            junit.write(args.junit, cases)


def _run_all(args: argparse.Namespace, cases: list | None) -> int:
    if len(args.scenario) == 1:
        try:
            loaded = _load_run(args, args.scenario[0])
        except ScenarioError as err:
            if cases is not None:
                _add_error_case(cases, args.scenario[0].stem, err)
            raise
        return _run_one(args, loaded, args.out, cases)[0]
    worst = EXIT_OK
    loaded_all = []
    for path in args.scenario:  # every file is checked before any runs
        try:
            loaded_all.append(_load_run(args, path))
        except ScenarioError as err:
            print(f"twin: error: {err}", file=sys.stderr)
            if cases is not None:
                _add_error_case(cases, path.stem, err)
            worst = EXIT_INVALID
    folders = batch_folders([_batch_name(args, loaded) for loaded in loaded_all], args.out)
    for loaded, folder in zip(loaded_all, folders):
        try:
            code, status = _run_one(args, loaded, folder, cases)
        except (ScenarioError, UsageError, RunFolderBusy, OSError) as err:  # found while building (e.g. a rig that cannot be built), or its folder
            code, status = _error(err), "invalid"
        worst = max(worst, code)
        if status == "interrupted":
            print("twin: interrupted; the remaining scenarios were not run", file=sys.stderr)
            break
    return worst


def _folder_name(text: str) -> str:
    """argparse type of ``--name``: a name that is one folder (letters, digits, ``.``, ``_`` and ``-``)."""
    from .util.naming import safe_name

    if not text or safe_name(text) != text:
        raise argparse.ArgumentTypeError(f"expected a folder name of letters, digits, '.', '_' and '-' (not starting with '.'), got {text!r}")
    return text


def _batch_name(args: argparse.Namespace, loaded: LoadedScenario) -> str:
    """A scenario's folder name in a run of several: its name under ``--out``, else ``[NAME-]<run name>`` (:func:`twin.files.folder.run_name`)."""
    from .files.folder import run_name

    if args.out is not None:
        return loaded.scenario.name
    return f"{args.name}-{run_name(loaded)}" if args.name else run_name(loaded)


def batch_folders(names: list[str], out: Path | None) -> list[Path]:
    """Run folders of several scenarios: ``out/<name>``, or without ``out`` ``runs/<name>-<UTC timestamp>``;
    ``-2``, ``-3`` ... appended to repeated names."""
    import time

    from .util.naming import safe_name

    stamp = "" if out is not None else "-" + time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    parent = out if out is not None else Path("runs")
    seen: dict[str, int] = {}
    folders = []
    for name in names:
        base = safe_name(name) + stamp
        seen[base] = seen.get(base, 0) + 1
        folders.append(parent / (base if seen[base] == 1 else f"{base}-{seen[base]}"))
    return folders


def _compare(args: argparse.Namespace) -> int:
    from . import compare
    from .control.specs import split_specs
    from .util.naming import stamped_folder

    loaded = load(args.scenario, args.set, calibration=_calibration(args))
    controllers = split_specs(args.controllers)
    if not controllers:
        raise UsageError(f"--controllers {args.controllers!r}: expected at least one controller spec, e.g. closed,fixed:7V,hybrid")
    frequencies = None if args.frequencies is None else compare.parse_frequencies(args.frequencies) if args.frequencies else compare.FREQUENCIES_RAD_S
    out = args.out or stamped_folder(f"compare-{loaded.scenario.name}")
    from .util.output_paths import unwritable

    why = unwritable(out, folder=True)
    if why is not None:
        raise UsageError(f"--out {out}: expected a folder compare.csv, compare.json and compare.png can be written to: {why}")
    if frequencies == compare.FREQUENCIES_RAD_S:
        what = "the §7.3.1 1-inch sines"
    else:
        what = f"1-inch sines at {', '.join(f'{w:g}' for w in frequencies)} rad/s" if frequencies else loaded.scenario.name
    print(f"twin {__version__}: comparing {', '.join(controllers)} on {what} -> {out}", flush=True)
    results = compare.run(
        loaded,
        controllers,
        frequencies or False,
        args.workers,
        crossover_points=args.crossover_points,
        record=out / "runs" if args.record else None,
    )
    files = compare.write(results, out)
    if args.record:
        files.append(out / "runs")
    if frequencies:
        plot = out / "rms_vs_frequency.png"
        compare.plot_frequencies(results, plot)
        files.append(plot)
        print(compare.frequency_table(results))
    else:
        from .compare_bars import plot_metrics

        plot = out / "compare.png"
        if plot_metrics(
            [(v.label, r) for v, r in results],
            plot,
            f"{loaded.scenario.name}: {loaded.scenario.excitation.words()}, under {len(results)} controllers "
            f"(metrics after the {loaded.scenario.settle_time:g} s settle time)",
            stroke_m=None if loaded.is_network else loaded.scenario.rig.spring.stroke,
        ):
            files.append(plot)
        print(compare.table(results))
    print("wrote " + ", ".join(str(f) for f in files))
    return EXIT_OK


def _design_smc(args: argparse.Namespace) -> int:
    from .analysis.smc_report import smc_report

    if args.check_seconds < 0:
        raise UsageError(f"--check-seconds: expected 0 (no checks) or more, got {args.check_seconds:g}")
    return smc_report(args.out, voltage=args.voltage, velocity_bandwidth=args.velocity_bandwidth, check_seconds=args.check_seconds)


def _design_hinf(args: argparse.Namespace) -> int:
    from .design import design_hinf

    return design_hinf(args.out, rate=args.rate, gamma_tol=args.gamma_tol)


def _linearize(args: argparse.Namespace) -> int:
    """``twin linearize SCENARIO``: the model's files (:mod:`twin.analysis.linear_report`) and its modes on the console."""
    from .analysis.linear_report import modes_table, write
    from .analysis.linear_twin import linearize
    from .util.naming import stamped_folder

    model = linearize(
        args.scenario,
        voltage=args.voltage,
        inputs=args.inputs,
        outputs=args.outputs,
        pressure_amplitude=args.pressure_amplitude,
        stroke_amplitude=args.stroke_amplitude,
        scaled=args.scaled,
        overrides=args.set,
        calibration=calibration_of(args.calibration),
    )
    out = args.out or stamped_folder(f"linearize-{args.scenario.stem}")
    point = model.operating_point
    print(
        f"twin {__version__}: {point['scenario']} linearized with the valve at {point['voltage_v']:g} V (opening {point['opening']:.2f}, "
        f"conductance {point['conductance_kg_per_s_pa']:.4g} kg/(s Pa), {model.linearization['conductance']})"
    )
    print(f"  states {', '.join(model.state_labels)}; inputs {', '.join(model.input_labels)}; outputs {', '.join(model.output_labels)}")
    print(modes_table(model))
    paths = write(model, out)
    print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_OK


def _rig_show(args: argparse.Namespace) -> int:
    """``twin rig show RIG``: the element table, the trim and the schematic (:mod:`twin.rig_show`)."""
    from .rig_show import show

    try:
        sheet, folder = show(args.rig, args.out, args.set)
    except ScenarioError as err:
        print(f"twin: error: {err}", file=sys.stderr)
        return EXIT_INVALID
    print(sheet)
    print(f"wrote {folder / 'schematic.png'}, {folder / 'rig.json'} and {folder / 'rig.xml'} (its MJCF)")
    return EXIT_OK


def _view(args: argparse.Namespace) -> int:
    if args.web:
        from .files.record.web_view import serve_run

        return serve_run(args.run, args.port)
    from .files.record import view

    return view(args.run)


def _check_run(args: argparse.Namespace) -> int:
    """``twin check-run RUN``: what a run folder holds; exit 0 for a run that ended, 1 for an incomplete one."""
    from .files.check_run import check_run

    try:
        report = check_run(args.run)
    except (FileNotFoundError, ValueError) as err:
        print(f"twin: error: {err}", file=sys.stderr)
        return EXIT_INVALID
    print(f"{report.folder}: status {report.status}")
    for line in report.lines:
        print(f"  {line}")
    return EXIT_OK if report.complete else EXIT_FAILED


def _check(args: argparse.Namespace) -> int:
    """``twin check A.toml [B.toml ...]``: refuse what ``twin run`` would refuse before stepping (:func:`twin.api.check_runnable`)."""
    from .api import check_runnable
    from .rig_show import checked_description, looks_like_description
    from .util.errors import shown_path

    status = EXIT_OK
    for path in args.scenarios:
        try:
            if looks_like_description(path):
                print(f"{shown_path(path)}: ok ({checked_description(str(path.resolve()), args.set)})")
                continue
            loaded = load(path, args.set, calibration=_calibration(args))
            check_runnable(loaded)
            _warn(loaded.warnings)
        except ScenarioError as err:
            print(f"twin: error: {err}", file=sys.stderr)
            status = EXIT_INVALID
            continue
        s = loaded.scenario
        print(f"{shown_path(path)}: ok ({' '.join(s.name.split())}: {s.excitation.type}, {s.controller.type}, {s.duration:g} s)")
    return status


def _sweep(args: argparse.Namespace) -> int:
    from . import sweep
    from .sweep import best as sweep_best

    spec = sweep.load(args.sweep)
    spec.set = spec.set + list(args.set)
    run = sweep.run(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        fresh=args.fresh,
        calibration=_calibration(args),
        record=True if args.record else None,
        plot_timing=True if args.plot_timing else None,
        frf=True if args.frf else None,
        progress=_PROGRESS[args.progress],
        log=lambda line: print(line, flush=True),
    )
    for warning in run.warnings:
        print(f"twin: warning: {warning}", file=sys.stderr)
    counts = ", ".join(f"{n} {status}" for status, n in sorted(run.counts.items()))
    print(f"  {len(run.rows)} variants: {counts}; ran {run.executed}, reused {run.reused}, {run.wall_s:.1f} s -> {run.out}", flush=True)
    not_ok = [row for row in run.rows if row["status"] not in ("completed", "pending")]
    for row in not_ok[:20]:
        print(f"  variant {row['variant']} ({row['label']}): {row['status']}: {row['error']}", flush=True)
    if len(not_ok) > 20:
        print(f"  ... and {len(not_ok) - 20} more not completed (see {run.out / 'results.csv'})", flush=True)
    ranking = sweep_best.table(run.rows)
    if ranking:
        print(ranking, flush=True)
    if run.interrupted:
        print("twin: sweep interrupted; finished variants are kept, run it again to resume", file=sys.stderr)
    if run.spec.mode == "optimize":  # trials the twin refuses are part of a search: it failed only without a feasible trial
        return EXIT_FAILED if run.interrupted or not any(r.get("pareto") for r in run.rows) else EXIT_OK
    return EXIT_FAILED if run.interrupted or run.failed else EXIT_OK


def _live_address(text: str) -> str:
    """``--live ADDRESS`` checked (:func:`twin.files.record.live.parse_address`; a web viewer's ports are chosen when the run starts)."""
    if text == "serve":
        return text
    from .files.record.live import parse_address

    try:
        parse_address(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix(f"--live {text!r}: ") + " (put --live after the scenario files)") from None
    return text


class _Parser(argparse.ArgumentParser):
    """argparse, but usage errors exit with the invalid-input code in one line."""

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_INVALID, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    from .baseline.commands import add_run_options
    from .baseline.commands import add_subcommands as add_baseline_subcommands  # diff, baseline save/check
    from .files.record.live import DEFAULT_ADDRESS as LIVE_DEFAULT  # (Rerun itself loads only when a run streams)

    parser = _Parser(prog="twin", description="Digital twin of a semi-active pneumatic-suspension test rig.")
    parser.add_argument("--version", action="version", version=f"twin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run a scenario headless and write its run folder")
    run.add_argument("scenario", type=Path, nargs="+", help="scenario TOML file(s); several run one after the other, in one process")
    run.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run folder (default: runs/<scenario>-<controller>[-<hash of the --set items>]-<timestamp>); with several scenarios, "
        "the folder that holds one folder per scenario",
    )
    run.add_argument(
        "--name",
        default=None,
        metavar="NAME",
        type=_folder_name,
        help="the default run folder's name before its timestamp: runs/NAME-<timestamp> (with several scenarios, a prefix)",
    )
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key, e.g. --set rig.accumulator.volume='10 gal' (repeatable)",
    )
    run.add_argument(
        "--progress",
        choices=tuple(_PROGRESS),
        default="auto",
        help="progress bar on stderr for runs longer than a few seconds: auto = only on a terminal (default), on, off",
    )
    run.add_argument("--no-record", action="store_true", help="skip the Rerun recording (recording.rrd) and the MCAP log (log.mcap)")
    run.add_argument("--no-plots", action="store_true", help="skip the pictures of the run (summary.png, spectra.png)")
    run.add_argument(
        "--junit",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write a JUnit XML report: one test case per scenario, its expectations as assertions (for CI)",
    )
    run.add_argument(
        "--free-stroke",
        action="store_true",
        help="bump stops out of the way (--set physics.free_stroke=true): metrics.json's stroke_needed_m is the stroke the test needs; "
        "the pressure interlocks stay (lift them with --set rig.spring.max_pressure_gauge=... and rig.valve.max_pressure_gauge=...)",
    )
    run.add_argument(
        "--spawn", action="store_true", help="then open the saved Rerun recording in a viewer (needs a display; without one, says so and only saves)"
    )
    add_calibration(run)
    add_run_options(run)
    run.add_argument(
        "--realtime",
        action="store_true",
        help="pace an external controller to the wall clock (overrides the file's controller.realtime; other controllers refuse it)",
    )
    run.add_argument(
        "--live",
        nargs="?",
        const=LIVE_DEFAULT,
        default=None,
        type=_live_address,
        metavar="ADDRESS",
        help="stream the run to a Rerun viewer while it runs: ADDRESS HOST:PORT or rerun+http://HOST:PORT/proxy "
        f"(default {LIVE_DEFAULT}, a local `rerun`), or 'serve' for a web viewer on 127.0.0.1 (its URL printed); "
        "the saved recording is the same; metrics.json counts live_dropped. Put it after the scenario file(s)",
    )
    run.set_defaults(func=_run)

    compare = sub.add_parser("compare", help="run a scenario under several controllers and compare their metrics")
    compare.add_argument("scenario", type=Path, help="scenario TOML file (its rig, rates and excitation)")
    compare.add_argument(
        "--controllers",
        default="closed,fixed:7V,hybrid,skyhook",
        help="comma-separated specs TYPE[:VALUE|:key=value+key=value], e.g. closed,fixed:7V,hybrid:1,skyhook:continuous; a plugin: python:file.py:Class+key=value (a relative file from the current directory); another process: external:ADDRESS (default: %(default)s)",
    )
    compare.add_argument(
        "--frequencies",
        nargs="?",
        const="",
        default=None,
        metavar="LIST",
        help="run 1-inch sines instead and plot RMS Xs vs frequency (Fig. 7.23): the thesis §7.3.1 set 5,8.5,11,14.1,25,30 rad/s, "
        "or LIST, comma-separated, bare numbers in rad/s or with units ('5,11,2 Hz')",
    )
    compare.add_argument(
        "--crossover-points",
        type=point_count,
        default=3,
        metavar="N",
        help="with --frequencies: N more frequencies between the two where a controller's RMS Xs/Xd crosses 1, "
        "run for every controller in a second round (default %(default)s; 0: none)",
    )
    compare.add_argument("--record", action="store_true", help="keep each variant's run folder (and recordings) under OUT/runs/")
    compare.add_argument("--out", type=Path, default=None, help="folder for compare.csv/json and the plot (default: runs/compare-<name>-<timestamp>)")
    compare.add_argument("--workers", type=worker_count, default=None, help="parallel processes (default: the core count)")
    compare.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    add_calibration(compare)
    compare.set_defaults(func=_compare)

    design = sub.add_parser("design", help="controller design tools")
    design_sub = design.add_subparsers(dest="design_command", required=True)
    hinf = design_sub.add_parser("hinf", help="H-infinity design of thesis §5.1: gamma, order, closed-loop poles; controller JSON and Bode plots")
    hinf.add_argument("--out", type=Path, default=Path("runs/design-hinf"), help="output folder (default: runs/design-hinf)")
    hinf.add_argument("--rate", type=positive_float, default=1000.0, help="controller rate for the Tustin discretization [Hz] (default 1000)")
    hinf.add_argument("--gamma-tol", type=relative_tolerance, default=1e-3, help="relative tolerance of the gamma bisection, 0-0.5 (default 1e-3)")
    hinf.set_defaults(func=_design_hinf)
    smc = design_sub.add_parser(
        "smc",
        help="where the sliding-mode law stays stable (m, phi, sample rate) on the linearized twin, its margin, a few points on the nonlinear twin",
    )
    smc.add_argument("--out", type=Path, default=Path("runs/design-smc"), help="output folder (default: runs/design-smc)")
    smc.add_argument("--voltage", type=positive_float, default=6.0, help="valve voltage the twin is linearized at [V] (default 6)")
    smc.add_argument(
        "--velocity-bandwidth", type=positive_float, default=20.0, help="the controller's velocity filter [Hz] (default 20: the hybrid's)"
    )
    smc.add_argument("--check-seconds", type=float, default=10.0, help="seconds of the default scenario per nonlinear check (default 10; 0: none)")
    smc.set_defaults(func=_design_smc)

    lin = sub.add_parser(
        "linearize",
        help="the twin about its operating point as a state-space model: model.npz/.json, its modes and a Bode picture",
        description="Linearize the physical model at static equilibrium with the valve held at a voltage (docs/python-api.md#the-linear-model).",
    )
    lin.add_argument("scenario", type=Path, help="scenario file (its rig, calibration and, without --voltage, its fixed voltage)")
    lin.add_argument("--voltage", default=None, metavar="V", help="valve voltage held [V] (default: the scenario's fixed voltage; 0 for closed)")
    lin.add_argument(
        "--inputs", default="xd", metavar="NAMES", help="comma-separated: xd or vd (base displacement or velocity), valve_flow (default xd)"
    )
    lin.add_argument("--outputs", default="xs,xr,ps", metavar="NAMES", help="comma-separated: xs, vs, xr, as, ps, pr, dp (default xs,xr,ps)")
    lin.add_argument(
        "--pressure-amplitude", default=None, metavar="Q", help="valve path conductance as the describing function at this dP amplitude, e.g. '5 kPa'"
    )
    lin.add_argument("--stroke-amplitude", default=None, metavar="Q", help="dry friction as equivalent viscous damping at this stroke, e.g. '5 mm'")
    lin.add_argument("--scaled", action="store_true", help="states, inputs and outputs divided by nominal magnitudes (model.json: scaling)")
    lin.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. rig.accumulator.volume='4 gal' (repeatable)"
    )
    lin.add_argument("--out", type=Path, default=None, help="output folder (default: runs/linearize-<scenario>-<timestamp>)")
    add_calibration(lin)
    lin.set_defaults(func=_linearize)

    rig = sub.add_parser("rig", help="rig descriptions: their elements, trim and schematic")
    rig_sub = rig.add_subparsers(dest="rig_command", required=True)
    rig_show = rig_sub.add_parser("show", help="print a rig's elements with units and its trim; draw its schematic (PNG)")
    rig_show.add_argument(
        "rig",
        help="a shipped rig's name (twin/assets/rigs: wang2012, beam_two_springs, levelled_spring, four_post_body, ...) or a description file (.toml)",
    )
    rig_show.add_argument("--out", type=Path, default=None, help="folder for schematic.png, rig.json and rig.xml (default: runs/rig-<name>)")
    rig_show.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="change a key of the description (springs.front.volume0='1.2 L')"
    )
    rig_show.set_defaults(func=_rig_show)

    view = sub.add_parser("view", help="open a run's Rerun recording in the viewer, or print the command that opens it")
    view.add_argument("run", type=Path, help="run folder (or a .rrd file)")
    view.add_argument("--web", action="store_true", help="serve the recording to a browser (Rerun's web viewer, bound to 127.0.0.1) until Ctrl-C")
    view.add_argument("--port", type=int, default=None, metavar="N", help="with --web: the web viewer's port (default: a free one)")
    view.set_defaults(func=_view)

    check_run = sub.add_parser("check-run", help="say what a run folder holds (status incomplete: killed before its end)")
    check_run.add_argument("run", help="run folder")
    check_run.set_defaults(func=_check_run)

    check = sub.add_parser("check", help="validate scenario files without running them")
    check.add_argument("scenarios", type=Path, nargs="+")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override applied to every file")
    add_calibration(check)
    check.set_defaults(func=_check)

    swp = sub.add_parser("sweep", help="run a what-if sweep (SWEEP.toml): many variants in parallel, one results table")
    swp.add_argument("sweep", type=Path, help="sweep TOML file (a base scenario and the keys to vary)")
    swp.add_argument("--out", type=Path, default=None, help="output folder (default: sweeps/<name>; running again there resumes)")
    swp.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario key in every variant (after the sweep file's 'set'; repeatable)",
    )
    swp.add_argument("--workers", type=worker_count, default=None, metavar="N", help="local worker processes (default: the core count)")
    swp.add_argument("--scheduler", default=None, metavar="URL", help="run on a Dask cluster, e.g. tcp://HOST:8786 (needs the 'dask' extra)")
    swp.add_argument("--fresh", action="store_true", help="ignore cached results and run every variant")
    swp.add_argument("--record", action="store_true", help="write each variant's run folder (and recordings) under OUT/variants/")
    swp.add_argument(
        "--plot-timing",
        action="store_true",
        help="also plot the timing metrics in metrics_vs_*.png: wall time, real-time factor, simulated time, latencies (the sweep file's plot_timing)",
    )
    swp.add_argument(
        "--frf",
        action="store_true",
        help="also each variant's transmissibility Xs/Xd against frequency: OUT/frf.csv and OUT/plots/frf.png (the sweep file's frf)",
    )
    swp.add_argument("--progress", choices=tuple(_PROGRESS), default="auto", help="progress bar with ETA on stderr: auto (on a terminal), on, off")
    add_calibration(swp)
    swp.set_defaults(func=_sweep)

    from .analysis.commands import add_subcommands  # characterize, calibrate, validate

    add_subcommands(sub)
    from .measured.commands import add_subcommands as add_record_subcommands  # replay

    add_record_subcommands(sub)
    from .iterate.commands import add_subcommands as add_iterate_subcommands  # iterate

    add_iterate_subcommands(sub)
    add_baseline_subcommands(sub)
    return parser


def _error(err: Exception) -> int:
    """Say ``err`` in one line on stderr; its exit code: 1 for a file not written after the run, else 2 (nothing ran)."""
    from .util.errors import shown_path

    if isinstance(err, OSError):
        why = err.strerror or str(err)
        where = f"{err.filename}: " if err.filename else ""
        print(f"twin: error: {shown_path(where + why[:1].lower() + why[1:])}", file=sys.stderr)
        return EXIT_FAILED if isinstance(err, OutputError) else EXIT_INVALID
    print(f"twin: error: {shown_path(err)}", file=sys.stderr)
    return EXIT_INVALID


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        with stop_signals.raising():  # SIGTERM and SIGHUP as Ctrl-C (the run installs its own while stepping and writing)
            return args.func(args)
    except (ScenarioError, UsageError, RunFolderBusy, OSError) as err:
        return _error(err)
    except KeyboardInterrupt as err:
        # a stop signal while stepping is handled by the simulation (an ``interrupted`` or ``terminated``
        # event and a complete run folder); this is one during set-up or writing.
        signum = stop_signals.signal_of(err)
        print("twin: interrupted" if signum == signal.SIGINT else f"twin: terminated ({signal.Signals(signum).name})", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
