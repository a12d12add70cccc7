"""Issue 28 item 6: the validation report says, measured, what the default job's isolation ratio above 1 is compared with
(twin/analysis/default_job.py: closed, fixed 9 V and hybrid on Table 7.3 case 2 and on an ISO 8608 class C road)."""

from __future__ import annotations

import math

import pytest

from twin.analysis import default_job
from twin.analysis.default_job import JobCase, run_case, summary

DEFAULT = "Table 7.3 case 2 (the default job)"


@pytest.fixture(scope="module")
def rows() -> dict[str, dict]:
    return {c: run_case(JobCase(DEFAULT, c, default_job.QUICK_DURATION)) for c in default_job.CONTROLLERS}


def test_on_the_resonance_the_open_valve_beats_the_hybrid_which_beats_the_closed_valve(rows):
    """Fig. 7.24's comparison (hybrid against closed) holds, and the fully open valve does better than both (15 s, metrics after 5 s)."""
    closed, open_, hybrid = rows["closed"], rows["fixed 9 V"], rows["hybrid"]
    assert all(r["status"] == "completed" for r in rows.values())
    assert closed["bumpstop_hits"] > 0 and hybrid["bumpstop_hits"] == 0 and open_["bumpstop_hits"] == 0
    assert open_["rms_xs_mm"] < hybrid["rms_xs_mm"] < closed["rms_xs_mm"]
    assert open_["rms_as_wk_m_s2"] < hybrid["rms_as_wk_m_s2"] < closed["rms_as_wk_m_s2"]
    assert all(r["isolation_ratio"] > 1 for r in rows.values())  # on the resonance every valve setting amplifies the base


def test_the_summary_is_read_off_the_rows_and_names_a_missing_run(rows):
    (line,) = summary(list(rows.values()))
    best = min(rows.values(), key=lambda r: r["rms_xs_mm"])
    assert line.startswith(f"* {DEFAULT}: the lowest RMS Xs is fixed 9 V's ({best['rms_xs_mm']:.3g} mm")
    assert "the hybrid beats the closed valve" in line
    worse = {**rows["hybrid"], "rms_xs_mm": rows["closed"]["rms_xs_mm"] * 2}
    assert "the hybrid does not beat the closed valve" in summary([rows["closed"], rows["fixed 9 V"], worse])[0]
    failed = {"excitation": DEFAULT, "controller": "hybrid", "status": "error", "stopped_by": "RuntimeError: x", "rms_xs_mm": math.nan}
    assert summary([rows["closed"], rows["fixed 9 V"], failed]) == [f"* {DEFAULT}: no result for hybrid (see the table)."]
