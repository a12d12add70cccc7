"""User controllers (``[controller] type = "python"``): the skyhook example equals the built-in, loading errors are
exit-2 one-liners naming the key, runtime errors end the run with ``controller_error``, compare, sweep, entry points."""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import short_sine
from twin import compare, run_scenario, sweep
from twin.cli import main
from twin.control import Controller, plugins, specs
from twin.rig.channels import CHANNEL_NAMES
from twin.scenario import ScenarioError, load, load_text
from twin.sweep import table
from twin.sweep.cache import variant_key

from .test_record import assert_files_valid

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "controllers" / "skyhook_plugin.toml"
SHORT = ["duration='2 s'", "settle_time='0.5 s'"]
VOLATILE = {"wall_time_s", "realtime_factor"}

LAW = """\
from twin.control import Controller


class Held(Controller):
    param_units = {"voltage": "V"}
    signals = ("volts_v",)

    def __init__(self, rate, voltage=6.5, label="x"):
        super().__init__(rate)
        if not 0 <= voltage <= 10:
            raise ValueError(f"voltage {voltage} outside 0-10 V")
        self.voltage = voltage

    def update(self, t, xs, xd, ps_gauge):
        return self.voltage

    def outputs(self):
        return (self.voltage,)


class Failing(Controller):
    def __init__(self, rate, what="raise", at=0.2):
        super().__init__(rate)
        self.what, self.at = what, at

    def update(self, t, xs, xd, ps_gauge):
        if t < self.at:
            return 6.0
        if self.what == "raise":
            raise ZeroDivisionError("the law divided by zero")
        return {"nan": float("nan"), "inf": float("inf"), "string": "7 V", "none": None}[self.what]


class Unitless(Controller):
    def __init__(self, rate, v_on=5.0):
        super().__init__(rate)
        self.v_on = float(v_on)

    def update(self, t, xs, xd, ps_gauge):
        return self.v_on


class NotALaw:
    pass


class Abstract(Controller):
    pass
"""

SCENARIO = short_sine('type = "python"\nclass = "{cls}"\nrate = "1 kHz"\n[controller.params]\n{params}', name="plugin")


def _scenario(folder: Path, cls: str = "law.py:Held", params: str = 'voltage = "6.5 V"', name: str = "s.toml") -> Path:
    (folder / "law.py").write_text(LAW)
    path = folder / name
    path.write_text(SCENARIO.format(cls=cls, params=params))
    return path


def _physical(run) -> dict:
    return {k: run.channels[k] for k in CHANNEL_NAMES}


def test_skyhook_plugin_equals_the_builtin_bit_for_bit():
    plugin = run_scenario(EXAMPLE, overrides=SHORT)
    builtin = run_scenario(EXAMPLE, overrides=SHORT + ["controller={type='skyhook', mode='continuous', rate='1 kHz'}"])
    assert plugin.status == builtin.status == "completed"
    a, b = _physical(plugin), _physical(builtin)
    assert all(np.array_equal(a[k], b[k]) for k in CHANNEL_NAMES), [k for k in CHANNEL_NAMES if not np.array_equal(a[k], b[k])]
    assert {k: v for k, v in plugin.metrics.items() if k not in VOLATILE} == {k: v for k, v in builtin.metrics.items() if k not in VOLATILE}
    for name in ("vs_m_s", "vr_m_s", "f_demand_n", "c_n_s_m"):  # the signals both expose, by the same names
        assert np.array_equal(plugin.channels[f"ctrl_{name}"], builtin.channels[f"ctrl_{name}"])
    assert plugin.units["ctrl_f_demand_n"] == "N"


def test_params_take_units_and_reach_the_constructor(tmp_path):
    loaded = load(_scenario(tmp_path, params='voltage = "6500 mV"\nlabel = "kept as given"'))
    assert loaded.scenario.controller.params == {"voltage": "6500 mV", "label": "kept as given"}
    built = loaded.scenario.controller.build(loaded.base_dir)
    assert built.voltage == pytest.approx(6.5) and built.rate == 1000.0
    run = run_scenario(loaded)
    assert run.status == "completed" and np.all(run.channels["valve_voltage_v"] == built.voltage)
    assert np.all(run.channels["ctrl_volts_v"] == built.voltage) and run.units["ctrl_volts_v"] == "V"


def test_a_module_class_spec(tmp_path, monkeypatch):
    (tmp_path / "mylaws.py").write_text(LAW)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = tmp_path / "m.toml"
    path.write_text(SCENARIO.format(cls="mylaws:Held", params="voltage = 7"))
    assert run_scenario(path).channels["valve_voltage_v"][-1] == 7.0


def test_an_entry_point_names_an_installed_class(tmp_path, monkeypatch):
    (tmp_path / "installed_laws.py").write_text(LAW)
    monkeypatch.syspath_prepend(str(tmp_path))
    fake = [metadata.EntryPoint(name="held", value="installed_laws:Held", group=plugins.ENTRY_POINT_GROUP)]
    monkeypatch.setattr(plugins.metadata, "entry_points", lambda group: fake if group == plugins.ENTRY_POINT_GROUP else [])
    path = _scenario(tmp_path, cls="held", params='voltage = "5 V"')
    assert run_scenario(path).channels["valve_voltage_v"][-1] == 5.0
    assert variant_key(load(path))  # the cache key finds the module's source
    path.write_text(SCENARIO.format(cls="nope", params=""))
    with pytest.raises(ScenarioError, match=r"controller\.class: .*'nope' \(installed: held\)"):
        load(path)


def test_the_resolved_scenario_holds_a_plugins_quantities_in_si(tmp_path):
    """Issue 28 item 9: scenario.resolved.json is SI (docs/outputs.md), a plugin's params in its class's param_units too;
    the others as written. The sweep's cache key (the resolved scenario) is then the same for the same quantity."""
    from twin.scenario import dump_resolved

    path = _scenario(tmp_path, params='voltage = "6500 mV"\nlabel = "2 V, kept as given"')
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--no-record", "--no-plots"]) == 0
    resolved = json.loads((tmp_path / "out" / "scenario.resolved.json").read_text())
    assert resolved["controller"]["params"] == {"voltage": 6.5, "label": "2 V, kept as given"}
    assert "kept as written" in (ROOT / "docs" / "outputs.md").read_text().split("scenario.resolved.json")[1].split("\n* ")[0]
    assert load(path).scenario.controller.params["voltage"] == "6500 mV"  # the scenario itself is as written
    bare = _scenario(tmp_path, params='voltage = 6.5\nlabel = "2 V, kept as given"', name="bare.toml")
    assert dump_resolved(load(bare)) == dump_resolved(load(path)) and variant_key(load(bare)) == variant_key(load(path))


LOAD_ERRORS = [
    ("missing.py:Held", "", "controller.class", "not found"),
    ("law.py:Missing", "", "controller.class", "no class 'Missing'"),
    ("law.py:NotALaw", "", "controller.class", "expected a subclass of twin.control.Controller"),
    ("law.py:Abstract", "", "controller.class", "does not implement update"),
    ("no_such_module_xyz:Law", "", "controller.class", "cannot import"),
    ("no-such-entry-point", "", "controller.class", "entry point"),
    ("law.py:Held", "gain = 3", "controller.params.gain", "refuses them"),
    ("law.py:Held", 'voltage = "6 m"', "controller.params.voltage", "V"),
    ("law.py:Held", 'voltage = "6"', "controller.params.voltage", "unit"),
    ("law.py:Held", "voltage = 12", "controller.params", "raised ValueError: voltage 12.0 outside 0-10 V"),
    ("law.py:Unitless", 'v_on = "7 V"', "controller.params.v_on", "declare its SI unit on the class (param_units = {'v_on': ...}"),
    ("law.py:Held", "rate = 5", "controller.params", "other than 'rate'"),
]


@pytest.mark.parametrize("command", ["check", "run"])
@pytest.mark.parametrize("cls, params, key, message", LOAD_ERRORS)
def test_loading_errors_are_one_line_exit_2(cls, params, key, message, command, tmp_path, capsys):
    path = _scenario(tmp_path, cls=cls, params=params)
    code = main([command, str(path)] + (["--out", str(tmp_path / "out")] if command == "run" else []))
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f": {key}:" in err and message in err, err
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_a_plugin_file_that_fails_to_import_is_a_controller_class_error(tmp_path):
    path = _scenario(tmp_path)
    (tmp_path / "law.py").write_text("import nothing_of_that_name\n")
    with pytest.raises(ScenarioError, match=r"controller\.class: .*law\.py raised ModuleNotFoundError"):
        load(path)


@pytest.mark.parametrize(
    "what, detail",
    [
        ("raise", "ZeroDivisionError: the law divided by zero"),
        ("nan", "update returned nan V"),
        ("inf", "update returned inf V"),
        ("string", "update returned '7 V' (str)"),
        ("none", "update returned None (NoneType)"),
    ],
)
def test_a_failing_update_ends_the_run_with_controller_error(what, detail, tmp_path):
    run = run_scenario(_scenario(tmp_path, cls="law.py:Failing", params=f'what = "{what}"'))
    assert run.status == "controller_error" and not run.passed
    (event,) = [e for e in run.events if e.terminal]
    assert event.name == "controller_error" and detail in event.detail and event.time_s == pytest.approx(0.2)
    assert run.channels["t_s"][-1] < 0.2 and np.all(run.channels["valve_voltage_v"] == 6.0)


def test_a_failing_update_exits_1_with_valid_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(_scenario(tmp_path, cls="law.py:Failing", params='what = "nan"')), "--out", str(out)]) == 1
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["status"] == "controller_error" and doc["passed"] is False
    assert doc["events"][-1]["name"] == "controller_error" and doc["events"][-1]["terminal"]
    assert_files_valid(out)


def test_a_missing_plugin_file_is_said_to_be_where_it_was_looked_for(tmp_path, monkeypatch, capsys):
    """Issue 28 item 9: a scenario's relative class file starts at its folder, a --controllers one at the current
    directory (docs/controllers-yours.md); the message said the scenario's folder for both. It names the file looked
    for and, for a relative spec, the folder it started at."""
    scenario = _scenario(tmp_path, cls="sub/nofile.py:X", params="")
    assert main(["check", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert f"a relative path starts at {tmp_path}), {tmp_path / 'sub' / 'nofile.py'} not found" in err, err
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    valid = _scenario(tmp_path, name="valid.toml")
    assert main(["compare", str(valid), "--controllers", "python:nofile.py:X", "--out", str(tmp_path / "cmp")]) == 2
    err = capsys.readouterr().err
    assert f"{elsewhere / 'nofile.py'} not found" in err and "scenario's folder" not in err and str(tmp_path / "nofile.py") not in err, err


def test_compare_parses_and_runs_a_plugin_spec(tmp_path, monkeypatch):
    assert specs.parse_controller("python:controllers/my_law.py:MyLaw+gain=2.5+q='1 m'+rate=500") == {
        "type": "python",
        "class": "controllers/my_law.py:MyLaw",
        "params": {"gain": 2.5, "q": "'1 m'"},
        "rate": 500.0,
    }
    assert specs.parse_controller("python:my-law") == {"type": "python", "class": "my-law"}
    with pytest.raises(ScenarioError, match="expected \\+key=value"):
        specs.parse_controller("python:law.py:Held+voltage")
    loaded = load(_scenario(tmp_path))
    monkeypatch.chdir(tmp_path)  # a compare spec's relative file starts at the current directory
    results = compare.run(loaded, ["fixed:7V", "python:law.py:Held+voltage=7 V", "python:law.py:Failing"], workers=2)
    (_, fixed), (_, plugin), (_, failing) = results
    assert plugin["status"] == "completed" and plugin["rms_xs_m"] == fixed["rms_xs_m"]
    assert failing["status"] == "controller_error" and failing["events"] == ["controller_error"]
    with pytest.raises(ScenarioError, match=r"controller\.class"):
        compare.variants(loaded, ["python:law.py:Nope"], False)


def test_sweep_over_a_plugin_param_and_the_cache_sees_the_file(tmp_path):
    _scenario(tmp_path, name="base.toml")
    spec_path = tmp_path / "sweep.toml"
    spec_path.write_text('base = "base.toml"\n[[parameter]]\nkey = "controller.params.voltage"\nvalues = ["5 V", "8 V"]\n')
    spec = sweep.load(spec_path)
    sweep.run(spec, tmp_path / "out", workers=2, plots=False)
    rows = table.read(tmp_path / "out").to_pylist()
    assert [r["status"] for r in rows] == ["completed", "completed"]
    assert rows[0]["valve_voltage_mean_v"] == 5.0 and rows[1]["valve_voltage_mean_v"] == 8.0
    loaded = load(tmp_path / "base.toml")
    before = variant_key(loaded)
    (tmp_path / "law.py").write_text(LAW.replace("return self.voltage\n", "return self.voltage * 1.0\n"))
    assert variant_key(loaded) != before  # an edited plugin is rerun, not read from the cache


def test_a_sweep_variant_whose_plugin_fails_is_an_error_row(tmp_path):
    from twin.sweep.worker import run_variant

    out = run_variant({"key": "k", "loaded": load(_scenario(tmp_path, cls="law.py:Failing", params="")), "record_dir": None})
    assert out["status"] == "controller_error" and out["error"].startswith("controller_error at 0.200 s: ZeroDivisionError")


def test_the_api_runs_a_plugin_instance_too(tmp_path):
    _scenario(tmp_path)  # writes law.py
    loaded = load_text(SCENARIO.format(cls="law.py:Held", params=""), folder=tmp_path)
    law = loaded.scenario.controller.build(tmp_path)
    assert isinstance(law, Controller)
    run = run_scenario(loaded, controller=law)
    assert run.status == "completed" and run.channels["valve_voltage_v"][-1] == 6.5


def test_the_example_sweep_varies_the_plugin_gain():
    spec = sweep.load(ROOT / "examples" / "controllers" / "skyhook_c_sky.toml")
    gains = [load(spec.base, v.overrides).scenario.controller.build(EXAMPLE.parent).c_sky for v in sweep.generate(spec)]
    assert gains == [500.0, 1000.0, 1500.0, 2000.0, 3000.0]
