"""Issue 30's two fuzzers (slow suite): a user's plugin misbehaving at a random hook and call, and a finished run folder
damaged at random, meet the twin; neither ever gives a traceback, a foreign exit code, or a folder called complete
that does not read back.

* Plugin: at one of import, construction, ``update`` (at its 1st, 2nd or 40th call), ``outputs`` or ``close`` the plugin
  raises (an error, ``SystemExit`` with any code, ``KeyboardInterrupt`` excepted: that is the user's own Ctrl-C), returns
  a wrong type, NaN, an infinity or a huge finite number, or sleeps a moment. ``twin run`` exits 0, 1 or 2; 2 is one
  line before any run folder is made; otherwise metrics.json holds a known status and the folder reads back whole
  (``twin check-run``).
* Folder: one of the run's files is cut short and/or has bytes overwritten; ``twin check-run`` exits 0 only when every
  file reads back whole (then NumPy and the JSON reader agree), 1 otherwise, naming the damaged file, never a traceback.
"""

from __future__ import annotations

import itertools
import json
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import twin
from tests.test_rig_description import _cli

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "default.toml"
SHORT = ["--set", "duration='0.3 s'", "--set", "settle_time='0.1 s'", "--no-plots", "--progress", "off"]
FOLDER = Path(tempfile.mkdtemp(prefix="twin-fault-fuzz-"))
COUNTER = itertools.count()
STATUSES = {"completed", "interrupted", "controller_error", "diverged", "interlock", "error"}

PLUGIN = """
import time
from twin.control import Controller
{at_import}

class Law(Controller):
    signals = ("a_m",)

    def __init__(self, rate):
        super().__init__(rate)
        self.calls = 0
        {at_init}

    def update(self, t, xs, xd, ps):
        self.calls += 1
        if self.calls == {call}:
            {at_update}
        return 6.0

    def outputs(self):
        {at_outputs}
        return (0.0,)

    def close(self):
        {at_close}
"""
MISDEEDS = {
    "raise": "raise ValueError('plugin bug')",
    "exit 0": "raise SystemExit(0)",
    "exit 7": "raise SystemExit(7)",
    "exit text": "raise SystemExit('bye')",
    "a string": "return 'x'",
    "None": "return None",
    "a list": "return [1.0, 2.0, 3.0]",
    "NaN": "return float('nan')",
    "inf": "return float('inf')",
    "huge": "return 1e308",
    "minus huge": "return -1e308",
    "a sleep": "time.sleep(0.002)",
}
HOOKS = ("import", "init", "update", "outputs", "close")


def _plugin(hook: str, misdeed: str, call: int) -> Path:
    code = MISDEEDS[misdeed]
    if hook in ("import", "init") and code.startswith("return"):
        code = "raise TypeError('no value to return here')"
    fill = {f"at_{h}": (code if h == hook else "pass") for h in HOOKS}
    path = FOLDER / f"law_{next(COUNTER)}.py"  # a fresh module each time: no cached import of the last one
    path.write_text(PLUGIN.format(call=call, **fill))
    return path


@pytest.mark.slow
@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(HOOKS), st.sampled_from(sorted(MISDEEDS)), st.sampled_from([1, 2, 40]))
def test_a_plugin_misbehaving_anywhere_never_ends_the_twin_with_a_traceback_or_its_own_exit_code(hook, misdeed, call):
    path = _plugin(hook, misdeed, call)
    out = FOLDER / f"run_{path.stem}"
    code, _, err = _cli("run", str(SCENARIO), "--out", str(out), "--set", f"controller={{type='python', class='{path}:Law'}}", *SHORT)
    assert "Traceback" not in err and code in (0, 1, 2), (hook, misdeed, code, err)
    if code == 2:
        assert err.count("\n") == 1 and not out.exists(), err
        return
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] in STATUSES, metrics["status"]
    assert (code == 0) == (metrics["status"] == "completed"), (code, metrics["status"])
    checked, report, _ = _cli("check-run", str(out))
    assert checked == 0, report


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 1 s run folder with every file (time series, MCAP log, Rerun recording)."""
    out = tmp_path_factory.mktemp("runs") / "run"
    twin.run_scenario(SCENARIO, overrides=["duration='1 s'", "settle_time='0.5 s'"], out=out, record=True, plots=False)
    return out


DAMAGED = ("timeseries.npz", "log.mcap", "recording.rrd", "metrics.json")


@pytest.mark.slow
@settings(max_examples=80, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(
    st.sampled_from(DAMAGED),
    st.floats(0.0, 1.0),
    st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(0, 255)), max_size=4),
)
def test_check_run_calls_a_damaged_folder_complete_only_when_it_reads_back(finished, name, keep, flips):
    folder = FOLDER / f"damaged_{next(COUNTER)}"
    shutil.copytree(finished, folder)
    path = folder / name
    original = path.read_bytes()
    data = bytearray(original[: int(len(original) * keep)])
    for where, byte in flips:
        if data:
            data[int(where * (len(data) - 1))] = byte
    path.write_bytes(bytes(data))
    code, out, err = _cli("check-run", str(folder))
    assert "Traceback" not in err and code in (0, 1), (name, code, out, err)
    if bytes(data) != original and len(data) < len(original):
        assert code == 1 and name in out, out  # a file cut short is never complete
    if code == 0:  # called complete: the readers a user would use agree
        with zipfile.ZipFile(folder / "timeseries.npz") as archive:
            assert archive.testzip() is None
        with np.load(folder / "timeseries.npz") as series:
            assert all(series[member].size >= 0 for member in series.files)  # every member reads
        assert isinstance(json.loads((folder / "metrics.json").read_text()), dict)
    shutil.rmtree(folder)
