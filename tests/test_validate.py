"""``twin validate --quick``: the validation report on a small subset, with the calibrated parameter set."""

from __future__ import annotations

import re

import pytest

from twin.cli import main
from twin.rig.params import calibrated_file

pytestmark = pytest.mark.slow  # the quick report takes tens of seconds (run with -m slow)


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    if not calibrated_file():
        pytest.skip("no twin/data/calibrated.toml (run `twin calibrate`)")
    out = tmp_path_factory.mktemp("validation")
    code = main(["validate", "--quick", "--out", str(out), "--progress", "off", "--calibration", "on"])
    return code, out, (out / "report.md").read_text()


def test_quick_validation_writes_every_row_and_its_figures(quick_report):
    code, out, text = quick_report
    rows = re.findall(r"^\| (\d+) \| [^\d|]", text, flags=re.M)  # the summary table (other tables start with numbers)
    assert [int(r) for r in rows] == list(range(1, 12))  # the eleven §3.4 rows
    for png in ("static_stiffness.png", "dynamic_stiffness.png", "steps_physical.png", "sysid_maps_physical.png", "sysid_bode_physical.png"):
        assert (out / png).stat().st_size > 10_000
    assert "Parameters: calibrated" in text
    assert "## The default job beside the passive valves" in text and (out / "default_job.csv").is_file()  # issue 28 item 6
    assert ("FAIL" in text) == ("## Why rows fail\n\nNo row fails." not in text)


ROWS = (
    "static_closed",
    "static_open",
    "static_analytic",
    "step_wn",
    "step_c",
    "sysid_wn_range",
    "sysid_wn_voltage",
    "sysid_wn_amplitude",
    "sysid_zeta_range",
    "sysid_coverage",
    "closed_loop",
)


# Rows the calibrated physical model does not meet yet, with the understood reason (validation/report.md):
# strict, so the suite notices the day they pass.
NOT_YET = {
    "closed_loop": "at 1 in no valve setting damps 11-14.1 rad/s enough to stay inside the stroke (relaxation-isolator bound; Appendix D damping not reached)",
    "sysid_wn_amplitude": (
        "the quick subset's two voltages cannot show a rise at most voltages (one of two rises); the full grid's 13 do "
        "(62 %, validation/report.md), weakly: the calibrated valve path is nearly linear"
    ),
}


@pytest.mark.parametrize("key", [pytest.param(k, marks=pytest.mark.xfail(reason=NOT_YET[k], strict=True)) if k in NOT_YET else k for k in ROWS])
def test_quick_validation_physical_row_passes(quick_report, key):
    code, out, text = quick_report
    why = [line for line in text.splitlines() if line.startswith("* **") and f" {key}, `physical`" in line]
    assert not why, why[0]


def test_quick_validation_exit_code_says_whether_a_physical_row_fails(quick_report):
    code, out, text = quick_report
    failing = [line for line in text.splitlines() if line.startswith("* **") and "`physical`" in line]
    assert code == (1 if failing else 0)


def test_stroke_demand_without_stops_grows_as_the_valve_closes(quick_report):
    """Row 11's diagnostic: at the closed-valve resonance a 1 in sine needs more than the +-2 in stroke shut
    (the thesis's closed valve hit the stops), and opening the valve path lowers the demand at 11 rad/s."""
    code, out, text = quick_report
    import csv

    rows = list(csv.DictReader((out / "stroke_demand.csv").open()))
    at_11 = {float(r["voltage"]): float(r["max_abs_xr_in"]) for r in rows if float(r["frequency"]) == 11.0}
    assert at_11[0.0] > 2.0
    volts = sorted(at_11)
    assert all(at_11[a] > at_11[b] for a, b in zip(volts, volts[1:]))
    assert "Stroke a 1 in sine needs" in text


def test_inside_the_calibrated_amplitudes_the_hybrid_keeps_11_rads_inside_the_stroke(quick_report):
    """Row 11's other diagnostic: at 0.5 and 0.7 in (inside the 0.2-0.7 in swept sines the valve path is fitted to)
    the closed valve still hits the stops at its 11 rad/s resonance and the hybrid controller does not."""
    code, out, text = quick_report
    import csv

    rows = list(csv.DictReader((out / "closed_loop_smaller.csv").open()))
    at_11 = {(float(r["amplitude_in"]), r["controller"]): r for r in rows if float(r["frequency"]) == 11.0}
    assert {a for a, _ in at_11} == {0.5, 0.7}
    for a in (0.5, 0.7):
        assert at_11[(a, "closed")]["status"] == at_11[(a, "hybrid")]["status"] == "completed"
        assert int(at_11[(a, "closed")]["bumpstop_hits"]) > 0
        assert int(at_11[(a, "hybrid")]["bumpstop_hits"]) == 0
    assert "The same comparison at 0.5 and 0.7 in" in text
