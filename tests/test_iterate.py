"""``twin iterate`` (issue 15, item 1): drive-file iteration on the twin reproduces an ISO 8608 class C road as base
motion within 5 % and a quarter car's body motion within 10 %, refuses a target beyond the shaker's stroke in one
line, reports the force limit, and writes the drive (CSV, RPC-III), iterate.json, iterate.png and the playback.

Short targets (12 s, a 20 s identification) keep this fast; the full-length version (20 s, 8 iterations) is slow."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import signal

from twin.cli import main
from twin.excitation.ride_file import _read_ride_file
from twin.iterate import Settings, Unreachable, iterate
from twin.iterate import frf as frf_mod
from twin.iterate.targets import quarter_car, road, write_csv
from twin.measured import load_map, rpc3

FAST = Settings(identify_duration=20.0)


def cli(argv: list[str]) -> int:
    """``twin`` with ``argv``: its exit code (argparse's usage errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return int(stop.code or 0)


def scenario(controller: str) -> str:
    return f'name = "iterate-test"\nduration = "1 s"\n[excitation]\ntype = "none"\n[controller]\n{controller}\nrate = "1 kHz"\n'


@pytest.fixture(scope="module")
def target(tmp_path_factory):
    """A 12 s class C road at 20 m/s (0.5-20 Hz) and a quarter car's body response, as a 200 Hz CSV record, and its map."""
    folder = tmp_path_factory.mktemp("target")
    t, xd = road(12.0, 200.0)
    xs, acc = quarter_car(t, xd)
    write_csv(folder / "road.csv", t, {"Xd [mm]": xd * 1e3, "Xs [mm]": xs * 1e3, "As [m/s^2]": acc}, {"synthetic": "true"})
    (folder / "road.map.toml").write_text('[channels.xd]\nchannel = "Xd"\n[channels.xs]\nchannel = "Xs"\n[channels.as]\nchannel = "As"\n')
    return folder


def test_h1_and_its_inverse_recover_a_known_filter():
    rate, n = 1000.0, 40001
    drive = frf_mod.pink_noise(n, rate, (0.2, 40.0), 0.01, 3, 0.5)
    b, a = signal.butter(2, 20.0, fs=rate)
    response = signal.lfilter(b, a, drive)
    est = frf_mod.estimate(drive, response, rate, frf_mod.segment_length(n))
    _, exact = signal.freqz(b, a, worN=est.f_hz, fs=rate)
    band = (est.f_hz >= 1.0) & (est.f_hz <= 30.0)
    assert est.nperseg == 8192 and est.averages == 8
    assert np.max(np.abs(est.h[band] / exact[band] - 1)) < 0.01
    assert est.coherence[band].min() > 0.999
    inverse = frf_mod.inverse(est, (0.0, 40.0), 1e-4, 0.5)
    recovered = inverse.apply(response, rate)
    inner = slice(2000, n - 2000)
    assert np.sqrt(np.mean((recovered - drive)[inner] ** 2)) / np.sqrt(np.mean(drive[inner] ** 2)) < 0.02


def test_road_as_base_motion_within_5_percent_error_falling(target, tmp_path):
    """Tolerance 0 forces every playback: the first is within 5 %, and the error falls at every one after the first two."""
    result = iterate(
        target / "road.csv",
        load_map(target / "road.map.toml"),
        "xd",
        scenario=scenario('type = "hybrid"\nmapping = 2'),
        settings=Settings(tolerance=0.0, iterations=4, identify_duration=20.0),
    )
    errors = [h["error"] for h in result.history]
    assert len(errors) == 4 and result.verdict == "not converged"
    assert min(errors) <= 0.05 and errors[0] <= 0.05
    assert all(later < earlier for earlier, later in zip(errors[1:], errors[2:])), errors
    assert result.error == pytest.approx(errors[-1])
    doc = result.document
    assert doc["coherence"]["min"] > 0.99 and doc["band_hz"][1] == pytest.approx(20.0, abs=1.0)
    assert doc["inverse"]["epsilon"] == pytest.approx(1e-3 * max(doc["frf"]["magnitude"]) ** 2)


@pytest.mark.parametrize("response, bound", [("xs", 0.10), ("as", 0.10)])
def test_quarter_car_body_response_within_10_percent(target, response, bound):
    result = iterate(
        target / "road.csv",
        load_map(target / "road.map.toml"),
        response,
        scenario=scenario('type = "hybrid"\nmapping = 2'),
        settings=Settings(tolerance=bound, iterations=10, identify_duration=20.0),
    )
    assert result.verdict == "converged" and result.error <= bound, result.history
    assert len(result.history) <= 10


def test_cli_writes_the_drive_files_json_plot_and_playback(target, tmp_path, capsys):
    out = tmp_path / "it"
    code = main(
        ["iterate", str(target / "road.csv"), "--map", str(target / "road.map.toml"), "--response", "xd", "--identify", "20", "--out", str(out)]
    )
    printed = capsys.readouterr().out
    assert code == 0 and "converged" in printed
    doc = json.loads((out / "iterate.json").read_text())
    assert doc["verdict"] == "converged" and doc["error"] <= 0.05 and doc["gain"] == 0.8 and doc["inverse"]["regularization"] == 1e-3
    t, x = _read_ride_file(out / "drive.csv")
    assert t.size == 12001 and np.max(np.abs(x)) == pytest.approx(doc["drive_peak_m"])
    drv = rpc3.read(out / "drive.drv")
    back = drv.channel("xd_cmd").values
    assert drv.metadata["TIME_TYPE"] == "DRIVE" and np.max(np.abs(back - x)) <= np.max(np.abs(x)) / rpc3.INT_FULL_SCALE
    assert (out / "iterate.png").stat().st_size > 20_000
    played = np.load(out / "playback" / "timeseries.npz")
    assert np.max(np.abs(played["xd_cmd_m"] - x)) < 1e-12  # the playback played this drive
    assert json.loads((out / "playback" / "metrics.json").read_text())["status"] == "completed"


def test_a_target_beyond_the_stroke_is_refused_in_one_line(target, tmp_path, capsys):
    (tmp_path / "big.map.toml").write_text('[channels.xd]\nchannel = "Xd"\nscale = 4\n')
    code = main(["iterate", str(target / "road.csv"), "--map", str(tmp_path / "big.map.toml"), "--response", "xd", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "target unreachable: the table motion needs ±" in err and "the shaker has ±3 in" in err


def test_an_unreachable_first_drive_is_refused(target, tmp_path):
    (tmp_path / "big.map.toml").write_text('[channels.xs]\nchannel = "Xs"\nscale = 3\n')
    with pytest.raises(Unreachable, match=r"first drive .* needs ±\d"):
        iterate(target / "road.csv", load_map(tmp_path / "big.map.toml"), "xs", scenario=scenario('type = "fixed"\nvoltage = 9.0'), settings=FAST)


def test_the_force_limit_is_reported(target, capsys, tmp_path):
    result = iterate(
        target / "road.csv",
        load_map(target / "road.map.toml"),
        "xd",
        scenario=scenario('type = "fixed"\nvoltage = 9.0'),
        overrides=["rig.shaker.force_limit='3 kN'"],
        settings=Settings(iterations=1, identify_duration=20.0),
    )
    assert result.history[0]["force_limit_samples"] > 0 and result.history[0]["force_limit_first_s"] is not None


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--response", "xz"], "invalid choice: 'xz'"),
        (["--response", "xd", "--gain", "0"], "expected a number > 0"),
        (["--response", "xd", "--band", "5,1"], "0 <= LO < HI"),
        (["--response", "xd", "--iterations", "0"], "whole number >= 1"),
        (["--response", "xd", "--tolerance", "1.5"], "from 0 to 1"),
        (["--response", "xd", "--gain", "3"], "gain: expected a number in (0, 2]"),
        (["--response", "xd", "--calibration", "no_such_parameters.toml"], "no_such_parameters.toml"),  # a parameter file, as on run
    ],
)
def test_bad_options_are_one_line_exit_2(target, argv, message, capsys):
    code = cli(["iterate", str(target / "road.csv"), "--map", str(target / "road.map.toml"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_bad_target_and_map_are_one_line_exit_2(target, tmp_path, capsys):
    (tmp_path / "noxs.map.toml").write_text('[channels.xd]\nchannel = "Xd"\n')
    (tmp_path / "bad.map.toml").write_text('[channels.xd]\nchannel = "Nope"\n')
    (tmp_path / "typo.map.toml").write_text('[channels.xd]\nchanel = "Xd"\n')
    cases = [
        (tmp_path / "missing.csv", target / "road.map.toml", "xd", "no such record file"),
        (target / "road.csv", tmp_path / "noxs.map.toml", "xs", "channels.xs: expected the response quantity xs mapped"),
        (target / "road.csv", tmp_path / "bad.map.toml", "xd", "Nope"),
        (target / "road.csv", tmp_path / "typo.map.toml", "xd", "chanel"),
        (target / "road.csv", tmp_path / "missing.map.toml", "xd", "missing.map.toml"),
    ]
    for record, mapping, response, message in cases:
        code = main(["iterate", str(record), "--map", str(mapping), "--response", response, "--out", str(tmp_path / "o")])
        err = capsys.readouterr().err
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, (message, err)


@pytest.mark.slow
def test_full_length_road_eight_iterations(tmp_path):
    """The shipped 20 s example, default settings but every one of 8 playbacks: within 5 % at once, falling at every
    playback after the first two until it stalls at the floor the record's end leaves (0.47 % from the 5th on),
    staying within 1 % of it."""
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent / "examples" / "iterate"
    result = iterate(root / "road_c_20ms.csv", load_map(root / "road.map.toml"), "xd", settings=Settings(tolerance=0.0), out=tmp_path / "it")
    errors = [h["error"] for h in result.history]
    assert len(errors) == 8 and errors[0] <= 0.05
    assert all(later < earlier for earlier, later in zip(errors[1:5], errors[2:5])), errors
    assert all(e <= min(errors) * 1.01 for e in errors[5:]), errors  # stalled: within 1 % of the best
    assert errors[-1] < 0.005
