"""Watching a run live (``twin run --live``): the saved files never depend on the viewer, a real receiver gets the
recording the run saves, and a bad address is a one-line input error."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import twin
from twin.cli import main
from twin.files.folder import load_timeseries
from twin.files.record import MCAP_NAME, RRD_NAME, read_mcap_channels
from twin.files.record.live import DEFAULT_ADDRESS, LiveTarget, listening, parse_address, web_viewer_url
from twin.files.record.readback import read_rrd_channels, read_rrd_entities
from twin.files.record.viewer import rerun_executable

REPO = Path(__file__).resolve().parent.parent
DEFAULT = REPO / "scenarios" / "default.toml"
SHORT = ["duration='1.3 s'", "settle_time='0.2 s'"]
SAMPLES = 1301  # at the default 1 kHz logging rate


def free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def assert_same_files(folder: Path, reference: Path) -> None:
    """The time series, the MCAP log and the Rerun recording of two runs hold the same samples."""
    for name, values in load_timeseries(reference).items():
        np.testing.assert_array_equal(load_timeseries(folder)[name], values, err_msg=name)
    for read, name in ((read_mcap_channels, MCAP_NAME), (read_rrd_channels, RRD_NAME)):
        got, expected = read(folder / name), read(reference / name)
        assert list(got) == list(expected)
        for channel, values in expected.items():
            np.testing.assert_array_equal(got[channel], values, err_msg=f"{name}: {channel}")


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("reference")
    twin.run_scenario(DEFAULT, overrides=SHORT, out=folder, plots=False)
    return folder


def test_live_to_an_address_where_nothing_listens_completes_with_the_same_files(reference, tmp_path, capsys):
    port = free_port()
    sets = [arg for o in SHORT for arg in ("--set", o)]
    assert main(["run", str(DEFAULT), "--out", str(tmp_path), "--no-plots", "--progress", "off", *sets, "--live", f"127.0.0.1:{port}"]) == 0
    doc = json.loads((tmp_path / "metrics.json").read_text())
    assert doc["status"] == "completed"
    assert doc["live_dropped"] == SAMPLES  # no viewer: every sample at the logging rate dropped
    assert_same_files(tmp_path, reference)
    subprocess.run([rerun_executable() or "rerun", "rrd", "verify", str(tmp_path / RRD_NAME)], check=True, capture_output=True, timeout=120)


STALL_S = 30.0
"""A stopping receiver is given as long as its file keeps growing, and this long once it stops growing, before SIGKILL."""


def start_receiver(receiver, received: Path) -> tuple[str, subprocess.Popen, int, Path]:
    """A headless Rerun receiver (``rerun --bind 127.0.0.1 --port P --save received``) started through the ``receiver``
    fixture, once it listens: ``(rerun executable, process, port, received)``; skips without a rerun executable."""
    executable = rerun_executable()
    if executable is None:
        pytest.skip("no rerun executable")
    port = free_port()
    server = receiver(
        [executable, "--bind", "127.0.0.1", "--port", str(port), "--save", str(received)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # the rerun script and the viewer binary it starts, ended together
    )
    started = time.monotonic()
    while not listening("127.0.0.1", port):  # as long as the receiver lives and starts (a loaded machine is slower)
        assert server.poll() is None, f"the receiver exited ({server.returncode}) before it listened"
        assert time.monotonic() - started < 600, "the receiver did not listen within 600 s"
        time.sleep(0.1)
    return executable, server, port, received


def stop_receiver(server: subprocess.Popen, saved: Path) -> None:
    """Ctrl-C to the receiver's group, then wait while it is still writing ``saved`` (progress, not a fixed time): past
    :data:`STALL_S` without growth it is killed (the fixture's finalizer) and the test fails."""
    os.killpg(server.pid, signal.SIGINT)
    size, since = -1, time.monotonic()
    while server.poll() is None:
        now = saved.stat().st_size if saved.exists() else 0
        if now != size:
            size, since = now, time.monotonic()
        assert time.monotonic() - since < STALL_S, f"the receiver neither exited nor wrote for {STALL_S:g} s after Ctrl-C"
        time.sleep(0.2)


def test_live_to_a_receiving_viewer_delivers_the_saved_recording(reference, tmp_path, receiver):
    """A headless Rerun receiver (``rerun --bind 127.0.0.1 --port P --save FILE``) saves what the run streams: the same
    entities and components, every plotted channel sample for sample, and nothing counted dropped."""
    executable, server, port, received = start_receiver(receiver, tmp_path / "received.rrd")
    run = twin.run_scenario(DEFAULT, overrides=SHORT, out=tmp_path / "run", plots=False, live=f"rerun+http://127.0.0.1:{port}/proxy")
    stop_receiver(server, received)
    assert run.status == "completed" and run.metrics["live_dropped"] == 0
    assert_same_files(tmp_path / "run", reference)
    assert_received_is_saved(executable, received, tmp_path / "run" / RRD_NAME)


def assert_received_is_saved(executable: str, received: Path, saved: Path) -> None:
    """The receiver's recording holds the saved one's entities and components and every plotted sample. (The receiver's
    file has no footer: compacted, and given one, by ``rerun rrd optimize`` before it is read.)"""
    optimized = received.with_name(received.stem + "-optimized.rrd")
    with optimized.open("wb") as fh:
        subprocess.run([executable, "rrd", "optimize", str(received)], stdout=fh, stderr=subprocess.DEVNULL, check=True, timeout=120)
    expected, got = read_rrd_entities(saved), read_rrd_entities(optimized)
    assert {e: sorted(c) for e, c in got.items()} == {e: sorted(c) for e, c in expected.items()}
    channels = read_rrd_channels(saved)
    for name, values in read_rrd_channels(optimized).items():
        np.testing.assert_array_equal(values, channels[name], err_msg=name)


@pytest.mark.parametrize(
    ("address", "why"),
    [
        ("nowhere", "no port"),
        ("127.0.0.1:99999", "a port 1-65535"),
        ("http://127.0.0.1:9876/proxy", "scheme 'http'"),
        ("rerun+http://127.0.0.1:9876/other", "the path must be /proxy"),
        ("scenarios/default.toml", "no port"),
    ],
)
def test_a_bad_live_address_is_a_one_line_input_error(address, why, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["run", str(DEFAULT), "--live", address])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--live" in err[0] and why in err[0], err


def test_live_needs_the_recording_it_streams(tmp_path, capsys):
    assert main(["run", str(DEFAULT), "--out", str(tmp_path), "--no-record", "--live"]) == 2
    assert capsys.readouterr().err.strip() == "twin: error: --live streams the run's Rerun recording as it is written: drop --no-record"
    assert main(["run", str(DEFAULT), "--out", str(tmp_path), "--set", "record.rerun=false", "--live"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "record.rerun: expected true for a live view" in err[0]
    with pytest.raises(ValueError, match="give out"):
        twin.run_scenario(DEFAULT, overrides=SHORT, live=True)


def test_addresses():
    assert parse_address(None) == parse_address("") == LiveTarget(DEFAULT_ADDRESS, "127.0.0.1", 9876)
    assert parse_address("viewer.lab:9000") == LiveTarget("rerun+http://viewer.lab:9000/proxy", "viewer.lab", 9000)
    assert parse_address("rerun+https://[::1]:9443/proxy").host == "::1"
    served = parse_address("serve")
    assert served.host == "127.0.0.1" and served.web_port not in (None, served.port)
    assert web_viewer_url(served) == f"http://127.0.0.1:{served.web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{served.port}%2Fproxy"


@pytest.mark.skipif(rerun_executable() is None, reason="no rerun executable")
def test_live_serve_prints_the_web_viewer_url_once_and_stops_it_with_the_run(reference, tmp_path, capsys):
    """``--live serve``: the web viewer (and its gRPC proxy) on loopback while the run lasts; its URL printed once."""
    run = twin.run_scenario(DEFAULT, overrides=SHORT, out=tmp_path, plots=False, live="serve")
    lines = [line for line in capsys.readouterr().err.splitlines() if "live:" in line]
    assert len(lines) == 1 and "http://127.0.0.1:" in lines[0] and "url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in lines[0]
    port = int(lines[0].split("http://127.0.0.1:")[1].split("/")[0])
    assert not listening("127.0.0.1", port)  # stopped with the run
    assert run.status == "completed" and 0 <= run.metrics["live_dropped"] <= SAMPLES
    assert_same_files(tmp_path, reference)


def test_a_peer_that_accepts_but_never_answers_neither_stalls_nor_fails_the_run(reference, tmp_path, monkeypatch):
    """Something listens at the address but is no viewer (it never answers): the sender is ended after the close
    timeout, the run's files are the same, and what the peer did not take is counted."""
    import socket

    import twin.files.record.live

    monkeypatch.setattr(twin.files.record.live, "CLOSE_TIMEOUT_S", 3.0)
    with socket.socket() as peer:
        peer.bind(("127.0.0.1", 0))
        peer.listen()
        run = twin.run_scenario(DEFAULT, overrides=SHORT, out=tmp_path, plots=False, live=f"127.0.0.1:{peer.getsockname()[1]}")
    assert run.status == "completed" and 0 <= run.metrics["live_dropped"] <= SAMPLES
    assert_same_files(tmp_path, reference)
