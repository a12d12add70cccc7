"""Fault injection: stop signals, a full disk, a read-only folder, two runs on one folder (issue 13's reliability promises).

Each test checks the documented exit code, no traceback, no ``.part`` left, and every run file present under its final
name valid (``rerun rrd verify``, ``rerun mcap check``, npz / json / toml load). Signals are sent from inside the
process that receives them (a progress callback, a writer), so they arrive at the intended moment however busy the
machine is; they go to a subprocess, never to the test runner.
"""

from __future__ import annotations

import errno
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import tomllib
from pathlib import Path

import numpy as np
import pytest

import twin.util.atomic
from tests.conftest import default_stop_signals
from tests.test_cli import GOOD, _cli, _write
from tests.test_record import mcap_check, rrd_verify
from twin.files.folder import RUN_FILES
from twin.files.record import MCAP_NAME, RRD_NAME
from twin.files.report.run_plots import PLOT_FILES
from twin.util.folder_lock import LOCK_NAME, RunFolderBusy, lock_run_folder
from twin.util.stop_signals import Terminated

LONG = ["--set", "duration='600 s'"]  # a run that is stopped long before its end


def valid_files(folder: Path) -> list[str]:
    """The run files in ``folder``, each checked valid; no ``.part`` and no lock file left."""
    assert not list(folder.glob("*.part")), sorted(os.listdir(folder))
    assert not (folder / LOCK_NAME).exists()
    present = [name for name in RUN_FILES if (folder / name).exists()]
    for name in present:
        path = folder / name
        if name == RRD_NAME:
            assert "1 file verified without error" in rrd_verify(path)
        elif name == MCAP_NAME:
            mcap_check(path)
        elif name.endswith(".npz"):
            with np.load(path) as npz:
                assert {"t_s", "__units__"} <= set(npz.files) and all(np.asarray(npz[k]).size >= 0 for k in npz.files)
        elif name.endswith(".json"):
            json.loads(path.read_text())
        elif name.endswith(".png"):
            data = path.read_bytes()
            assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR" and data[-8:-4] == b"IEND", name
        else:
            tomllib.loads(path.read_text())
    return present


def _metrics(folder: Path) -> dict:
    return json.loads((folder / "metrics.json").read_text())


# --------------------------------------------------------------------------- signals
SENDER = """
import os, sys
import twin.api, twin.cli, twin.files.folder, twin.run.simulation

signum, when = int(sys.argv[1]), sys.argv[2]
send = lambda: os.kill(os.getpid(), signum)
if when == "stepping":  # once 0.5 s is simulated, from the control sample loop's progress callback
    run = twin.run.simulation.Simulation.run
    twin.run.simulation.Simulation.run = lambda self, progress=None, sink=None: run(self, progress=lambda t, total: send() if t >= 0.5 else None, sink=sink)
elif when == "setting-up":  # while the simulation is built
    build = twin.api.build
    twin.api.build = lambda *args: (send(), build(*args))[1]
else:  # when the run folder's streamed files start being finished
    close = twin.files.folder.FolderWriter.close
    twin.files.folder.FolderWriter.close = lambda *args: (send(), close(*args))[1]
sys.exit(twin.cli.main(sys.argv[3:]))
"""


def _twin_receiving(signum: int, when: str, argv: list) -> subprocess.CompletedProcess:
    """``twin ARGV`` in a subprocess that sends itself ``signum`` at ``when`` (stepping, setting-up, writing)."""
    args = [sys.executable, "-c", SENDER, str(int(signum)), when, *map(str, argv)]
    return subprocess.run(args, capture_output=True, text=True, timeout=600, preexec_fn=default_stop_signals)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP], ids=["SIGTERM", "SIGHUP"])
def test_stop_signal_while_stepping_stops_at_the_next_sample_and_writes_valid_files(signum, tmp_path):
    out = tmp_path / "run"
    proc = _twin_receiving(signum, "stepping", ["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off", *LONG])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    doc = _metrics(out)
    assert proc.stderr.splitlines() == [f"twin: run stopped: terminated at {doc['events'][-1]['time_s']:.3f} s; outputs written to {out}"]
    assert doc["status"] == "interrupted" and doc["passed"] is False
    last = doc["events"][-1]
    assert last["name"] == "terminated" and last["terminal"] and signal.Signals(signum).name in last["detail"]
    assert 0.5 <= doc["sim_time_s"] < 0.7 and last["time_s"] == pytest.approx(doc["sim_time_s"], abs=2e-3)
    assert valid_files(out) == list(RUN_FILES)
    assert "terminated" in proc.stdout  # the summary names the event


def test_sigterm_while_writing_waits_for_complete_files_then_exits_1(tmp_path):
    out = tmp_path / "run"
    proc = _twin_receiving(signal.SIGTERM, "writing", ["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off"])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert proc.stderr.strip().splitlines() == ["twin: finishing the output files first (a few seconds)...", "twin: terminated (SIGTERM)"]
    doc = _metrics(out)
    assert doc["status"] == "completed" and doc["passed"] is True  # the run itself completed; the command says it was stopped
    assert valid_files(out) == list(RUN_FILES)


def test_sigterm_while_setting_up_writes_a_run_folder_with_no_samples(tmp_path):
    out = tmp_path / "run"
    proc = _twin_receiving(signal.SIGTERM, "setting-up", ["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off"])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    doc = _metrics(out)
    assert doc["status"] == "interrupted" and [e["name"] for e in doc["events"]] == ["terminated"]
    assert "before it started stepping" in doc["events"][0]["detail"] and doc["sim_time_s"] == 0.0
    assert valid_files(out) == [name for name in RUN_FILES if name not in PLOT_FILES]  # nothing to draw, and it says so
    assert "  note: no plots: the run recorded 0 samples" in proc.stdout.splitlines()


def test_run_scenario_handles_sigterm_in_the_main_thread_and_restores_the_handlers(tmp_path):
    """The Python API, called from a script's main thread, as ``twin run``: SIGTERM stops the run, files valid; default handlers after."""
    script = textwrap.dedent(f"""
        import os, signal
        import twin

        run = twin.run_scenario({GOOD!r}, overrides=["duration='600 s'"], out={str(tmp_path)!r},
                                progress=lambda t, total: os.kill(os.getpid(), signal.SIGTERM) if t >= 0.5 else None)
        restored = signal.getsignal(signal.SIGTERM) is signal.SIG_DFL and signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
        print(run.status, run.events[-1].name, restored and signal.getsignal(signal.SIGINT) is signal.default_int_handler)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["interrupted", "terminated", "True"]
    assert valid_files(tmp_path) == list(RUN_FILES)


def test_signal_handlers_only_where_python_would_die_and_only_in_the_main_thread(tmp_path):
    """An ignored SIGHUP (``nohup``) stays ignored while stepping; a run in another thread touches no handler."""
    import twin

    seen = []
    previous = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        twin.run_scenario(GOOD, progress=lambda t, total: seen.append((signal.getsignal(signal.SIGHUP), signal.getsignal(signal.SIGTERM))))
        assert seen and all(hup is signal.SIG_IGN and getattr(term, "twin_stop", False) for hup, term in seen)
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN and signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, previous)
    in_thread = []
    worker = threading.Thread(
        target=lambda: in_thread.append(
            twin.run_scenario(GOOD, out=tmp_path, progress=lambda t, total: in_thread.append(signal.getsignal(signal.SIGTERM)))
        )
    )
    worker.start()
    worker.join()
    assert in_thread[-1].status == "completed" and all(h is signal.SIG_DFL for h in in_thread[:-1])
    assert valid_files(tmp_path) == list(RUN_FILES), in_thread[-1].notes  # a picture not drawn says why in the notes


def _stopping(signum: int, at_s: float):
    """A Simulation.run that stops as ``signum`` does (its exception raised from the progress callback) once ``at_s`` is simulated."""
    from twin.run.simulation import Simulation
    from twin.util.stop_signals import stop_exception

    run = Simulation.run

    def stopped(self, progress=None, sink=None):
        def report(t, total):
            if t >= at_s:
                raise stop_exception(signum)

        return run(self, progress=report, sink=sink)

    return stopped


def test_a_terminated_run_in_a_sweep_worker_and_in_compare(monkeypatch):
    """Status ``interrupted`` everywhere; the sweep row's error and compare's events name ``terminated``."""
    from twin.compare import run_variant as compare_variant
    from twin.run.simulation import Simulation
    from twin.scenario import load_text
    from twin.sweep.worker import make_task, run_variant

    monkeypatch.setattr(Simulation, "run", _stopping(signal.SIGTERM, 0.3))
    loaded = load_text(GOOD)
    outcome = run_variant(make_task(loaded, "k", None))
    assert outcome["status"] == "interrupted" and outcome["error"].startswith("terminated at 0.3") and "SIGTERM" in outcome["error"]
    row = compare_variant(loaded)
    assert row["status"] == "interrupted" and row["events"] == ["terminated"]
    assert isinstance(Terminated(signal.SIGTERM), KeyboardInterrupt)


# --------------------------------------------------------------------------- full disk
class _FullDisk(io.FileIO):
    """A file with ``room`` bytes left on its disk: the write that would pass them writes what fits, then fails with ENOSPC."""

    def __init__(self, path: Path, room: int) -> None:
        super().__init__(path, "w")
        self.room = room

    def write(self, data) -> int:
        n = memoryview(data).nbytes
        if n > self.room:
            super().write(memoryview(data).cast("B")[: self.room])
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= n
        return super().write(data)


def _disk_full_at(monkeypatch, name: str, room: int) -> None:
    """The file ``name`` of a run folder meets a full disk after ``room`` bytes (the lowest-level write, under Python's buffer)."""
    real = twin.util.atomic.open_for_writing

    def opener(path: Path):
        return io.BufferedWriter(_FullDisk(path, room)) if path.name == name + ".part" else real(path)

    monkeypatch.setattr(twin.util.atomic, "open_for_writing", opener)


@pytest.fixture(scope="module")
def reference_sizes(tmp_path_factory) -> dict[str, int]:
    """Sizes of GOOD's run files [bytes]."""
    import twin

    folder = tmp_path_factory.mktemp("reference")
    twin.run_scenario(GOOD, out=folder)
    return {name: (folder / name).stat().st_size for name in RUN_FILES}


STREAMED = ("timeseries.npz", RRD_NAME, MCAP_NAME)  # written while the run steps, renamed into place at its end


def _valid_after_failing(name: str) -> list[str]:
    """The run files left valid when writing ``name`` fails: the scenario's (written before stepping) when a streamed
    file fails (the run stops, every streamed file is removed); every file before it otherwise (metrics.json last)."""
    return list(RUN_FILES[:2]) if name in STREAMED else list(RUN_FILES[: RUN_FILES.index(name)])


@pytest.mark.parametrize("fraction", [0.0, 0.5], ids=["at-its-start", "half-way"])
@pytest.mark.parametrize("name", RUN_FILES)
def test_disk_full_in_any_file_is_one_line_exit_1_and_the_files_before_it_stay_valid(name, fraction, reference_sizes, tmp_path, capsys, monkeypatch):
    _disk_full_at(monkeypatch, name, int(fraction * reference_sizes[name]))
    out = tmp_path / "run"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off"], capsys)
    assert code == 1
    assert err.splitlines() == [f"twin: error: {out / name}: no space left on device"]
    assert valid_files(out) == _valid_after_failing(name)


def test_disk_full_replaces_an_earlier_run_without_mixing_the_two(reference_sizes, tmp_path, capsys, monkeypatch):
    """A full disk while a folder used before is rewritten: the earlier run's files are gone, not mixed with the new ones."""
    out = tmp_path / "run"
    assert _cli(["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off"], capsys)[0] == 0
    _disk_full_at(monkeypatch, "timeseries.npz", 1000)
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off", "--set", "seed=7"], capsys)
    assert code == 1 and err.splitlines() == [f"twin: error: {out / 'timeseries.npz'}: no space left on device"]
    assert valid_files(out) == ["scenario.toml", "scenario.resolved.json"]


@pytest.mark.parametrize("name", STREAMED)
def test_a_failed_fsync_of_a_streamed_file_ends_the_run_with_one_line(name, tmp_path, capsys, monkeypatch):
    """The disk reports an I/O error for one streamed file's sync (done in a thread, beside the stepping): the next
    chunk raises it, and the run ends as for a full disk: one line naming the file, exit 1, no ``.part`` left."""
    real = os.fsync
    calls = []

    def fsync(fd: int) -> None:
        if Path(os.readlink(f"/proc/self/fd/{fd}")).name == name + ".part":
            calls.append(threading.current_thread().name)
            raise OSError(errno.EIO, os.strerror(errno.EIO))
        real(fd)

    monkeypatch.setattr(os, "fsync", fsync)
    out = tmp_path / "run"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out, "--progress", "off", "--set", "duration='12 s'"], capsys)  # 3 chunks
    assert code == 1
    assert err.splitlines() == [f"twin: error: {out / name}: input/output error"]
    assert calls and calls[0] != threading.main_thread().name  # the stepping did not wait for the disk
    assert valid_files(out) == _valid_after_failing(name)


def test_a_part_file_s_sync_runs_beside_the_writer_and_its_failure_is_raised_by_the_next_call(tmp_path, monkeypatch):
    real, started, release = os.fsync, threading.Event(), threading.Event()

    def slow_then_failing(fd: int) -> None:
        started.set()
        release.wait(10)
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    f = twin.util.atomic.PartFile(tmp_path / "x.bin")
    f.write(b"chunk 1")
    monkeypatch.setattr(os, "fsync", slow_then_failing)
    f.sync()  # returns while the disk is busy
    assert started.wait(10) and f.syncing is not None and f.syncing.is_alive()
    f.write(b"chunk 2")  # writing goes on meanwhile
    release.set()
    with pytest.raises(twin.util.atomic.OutputError) as err:
        f.sync()  # waits for the one before, and raises its failure
    assert err.value.filename == str(tmp_path / "x.bin") and err.value.errno == errno.EIO
    monkeypatch.setattr(os, "fsync", real)
    f.sync()
    assert f.commit().read_bytes() == b"chunk 1chunk 2" and not (tmp_path / "x.bin.part").exists()


def _mount_tmpfs(folder: Path, options: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)], capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.strip()}")


def _unmount(folder: Path) -> None:
    subprocess.run(["umount", str(folder)], capture_output=True, check=False)


PAGE = 4096


@pytest.mark.parametrize("name", [RRD_NAME, pytest.param("timeseries.npz", marks=pytest.mark.slow), pytest.param(MCAP_NAME, marks=pytest.mark.slow)])
def test_real_full_disk_ends_the_run_with_one_line_and_no_hang(name, reference_sizes, tmp_path):
    """A real small file system (tmpfs) that fills up about when ``name`` is half written: one line, exit 1, no hang (Rerun's
    own file sink hung here). The streamed files grow together while the run steps (and the time series is finished
    beside its ``.part``), so the file that meets the full disk first is whichever of them asks for the next block: the
    line names it, and the files left are those :func:`_valid_after_failing` it says."""
    pages = lambda n: -(-n // PAGE) * PAGE  # noqa: E731
    before = _valid_after_failing(name)
    size = sum(pages(reference_sizes[n]) for n in before) + PAGE + pages(reference_sizes[name] // 2)  # + the lock file
    disk = tmp_path / "disk"
    _mount_tmpfs(disk, f"size={size}")
    try:
        out = disk / "run"
        scenario = _write(tmp_path, GOOD)
        proc = subprocess.run(
            [sys.executable, "-m", "twin", "run", str(scenario), "--out", str(out), "--progress", "off"], capture_output=True, text=True, timeout=120
        )
        assert proc.returncode == 1 and "Traceback" not in proc.stderr
        (line,) = proc.stderr.splitlines()
        failed = [n for n in RUN_FILES if line == f"twin: error: {out / n}: no space left on device"]
        assert failed and (failed[0] in STREAMED) == (name in STREAMED), line
        assert valid_files(out) == _valid_after_failing(failed[0])
    finally:
        _unmount(disk)


# --------------------------------------------------------------------------- read-only folder
@pytest.fixture
def read_only_folder(tmp_path):
    """A folder no file can be created in: a read-only tmpfs as root, else a folder without write permission."""
    folder = tmp_path / "ro"
    if os.geteuid() == 0:
        _mount_tmpfs(folder, "ro,size=64k")
        yield folder, "read-only file system"
        _unmount(folder)
    else:
        folder.mkdir()
        folder.chmod(0o555)
        yield folder, "permission denied"
        folder.chmod(0o755)


@pytest.mark.parametrize("inside", [False, True], ids=["the-folder", "a-folder-inside"])
def test_read_only_folder_is_refused_before_stepping_exit_2(inside, read_only_folder, tmp_path, capsys, monkeypatch):
    from twin.run.simulation import Simulation

    folder, why = read_only_folder
    monkeypatch.setattr(Simulation, "run", lambda self, progress=None, sink=None: pytest.fail("stepped although the folder cannot hold the files"))
    out = folder / "run" if inside else folder
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out], capsys)
    assert code == 2 and err.splitlines() == [f"twin: error: {out}: {why}"]
    assert os.listdir(folder) == []


def test_output_failing_after_the_run_is_one_line_exit_1(tmp_path, capsys, monkeypatch):
    """Any OSError writing the files (here the file system turning read-only after stepping): one line, exit 1, no .part."""
    real = twin.util.atomic.open_for_writing

    def read_only(path: Path):
        if path.name == "timeseries.npz.part":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real(path)

    monkeypatch.setattr(twin.util.atomic, "open_for_writing", read_only)
    out = tmp_path / "run"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--out", out], capsys)
    assert code == 1 and err.splitlines() == [f"twin: error: {out / 'timeseries.npz'}: read-only file system"]
    assert valid_files(out) == ["scenario.toml", "scenario.resolved.json"]


# --------------------------------------------------------------------------- two runs on one folder
HOLDER = """
import sys
from twin.util.folder_lock import lock_run_folder
with lock_run_folder(sys.argv[1]):
    print("locked", flush=True)
    sys.stdin.read()
"""


def _snapshot(folder: Path) -> dict[str, tuple[int, int, bytes]]:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns, p.read_bytes()) for p in sorted(folder.iterdir())}


def test_a_second_run_on_a_folder_in_use_is_refused_and_touches_nothing_and_a_killed_holder_blocks_nobody(tmp_path, capsys):
    out = tmp_path / "run"
    scenario = _write(tmp_path, GOOD)
    assert _cli(["run", scenario, "--out", out, "--progress", "off"], capsys)[0] == 0
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = _snapshot(out)
        code, _, err = _cli(["run", scenario, "--out", out, "--progress", "off", "--set", "seed=3"], capsys)
        assert code == 2 and err.splitlines() == [f"twin: error: run folder {out} is in use by another twin run (pid {holder.pid})"]
        assert _snapshot(out) == before
    finally:
        holder.kill()  # SIGKILL: its lock file stays behind, its lock dies with it
        holder.wait()
    assert (out / LOCK_NAME).exists()
    code, _, err = _cli(["run", scenario, "--out", out, "--progress", "off", "--set", "seed=3"], capsys)
    assert code == 0 and all(line.startswith("twin: warning: case: PASSED") for line in err.splitlines())  # no error, only the verdict's warnings
    assert valid_files(out) == list(RUN_FILES) and json.loads((out / "scenario.resolved.json").read_text())["seed"] == 3


def test_write_folder_and_sweep_variant_folders_take_the_same_lock(tmp_path):
    from twin.api import run_scenario, write_folder
    from twin.scenario import load_text
    from twin.sweep.worker import make_task, run_variant

    run = run_scenario(GOOD)
    with lock_run_folder(tmp_path / "variant"):
        with pytest.raises(RunFolderBusy, match=f"pid {os.getpid()}"):
            write_folder(run, tmp_path / "variant")
        outcome = run_variant(make_task(load_text(GOOD), "k", str(tmp_path / "variant")))
    assert outcome["status"] == "completed" and "is in use by another twin run" in outcome["error"]
    assert os.listdir(tmp_path / "variant") == []
    write_folder(run, tmp_path / "variant")
    assert valid_files(tmp_path / "variant") == list(RUN_FILES)


@pytest.mark.slow
def test_two_real_runs_started_together_on_one_folder(tmp_path):
    """Two ``twin run`` processes on one --out: one writes the folder, the other exits 2 and leaves it alone."""
    out = tmp_path / "run"
    scenario = _write(tmp_path, GOOD)

    def cmd(seed: int) -> list[str]:
        return [
            sys.executable,
            "-m",
            "twin",
            "run",
            str(scenario),
            "--out",
            str(out),
            "--progress",
            "off",
            "--set",
            "duration='20 s'",
            "--set",
            f"seed={seed}",
        ]

    first = subprocess.Popen(cmd(1), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while not (out / LOCK_NAME).exists() and first.poll() is None:
            threading.Event().wait(0.01)
        second = subprocess.run(cmd(2), capture_output=True, text=True, timeout=300)
    finally:
        _, first_err = first.communicate(timeout=300)
    assert first.returncode == 0 and all(line.startswith("twin: warning: ") for line in first_err.splitlines()), first_err  # (the verdict's cautions)
    assert second.returncode == 2 and second.stderr.splitlines() == [f"twin: error: run folder {out} is in use by another twin run (pid {first.pid})"]
    assert valid_files(out) == list(RUN_FILES)
    assert json.loads((out / "scenario.resolved.json").read_text())["seed"] == 1


def test_an_output_folder_that_cannot_be_made_is_one_line_even_with_a_newline_in_its_name(tmp_path, capsys):
    """/proc cannot hold a new folder (for root too); the name's newline is shown escaped."""
    out = "/proc/twin-test\nrun"
    code, _, err = _cli(["run", _write(tmp_path, GOOD), "--no-record", "--out", out], capsys)
    assert code == 2 and err.count("\n") == 1 and err.startswith("twin: error: /proc/twin-test\\nrun: ")


def test_a_signalled_child_has_default_stop_signals_however_the_suite_was_started():
    """Issue 30 item 8: with SIGINT and SIGHUP ignored in the suite's process (what ``nohup`` and many CI runners hand
    down), a child started through :func:`tests.conftest.default_stop_signals` still gets Python's Ctrl-C handler and the
    default SIGHUP, so the signal tests test the product, not how the suite was launched."""
    code = "import signal; print(signal.getsignal(signal.SIGINT) is signal.default_int_handler, signal.getsignal(signal.SIGHUP) is signal.SIG_DFL)"
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGHUP)}
    try:
        inherited = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout.split()
        reset = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, preexec_fn=default_stop_signals
        ).stdout.split()
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    assert inherited == ["False", "False"]  # what the signal tests met under nohup
    assert reset == ["True", "True"]
