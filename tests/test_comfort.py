"""Carrier acceleration, ISO 2631-1 Wk comfort metrics, the stroke a test needs (--free-stroke), the comfort Pareto plot."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

import twin
from twin.cli import main
from twin.run import comfort
from twin.run.metrics import judge
from twin.scenario import Expectation
from twin.scenario.metric_names import METRIC_NAMES, metric_unit
from twin.sweep import plots

# ISO 2631-1:1997 Table 3, Wk column (factors x 1000) at the nominal one-third-octave frequencies 0.5-80 Hz
TABLE3_HZ = (0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20, 25, 31.5, 40, 50, 63, 80)
TABLE3_WK = (418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902, 768, 636, 513, 405, 314, 246, 186, 132)
STOPS = 0.0508  # m, the rig's +-2 in


def _sine(amplitude: str, frequency: str, duration: str = "6 s", settle: str = "2 s", controller: str = 'type = "closed"') -> str:
    return (
        f'name = "sine"\nduration = "{duration}"\nsettle_time = "{settle}"\n'
        f'[excitation]\ntype = "sine"\namplitude = "{amplitude}"\nfrequency = "{frequency}"\nramp_time = "1 s"\n'
        f"[controller]\n{controller}\n"
    )


# --------------------------------------------------------------------------- the Wk weighting
def test_analog_wk_matches_the_tabulated_weighting_factors():
    """Within 0.5 % (the table's 3 digits) at every one-third octave 0.5-80 Hz (the issue asks 2 %)."""
    w = np.abs(comfort.analog_response(np.array(TABLE3_HZ)))
    np.testing.assert_allclose(w, np.array(TABLE3_WK) / 1000, rtol=5e-3)


@pytest.mark.parametrize(("rate", "top"), [(1000.0, 80.0), (500.0, 40.0), (2000.0, 80.0)])
def test_discrete_wk_at_the_channel_rate_holds_up_to_about_a_twelfth_of_it(rate, top):
    """Bilinear, prewarped per section: within 2 % of Table 3 from 0.5 Hz to ``top`` (80 Hz at the default 1 kHz)."""
    from scipy import signal

    f = np.array([x for x in TABLE3_HZ if x <= top])
    table = np.array([w for x, w in zip(TABLE3_HZ, TABLE3_WK) if x <= top]) / 1000
    _, h = signal.sosfreqz(comfort.digital_sos(rate), worN=f, fs=rate)
    np.testing.assert_allclose(np.abs(h), table, rtol=0.02)


@pytest.mark.parametrize("rate", [200.0, 1000.0, 2000.0])
def test_the_weighting_without_scipy_signal_is_scipy_signals(rate):
    """The closed-form bilinear sections agree with ``scipy.signal.bilinear`` to 4e-16 (relative to the largest
    coefficient), the compiled filter with ``scipy.signal.sosfilt`` bit for bit, also carried over chunks, and the
    analog response with ``scipy.signal.freqs``."""
    from scipy import signal

    for (b, a, corner), row in zip(comfort.sections(), comfort.digital_sos(rate)):
        w0 = 2 * math.pi * corner
        fs = w0 / (2 * math.tan(w0 / (2 * rate))) if corner < comfort.PREWARP_LIMIT * rate else rate
        bz, az = signal.bilinear(b, a, fs)
        reference = np.concatenate([np.pad(bz, (3 - len(bz), 0)), az])
        np.testing.assert_allclose(row, reference, rtol=0, atol=4e-16 * np.max(np.abs(reference)))
    sos = comfort.digital_sos(rate)
    x = np.random.default_rng(7).standard_normal(5000)
    assert np.array_equal(comfort.weighted(x, rate), signal.sosfilt(sos, x))
    zi = np.zeros((sos.shape[0], 2))
    chunks = np.concatenate([comfort.sosfilt(sos, part.copy(), zi) for part in np.array_split(x, 7)])
    assert np.array_equal(chunks, signal.sosfilt(sos, x))
    f = np.array(TABLE3_HZ)
    expected = np.prod([signal.freqs(b, a, 2 * math.pi * f)[1] for b, a, _ in comfort.sections()], axis=0)
    np.testing.assert_allclose(comfort.analog_response(f), expected, rtol=1e-12)


def test_rms_vdv_and_crest_factor_of_a_4_hz_sine_are_the_analytic_values():
    """1 m/s^2 at 4 Hz, 1 kHz, 20 s, statistics over the last T = 15 s: RMS 1/sqrt(2), weighted w(4)/sqrt(2), VDV w(4) (3T/8)^(1/4)."""
    rate, settle, duration = 1000.0, 5.0, 20.0
    t = np.arange(int(duration * rate) + 1) / rate
    a = np.sin(2 * math.pi * 4.0 * t)
    m = comfort.comfort_metrics(t, a, settle)
    w4 = abs(comfort.analog_response(4.0)[0])
    assert w4 == pytest.approx(0.967, rel=2e-3)
    T = duration - settle
    assert m["rms_as_m_s2"] == pytest.approx(1 / math.sqrt(2), rel=1e-4)
    assert m["rms_as_wk_m_s2"] == pytest.approx(w4 / math.sqrt(2), rel=2e-3)
    assert m["vdv_m_s1_75"] == pytest.approx(w4 * (3 * T / 8) ** 0.25, rel=2e-3)
    assert m["crest_factor"] == pytest.approx(math.sqrt(2), rel=2e-3)


def test_comfort_metrics_are_nan_without_samples_after_the_settle_time():
    t = np.arange(100) / 1000.0
    assert all(math.isnan(v) for v in comfort.comfort_metrics(t, np.ones(100), 1.0).values())
    assert all(math.isnan(v) for v in comfort.comfort_metrics(np.zeros(0), np.zeros(0), 0.0).values())


# --------------------------------------------------------------------------- the carrier acceleration channel
def test_carrier_acceleration_at_rest_is_zero():
    run = twin.run_scenario('name = "rest"\nduration = "1 s"\n[excitation]\ntype = "none"\n')
    assert run.units["as_m_s2"] == "m/s^2"
    assert np.max(np.abs(run.channels["as_m_s2"])) < 1e-6
    assert run.metrics["rms_as_wk_m_s2"] < 1e-6


@pytest.mark.parametrize("frequency", [1.0, 5.0])
def test_carrier_acceleration_of_a_small_closed_valve_sine_is_minus_omega_squared_xs(frequency):
    """As = -(2 pi f)^2 Xs at the drive frequency within 1 % (amplitude and sign: in-phase part of As/Xs), from MuJoCo's qacc."""
    run = twin.run_scenario(_sine("0.05 in", f"{frequency} Hz", duration="5 s"))
    ch = run.channels
    window = ch["t_s"] >= 2.0
    t = ch["t_s"][window]
    basis = np.column_stack([np.sin(2 * math.pi * frequency * t), np.cos(2 * math.pi * frequency * t), np.ones_like(t)])
    xs = np.linalg.lstsq(basis, ch["xs_m"][window], rcond=None)[0]
    acc = np.linalg.lstsq(basis, ch["as_m_s2"][window], rcond=None)[0]
    ratio = complex(acc[0], acc[1]) / complex(xs[0], xs[1]) / -((2 * math.pi * frequency) ** 2)
    assert abs(ratio) == pytest.approx(1.0, abs=0.01)
    assert ratio.real > 0.99  # a phase within 0.1 rad: the one physics step (0.5 ms) before the sample


# --------------------------------------------------------------------------- the metric catalogue
def test_new_metrics_join_the_catalogue_with_units_and_expectations():
    for name, unit in (
        ("rms_as_m_s2", "m/s^2"),
        ("rms_as_wk_m_s2", "m/s^2"),
        ("vdv_m_s1_75", "m/s^1.75"),
        ("crest_factor", "1"),
        ("stroke_needed_m", "m"),
        ("ps_swing_pa", "Pa"),
    ):
        assert name in METRIC_NAMES and metric_unit(name) == unit, name
    e = Expectation.model_validate({"metric": "rms_as_wk_m_s2", "max": "0.5 m/s^2"})
    assert e.max == 0.5
    assert Expectation.model_validate({"metric": "stroke_needed_m", "max": "60 mm"}).max == pytest.approx(0.06)
    assert judge({"rms_as_wk_m_s2": 0.4}, [e])[0]["passed"] and not judge({"rms_as_wk_m_s2": 0.6}, [e])[0]["passed"]


def test_metrics_json_carries_the_comfort_metrics_and_an_expectation_on_them(tmp_path):
    text = _sine("0.1 in", "11 rad/s", duration="3 s", settle="1 s") + '[[expect]]\nmetric = "rms_as_wk_m_s2"\nmax = "10 m/s^2"\n'
    run = twin.run_scenario(text, out=tmp_path / "run", record=False)
    doc = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert doc["passed"] and doc["expectations"][0]["name"] == "rms_as_wk_m_s2"
    m = run.metrics
    assert 0 < m["rms_as_wk_m_s2"] < m["rms_as_m_s2"]  # 1.75 Hz: Wk ~ 0.5 there
    assert doc["ps_swing_pa"] == pytest.approx(doc["ps_max_pa"] - doc["ps_min_pa"])
    assert doc["vdv_m_s1_75"] > 0 and doc["crest_factor"] > math.sqrt(2)  # dry friction: sharper than a sine
    assert "as_m_s2" in np.load(tmp_path / "run" / "timeseries.npz").files


# --------------------------------------------------------------------------- the stroke a test needs
def test_free_stroke_near_resonance_has_no_hits_and_reports_the_stroke_beyond_the_stops():
    text = _sine("0.4 in", "11 rad/s")
    normal = twin.run_scenario(text)
    free = twin.run_scenario(text, overrides=["physics.free_stroke=true"])
    assert normal.metrics["bumpstop_hits"] > 0 and math.isnan(normal.metrics["stroke_needed_m"])
    assert free.status == "completed" and free.metrics["bumpstop_hits"] == 0
    assert free.metrics["stroke_needed_m"] == free.metrics["max_abs_xr_m"] > STOPS + 0.02  # ~90 mm against the 50.8 mm stops


def test_on_a_small_sine_the_stroke_needed_is_the_normal_runs_peak_stroke_exactly():
    text = _sine("0.1 in", "11 rad/s", duration="3 s")
    normal = twin.run_scenario(text)
    free = twin.run_scenario(text, overrides=["physics.free_stroke=true"])
    assert normal.metrics["bumpstop_hits"] == 0
    assert free.metrics["stroke_needed_m"] == normal.metrics["stroke_needed_m"] == normal.metrics["max_abs_xr_m"]
    for name, values in normal.channels.items():  # stops never touched: the very same run
        np.testing.assert_array_equal(free.channels[name], values, err_msg=name)


def test_free_stroke_keeps_the_pressure_interlocks():
    run = twin.run_scenario(_sine("0.4 in", "11 rad/s"), overrides=["physics.free_stroke=true", "rig.spring.max_pressure_gauge='60 psi'"])
    assert run.status == "interlock" and run.events[-1].name == "spring_overpressure"


def test_cli_free_stroke_option_and_a_bad_value(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(_sine("0.4 in", "11 rad/s", duration="4 s"))
    code = main(["run", str(path), "--free-stroke", "--no-record", "--progress", "off", "--out", str(tmp_path / "run")])
    out = capsys.readouterr().out
    doc = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert doc["bumpstop_hits"] == 0 and doc["stroke_needed_m"] > STOPS and "stroke needed" in out
    assert json.loads((tmp_path / "run" / "scenario.resolved.json").read_text())["physics"]["free_stroke"] is True
    assert code == 0  # completed, no expectations
    code = main(["run", str(path), "--set", "physics.free_stroke='maybe'", "--no-record", "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert code == 2 and "physics.free_stroke" in err and len(err.strip().splitlines()) == 1


# --------------------------------------------------------------------------- the comfort Pareto plot
def _row(status: str, stroke: float, comfort_value: float, hits: int = 0, volts: float = 6.0) -> dict:
    return {"status": status, "controller.voltage": volts, "max_abs_xr_m": stroke, "rms_as_wk_m_s2": comfort_value, "bumpstop_hits": hits}


def test_the_comfort_front_leaves_out_variants_that_hit_the_stops_or_stopped(tmp_path):
    rows = [
        _row("completed", 0.030, 1.0, volts=5.0),
        _row("completed", 0.020, 2.0, volts=6.0),
        _row("completed", 0.051, 0.2, hits=3, volts=7.0),  # best comfort, but on the stops
        _row("interlock", 0.010, 0.1, volts=8.0),  # best in both, but stopped
        _row("completed", 0.040, 1.5, volts=9.0),  # dominated
    ]
    front = plots.comfort_front(rows)
    assert [r["controller.voltage"] for r in front] == [5.0, 6.0]
    path = plots.comfort_vs_stroke(tmp_path, ["controller.voltage"], rows, {"controller.voltage": ("V", 1.0)}, stroke_m=STOPS)
    assert path.name == "comfort_vs_stroke.png" and path.stat().st_size > 10_000
    spec = SimpleNamespace(mode="zip", name="p")
    names = [p.name for p in plots.plot_all(tmp_path / "all", spec, ["controller.voltage"], rows, {}, stroke_m=STOPS)]
    assert "comfort_vs_stroke.png" in names
