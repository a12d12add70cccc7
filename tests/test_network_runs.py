"""Runs of described network rigs through the commands a user types (issue 25): ``twin run`` on the shipped example
scenarios, the run folder's files by the rig's elements, the refusals, and a stop signal while stepping."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

import twin
import twin.sweep
from tests.test_record import mcap_check, rrd_verify
from tests.test_rig_description import _cli
from twin.files.record.readback import read_mcap_channels, read_rrd_entities
from twin.rig.description import load_description
from twin.rig.description.channels import metric_names
from twin.sweep.labels import metric_label

ROOT = Path(__file__).resolve().parent.parent
BEAM = ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml"
ROAD = ROOT / "scenarios" / "rigs" / "four_post_body_road.toml"
SHORT = ["--set", "duration='4 s'", "--set", "settle_time='1 s'"]


def test_twin_run_on_the_beam_writes_its_folder_by_the_rigs_elements(tmp_path):
    out = tmp_path / "beam"
    code, stdout, stderr = _cli("run", str(BEAM), "--out", str(out), "--junit", str(tmp_path / "junit.xml"), *SHORT)
    assert code == 0, stderr
    assert "spring rear: RMS Xr" in stdout and "=> PASSED" in stdout
    names = {p.name for p in out.iterdir()}
    assert {
        "scenario.toml",
        "scenario.resolved.json",
        "rig.xml",
        "timeseries.npz",
        "metrics.json",
        "summary.png",
        "recording.rrd",
        "log.mcap",
    } <= names
    assert "1 file verified without error" in rrd_verify(out / "recording.rrd")
    mcap_check(out / "log.mcap")
    logged = read_mcap_channels(out / "log.mcap")
    with np.load(out / "timeseries.npz") as npz:
        assert set(logged) >= set(npz.files) - {"__units__"}
        assert np.array_equal(logged["p_rear_accumulator_pa"], npz["p_rear_accumulator_pa"])
    entities = read_rrd_entities(out / "recording.rrd")
    assert {"/rig/springs/front", "/rig/springs/rear", "/rig/table_front", "/rig/table_rear", "/rig/carrier", "/plots/strokes_mm"} <= set(entities)
    with np.load(out / "timeseries.npz") as npz:  # each spring drawn at its stroke: its length moves as Xr does
        swing = float(np.ptp(npz["xr_rear_m"]))
    lengths = np.asarray(entities["/rig/springs/rear"]["Cylinders3D:lengths"], dtype=float).ravel()
    assert np.ptp(lengths) == pytest.approx(swing, rel=0.05)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["rig"] == "beam_two_springs" and doc["status"] == "completed" and doc["passed"] is True
    assert set(metric_names(load_description("beam_two_springs"))) <= set(doc)
    assert doc["rms_pitch_rad"] > 1e-3  # the rear post 0.1 s behind: the beam pitches
    resolved = json.loads((out / "scenario.resolved.json").read_text())
    assert resolved["rig_description"]["name"] == "beam_two_springs" and resolved["rig_description"]["posts"]["rear"]["delay"] == 0.1
    with np.load(out / "timeseries.npz") as npz:
        units = json.loads(str(npz["__units__"]))
        assert units["p_front_accumulator_pa"] == "Pa" and units["pitch_rad"] == "rad" and units["xr_rear_m"] == "m"
        assert len(npz["t_s"]) == 4001 and npz["t_s"][-1] == pytest.approx(4.0)
    model = mujoco.MjModel.from_xml_path(str(out / "rig.xml"))  # plain MuJoCo
    assert model.nq == 4 and model.ntendon == 2
    assert "beam_two_springs_pitch" in (tmp_path / "junit.xml").read_text()


def test_in_phase_posts_leave_a_symmetric_body_without_pitch_and_roll(tmp_path):
    one_road = [*SHORT[1::2], "excitation.coherence=1"]
    run = twin.run_scenario(ROAD, overrides=[*one_road, "rig.posts.rear_left.delay='0 s'", "rig.posts.rear_right.delay='0 s'"])
    assert run.status == "completed" and run.metrics["rms_xs_m"] > 1e-3
    assert run.metrics["rms_pitch_rad"] < 1e-9 and run.metrics["rms_roll_rad"] < 1e-9
    delayed = twin.run_scenario(ROAD, overrides=one_road)
    assert delayed.metrics["rms_pitch_rad"] > 1e-4 and delayed.metrics["rms_roll_rad"] < 1e-9  # one road for left and right: no roll


@pytest.mark.parametrize("gamma", [0.7, 0.3])
def test_a_second_wheel_track_keeps_the_roads_spectrum_at_the_coherence_asked(gamma):
    """The right track's cosines keep the left's amplitudes and move their phases at random with E[exp(j delta)] =
    gamma: the same PSD, and a magnitude-squared coherence gamma^2 (Welch, bands of ~37 components each)."""
    from scipy.signal import coherence, welch

    from twin.excitation.road import iso8608_signal

    t = np.arange(0.0, 300.0, 1 / 200)
    left = iso8608_signal("B", 15.0, 3)(t)[0]
    right = iso8608_signal("B", 15.0, 3, track=1, coherence=gamma)(t)[0]
    assert np.array_equal(left, iso8608_signal("B", 15.0, 3, track=1, coherence=1.0)(t)[0])  # coherence 1: one road
    f, c = coherence(left, right, fs=200, nperseg=256)
    band = (f > 0.5) & (f < 30.0)
    assert np.mean(c[band]) == pytest.approx(gamma**2, abs=0.03)
    _, p_left = welch(left, fs=200, nperseg=256)
    _, p_right = welch(right, fs=200, nperseg=256)
    assert np.mean(p_right[band]) == pytest.approx(np.mean(p_left[band]), rel=0.05)


def test_the_four_post_road_plays_one_track_per_side_with_the_wheelbase_delay():
    run = twin.run_scenario(ROAD, overrides=list(SHORT[1::2]))
    ch, t = run.result.channels, run.result.channels["t_s"]
    lag = int(round(0.18 / (t[1] - t[0])))
    for side in ("left", "right"):  # the rear wheel on its side's track, 0.18 s behind the front one
        np.testing.assert_allclose(ch[f"xd_cmd_rear_{side}_m"][lag:], ch[f"xd_cmd_front_{side}_m"][:-lag], rtol=1e-12, atol=1e-15)
    left, right = ch["xd_cmd_front_left_m"], ch["xd_cmd_front_right_m"]
    assert 0.5 < np.std(right) / np.std(left) < 2.0 and not np.allclose(left, right)
    assert run.metrics["rms_roll_rate_rad_s"] > 1e-3  # the body rolls


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--set", "physics.model='thesis'"], "physics.model: expected 'physical' on a network rig"),
        (["--set", "rig.springs.rear.volume0='-1 L'"], "rig.springs.rear.volume0: expected a value > 0"),
    ],
)
def test_what_a_network_run_cannot_take_is_refused_in_one_line(tmp_path, extra, message):
    code, _, stderr = _cli("run", str(BEAM), "--out", str(tmp_path / "run"), *SHORT, *extra)
    assert code == 2 and stderr.count("\n") == 1 and message in stderr, stderr
    assert not (tmp_path / "run").exists()


SENDER = """
import os, sys
import twin.cli, twin.run.network
run = twin.run.network.NetworkRun.run
twin.run.network.NetworkRun.run = lambda self, base, velocity=None, progress=None, loads=(), sink=None, chunk_s=None: run(
    self, base, velocity, progress=lambda t, total: os.kill(os.getpid(), signal.SIGTERM) if t >= 0.5 else None, loads=loads, sink=sink,
    chunk_s=chunk_s)
import signal
sys.exit(twin.cli.main(sys.argv[1:]))
"""


def test_sigterm_while_a_network_rig_steps_stops_it_and_leaves_valid_files(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [sys.executable, "-c", SENDER, "run", str(BEAM), "--out", str(out), "--set", "duration='600 s'", "--progress", "off"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "interrupted" and doc["events"][-1]["name"] == "terminated"
    assert 0.5 <= doc["sim_time_s"] < 0.8
    assert not list(out.glob("*.part"))
    with np.load(out / "timeseries.npz") as npz:
        assert len(npz["t_s"]) == len(npz["xs_m"]) > 500
    tomllib.loads((out / "scenario.toml").read_text())
    assert signal.SIGTERM.name in doc["events"][-1]["detail"]


def test_a_sweep_over_an_element_of_a_network_rig_tables_its_metrics(tmp_path):
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(
        f'name = "links"\nbase = "{BEAM}"\nset = ["duration=\'3 s\'", "settle_time=\'1 s\'"]\n'
        '[[parameter]]\nkey = "rig.volumes.rear_accumulator.volume"\nvalues = ["2 gal", "10 gal"]\n'
    )
    code, stdout, stderr = _cli("sweep", str(sweep), "--out", str(tmp_path / "out"), "--workers", "1")
    assert code == 0, stderr
    rows = twin.sweep.read(tmp_path / "out").to_pylist()
    assert [r["rig.volumes.rear_accumulator.volume"] for r in rows] == pytest.approx([2 * 3.785411784e-3, 10 * 3.785411784e-3])
    assert all(r["status"] == "completed" and r["rms_pitch_rad"] > 0 for r in rows)
    assert rows[0]["rms_xr_rear_m"] != rows[1]["rms_xr_rear_m"]  # each variant ran on its own rig (not one cached for both)
    assert (tmp_path / "out" / "plots" / "metrics_vs_rig.volumes.rear_accumulator.volume.png").exists()
    # the element metrics drawn in display units from their names' suffixes
    assert [metric_label(m).text for m in ("rms_xr_rear_m", "rms_pitch_rad", "p_max_front_pa", "air_used_levelling_nl")] == [
        "rms xr rear [mm]", "RMS pitch [mrad]", "p max front [kPa abs]", "air used levelling [normal L]"
    ]  # fmt: skip


def test_twin_compare_on_a_network_rig_tables_its_element_metrics(tmp_path):
    code, stdout, stderr = _cli("compare", str(BEAM), "--controllers", "closed,fixed:7V", "--out", str(tmp_path / "cmp"), "--workers", "1", *SHORT)
    assert code == 0, stderr
    assert "RMS pitch [mrad]" in stdout and "bumpstop hits rear" in stdout and "RMS Xs [mm]" in stdout
    rows = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert rows  # the side-by-side table's data


def test_a_network_run_is_held_against_its_baseline(tmp_path):
    first = tmp_path / "first"
    assert _cli("run", str(BEAM), "--out", str(first), "--no-record", *SHORT)[0] == 0
    assert _cli("baseline", "save", str(first), "--to", str(tmp_path / "baselines"))[0] == 0
    code, stdout, stderr = _cli("run", str(BEAM), "--out", str(tmp_path / "again"), "--no-record", "--baseline", str(tmp_path / "baselines"), *SHORT)
    assert code == 0, stderr
    doc = json.loads((tmp_path / "again" / "metrics.json").read_text())
    assert doc["baseline"]["passed"] is True and (tmp_path / "again" / "baseline.json").exists()
    code, _, stderr = _cli(
        "run", str(BEAM), "--out", str(tmp_path / "moved"), "--no-record", "--baseline", str(tmp_path / "baselines"), *SHORT,
        "--set", "rig.springs.rear.volume0='1.0 L'",
    )  # fmt: skip
    assert code == 1  # a rig change leaves the tubes


def test_a_ride_file_plays_on_every_post_the_delayed_ones_later(tmp_path):
    """A ride file (its velocity a gradient over the times given) on the four-post rig: the rear posts play it 0.18 s
    (the wheelbase delay) after the front ones, held at its first value until then; it was refused as 'velocity is not
    finite' (the delayed posts' clamped times repeated t = 0)."""
    t = np.arange(0, 12.0, 0.001)
    ride = tmp_path / "ride.csv"
    np.savetxt(ride, np.column_stack([t, 0.005 * np.sin(2 * np.pi * 1.3 * t + 0.4)]), delimiter=",", header="time_s,displacement_m", comments="")
    run = twin.run_scenario(ROAD, overrides={"duration": "10 s", "excitation": {"type": "ride_file", "path": str(ride)}}, plots=False)
    assert run.status == "completed"
    ch = run.result.channels
    front, rear, s = ch["xd_cmd_front_left_m"], ch["xd_cmd_rear_left_m"], ch["t_s"]
    np.testing.assert_allclose(front, 0.005 * np.sin(2 * np.pi * 1.3 * s + 0.4), rtol=0, atol=1e-12)
    late = s >= 0.18
    np.testing.assert_allclose(rear[late], np.interp(s[late] - 0.18, s, front), rtol=0, atol=1e-12)
    assert np.all(rear[~late] == front[0]) and np.all(ch["xd_cmd_rear_right_m"] == rear)
