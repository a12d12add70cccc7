"""``twin.linearize`` and ``twin linearize`` (issue 29 item 1): a linear model to design with, checked against small-
amplitude runs of the nonlinear twin at two voltages, scaled so solvers meet numbers near 1, with names and units."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import control
import numpy as np
import pytest

import twin
from tests.test_rig_description import _cli
from twin.analysis.linear_twin import unscale
from twin.scenario import ScenarioError

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "default.toml"
NO_FRICTION = ["rig.spring.bag_friction=0", "rig.carrier.guide_friction=0"]  # dry friction has no linearization


def _nonlinear(voltage: float, f: float, amplitude: float = 0.5e-3, cycles: int = 6) -> dict[str, complex]:
    """Xs/Xd and Ps/Xd of the nonlinear twin at ``f`` [Hz], from the last ``cycles`` of a small sine (lock-in on the achieved Xd)."""
    text = (
        f'name = "small"\nduration = "{4 + cycles / f} s"\nsettle_time = "1 s"\nseed = 1\n[physics]\nrate = "2 kHz"\nmodel = "physical"\n'
        f'[excitation]\ntype = "sine"\namplitude = "{amplitude} m"\nfrequency = "{f} Hz"\nramp_time = "1 s"\n'
        f'[controller]\ntype = "fixed"\nvoltage = "{voltage} V"\nrate = "1 kHz"\n'
    )
    run = twin.run_scenario(text, overrides=NO_FRICTION, plots=False)
    t = run.channels["t_s"]
    keep = t >= t[-1] - cycles / f
    phasor = np.exp(-2j * np.pi * f * t[keep])

    def lock_in(name):
        values = run.channels[name][keep]
        return np.sum((values - values.mean()) * phasor)

    return {"xs": lock_in("xs_m") / lock_in("xd_m"), "ps": lock_in("ps_pa") / lock_in("xd_m")}


@pytest.mark.parametrize("voltage", [0.0, 10.0], ids=["closed", "open"])
def test_the_linear_model_matches_small_amplitude_runs_of_the_nonlinear_twin(voltage):
    """0.5 mm sines at 0.8, 1.7 and 3 Hz: gain within 1 % and phase within 1.5 deg of the linear model, but at the closed
    valve's resonance (1.7 Hz, damping ratio 0.05 without friction), where the peak's height is within 8 %."""
    model = twin.linearize(twin.load_scenario(DEFAULT, NO_FRICTION), voltage=voltage, outputs=("xs", "ps"))
    for f in (0.8, 1.7, 3.0):
        measured, linear = _nonlinear(voltage, f), model(2j * np.pi * f)[:, 0]
        for name, h in zip(("xs", "ps"), linear):
            resonant = voltage == 0.0 and f == 1.7
            assert abs(measured[name]) / abs(h) == pytest.approx(1.0, abs=0.08 if resonant else 0.01), (voltage, f, name)
            assert abs(np.degrees(np.angle(measured[name] / h))) < (2.0 if resonant else 1.5), (voltage, f, name)


def test_scaled_is_the_same_model_and_lqr_and_kalman_solve_it_without_warnings():
    kwargs = {"voltage": 6.0, "inputs": ("xd", "valve_flow"), "outputs": ("xs", "xr", "ps")}
    plain, scaled = twin.linearize(DEFAULT, **kwargs), twin.linearize(DEFAULT, **kwargs, scaled=True)
    back = unscale(scaled)
    for a, b in ((back.A, plain.A), (back.B, plain.B), (back.C, plain.C), (back.D, plain.D)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-300)
    assert scaled.scaling["xs"] == 0.01 and scaled.scaling["ps"] == 1e4 and scaled.scaling["valve_flow"] == 1e-3

    def spread(m):  # largest over smallest nonzero entry of A, B and C: kg beside Pa
        entries = np.abs(np.concatenate([m.A.ravel(), m.B.ravel(), m.C.ravel()]))
        return entries.max() / entries[entries > 0].min()

    assert spread(scaled) < 1e3 < 1e11 < spread(plain), (spread(scaled), spread(plain))  # 570 against 7e11
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # python-control and slycot warn on a poorly scaled problem: none here
        gain, _, poles = control.lqr(scaled.A, scaled.B[:, 1:], scaled.C.T @ scaled.C, np.eye(1))
        control.lqe(scaled.A, scaled.B[:, :1], scaled.C, np.eye(1), np.eye(3))
        sampled = control.c2d(scaled, 1e-3)
        control.dlqe(sampled.A, sampled.B[:, :1], sampled.C, np.eye(1), np.eye(3))
    assert np.all(np.real(poles) < 0) and np.all(np.abs(poles) < 1e3)  # a closed loop a 1 kHz controller can hold


def test_names_units_and_the_operating_point_are_in_the_object():
    model = twin.linearize(DEFAULT, voltage="6.5 V", inputs=("vd", "valve_flow"), outputs=("xs", "as", "dp"), pressure_amplitude="5 kPa")
    assert model.input_labels == ["vd", "valve_flow"] and model.output_labels == ["xs", "as", "dp"]
    assert model.state_labels == ["xs", "vs", "ms", "ts", "tr", "xd"]  # physical deviations with the base velocity as the input
    assert model.units == {
        "xs": "m",
        "vs": "m/s",
        "ms": "kg",
        "ts": "K",
        "tr": "K",
        "xd": "m",
        "vd": "m/s",
        "valve_flow": "kg/s",
        "as": "m/s^2",
        "dp": "Pa",
    }
    point = model.operating_point
    assert point["voltage_v"] == 6.5 and point["opening"] == pytest.approx(0.5) and point["conductance_kg_per_s_pa"] > 0
    assert point["spring_pressure_pa"] == pytest.approx(twin.load_scenario(DEFAULT).scenario.rig.equilibrium_pressure())
    assert model.linearization["pressure_amplitude_pa"] == 5000.0 and "describing function" in model.linearization["conductance"]
    # the displacement form is the velocity form times s: Xs/Xd = s Xs/Vd
    shifted = twin.linearize(DEFAULT, voltage=6.5, outputs=("xs",), pressure_amplitude=5000.0)
    assert shifted.state_labels == ["xs", "vs~", "ms", "ts~", "tr"]
    for f in (0.5, 1.7, 5.0):
        s = 2j * np.pi * f
        assert complex(np.squeeze(shifted(s))) == pytest.approx(model(s)[0, 0] * s, rel=1e-9)
    assert twin.linearize(twin.load_scenario(DEFAULT, ["controller={type='fixed', voltage='7 V', rate='1 kHz'}"])).operating_point["voltage_v"] == 7.0


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"inputs": ("xd", "valve_voltage")}, "valve_voltage has no linear effect at the operating point"),
        ({"inputs": ("xd",), "outputs": ("as",)}, "as over xd is improper"),
        ({"inputs": ("xd", "vd")}, "give the base motion once"),
        ({"outputs": ("xs", "speed")}, "unknown 'speed'; expected some of xs, vs, xr, as, ps, pr, dp"),
        ({"voltage": "12 V"}, "expected 0 to 10 V"),
        ({"voltage": "6 psi"}, "voltage: expected a voltage"),
        ({"pressure_amplitude": "-5 kPa"}, "expected a positive amplitude"),
    ],
)
def test_what_cannot_be_linearized_is_one_line(kwargs, message):
    with pytest.raises(ScenarioError, match=None) as err:
        twin.linearize(DEFAULT, **{"voltage": 6.0, **kwargs})
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_switching_controller_or_a_network_rig_says_what_to_do():
    with pytest.raises(ScenarioError, match=r"the scenario's controller \(hybrid\) moves the valve; give the voltage"):
        twin.linearize(DEFAULT)
    with pytest.raises(ScenarioError, match="described network rig"):
        twin.linearize(ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml", voltage=6.0)


def test_twin_linearize_writes_the_model_its_modes_and_a_bode_picture(tmp_path):
    out = tmp_path / "lin"
    code, printed, err = _cli("linearize", str(DEFAULT), "--voltage", "6", "--inputs", "xd,valve_flow", "--scaled", "--out", str(out))
    assert code == 0, err
    assert "oscillatory pair" in printed and "1.69" in printed  # the carrier's mode at 6 V: 1.691 Hz, zeta 0.21
    with np.load(out / "model.npz") as saved:
        assert list(saved["inputs"]) == ["xd", "valve_flow"] and saved["A"].shape == (5, 5)
    document = json.loads((out / "model.json").read_text())
    assert document["scaling"]["xs"] == 0.01 and document["units"]["ps"] == "Pa" and document["linearization"]["scaled"] is True
    pair = next(m for m in document["modes"] if m["imag"] > 0)
    assert pair["wn_hz"] == pytest.approx(1.69, abs=0.01) and pair["zeta"] == pytest.approx(0.21, abs=0.01)
    assert (out / "bode.png").stat().st_size > 30_000
    code, _, err = _cli("linearize", str(DEFAULT), "--inputs", "valve_voltage", "--voltage", "6", "--out", str(tmp_path / "bad"))
    assert code == 2 and err.count("\n") == 1 and "valve_voltage has no linear effect" in err and not (tmp_path / "bad").exists()
