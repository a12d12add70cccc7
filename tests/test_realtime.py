"""Real time for the external controller (``realtime = true``, ``twin run --realtime``): the twin paces the samples to
the wall clock, an answer that misses its deadline leaves the last voltage applied and is counted, a late answer is
never applied to a later sample; the timing metrics. No timing flakiness: a fake peer is late *by design* (several
sample periods at 50 Hz), so which samples miss does not depend on the machine's load; the answers in time are
checked exactly, sample by sample. 50 Hz: a deadline of 20 ms, which a loaded machine's scheduler rarely misses."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import short_sine
from twin import run_scenario
from twin.cli import main
from twin.scenario import ScenarioError, load_text
from twin.scenario.metric_names import TIMING_METRICS

ROOT = Path(__file__).resolve().parent.parent
RATE = 50.0  # Hz: a period of 20 ms, two orders of magnitude above a loopback round trip
SCENARIO = short_sine("type = 'external'\naddress = '{address}'\ntimeout = '{timeout}'\nrate = '50 Hz'\n{extra}", name="rt", duration="{duration}")

# A fake controller on a ROUTER socket (the twin's DEALER frames: [identity, b"", request]), so it can answer out of
# order: sample k gets 5 + k / 64 V (unique, exact), immediately, except LATE(k): then SLOW periods later.
# STATUS: a late answer's status; QUIET_AFTER: no answers at all from that sample on.
FAKE = """
import heapq, sys, time, zmq
from twin.control.external import MAGIC, REPLY, REQUEST, SAMPLE, STOP
address, slow, status, quiet_after = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
s = zmq.Context().socket(zmq.ROUTER)
s.setsockopt(zmq.LINGER, 0)
s.bind(address)
print("ready", flush=True)
pending = []
while True:
    wait = max(0.0, pending[0][0] - time.perf_counter()) if pending else 5.0
    if s.poll(int(wait * 1000) + 1):
        who, empty, request = s.recv_multipart()
        magic, kind, index = REQUEST.unpack(request)[:3]
        reply = [who, b"", REPLY.pack(MAGIC, 0, index, 5 + index / 64 if kind == SAMPLE else 0.0)]
        if kind == SAMPLE and index >= quiet_after:
            continue
        if kind == SAMPLE and index % 3 == 0:
            reply[2] = REPLY.pack(MAGIC, status, index, 5 + index / 64)
            heapq.heappush(pending, (time.perf_counter() + slow, index, reply))
        else:
            s.send_multipart(reply)
        if kind == STOP:
            break
    while pending and pending[0][0] <= time.perf_counter():
        s.send_multipart(heapq.heappop(pending)[2])
"""


def _free_address() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


@pytest.fixture
def fake():
    """Start :data:`FAKE` (late by ``slow`` [s] at every third sample) in another process; returns its address."""
    started: list[subprocess.Popen] = []

    def start(slow: float = 3 / RATE, status: int = 0, quiet_after: int = 1 << 62) -> str:
        address = _free_address()
        process = subprocess.Popen([sys.executable, "-c", FAKE, address, str(slow), str(status), str(quiet_after)], cwd=ROOT, stdout=subprocess.PIPE)
        started.append(process)
        assert process.stdout is not None and process.stdout.readline() == b"ready\n"  # bound: a short timeout is not spent on its start
        return address

    yield start
    for process in started:
        process.kill()
        process.wait(10)


def _scenario(tmp_path: Path, address: str, timeout: str = "5 s", duration: str = "0.5 s", extra: str = "realtime = true") -> Path:
    path = tmp_path / "rt.toml"
    path.write_text(SCENARIO.format(address=address, timeout=timeout, duration=duration, extra=extra))
    return path


def test_late_answers_are_held_counted_and_never_applied(fake, tmp_path):
    run = run_scenario(_scenario(tmp_path, fake()))
    assert run.status == "completed", run.events
    applied = run.channels["valve_voltage_v"]
    n = len(applied)
    assert n == 26
    answered = 5 + np.arange(n) / 64  # what the fake answers, sample by sample
    before = np.concatenate(([0.0], applied[:-1]))  # the voltage applied before each sample (0 V before the first answer)
    in_time = applied == answered
    assert np.all(in_time | (applied == before)), "a sample got neither its own answer nor the held voltage"
    late_by_design = np.arange(n) % 3 == 0
    assert not np.any(in_time & late_by_design)  # 60 ms late for a 20 ms deadline: never applied
    misses = run.metrics["deadline_misses"]
    assert misses == np.count_nonzero(~in_time)  # every held sample is counted, and only those
    assert np.count_nonzero(in_time) >= np.count_nonzero(~late_by_design) / 3  # the others in time, but for some on a loaded machine
    assert run.metrics["wall_time_s"] >= 0.5  # paced: the last sample (t = 0.5 s) did not leave before 0.5 s of wall clock
    assert 0 < run.metrics["latency_p50_s"] <= run.metrics["latency_p99_s"] < 1 / RATE
    assert 0 <= run.metrics["max_lateness_s"]


def test_a_peer_that_falls_silent_in_real_time_ends_with_controller_timeout(fake, tmp_path):
    run = run_scenario(_scenario(tmp_path, fake(quiet_after=10), timeout="0.2 s", duration="2 s"))
    (event,) = [e for e in run.events if e.terminal]
    assert run.status == "controller_error" and event.name == "controller_timeout" and "within 0.2 s" in event.detail
    # the last answer heard is sample 9's, late by design (at about 0.24 s), then 0.2 s without any: about 0.44 s;
    # measured from the last answer, not from the start (0.2 s) nor per sample
    assert 0.3 <= event.time_s <= 0.8
    applied = run.channels["valve_voltage_v"]
    assert np.all(applied[9:] == applied[8]) and applied[8] in 5 + np.arange(9) / 64  # the last answer in time, held from sample 9 on


def test_a_bad_late_answer_is_a_controller_error(fake, tmp_path):
    run = run_scenario(_scenario(tmp_path, fake(status=1)))
    (event,) = [e for e in run.events if e.terminal]
    assert run.status == "controller_error" and event.name == "controller_error"
    assert "with status 1 (late, to sample 0)" in event.detail


def test_realtime_on_the_command_line_overrides_the_file(fake, tmp_path):
    out = tmp_path / "out"
    assert main(["run", str(_scenario(tmp_path, fake(), extra="")), "--realtime", "--out", str(out), "--no-record"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["deadline_misses"] >= 9 and doc["max_lateness_s"] >= 0  # samples 0, 3, ... 24 late by design
    assert json.loads((out / "scenario.resolved.json").read_text())["controller"]["realtime"] is True


def test_lock_step_has_latencies_but_no_deadlines(fake, tmp_path):
    run = run_scenario(_scenario(tmp_path, fake(slow=0.0), extra=""))
    assert run.status == "completed"
    n = len(run.channels["t_s"])
    assert np.array_equal(run.channels["valve_voltage_v"], 5 + np.arange(n) / 64)  # every answer applied to its own sample
    assert "deadline_misses" not in run.metrics and "max_lateness_s" not in run.metrics
    assert 0 < run.metrics["latency_p50_s"] <= run.metrics["latency_p99_s"]


def test_other_controllers_have_no_timing_metrics_and_expectations_on_them_fail(tmp_path):
    text = short_sine("type = 'closed'\nrate = '100 Hz'\n[[expect]]\nmetric = 'deadline_misses'\nmax = 0", duration="0.2 s")
    run = run_scenario(text, out=tmp_path, record=False)
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert [name for name in TIMING_METRICS if name in run.metrics or name in doc] == []
    assert run.status == "completed" and not run.passed and doc["expectations"][0]["value"] is None


def test_the_timing_metrics_in_metrics_json_are_the_ones_the_docs_table_names(fake, tmp_path):
    """Issue 28 item 9: docs/controllers-yours.md's table of the timing metrics said null where metrics.json has no key.
    Each of its rows says, lock-step and real time, ``yes`` (the key is there) or ``absent``; every other controller's
    metrics.json has none of them (docs/outputs.md too)."""
    table = (ROOT / "docs" / "controllers-yours.md").read_text().split("| metric | meaning | lock-step | real time |")[1].split("\n\n")[0]
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in table.strip().splitlines()[1:]]
    said = {name.strip("` "): {"lock-step": lock, "real time": real} for names, _, lock, real in rows for name in names.split(",")}
    assert set(said) == set(TIMING_METRICS)
    for mode, extra in (("lock-step", ""), ("real time", "realtime = true")):
        out = tmp_path / mode.replace(" ", "-")
        assert main(["run", str(_scenario(tmp_path, fake(slow=0.0), extra=extra)), "--out", str(out), "--no-record", "--no-plots"]) == 0
        doc = json.loads((out / "metrics.json").read_text())
        assert {name: "yes" if name in doc else "absent" for name in TIMING_METRICS} == {name: said[name][mode] for name in TIMING_METRICS}, mode
    outputs = (ROOT / "docs" / "outputs.md").read_text()
    assert "no other\ncontroller's `metrics.json` has these keys" in outputs and "a lock-step run has no such keys" in outputs


def test_realtime_for_a_builtin_controller_is_an_input_error(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(short_sine("type = 'closed'", duration="0.2 s"))
    assert main(["run", str(path), "--realtime", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "controller.type" in err and "--realtime" in err
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_realtime_must_be_a_boolean():
    with pytest.raises(ScenarioError, match="controller.realtime"):
        load_text(SCENARIO.format(address="tcp://127.0.0.1:5555", timeout="1 s", duration="0.5 s", extra="realtime = 'yes'"))


def test_real_time_runs_at_fifo_priority_where_granted_and_gives_it_back(fake, tmp_path):
    """Asked for by default (40); granted where the process may (root, CAP_SYS_NICE, an rtprio limit), else a warning."""
    before = os.sched_getscheduler(0)
    run = run_scenario(_scenario(tmp_path, fake()), out=tmp_path / "out", record=False)
    assert os.sched_getscheduler(0) == before  # the run gave real-time scheduling back
    granted = run.metrics["realtime_priority"]
    refused = [w for w in run.warnings if "SCHED_FIFO 40 not granted" in w]
    assert (granted, len(refused)) in ((40, 0), (0, 1))


def test_refused_real_time_priority_is_a_warning_and_the_run_goes_on(fake, tmp_path, monkeypatch):
    def refuse(*_args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    run = run_scenario(_scenario(tmp_path, fake()), out=tmp_path / "out", record=False)
    assert run.status == "completed" and run.metrics["realtime_priority"] == 0
    (warning,) = [w for w in run.warnings if "SCHED_FIFO" in w]
    assert "normal scheduling priority" in warning and "ulimit -r" in warning and f"{run.metrics['deadline_misses']} deadline misses" in warning


def test_real_time_priority_zero_asks_for_nothing(fake, tmp_path, monkeypatch):
    asked = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda *args: asked.append(args))
    run = run_scenario(_scenario(tmp_path, fake(), extra="realtime = true\nrealtime_priority = 0"), out=tmp_path / "out", record=False)
    assert run.status == "completed" and run.metrics["realtime_priority"] == 0
    assert asked == [] and not [w for w in run.warnings if "SCHED_FIFO" in w]


@pytest.mark.parametrize("value", ["100", "-1", "'high'"])
def test_real_time_priority_out_of_range_names_the_key(value):
    with pytest.raises(ScenarioError, match="controller.realtime_priority"):
        load_text(
            SCENARIO.format(address="tcp://127.0.0.1:5555", timeout="1 s", duration="0.5 s", extra=f"realtime = true\nrealtime_priority = {value}")
        )


def test_raised_priority_is_restored_or_refused_in_words():
    from twin.util.realtime_priority import Raised

    before = (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority)
    raised = Raised(10)
    if raised.granted:
        assert os.sched_getscheduler(0) == os.SCHED_FIFO and os.sched_getparam(0).sched_priority == 10 and raised.refused is None
    else:
        assert raised.refused is not None and "SCHED_FIFO priority 10" in raised.refused
    raised.restore()
    raised.restore()  # idempotent
    assert (os.sched_getscheduler(0), os.sched_getparam(0).sched_priority) == before
    assert Raised(0).granted == 0 and Raised(0).refused is None
