"""Step rate of described network rigs against a bare MuJoCo loop of each one's generated MJCF, measured in one run.

For each shipped rig: ``mj_step`` alone on its generated model (from Python, the springs' actuators at their trim
forces, as ``benchmarks/step_rate.py`` does for the thesis rig), and a :class:`twin.run.network.NetworkRun` of the
same model (every spring, valve, post and chamber compiled; channels recorded at 1 kHz) with its valves closed
and at 6 V. Prints steps per second, the ratio to the bare loop, the cost over it per physics step and per spring
circuit, and the real-time factor (issue 25's targets: each circuit at most ~1 us per step; ``four_post_body`` at
least 40x real time without recording). Then, with ``--whole``, the wall time of ``twin run`` (pictures, no
recordings) of ``scenarios/rigs/four_post_body_road.toml`` over 60 s beside the default scenario's 60 s run
(target: at most twice), each the median of ``--repeats`` fresh processes. And the four-post road run under
decentralized hybrid and skyhook laws and the modal skyhook (a Python law at every control sample): its real-time
factor (issue 26's target: four hybrid laws at 1 kHz at least 2x real time).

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
from twin.rig.description.gas import COMMANDED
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


def controlled_rate(law: str, seconds: float) -> float:
    """The real-time factor of the four-post road scenario under the compare spec ``law`` (stepping only: ``realtime_factor``)."""
    from twin import run_scenario
    from twin.compare import parse_controller

    table = parse_controller(law)
    run = run_scenario(ROOT / "scenarios" / "rigs" / "four_post_body_road.toml", overrides=[f"duration={seconds!r}", f"controller={_inline(table)}"])
    return float(run.metrics["realtime_factor"])


def _inline(table: dict) -> str:
    """A controller table as a TOML inline table for ``--set``."""
    items = ", ".join(f"{k} = {_inline(v) if isinstance(v, dict) else repr(v)}" for k, v in table.items())
    return "{" + items + "}"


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
            commanded = [n for n, v in described.description.valves.items() if v.kind in COMMANDED]  # a check or levelling valve opens by itself
            run = NetworkRun(described, rate=RATE, voltages=dict.fromkeys(commanded, volts))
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
    for law in ("decentralized:hybrid", "decentralized:skyhook", "modal_skyhook"):  # a Python law at every sample (issue 26: 4 hybrids >= 2x)
        rates = [controlled_rate(law, args.seconds) for _ in range(args.repeats)]
        print(f"four_post_body_road under {law:<22} {max(rates):5.1f}x real time (the laws at 1 kHz, the whole network at 2 kHz, in memory)")
    if args.whole:
        default = whole_run(ROOT / "scenarios" / "default.toml", args.repeats)
        body = whole_run(ROOT / "scenarios" / "rigs" / "four_post_body_road.toml", args.repeats)
        print(
            f"twin run, 60 s, pictures, no recordings: default {default:.2f} s, four_post_body_road {body:.2f} s, ratio {body / default:.2f} (target <= 2)"
        )


if __name__ == "__main__":
    main()
