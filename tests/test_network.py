"""The pneumatic network and the described rig's loop (issue 25, items 1, 5 and 6): physics checks with numbers.

* the network's gas step with one spring, one path and one volume is the single circuit's step bit for bit;
* a closed rigid network conserves gas mass and energy (1e-12) while its pressures equalize; a supply fills a
  spring towards its pressure and never past it, the atmosphere empties one towards ambient and never below;
* N identical units in parallel under N times the mass move like one unit (1e-9);
* each shipped rig's linearized modes match the linear calculation from its description (mass and stiffness
  matrices: closed-valve adiabatic spring rates on the spring positions) within 3 %, and a cross-link between
  two springs lowers the pitch stiffness by the pneumatic term the linear formula gives.
"""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tomli_w

import twin
from tests.test_rig_description import _cli
from twin.analysis.network_modes import network_modes
from twin.rig.description import load_description
from twin.rig.description.catalogue import RIGS
from twin.rig.description.gas import network_gas
from twin.rig.description.trim import trim
from twin.rig.params import RigParams
from twin.rig.pneumatics.network import S_V0, S_XR
from twin.rig.pneumatics.physical import PhysicalModel
from twin.run.network import NetworkRun
from twin.scenario import ScenarioError
from twin.util.schema import KeyedError

DT = 5e-4
ROOT = Path(__file__).resolve().parents[1]


def raw_of(name: str) -> dict:
    return copy.deepcopy(tomllib.loads((RIGS / f"{name}.toml").read_text()))


def described(tmp_path, raw: dict, name: str = "rig.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(raw))
    return load_description(str(path))


def test_one_circuit_of_the_network_is_the_single_circuit_model_bit_for_bit():
    net = network_gas(load_description("wang2012"), DT)
    single = PhysicalModel(RigParams())
    rng = np.random.default_rng(3)
    for k in range(6000):  # 3 s: the valve closing, opening, the flow reversing
        xr = 0.02 * math.sin(2 * math.pi * 1.7 * k * DT) + 1e-4 * rng.standard_normal()
        opening = min(1.0, max(0.0, 0.5 + 0.6 * math.sin(2 * math.pi * 0.7 * k * DT)))
        force = single.advance(xr, opening, DT)
        assert net.advance(np.array([xr]), np.array([opening]))[0] == force, k
        assert (net.pressure("spring"), net.pressure("accumulator")) == (single.ps, single.pr)
        assert net.mass_flow("pipe") == single.mdot


def test_a_closed_rigid_network_conserves_mass_and_energy_while_its_pressures_equalize(tmp_path):
    raw = raw_of("beam_two_springs")
    raw["springs"]["front"]["pressure"] = "80 psi"  # absolute, against the rear's 71 psi: air moves through the three valves
    raw["thermal"] = {"time_constant": math.inf}  # adiabatic walls: the gas's internal energy is all its energy
    gas = network_gas(described(tmp_path, raw), DT)
    mass, energy = gas.gas_mass(), gas.internal_energy()
    held = gas.sp[:, S_XR].copy()  # where the trim let the carrier settle (the front pressure given)
    for _ in range(40000):  # 20 s with every valve wide open, the springs held there
        gas.advance(held, np.ones(3))
    assert gas.gas_mass() == pytest.approx(mass, rel=1e-12)
    assert gas.internal_energy() == pytest.approx(energy, rel=1e-12)
    pressures = [gas.pressure(c) for c in ("front", "rear", "front_accumulator", "rear_accumulator")]
    assert max(pressures) - min(pressures) < 1e-3 * max(pressures)


def test_a_supply_fills_a_spring_towards_its_pressure_and_the_atmosphere_empties_it_towards_ambient(tmp_path):
    raw = raw_of("wang2012")
    raw["supplies"] = {"feed": {"pressure": "120 psi"}}
    raw["valves"]["fill"] = {"between": ["feed", "spring"]}
    raw["valves"]["vent"] = {"between": ["spring", "atmosphere"]}
    gas = network_gas(described(tmp_path, raw), DT)
    supply = gas.pressure("feed")
    filling = []
    for _ in range(20000):
        gas.advance(np.zeros(1), np.array([0.0, 1.0, 0.0]))  # the main valve shut, the fill valve open
        filling.append(gas.pressure("spring"))
    assert all(b >= a for a, b in zip(filling, filling[1:], strict=False)) and filling[-1] <= supply
    assert filling[-1] > 0.99 * supply
    ambient = raw_of("wang2012").get("gas", {}).get("ambient_pressure", 101325.0)
    for _ in range(40000):
        gas.advance(np.zeros(1), np.array([0.0, 0.0, 1.0]))  # vented
        assert gas.pressure("spring") >= ambient
    assert gas.pressure("spring") < ambient * 1.01


def test_n_identical_units_in_parallel_under_n_times_the_mass_move_like_one(tmp_path):
    """Below the bump stops and without dry friction: MuJoCo regularizes a soft constraint (a friction row, a stop)
    by the inverse mass that row sees, which is not the same for one unit and for N units under a heavier carrier
    (with the friction of the thesis rig scaled N times the difference is 8e-8, measured)."""
    n = 3
    one = raw_of("wang2012")
    one["carrier"]["guide_friction"] = 0.0
    one["springs"]["spring"]["bag_friction"] = 0.0
    many = copy.deepcopy(one)
    many["carrier"]["mass"] = n * one["carrier"]["mass"]
    for table in ("posts", "springs", "pipes", "valves", "volumes"):
        many[table] = {}
    for i in range(n):
        many["posts"][f"post{i}"] = dict(one["posts"]["table"], position=[0.3 * i, 0.0])
        many["springs"][f"bag{i}"] = dict(one["springs"]["spring"], post=f"post{i}", position=[0.3 * i, 0.0])
        many["pipes"][f"line{i}"] = dict(one["pipes"]["pipe"], between=[f"bag{i}", f"tank{i}"], valve=f"valve{i}")
        many["valves"][f"valve{i}"] = dict(one["valves"]["valve"])
        many["volumes"][f"tank{i}"] = dict(one["volumes"]["accumulator"])
    t = np.arange(8001) * DT  # 4 s of a 0.2 in sine at 11 rad/s, the valves at 6 V
    base = 0.2 * 0.0254 * np.sin(11 * t)
    single = NetworkRun(described(tmp_path, one, "one.toml"), voltages={"valve": 6.0}).run(base[None])
    parallel = NetworkRun(described(tmp_path, many, "many.toml"), voltages={f"valve{i}": 6.0 for i in range(n)}).run(np.tile(base, (n, 1)))
    assert single.hits == {"spring": 0}
    for a, b in (("xs_m", "xs_m"), ("xr_spring_m", "xr_bag1_m"), ("p_spring_pa", "p_bag2_pa"), ("p_accumulator_pa", "p_tank0_pa")):
        x, y = single.channels[a], parallel.channels[b]
        assert np.max(np.abs(x - y)) <= 1e-9 * np.max(np.abs(x)), a


def linear_frequencies(d) -> list[float]:
    """The undamped natural frequencies [Hz] of M^-1 K: M the carrier's mass and inertias, K the closed-valve adiabatic
    spring rates ``gamma p A dV/dx / V - dA/dx (p - pa)`` placed at the springs (heave 1, pitch -x, roll +y)."""
    spec, t = d.description, trim(d)
    gas = network_gas(d, DT, t)
    n = {"heave": 1, "heave_pitch": 2, "heave_pitch_roll": 3}[spec.carrier.dof]
    k_matrix = np.zeros((n, n))
    for j, (name, s) in enumerate(spec.springs.items()):
        p = t.springs[name].pressure
        k = spec.gas.gamma * p * s.aeff0 * s.dvdx / gas.sp[j, S_V0] - s.aeff_slope * (p - spec.gas.ambient_pressure)
        lever = np.array([1.0, -s.position[0], s.position[1]])[:n]
        k_matrix += k * np.outer(lever, lever)
    mass = np.diag([spec.carrier.mass, spec.carrier.inertia[1], spec.carrier.inertia[0]][:n])
    return sorted(float(w) / (2 * math.pi) for w in np.sqrt(np.linalg.eigvals(np.linalg.solve(mass, k_matrix)).real))


@pytest.mark.parametrize("name", ["wang2012", "beam_two_springs", "four_post_body"])
def test_the_linearized_modes_match_the_linear_calculation_from_the_description(name):
    d = load_description(name)
    modes = network_modes(d)
    expected = linear_frequencies(d)
    assert len(modes) == len(expected)
    for mode, frequency in zip(modes, expected, strict=True):
        assert mode.frequency_hz == pytest.approx(frequency, rel=0.03), mode


def test_a_cross_link_lowers_the_pitch_stiffness_by_the_pneumatic_term(tmp_path):
    """Linked by a short wide pipe, front and rear share one pressure: in pitch their volume changes cancel and only
    the area-slope term ``-dA/dx (p - pa)`` stiffens the beam; heave keeps its closed-valve stiffness."""
    raw = raw_of("beam_two_springs")
    raw["pipes"]["cross"] = {"between": ["front", "rear"], "length": "0.3 m", "diameter": "25 mm"}
    d = described(tmp_path, raw)
    spec, t = d.description, trim(d)
    pitch = {m.dominant: m for m in network_modes(d)}["pitch"]
    inertia = spec.carrier.inertia[1]
    pa = spec.gas.ambient_pressure
    linked = sum(-s.aeff_slope * (t.springs[n].pressure - pa) * s.position[0] ** 2 for n, s in spec.springs.items())
    assert inertia * (2 * math.pi * pitch.frequency_hz) ** 2 == pytest.approx(linked, rel=0.03)
    alone = load_description("beam_two_springs")
    closed = inertia * (2 * math.pi * {m.dominant: m for m in network_modes(alone)}["pitch"].frequency_hz) ** 2
    gas = network_gas(alone, DT)
    pneumatic = sum(
        spec.gas.gamma * t.springs[n].pressure * s.aeff0 * s.dvdx / gas.sp[j, S_V0] * s.position[0] ** 2
        for j, (n, s) in enumerate(spec.springs.items())
    )
    measured = inertia * (2 * math.pi * pitch.frequency_hz) ** 2
    assert closed - measured == pytest.approx(pneumatic, rel=0.03)
    assert pneumatic > linked  # the larger part of the beam's closed-valve pitch stiffness


def test_a_levelling_valve_returns_the_height_into_its_dead_band_after_a_load_step():
    run = twin.run_scenario(
        ROOT / "scenarios" / "rigs" / "levelled_spring_load_step.toml", overrides=["duration='30 s'", "events=[{time='5 s', add_mass='50 kg'}]"]
    )
    m, ch = run.metrics, run.result.channels
    spec = load_description("levelled_spring").description.valves["levelling"]
    assert m["peak_height_error_levelling_m"] > spec.dead_band  # the load sank it well outside the band ...
    assert 0.0 < m["relevel_time_levelling_s"] < 10.0  # ... and the valve brought it back
    after = ch["t_s"] >= 5.0 + m["relevel_time_levelling_s"]
    assert np.all(np.abs(ch["xr_spring_m"][after]) <= spec.dead_band / 2)
    # the air it filled in carries the load: about dP V / (R T) with dP = 50 kg g / Aeff (less, as it stops inside the band)
    s = load_description("levelled_spring").description.springs["spring"]
    needed = 50 * 9.80665 / s.aeff0 * s.volume0 / (287.058 * 293.15)
    assert 0.5 * needed < m["air_used_levelling_kg"] < 1.2 * needed
    assert m["air_used_levelling_nl"] == pytest.approx(m["air_used_levelling_kg"] / 1.2922 * 1000, rel=1e-3)
    assert ch["p_tank_pa"][-1] < ch["p_tank_pa"][0]  # the tank gave it


def test_a_check_valve_passes_air_one_way_above_its_cracking_pressure_and_an_on_off_valve_is_open_or_shut(tmp_path):
    raw = raw_of("wang2012")
    raw["volumes"]["tank"] = {"volume": "10 L", "pressure": "90 psi"}
    raw["valves"]["nonreturn"] = {"kind": "check", "between": ["tank", "spring"], "cracking_pressure": "2 psi", "full_open_pressure": "5 psi"}
    gas = network_gas(described(tmp_path, raw), DT)
    for _ in range(20000):
        gas.advance(np.zeros(1), np.zeros(1))  # the main valve shut: only the check valve can pass air
    crack = 2 * 6894.757293168361
    assert gas.pressure("tank") - gas.pressure("spring") == pytest.approx(crack, rel=0.05)  # it shuts at its cracking pressure
    spring = gas.pressure("spring")
    raw["volumes"]["tank"]["pressure"] = "20 psi"  # now the spring is the higher: nothing flows back
    gas = network_gas(described(tmp_path, raw, "back.toml"), DT)
    before = gas.pressure("spring")
    for _ in range(2000):
        gas.advance(np.zeros(1), np.zeros(1))
    assert gas.pressure("spring") == before and spring > before
    raw = raw_of("wang2012")
    raw["valves"]["valve"]["kind"] = "on_off"
    on_off = described(tmp_path, raw, "onoff.toml")
    for volts, opening in ((3.9, 0.0), (4.0, 1.0)):
        run = NetworkRun(on_off, voltages={"valve": volts}).run(np.zeros((1, 201)))
        assert run.channels["valve_opening_valve"][-1] == opening


SINE_6V = """duration = "10 s"
settle_time = "3 s"
[excitation]
type = "sine"
amplitude = "0.5 in"
frequency = "11 rad/s"
[controller]
type = "fixed"
voltage = "6 V"
"""


def test_the_datasheet_spring_reproduces_the_parametric_rig_within_1_percent_rms_xs():
    """The shipped table is the parametric sleeve printed as a datasheet (inches, lbf, in^3, four pressures): read back
    through the area fit and the Akima splines it runs the rig (through the network model) as the parametric spring
    does (through the single circuit's)."""
    parametric = twin.run_scenario(SINE_6V)
    table = twin.run_scenario('rig = "wang2012_datasheet"\n' + SINE_6V)
    assert load_description("wang2012_datasheet").tables  # it is the table's spring that ran
    assert table.metrics["rms_xs_m"] == pytest.approx(parametric.metrics["rms_xs_m"], rel=0.01)
    spring = load_description("wang2012_datasheet").tables["spring"]
    s = RigParams().spring
    for x in np.linspace(-s.stroke, s.stroke, 41):  # the interpolated area and volume against the model they came from
        area, _, volume, _ = spring.at(float(x))
        assert area == pytest.approx(s.aeff0 + s.aeff_slope * x, rel=2e-4)
        assert volume == pytest.approx(s.volume0 + x * (s.dvdx + 0.5 * s.aeff_slope * x), rel=2e-4)


BAD_TABLES = [
    ("heights not increasing", lambda rows: rows.__setitem__(3, rows[2]), "row 3: expected heights increasing"),
    ("volume shrinking", lambda rows: rows.__setitem__(4, rows[4].rsplit(",", 1)[0] + ", 10.0"), "row 4: expected the volume to grow"),
    ("a short table", lambda rows: rows.__delitem__(slice(1, 9)), "covers heights"),
    ("a header without unit", lambda rows: rows.__setitem__(0, rows[0].replace("height [in]", "height")), "header column 1 'height'"),
    ("a pressure that does not fit", lambda rows: rows.__setitem__(7, rows[7].replace(", ", ", 9", 1)), "off the other pressures'"),
]


@pytest.mark.parametrize("what, change, message", BAD_TABLES, ids=[b[0] for b in BAD_TABLES])
def test_a_bad_datasheet_is_one_line_naming_the_spring_and_the_row(tmp_path, what, change, message):
    lines = (RIGS / "thesis_sleeve_datasheet.csv").read_text().splitlines()
    rows = [line for line in lines if not line.startswith("#")]
    change(rows)
    (tmp_path / "sheet.csv").write_text("\n".join(rows) + "\n")
    raw = raw_of("wang2012_datasheet")
    raw["springs"]["spring"]["table"] = "sheet.csv"
    with pytest.raises(ScenarioError) as err:
        described(tmp_path, raw)
    text = str(err.value)
    assert "springs.spring.table" in text and message in text and "\n" not in text, text


def test_given_pressures_let_the_carrier_settle_where_the_trim_says_and_it_stays_there(tmp_path):
    raw = raw_of("beam_two_springs")
    raw["springs"]["front"]["pressure"] = "78 psi"  # absolute, against the 71 psi that carries its share at nominal height
    d = described(tmp_path, raw)
    t = trim(d)
    heave, pitch, _ = t.displacement
    assert t.springs["front"].stroke > 0.005 and pitch < 0  # the front rises: the beam pitches nose up (front down is positive)
    assert sum(s.load for s in t.springs.values()) == pytest.approx(d.description.carrier.mass * 9.80665, rel=1e-9)
    run = NetworkRun(d).run(np.zeros((2, 4001)))  # 2 s, posts still, valves shut
    assert np.max(np.abs(run.channels["xs_m"] - heave)) < 2e-5 and np.max(np.abs(run.channels["pitch_rad"] - pitch)) < 2e-5
    assert run.channels["xr_front_m"][0] == pytest.approx(t.springs["front"].stroke, abs=1e-6)
    raw["springs"]["front"]["pressure"] = "20 psi"  # far too soft: the front would sink past its stop
    with pytest.raises(KeyedError, match=r"cannot rest inside the stops with the pressures given: this spring would stand at -\d+\.\d mm") as err:
        trim(described(tmp_path, raw, "soft.toml"))
    assert err.value.key == "springs.front.pressure"
    code, _, stderr = _cli("check", str(write_scenario(tmp_path, "soft.toml")))
    assert code == 2 and stderr.count("\n") == 1 and "soft.toml: springs.front.pressure: the carrier cannot rest inside the stops" in stderr


def write_scenario(folder: Path, rig: str) -> Path:
    path = folder / "scenario.toml"
    path.write_text(f'duration = "1 s"\n[rig]\ndescription = "{rig}"\n[excitation]\ntype = "none"\n')
    return path


def test_instruments_named_in_the_description_read_what_they_measure(tmp_path):
    raw = raw_of("beam_two_springs")
    raw["sensors"] = {"noise_rms": 0.0, "adc_bits": 0}
    raw["instruments"] = {
        "carrier_front": {"kind": "position", "on": "springs.front", "sensitivity": "0.4 V/in"},
        "rear_table": {"kind": "position", "on": "posts.rear"},
        "tank": {"kind": "pressure", "on": "rear_accumulator", "sensitivity": "0.01 V/psi"},
    }
    d = described(tmp_path, raw)
    t = np.arange(2001) * DT
    run = NetworkRun(d, voltages={"front_valve": 6.0, "rear_valve": 6.0}).run(np.array([0.005 * np.sin(11 * t), 0.005 * np.sin(11 * t - 1)]))
    ch = run.channels
    assert {"sensor_carrier_front_v", "sensor_rear_table_v", "sensor_tank_v"} == {n for n in ch if n.startswith("sensor_")}
    assert np.allclose(ch["sensor_carrier_front_v"], 0.4 / 0.0254 * ch["xs_front_m"], rtol=0, atol=1e-12)
    assert np.allclose(ch["sensor_rear_table_v"], d.description.sensors.position_sensitivity * ch["xd_rear_m"], rtol=0, atol=1e-12)
    assert np.allclose(ch["sensor_tank_v"], 0.01 / 6894.757293168361 * (ch["p_rear_accumulator_pa"] - 101325.0), rtol=1e-12, atol=1e-12)
    raw["instruments"] = {"bad": {"kind": "pressure", "on": "rear_post"}}
    with pytest.raises(
        ScenarioError, match=r"instruments\.bad\.on: a pressure transducer measures a spring or a volume; there is none named 'rear_post'"
    ):
        described(tmp_path, raw, "bad.toml")
    raw["instruments"] = {"which": {"kind": "position", "on": "rear"}}
    with pytest.raises(ScenarioError, match=r"instruments\.which\.on: 'rear' is a spring and a post: write springs\.rear or posts\.rear"):
        described(tmp_path, raw, "ambiguous.toml")


def test_a_tiny_junction_volume_between_two_paths_stays_stable_at_the_physics_step(tmp_path):
    """A 1 mL junction between the valve's path and a short 25 mm pipe: the stiffest network a rig describes. Taken
    path by path with the exponential update it stays positive and conserves mass at the 2 kHz step, and agrees with
    a five times finer step (no stiffness refusal is needed)."""
    raw = raw_of("wang2012")
    raw["volumes"]["node"] = {"volume": "1 mL"}
    raw["pipes"]["pipe"].update(between=["spring", "node"], diameter="25 mm", length="0.1 m")
    raw["pipes"]["wide"] = {"between": ["node", "accumulator"], "diameter": "25 mm", "length": "0.1 m"}
    raw["springs"]["spring"]["pressure"] = "71.2 psi"
    raw["volumes"]["accumulator"]["pressure"] = "40 psi"
    d = described(tmp_path, raw)
    final = {}
    for dt in (5e-4, 1e-4):
        gas = network_gas(d, dt)
        mass = gas.gas_mass()
        for _ in range(int(round(0.5 / dt))):
            gas.advance(np.zeros(1), np.ones(1))
            assert min(gas.pressure(c) for c in ("spring", "node", "accumulator")) > 101325.0
        assert gas.gas_mass() == pytest.approx(mass, rel=1e-12)
        final[dt] = np.array([gas.pressure(c) for c in ("spring", "node", "accumulator")])
    assert final[5e-4] == pytest.approx(final[1e-4], rel=5e-3)
