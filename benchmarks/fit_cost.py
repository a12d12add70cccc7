"""What replay and ``twin fit`` cost (issue 14): a 60 s record's replay, and a 3-parameter fit on three 30 s records.

    python benchmarks/fit_cost.py            # targets: replay <= 2 s wall, the fit <= 3 min on 2 cores
    python benchmarks/fit_cost.py --quick    # 10 s records for the fit

The records are synthetic (twin.measured.synth: the perturbed rig, sensor noise, CSV): a 60 s swept sine for the
replay; a swept sine, a step and a random road (the hybrid controller switching the valve) for the fit, which
estimates the three perturbed parameters from the calibrated set's values with 2 starts on 2 workers.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from twin.measured import load_map
from twin.measured.fit import fit
from twin.measured.replay import replay
from twin.measured.synth import make_records

COMMON = 'settle_time = "0 s"\nseed = 1\n[physics]\nrate = "2 kHz"\nmodel = "physical"\n'


def scenarios(duration: float) -> dict[str, str]:
    head = f'duration = "{duration} s"\n{COMMON}'
    return {
        "sweep": f'name = "sweep"\n{head}[excitation]\ntype = "swept_sine"\namplitude = "0.3 in"\nf_start = "0.5 Hz"\nf_stop = "6.5 Hz"\n'
        f'sweep_time = "{duration - 1} s"\nspacing = "log"\nramp_time = "1 s"\n[controller]\ntype = "fixed"\nvoltage = "6.5 V"\nrate = "1 kHz"\n',
        "step": f'name = "step"\n{head}[excitation]\ntype = "step"\namplitude = "0.5 in"\ntime = "0.5 s"\nrise_time = "20 ms"\n'
        '[controller]\ntype = "fixed"\nvoltage = "7 V"\nrate = "1 kHz"\n',
        "road": f'name = "road"\n{head}[excitation]\ntype = "sum_of_sines"\ntable = "7.3"\nrow = 1\nramp_time = "1 s"\n'
        '[controller]\ntype = "hybrid"\nmapping = 2\nrate = "1 kHz"\n',
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="10 s fit records instead of 30 s")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="twin-fit-cost-") as tmp:
        folder = Path(tmp)
        make_records(scenarios(60.0)["sweep"], folder / "long", name="sweep60", formats=("csv",))
        channel_map = load_map(folder / "long" / "synthetic.map.toml")
        replay(folder / "long" / "synthetic_sweep60.csv", channel_map)  # compiles the stepping loop once
        t0 = time.perf_counter()
        replay(folder / "long" / "synthetic_sweep60.csv", channel_map)
        print(f"replay of a 60 s record: {time.perf_counter() - t0:.2f} s wall (target <= 2 s)", flush=True)
        duration = 10.0 if args.quick else 30.0
        for name, text in scenarios(duration).items():
            make_records(text, folder / "fit", name=name, formats=("csv",))
        truth = json.loads((folder / "fit" / "synthetic_road.truth.json").read_text())["parameters"]
        t0 = time.perf_counter()
        result = fit(
            [folder / "fit" / f"synthetic_{n}.csv" for n in ("sweep", "step", "road")],
            load_map(folder / "fit" / "synthetic.map.toml"),
            ",".join(truth),
            n_starts=2,
            workers=args.workers,
        )
        wall = time.perf_counter() - t0
        evaluations = sum(s.evaluations for s in result.starts)
        print(
            f"3-parameter fit on three {duration:g} s records, 2 starts on {args.workers} workers: {wall:.0f} s wall, {evaluations} evaluations "
            f"(target <= 180 s)"
        )
        for p, v, se in zip(result.parameters, result.x, result.standard_errors):
            print(f"  {p.key:<34} {v:12.6g} +- {se:9.3g} (truth {truth[p.key]:.6g}, {100 * (v / truth[p.key] - 1):+.2f} %)")


if __name__ == "__main__":
    main()
