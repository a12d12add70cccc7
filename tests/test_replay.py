"""``twin replay`` (issue 14): a synthetic record replayed on the twin with the true (perturbed) parameters matches
within the sensor noise (NRMSE of Xs and Ps <= 2 %), with the default parameters it matches worse and says so;
bad input is one line and exit 2, and nothing is written outside --out."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.conftest import short_sine
from twin.cli import main
from twin.measured import load_map
from twin.measured.replay import VoltagePlayback, replay
from twin.measured.synth import make_records


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    """A 3 s synthetic CSV record of a 0.3 in, 11 rad/s sine with the valve stepped by a hybrid controller's voltage."""
    folder = tmp_path_factory.mktemp("synthetic")
    scenario = short_sine('type = "hybrid"\nmapping = 2\nrate = "1 kHz"', duration="3 s")
    make_records(scenario, folder, name="sine", formats=("csv",))
    truth = json.loads((folder / "synthetic_sine.truth.json").read_text())
    return folder, [f"{k}={v!r}" for k, v in truth["parameters"].items()]


def test_replay_with_the_true_parameters_is_noise_limited(synthetic, tmp_path):
    folder, true = synthetic
    channel_map = load_map(folder / "synthetic.map.toml")
    exact = replay(folder / "synthetic_sine.csv", channel_map, overrides=true, out=tmp_path / "true")
    default = replay(folder / "synthetic_sine.csv", channel_map)
    assert exact.run.status == "completed" and np.ptp(exact.measured.channels["valve_voltage_v"]) > 1.0  # the valve really moved
    for name in ("xs_m", "ps_pa"):
        assert exact.scores[name]["nrmse"] <= 0.02, (name, exact.scores[name])
        assert exact.scores[name]["correlation"] > 0.99
        assert default.scores[name]["nrmse"] > exact.scores[name]["nrmse"], name
    assert exact.scores["xd_m"]["nrmse"] < 0.005  # the shaker tracks the measured achieved motion (the sensor noise is 0.0005 in)
    document = json.loads((tmp_path / "true" / "replay.json").read_text())
    assert document["record"]["synthetic"] is True and document["mode"].startswith("open loop")
    assert set(document["metrics"]["xs_m"]) == {
        "nrmse", "rms_error", "max_error", "bias", "bias_share", "correlation", "r2", "rms_ratio", "lag_s", "constant", "iso18571"
    }  # fmt: skip
    written = {p.name for p in (tmp_path / "true").iterdir()}
    assert {"replay.png", "measured.csv", "replay_xd.csv", "metrics.json", "timeseries.npz"} <= written
    assert not {"replay.rrd", "replay.mcap", "recording.rrd"} & written  # the recordings only with record=True (tests/test_overlay.py)


def test_voltage_playback_plays_the_sequence_and_holds_the_last():
    playback = VoltagePlayback(1000.0, np.array([1.0, 2.0, 3.0]))
    assert [playback.update(k / 1000.0, 0.0, 0.0, 0.0) for k in range(5)] == [1.0, 2.0, 3.0, 3.0, 3.0]


def test_cli_replay_writes_only_under_out(synthetic, tmp_path, capsys, monkeypatch):
    folder, _ = synthetic
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "out"
    assert (
        main(["replay", str(folder / "synthetic_sine.csv"), "--map", str(folder / "synthetic.map.toml"), "--out", str(out), "--progress", "off"]) == 0
    )
    printed = capsys.readouterr().out
    assert "xs_m" in printed and "synthetic" in printed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


@pytest.mark.parametrize(
    ("map_text", "parts"),
    [
        ('[channels.xs]\nchannel = "Xs_sensor"\nsensitivity = "0.2 V/in"\n', ("channels.xd", "base motion")),
        ('time_shift = "0.25 s"\n[channels.xd]\nchannel = "Xd_table"\nunit = "in"\n', ("channels.valve_voltage", "open-loop")),
        ('[channels.xd]\nchannel = "Xd_table"\nunit = "psi"\n', ("channels.xd.unit", "unit mismatch")),
        ('[channels.xd]\nchannel = "Xd"\nunit = "in"\n', ("synthetic_sine.csv", "Xd", "no such channel")),
    ],
)
def test_cli_replay_bad_input_is_one_line_exit_2(synthetic, tmp_path, capsys, map_text, parts):
    folder, _ = synthetic
    path = tmp_path / "bad.map.toml"
    path.write_text(map_text)
    out = tmp_path / "out"
    assert main(["replay", str(folder / "synthetic_sine.csv"), "--map", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("twin: error: ") and all(part in err for part in parts), err
    assert not out.exists()


def test_cli_replay_of_a_csv_with_a_repeated_time(synthetic, tmp_path, capsys):
    folder, _ = synthetic
    lines = (folder / "synthetic_sine.csv").read_text().splitlines()
    header = next(i for i, line in enumerate(lines) if not line.startswith("#"))
    lines.insert(header + 100, lines[header + 100])
    bad = tmp_path / "repeated.csv"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["replay", str(bad), "--map", str(folder / "synthetic.map.toml"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "repeated.csv" in err and "repeated time" in err, err
