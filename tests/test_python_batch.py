"""Issue 29 items 2 and 4: batch runs native to Python (a sweep from a dict or TOML text, whole controllers swept) and
one vocabulary of run statuses."""

from __future__ import annotations

from pathlib import Path

import pytest

import twin.sweep as sweep
from twin.control import Controller

ROOT = Path(__file__).resolve().parent.parent
SHORT = ["duration='1 s'", "settle_time='0.2 s'"]
CONTROLLERS = [{"type": "closed"}, {"type": "fixed", "voltage": "6 V"}]


def test_a_sweep_from_a_dict_sweeps_whole_controllers(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)  # relative paths of a table start at the current directory
    spec = sweep.load({"base": "scenarios/default.toml", "set": SHORT, "parameter": [{"key": "controller", "values": CONTROLLERS}]})
    assert spec.name == "sweep" and spec.base == ROOT / "scenarios" / "default.toml" and len(sweep.generate(spec)) == 2
    result = sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    assert [(row["label"], row["status"]) for row in result.rows] == [
        ("controller=closed", "completed"),
        ("controller=fixed voltage=6 V", "completed"),
    ]
    table = sweep.read(tmp_path / "out").to_pylist()
    assert [row["status"] for row in table] == ["completed", "completed"] and table[1]["rms_xs_m"] != table[0]["rms_xs_m"]


def test_a_sweep_from_toml_text_and_its_errors_name_the_source(monkeypatch):
    monkeypatch.chdir(ROOT)
    text = 'base = "scenarios/default.toml"\n[[parameter]]\nkey = "rig.accumulator.volume"\nvalues = ["2 gal", "5 gal"]\n'
    assert len(sweep.generate(sweep.load(text))) == 2
    with pytest.raises(sweep.SweepError, match=r"^<sweep table>: parameter: missing required key"):
        sweep.load({"base": "scenarios/default.toml"})
    with pytest.raises(sweep.SweepError, match=r"^<sweep text>: base: expected an existing scenario file"):
        sweep.load('base = "nowhere.toml"\n[[parameter]]\nkey = "duration"\nvalues = ["1 s"]\n')


class _Switching(Controller):
    """A law with a dimensionless signal (no unit in its name) and a dimensional one."""

    signals = ("mode", "demand_n")

    def update(self, t, xs, xd, ps):
        return 6.0

    def outputs(self):
        return (1.0, 10.0)


def test_one_spelling_of_a_dimensionless_unit():
    import twin

    run = twin.run_scenario(ROOT / "scenarios" / "default.toml", overrides=SHORT, controller=_Switching(1000.0), plots=False)
    assert run.units["ctrl_mode"] == "1" == run.units["valve_opening"] and run.units["ctrl_demand_n"] == "N"


class _Seven(Controller):
    name = "seven"

    def update(self, t, xs, xd, ps):
        return 7.0


def _seven() -> Controller:
    return _Seven(1000.0)


def test_compare_from_python_takes_specs_tables_instances_and_factories_and_returns_a_table_with_units():
    import twin.compare as compare

    results = compare.run(
        ROOT / "scenarios" / "default.toml",
        ["closed", {"type": "fixed", "voltage": "7 V", "label": "table"}, _Seven(1000.0), _seven],
        overrides={"duration": "1 s", "settle_time": "0.2 s"},
        workers=1,
    )
    table = results.table()
    assert table.column("label").to_pylist() == ["closed", "table", "seven", "_seven"]
    assert set(table.column("status").to_pylist()) == {"completed"}
    xs = table.column("rms_xs_m").to_pylist()
    assert xs[1] == xs[2] == xs[3] != xs[0]  # the instance, the factory and the table are the same 7 V law
    assert table.schema.field("rms_xs_m").metadata == {b"unit": b"m"} and table.schema.field("bumpstop_hits").metadata == {b"unit": b"1"}
    named = compare.run(ROOT / "scenarios" / "default.toml", {"shut": "closed", "mine": _seven}, overrides=SHORT, workers=1)
    assert [v.label for v, _ in named] == ["shut", "mine"]


@pytest.mark.parametrize(
    "controllers, message",
    [
        ([_Seven], "the class itself: give an instance"),
        ([_Seven(500.0)], "rate"),
        (["closed", "closed"], "two variants are labelled 'closed'"),
        ([3.5], "expected a spec ('fixed:7V'), a controller table, a Controller instance or a zero-argument factory"),
    ],
    ids=["a class", "a rate that is not the scenario's", "one label twice", "a number"],
)
def test_a_controller_compare_cannot_take_is_named(controllers, message):
    import twin.compare as compare
    from twin.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=None) as err:
        compare.run(ROOT / "scenarios" / "default.toml", controllers, overrides=SHORT, workers=1)
    assert message in str(err.value)


def test_a_swept_quantity_comes_back_in_si_and_in_the_unit_the_sweep_gave(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    spec = sweep.load(
        {"base": "scenarios/default.toml", "set": SHORT, "parameter": [{"key": "rig.accumulator.volume", "values": ["2 gal", "5 gal"]}]}
    )
    sweep.run(spec, tmp_path / "out", workers=1, plots=False)
    table = sweep.read(tmp_path / "out")
    assert table.column("rig.accumulator.volume").to_pylist() == pytest.approx([2 * 3.785411784e-3, 5 * 3.785411784e-3])
    assert table.column("rig.accumulator.volume [gal]").to_pylist() == pytest.approx([2.0, 5.0])
    assert table.schema.field("rig.accumulator.volume [gal]").metadata[b"unit"] == b"gal"


def test_a_sweep_from_python_takes_specs_tables_instances_and_factories(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    spec = sweep.load({"base": "scenarios/default.toml", "set": SHORT, "parameter": [{"key": "rig.carrier.mass", "values": ["200 kg", "260 kg"]}]})
    controllers = ["closed", {"type": "fixed", "voltage": "7 V", "label": "table"}, _Seven(1000.0), _seven]
    result = sweep.run(spec, tmp_path / "out", workers=1, plots=False, controllers=controllers)
    labels = [row["controller"] for row in result.rows]
    assert labels == ["closed", "closed", "table", "table", "seven", "seven", "_seven", "_seven"]
    assert {row["status"] for row in result.rows} == {"completed"}
    xs = {(row["controller"], row["rig.carrier.mass"]): row["rms_xs_m"] for row in result.rows}
    assert xs[("table", 200.0)] == xs[("seven", 200.0)] == xs[("_seven", 200.0)] != xs[("closed", 200.0)]  # one 7 V law, three ways
    assert xs[("seven", 200.0)] != xs[("seven", 260.0)]
    assert len(list((tmp_path / "out" / "cache").glob("*.json"))) == 4  # the objects' runs are not cached: an object is no key
    again = sweep.run(spec, tmp_path / "out", workers=1, plots=False, controllers=controllers)
    assert (again.reused, again.executed) == (4, 4)


@pytest.mark.parametrize(
    "controllers, message",
    [
        ([_Seven], "the class itself: give an instance"),
        ([_Seven(500.0)], "controllers: seven: .*controller.rate: expected the rate of the controller given"),
        (["closed", "closed"], "two entries are labelled alike"),
    ],
    ids=["a class", "a rate that is not the scenario's", "one label twice"],
)
def test_a_controller_a_sweep_cannot_take_is_named_before_any_run(controllers, message, tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    spec = sweep.load({"base": "scenarios/default.toml", "set": SHORT, "parameter": [{"key": "rig.carrier.mass", "values": ["200 kg"]}]})
    with pytest.raises(sweep.SweepError, match=message):
        sweep.run(spec, tmp_path / "out", workers=1, plots=False, controllers=controllers)
    assert not (tmp_path / "out" / "cache").exists()


def test_quantities_come_back_in_si_with_the_unit_the_user_gave_beside_them(tmp_path):
    import json

    import twin
    from twin.scenario.written import is_quantity, written_quantities

    run = twin.run_scenario(
        ROOT / "scenarios" / "default.toml",
        overrides={"rig.accumulator.volume": "2 gal", "duration": "1 s", "settle_time": "0.2 s"},
        out=tmp_path / "run",
        plots=False,
        record=False,
    )
    assert run.loaded.scenario.rig.accumulator.volume == pytest.approx(2 * 3.785411784e-3)  # SI
    assert run.as_written["rig.accumulator.volume"] == "2 gal" and run.as_written["controller.rate"] == "1 kHz"
    resolved = json.loads((tmp_path / "run" / "scenario.resolved.json").read_text())
    assert resolved["as_written"] == run.as_written and resolved["rig"]["accumulator"]["volume"] == pytest.approx(0.0075708235)
    assert written_quantities({"excitation": {"table": "7.3", "type": "sum_of_sines"}, "cs": [{"v": "6 V"}], "t": 5}) == {"cs[1].v": "6 V"}
    assert is_quantity("-3.5e3 Pa") and is_quantity("20 °C") and not is_quantity("7.3") and not is_quantity("hybrid")
