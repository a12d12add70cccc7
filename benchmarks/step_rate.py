"""Step rate of the twin against a bare MuJoCo loop of the same MJCF, measured in one run.

Baseline: ``mj_step`` on ``assets/rig.xml`` with the air-spring actuator held
at the constant static force and the shaker at zero velocity demand.
Twin: the default scenario's loop (physical model, valve, shaker loop,
sensors, fixed-voltage controller at 1 kHz, channel recording at the control
rate; no Rerun/MCAP recording). Prints both rates and their ratio (target >= 0.5).

    python benchmarks/step_rate.py [--seconds 20] [--model physical] [--voltage 6.5]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from twin.rig import Rig
from twin.scenario import load
from twin.sim import Simulation

ROOT = Path(__file__).resolve().parent.parent


def bare_rate(rig: Rig, steps: int) -> float:
    m, d = rig.model, rig.data
    rig.reset()
    d.ctrl[rig.act_spring] = rig.static_spring_force
    step = mujoco.mj_step
    t0 = time.perf_counter()
    for _ in range(steps):
        step(m, d)
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per measurement")
    ap.add_argument("--model", default="physical")
    ap.add_argument("--voltage", type=float, default=6.5)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    loaded = load(ROOT / "scenarios" / "default.toml", [f"duration={args.seconds}", f"physics.model='{args.model}'", f"controller.voltage={args.voltage}"])
    sim = Simulation(loaded)
    steps = sim.n_steps
    bare, twin = [], []
    for _ in range(args.repeats):  # interleave so machine load affects both alike
        bare.append(bare_rate(sim.rig, steps))
        result = sim.run(progress=False)
        twin.append(steps / result.wall_time_s)
    b, t = max(bare), max(twin)
    print(f"physics rate {loaded.scenario.physics.rate:g} Hz, {steps} steps, best of {args.repeats}")
    print(f"bare mj_step loop : {b:12,.0f} steps/s  ({1e6 / b:.2f} us/step)")
    print(f"twin ({args.model:>8})   : {t:12,.0f} steps/s  ({1e6 / t:.2f} us/step)")
    print(f"ratio twin/bare   : {t / b:.3f}  (target >= 0.5)")


if __name__ == "__main__":
    main()
