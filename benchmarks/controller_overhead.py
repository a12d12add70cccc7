"""What a controller costs per control sample by the route it takes: built-in, plugin, external (lock-step).

1. Plugin against built-in, the same law: the continuous skyhook built in (``type = "skyhook"``) and as the plugin
   ``examples/controllers/skyhook_plugin.py`` (``type = "python"``); a valve held at 6.5 V built in
   (``type = "fixed"``) and as a two-line :class:`~twin.control.Controller` given to :func:`twin.run_scenario`.
   Measured twice: the controller's ``update`` alone, called on the readings of a recorded run (the best of
   ``--repeats`` interleaved passes: steady even on a busy machine), and the whole run's cost per sample, the
   stepping wall time (``wall_time_s``, physics included, the same for both) over the samples. The difference is
   the plugin route's own cost (target: within 1 us).
2. The external route, lock-step, over loopback: ``python -m twin.client fixed:6.5`` in another process, the
   round trip p50 / p99 the twin measures itself (``latency_p50_s``, ``latency_p99_s``; target p50 <= 50 us), and
   the cost per sample beside the built-in one; over TCP on loopback and over a Unix socket (``ipc://``), each beside
   bare ZeroMQ's round trip on the same transport in the same run (a DEALER and a REP echo peer process, the same
   message sizes): the floor any ZeroMQ controller stands on, so the twin's own share is the difference.

Prints, never asserts (the machine may be busy: the load average is printed with the numbers).

    python benchmarks/controller_overhead.py [--seconds 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from twin import run_scenario
from twin.control import Controller, FixedConfig, SkyhookConfig
from twin.control.plugins import build_plugin
from twin.wire import REPLY, REQUEST

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "default.toml"
SKYHOOK_PLUGIN = ROOT / "examples" / "controllers" / "skyhook_plugin.py"


class HeldVoltage(Controller):
    """The valve held at ``volts`` [V], written as a user would."""

    def __init__(self, rate: float, volts: float = 6.5) -> None:
        super().__init__(rate)
        self.volts = volts

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        return self.volts


def free_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


def update_ns(controller: Controller, readings: np.ndarray) -> float:
    """Mean cost [ns] of one ``update`` over ``readings`` (rows t, xs, xd, ps_gauge), after a reset."""
    controller.reset()
    update = controller.update
    rows = readings.tolist()
    t0 = time.perf_counter_ns()
    for t, xs, xd, ps in rows:
        update(t, xs, xd, ps)
    return (time.perf_counter_ns() - t0) / len(rows)


def ns_per_sample(metrics: dict) -> float:
    return metrics["wall_time_s"] / (metrics["sim_time_s"] * 1000.0 + 1) * 1e9  # 1 kHz: samples at 0, 1 ms, ... sim_time


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    common = [f"duration={args.seconds}", "settle_time=0"]
    skyhook = "controller={type='skyhook', mode='continuous'}"
    plugin = f"controller={{type='python', class='{SKYHOOK_PLUGIN}:SkyhookPlugin', params={{c_sky=1500.0, velocity_bandwidth=20.0}}}}"
    fixed = "controller={type='fixed', voltage=6.5}"
    cases = {
        "skyhook built-in": dict(overrides=common + [skyhook]),
        "skyhook plugin": dict(overrides=common + [plugin]),
        "fixed 6.5 V built-in": dict(overrides=common + [fixed]),
        "fixed 6.5 V plugin": dict(overrides=common + [fixed], controller=HeldVoltage(1000.0)),
    }
    recorded = run_scenario(SCENARIO, overrides=common + [skyhook]).channels
    readings = np.column_stack([recorded["t_s"], recorded["xs_m"], recorded["xd_m"], recorded["ps_pa"] - 101325.0])
    laws = {
        "skyhook built-in": SkyhookConfig(type="skyhook", mode="continuous").build(),
        "skyhook plugin": build_plugin(f"{SKYHOOK_PLUGIN}:SkyhookPlugin", 1000.0, {"c_sky": 1500.0, "velocity_bandwidth": 20.0}, ROOT),
        "fixed 6.5 V built-in": FixedConfig(type="fixed", voltage=6.5).build(),
        "fixed 6.5 V plugin": HeldVoltage(1000.0),
    }
    calls: dict[str, float] = {}
    for _ in range(max(20, args.repeats)):  # cheap (~20 ms a pass): many passes, so the best is a quiet one
        for name, law in laws.items():
            calls[name] = min(calls.get(name, float("inf")), update_ns(law, readings))
    best: dict[str, float] = {}
    for _ in range(args.repeats):  # interleaved: load drifts affect every case alike
        for name, kw in cases.items():
            run = run_scenario(SCENARIO, **kw)
            assert run.status == "completed", run.events
            best[name] = min(best.get(name, float("inf")), ns_per_sample(run.metrics))
    print(f"load average {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); {args.seconds:g} s at 1 kHz, best of {args.repeats}")
    print(f"the controller's update alone, per call ({len(readings)} recorded samples):")
    for law in ("skyhook", "fixed 6.5 V"):
        builtin, plugin_ns = calls[f"{law} built-in"], calls[f"{law} plugin"]
        print(
            f"  {law:<12} built-in {builtin:8.0f} ns   plugin {plugin_ns:8.0f} ns   difference {plugin_ns - builtin:+7.0f} ns (target within 1000 ns)"
        )
    print("the whole run, per control sample (physics between samples included):")
    for law in ("skyhook", "fixed 6.5 V"):
        builtin, plugin_ns = best[f"{law} built-in"], best[f"{law} plugin"]
        print(
            f"  {law:<12} built-in {builtin:8.0f} ns   plugin {plugin_ns:8.0f} ns   difference {plugin_ns - builtin:+7.0f} ns (target within 1000 ns)"
        )

    print("the external route, lock-step (the twin's round trip against bare ZeroMQ's on the same transport, same sizes):")
    with tempfile.TemporaryDirectory(prefix="twin-overhead-") as tmp:
        for transport, address in (("tcp loopback", free_address()), ("ipc (Unix socket)", f"ipc://{tmp}/twin.sock")):
            bare = bare_round_trip(address, samples=int(args.seconds * 1000))
            twin_trip = external_round_trip(address, common, args.repeats)
            p50, p99 = twin_trip["latency_p50_s"] * 1e6, twin_trip["latency_p99_s"] * 1e6
            print(
                f"  {transport:<18} twin p50 {p50:6.1f} us (target <= 50), p99 {p99:6.1f} us   bare ZeroMQ p50 {bare[0]:6.1f} us, "
                f"p99 {bare[1]:6.1f} us   twin / bare at p50 {p50 / bare[0]:.2f}; {ns_per_sample(twin_trip):.0f} ns per sample "
                f"(+{ns_per_sample(twin_trip) - best['fixed 6.5 V built-in']:.0f} ns against the built-in fixed voltage)"
            )


ECHO_PEER = """
import sys, zmq
sock = zmq.Context.instance().socket(zmq.REP)
sock.bind(sys.argv[1])
reply = bytes(REPLY_SIZE)
while sock.recv() != b"stop":
    sock.send(reply)
sock.send(reply)
"""


def bare_round_trip(address: str, samples: int) -> tuple[float, float]:
    """p50 and p99 [us] of a bare ZeroMQ round trip at ``address``: a DEALER sending the twin's request size to a REP
    peer process answering the reply size at once, blocking receive (the floor the external route stands on)."""
    import zmq

    code = ECHO_PEER.replace("REPLY_SIZE", str(REPLY.size))
    peer = subprocess.Popen([sys.executable, "-c", code, address])
    sock = zmq.Context.instance().socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    sock.connect(address)
    request = bytes(REQUEST.size)
    trips = np.empty(samples)
    try:
        for i in range(-200, samples):  # the first 200: the connection settling, not timed
            t0 = time.perf_counter()
            sock.send_multipart((b"", request))
            sock.recv_multipart()
            if i >= 0:
                trips[i] = time.perf_counter() - t0
        sock.send_multipart((b"", b"stop"))
        sock.recv_multipart()
    finally:
        sock.close()
        peer.wait(10)
    p50, p99 = np.percentile(trips, (50, 99)) * 1e6
    return float(p50), float(p99)


def external_round_trip(address: str, common: list[str], repeats: int) -> dict:
    """The metrics of the lock-step external run with the fastest p50 of ``repeats``, against ``python -m twin.client fixed:6.5``."""
    peer = subprocess.Popen(
        [sys.executable, "-m", "twin.client", "fixed:6.5", "--address", address, "--runs", "0"], cwd=ROOT, stderr=subprocess.DEVNULL
    )
    try:
        external = f"controller={{type='external', address='{address}', timeout=20.0}}"
        rows = []
        for _ in range(repeats):
            run = run_scenario(SCENARIO, overrides=common + [external])
            assert run.status == "completed", run.events
            rows.append(run.metrics)
    finally:
        peer.terminate()
        peer.wait(10)
    return min(rows, key=lambda m: m["latency_p50_s"])


if __name__ == "__main__":
    main()
