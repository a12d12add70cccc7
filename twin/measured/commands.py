"""The record subcommands of ``twin``: ``replay``, ``fit``. Registered on the main parser by :func:`add_subcommands` (from :mod:`twin.cli`)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from ..util.arguments import add_calibration, calibration_of, worker_count
from .formats import suffixes_text

_PROGRESS = {"auto": None, "on": True, "off": False}


def add_subcommands(sub) -> None:
    rp = sub.add_parser(
        "replay",
        help="replay a measured record on the twin (its base motion and valve voltage) and score the twin against it",
        description="Drive the twin with a record's measured achieved base motion and (open loop, the default) its valve voltage; "
        "write a run folder with replay.json (NRMSE, max error, correlation, RMS ratio, ISO/TS 18571 rating per channel), measured.csv and replay.png.",
    )
    rp.add_argument("record", type=Path, help=f"the record: {suffixes_text()} (docs/records.md)")
    rp.add_argument("--map", type=Path, required=True, metavar="MAP.toml", help="channel map: which recorded channel is which twin quantity")
    rp.add_argument(
        "--scenario", type=Path, default=None, help="scenario for the rig, model and rates (default: the default rig, physical model, 1 kHz control)"
    )
    rp.add_argument("--controller", action="store_true", help="run the scenario's controller instead of the measured valve voltage (closed loop)")
    rp.add_argument("--out", type=Path, default=None, help="run folder (default: runs/replay-<record>-<timestamp>)")
    rp.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. rig.accumulator.volume='4 gal' (repeatable)"
    )
    rp.add_argument(
        "--record",
        dest="recordings",
        action="store_true",
        help="also write the run's Rerun recording and MCAP log, and replay.rrd / replay.mcap (twin and measured side by side)",
    )
    rp.add_argument(
        "--align",
        action="store_true",
        help="shift each response channel by the lag found against the twin (cross-correlation) and replay again",
    )
    rp.add_argument(
        "--drive-passes",
        type=_passes,
        default=None,
        metavar="N",
        help="passes of drive iteration that make the twin's base follow the measured one (default 1; 0: the measured motion is the command)",
    )
    rp.add_argument("--progress", choices=tuple(_PROGRESS), default="auto", help="progress bar on stderr: auto (on a terminal), on, off")
    add_calibration(rp)
    rp.set_defaults(func=_replay)

    records = sub.add_parser("records", help="what a record file holds; a starter channel map for it")
    records_sub = records.add_subparsers(dest="records_command", required=True)
    show = records_sub.add_parser(
        "show", help="list a record's channels: units, rates, lengths, time spans, ranges, and what the file says about itself"
    )
    show.add_argument("record", type=Path, help=f"the record: {suffixes_text()}")
    show.add_argument("--time", default=None, help="a CSV/Parquet table's time column, when its name is not time, t, ...")
    show.set_defaults(func=_records_show)
    starter = records_sub.add_parser("map", help="write a starter channel map for a record: each channel's likely quantity, to check")
    starter.add_argument("record", type=Path, help=f"the record: {suffixes_text()}")
    starter.add_argument("--time", default=None, help="a CSV/Parquet table's time column, when its name is not time, t, ...")
    starter.add_argument("--out", type=Path, default=None, help="the map file to write (default: print it)")
    starter.set_defaults(func=_records_map)

    ft = sub.add_parser(
        "fit",
        help="estimate rig parameters from measured records (output error, several starts), with standard errors",
        description="Estimate rig.* parameters from one or several records jointly (scipy least_squares on the time-domain output error of "
        "--channels, each replay through twin replay's path); report standard errors, correlations and what the records cannot identify; "
        "write a parameter file for --calibration FILE (docs/records.md 'Fitting parameters').",
    )
    ft.add_argument("records", type=Path, nargs="+", metavar="RECORD", help=f"records ({suffixes_text()}), all read with --map")
    ft.add_argument("--map", type=Path, required=True, metavar="MAP.toml", help="channel map: which recorded channel is which twin quantity")
    ft.add_argument(
        "--params",
        required=True,
        metavar="KEY[=LOW:HIGH],...",
        help="rig parameters to estimate, e.g. rig.valve.discharge_coefficient,rig.accumulator.volume='2 gal:8 gal' "
        "(default bounds: the current value /3 to x3), and channel offsets of the map, e.g. map.xs.offset",
    )
    ft.add_argument("--channels", default=None, metavar="Q,...", help="quantities whose output error is fitted (default xs,ps; also pr, xr, as)")
    ft.add_argument("--scenario", type=Path, default=None, help="scenario for the rig, model and rates (default: as twin replay)")
    ft.add_argument("--controller", action="store_true", help="replay with the scenario's controller instead of the measured valve voltage")
    ft.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key (repeatable)")
    ft.add_argument("--starts", type=worker_count, default=1, metavar="N", help="optimizer starts: the current values, then seeded draws (default 1)")
    ft.add_argument("--seed", type=int, default=1, help="seed of the start draws (default 1)")
    ft.add_argument("--max-evaluations", type=worker_count, default=60, metavar="N", help="residual evaluations per start, at most (default 60)")
    ft.add_argument("--workers", type=worker_count, default=None, metavar="N", help="parallel processes for the starts (default: the core count)")
    ft.add_argument("--out", type=Path, default=None, help="folder for parameters.toml and fit.json (default: fits/fit-<record>-<timestamp>)")
    ft.add_argument("--progress", choices=tuple(_PROGRESS), default="auto", help="progress bar on stderr: auto (on a terminal), on, off")
    add_calibration(ft)
    ft.set_defaults(func=_fit)


def _records_show(args: argparse.Namespace) -> int:
    from . import read_record
    from .inventory import inventory

    print("\n".join(inventory(read_record(args.record, args.time))))
    return 0


def _records_map(args: argparse.Namespace) -> int:
    from ..util.atomic import write_text
    from . import read_record
    from .inventory import starter_map

    text = starter_map(read_record(args.record, args.time))
    if args.out is None:
        print(text, end="")
    else:
        write_text(args.out, text)
        print(f"wrote {args.out}: check every guess before you use it (twin replay {args.record} --map {args.out})")
    return 0


def _replay(args: argparse.Namespace) -> int:
    from ..util.naming import stamped_folder
    from ..version import __version__
    from . import load_map
    from .overlay import MCAP_NAME, RRD_NAME
    from .replay import DRIVE_PASSES, replay

    calibration = calibration_of(args.calibration)
    channel_map = load_map(args.map, _quantities(args.scenario, args.set, calibration))
    out = args.out or stamped_folder(f"replay-{args.record.stem}")
    mode = "closed loop" if args.controller else "open loop"
    print(f"twin {__version__}: replaying {args.record} ({mode}) -> {out}", flush=True)
    result = replay(
        args.record,
        channel_map,
        scenario=args.scenario,
        overrides=args.set,
        out=out,
        controller=args.controller,
        calibration=calibration,
        record=args.recordings,
        progress=_PROGRESS[args.progress],
        align=args.align,
        drive_passes=DRIVE_PASSES if args.drive_passes is None else args.drive_passes,
    )
    if result.measured.source.get("synthetic"):
        print("  (a synthetic record: made by the twin, not measured)")
    print("  " + tracking_line(result.document["drive"]))
    aligned = result.document.get("aligned_s", {})
    if aligned:
        print("  aligned (added to each channel's time_shift): " + ", ".join(f"{q} {shift * 1e3:+.1f} ms" for q, shift in aligned.items()))
    print(score_table(result.scores))
    for warning in result.document.get("warnings", []):
        print(f"twin: warning: {warning}", file=sys.stderr)
    frf = result.document["frf"]
    for where, errors in [("", frf)] if "bins" in frf else [(f" ({spring})", e) for spring, e in frf.items()]:
        if errors.get("bins"):
            print(
                f"  Xs/Xd{where} over {errors['band_hz'][0]:g}-{errors['band_hz'][1]:g} Hz (coherence >= 0.9): magnitude error "
                f"{errors['magnitude_rms_db']:.2f} dB RMS ({errors['magnitude_max_db']:.2f} max), phase error {errors['phase_rms_deg']:.1f} deg RMS "
                f"({errors['phase_max_deg']:.1f} max)"
            )
    print(f"wrote {out / 'replay.json'}, {out / 'replay.png'}, {out / 'measured.csv'}", flush=True)
    if args.recordings:
        print(f"wrote {out / RRD_NAME} and {out / MCAP_NAME}: twin and measured series side by side (open with: rerun {out / RRD_NAME})", flush=True)
    if result.run.status != "completed":
        print(f"twin: replay stopped early: {result.run.status}; outputs written to {out}", file=sys.stderr)
        return 1
    return 0


def tracking_line(drive: dict) -> str:
    """How well the twin's base followed the record: the RMS tracking error of the first and the last play, in µm."""
    parts = []
    for name, errors in drive["tracking_rms_m"].items():
        steps = " -> ".join(f"{1e6 * e:.3g}" for e in (errors if len(errors) <= 2 else (errors[0], errors[-1])))
        parts.append(f"{name.removesuffix('_m')} {steps} µm")
    passes = drive["passes"]
    how = f"after {passes} pass{'es' if passes != 1 else ''} of drive iteration" if passes else "the measured motion as the command"
    return f"base tracking (RMS of measured, low-passed, minus achieved; {how}): " + ", ".join(parts)


def _passes(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number of passes, 0 or more; got {text!r}")
    return value


def score_table(scores: dict[str, dict]) -> str:
    """The replay's scores as the console prints them: one row per channel, the max error in its SI unit, "-" where a
    score is undefined (a constant channel has no NRMSE or correlation)."""
    import math

    from ..rig.channels import unit_of

    def cell(value: float | None, spec: str, width: int) -> str:
        return f"{value:{spec}}" if isinstance(value, (int, float)) and math.isfinite(value) else f"{'-':>{width}}"

    width = max([16, *(len(name) for name in scores)])
    head = f"  {'channel':<{width}} {'NRMSE':>8} {'RMS error':>15} {'max error':>15} {'bias':>15} {'R²':>8} {'corr.':>8} {'lag':>9}  ISO 18571"
    lines = [head]
    for name, s in scores.items():
        unit = unit_of(name)
        iso = f"{s['iso18571']['overall']:.3f} {s['iso18571']['grade']}" if s.get("iso18571") else ("constant" if s.get("constant") else "-")
        nrmse = f"{100 * s['nrmse']:7.2f}%" if s.get("nrmse") is not None and math.isfinite(s["nrmse"]) else f"{'-':>8}"
        lag = f"{s['lag_s'] * 1e3:+.1f} ms" if s.get("lag_s") is not None else "-"
        rms, most, bias = (f"{s[key]:{spec}} {unit}".strip() for key, spec in (("rms_error", ".4g"), ("max_error", ".4g"), ("bias", "+.3g")))
        lines.append(
            f"  {name:<{width}} {nrmse} {rms:>15} {most:>15} {bias:>15} {cell(s.get('r2'), '8.4f', 8)} {cell(s.get('correlation'), '8.4f', 8)} "
            f"{lag:>9}  {iso}"
        )
    return "\n".join(lines)


def _quantities(scenario, overrides, calibration) -> dict[str, tuple[str, str, str]]:
    """The quantities a channel map may name for the scenario's rig (:mod:`twin.measured.rig_quantities`)."""
    from ..api import load_scenario
    from .replay import DEFAULT_SCENARIO
    from .rig_quantities import quantities_of

    return quantities_of(load_scenario(DEFAULT_SCENARIO if scenario is None else scenario, overrides, calibration=calibration))


PARAMETERS_NAME = "parameters.toml"
REPORT_NAME = "fit.json"


def _fit(args: argparse.Namespace) -> int:
    import json
    import shlex

    from ..util.atomic import write_bytes
    from ..util.json_values import json_safe
    from ..util.naming import stamped_folder
    from ..version import __version__
    from . import load_map
    from .fit import fit, map_offsets, set_items, write_parameters
    from .fit import report as fit_report

    calibration = calibration_of(args.calibration)
    channel_map = load_map(args.map, _quantities(args.scenario, args.set, calibration))
    out = args.out or stamped_folder(f"fit-{args.records[0].stem}", "fits")
    print(f"twin {__version__}: fitting {args.params} to {len(args.records)} record(s), {args.starts} start(s) -> {out}", flush=True)
    t0 = time.perf_counter()
    result = fit(
        args.records,
        channel_map,
        args.params,
        scenario=args.scenario,
        overrides=args.set,
        channels=args.channels,
        calibration=calibration,
        controller=args.controller,
        n_starts=args.starts,
        seed=args.seed,
        workers=args.workers,
        progress=_PROGRESS[args.progress],
        max_evaluations=args.max_evaluations,
    )
    if any(r.get("synthetic") for r in result.records):
        print("  (synthetic records: made by the twin, not measured)")
    unc = result.uncertainty
    print(f"  {'parameter':<34} {'estimate':>12} {'std. error':>11} {'start':>12}  unit")
    for p, v, se in zip(result.parameters, result.x, unc.standard_errors):
        shown = p.in_given_unit(v)
        in_unit = f"  ({shown[0]:.6g} +- {se * shown[0] / v if v else math.nan:.3g} {shown[1]})" if shown is not None else ""
        print(f"  {p.key:<34} {v:12.6g} {se:11.3g} {p.start:12.6g}  {p.unit}{in_unit}")
    if len(result.parameters) > 1:
        print(
            "  correlation: "
            + "; ".join(
                f"{a.key.rsplit('.', 1)[1]}/{b.key.rsplit('.', 1)[1]} {unc.correlation[i, j]:+.3f}"
                for i, a in enumerate(result.parameters)
                for j, b in enumerate(result.parameters)
                if j > i
            )
        )
    print(
        f"  cost {2 * result.cost:.6g} (sum of squared normalized residuals), condition number {unc.condition_number:.3g}, collinearity index {unc.collinearity_index:.3g}, "
        f"{sum(s.evaluations for s in result.starts)} evaluations in {time.perf_counter() - t0:.0f} s"
    )
    for finding in unc.findings:
        print(f"  NOT IDENTIFIED: {finding}")
    if unc.identifiable:
        print("  identifiable: every parameter is determined by these records (no correlation above 0.95, collinearity index <= 15)")
    passed = [*(["--scenario", args.scenario] if args.scenario else []), *(a for item in args.set for a in ("--set", item))]
    command = "twin fit " + shlex.join(str(a) for a in [*args.records, "--map", args.map, *passed, "--params", args.params])
    write_parameters(out / PARAMETERS_NAME, result, command)
    write_bytes(out / REPORT_NAME, (json.dumps(json_safe(fit_report(result)), indent=2) + "\n").encode())
    for line in map_offsets(result):
        print(f"  the record's zero, found: write into {args.map}: {line}")
    if result.network:
        use = "give the values to a run as " + " ".join(f"--set {shlex.quote(item)}" for item in set_items(result))
    else:
        use = f"use it with --calibration {out / PARAMETERS_NAME}"
    print(f"wrote {out / PARAMETERS_NAME} ({use}) and {out / REPORT_NAME}", flush=True)
    return 0
