"""Issue 28 item 3: on a machine without a display ``twin view`` prints both routes to a recording, and
``twin view RUN --web`` serves it to a browser on loopback until stopped, leaving no server behind."""

from __future__ import annotations

import os
import queue
import re
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import pytest

import twin
from tests.conftest import default_stop_signals
from tests.test_rig_description import _cli
from twin.files.record.viewer import rerun_executable

ROOT = Path(__file__).resolve().parent.parent


def _stop(proc: subprocess.Popen) -> None:
    """End ``twin view --web`` on a failing path too: SIGTERM first, so that it ends its server's process group (a
    SIGKILL would leave ``rerun --serve-web`` serving), SIGKILL only if it does not go."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _lines(stream) -> queue.Queue:
    """The lines of ``stream`` as a queue filled by a thread, then None at its end, so that a test waits for a line
    with a deadline (``queue.get(timeout=...)``) and never hangs on a process that prints nothing."""
    lines: queue.Queue = queue.Queue()

    def pump() -> None:
        for line in stream:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=pump, daemon=True).start()
    return lines


WAIT = 120.0  # s: as long as a loaded machine takes to start the server, and a bound on a process that prints nothing


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("view") / "run"
    twin.run_scenario(ROOT / "scenarios" / "default.toml", overrides=["duration='0.5 s'", "settle_time='0.1 s'"], out=out, plots=False)
    return out


def test_without_a_display_twin_view_prints_the_native_and_the_web_route(recorded, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code, out, _ = _cli("view", str(recorded))
    assert code == 0 and f"rerun {recorded / 'recording.rrd'}" in out and f"twin view {recorded} --web" in out


def test_twin_view_web_serves_the_recording_and_leaves_nothing_behind(recorded):
    if rerun_executable() is None:
        pytest.skip("no rerun executable")
    proc = subprocess.Popen(
        [sys.executable, "-m", "twin", "view", str(recorded), "--web"], stdout=subprocess.PIPE, text=True, preexec_fn=default_stop_signals
    )
    try:
        line = _lines(proc.stdout).get(timeout=WAIT)
        found = re.search(r"http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F127\.0\.0\.1%3A(\d+)%2Fproxy", line)
        assert found, line
        port = int(found.group(1))
        started = time.monotonic()
        while True:  # as long as the server starts (a loaded machine is slower), not a fixed time
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=2) as page:
                    assert page.status == 200
                    break
            except OSError:
                assert proc.poll() is None and time.monotonic() - started < 300, "the web viewer never answered"
                time.sleep(0.2)
        proc.terminate()
        assert proc.wait(timeout=60) == 0
        alive = subprocess.run(["pgrep", "-f", f"web-viewer-port {port}"], capture_output=True, text=True).stdout.split()
        assert not alive, f"rerun --serve-web left behind: {alive}"
    finally:
        _stop(proc)


def test_rerun_s_first_run_notice_becomes_one_line_naming_its_opt_out_and_errors_pass():
    import io

    from twin.files.record.web_view import BANNER_NOTE, forward_stderr

    banner = ["\n", "    Welcome to Rerun!\n", "\n", "    This open source library collects anonymous usage data to\n", "    Happy Rerunning!\n"]
    out = io.StringIO()
    forward_stderr(["[WARN] port in use\n", *banner, "Error: no such file x.rrd\n"], out)
    assert out.getvalue() == f"[WARN] port in use\n{BANNER_NOTE}\nError: no such file x.rrd\n"


def test_on_a_machine_that_never_ran_rerun_twin_view_web_shows_no_analytics_banner(recorded, tmp_path):
    if rerun_executable() is None:
        pytest.skip("no rerun executable")
    from twin.files.record.web_view import BANNER_NOTE

    fresh = {**os.environ, "HOME": str(tmp_path), "XDG_CONFIG_HOME": str(tmp_path / "config"), "XDG_DATA_HOME": str(tmp_path / "data")}
    fresh.pop("CI", None)  # Rerun prints no first-run notice where CI is set (a CI machine): a newcomer's machine has none
    proc = subprocess.Popen(
        [sys.executable, "-m", "twin", "view", str(recorded), "--web"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=fresh,
        preexec_fn=default_stop_signals,
    )
    try:
        assert "serving" in _lines(proc.stdout).get(timeout=WAIT)
        errors = _lines(proc.stderr)
        try:
            note = errors.get(timeout=WAIT)  # as long as Rerun takes to print its first-run notice
        except queue.Empty:
            pytest.fail(f"no line on stderr within {WAIT:.0f} s: Rerun printed no first-run notice on a fresh HOME")
        assert note.strip() == BANNER_NOTE
        proc.terminate()
        assert proc.wait(timeout=60) == 0
        rest = list(iter(lambda: errors.get(timeout=WAIT), None))
        assert not any("Welcome to Rerun" in line or "anonymous usage data" in line for line in rest), rest
    finally:
        _stop(proc)
