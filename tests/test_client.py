"""``python -m twin.client``: a demo law, a function in a file or a Controller class served as the twin's external
controller without writing the loop; one-line errors; ``import twin.client`` stays light."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import short_sine
from twin import run_scenario
from twin.client import main

from .test_external import _free_address

ROOT = Path(__file__).resolve().parent.parent


def _serve_and_run(tmp_path: Path, law: str, *options: str):
    """Serve ``law`` with ``python -m twin.client`` and run a short scenario against it; the run and the client's stderr."""
    address = _free_address()
    process = subprocess.Popen(
        [sys.executable, "-m", "twin.client", law, "--address", address, *options], cwd=tmp_path, stderr=subprocess.PIPE, text=True
    )
    try:
        text = short_sine(f"type = 'external'\naddress = '{address}'\ntimeout = '20 s'\nrate = '100 Hz'", duration="0.2 s")
        run = run_scenario(text)
        _, err = process.communicate(timeout=20)
    finally:
        process.kill()
    assert process.returncode == 0, err
    return run, err


def test_a_demo_law(tmp_path):
    run, err = _serve_and_run(tmp_path, "fixed:6.5")
    assert run.status == "completed" and np.all(run.channels["valve_voltage_v"] == 6.5)
    assert f"answered {len(run.channels['t_s'])} samples" in err


def test_serving_at_real_time_priority_answers_the_same(tmp_path):
    """``--realtime-priority``: the same answers; where the priority is not permitted, a one-line note and normal priority."""
    run, err = _serve_and_run(tmp_path, "fixed:6.5", "--realtime-priority", "10")
    assert run.status == "completed" and np.all(run.channels["valve_voltage_v"] == 6.5)
    notes = [line for line in err.splitlines() if "note:" in line]
    assert notes == [] or (len(notes) == 1 and "SCHED_FIFO priority 10 not permitted" in notes[0])


def test_a_function_in_a_file(tmp_path):
    (tmp_path / "law.py").write_text("def law(t, xs, xd, ps_gauge):\n    return 4.0 + t\n")
    run, _ = _serve_and_run(tmp_path, "law.py:law")
    assert np.array_equal(run.channels["valve_voltage_v"], 4.0 + run.channels["t_s"])


def test_a_controller_class_is_built_at_the_rate(tmp_path):
    (tmp_path / "law.py").write_text(
        "from twin.control import Controller\n\nclass Rate(Controller):\n    def update(self, t, xs, xd, ps_gauge):\n        return self.rate / 100\n"
    )
    run, _ = _serve_and_run(tmp_path, "law.py:Rate", "--rate", "500 Hz")
    assert np.all(run.channels["valve_voltage_v"] == 5.0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["bogus"], "expected a demo law (closed, fixed:VOLTS, skyhook), file.py:function or module:function, got 'bogus'"),
        (["fixed:11"], "expected fixed:VOLTS with VOLTS from 0 to 10"),
        (["missing.py:law"], "missing.py: no such file"),
        (["no_such_module_here:law"], "no_such_module_here raised ModuleNotFoundError while loading"),
        (["os:nothing"], "os has no 'nothing'"),
        (["os:sep"], "expected a function (t, xs, xd, ps_gauge) -> volts or a Controller, got str"),
        (["pathlib:Path"], "expected a function or a twin.control.Controller (or RigController) subclass, got the class Path"),
        (["fixed:6", "--runs", "-1"], "--runs: expected 0 (until Ctrl-C) or more"),
        (["fixed:6", "--rate", "0"], "expected a rate of at least 1 Hz"),
        (["fixed:6", "--realtime-priority", "100"], "--realtime-priority: expected 0 (normal) to 99, got 100"),
        (["fixed:6", "--address", "nowhere"], "--address nowhere:"),
    ],
)
def test_bad_input_is_one_line_exit_2(argv, message, capsys):
    try:
        code = main(argv)
    except SystemExit as err:  # argparse's own checks (--rate)
        code = err.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and err[-1].startswith("twin.client: error: ")
    assert [line for line in err if not line.startswith("twin.client: serving")] == err[-1:]  # one line, no usage, no traceback


def test_importing_the_client_loads_neither_pydantic_nor_numpy():
    code = "import sys, twin.client\nprint(sorted(m for m in ('numpy', 'pydantic', 'mujoco', 'numba', 'twin.control') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True).stdout.strip() == "[]"
