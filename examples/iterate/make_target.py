"""Write the synthetic iteration target examples/iterate/road_c_20ms.csv (twin.iterate.targets; docs/iterate.md).

    python examples/iterate/make_target.py [--duration 20] [--out examples/iterate]

20 s of an ISO 8608 class C road at 20 m/s (time frequencies 0.5-20 Hz, faded in over 1 s) as the base motion Xd,
and a quarter car's body displacement Xs and acceleration As on it (made by formulas, not measured: synthetic),
sampled at 200 Hz. road.map.toml beside it maps the three columns to xd, xs and as.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from twin.iterate.targets import quarter_car, road, write_csv

HERE = Path(__file__).resolve().parent
RATE = 200.0  # Hz


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0, help="seconds (default 20)")
    parser.add_argument("--out", type=Path, default=HERE, help="folder (default: examples/iterate)")
    args = parser.parse_args()
    t, xd = road(args.duration, RATE)
    xs, acc = quarter_car(t, xd)
    path = args.out / "road_c_20ms.csv"
    write_csv(
        path,
        t,
        {"Xd [mm]": xd * 1e3, "Xs [mm]": xs * 1e3, "As [m/s^2]": acc},
        {
            "synthetic": "true",
            "generator": "examples/iterate/make_target.py (twin.iterate.targets)",
            "road": "ISO 8608 class C, 20 m/s, 0.5-20 Hz, seed 1",
        },
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
