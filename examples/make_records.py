"""Write synthetic "measured" records from the twin itself (twin.measured.synth), in every format twin reads.

    python examples/make_records.py                       # the shipped set: examples/records/
    python examples/make_records.py --scenario S.toml --name mine --set duration='30 s' --out /tmp/records

The twin runs the scenario with a perturbed rig (a 4 gal accumulator, valve discharge coefficient x1.3, bag
damping x0.7: twin.measured.synth.PERTURBATION), and its channels are "measured" as a rig logger would: transducer
volts with sensitivities and offsets, gauge pressures, inches, sensor noise, 500 Hz (pressures 250 Hz where the
format keeps several time bases), the logger started 0.25 s before the excitation. Every file is named
synthetic_* and says synthetic: true in its metadata; synthetic_<name>.truth.json holds the true parameters and
synthetic.map.toml the channel map that reads them (docs/records.md).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.measured.synth import FORMATS, make_records

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = [
    # (name, scenario, overrides, formats): a 20 s swept sine in every format, a closed-valve step in CSV
    ("sweep", ROOT / "scenarios/thesis/swept_sine_0.3in_6.5v.toml", ["duration='20 s'", "excitation.sweep_time='18 s'"], FORMATS),
    ("step", ROOT / "scenarios/thesis/step_0.5in_closed.toml", [], ("csv",)),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "examples" / "records", help="folder to write (default: examples/records)")
    parser.add_argument("--scenario", type=Path, default=None, help="a scenario to record instead of the shipped set")
    parser.add_argument("--name", default=None, help="the records' name (default: the scenario's)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="scenario override (repeatable)")
    parser.add_argument("--formats", default=",".join(FORMATS), help=f"comma-separated, some of {','.join(FORMATS)}")
    parser.add_argument("--seed", type=int, default=1, help="sensor-noise seed")
    args = parser.parse_args()
    jobs = SHIPPED if args.scenario is None else [(args.name, args.scenario, args.set, tuple(args.formats.split(",")))]
    for name, scenario, overrides, formats in jobs:
        for path in make_records(scenario, args.out, name=name, overrides=overrides, formats=formats, seed=args.seed):
            print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
