"""A network rig's run streamed as it goes (twin/run/network.py, twin/files/network_folder.py): the samples handed
over in chunks are those of the run held in memory, bit for bit; its metrics from bounded inputs are the same (bit for
bit while the kept samples last, to 1e-12 beyond); its folder holds what the in-memory run holds; a killed run leaves
its samples up to the last chunk."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import twin
import twin.run.network_metrics as network_metrics
from tests.test_record import mcap_check, rrd_verify
from twin.files.folder import load_timeseries
from twin.files.record import feed
from twin.files.record.readback import read_mcap_channels
from twin.run.network import from_scenario, loads_of

ROOT = Path(__file__).resolve().parent.parent
FOUR_POST = ROOT / "scenarios" / "rigs" / "four_post_body_road.toml"
LEVELLED = ROOT / "scenarios" / "rigs" / "levelled_spring_load_step.toml"
BEAM = ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml"
CASES = {
    "four_post_modal_skyhook": (FOUR_POST, {"duration": "6 s", "settle_time": "1 s", "controller": {"type": "modal_skyhook"}}),
    "levelled_load_step": (LEVELLED, {}),
    "levelled_off_the_grid": (  # load changes between physics steps
        LEVELLED,
        {"duration": "45 s", "events": [{"time": "5.0003 s", "add_mass": "50 kg"}, {"time": "30.0003 s", "add_mass": "-50 kg"}]},
    ),
}
STOPPED_AT = {"levelled_off_the_grid": 20.0}  # s: SIGTERM then, before the second load change (the metrics case only)
TIMING = ("wall_time_s", "realtime_factor")
KEPT = network_metrics.KEEP_SAMPLES


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def _stop_at(seconds: float | None):
    """A progress callback that sends this process SIGTERM once ``seconds`` are simulated (None: never)."""
    return None if seconds is None else (lambda t, total: os.kill(os.getpid(), signal.SIGTERM) if t >= seconds else None)


def _chunked(loaded, chunk_s: float, sink=None):
    network, commands = from_scenario(loaded)
    parts: list[dict] = []
    events: list = []

    def keep(channels, new_events):
        parts.append({name: values.copy() for name, values in channels.items()})
        events.extend(new_events)
        if sink is not None:
            sink(channels, new_events)

    result = network.run(commands, loads=loads_of(loaded), sink=keep, chunk_s=chunk_s)
    return result, {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}, events, len(parts)


@pytest.mark.parametrize("case", ["four_post_modal_skyhook", "levelled_load_step"])
@pytest.mark.parametrize("chunk_s", [0.0137, 1.0])
def test_the_chunks_handed_over_are_the_run_held_in_memory_bit_for_bit(case, chunk_s):
    """Chunks of 14 samples (not a multiple of the loop's 100 per call) and of 1 s; a controller's signals, load changes."""
    loaded = twin.load_scenario(CASES[case][0], overrides=CASES[case][1])
    network, commands = from_scenario(loaded)
    whole = network.run(commands, loads=loads_of(loaded))
    result, chunked, events, n_chunks = _chunked(loaded, chunk_s)
    assert n_chunks > 4 and set(chunked) == set(whole.channels)
    assert all(np.array_equal(chunked[name], whole.channels[name]) for name in whole.channels)
    assert [(e.time_s, e.name, e.detail) for e in events] == [(e.time_s, e.name, e.detail) for e in whole.events]
    assert result.sim_time_s == whole.sim_time_s and result.status == whole.status == "completed"
    assert result.hits == whole.hits and result.moved_kg == whole.moved_kg
    assert all(values.size == 0 for values in result.channels.values())  # nothing held: the sink has the samples


@pytest.mark.parametrize("case", sorted(CASES))
@pytest.mark.parametrize("keep", [KEPT, 1500])
def test_metrics_from_bounded_inputs_are_those_of_the_whole_run(case, keep, monkeypatch):
    """Bit for bit while the kept samples last; beyond (1500 kept here), from sums, extremes and the levelling state to 1e-12."""
    loaded = twin.load_scenario(CASES[case][0], overrides=CASES[case][1])
    described, settle = loaded.rig_description, loaded.scenario.settle_time
    network, commands = from_scenario(loaded)
    whole = network.run(commands, loads=loads_of(loaded), progress=_stop_at(STOPPED_AT.get(case)))
    assert whole.status == ("interrupted" if case in STOPPED_AT else "completed")
    expected = network_metrics.compute_network(described, whole, settle)
    monkeypatch.setattr(network_metrics, "KEEP_SAMPLES", keep)
    inputs = network_metrics.NetworkMetricInputs(described, list(whole.channels), settle)
    if case in STOPPED_AT:  # the same samples in chunks (a stop lands at the end of the loop's call, which chunks move)
        feed(inputs.add, whole.channels, whole.events, 500)
        result = whole
    else:
        result, *_ = _chunked(loaded, 0.5, inputs.add)
    got = network_metrics.compute_network(described, result, settle, inputs)
    assert (inputs.channels() is None) == (keep < len(whole.channels["t_s"]))
    for name, value in expected.items():
        if name in TIMING:
            continue
        if keep == KEPT or not isinstance(value, float) or math.isnan(value):
            assert _same(got[name], value), name
        else:
            assert got[name] == pytest.approx(value, rel=1e-12, abs=1e-300), name
    if case.startswith("levelled"):
        relevel = [name for name in expected if name.startswith(("relevel_time_", "peak_height_error_"))]
        assert len(relevel) == 2 and all(math.isfinite(expected[n]) and got[n] == expected[n] for n in relevel)


def test_a_nan_in_the_last_chunk_makes_the_extremes_nan_as_over_the_whole_channels(monkeypatch):
    """What a ``non_finite_state`` interlock leaves (a last row of NaN): the pressure extremes NaN either way."""
    loaded = twin.load_scenario(BEAM, overrides={"duration": "3 s", "settle_time": "1 s"})
    network, commands = from_scenario(loaded)
    whole = network.run(commands)
    whole.channels = {name: values.copy() for name, values in whole.channels.items()}
    for values in whole.channels.values():
        values[-1] = math.nan
    whole.channels["t_s"][-1] = whole.channels["t_s"][-2] + 1e-3
    monkeypatch.setattr(network_metrics, "KEEP_SAMPLES", 100)
    inputs = network_metrics.NetworkMetricInputs(loaded.rig_description, list(whole.channels), 1.0)
    for lo in range(0, len(whole.channels["t_s"]), 700):
        inputs.add({name: values[lo : lo + 700] for name, values in whole.channels.items()})
    expected = network_metrics.compute_network(loaded.rig_description, whole, 1.0)
    got = network_metrics.compute_network(loaded.rig_description, whole, 1.0, inputs)
    extremes = [name for name in expected if name.startswith(("p_min_", "p_max_"))]
    assert extremes and all(math.isnan(expected[n]) and math.isnan(got[n]) for n in extremes)


def test_a_streamed_folder_holds_what_the_run_in_memory_holds(tmp_path):
    """timeseries.npz, log.mcap and metrics.json of ``twin.run_scenario(out=...)`` against the same run without a folder."""
    path, overrides = CASES["four_post_modal_skyhook"]
    memory = twin.run_scenario(path, overrides=overrides, plots=False)
    run = twin.run_scenario(path, overrides=overrides, out=tmp_path / "run")
    folder = tmp_path / "run"
    series = load_timeseries(folder)
    assert set(series) == set(memory.result.channels)
    assert all(np.array_equal(series[name], memory.result.channels[name]) for name in series)
    logged = read_mcap_channels(folder / "log.mcap")
    assert all(np.array_equal(logged[name], memory.result.channels[name]) for name in logged if name != "t_s")
    mcap_check(folder / "log.mcap")
    assert "1 file verified without error" in rrd_verify(folder / "recording.rrd")
    document = json.loads((folder / "metrics.json").read_text())
    assert all(_same(document[name], value) for name, value in memory.metrics.items() if name not in TIMING)
    assert (folder / "summary.png").stat().st_size > 50_000 and not list(folder.glob("*.part"))
    assert np.array_equal(run.channels["xs_m"], memory.result.channels["xs_m"])  # read from the folder when asked for


KILLED = """
import sys, twin.cli
sys.exit(twin.cli.main(sys.argv[1:]))
"""


def test_a_killed_network_run_leaves_its_samples_up_to_the_last_chunk(tmp_path):
    """SIGKILL mid-run: no metrics.json, the time series' .part readable up to its last complete chunk (5 s each)."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-c", KILLED, "run", str(BEAM), "--out", str(out), "--set", "duration='3600 s'", "--progress", "off"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        started = time.monotonic()
        while time.monotonic() - started < 240:  # as long as a loaded machine takes to stream two chunks
            time.sleep(0.5)
            part = out / "timeseries.npz.part"
            if part.is_file() and len(load_timeseries(out).get("t_s", ())) >= 10_000:
                break
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not (out / "metrics.json").exists()
    series = load_timeseries(out)
    n = len(series["t_s"])
    assert n >= 10_000 and n % 5000 == 0 and all(len(v) == n for v in series.values())
    assert np.array_equal(series["t_s"], np.arange(n) * 1e-3)
    logged = read_mcap_channels(out / "log.mcap.part")
    assert len(logged["xs_m"]) >= 10_000 and np.array_equal(logged["xs_m"], series["xs_m"][: len(logged["xs_m"])])


def test_a_full_disk_ends_a_streamed_network_run_with_one_line_and_no_hang(tmp_path):
    """A 2 MB file system that the streamed files fill after a few chunks: one line naming the file, exit 1, no ``.part``
    left and no ``metrics.json`` (the folder says it is incomplete); the scenario files before stay valid."""
    from tests.test_faults import _mount_tmpfs, _unmount

    disk = tmp_path / "disk"
    _mount_tmpfs(disk, "size=2m")
    try:
        out = disk / "run"
        proc = subprocess.run(
            [sys.executable, "-m", "twin", "run", str(BEAM), "--out", str(out), "--set", "duration='120 s'", "--progress", "off"],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
        (line,) = proc.stderr.splitlines()
        assert line.startswith(f"twin: error: {out}/") and line.endswith(": no space left on device"), line
        assert not list(out.glob("*.part")) and not (out / "metrics.json").exists()
        assert json.loads((out / "scenario.resolved.json").read_text())["name"]
    finally:
        _unmount(disk)


LIVE_SHORT = {"duration": "1.5 s", "settle_time": "0.5 s"}


@pytest.fixture(scope="module")
def beam_reference(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("beam") / "run"
    twin.run_scenario(BEAM, overrides=LIVE_SHORT, out=folder, plots=False)
    return folder


def test_a_network_run_live_where_nothing_listens_completes_with_the_same_files(beam_reference, tmp_path):
    from tests.test_live import assert_same_files, free_port

    run = twin.run_scenario(BEAM, overrides=LIVE_SHORT, out=tmp_path / "run", plots=False, live=f"127.0.0.1:{free_port()}")
    assert run.status == "completed" and run.metrics["live_dropped"] == 1501  # no viewer: every sample dropped
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["live_dropped"] == 1501
    assert_same_files(tmp_path / "run", beam_reference)


def test_a_network_run_live_to_a_receiving_viewer_delivers_the_saved_recording(beam_reference, tmp_path, receiver):
    """A headless Rerun receiver saves what the run streams: the saved recording's entities and components, every
    plotted sample, nothing counted dropped."""
    from tests.test_live import assert_received_is_saved, start_receiver, stop_receiver
    from twin.files.record import RRD_NAME

    executable, server, port, received = start_receiver(receiver, tmp_path / "received.rrd")
    run = twin.run_scenario(BEAM, overrides=LIVE_SHORT, out=tmp_path / "run", plots=False, live=f"rerun+http://127.0.0.1:{port}/proxy")
    stop_receiver(server, received)
    assert run.status == "completed" and run.metrics["live_dropped"] == 0
    assert_received_is_saved(executable, received, tmp_path / "run" / RRD_NAME)


@pytest.mark.parametrize(("planned", "came", "chunk"), [(60_001, 60_001, 5000), (3_600_001, 544, 5000), (60_001, 20_000, 137)])
def test_the_summary_digest_draws_a_complete_run_as_before_and_an_early_stop_at_its_own_samples(planned, came, chunk):
    """Complete: every ceil(n / MAX_POINTS)-th sample, as the picture of the whole channels. Stopped early (an interlock at
    0.54 s of a planned hour): its own samples, every 2^m-th, at most 2 x MAX_POINTS, not the planned run's stride."""
    from twin.files.report.network_plots import MAX_POINTS, SummaryDigest

    t = np.arange(came) * 1e-3
    digest = SummaryDigest(planned)
    for lo in range(0, came, chunk):
        digest.add({"t_s": t[lo : lo + chunk], "xs_m": np.sin(t[lo : lo + chunk]), "sensor_xs_v": t[lo : lo + chunk]}, lo)
    drawn = digest.channels()
    assert "sensor_xs_v" not in drawn and digest.samples == came
    if came == planned:
        assert np.array_equal(drawn["t_s"], t[:: -(-planned // MAX_POINTS)])
    else:
        stride = 1 if came <= 2 * MAX_POINTS else int(round((drawn["t_s"][1] - drawn["t_s"][0]) / 1e-3))
        assert stride & (stride - 1) == 0  # a power of two
        assert np.array_equal(drawn["t_s"], t[::stride]) and np.array_equal(drawn["xs_m"], np.sin(t[::stride]))
        assert len(drawn["t_s"]) == came or MAX_POINTS <= len(drawn["t_s"]) <= 2 * MAX_POINTS


def test_a_plain_list_of_displacements_still_runs():
    from twin.rig.description import load_description
    from twin.run.network import NetworkRun

    rig = load_description("beam_two_springs")
    result = NetworkRun(rig).run([[0.0] * 201, [0.0] * 201])
    assert result.status == "completed" and len(result.channels["t_s"]) == 101
