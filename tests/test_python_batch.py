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
