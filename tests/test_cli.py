"""The ``twin`` command line: exit codes, one-line errors, run folders, interlocks, Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import default_stop_signals
from twin.cli import main
from twin.files.folder import load_timeseries

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "scenarios" / "default.toml"
RESONANT_CLOSED = ROOT / "scenarios" / "thesis" / "sine_1in_11rads_closed.toml"

REQUIRED_KEYS = {
    "rms_xd_m",
    "rms_xs_m",
    "rms_xr_m",
    "isolation_ratio",
    "max_abs_xr_m",
    "bumpstop_hits",
    "ps_min_pa",
    "ps_max_pa",
    "pr_min_pa",
    "pr_max_pa",
    "valve_voltage_mean_v",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
    "events",
    "expectations",
    "passed",
}

GOOD = """\
duration = "1 s"
[excitation]
type = "sine"
amplitude = "0.3 in"
frequency = "11 rad/s"
ramp_time = "0.2 s"
[controller]
type = "fixed"
voltage = "6.5 V"
"""


def _cli(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_line_error(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("twin: error: ")
    return lines[0]


# --------------------------------------------------------------------------- bad input
# (file text or None for GOOD, --set items, strings the one-line message must contain)
BAD_FILES = {
    "unknown top-level key": ('durashun = "3 s"\n' + GOOD, [], ["durashun", "unknown key", "duration"]),
    "unknown nested key": (GOOD + '[rig.accumulator]\nvolme = "5 gal"\n', [], ["rig.accumulator.volme", "unknown key", "volume"]),
    "wrong type": (GOOD.replace('duration = "1 s"', "duration = true"), [], ["duration", "expected", " s"]),
    "wrong type (integer)": ("seed = 1.5\n" + GOOD, [], ["seed", "whole number"]),
    "bad unit": (GOOD + '[rig.accumulator]\nvolume = "5 kg"\n', [], ["rig.accumulator.volume", "volume", "m^3", "'5 kg'"]),
    "unknown unit": (GOOD + '[rig.accumulator]\nvolume = "5 gallonz"\n', [], ["rig.accumulator.volume", "gallonz"]),
    "missing unit-bearing key": (GOOD.replace('amplitude = "0.3 in"\n', ""), [], ["excitation.amplitude", "missing", "length", " m "]),
    "missing duration": (GOOD.replace('duration = "1 s"\n', ""), [], ["duration", "missing", "time"]),
    "negative mass": (GOOD + "[rig.carrier]\nmass = -5\n", [], ["rig.carrier.mass", "> 0", "kg"]),
    "voltage out of range": (GOOD.replace('"6.5 V"', '"12 V"'), [], ["controller.voltage", "<= 10"]),
    "unknown excitation type": (GOOD.replace('type = "sine"', 'type = "square"'), [], ["excitation.type", "'square'", "'sine'", "'swept_sine'"]),
    "unknown controller type": (GOOD.replace('type = "fixed"', 'type = "skyhook9"'), [], ["controller.type", "'closed'", "'fixed'"]),
    "unknown metric": (GOOD + '[[expect]]\nmetric = "rms_xs"\nmax = 1\n', [], ["expect[1].metric", "rms_xs_m"]),
    "rate not a multiple": (GOOD + '[physics]\nrate = "1500 Hz"\n', [], ["physics.rate", "controller.rate", "multiple"]),
    "settle after the end": ('settle_time = "2 s"\n' + GOOD, [], ["settle_time", "duration"]),
    "valve opens after it is full": (GOOD + '[rig.valve]\nfull_voltage = "3 V"\n', [], ["rig.valve.full_voltage", "crack_voltage"]),
    "malformed TOML": ('duration = "1 s\n[excitation\n', [], ["line 1", "TOML"]),
}


@pytest.mark.parametrize("case", list(BAD_FILES), ids=list(BAD_FILES))
@pytest.mark.parametrize("command", ["check", "run"])
def test_bad_scenario_file_is_one_line_exit_2(case, command, tmp_path, capsys):
    text, sets, needles = BAD_FILES[case]
    path = _write(tmp_path, text)
    argv = [command, path] + (["--out", tmp_path / "out"] if command == "run" else [])
    for item in sets:
        argv += ["--set", item]
    code, _, err = _cli(argv, capsys)
    assert code == 2
    line = _one_line_error(err)
    assert str(path) in line
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    assert not (tmp_path / "out" / "metrics.json").exists()


BAD_SETS = {
    "unknown key": ("rig.accumulator.volme=1", ["rig.accumulator.volme", "unknown key", "volume"]),
    "bad unit": ("rig.accumulator.volume='5 kg'", ["rig.accumulator.volume", "m^3"]),
    "out of range": ("rig.carrier.mass=-5", ["rig.carrier.mass", "> 0"]),
    "inside a value": ("excitation.type.x=3", ["excitation.type", "table"]),
    "no equals sign": ("rig.carrier.mass", ["key=value"]),
    "no key": ("=3", ["dotted key"]),
    "empty key part": ("rig..mass=3", ["dotted key"]),
    "no value": ("rig.carrier.mass=", ["value"]),
}


@pytest.mark.parametrize("case", list(BAD_SETS), ids=list(BAD_SETS))
def test_bad_set_names_the_item(case, tmp_path, capsys):
    item, needles = BAD_SETS[case]
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", tmp_path / "out", "--set", item], capsys)
    assert code == 2
    line = _one_line_error(err)
    assert f"--set {item}" in line
    for needle in needles:
        assert needle in line


def test_nonexistent_scenario_file(tmp_path, capsys):
    missing = tmp_path / "nope.toml"
    code, _, err = _cli(["run", missing, "--out", tmp_path / "out"], capsys)
    assert code == 2
    line = _one_line_error(err)
    assert str(missing) in line and "not found" in line


def test_missing_ride_file(tmp_path, capsys):
    path = _write(tmp_path, 'duration = "1 s"\n[excitation]\ntype = "ride_file"\npath = "road.csv"\n')
    code, _, err = _cli(["check", path], capsys)
    assert code == 2
    line = _one_line_error(err)
    assert str(path) in line and "excitation.path" in line and "road.csv" in line and "not found" in line


def test_ride_file_too_short(tmp_path, capsys):
    (tmp_path / "road.csv").write_text("time,displacement\n0,0\n1,0.001\n2,0\n")
    path = _write(tmp_path, 'duration = "5 s"\n[excitation]\ntype = "ride_file"\npath = "road.csv"\n')
    code, _, err = _cli(["run", path, "--out", tmp_path / "out"], capsys)
    assert code == 2
    line = _one_line_error(err)
    assert str(path) in line and "excitation.path" in line and "5 s" in line


def test_ride_file_that_covers_the_run_is_accepted(tmp_path, capsys):
    t = np.linspace(0, 2, 201)
    rows = "\n".join(f"{a:.4f},{0.005 * np.sin(2 * np.pi * a):.6f}" for a in t)
    (tmp_path / "road.csv").write_text("time,displacement\n" + rows + "\n")
    path = _write(tmp_path, 'duration = "1.5 s"\n[excitation]\ntype = "ride_file"\npath = "road.csv"\n')
    code, out, _ = _cli(["check", path], capsys)
    assert code == 0 and "ok" in out


def test_check_reports_every_bad_file(tmp_path, capsys):
    good = _write(tmp_path, GOOD, "good.toml")
    bad1 = _write(tmp_path, GOOD + "[rig.carrier]\nmass = -1\n", "bad1.toml")
    bad2 = _write(tmp_path, "wat = 1\n" + GOOD, "bad2.toml")
    code, out, err = _cli(["check", bad1, good, bad2], capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 2 and str(bad1) in lines[0] and str(bad2) in lines[1]
    assert str(good) in out
    assert "Traceback" not in err


def test_unknown_command_is_exit_2(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["frobnicate"])
    assert exit_.value.code == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_shipped_scenarios_check(capsys):
    files = sorted(p for p in (ROOT / "scenarios").rglob("*.toml") if "sweeps" not in p.relative_to(ROOT / "scenarios").parts)
    code, out, err = _cli(["check", *files], capsys)
    assert code == 0, err
    assert out.count(": ok (") == len(files)


# --------------------------------------------------------------------------- runs
def _read_run(folder: Path):
    doc = json.loads((folder / "metrics.json").read_text())
    return doc, load_timeseries(folder)


def test_passing_run_writes_the_run_folder(tmp_path, capsys):
    path = _write(tmp_path, GOOD + '[[expect]]\nmetric = "bumpstop_hits"\nmax = 0\n')
    out_dir = tmp_path / "run"
    code, out, _ = _cli(["run", path, "--out", out_dir], capsys)
    assert code == 0
    assert "PASSED" in out
    doc, ts = _read_run(out_dir)
    assert REQUIRED_KEYS <= set(doc)
    assert doc["passed"] is True and doc["status"] == "completed"
    assert doc["sim_time_s"] == pytest.approx(1.0)
    assert doc["valve_voltage_mean_v"] == pytest.approx(6.5)
    assert doc["expectations"] == [{"name": "bumpstop_hits", "value": 0, "bound": {"max": 0}, "passed": True}]
    assert isinstance(doc["events"], list)
    n = len(ts["t_s"])
    assert n == 1001  # 1 s at the 1 kHz controller rate, both ends included
    for name in ("xd_m", "xs_m", "xr_m", "ps_pa", "pr_pa", "valve_voltage_v", "xd_cmd_m"):
        assert ts[name].shape == (n,) and np.all(np.isfinite(ts[name])), name
    assert np.sqrt(np.mean(ts["xs_m"] ** 2)) == pytest.approx(doc["rms_xs_m"], rel=1e-9)
    assert (out_dir / "scenario.toml").read_text() == path.read_text()
    assert not list(out_dir.glob("*.part"))


def test_failing_expectation_exits_1(tmp_path, capsys):
    path = _write(tmp_path, GOOD + '[[expect]]\nmetric = "rms_xs_m"\nmax = 1e-9\n')
    code, out, _ = _cli(["run", path, "--out", tmp_path / "run"], capsys)
    assert code == 1
    assert "FAIL" in out
    doc, _ = _read_run(tmp_path / "run")
    assert doc["passed"] is False and doc["status"] == "completed"
    (verdict,) = doc["expectations"]
    assert verdict["name"] == "rms_xs_m" and verdict["passed"] is False
    assert verdict["bound"] == {"max": 1e-9} and verdict["value"] > 1e-9


def test_set_changes_the_run(tmp_path, capsys):
    out_dir = tmp_path / "run"
    code, _, _ = _cli(
        ["run", _write(tmp_path, GOOD), "--out", out_dir, "--set", "duration='0.5 s'", "--set", "rig.accumulator.volume='10 gal'"], capsys
    )
    assert code == 0
    doc, _ = _read_run(out_dir)
    assert doc["sim_time_s"] == pytest.approx(0.5)
    resolved = json.loads((out_dir / "scenario.resolved.json").read_text())
    assert resolved["rig"]["accumulator"]["volume"] == pytest.approx(10 * 3.785411784e-3)


def test_spring_overpressure_interlock(tmp_path, capsys):
    """A 1-inch resonant run with the spring rated at 60 psi trips the interlock."""
    out_dir = tmp_path / "run"
    code, _, err = _cli(
        [
            "run",
            RESONANT_CLOSED,
            "--out",
            out_dir,
            "--set",
            "rig.spring.max_pressure_gauge='60 psi'",
            "--set",
            "duration=6",
            "--set",
            "settle_time=0",
        ],
        capsys,
    )
    assert code == 1
    assert "spring_overpressure" in err and "Traceback" not in err
    doc, ts = _read_run(out_dir)
    assert doc["status"] == "interlock" and doc["passed"] is False
    terminal = [e for e in doc["events"] if e["terminal"]]
    assert [e["name"] for e in terminal] == ["spring_overpressure"]
    t_event = terminal[0]["time_s"]
    assert 0 < t_event < 6
    # the recording stops at the event: the last sample is the control period before it
    assert t_event - 2e-3 <= ts["t_s"][-1] <= t_event + 1e-6  # event times are rounded to 1 us
    assert doc["sim_time_s"] == pytest.approx(ts["t_s"][-1])
    assert np.all(np.isfinite(ts["ps_pa"]))
    gauge_limit = 60 * 6894.757293168361 + 101325.0
    assert ts["ps_pa"].max() <= gauge_limit < ts["ps_pa"].max() + 20e3  # it tripped on its way past the rating


def _isolation(summary: str) -> str:
    """The isolation ratio a console summary prints (the value after the name; a note about a ratio above 1 follows
    it), as the warnings write it (two decimals)."""
    return f"{float(next(line.split('Xs/Xd', 1)[1].split()[0] for line in summary.splitlines() if 'isolation RMS Xs/Xd' in line)):.2f}"


def _subprocess(args, cwd):
    return subprocess.run([sys.executable, "-m", "twin", *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=120)


def test_a_mujoco_warning_goes_to_the_rig_s_report_not_to_the_terminal_or_the_working_folder(tmp_path):
    """MuJoCo's own handler would print the warning and append it to MUJOCO_LOG.TXT in the working folder. No rig inside
    the plausible spans of twin.rig.params makes MuJoCo warn (a 586140 m^2 spring once did), so the twin's rig is given a NaN
    force directly; the run folder's metrics.json carries ``Rig.warnings`` as ``mujoco_warnings``."""
    script = (
        "import json, math, mujoco\n"
        "from twin.rig.params import RigParams\n"
        "from twin.rig.model import Rig\n"
        "rig = Rig(RigParams.build(), 5e-4)\n"
        "rig.data.ctrl[:] = math.nan\n"
        "mujoco.mj_step(rig.model, rig.data)\n"
        "print(json.dumps(rig.warnings()))\n"
    )
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    warnings = json.loads(proc.stdout)
    assert warnings[0] == "mjWARN_BADCTRL: 1 time(s)" and warnings[1].startswith("latest: Nan, Inf or huge value in CTRL")


def test_end_to_end_bad_input_in_a_fresh_process(tmp_path):
    path = _write(tmp_path, GOOD + "[rig.accumulator]\nvolme = '5 gal'\n")
    proc = _subprocess(["run", path, "--set", "duration=0.5"], tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert f"{path}: rig.accumulator.volme: unknown key" in proc.stderr
    assert not (tmp_path / "runs").exists()


def test_unusable_environment_variables_are_one_line_errors_before_anything_runs(tmp_path):
    import os

    env = {**os.environ, "TWIN_CALIBRATION": "bogus", "TWIN_WORKERS": "abc"}
    proc = subprocess.run([sys.executable, "-m", "twin", "check", str(_write(tmp_path, GOOD))], capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.splitlines() == [
        "twin: error: TWIN_CALIBRATION: expected on, off or a parameter file (.toml), got 'bogus'",
        "twin: error: TWIN_WORKERS: expected a positive whole number of worker processes, got 'abc'",
    ]


@pytest.mark.parametrize(
    "argv, words",
    [
        (["design", "hinf", "--rate", "0"], "--rate"),
        (["design", "hinf", "--gamma-tol", "5"], "--gamma-tol"),
        (["compare", str(ROOT / "scenarios" / "default.toml"), "--controllers", ",,"], "--controllers"),
        (["compare", str(ROOT / "scenarios" / "default.toml"), "--workers", "0"], "--workers"),
        (["calibrate", "--quick"], "--out"),
    ],
)
def test_bad_command_line_values_are_one_line_errors(argv, words, capsys):
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own checks
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_an_out_folder_that_cannot_be_made_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", blocker, "--no-record"], capsys)
    assert code == 2 and str(blocker) in err and len(err.strip().splitlines()) == 1


def test_a_reused_run_folder_keeps_nothing_of_the_older_run(tmp_path, capsys):
    out_dir = tmp_path / "run"
    assert _cli(["run", _write(tmp_path, GOOD), "--out", out_dir], capsys)[0] == 0
    assert (out_dir / "log.mcap").exists() and (out_dir / "recording.rrd").exists()
    assert _cli(["run", _write(tmp_path, GOOD), "--out", out_dir, "--no-record"], capsys)[0] == 0
    assert not (out_dir / "log.mcap").exists() and not (out_dir / "recording.rrd").exists()


def test_a_scenario_name_cannot_steer_the_default_run_folder(tmp_path):
    path = _write(tmp_path, 'name = "../../escape/x y"\n' + GOOD)
    proc = _subprocess(["run", path, "--no-record"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("_.._escape_x_y-") and not (tmp_path.parent / "escape").exists()


def test_end_to_end_run_in_a_fresh_process(tmp_path):
    path = _write(tmp_path, GOOD)
    proc = _subprocess(["run", path, "--set", "rig.carrier.mass='300 kg'"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "PASSED" in proc.stdout  # no progress bar when stderr is not a terminal: only the warning that the carrier moved more than the base
    assert proc.stderr.splitlines() == [
        f"twin: warning: case: PASSED (no expectations) with isolation ratio {_isolation(proc.stdout)} > 1: the carrier moved more than the base "
        "(RMS Xs/Xd); near the rig's resonance every valve setting amplifies, so judge it against the passive ones: "
        f"twin compare {path} --controllers closed,fixed:9V,fixed:6.5V"
    ]
    (folder,) = (tmp_path / "runs").iterdir()  # the default run folder: runs/<name>-<timestamp>
    assert folder.name.startswith("case-")
    doc, ts = _read_run(folder)
    assert doc["passed"] is True and REQUIRED_KEYS <= set(doc)
    assert len(ts["t_s"]) == 1001


def _interrupt_run(out_dir: Path):
    """Run the default scenario for 3600 s (a minute or more of stepping on an idle machine, longer on a busy one: it
    cannot end before the signal) in a fresh process, press Ctrl-C once it is stepping; return (process, stdout, stderr)."""
    cmd = [
        sys.executable,
        "-m",
        "twin",
        "run",
        str(DEFAULT),
        "--out",
        str(out_dir),
        "--progress",
        "on",
        "--set",
        "duration='3600 s'",
        "--set",
        "settle_time=0",
    ]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=out_dir.parent, env=env, preexec_fn=default_stop_signals)
    seen = bytearray()
    stepping = threading.Event()

    def watch_stderr():
        while chunk := proc.stderr.read1(256):
            seen.extend(chunk)
            if b"sim s" in seen:  # the tqdm bar: "... 123.4/1200.0 sim s [00:02<...]"
                stepping.set()

    watcher = threading.Thread(target=watch_stderr, daemon=True)
    watcher.start()
    try:
        started = time.monotonic()  # wait for the bar while the process lives (a loaded machine takes longer), not a fixed time
        while not stepping.wait(timeout=1.0) and proc.poll() is None:
            assert time.monotonic() - started < 600, "no progress bar within 600 s: " + seen.decode(errors="replace")
        assert proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        out = proc.stdout.read().decode()
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    watcher.join(timeout=10)
    return proc, out, seen.decode(errors="replace")


def test_ctrl_c_stops_the_run_with_valid_files(tmp_path):
    """SIGINT while stepping: exit 1, an ``interrupted`` event, files valid up to the stop.

    ``--progress on`` makes the run draw its progress bar on stderr once it has
    stepped for ~2 s: seeing it proves the stepping loop is running.
    """
    out_dir = tmp_path / "run"
    proc, out, err = _interrupt_run(out_dir)
    assert proc.returncode == 1, err
    assert "Traceback" not in err
    assert "interrupted" in err
    doc, ts = _read_run(out_dir)
    assert doc["status"] == "interrupted" and doc["passed"] is False
    terminal = [e for e in doc["events"] if e["terminal"]]
    assert [e["name"] for e in terminal] == ["interrupted"]
    t_stop = terminal[0]["time_s"]
    assert 1.0 < t_stop < 3600.0
    assert doc["sim_time_s"] == pytest.approx(ts["t_s"][-1])
    assert t_stop - 2e-3 <= ts["t_s"][-1] <= t_stop + 1e-6  # event times are rounded to 1 us
    assert len(ts["t_s"]) == len(ts["xs_m"]) > 1000
    assert np.all(np.diff(ts["t_s"]) > 0) and np.all(np.isfinite(ts["xs_m"]))
    assert "interrupted" in out  # the summary names the event


def test_ctrl_c_while_writing_waits_for_complete_files_then_exits_1(tmp_path, capsys, monkeypatch):
    """Ctrl-C while the run folder is written (a real SIGINT, sent from inside the writer so it arrives then): held until
    every file is complete, then the command exits 1 (interrupted) although the run itself passed."""
    import twin.files.folder
    from tests.test_record import assert_files_valid

    close = twin.files.folder.FolderWriter.close

    def close_pressing_ctrl_c(self, result, document):
        os.kill(os.getpid(), signal.SIGINT)
        close(self, result, document)

    monkeypatch.setattr(twin.files.folder.FolderWriter, "close", close_pressing_ctrl_c)
    out_dir = tmp_path / "run"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out_dir], capsys)
    assert code == 1 and "Traceback" not in err
    assert "finishing the output files first" in err and "twin: interrupted" in err
    assert_files_valid(out_dir)
    doc, _ = _read_run(out_dir)
    assert doc["status"] == "completed" and doc["passed"] is True
    assert not list(out_dir.glob("*.part"))


def test_ctrl_c_during_set_up_still_writes_the_run_folder(tmp_path, capsys, monkeypatch):
    """Ctrl-C before the first step: exit 1 and an ``interrupted`` run folder with no samples."""
    from twin.run.simulation import Simulation

    def interrupted(self, progress=None, sink=None):
        raise KeyboardInterrupt

    monkeypatch.setattr(Simulation, "run", interrupted)
    out_dir = tmp_path / "run"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out_dir], capsys)
    assert code == 1 and "Traceback" not in err
    doc, ts = _read_run(out_dir)
    assert doc["status"] == "interrupted" and [e["name"] for e in doc["events"]] == ["interrupted"]
    assert len(ts["t_s"]) == 0


def test_checking_a_sweep_file_as_a_scenario_says_what_it_is(capsys):
    path = ROOT / "scenarios" / "sweeps" / "carrier_mass.toml"
    code, _, err = _cli(["check", path], capsys)
    assert code == 2 and "a sweep file" in err and f"twin sweep {path}" in err


@pytest.mark.parametrize("kind", ["static", "dynamic", "sysid", "step"])
def test_characterize_prints_each_kind(kind, tmp_path, monkeypatch, capsys):
    """The summary lines of ``twin characterize KIND``, on stubbed grids (each kind's result type has its own fields)."""
    from twin.analysis import steps, stiffness, sysid

    static = stiffness.StaticResult("physical", "closed", 2.0, 500.0, 1.2, k_spring=14000.0, k_load=15000.0, k_analytic=14500.0)
    dynamic = [stiffness.DynamicResult("physical", 1.0, 2.0, 5.0, kd=16000.0, status="completed"), stiffness.DynamicResult("physical", 1.0, 4.0, 5.0)]
    swept = [sysid.SweepResult(v, a, "physical", wn=9.0 + v / 10 - a, zeta=0.2, status="completed") for v in (5.0, 8.0) for a in (0.2, 0.7)]
    step = steps.StepResult(1.0, "physical", wn=9.5, c=1.2, settling_time=3.1, peak_time=0.33, thesis_wn=9.6, thesis_c=1.1)
    monkeypatch.setattr(stiffness, "characterize_static", lambda *a: [static])
    monkeypatch.setattr(stiffness, "characterize_dynamic", lambda *a: dynamic)
    monkeypatch.setattr(sysid, "characterize", lambda *a: swept)
    monkeypatch.setattr(steps, "characterize", lambda *a: [step])
    assert main(["characterize", kind, "--out", str(tmp_path), "--progress", "off"]) == 0
    out = capsys.readouterr().out
    expected = {
        "static": "physical valve closed: K load    15000 N/m, K spring    14000 N/m, analytic    14500 N/m (n = 1.200)",
        "dynamic": "physical: 2 runs, 1 hit the stops",
        "sysid": "physical: 4 of 4 points identified (no stop hit); wn 8.80-9.60 rad/s (dwn/dV +0.10 rad/s/V, dwn/dA -1.00 rad/s/in)",
        "step": "physical 1.0 in: wn   9.50 rad/s (Table 5.2 9.6), C  1.20 1/s (1.1), t_s 3.10 s, T_p 0.330 s",
    }[kind]
    assert expected in out and f"tables and plots in {tmp_path}" in out


def test_the_default_run_folder_tells_runs_apart_and_a_name_sets_it(tmp_path):
    """runs/<scenario>-<controller>[-<hash of the --set items>]-<timestamp>; --name NAME: runs/NAME-<timestamp>."""
    from twin.files.folder import run_name
    from twin.scenario import load_text

    plain = load_text(GOOD, name="case")
    assert run_name(plain) == "case-fixed6.5V"  # GOOD's valve at a fixed 6.5 V, no --set item
    heavy = load_text(GOOD, ["rig.carrier.mass='300 kg'"], name="case")
    other = load_text(GOOD, ["rig.carrier.mass='310 kg'"], name="case")
    assert run_name(heavy).startswith(run_name(plain) + "-") and len(run_name(heavy)) == len(run_name(plain)) + 7
    assert run_name(heavy) != run_name(other) and run_name(heavy) == run_name(load_text(GOOD, ["rig.carrier.mass='300 kg'"], name="case"))
    hybrid = load_text(GOOD, ["controller={type='hybrid'}"], name="case")
    assert run_name(hybrid).startswith("case-hybrid-")
    path = _write(tmp_path, GOOD)
    assert _subprocess(["run", path, "--no-record", "--no-plots", "--name", "my-test"], tmp_path).returncode == 0
    (folder,) = (tmp_path / "runs").iterdir()
    assert folder.name.startswith("my-test-20") and len(folder.name) == len("my-test-") + len("20261225-003848")
    bad = _subprocess(["run", path, "--name", "a/b"], tmp_path)
    assert bad.returncode == 2 and "--name: expected a folder name" in bad.stderr


def test_a_run_refused_before_it_starts_leaves_no_empty_run_folder(tmp_path):
    """A bad --baseline is refused after the default folder was chosen: exit 2, one line, and no runs/<name>-... left."""
    path = _write(tmp_path, GOOD)
    proc = _subprocess(["run", path, "--no-record", "--baseline", tmp_path / "nowhere"], tmp_path)
    assert proc.returncode == 2 and "nowhere" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())
    given = tmp_path / "mine"
    given.mkdir()
    assert _subprocess(["run", path, "--out", given, "--baseline", tmp_path / "nowhere"], tmp_path).returncode == 2
    assert given.is_dir()  # a folder the user named stays
