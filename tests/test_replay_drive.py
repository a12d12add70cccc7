"""Issue 27 items 2 and 6: the replay's base follows the record (drive iteration), so a fit on noise-free records is
unbiased; replay.png shows the error under each channel and, for a swept record, Xs/Xd against frequency."""

from __future__ import annotations

import dataclasses
import json

import pytest

import twin.measured.synth as synth
from tests.test_fit import step, sweep
from twin.cli import main
from twin.measured import load_map
from twin.measured.fit import Z95, fit
from twin.measured.replay import replay


@pytest.fixture(scope="module")
def noise_free(tmp_path_factory):
    """A 3 s swept sine, a 3 s step and an 8 s swept sine (long enough for Welch estimates of Xs/Xd at a resolution of
    0.5 Hz) of the perturbed rig, logged without sensor noise, and the true values."""
    folder = tmp_path_factory.mktemp("noise_free")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(synth, "SENSORS", tuple(dataclasses.replace(s, noise=0.0) for s in synth.SENSORS))
        for name, text in (("sweep", sweep(3.0)), ("step", step(3.0)), ("sweep8", sweep(8.0))):
            synth.make_records(text, folder, name=name, formats=("csv",))
    truth = json.loads((folder / "synthetic_step.truth.json").read_text())["parameters"]
    return folder, truth


def test_one_pass_of_drive_iteration_makes_the_base_follow_the_record(noise_free):
    """Played as the command, the measured motion comes back 7-10 um RMS short (the servo's stiffness gives way to the
    table's inertia and the spring's force); one pass leaves under 1 um, and the carrier's error drops with it."""
    folder, truth = noise_free
    channel_map, true = load_map(folder / "synthetic.map.toml"), [f"{k}={v!r}" for k, v in truth.items()]
    plain = replay(folder / "synthetic_sweep.csv", channel_map, overrides=true, drive_passes=0)
    tracked = replay(folder / "synthetic_sweep.csv", channel_map, overrides=true)
    before, after = plain.document["drive"]["tracking_rms_m"]["xd_m"], tracked.document["drive"]["tracking_rms_m"]["xd_m"]
    assert plain.document["drive"]["passes"] == 0 and len(before) == 1 and 3e-6 < before[0] < 3e-5, before
    assert tracked.document["drive"]["passes"] == 1 and after[0] == pytest.approx(before[0]) and after[-1] < 1e-6, after
    assert tracked.scores["xs_m"]["rms_error"] < 0.1 * plain.scores["xs_m"]["rms_error"], (tracked.scores["xs_m"], plain.scores["xs_m"])
    assert tracked.scores["xs_m"]["rms_error"] < 1e-6  # the twin at its own parameters: what is left is the logger's resampling


def test_a_fit_on_noise_free_records_is_unbiased(noise_free):
    """Without the drive iteration this fit came out 0.8 % high (the tracking error read as damping); now within 0.2 %."""
    folder, truth = noise_free
    others = [f"{k}={v!r}" for k, v in truth.items() if k != "rig.spring.bag_damping"]
    result = fit(
        [folder / "synthetic_step.csv", folder / "synthetic_sweep.csv"],
        load_map(folder / "synthetic.map.toml"),
        "rig.spring.bag_damping",
        overrides=others,
        workers=1,
    )
    assert result.x[0] == pytest.approx(truth["rig.spring.bag_damping"], rel=2e-3)


def test_replay_png_has_an_error_row_per_channel_and_the_transmissibility_of_a_sweep(noise_free, tmp_path, monkeypatch):
    folder, _ = noise_free
    figures = {}

    def keep(fig, path, **_):
        figures[path.parent.name] = [(ax.get_ylabel(), ax.get_xlabel()) for ax in fig.axes]

    monkeypatch.setattr("twin.measured.replay_plot.save_figure", keep)
    channel_map = load_map(folder / "synthetic.map.toml")
    for name in ("sweep8", "step"):
        replay(folder / f"synthetic_{name}.csv", channel_map, out=tmp_path / name)
    sweep_axes, step_axes = figures["sweep8"], figures["step"]
    assert [y for y, _ in sweep_axes[:8:2]] == ["base Xd [mm]", "carrier Xs [mm]", "[kPa]", "valve voltage [V]"]
    assert [y for y, _ in sweep_axes[1:8:2]] == ["error [mm]", "error [mm]", "error [kPa]", "error [V]"]
    assert sweep_axes[8:] == [("|Xs/Xd| [-]", ""), ("phase of Xs/Xd [deg]", "frequency [Hz]")]
    assert len(step_axes) == 8  # a step's power sits below the band its Welch segments find coherent: no transmissibility drawn


def test_cli_drive_passes(noise_free, tmp_path, capsys):
    folder, _ = noise_free
    args = ["replay", str(folder / "synthetic_step.csv"), "--map", str(folder / "synthetic.map.toml"), "--progress", "off"]
    assert main([*args, "--out", str(tmp_path / "none"), "--drive-passes", "0"]) == 0
    assert "the measured motion as the command" in capsys.readouterr().out
    assert main([*args, "--out", str(tmp_path / "two"), "--drive-passes", "2"]) == 0
    out = capsys.readouterr().out
    assert "after 2 passes of drive iteration" in out and " µm" in out
    assert len(json.loads((tmp_path / "two" / "replay.json").read_text())["drive"]["tracking_rms_m"]["xd_m"]) == 3
    with pytest.raises(SystemExit) as stop:
        main([*args, "--drive-passes", "-1"])
    assert stop.value.code == 2 and "--drive-passes: expected a whole number of passes, 0 or more; got '-1'" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()


def test_fit_json_states_the_interval_and_the_method(noise_free, tmp_path):
    folder, truth = noise_free
    others = [f"--set={k}={v!r}" for k, v in truth.items() if k != "rig.spring.bag_damping"]
    out = tmp_path / "fit"
    args = ["fit", str(folder / "synthetic_step.csv"), "--map", str(folder / "synthetic.map.toml"), "--params", "rig.spring.bag_damping"]
    assert main([*args, *others, "--out", str(out), "--progress", "off", "--max-evaluations", "8"]) == 0
    report = json.loads((out / "fit.json").read_text())
    entry = report["parameters"]["rig.spring.bag_damping"]
    low, high = entry["interval_95"]
    assert (low + high) / 2 == pytest.approx(entry["value"]) and (high - low) / 2 == pytest.approx(Z95 * entry["standard_error"])
    assert "correlation time" in report["standard_error_method"] and "test_fit_coverage" in report["standard_error_method"]
    assert "standard_error_method" in (out / "parameters.toml").read_text()


def test_a_transducers_zero_is_fitted_as_map_xs_offset(tmp_path, capsys):
    """Issue 27 item 3: the carrier transducer's zero 0.05 V off in the map (6.35 mm at 0.2 V/in, the issue's case) is found
    by --params map.xs.offset, fitted beside the bag damping, and printed as the line to write into the map."""
    for name, text in (("sweep", sweep(3.0)), ("step", step(3.0))):
        synth.make_records(text, tmp_path, name=name, formats=("csv",))
    truth = json.loads((tmp_path / "synthetic_step.truth.json").read_text())["parameters"]
    wrong = tmp_path / "wrong.map.toml"
    wrong.write_text((tmp_path / "synthetic.map.toml").read_text().replace('offset = "0.1 V"', 'offset = "0.15 V"', 1))
    assert wrong.read_text() != (tmp_path / "synthetic.map.toml").read_text()
    others = [f"--set={k}={v!r}" for k, v in truth.items() if k != "rig.spring.bag_damping"]
    out = tmp_path / "fit"
    records = [str(tmp_path / "synthetic_step.csv"), str(tmp_path / "synthetic_sweep.csv")]
    code = main(
        ["fit", *records, "--map", str(wrong), "--params", "rig.spring.bag_damping,map.xs.offset", *others, "--out", str(out), "--progress", "off"]
    )
    assert code == 0
    report = json.loads((out / "fit.json").read_text())["parameters"]
    offset = report["map.xs.offset"]
    assert offset["unit"] == "V" and offset["start"] == pytest.approx(0.15)
    assert offset["value"] == pytest.approx(0.1, abs=0.002) and abs(offset["value"] - 0.1) < Z95 * offset["standard_error"] + 1e-4, offset
    assert report["rig.spring.bag_damping"]["value"] == pytest.approx(truth["rig.spring.bag_damping"], rel=0.05)
    printed = capsys.readouterr().out
    assert f"the record's zero, found: write into {wrong}: [channels.xs] offset = \"0.1" in printed
    parameters = (out / "parameters.toml").read_text()
    assert "map_offsets" in parameters and "[rig.map" not in parameters and "[rig.spring.bag_damping]" in parameters


@pytest.mark.parametrize(
    "params, message",
    [
        ("map.xq.offset", "--params: map.xq.offset: the map has no channel 'xq' (it maps xd, xs"),
        ("map.xd.offset", "--params: map.xd.offset: xd drives the replay"),
        ("map.xs.gain", "--params: map.xs.gain: expected map.<quantity>.offset"),
        ("map.pr.offset", "--params: map.pr.offset: the fit compares xs_m, ps_pa; add the offset's channel to --channels"),
        ("map.xs.offset=0.2 V", "--params: map.xs.offset: expected bounds LOW:HIGH (e.g. map.xs.offset=-0.2 V:0.2 V)"),
        ("map.xs.offset=0.2 V:0.1 V", "--params: map.xs.offset: expected LOW < HIGH"),
    ],
)
def test_a_map_offset_that_cannot_be_fitted_is_one_line(noise_free, tmp_path, capsys, params, message):
    folder, _ = noise_free
    args = ["fit", str(folder / "synthetic_step.csv"), "--map", str(folder / "synthetic.map.toml"), "--params", params, "--out", str(tmp_path / "f")]
    assert main([*args, "--progress", "off"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "f").exists()
