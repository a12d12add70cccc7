"""Command-line interface: ``twin run``, ``twin check``.

Exit codes: 0 every expectation holds, 1 an expectation failed or the run
stopped on an interlock or Ctrl-C, 2 invalid input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import __version__
from .scenario import ScenarioError, load

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


def _run(args: argparse.Namespace) -> int:
    from . import metrics as metrics_mod
    from .output import metrics_document, run_folder, summary_table, write_run
    from .sim import Simulation

    loaded = load(args.scenario, args.set)
    sim = Simulation(loaded)
    folder = run_folder(loaded, args.out)
    s = loaded.scenario
    print(f"twin {__version__}: {s.name} ({s.duration:g} s, {s.physics.model} model, {s.controller.type} controller, {s.physics.rate:g} Hz physics) -> {folder}")
    result = sim.run(progress=None)
    metrics = metrics_mod.compute(result)
    verdicts = metrics_mod.judge(metrics, s.expect)
    document = metrics_document(loaded, result, metrics, verdicts)
    write_run(folder, loaded, result, document)
    print(summary_table(document))
    return EXIT_OK if document["passed"] else EXIT_FAILED


def _check(args: argparse.Namespace) -> int:
    for path in args.scenarios:
        loaded = load(path, args.set)
        print(f"{path}: ok ({loaded.scenario.name}: {loaded.scenario.excitation.type}, {loaded.scenario.controller.type}, {loaded.scenario.duration:g} s)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="twin", description="Digital twin of a semi-active pneumatic-suspension test rig.")
    parser.add_argument("--version", action="version", version=f"twin {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a scenario headless and write its run folder")
    run.add_argument("scenario", type=Path, help="scenario TOML file")
    run.add_argument("--out", type=Path, default=None, help="run folder (default: runs/<name>-<timestamp>)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. --set rig.accumulator.volume='10 gal' (repeatable)")
    run.set_defaults(func=_run)

    check = sub.add_parser("check", help="validate scenario files without running them")
    check.add_argument("scenarios", type=Path, nargs="+")
    check.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    check.set_defaults(func=_check)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as err:
        print(f"twin: error: {err}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        print("twin: interrupted", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
