"""Issue 4's closed-loop checks on the nonlinear twin (physical model, default parameters).

The valve/orifice calibration of the twin (issue 5) is not done: with the
current defaults the 1-inch resonance hits the bump stops at every fixed valve
voltage, 0-10 V, so no valve controller can keep it inside the stroke yet. The
checks that need that authority are marked strict xfail: the day calibration
gives the valve its measured effect they pass, the suite reports it (XPASS is a
failure), and the marks come off.
"""

from __future__ import annotations

import pytest

from tests.conftest import make_scenario
from twin import metrics
from twin.sim import Simulation

CALIBRATION = "valve/orifice calibration (issue 5) pending: at 1 in the twin's valve cannot keep the resonance inside the stroke at any voltage"


def _sine(w: float, controller: dict):
    raw = {"duration": 16.0, "settle_time": 8.0, "seed": 1, "controller": controller,
           "excitation": {"type": "sine", "amplitude": "1 in", "frequency": f"{w} rad/s", "ramp_time": 3.0}}
    result = Simulation(make_scenario(raw)).run(progress=False)
    return result, metrics.compute(result)


def _table_7_3(row: int, controller: dict):
    raw = {"duration": 30.0, "settle_time": 8.0, "seed": 1, "controller": controller,
           "excitation": {"type": "sum_of_sines", "table": "7.3", "row": row, "ramp_time": 2.0}}
    result = Simulation(make_scenario(raw)).run(progress=False)
    return result, metrics.compute(result)


def test_closed_valve_hits_the_stops_at_11_rad_s():
    result, m = _sine(11.0, {"type": "closed"})
    assert result.status == "completed"
    assert m["bumpstop_hits"] > 10


@pytest.mark.xfail(reason=CALIBRATION, strict=True)
def test_hybrid_stays_inside_the_stroke_at_11_rad_s():
    result, m = _sine(11.0, {"type": "hybrid"})
    assert result.status == "completed"
    assert m["bumpstop_hits"] == 0


@pytest.mark.parametrize("w", [pytest.param(14.1, marks=pytest.mark.xfail(reason=CALIBRATION, strict=True)), 25.0])
def test_hybrid_isolates_between_14_and_25_rad_s(w):
    result, m = _sine(w, {"type": "hybrid"})
    assert result.status == "completed"
    assert m["rms_xs_m"] < m["rms_xd_m"]


@pytest.mark.parametrize("row", [1, 2, 3])
def test_skyhook_on_off_beats_the_closed_valve_on_table_7_3(row):
    _, closed = _table_7_3(row, {"type": "closed"})
    _, sky = _table_7_3(row, {"type": "skyhook"})
    assert sky["rms_xs_m"] < closed["rms_xs_m"]
