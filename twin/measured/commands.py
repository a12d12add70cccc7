"""The record subcommands of ``twin``: ``replay``. Registered on the main parser by :func:`add_subcommands` (from :mod:`twin.cli`)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

_PROGRESS = {"auto": None, "on": True, "off": False}


def add_subcommands(sub) -> None:
    rp = sub.add_parser(
        "replay",
        help="replay a measured record on the twin (its base motion and valve voltage) and score the twin against it",
        description="Drive the twin with a record's measured achieved base motion and (open loop, the default) its valve voltage; "
        "write a run folder with replay.json (NRMSE, max error, correlation, RMS ratio per channel), measured.csv and replay.png.",
    )
    rp.add_argument("record", type=Path, help="the record: .csv, .parquet, .mf4, .tdms, .rsp/.drv/.tim (docs/records.md)")
    rp.add_argument("--map", type=Path, required=True, metavar="MAP.toml", help="channel map: which recorded channel is which twin quantity")
    rp.add_argument(
        "--scenario", type=Path, default=None, help="scenario for the rig, model and rates (default: the default rig, physical model, 1 kHz control)"
    )
    rp.add_argument("--controller", action="store_true", help="run the scenario's controller instead of the measured valve voltage (closed loop)")
    rp.add_argument("--out", type=Path, default=None, help="run folder (default: runs/replay-<record>-<timestamp>)")
    rp.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="override a scenario key, e.g. rig.accumulator.volume='4 gal' (repeatable)"
    )
    rp.add_argument("--record", dest="recordings", action="store_true", help="also write the run's Rerun recording and MCAP log")
    rp.add_argument("--progress", choices=tuple(_PROGRESS), default="auto", help="progress bar on stderr: auto (on a terminal), on, off")
    rp.add_argument(
        "--calibration",
        choices=("default", "on", "off"),
        default="default",
        help="rig parameter set: on = calibrated, off = built-in, default = as configured",
    )
    rp.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    from ..environment import calibration_override
    from ..output import safe_name
    from ..version import __version__
    from . import load_map
    from .replay import replay

    calibration = {"on": True, "off": False}.get(args.calibration, calibration_override())
    channel_map = load_map(args.map)
    out = args.out or Path("runs") / f"replay-{safe_name(args.record.stem)}-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}"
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
    )
    if result.measured.source.get("synthetic"):
        print("  (a synthetic record: made by the twin, not measured)")
    print(f"  {'channel':<16} {'NRMSE':>8} {'max error':>12} {'corr.':>8} {'RMS ratio':>9}")
    for name, s in result.scores.items():
        print(f"  {name:<16} {100 * s['nrmse']:7.2f}% {s['max_error']:12.4g} {s['correlation']:8.4f} {s['rms_ratio']:9.4f}")
    print(f"wrote {out / 'replay.json'}, {out / 'replay.png'}, {out / 'measured.csv'}", flush=True)
    if result.run.status != "completed":
        print(f"twin: replay stopped early: {result.run.status}; outputs written to {out}", file=sys.stderr)
        return 1
    return 0
