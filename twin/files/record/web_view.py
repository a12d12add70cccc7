"""``twin view RUN --web``: a run's recording served to a browser by Rerun's web viewer, on loopback, until stopped."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Iterable
from pathlib import Path
from typing import TextIO

from .live import LiveTarget, _free_ports, web_viewer_url
from .viewer import find_recording, rerun_executable


def serve_run(run: str | Path, port: int | None = None, *, out=None) -> int:
    """:func:`serve_web` for the recording of the run folder (or .rrd file) ``run``; 2 when it has none."""
    recording = find_recording(run)
    if not recording.is_file():
        print(f"twin: error: no recording at {recording} (was the run made with --no-record or record.rerun = false?)", file=sys.stderr)
        return 2
    return serve_web(recording, port, out=out)


def serve_web(recording: Path, port: int | None = None, *, out=None) -> int:
    """Serve ``recording`` to a browser until Ctrl-C: ``rerun --serve-web`` bound to 127.0.0.1 (the web viewer on
    ``port``, a free one when None; its gRPC proxy on another free one), the URL that opens the recording printed.
    Returns 0; 2 when the ``rerun`` command is not there."""
    out = out or sys.stdout
    executable = rerun_executable()
    if executable is None:
        print("twin: error: no rerun command found (pip install rerun-sdk) to serve the recording", file=sys.stderr)
        return 2
    grpc, free_web = _free_ports(2)
    web = port or free_web
    target = LiveTarget(f"rerun+http://127.0.0.1:{grpc}/proxy", "127.0.0.1", grpc, web_port=web)
    command = [executable, "--serve-web", "--bind", "127.0.0.1", "--web-viewer-port", str(web), "--port", str(grpc), str(recording)]
    print(f"serving {recording} to a browser at {web_viewer_url(target)} (loopback only; Ctrl-C stops)", file=out, flush=True)
    quiet = {**os.environ, "RUST_LOG": os.environ.get("RUST_LOG", "warn")}  # Rerun's INFO lines are not the twin's output
    server = subprocess.Popen(
        command, stdin=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=quiet, start_new_session=True
    )  # its group: the rerun script and its viewer binary
    relay = threading.Thread(target=forward_stderr, args=(server.stderr, sys.stderr), daemon=True)
    relay.start()
    import signal

    previous = signal.signal(signal.SIGTERM, signal.default_int_handler) if threading.current_thread() is threading.main_thread() else None
    try:
        server.wait()
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the server goes with the twin, never left behind
        pass
    finally:
        _end_group(server)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


BANNER_START = "Welcome to Rerun!"
BANNER_END = "Happy Rerunning!"
BANNER_NOTE = (
    "twin: Rerun's first-run notice on its usage analytics is not shown here: read it with 'rerun analytics details', "
    "switch the analytics off with 'rerun analytics disable'"
)


def forward_stderr(lines: Iterable[str], out: TextIO) -> None:
    """Copy the Rerun server's stderr ``lines`` to ``out`` as they come, but for its first-run analytics notice (from
    :data:`BANNER_START` to :data:`BANNER_END`, printed once per machine), which becomes the one line
    :data:`BANNER_NOTE` naming Rerun's own opt-out; every other line (warnings, errors) passes unchanged."""
    inside = False
    for line in lines:
        if not inside and line.strip() == BANNER_START:
            inside = True
            continue
        if inside:
            if line.strip() == BANNER_END:
                inside = False
                print(BANNER_NOTE, file=out, flush=True)
            continue
        if line.strip():
            out.write(line)
            out.flush()


def _end_group(server: subprocess.Popen) -> None:
    """End ``server``'s process group: SIGTERM, a 3 s grace, then SIGKILL (``rerun --serve-web`` serves on through SIGTERM)."""
    import signal

    for signum, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 10.0)):
        try:
            os.killpg(server.pid, signum)
        except ProcessLookupError:
            return
        try:
            server.wait(timeout=grace)
            if signum == signal.SIGKILL or not _group_alive(server.pid):
                return
        except subprocess.TimeoutExpired:
            continue


def _group_alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True
