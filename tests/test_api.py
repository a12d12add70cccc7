"""The run API (:func:`twin.run_scenario`): one run path for scripts, the CLI, sweeps and comparisons."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import twin
from tests.test_cli import GOOD
from twin.cli import main
from twin.control.base import Controller
from twin.control.passive import FixedVoltage
from twin.files.folder import load_timeseries
from twin.scenario import ScenarioError

ROOT = Path(__file__).resolve().parent.parent

# the command-line tests' one-second sine, 1.5 s long with a settle time and an expectation
SHORT = (
    'name = "short"\nsettle_time = "0.5 s"\n'
    + GOOD.replace('duration = "1 s"', 'duration = "1.5 s"')
    + '[[expect]]\nmetric = "max_abs_xr_m"\nmax = "2 in"\n'
)


def _same_run(a: twin.Run, b: twin.Run) -> None:
    assert a.channels.keys() == b.channels.keys()
    for name in a.channels:
        assert np.array_equal(a.channels[name], b.channels[name]), name
    skip = {"wall_time_s", "realtime_factor"}
    assert {k: v for k, v in a.metrics.items() if k not in skip} == pytest.approx({k: v for k, v in b.metrics.items() if k not in skip}, rel=0, abs=0)


def test_a_path_toml_text_and_a_table_run_the_same(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    by_path = twin.run_scenario(path)
    by_text = twin.run_scenario(SHORT)
    by_table = twin.run_scenario(tomllib.loads(SHORT))
    _same_run(by_path, by_text)
    _same_run(by_path, by_table)
    assert by_path.status == "completed" and by_path.passed and by_path.folder is None
    assert len(by_path.channels["t_s"]) == 1501  # 1.5 s at the 1 kHz control rate, both ends
    assert by_path.units["xs_m"] == "m" and by_path.units["ps_pa"] == "Pa" and by_path.units["t_s"] == "s"


def test_overrides_apply_as_with_set_and_are_named_in_errors():
    run = twin.run_scenario(SHORT, overrides=["controller.voltage='8 V'"])
    assert run.channels["valve_voltage_v"][-1] == 8.0
    with pytest.raises(ScenarioError, match=r"settle_time: expected less than duration .*from --set duration='0.2 s'"):
        twin.run_scenario(SHORT, overrides=["duration='0.2 s'"])


def test_the_api_writes_the_folder_twin_run_writes(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    api = twin.run_scenario(path, out=tmp_path / "api")
    assert main(["run", str(path), "--out", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    assert api.folder == tmp_path / "api"
    for name in ("scenario.toml", "scenario.resolved.json", "timeseries.npz", "metrics.json", "recording.rrd", "log.mcap"):
        assert (tmp_path / "api" / name).is_file() and (tmp_path / "cli" / name).is_file(), name
    a, c = (json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("api", "cli"))
    for doc in (a, c):
        doc.pop("wall_time_s"), doc.pop("realtime_factor")
    assert a == c and a["passed"] is True
    ta, tc = load_timeseries(tmp_path / "api"), load_timeseries(tmp_path / "cli")
    assert all(np.array_equal(ta[k], tc[k]) for k in ta) and ta.keys() == tc.keys()


def test_record_false_writes_the_folder_without_recordings(tmp_path):
    twin.run_scenario(SHORT, out=tmp_path, record=False)
    assert (tmp_path / "metrics.json").is_file() and not (tmp_path / "recording.rrd").exists() and not (tmp_path / "log.mcap").exists()


def test_a_controller_instance_runs_instead_of_the_scenario_s():
    """The same law given as an instance or named in the scenario: bit-for-bit the same run."""
    named = twin.run_scenario(SHORT, overrides=["controller.voltage='7 V'"])
    given = twin.run_scenario(SHORT, controller=FixedVoltage(1000.0, 7.0))
    _same_run(named, given)


def test_a_controller_at_another_rate_is_refused():
    with pytest.raises(ScenarioError, match=r"controller.rate: expected the rate of the controller given \(FixedVoltage, 500 Hz\), got 1000 Hz"):
        twin.run_scenario(SHORT, controller=FixedVoltage(500.0, 7.0))


class _Recorder(Controller):
    """Opens the valve fully after 0.5 s and records what it saw (a user's own law)."""

    signals = ("seen_xs_m",)

    def __init__(self) -> None:
        super().__init__(1000.0)
        self.xs = 0.0

    def update(self, t, xs, xd, ps_gauge):
        self.xs = xs
        return 10.0 if t >= 0.5 else 0.0

    def outputs(self):
        return (self.xs,)


def test_a_user_controller_s_signals_become_channels():
    run = twin.run_scenario(SHORT, controller=_Recorder())
    seen = run.channels["ctrl_seen_xs_m"]
    assert run.units["ctrl_seen_xs_m"] == "m"
    assert len(seen) == len(run.channels["t_s"])
    assert np.max(np.abs(seen - run.channels["xs_m"])) < 1e-3  # transducer reading: noise and A/D steps only
    t, v = run.channels["t_s"], run.channels["valve_voltage_v"]
    assert np.all(v[t < 0.5] == 0.0) and np.all(v[t >= 0.5] == 10.0)


def test_a_progress_function_sees_the_run_and_can_stop_it():
    calls = []

    def progress(t, total):
        calls.append((t, total))
        if t >= 0.8:
            raise KeyboardInterrupt

    run = twin.run_scenario(SHORT, progress=progress)
    assert calls[0][1] == pytest.approx(1.5) and all(b > a for (a, _), (b, _) in zip(calls, calls[1:]))
    assert run.status == "interrupted" and not run.passed
    assert [e.name for e in run.events if e.terminal] == ["interrupted"]
    assert run.channels["t_s"][-1] == pytest.approx(0.8, abs=2e-3)


def test_frames_with_units():
    pd = pytest.importorskip("pandas")
    xr = pytest.importorskip("xarray")
    run = twin.run_scenario(SHORT)
    frame = run.to_pandas()
    assert isinstance(frame, pd.DataFrame) and frame.index.name == "t_s" and len(frame) == 1501
    assert np.array_equal(frame["xs_m"].to_numpy(), run.channels["xs_m"]) and frame.attrs["units"]["ps_pa"] == "Pa"
    data = run.to_xarray()
    assert isinstance(data, xr.Dataset) and data["xs_m"].attrs["units"] == "m" and data["t_s"].attrs["units"] == "s"


def test_input_that_is_no_scenario_is_refused():
    with pytest.raises(TypeError, match="expected a scenario path, TOML text, a table or a LoadedScenario"):
        twin.run_scenario(42)
    with pytest.raises(ScenarioError, match="expected an existing scenario file"):
        twin.run_scenario(ROOT / "scenarios" / "no_such.toml")


# --------------------------------------------------------------------------- several scenarios in one command
def test_several_scenarios_in_one_command_one_folder_each_worst_exit_code(tmp_path, capsys):
    good = tmp_path / "good.toml"
    good.write_text(SHORT.replace('name = "short"', 'name = "good"'))
    failing = tmp_path / "failing.toml"
    failing.write_text(SHORT.replace('name = "short"', 'name = "failing"').replace('max = "2 in"', 'max = "0.1 mm"'))
    assert main(["run", str(good), str(good), "--out", str(tmp_path / "out"), "--no-record"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["good", "good-2"]
    assert main(["run", str(good), str(failing), "--out", str(tmp_path / "out2"), "--no-record"]) == 1
    docs = {p.name: json.loads((p / "metrics.json").read_text()) for p in (tmp_path / "out2").iterdir()}
    assert docs["good"]["passed"] is True and docs["failing"]["passed"] is False
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace('duration = "1.5 s"', 'duration = "-1 s"'))
    capsys.readouterr()
    assert main(["run", str(bad), str(good), "--out", str(tmp_path / "out3"), "--no-record"]) == 2
    err = capsys.readouterr().err
    assert f"twin: error: {bad}: duration:" in err
    assert [p.name for p in (tmp_path / "out3").iterdir()] == ["good"]  # the valid one still ran


def test_sweep_read_gives_a_table(tmp_path):
    from twin import sweep
    from twin.sweep import table

    rows = [{"variant": 1, "id": "a", "status": "ok", "rms_xs_m": 0.01, "bumpstop_hits": 0}]
    table.write(tmp_path, [], rows, {"name": "t"})
    result = sweep.read(tmp_path)
    assert result.num_rows == 1 and result.column("rms_xs_m").to_pylist() == [0.01]
    pytest.importorskip("pandas")
    assert result.to_pandas()["status"].tolist() == ["completed"]  # a table of the old vocabulary: "ok" reads as "completed"


def test_a_table_s_run_folder_keeps_it_as_toml(tmp_path):
    raw = tomllib.loads(SHORT)
    twin.run_scenario(raw, out=tmp_path, record=False)
    written = (tmp_path / "scenario.toml").read_text()
    assert written.startswith("# given as a table") and tomllib.loads(written) == raw


def test_a_loaded_scenario_takes_more_overrides_and_keeps_the_earlier_ones():
    first = twin.load_scenario(tomllib.loads(SHORT), ["controller.voltage='7 V'"])
    again = twin.load_scenario(first, ["duration='1 s'"])
    assert again.overrides == ["controller.voltage='7 V'", "duration='1 s'"]
    assert again.scenario.controller.voltage == 7.0 and again.scenario.duration == 1.0
    assert twin.load_scenario(first) is first


def test_overrides_are_taken_as_python_users_write_them():
    """Issue 29: one override as a string, or a dict of keys and values (tables too), as well as a list of key=value."""
    from twin.api import override_items

    assert override_items("duration='8 s'") == ["duration='8 s'"]
    assert override_items({"duration": "8 s", "seed": 3, "controller": {"type": "fixed", "voltage": 6}}) == [
        'duration="8 s"',
        "seed=3",
        'controller={type = "fixed", voltage = 6}',
    ]
    as_dict = twin.load_scenario("scenarios/default.toml", {"duration": "8 s", "controller": {"type": "fixed", "voltage": 6}})
    as_list = twin.load_scenario("scenarios/default.toml", ["duration='8 s'", "controller={type='fixed', voltage=6}"])
    assert as_dict.scenario == as_list.scenario and twin.load_scenario("scenarios/default.toml", "duration='8 s'").scenario.duration == 8.0
    with pytest.raises(ValueError, match="expected key=value strings"):
        twin.load_scenario("scenarios/default.toml", [3])


class _Const(Controller):
    def update(self, t, xs, xd, ps):
        return 6.0


class _NoSuper(Controller):
    def __init__(self, rate):  # forgets super().__init__(rate)
        self.gain = 1.0

    def update(self, t, xs, xd, ps):
        return 6.0


@pytest.mark.parametrize(
    "given, message",
    [
        (_Const, "expected a controller instance, got the class _Const: build it, _Const(rate, ...)"),
        (_NoSuper(1000.0), "_NoSuper must call Controller.__init__(self, rate) (it has no rate)"),
        (object(), "expected a twin.control.Controller (or RigController) instance, got object"),
    ],
    ids=["the class", "no super().__init__", "not a controller"],
)
def test_a_controller_object_that_is_not_a_built_controller_is_a_named_error(given, message):
    """Issue 29: not an AttributeError from deep inside the run."""
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        twin.run_scenario("scenarios/default.toml", overrides={"duration": "1 s", "settle_time": 0}, controller=given)
