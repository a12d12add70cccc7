"""Cost of a drive iteration: a 60 s ISO 8608 class C road (20 m/s, 0.5-20 Hz) as the base-motion target, the
identification and 8 playbacks (tolerance 0, so all 8 run), on the default iterate scenario (2 kHz physics).
Target (issue 15): at most 2 minutes.

    python benchmarks/iterate_cost.py [--seconds 60] [--iterations 8]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from twin.iterate import Settings, iterate
from twin.iterate.targets import road, write_csv
from twin.measured import load_map


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="target length [s] (default 60)")
    parser.add_argument("--iterations", type=int, default=8, help="playbacks (default 8)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        t, xd = road(args.seconds, 200.0)
        write_csv(folder / "road.csv", t, {"Xd [mm]": xd * 1e3}, {"synthetic": "true"})
        (folder / "road.map.toml").write_text('[channels.xd]\nchannel = "Xd"\n')
        start = time.perf_counter()
        result = iterate(
            folder / "road.csv",
            load_map(folder / "road.map.toml"),
            "xd",
            settings=Settings(tolerance=0.0, iterations=args.iterations),
            out=folder / "out",
        )
        wall = time.perf_counter() - start
    errors = ", ".join(f"{100 * h['error']:.3g}" for h in result.history)
    print(f"drive iteration of a {args.seconds:g} s target, identification + {len(result.history)} playbacks: {wall:.1f} s (target <= 120 s)")
    print(f"  RMS error per iteration [%]: {errors}")


if __name__ == "__main__":
    main()
