"""The sliding-mode law's stability region on the linearized twin (issue 26 item 5, thesis future work 5)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.test_rig_description import _cli
from twin.analysis.smc_stability import edge, linear_carrier, spectral_radius
from twin.control.smc import SlidingModeLaw
from twin.rig.params import RigParams


def _continuous_stable(carrier, law: SlidingModeLaw) -> bool:
    """The loop with exact states, not sampled: stable when every eigenvalue of the closed-loop matrix has Re < 0."""
    g = np.array([-(law.k_r + law.rho * law.m / law.phi), law.mass * law.m - law.rho / law.phi])
    velocity = np.zeros_like(carrier.c)
    velocity[1] = 1.0  # the state vs
    closed = carrier.a + np.outer(carrier.b, g[0] * carrier.c + g[1] * velocity)
    return bool(np.max(np.linalg.eigvals(closed).real) < 0.0)


def test_sampled_fast_with_a_wide_filter_the_region_is_the_continuous_loops():
    carrier = linear_carrier(RigParams(), 9.0)  # the valve open: the stiffness below K_r gives a lower edge of m
    law = SlidingModeLaw()
    low = edge(carrier, law, 20000.0, 4000.0, "m", 0.8)
    assert 0.0 < low < law.m
    assert _continuous_stable(carrier, SlidingModeLaw(m=low * 1.02)) and not _continuous_stable(carrier, SlidingModeLaw(m=low * 0.98))


def test_the_edges_the_command_reports_separate_stable_from_unstable(tmp_path):
    code, out, err = _cli("design", "smc", "--out", str(tmp_path), "--velocity-bandwidth", "100", "--check-seconds", "0")
    assert code == 0, err
    doc = json.loads((tmp_path / "smc_stability.json").read_text())
    assert doc["shipped_stable"] and doc["shipped_spectral_radius"] < 1.0
    carrier = linear_carrier(RigParams(), 6.0)
    up = doc["edges"]["m_up"]
    assert (
        spectral_radius(carrier, SlidingModeLaw(m=0.99 * up), 1000.0, 100.0)
        < 1.0
        < spectral_radius(carrier, SlidingModeLaw(m=1.01 * up), 1000.0, 100.0)
    )
    rate = doc["edges"]["rate_down"]
    assert spectral_radius(carrier, SlidingModeLaw(), 1.01 * rate, 100.0) < 1.0 < spectral_radius(carrier, SlidingModeLaw(), 0.99 * rate, 100.0)
    assert doc["margin_factor"] == pytest.approx(
        min(up / 200.0, 0.05 / doc["edges"]["phi_down"], 200.0 / doc["edges"]["m_down"], doc["edges"]["phi_up"] / 0.05)
    )
    assert "margin (the nearest edge, as a factor)" in out and (tmp_path / "smc_stability.png").stat().st_size > 20_000


def test_with_the_hybrids_20_hz_filter_the_shipped_point_is_outside_and_the_nearest_stable_point_is_named(tmp_path):
    code, out, err = _cli("design", "smc", "--out", str(tmp_path), "--check-seconds", "0")
    assert code == 0, err
    doc = json.loads((tmp_path / "smc_stability.json").read_text())
    assert not doc["shipped_stable"] and doc["shipped_spectral_radius"] > 1.0
    nearest = doc["nearest_stable"]
    assert spectral_radius(linear_carrier(RigParams(), 6.0), SlidingModeLaw(m=nearest["m"], phi=nearest["phi"]), 1000.0, 20.0) < 1.0
    assert "NOT stable" in out


def test_a_short_nonlinear_check_settles_inside_it():
    """Found by tests/test_docs_commands.py (issue 28 item 9): ``twin design smc --check-seconds 1`` ended in
    'settle_time: expected less than duration' (exit 2), the default scenario settling 5 s; any length runs now."""
    from types import SimpleNamespace

    from twin.analysis.smc_report import CHECKS, _nonlinear_checks

    rows = _nonlinear_checks(20.0, 1.0, SimpleNamespace(radius={}), lambda line: None)
    assert [row["what"] for row in rows] == [what for what, _, _ in CHECKS]
    assert all(math.isfinite(row["rms_xs_m"]) for row in rows if row["status"] == "completed")  # half a second settled, half measured
