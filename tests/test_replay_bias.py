"""Offsets and time shifts found rather than guessed (issue 27 items 3 and 5): the replay's bias per channel and the
warning when it dominates, R², a constant channel's defined scores, the lag per channel and ``--align``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.test_rig_description import _cli
from twin.measured.replay import lag, scores

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "examples" / "records" / "synthetic_sweep.csv"
MAP = ROOT / "examples" / "records" / "synthetic.map.toml"


def test_lag_finds_a_shift_between_samples():
    rate = 1000.0
    t = np.arange(0, 10, 1 / rate)
    twin = np.sin(2 * np.pi * 1.3 * t) + 0.3 * np.sin(2 * np.pi * 3.1 * t)
    late = np.sin(2 * np.pi * 1.3 * (t - 0.0123)) + 0.3 * np.sin(2 * np.pi * 3.1 * (t - 0.0123))
    assert lag(twin, late, rate) == pytest.approx(0.0123, abs=2e-4)
    assert lag(twin, twin, rate) == pytest.approx(0.0, abs=1e-9)


def test_a_constant_channel_has_defined_scores_and_an_offset_is_all_bias():
    t = np.arange(0, 2, 0.001)
    twin = {"t_s": t, "valve_voltage_v": np.full(t.size, 6.0), "xs_m": np.sin(t) + 0.01}
    measured = {"t_s": t, "valve_voltage_v": np.full(t.size, 6.1), "xs_m": np.sin(t)}
    table = scores(twin, measured, 1000.0)
    volts = table["valve_voltage_v"]
    assert volts["constant"] and volts["nrmse"] is None and volts["r2"] is None
    assert volts["rms_error"] == pytest.approx(0.1) and volts["bias"] == pytest.approx(-0.1)
    assert table["xs_m"]["bias_share"] == pytest.approx(1.0) and table["xs_m"]["bias"] == pytest.approx(0.01)


def _record_with(tmp_path: Path, volts_offset: float) -> Path:
    lines, out, header = RECORD.read_text().splitlines(), [], None
    for line in lines:
        if line.startswith("#") or header is None:
            if not line.startswith("#"):
                header = [c.strip() for c in line.split(",")]
            out.append(line)
            continue
        cells = line.split(",")
        i = next(k for k, h in enumerate(header) if h.startswith("Xs_sensor"))
        cells[i] = repr(float(cells[i]) + volts_offset)
        out.append(",".join(cells))
    path = tmp_path / "record.csv"
    path.write_text("\n".join(out) + "\n")
    return path


def test_an_unknown_transducer_offset_is_reported_as_a_bias_that_dominates(tmp_path):
    code, _, err = _cli("replay", str(_record_with(tmp_path, 0.05)), "--map", str(MAP), "--out", str(tmp_path / "r"))
    assert code == 0, err
    xs = json.loads((tmp_path / "r" / "replay.json").read_text())["metrics"]["xs_m"]
    assert xs["bias"] == pytest.approx(-0.05 / (0.2 / 0.0254), rel=0.05)  # 0.05 V at 0.2 V/in: 6.35 mm, the twin below it
    assert xs["correlation"] > 0.99 and xs["bias_share"] > 0.95
    assert "xs_m: the mean error" in err and "an offset" in err


def test_a_channel_logged_late_is_found_and_align_replays_it_in_time(tmp_path):
    shifted = tmp_path / "late.map.toml"
    shifted.write_text(MAP.read_text().replace("[channels.xs]", '[channels.xs]\ntime_shift = "-30 ms"'))  # xs appears 30 ms late
    _cli("replay", str(RECORD), "--map", str(MAP), "--out", str(tmp_path / "plain"))
    code, _, err = _cli("replay", str(RECORD), "--map", str(shifted), "--out", str(tmp_path / "late"))
    assert code == 0, err
    plain = json.loads((tmp_path / "plain" / "replay.json").read_text())["metrics"]["xs_m"]
    late = json.loads((tmp_path / "late" / "replay.json").read_text())["metrics"]["xs_m"]
    assert late["lag_s"] - plain["lag_s"] == pytest.approx(0.030, abs=0.002)  # what the map added, beside the twin's own phase lag
    code, out, err = _cli("replay", str(RECORD), "--map", str(shifted), "--out", str(tmp_path / "aligned"), "--align")
    assert code == 0, err
    aligned = json.loads((tmp_path / "aligned" / "replay.json").read_text())
    assert aligned["aligned_s"]["xs"] == pytest.approx(late["lag_s"], abs=1e-6)
    assert aligned["metrics"]["xs_m"]["nrmse"] < 0.3 * late["nrmse"] and abs(aligned["metrics"]["xs_m"]["lag_s"]) < 0.002
    assert "aligned (added to each channel's time_shift): xs +" in out
