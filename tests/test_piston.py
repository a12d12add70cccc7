"""A variable-volume accumulator (issue 26 item 4, thesis future work 3): a piston moved by an actuator with its own
bandwidth and rate limit, the same mass and energy balance as every volume (the piston's work included)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import tomli_w

import twin
from tests.test_network import described, raw_of
from tests.test_rig_description import _cli
from twin.control import RigController
from twin.rig.description import load_description
from twin.rig.pneumatics.network import S_V0
from twin.run.network import NetworkRun

DT = 5e-4


class Piston(RigController):
    """The valve at ``volts``; the piston at ``x(t)`` [m]."""

    commands = ("valve", "accumulator")

    def __init__(self, rate: float, x, volts: float = 0.0) -> None:
        super().__init__(rate)
        self.x, self.volts = x, volts

    def update(self, t, readings):
        return [self.volts, self.x(t)]


def _run(rig, x, volts=0.0, seconds=4.0):
    run = NetworkRun(rig, rate=2000.0, control_rate=1000.0, controller=Piston(1000.0, x, volts))
    return run, run.run(np.zeros((1, int(seconds / DT) + 1)))


def test_a_piston_compressing_a_closed_adiabatic_accumulator_is_isentropic_and_its_work_is_the_gas_energy(tmp_path):
    raw = raw_of("wang2012_piston")
    raw["thermal"] = {"time_constant": math.inf}
    rig = described(tmp_path, raw)
    run, result = _run(rig, lambda t: -0.1 * min(t / 2.0, 1.0))  # 0.1 m in over 2 s (5 cm/s), the valve shut
    ch = result.channels
    area, v0 = rig.description.volumes["accumulator"].piston_area, run.gas.sp[len(run.gas.springs), S_V0]  # its row after the spring's
    volume = v0 + area * ch["piston_position_accumulator_m"]
    p = ch["p_accumulator_pa"]
    gamma = rig.description.gas.gamma
    np.testing.assert_allclose(p * volume**gamma, p[0] * volume[0] ** gamma, rtol=1e-9)  # p V^gamma held
    assert ch["piston_position_accumulator_m"][-1] == pytest.approx(-0.1, abs=1e-6)
    cv = rig.description.gas.gas_constant / (gamma - 1.0)
    m, t = ch["m_accumulator_kg"], ch["t_accumulator_k"]
    gained = cv * m[-1] * (t[-1] - t[0])  # the gas's internal energy, from the piston alone
    pa = rig.description.gas.ambient_pressure
    work, energy = result.piston_work_j["accumulator"]
    assert work == pytest.approx(gained - pa * (volume[0] - volume[-1]), rel=1e-3)  # the actuator pushes against P - Pa: the air behind helps
    assert energy == pytest.approx(work, rel=1e-12) and energy > 0  # compressing: every step's work is spent
    assert np.all(m == m[0])  # the valve shut: no air in or out


def test_the_piston_follows_its_command_with_its_lag_and_rate_limit_and_an_open_valve_keeps_the_mass(tmp_path):
    rig = load_description("wang2012_piston")
    spec = rig.description.volumes["accumulator"]
    run, result = _run(rig, lambda t: 0.12 if t >= 0.5 else 0.0, volts=9.0, seconds=3.0)
    ch, t = result.channels, result.channels["t_s"]
    x = ch["piston_position_accumulator_m"]
    speed = np.abs(np.diff(x)) / np.diff(t)
    assert speed.max() <= spec.piston_rate_limit * (1 + 1e-9)  # the rate limit binds at first: 0.12 m at 0.5 m/s
    assert speed.max() > 0.9 * spec.piston_rate_limit
    assert x[-1] == pytest.approx(0.12, rel=1e-3)
    assert set(np.unique(ch["piston_command_accumulator_m"])) == {0.0, 0.12}
    total = ch["m_spring_kg"] + ch["m_accumulator_kg"]
    np.testing.assert_allclose(total, total[0], rtol=1e-12)  # air moves between spring and accumulator, none is lost
    assert result.piston_work_j["accumulator"][0] < 0  # expanding: the gas pushed the piston out, did work on the actuator


def test_a_piston_that_would_leave_no_volume_is_one_line(tmp_path):
    raw = raw_of("wang2012_piston")
    raw["volumes"]["accumulator"]["piston_stroke"] = "0.5 m"
    path = tmp_path / "rig.toml"
    path.write_text(tomli_w.dumps(raw))
    code, _, err = _cli("check", str(path))
    assert code == 2 and err.count("\n") == 1 and "volumes.accumulator.piston_area: the piston at -piston_stroke would leave no volume" in err, err


def test_a_piston_is_an_actuator_only_of_a_rig_that_has_one(tmp_path):
    law = tmp_path / "law.py"
    law.write_text("from twin.control import RigController\nclass Law(RigController):\n    commands = ('valve', 'accumulator')\n"
                   "    def update(self, t, readings):\n        return [0.0, 0.0]\n")  # fmt: skip
    sets = ["--set", "rig.description='wang2012_datasheet'", "--set", f"controller={{type='python', class='{law}:Law'}}"]
    code, _, err = _cli("check", "scenarios/default.toml", *sets)
    assert code == 2 and "Law.commands names 'accumulator', which is no actuator of rig 'wang2012_datasheet'" in err, err


def test_the_piston_rig_with_its_piston_held_runs_as_the_thesis_rig():
    """Held at x = 0 (the closed/fixed controllers hold it there) the piston rig is the thesis rig through the network model."""
    sets = ["duration='6 s'", "controller={type='fixed', voltage=6}"]
    piston = twin.run_scenario("scenarios/default.toml", overrides=[*sets, "rig.description='wang2012_piston'"])
    thesis = twin.run_scenario("scenarios/default.toml", overrides=sets)
    assert piston.metrics["rms_xs_m"] == pytest.approx(thesis.metrics["rms_xs_m"], rel=1e-6)
    assert piston.metrics["piston_energy_accumulator_j"] == 0.0 and np.all(piston.channels["piston_position_accumulator_m"] == 0.0)


def test_the_piston_skyhook_example_beats_the_rig_with_its_piston_held_and_says_what_it_spends(tmp_path):
    example = twin.run_scenario("examples/piston/piston_skyhook.toml", overrides=["duration='10 s'", "settle_time='3 s'"])
    held = twin.run_scenario(
        "examples/piston/piston_skyhook.toml", overrides=["duration='10 s'", "settle_time='3 s'", "controller={type='fixed', voltage=9}"]
    )
    m = example.metrics
    assert example.status == "completed" and m["bumpstop_hits"] == 0
    assert m["rms_xs_m"] < 0.95 * held.metrics["rms_xs_m"]
    assert m["piston_energy_accumulator_j"] > 1e3 and abs(m["piston_work_accumulator_j"]) < 0.05 * m["piston_energy_accumulator_j"]
    t, xr, xr_held = example.channels["t_s"], example.channels["xr_spring_m"], held.channels["xr_spring_m"]
    assert abs(np.mean(xr[t > 3.0]) - np.mean(xr_held[t > 3.0])) < 1e-3  # zero-mean piston motion: no walk off the held rig's height
