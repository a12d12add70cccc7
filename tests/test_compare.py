"""twin compare: controller specs, side-by-side runs, the Fig. 7.23 frequency set."""

from __future__ import annotations

import pytest

from tests.conftest import make_scenario
from twin import compare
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
    assert compare.parse_controller(spec) == table


def test_bad_controller_spec_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="closed takes key=value"):
        compare.parse_controller("closed:7")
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
    from twin.params import RigParams
    from twin.scenario import load_dict

    for choice in (False, True):
        base = load_dict(BASE, calibration=choice)
        expected = RigParams.build({}, calibration=choice).valve.discharge_coefficient
        for v in compare.variants(base, ["closed", "fixed:7V"], True):
            assert v.loaded.calibration is choice and v.loaded.scenario.rig.valve.discharge_coefficient == expected
    assert RigParams.build({}, calibration=False).valve.discharge_coefficient != RigParams.build({}, calibration=True).valve.discharge_coefficient
