"""Rig descriptions (issue 25): the thesis rig as one description, the network checks, trim, ``twin rig show``.

The thesis rig's description ``wang2012`` must give every parameter of today's rig bit for bit (the baselines'
exact check guards the runs); bad descriptions are one line naming the element and the key.
"""

from __future__ import annotations

import contextlib
import copy
import io
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from hypothesis import given, settings
from hypothesis import strategies as st

from twin.cli import main
from twin.rig.description import load_description, shipped_rigs
from twin.rig.description.catalogue import RIGS
from twin.rig.description.single import is_single_circuit, parameter_groups
from twin.rig.description.trim import spring_loads, trim
from twin.rig.params import STANDARD_GRAVITY, RigParams
from twin.scenario import ScenarioError, load_text
from twin.util.schema import KeyedError

WANG = tomllib.loads((RIGS / "wang2012.toml").read_text())
SCENARIO = 'duration = "1 s"\n[excitation]\ntype = "none"\n'


def write(folder: Path, raw: dict, name: str = "my_rig.toml") -> Path:
    path = folder / name
    path.write_text(tomli_w.dumps(raw))
    return path


def test_the_shipped_rigs_are_found_by_name_and_each_is_a_checked_rig():
    assert {"wang2012", "beam_two_springs", "four_post_body"} <= set(shipped_rigs())
    for name in shipped_rigs():
        described = load_description(name)
        assert described.is_shipped and described.name == name
        trim(described)  # every shipped rig can carry its load


@pytest.mark.parametrize("calibration", [True, False])
def test_the_thesis_description_is_todays_rig_bit_for_bit(calibration):
    described = load_description("wang2012")
    assert is_single_circuit(described)
    built = RigParams.build(parameter_groups(described), calibration=calibration)
    assert built.model_dump() == RigParams.build({}, calibration=calibration).model_dump()
    assert load_text(SCENARIO, calibration=calibration).scenario.rig.model_dump() == built.model_dump()


def test_the_rig_is_named_as_a_string_or_in_the_rig_table_and_a_users_file_is_found_beside_the_scenario(tmp_path):
    raw = copy.deepcopy(WANG)
    raw["springs"]["spring"]["volume0"] = "1.1 L"
    write(tmp_path, raw)
    text = SCENARIO + '[rig]\ndescription = "my_rig.toml"\n'
    loaded = load_text(text, folder=tmp_path, calibration=True)
    assert loaded.scenario.rig.spring.volume0 == pytest.approx(1.1e-3)  # the description's value over the shipped calibration
    assert loaded.rig_description.path == tmp_path / "my_rig.toml"
    by_string = load_text('rig = "wang2012"\n' + SCENARIO)
    assert by_string.scenario.rig.model_dump() == RigParams().model_dump()


def test_scenario_keys_name_the_one_element_by_its_group_or_its_own_name_and_win_over_the_description():
    by_group = load_text(SCENARIO + "[rig.spring]\nvolume0 = '1.0 L'\n").scenario.rig.spring.volume0
    by_name = load_text(SCENARIO + "[rig.springs.spring]\nvolume0 = '1.0 L'\n").scenario.rig.spring.volume0
    assert by_group == by_name == pytest.approx(1.0e-3)
    with pytest.raises(ScenarioError, match=r"rig\.springs\.front: rig 'wang2012' has no such element; its springs: spring"):
        load_text(SCENARIO + "[rig.springs.front]\nvolume0 = '1.0 L'\n")


def test_a_parameter_file_wins_over_the_description(tmp_path):
    raw = copy.deepcopy(WANG)
    raw["springs"]["spring"]["volume0"] = 1.1e-3
    write(tmp_path, raw)
    fitted = tmp_path / "fitted.toml"
    fitted.write_text("[rig.spring.volume0]\nvalue = 0.9e-3\n")
    loaded = load_text(SCENARIO + '[rig]\ndescription = "my_rig.toml"\n', folder=tmp_path, calibration=fitted)
    assert loaded.scenario.rig.spring.volume0 == pytest.approx(0.9e-3)


def test_a_network_rig_is_named_as_a_string_too_and_its_expectations_are_its_metrics():
    loaded = load_text('rig = "four_post_body"\n' + SCENARIO + '[[expect]]\nmetric = "bumpstop_hits_rear_left"\nmax = 0\n')
    assert loaded.rig_description.name == "four_post_body" and not is_single_circuit(loaded.rig_description)
    with pytest.raises(ScenarioError, match=r"expect\[1\]\.metric: expected one of rms_xd_front_left_m, .* got 'rms_xr_m'"):
        load_text('rig = "four_post_body"\n' + SCENARIO + '[[expect]]\nmetric = "rms_xr_m"\nmax = 0\n')


def _broken(change):
    raw = copy.deepcopy(tomllib.loads((RIGS / "beam_two_springs.toml").read_text()))
    change(raw)
    return raw


BAD = [
    ("two elements with one name", lambda r: r["volumes"].update(front={"volume": 0.01}), "volumes.front: the name 'front' is also springs.front"),
    ("a dangling pipe", lambda r: r["pipes"]["link"].update(between=["front_accumulator", "nowhere"]), "pipes.link.between: expected a spring"),
    ("a pipe to itself", lambda r: r["pipes"]["link"].update(between=["rear", "rear"]), "pipes.link.between: joins 'rear' to itself"),
    ("a valve in two pipes", lambda r: r["pipes"]["link"].update(valve="front_valve"), "pipes.link.valve: valve 'front_valve' already sits"),
    ("a valve joined to nothing", lambda r: r["valves"].update(spare={}), "valves.spare: connected to nothing"),
    ("an unconnected volume", lambda r: r["volumes"].update(tank={"volume": 0.01}), "volumes.tank: connected to nothing"),
    ("a spring with no mount", lambda r: r["springs"]["rear"].pop("post"), "springs.rear.post: expected the post the spring stands on"),
    ("a spring on a post not there", lambda r: r["springs"]["rear"].update(post="middle"), "springs.rear.post: expected one of the posts"),
    ("a post under no spring", lambda r: r["posts"].update(spare={"position": [0.0, 0.0]}), "posts.spare: no spring stands on it"),
    ("a fifth post", lambda r: r["posts"].update({f"p{i}": {} for i in range(3)}), "expected at most 4 shaker posts"),
    ("pitch on one line", lambda r: r["springs"]["rear"].update(position=["0.6 m", "0 m"]), "carrier.dof: heave_pitch needs springs at two"),
    ("a wrong unit", lambda r: r["springs"]["rear"].update(volume0="2 kg"), "springs.rear.volume0"),
    ("an unknown key", lambda r: r["springs"]["rear"].update(colour="red"), "springs.rear.colour"),
    (
        "two fixed pressures joined",
        lambda r: r["valves"].update(vent={"between": ["atmosphere", "feed"]}) or r.update(supplies={"feed": {"pressure": 8e5}}),
        "valves.vent.between: joins 'atmosphere' to 'feed'",
    ),
]


@pytest.mark.parametrize("what, change, message", BAD, ids=[b[0] for b in BAD])
def test_a_bad_description_is_one_line_naming_the_element_and_the_key(tmp_path, what, change, message):
    path = write(tmp_path, _broken(change))
    with pytest.raises(ScenarioError) as err:
        load_description(str(path))
    text = str(err.value)
    assert text.startswith(f"{path}: ") and message in text and "\n" not in text, text


def test_trim_shares_the_weight_by_the_lever_rule_and_refuses_a_load_it_cannot_carry(tmp_path):
    wang = load_description("wang2012")
    assert trim(wang).springs["spring"].pressure == RigParams().equilibrium_pressure()
    for name, n in (("beam_two_springs", 2), ("four_post_body", 4)):
        d = load_description(name)
        for load in spring_loads(d).values():
            assert load == pytest.approx(d.description.carrier.mass * STANDARD_GRAVITY / n, rel=1e-12)
    raw = _broken(lambda r: r["springs"]["front"].update(position=["0.2 m", "0 m"]))  # front spring 0.2 m, rear -0.6 m ahead of the CoM
    d = load_description(str(write(tmp_path, raw)))
    w = d.description.carrier.mass * STANDARD_GRAVITY
    assert spring_loads(d) == pytest.approx({"front": w * 0.6 / 0.8, "rear": w * 0.2 / 0.8}, rel=1e-12)
    pulling = load_description(str(write(tmp_path, _broken(lambda r: r["springs"]["front"].update(position=["-0.2 m", "0 m"])), "pull.toml")))
    with pytest.raises(KeyedError, match="would have to pull"):
        trim(pulling)
    heavy = load_description(str(write(tmp_path, _broken(lambda r: r["carrier"].update(mass=2000.0)), "heavy.toml")))
    with pytest.raises(KeyedError, match=r"needs 2\d\d\.\d psi gauge, above its 125 psi rating"):
        trim(heavy)


def _cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(args))
    return code, out.getvalue(), err.getvalue()


def test_twin_rig_show_prints_the_elements_and_trim_and_writes_the_schematic(tmp_path):
    code, out, _ = _cli("rig", "show", "beam_two_springs", "--out", str(tmp_path / "sheet"), "--set", "volumes.rear_accumulator.volume='10 gal'")
    assert code == 0
    assert "springs.front: carries   2251.6 N" in out and "volumes.rear_accumulator.volume" in out
    assert (tmp_path / "sheet" / "schematic.png").stat().st_size > 10_000
    sheet = json.loads((tmp_path / "sheet" / "rig.json").read_text())
    assert sheet["description"]["volumes"]["rear_accumulator"]["volume"] == pytest.approx(10 * 3.785411784e-3)
    code, _, err = _cli("rig", "show", "nope")
    assert code == 2 and err.count("\n") == 1 and "expected a shipped rig" in err


def test_twin_check_validates_a_description(tmp_path):
    code, out, _ = _cli("check", str(RIGS / "four_post_body.toml"))
    assert code == 0 and "rig description: 4 post(s), 4 spring(s)" in out
    bad = write(tmp_path, _broken(lambda r: r["springs"]["rear"].update(post="middle")))
    code, _, err = _cli("check", str(bad))
    assert code == 2 and err.count("\n") == 1 and "springs.rear.post" in err


KEYS = ["carrier.mass", "carrier.dof", "carrier.inertia", "posts.front.position", "springs.front.post", "springs.rear.position",
        "springs.front.volume0", "pipes.link.between", "pipes.front_line.valve", "valves.link_valve.between", "volumes.front_accumulator.volume",
        "gas.gamma", "springs.front.pressure", "supplies.feed", "valves.link_valve.kind", "valves.front_valve.spring",
        "valves.lev", "valves.lev.kind", "valves.lev.supply", "valves.rear_valve.cracking_pressure"]  # fmt: skip
VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["front", "rear", "atmosphere", "front_valve", "1 L", "-3 psi", "2 kg", "heave_pitch_roll", "levelling", "check", "on_off"]),
    st.lists(st.one_of(st.floats(-2, 2), st.text(max_size=4)), max_size=4),
    st.dictionaries(st.sampled_from(["pressure", "volume", "x"]), st.floats(-1e6, 1e6), max_size=2),
)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=4))
def test_any_change_to_a_description_loads_or_is_refused_in_one_line(tmp_path_factory, changes):
    raw = copy.deepcopy(tomllib.loads((RIGS / "beam_two_springs.toml").read_text()))
    for key, value in changes:
        node = raw
        *head, last = key.split(".")
        for part in head:
            node = node.setdefault(part, {}) if isinstance(node.get(part, {}), dict) else {}
        if value is None:
            node.pop(last, None)
        else:
            node[last] = value
    folder = tmp_path_factory.mktemp("fuzz")
    try:
        path = write(folder, raw)
    except (TypeError, ValueError):
        return  # TOML cannot hold it (NaN keys, None): not a file a user could write
    try:
        described = load_description(str(path))
        trim(described)
    except ScenarioError as err:
        assert "\n" not in str(err) and str(err).startswith(str(path))
    except KeyedError as err:
        assert err.key.split(".")[0] in ("springs", "carrier")


@pytest.mark.parametrize("name", ["wang2012", "beam_two_springs", "four_post_body"])
def test_the_generated_mjcf_loads_in_plain_mujoco_and_rests_at_the_trim(name):
    """Held at the home keyframe (every spring force its trim load, every post at its offset) nothing moves, and MuJoCo warns of nothing."""
    import mujoco

    from twin.rig.description.mjcf import mjcf

    described = load_description(name)
    model = mujoco.MjModel.from_xml_string(mjcf(described))
    d = described.description
    assert (model.nq, model.ntendon, model.nu) == (
        len(d.posts) + {"heave": 1, "heave_pitch": 2, "heave_pitch_roll": 3}[d.carrier.dof],
        len(d.springs),
        len(d.springs) + len(d.posts),
    )
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(2000):  # 1 s
        mujoco.mj_step(model, data)
    assert abs(data.qpos).max() < 1e-9
    assert not any(w.number for w in data.warning)


def test_the_generated_thesis_mjcf_has_the_dynamics_of_the_shipped_rig_xml():
    """Every quantity that moves the rig (masses and inertias of the moving bodies, friction, damping, stops, the servo's
    gains, the home keyframe) equal to rig.xml with the parameters applied: the generated model can replace it."""
    import mujoco

    from twin.rig.description.mjcf import mjcf
    from twin.rig.model import Rig

    generated = mujoco.MjModel.from_xml_string(mjcf(load_description("wang2012")))
    shipped = Rig(RigParams(), 0.0005).model
    moving = slice(2, None)  # the world and the fixed frame do not move
    for field in ("body_mass", "body_inertia", "body_ipos", "body_iquat"):
        assert np.array_equal(getattr(generated, field)[moving], getattr(shipped, field)[moving]), field
    for field in ("dof_frictionloss", "dof_damping", "dof_armature", "jnt_range", "dof_solref", "tendon_range", "tendon_damping",
                  "tendon_frictionloss", "tendon_solref_fri", "tendon_solref_lim", "tendon_solimp_lim", "actuator_gainprm",
                  "actuator_biasprm", "actuator_forcerange", "actuator_ctrlrange", "key_ctrl", "key_qpos"):  # fmt: skip
        assert np.array_equal(getattr(generated, field), getattr(shipped, field)), field
    assert generated.opt.timestep == shipped.opt.timestep and generated.opt.integrator == shipped.opt.integrator
