"""A user's plugin that exits, misreports its signals or fails to close meets the twin (issue 30 items 1-2), and one
that imports a helper module from its own folder (issue 26 item 3)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "default.toml"
SHORT = ["--set", "duration='2 s'", "--set", "settle_time='1 s'"]

LAW = """
{head}
from twin.control import Controller

class Law(Controller):
    signals = ("a_m", "b_m")

    def update(self, t, xs, xd, ps):
        {update}
        return 6.0

    def outputs(self):
        {outputs}

    def close(self):
        {close}
"""


def _plugin(tmp_path: Path, head="", update="pass", outputs="return (0.0, 1.0)", close="pass") -> list[str]:
    (tmp_path / "law.py").write_text(LAW.format(head=head, update=update, outputs=outputs, close=close))
    return ["--set", f"controller={{type='python', class='{tmp_path / 'law.py'}:Law'}}"]


@pytest.mark.parametrize(
    "head, message",
    [
        ("import sys\nsys.exit(0)", "raised SystemExit: 0 while loading (a plugin must not exit"),
        ("import argparse\nargparse.ArgumentParser().parse_args(['--gain', '2'])", "unrecognized arguments: --gain 2"),
    ],
    ids=["sys.exit at import", "an argument parser at import"],
)
@pytest.mark.parametrize("command", ["check", "run"])
def test_a_plugin_that_exits_while_it_loads_is_one_line_naming_the_key(tmp_path, head, message, command):
    out = ["--out", str(tmp_path / "run")] if command == "run" else []
    code, _, err = _cli(command, str(SCENARIO), *out, *_plugin(tmp_path, head=head), *SHORT)
    assert code == 2 and err.count("\n") == 1 and "controller.class:" in err and message in err, err
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "change, detail",
    [
        ({"update": "import sys; sys.exit(0)"}, "the controller exited (SystemExit: 0)"),
        ({"update": "raise SystemExit(3)"}, "the controller exited (SystemExit: 3)"),
        ({"outputs": "return 'ab'"}, "outputs() returned values that are not one float per signal"),
        ({"outputs": "return (1.0,)"}, "outputs() returned values that are not one float per signal"),
    ],
    ids=["sys.exit(0) in update", "SystemExit(3) in update", "outputs a string", "outputs too few"],
)
def test_a_plugin_that_exits_or_misreports_its_signals_ends_the_run_with_controller_error(tmp_path, change, detail):
    code, _, err = _cli("run", str(SCENARIO), "--out", str(tmp_path / "run"), *_plugin(tmp_path, **change), *SHORT)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert code == 1 and metrics["status"] == "controller_error", err
    assert any(e["name"] == "controller_error" and detail in e["detail"] for e in metrics["events"]), metrics["events"]
    assert "Traceback" not in err


def test_a_close_that_raises_after_the_run_is_an_event_not_a_traceback(tmp_path):
    code, _, err = _cli("run", str(SCENARIO), "--out", str(tmp_path / "run"), *_plugin(tmp_path, close="raise RuntimeError('port busy')"), *SHORT)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert code == 0 and metrics["status"] == "completed", err
    closing = [e for e in metrics["events"] if e["name"] == "controller_close_error"]
    assert len(closing) == 1 and "close() raised RuntimeError: port busy" in closing[0]["detail"] and not closing[0]["terminal"]
    assert "Traceback" not in err


def test_a_plugin_imports_a_helper_module_from_its_own_folder(tmp_path):
    (tmp_path / "law_helpers.py").write_text("VOLTS = 6.5\n")
    code, _, err = _cli("run", str(SCENARIO), "--out", str(tmp_path / "run"), *_plugin(tmp_path, head="import law_helpers"), *SHORT)
    assert code == 0, err


def test_a_huge_but_finite_command_gives_finite_voltage_metrics_and_no_warning(tmp_path):
    """Issue 30 item 3: 1e308 V is a valid (if silly) command the driver takes as 10 V; its metrics are the driver's."""
    code, out, err = _cli("run", str(SCENARIO), "--out", str(tmp_path / "run"), *_plugin(tmp_path, update="return 1e308"), *SHORT)
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["valve_voltage_mean_v"] == pytest.approx(10.0) and metrics["valve_voltage_rms_v"] == pytest.approx(10.0)
    assert "overflow" not in err and "RuntimeWarning" not in err, err
