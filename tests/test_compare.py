"""twin compare: controller specs, side-by-side runs, the Fig. 7.23 frequency set."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from tests.conftest import make_scenario
from twin import compare
from twin.cli import main
from twin.control import specs
from twin.scenario import ScenarioError

BASE = {"duration": 1.0, "excitation": {"type": "sine", "amplitude": "0.2 in", "frequency": "11 rad/s"}}


@pytest.mark.parametrize(
    "spec, table",
    [
        ("closed", {"type": "closed"}),
        ("fixed:7V", {"type": "fixed", "voltage": "7V"}),
        ("fixed:6.5", {"type": "fixed", "voltage": 6.5}),
        ("skyhook:continuous", {"type": "skyhook", "mode": "continuous"}),
        ("hybrid:1", {"type": "hybrid", "mapping": 1}),
        ("hybrid:mapping=1+m=100", {"type": "hybrid", "mapping": 1, "m": 100.0}),
    ],
)
def test_parse_controller(spec, table):
    assert specs.parse_controller(spec) == table


def test_bad_controller_spec_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="closed takes key=value"):
        specs.parse_controller("closed:7")
    with pytest.raises(ScenarioError, match="controller"):
        compare.variants(make_scenario(BASE), ["fixed:12V"], False)  # 12 V is out of the driver's range


def test_compare_runs_each_controller_on_the_same_scenario():
    results = compare.run(make_scenario(BASE), ["closed", "fixed:9V"], workers=1)
    (v1, closed), (v2, open_) = results
    assert (v1.label, v2.label) == ("closed", "fixed:9V")
    assert closed["rms_xd_m"] == pytest.approx(open_["rms_xd_m"], rel=0.02)  # same base motion
    assert closed["valve_voltage_mean_v"] == 0.0 and open_["valve_voltage_mean_v"] == pytest.approx(9.0)
    text = compare.table(results)
    assert "RMS Xs [mm]" in text and "fixed:9V" in text


def test_frequency_set_is_the_thesis_7_3_1_sines(tmp_path):
    todo = compare.variants(make_scenario(BASE), ["closed", "hybrid"], True)
    assert [v.frequency for v in todo[:6]] == [5.0, 8.5, 11.0, 14.1, 25.0, 30.0]
    assert all(v.loaded.raw["excitation"]["amplitude"] == "1 in" for v in todo)
    fake = [
        (v, {"rms_xs_m": 0.01 * (i + 1), "rms_xd_m": 0.018, "bumpstop_hits": i % 2, "status": "completed", "events": []}) for i, v in enumerate(todo)
    ]
    compare.plot_frequencies(fake, tmp_path / "f.png")
    assert (tmp_path / "f.png").stat().st_size > 10_000
    assert "RMS Xs hybrid" in compare.frequency_table(fake)


def test_frequency_table_keeps_long_controller_labels_apart():
    todo = compare.variants(make_scenario(BASE), ["hybrid:1", "hybrid:2", "skyhook:continuous"], True)
    fake = [(v, {"rms_xs_m": 0.01, "rms_xd_m": 0.018, "bumpstop_hits": 0, "status": "completed", "events": []}) for v in todo]
    rows = [line.split()[2] for line in compare.frequency_table(fake).splitlines() if line.strip().startswith("RMS Xs")]
    assert rows == ["hybrid:1", "hybrid:2", "skyhook:continuous"]


def test_variants_keep_the_base_scenario_s_calibration_choice():
    """Built-in parameters chosen for the base scenario stay built-in in every variant, whatever the environment says."""
    from twin.rig.params import RigParams
    from twin.scenario import load_dict

    for choice in (False, True):
        base = load_dict(BASE, calibration=choice)
        expected = RigParams.build({}, calibration=choice).valve.discharge_coefficient
        for v in compare.variants(base, ["closed", "fixed:7V"], True):
            assert v.loaded.calibration is choice and v.loaded.scenario.rig.valve.discharge_coefficient == expected
    assert RigParams.build({}, calibration=False).valve.discharge_coefficient != RigParams.build({}, calibration=True).valve.discharge_coefficient


# --------------------------------------------------------------------------- --frequencies LIST, the crossover, --record
def test_a_frequency_list_in_rad_s_or_with_units():
    assert compare.parse_frequencies("14.1, 5,2 Hz") == pytest.approx((5.0, 4 * math.pi, 14.1))
    assert compare.parse_frequencies("11,11 rad/s") == (11.0,)
    for bad in ("", "5,,8", "abc", "-3", "0", "2 V", "inf", ",".join(["5"] * 61)):
        with pytest.raises(ScenarioError, match="--frequencies"):
            compare.parse_frequencies(bad)


@pytest.mark.parametrize("argv", [["--frequencies", "5,abc"], ["--frequencies", "2 V"], ["--frequencies", "--crossover-points", "-1"]])
def test_bad_frequency_options_are_one_line_exit_2(argv, tmp_path, capsys):
    (tmp_path / "s.toml").write_text(COMPARE_BASE)
    try:
        code = main(["compare", str(tmp_path / "s.toml"), *argv, "--out", str(tmp_path / "out")])
    except SystemExit as stop:  # argparse's own errors (a bad --crossover-points) exit from parse_args
        code = stop.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def _fake(frequencies: list[float], ratios: dict[str, list[float]]) -> list:
    todo = compare.variants(make_scenario(BASE), list(ratios), frequencies)
    return [(v, {"isolation_ratio": ratios[v.label][frequencies.index(v.frequency)], "rms_xs_m": 0.01, "rms_xd_m": 0.018}) for v in todo]


def test_points_are_added_where_the_isolation_ratio_crosses_1():
    results = _fake([5.0, 11.0, 14.1, 25.0], {"closed": [1.3, 2.8, 2.6, 0.3], "fixed:7V": [1.3, 2.4, 0.8, 0.4]})
    added = compare.crossover_frequencies(results, 3)
    # closed crosses between 14.1 and 25, fixed:7V between 11 and 14.1: three points in each gap, 3 significant digits
    assert len(added) == 6 and all(11.0 < w < 14.1 for w in added[:3]) and all(14.1 < w < 25.0 for w in added[3:])
    assert added[3:] == (16.8, 19.6, 22.3)
    assert compare.crossovers(results, "closed") == pytest.approx([14.1 + 10.9 * 1.6 / 2.3])
    assert compare.crossover_frequencies(results, 0) == () and compare.crossover_frequencies(_fake([5.0], {"closed": [2.0]}), 3) == ()


# 1 in sines of a closed valve, 20 s each, recorded at 100 Hz: 14.1 rad/s above RMS Xd, 25 rad/s below it
COMPARE_BASE = (
    'name = "cmp"\nduration = "1 s"\nseed = 1\n[excitation]\ntype = "sine"\namplitude = "0.3 in"\nfrequency = "11 rad/s"\n'
    '[controller]\ntype = "closed"\n[record]\nrate = "100 Hz"\ngroups = ["displacements"]\n'
)


def test_cli_compare_custom_frequencies_densified_and_recorded(tmp_path, capsys):
    (tmp_path / "s.toml").write_text(COMPARE_BASE)
    out = tmp_path / "out"
    argv = ["compare", str(tmp_path / "s.toml"), "--controllers", "closed", "--frequencies", "14.1,3.98 Hz", "--crossover-points", "1"]
    code = main([*argv, "--record", "--workers", "1", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    rows = list(csv.DictReader((out / "compare.csv").open()))
    ws = [float(r["frequency_rad_s"]) for r in rows]
    assert ws == pytest.approx([14.1, 19.6, 3.98 * 2 * math.pi]) and [r["added_near_crossover"] for r in rows] == ["False", "True", "False"]
    assert float(rows[0]["isolation_ratio"]) > 1 > float(rows[2]["isolation_ratio"])
    assert "closed: RMS Xs = RMS Xd (isolation starts or ends) at" in printed and "19.6" in printed.splitlines()[1]
    assert (out / "rms_vs_frequency.png").stat().st_size > 30_000
    folders = sorted(p.name for p in (out / "runs").iterdir())
    assert folders == ["closed-14.1rad_s", "closed-19.6rad_s", "closed-25.0071rad_s"]
    for r in rows:
        run = Path(r["run_folder"])
        assert run.parent == out / "runs" and (run / "metrics.json").is_file() and (run / "recording.rrd").stat().st_size > 10_000
        assert (run / "summary.png").stat().st_size > 10_000 and (run / "log.mcap").is_file()
        assert json.loads((run / "metrics.json").read_text())["rms_xs_m"] == pytest.approx(float(r["rms_xs_m"]))


def test_a_variant_takes_the_name_its_label_gives_it():
    """Issue 28 item 1: +label=NAME names a variant in the table, the files and the pictures instead of its whole spec."""
    from twin.compare import variants
    from twin.control.specs import parse_controller
    from twin.scenario import ScenarioError, load

    assert parse_controller("closed+label=shut") == {"type": "closed", "label": "shut"}
    base = load(Path(__file__).resolve().parent.parent / "scenarios" / "default.toml", ["duration='2 s'", "settle_time=0"])
    specs = ["closed+label=shut", "fixed:7V", "python:examples/controllers/skyhook_plugin.py:SkyhookPlugin+c_sky=1500+label=sky plugin"]
    found = variants(base, specs, False)
    assert [v.label for v in found] == ["shut", "fixed:7V", "sky plugin"]
    assert found[2].loaded.scenario.controller.params == {"c_sky": 1500.0}  # the label is not a parameter of the law
    with pytest.raises(ScenarioError, match="two variants are labelled 'same'"):
        variants(base, ["closed+label=same", "fixed:7V+label=same"], False)
