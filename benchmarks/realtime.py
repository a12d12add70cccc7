"""A real-time run on this machine: the default scenario at 1 kHz for 30 s, paced to the wall clock, against an
external controller answering at once in another process (``python -m twin.client fixed:6.5``).

Prints the deadline misses (count and share of the samples; target <= 0.1 %; those the twin caused itself by
falling a period behind, e.g. not being scheduled on a busy machine, counted apart), how late the twin's requests left
after their due times (p50, p99, max: the twin's own jitter), and the controller's round trip (p50, p99), as the
twin measured them (:meth:`twin.control.external.ExternalController.timing` and its per-sample arrays). Prints,
never asserts; the load average is printed with the numbers.

    python benchmarks/realtime.py [--seconds 30] [--rate 1000]
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np

from twin import run_scenario
from twin.control.external import ExternalController

ROOT = Path(__file__).resolve().parent.parent


def free_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated (and wall-clock) seconds")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz] (a divisor of the 2 kHz physics rate)")
    args = ap.parse_args()
    address = free_address()
    peer = subprocess.Popen([sys.executable, "-m", "twin.client", "fixed:6.5", "--address", address], cwd=ROOT, stderr=subprocess.DEVNULL)
    try:
        controller = ExternalController(args.rate, address, timeout=20.0, realtime=True)
        overrides = [f"duration={args.seconds}", "settle_time=0", f"controller={{type='external', rate={args.rate}}}"]
        load_before = os.getloadavg()[0]
        run = run_scenario(ROOT / "scenarios" / "default.toml", overrides=overrides, controller=controller)
    finally:
        peer.wait(30)
    m = run.metrics
    samples = len(run.channels["t_s"])
    late = np.frombuffer(controller.lateness) * 1e6
    trip = np.frombuffer(controller.latencies) * 1e6
    print(f"load average {load_before:.2f} before, {os.getloadavg()[0]:.2f} after ({os.cpu_count()} cores); status {run.status}")
    print(f"{args.seconds:g} s at {args.rate:g} Hz in real time: {samples} samples in {m['wall_time_s']:.2f} s of wall clock")
    stalled = int(np.count_nonzero(late >= 1e6 / args.rate))  # sent after its own deadline: missed whatever the controller did
    print(f"  deadline misses   {m['deadline_misses']} = {100 * m['deadline_misses'] / samples:.3f} % of the samples (target <= 0.1 %)")
    print(f"    of which {stalled} requests left after their deadline: the twin itself behind by a period or more (not scheduled)")
    print(f"  request lateness  p50 {np.percentile(late, 50):.0f} us, p99 {np.percentile(late, 99):.0f} us, max {m['max_lateness_s'] * 1e6:.0f} us")
    print(f"  round trip        p50 {np.percentile(trip, 50):.0f} us, p99 {np.percentile(trip, 99):.0f} us (answers in time)")


if __name__ == "__main__":
    main()
