"""H-infinity design of thesis §5.1: models as printed, synthesis, certification, K(s) of (5.29)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from twin.control import hinf, hinf_design, lti
from twin.control.discrete import DiscreteLTI, tustin
from twin.control.mapping import DampingToVoltage
from twin.design import compare_with_thesis, design_hinf


@pytest.fixture(scope="module")
def design():
    return hinf_design.synthesize()


def _resp(model, w):
    return np.polyval(model[0], 1j * w) / np.polyval(model[1], 1j * w)


def test_thesis_models_are_encoded_as_printed():
    # Eqs. 5.12-5.14, 5.21, 5.28 and §5.1.3, digit for digit
    assert hinf_design.GN == ((-1 / 230,), (1.0, 5.22, 96.43))
    assert hinf_design.GU == ((-2.8 / 230,), (1.0, 5.2, 134.0))
    assert hinf_design.GL == ((-0.75 / 230,), (1.0, 6.0, 109.4))
    assert hinf_design.GD == ((2.74, 131.9), (1.0, 2.74, 131.9))
    assert hinf_design.W1 == ((0.1, 40.61, 5497.0, 248100.0), (1.0, 46.49, 720.3, 3721.0))
    assert hinf_design.W2 == 1 / 287


def test_thesis_controller_is_encoded_coefficient_for_coefficient():
    # Eq. 5.29: N_k(s) and D_k(s) as printed
    assert hinf_design.THESIS_K[0] == (-8.77e4, -3.45e6, -4.3e7, -1.95e8, -9.452e7, 2.23e10, 7.01e11)
    assert hinf_design.THESIS_K[1] == (1.0, 67.73, 2138.0, 4.211e4, 5.677e5, 5.311e6, 3.375e7, 1.13e8)
    # and the state-space realization used at run time reproduces those coefficients
    num, den = lti.transfer_function(hinf_design.thesis_controller())
    np.testing.assert_allclose(num, hinf_design.THESIS_K[0], rtol=1e-9)
    np.testing.assert_allclose(den, hinf_design.THESIS_K[1], rtol=1e-9)
    w = np.array([0.5, 5.0, 11.0, 40.0, 300.0])
    k = hinf_design.thesis_controller()
    np.testing.assert_allclose([lti.frequency_response(k, 1j * x)[0, 0] for x in w], _resp(hinf_design.THESIS_K, w), rtol=1e-9)


def test_w1_is_eq_5_19_with_the_thesis_parameters():
    # W1 = (s/M^(1/n) + wb)^n / (s + wb A^(1/n))^n, n = 3, M = 10, A = 0.015, wb = 2 pi 10 rad/s
    n, big_m, a, wb = 3, 10.0, 0.015, 2 * math.pi * 10
    num = np.poly1d([big_m ** (-1 / n), wb]) ** n
    den = np.poly1d([1.0, wb * a ** (1 / n)]) ** n
    np.testing.assert_allclose(num.coeffs, hinf_design.W1[0], rtol=2e-3)
    np.testing.assert_allclose(den.coeffs, hinf_design.W1[1], rtol=2e-3)


def test_generalized_plant_is_eq_5_5():
    p = hinf_design.generalized_plant()
    assert (p.nstates, p.ninputs, p.noutputs) == (7, 3, 3)
    for w in (0.3, 3.0, 11.34, 60.0, 500.0):
        s = 1j * w
        g, gd, w1 = (_resp(m, np.array([w]))[0] for m in (hinf_design.GN, hinf_design.GD, hinf_design.W1))
        expected = np.array([[w1, -w1 * gd, -w1 * g], [0, 0, hinf_design.W2], [1, -gd, -g]])
        np.testing.assert_allclose(lti.frequency_response(p, s), expected, rtol=1e-9, atol=1e-15)


def test_synthesized_controller_stabilizes_gn_gu_gl(design):
    assert design.order == 7
    for name, model in hinf_design.PLANTS.items():
        loop = lti.feedback_loop(lti.realize(model), design.controller)
        assert np.max(loop.poles().real) < -1.0, name  # with margin: slowest poles at -2.6, -1.7, -2.3 1/s
    # the weighted closed loop itself (its 14 poles)
    assert lti.is_stable(lti.closed_loop(hinf_design.generalized_plant(), design.controller))


def test_weighted_closed_loop_norm_recomputed_is_at_most_gamma(design):
    import control

    cl = lti.closed_loop(hinf_design.generalized_plant(), design.controller)
    sweep, w_peak = lti.sweep_norm(cl)
    ab13dd = lti.hinf_norm(cl)
    via_control = float(control.norm(cl, "inf"))
    for value in (sweep, ab13dd, via_control):
        assert value <= design.gamma * (1 + 1e-3)
    assert sweep == pytest.approx(ab13dd, rel=1e-6)
    assert w_peak == pytest.approx(11.34, abs=0.05)  # the Gd resonance


def test_gamma_is_within_a_tenth_of_a_percent_of_the_pointwise_lower_bound(design):
    assert design.lower_bound == pytest.approx(131.79, abs=0.01)
    assert design.lower_bound <= design.achieved_norm <= design.gamma <= design.lower_bound * 1.001


def test_hinfsyn_gamma_estimate_is_not_achieved_and_is_reported_as_such():
    # control.hinfsyn (SB10AD, JOB = 3) returns a gamma its controller does not reach
    k0, g0, n0 = hinf_design.hinfsyn_check()
    assert g0 < 80.0
    assert n0 == pytest.approx(133.6, abs=0.5)
    assert n0 > g0 * 1.5
    # that controller still stabilizes the nominal loop
    assert np.max(lti.feedback_loop(lti.realize(hinf_design.GN), k0).poles().real) < 0


def test_resynthesis_reproduces_the_thesis_controller():
    """At gamma = 131.84 (0.04 % above the optimum) every printed coefficient is matched,
    except the s^2 term of N_k (which crosses zero near the optimum) and the constant
    term, printed 7.01e11 but 7.0e10 in the re-synthesis (a factor-10 misprint)."""
    d = hinf_design.synthesize(gamma=131.84)
    rows = {(r["polynomial"], r["power"]): r for r in compare_with_thesis(d.controller)}
    for key, row in rows.items():
        if key in (("N", 2), ("N", 0)):
            continue
        assert row["relative_difference"] == pytest.approx(0.0, abs=3e-3), key
    assert rows[("N", 2)]["relative_difference"] == pytest.approx(0.0, abs=0.1)
    assert rows[("N", 0)]["synthesized"] / 7.01e10 == pytest.approx(1.0, abs=5e-3)


def test_thesis_controller_as_printed_and_corrected():
    p = hinf_design.generalized_plant()
    printed = lti.closed_loop(p, hinf_design.thesis_controller(False))
    corrected = lti.closed_loop(p, hinf_design.thesis_controller(True))
    assert lti.is_stable(printed) and lti.is_stable(corrected)
    assert lti.hinf_norm(printed) == pytest.approx(229.0, abs=0.5)  # far from optimal as printed
    assert lti.hinf_norm(corrected) == pytest.approx(131.81, abs=0.01)  # optimal with 7.01e10
    for corrected_k in (False, True):
        for model in hinf_design.PLANTS.values():
            loop = lti.feedback_loop(lti.realize(model), hinf_design.thesis_controller(corrected_k))
            assert np.max(loop.poles().real) < 0


def test_tustin_matches_python_control():
    import control

    k = hinf_design.thesis_controller(True)
    mine = tustin(k.A, k.B, k.C, k.D, 1e-3)
    ref = control.c2d(k, 1e-3, method="tustin")
    for z in (np.exp(1j * 0.001 * 11), np.exp(1j * 0.3), -0.5):
        h_mine = (mine[2] @ np.linalg.solve(z * np.eye(7) - mine[0], mine[1]) + mine[3])[0, 0]
        h_ref = (ref.C @ np.linalg.solve(z * np.eye(7) - ref.A, ref.B) + ref.D)[0, 0]
        assert h_mine == pytest.approx(h_ref, rel=1e-8)


def test_discrete_controller_tracks_the_continuous_one_at_1khz(design):
    block = DiscreteLTI.from_continuous(*design.matrices, 1e-3)
    w = 11.0
    t = np.arange(20000) * 1e-3
    y = np.array([block.step(math.sin(w * tk)) for tk in t])
    expected = lti.frequency_response(design.controller, 1j * w)[0, 0]
    tail = t > 10
    fit = np.linalg.lstsq(np.column_stack([np.sin(w * t[tail]), np.cos(w * t[tail])]), y[tail], rcond=None)[0]
    measured = fit[0] + 1j * fit[1]
    assert abs(measured) == pytest.approx(abs(expected), rel=2e-3)
    assert np.angle(measured / expected) == pytest.approx(0.0, abs=5e-3)


def test_controller_file_round_trip(tmp_path, design):
    path = hinf_design.save_controller(tmp_path / "k.json", design.controller, dt=1e-3, meta={"gamma": design.gamma})
    back = hinf_design.load_controller(path)
    for w in (1.0, 11.0, 100.0):
        assert lti.frequency_response(back, 1j * w)[0, 0] == pytest.approx(lti.frequency_response(design.controller, 1j * w)[0, 0], rel=1e-12)
    assert all(np.array_equal(a, b) for a, b in zip(hinf.controller_matrices(str(path)), lti.abcd(back)))
    with pytest.raises(ValueError, match="not a"):
        (tmp_path / "bad.json").write_text("{}")
        hinf_design.load_controller(tmp_path / "bad.json")


@pytest.mark.slow
def test_design_command_writes_controller_report_and_plots(tmp_path):
    lines: list[str] = []
    assert design_hinf(tmp_path, echo=lines.append) == 0
    for name in (
        "hinf_controller.json",
        "hinf_thesis_controller.json",
        "hinf_thesis_corrected_controller.json",
        "hinf_report.json",
        "hinf_sgd.png",
        "hinf_k.png",
    ):
        assert (tmp_path / name).stat().st_size > 0, name
    text = "\n".join(lines)
    assert "gamma" in text and "controller order 7" in text and "closed loop Gu   stable" in text
    k = hinf_design.load_controller(tmp_path / "hinf_controller.json")
    assert k.nstates == 7


def test_hinf_valve_controller_runs_on_sensor_signals():
    damper = DampingToVoltage(1000.0, 2, 2.0, 0.0005, 0.02)
    c = hinf.HinfController(1000.0, hinf.controller_matrices("thesis_corrected"), damper, 20.0)
    c.reset()
    for k in range(3000):
        t = k * 1e-3
        v = c.update(t, 0.01 * math.sin(11 * t), 0.005 * math.sin(11 * t + 1), 0.0)
        assert 5.75 <= v <= 8.0
    assert len(c.outputs()) == len(c.signals)
    assert all(math.isfinite(x) for x in c.outputs())
