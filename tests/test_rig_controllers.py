"""Controllers of many valves on described rigs (issue 26 item 1-2): the single-spring law through its adapter, the
decentralized and modal laws, a user's RigController, and the refusals before stepping."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import twin
from tests.test_rig_description import _cli
from twin.control.modal_skyhook import ModalSkyhook
from twin.control.rig_controller import Readings, RigView, SpringUnit
from twin.control.specs import parse_controller

ROOT = Path(__file__).resolve().parent.parent
BEAM = ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml"
ROAD = ROOT / "scenarios" / "rigs" / "four_post_body_road.toml"
EXAMPLE = ROOT / "examples" / "controllers" / "beam_skyhook.toml"
SHORT = ["duration='3 s'", "settle_time='1 s'"]


def test_the_default_hybrid_law_runs_unchanged_on_the_datasheet_spring_within_1_percent_rms_xs():
    """The default scenario (hybrid, Table 7.3 case 2) on the datasheet twin of the thesis spring: a network rig, so
    the single-spring law runs through its adapter, on the spring's own transducers and valve (issue 25 item 4)."""
    sets = ["duration='12 s'"]
    parametric = twin.run_scenario(ROOT / "scenarios" / "default.toml", overrides=sets)
    table = twin.run_scenario(ROOT / "scenarios" / "default.toml", overrides=[*sets, "rig.description='wang2012_datasheet'"])
    assert table.loaded.is_network and not parametric.loaded.is_network
    assert table.result.status == "completed"
    assert table.metrics["rms_xs_m"] == pytest.approx(parametric.metrics["rms_xs_m"], rel=0.01)
    volts = table.result.channels["valve_voltage_valve_v"]
    assert 5.0 < np.median(volts[table.result.channels["t_s"] > 5.0]) < 8.5  # the hybrid's voltages, not a held one
    signals = [name for name in table.result.channels if name.startswith("ctrl_")]
    assert signals == [name for name in parametric.result.channels if name.startswith("ctrl_")] and "ctrl_f_adj_n" in signals


def test_modal_skyhook_on_as_many_springs_as_freedoms_is_skyhook_at_each_spring():
    """On the beam (two springs, heave + pitch) the modal estimate and share-out are exact inverses, so the modal law
    with its default gains makes each end's valve decide as that end's own skyhook does."""
    modal = twin.run_scenario(BEAM, overrides=[*SHORT, "controller={type='modal_skyhook', mode='continuous'}"])
    each = twin.run_scenario(BEAM, overrides=[*SHORT, "controller={type='decentralized', law={type='skyhook', mode='continuous'}}"])
    for name in ("rms_xs_m", "rms_pitch_rate_rad_s", "rms_as_wk_m_s2", "max_abs_xr_m"):
        assert modal.metrics[name] == pytest.approx(each.metrics[name], rel=1e-6), name


def _four_corners() -> RigView:
    corners = {"fl": (1.35, 0.75), "fr": (1.35, -0.75), "rl": (-1.35, 0.75), "rr": (-1.35, -0.75)}
    units = tuple(SpringUnit(n, xy, 2250.0, f"xs_{n}", f"xd_{n}", f"p_{n}", f"{n}_valve") for n, xy in corners.items())
    return RigView("body", "heave_pitch_roll", 918.4, tuple(n for u in units for n in (u.xs, u.xd, u.p)), tuple(u.valve for u in units), units)


def test_modal_skyhook_estimates_a_rigid_motion_and_its_corner_forces_make_the_demanded_modal_forces():
    law = ModalSkyhook(1000.0, "continuous", 1500.0, {"heave": None, "pitch": 9000.0, "roll": None}, _NoDamper, 20.0, None, 0.0)
    law.bind(_four_corners())
    assert law.gains == pytest.approx({"heave": 6000.0, "pitch": 9000.0, "roll": 1500.0 * 4 * 0.75**2})
    np.testing.assert_allclose(law.estimate @ law.g, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(law.g.T @ law.share, np.diag([6000.0, 9000.0, 2250.0 * 1.5]), atol=1e-9)
    readings = Readings(law.inputs)
    rate = np.array([0.01, 0.02, -0.03])  # m/s, rad/s (pitch front down), rad/s (roll left up)
    for k in range(400):  # a rigid motion at constant modal velocities, the posts still
        pose = rate * k / 1000.0
        readings.array[0::2] = law.g @ pose
        law.update(k / 1000.0, readings)
    np.testing.assert_allclose(law.modal, rate, rtol=1e-6)
    np.testing.assert_allclose(law.f, law.share @ rate, rtol=1e-6)


class _NoDamper:
    """A V = f(C) chain that answers the demanded force in volts (the test reads the forces, not the voltages)."""

    v_eps = 0.0

    def reset(self) -> None:
        pass

    def command(self, f: float, vr: float, xd: float) -> float:
        return f


def test_a_users_rig_controller_reads_by_name_and_commands_every_valve_it_names(tmp_path):
    code, out, err = _cli("run", str(EXAMPLE), "--out", str(tmp_path / "run"), *(a for s in SHORT for a in ("--set", s)))
    assert code == 0, err
    series = np.load(tmp_path / "run" / "timeseries.npz")
    assert set(np.unique(series["valve_voltage_link_valve_v"])) == {9.0}
    assert set(np.unique(series["valve_voltage_front_valve_v"])) == {0.0, 6.5}  # on/off skyhook: both states taken
    assert np.all(series["valve_opening_link_valve"][series["t_s"] > 0.5] > 0.9999)  # 9 V: fully open after its lag
    vs = series["ctrl_vs_front_m_s"]
    assert 0.01 < np.sqrt(np.mean(vs[series["t_s"] > 1.0] ** 2)) < 0.2  # an 11 rad/s heave of a few mm: m/s, not volts
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["passed"]


def test_decentralized_laws_take_per_spring_keys():
    run = twin.run_scenario(BEAM, overrides=[*SHORT, "controller={type='decentralized', law={type='fixed', voltage=0}, springs={front={voltage=6}}}"])
    ch = run.result.channels
    assert set(np.unique(ch["valve_voltage_front_valve_v"])) == {6.0}
    assert set(np.unique(ch["valve_voltage_rear_valve_v"])) == {0.0}
    assert set(np.unique(ch["valve_voltage_link_valve_v"])) == {0.0}  # no law commands it: shut


PLUGIN = """
from twin.control import RigController
class Law(RigController):
    inputs = {inputs}
    commands = {commands}
    def update(self, t, readings):
        return {answer}
"""


def _plugin(tmp_path: Path, inputs=("xs_front",), commands=("front_valve",), answer="[6.0]") -> str:
    path = tmp_path / "law.py"
    path.write_text(PLUGIN.format(inputs=tuple(inputs), commands=tuple(commands), answer=answer))
    return f"controller={{type='python', class='{path}:Law'}}"


@pytest.mark.parametrize(
    "scenario, controller, message",
    [
        (
            BEAM,
            "controller={type='skyhook'}",
            "controller: rig 'beam_two_springs' has 2 springs: run a single-spring law on each with type = 'decentralized'",
        ),
        (
            BEAM,
            "controller={type='decentralized', law={type='skyhook'}, springs={middle={c_sky=1}}}",
            "controller: springs.middle: the rig has no spring",
        ),
        (BEAM, {"inputs": ("xs_middle",)}, "Law.inputs names 'xs_middle', which is no transducer of rig 'beam_two_springs'"),
        (BEAM, {"commands": ("front_valve", "damper")}, "Law.commands names 'damper', which is no actuator of rig 'beam_two_springs'"),
        (
            ROOT / "scenarios" / "default.toml",
            "controller={type='modal_skyhook'}",
            "controller.type: 'modal_skyhook' controls the many valves of a network rig",
        ),
        (
            ROOT / "scenarios" / "default.toml",
            {},
            "controller.class: Law is a RigController (readings and commands by name): it runs on a network rig",
        ),
    ],
    ids=[
        "single law on two springs",
        "unknown spring",
        "unknown transducer",
        "unknown actuator",
        "modal on one spring",
        "rig law on one spring",
    ],
)
@pytest.mark.parametrize("command", ["check", "run"])
def test_a_controller_that_does_not_fit_the_rig_is_one_line_before_stepping(tmp_path, scenario, controller, message, command):
    if isinstance(controller, dict):
        controller = _plugin(tmp_path, **controller)
    out = ["--out", str(tmp_path / "run")] if command == "run" else []
    code, _, err = _cli(command, str(scenario), *out, "--set", controller, *(a for s in SHORT for a in ("--set", s)))
    assert code == 2 and err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "answer, detail",
    [
        ("[6.0, 0.0]", "update returned 2 commands, expected 1 (front_valve)"),
        ("[float('nan')]", "update returned nan for front_valve, expected a finite number"),
    ],
)
def test_a_rig_controller_answering_nonsense_ends_the_run_with_controller_error(tmp_path, answer, detail):
    code, _, err = _cli(
        "run", str(BEAM), "--out", str(tmp_path / "run"), "--set", _plugin(tmp_path, answer=answer), *(a for s in SHORT for a in ("--set", s))
    )
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert code == 1 and metrics["status"] == "controller_error"
    assert any(e["name"] == "controller_error" and detail in e["detail"] for e in metrics["events"]), metrics["events"]


def test_compare_specs_reach_into_a_controllers_tables():
    assert parse_controller("decentralized:hybrid+law.mapping=1") == {"type": "decentralized", "law": {"type": "hybrid", "mapping": 1}}
    assert parse_controller("decentralized:fixed+law.voltage=0+springs.front.voltage=6") == {
        "type": "decentralized",
        "law": {"type": "fixed", "voltage": 0.0},
        "springs": {"front": {"voltage": 6.0}},
    }
    assert parse_controller("modal_skyhook:continuous+c_pitch=3000") == {"type": "modal_skyhook", "mode": "continuous", "c_pitch": 3000.0}


def test_twin_compare_of_laws_of_many_valves_draws_their_comfort_side_by_side(tmp_path):
    code, out, err = _cli(
        "compare", str(BEAM), "--controllers", "closed,decentralized:skyhook,modal_skyhook", "--out", str(tmp_path / "cmp"), "--workers", "1",
        *(a for s in SHORT for a in ("--set", s)),
    )  # fmt: skip
    assert code == 0, err
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 20_000
    rows = {row["controller"]: row for row in json.loads((tmp_path / "cmp" / "compare.json").read_text())}
    assert rows["decentralized:skyhook"]["rms_pitch_rate_rad_s"] < rows["closed"]["rms_pitch_rate_rad_s"]
