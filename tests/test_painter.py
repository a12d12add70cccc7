"""The painter process that draws a run's pictures beside it: the same bytes as drawn in the run's process, the
pictures drawn there when the painter is gone or late, and no painter outliving its run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import twin
import twin.api
from tests.test_cli import GOOD, _write
from twin.report import painter, run_plots
from twin.timeseries import read_partial

ROOT = Path(__file__).resolve().parent.parent
HITS_STOPS = ROOT / "scenarios/thesis/sine_1in_8.5rads_closed.toml"  # bump-stop hits: every mark of the summary


@pytest.fixture(scope="module")
def picture() -> run_plots.Picture:
    return run_plots.picture_of(twin.run_scenario(HITS_STOPS))


def test_a_painter_draws_the_same_bytes_as_the_run_s_process(picture):
    p = painter.Painter()
    p.paint(picture, run_plots.PLOT_FILES)
    drawn = {name: p.take(name) for name in run_plots.PLOT_FILES}
    for name, draw in run_plots.DRAW.items():
        here = draw(picture)
        assert here[:8] == b"\x89PNG\r\n\x1a\n" and len(here) > 20_000
        assert drawn[name] == here, name  # Agg is deterministic: a painter's picture is the one drawn here, byte for byte


def test_a_run_s_pictures_are_its_painter_s_and_equal_those_drawn_in_process(tmp_path, monkeypatch):
    taken = []
    take = painter.Painter.take
    monkeypatch.setattr(painter.Painter, "take", lambda self, name: taken.append(png := take(self, name)) or png)
    run = twin.run_scenario(HITS_STOPS, out=tmp_path / "run", record=False)
    assert len(taken) == 2 and all(taken) and run.notes == []
    monkeypatch.setattr(painter, "start", lambda: None)  # the same run drawn in this process
    twin.run_scenario(HITS_STOPS, out=tmp_path / "here", record=False)
    for name in run_plots.PLOT_FILES:
        assert (tmp_path / "run" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


@pytest.mark.parametrize("duration, after_set_up", [("1 s", False), ("30 s", True)])
def test_a_long_run_starts_its_painter_with_its_stepping_a_short_one_before_its_set_up(duration, after_set_up, tmp_path, monkeypatch):
    order = []
    build, start = twin.api.build, painter.start
    monkeypatch.setattr(twin.api, "build", lambda *args: (order.append("set-up"), build(*args))[1])
    monkeypatch.setattr(painter, "start", lambda: (order.append("painter"), start())[1])
    run = twin.run_scenario(GOOD.replace('duration = "1 s"', f'duration = "{duration}"'), out=tmp_path, record=False)
    assert order == (["set-up", "painter"] if after_set_up else ["painter", "set-up"])
    assert run.notes == [] and all((tmp_path / name).exists() for name in run_plots.PLOT_FILES)


@pytest.mark.parametrize("fault", ["died", "late", "cannot-start"])
def test_a_painter_that_died_is_late_or_cannot_start_leaves_the_pictures_to_the_run_s_process(fault, picture, tmp_path, monkeypatch):
    if fault == "died":
        paint = painter.Painter.paint
        monkeypatch.setattr(painter.Painter, "paint", lambda self, *args: (self.proc.kill(), paint(self, *args)))
    elif fault == "late":
        monkeypatch.setattr(painter, "TIMEOUT_S", 0.0)
    else:
        monkeypatch.setattr(painter.subprocess, "Popen", lambda *a, **k: (_ for _ in ()).throw(OSError(11, "no more processes")))
    drawn = []
    for name, draw in list(run_plots.DRAW.items()):
        monkeypatch.setitem(run_plots.DRAW, name, lambda p, draw=draw, name=name: (drawn.append(name), draw(p))[1])
    run = twin.run_scenario(GOOD, out=tmp_path, record=False)
    assert run.notes == [] and sorted(drawn) == sorted(run_plots.PLOT_FILES)
    for name in run_plots.PLOT_FILES:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def painters_of(pid: int) -> list[int]:
    """Processes whose command line names them painters of the run ``pid`` (a painter and its forks)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                args = (entry / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if painter.MARK.encode() in args and str(pid).encode() in args:
                found.append(int(entry.name))
    return found


def _gone(pid: int, within_s: float) -> bool:
    deadline = time.monotonic() + within_s
    while painters_of(pid):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def _streamed(path: Path) -> bool:
    """Whether the run's streamed time series holds its first complete chunk (5 s: pictures of both kinds to draw)."""
    try:
        return len(read_partial(path)[0].get("t_s", ())) > 0
    except (OSError, ValueError):  # not there yet, or its header still being written
        return False


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_no_painter_outlives_a_run_killed_or_stopped_midway(signum, tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "twin", "run", str(_write(tmp_path, GOOD)), "--out", str(out), "--progress", "off", "--no-record"]
    proc = subprocess.Popen([*args, "--set", "duration='600 s'"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT)
    try:
        deadline = time.monotonic() + 60
        while not painters_of(proc.pid) or not _streamed(out / "timeseries.npz.part"):  # a chunk stepped, its painter started
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.1)
        os.kill(proc.pid, signum)
        proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert _gone(proc.pid, 30), painters_of(proc.pid)
    if signum == signal.SIGTERM:  # stopped: its folder complete, pictures included
        assert proc.returncode == 1 and all((out / name).exists() for name in run_plots.PLOT_FILES)
