"""Step rate of described network rigs against a bare MuJoCo loop of each one's generated MJCF, measured in one run.

For each shipped rig: ``mj_step`` alone on its generated model (from Python, the springs' actuators at their trim
forces, as ``benchmarks/step_rate.py`` does for the thesis rig), and a :class:`twin.run.network.NetworkRun` of the
same model (every spring, valve, post and chamber compiled; channels recorded at 1 kHz) with its valves closed
and at 6 V. Prints steps per second, the ratio to the bare loop, the cost over it per physics step and per spring
circuit, and the real-time factor (issue 25's targets: each circuit at most ~1 us per step; ``four_post_body`` at
least 40x real time without recording). Then, with ``--whole``, the wall time of ``twin run`` (pictures, no
recordings) of ``scenarios/rigs/four_post_body_road.toml`` over 60 s beside the default scenario's 60 s run
(target: at most twice), each the median of ``--repeats`` fresh processes.

    python benchmarks/network_rate.py [--seconds 20] [--repeats 3] [--whole]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np

from twin.rig.description import load_description, shipped_rigs
from twin.run.network import NetworkRun

ROOT = Path(__file__).resolve().parent.parent
RATE = 2000.0


def bare_rate(run: NetworkRun, steps: int) -> float:
    rig = run.rig
    rig.reset()
    m, d = rig.model, rig.data
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(steps):
        step(m, d)
    return steps / (time.perf_counter() - t0)


def network_rate(run: NetworkRun, steps: int) -> float:
    t = np.arange(steps + 1) / RATE
    posts = len(run.described.description.posts)
    base = np.array([0.005 * np.sin(2 * np.pi * 1.5 * t - 0.4 * p) for p in range(posts)])
    t0 = time.perf_counter()
    run.run(base)
    return steps / (time.perf_counter() - t0)


def whole_run(scenario: Path, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            subprocess.run(
                [sys.executable, "-m", "twin", "run", str(scenario), "--set", "duration='60 s'", "--no-record", "--out", out, "--progress", "off"],
                check=True,
                capture_output=True,
                cwd=ROOT,
            )
            times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement (default 20)")
    parser.add_argument("--repeats", type=int, default=3, help="best (rates) or median (whole runs) of this many (default 3)")
    parser.add_argument("--whole", action="store_true", help="also time the whole four_post_body run against the default run")
    args = parser.parse_args()
    steps = int(args.seconds * RATE)
    print(f"physics rate {RATE:g} Hz, {steps} steps, best of {args.repeats}")
    for name in shipped_rigs():
        described = load_description(name)
        springs = len(described.description.springs)
        for volts in (0.0, 6.0):
            run = NetworkRun(described, rate=RATE, voltages=dict.fromkeys(described.description.valves, volts))
            network_rate(run, 100)  # load the compiled loop
            bare, twin_rate = 0.0, 0.0
            for _ in range(args.repeats):  # interleaved: machine load affects both alike
                bare = max(bare, bare_rate(run, steps))
                twin_rate = max(twin_rate, network_rate(run, steps))
            over = 1e6 / twin_rate - 1e6 / bare
            print(
                f"{name:<18} valves {volts:3.0f} V: bare mj_step {1e6 / bare:5.2f} us/step, network {1e6 / twin_rate:5.2f} us/step, "
                f"ratio {twin_rate / bare:.3f}, +{over:.2f} us/step ({over / springs:.2f} per spring circuit), {twin_rate / RATE:.0f}x real time"
            )
    if args.whole:
        default = whole_run(ROOT / "scenarios" / "default.toml", args.repeats)
        body = whole_run(ROOT / "scenarios" / "rigs" / "four_post_body_road.toml", args.repeats)
        print(
            f"twin run, 60 s, pictures, no recordings: default {default:.2f} s, four_post_body_road {body:.2f} s, ratio {body / default:.2f} (target <= 2)"
        )


if __name__ == "__main__":
    main()
