"""Opening recordings: can a Rerun viewer be spawned here, and ``twin view RUN``.

A viewer needs a display (``DISPLAY`` or ``WAYLAND_DISPLAY``) and the
``rerun`` executable (installed with rerun-sdk); twin checks both first and
says why it does not open one. A viewer is always given a finished file
(``rerun recording.rrd``, detached), never a live stream: a viewer that cannot
reach its display fails on its own without touching the run's outputs.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sys
import threading
from pathlib import Path

RECORDING = "recording.rrd"


def rerun_executable() -> str | None:
    """Path of the ``rerun`` command: on PATH, or beside the running Python (a virtualenv's bin/)."""
    found = shutil.which("rerun")
    if found:
        return found
    beside = Path(sys.executable).with_name("rerun.exe" if os.name == "nt" else "rerun")
    return str(beside) if beside.exists() else None


def spawn_unavailable_reason() -> str | None:
    """None when a viewer can be spawned, else a one-line reason."""
    if os.name != "nt" and sys.platform != "darwin" and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return "no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    if rerun_executable() is None:
        return "the 'rerun' viewer executable is not installed (pip install rerun-sdk)"
    return None


def can_spawn() -> tuple[bool, str]:
    """``(True, "")`` when a viewer can be spawned, else ``(False, reason)``."""
    reason = spawn_unavailable_reason()
    return (reason is None, reason or "")


def open_command(recording: Path) -> str:
    """The shell command that opens ``recording`` in the Rerun viewer."""
    return f"rerun {shlex.quote(str(recording))}"


def find_recording(run: str | Path) -> Path:
    """``run`` itself if it is an .rrd file, else ``run/recording.rrd``."""
    run = Path(run)
    return run if run.suffix == ".rrd" else run / RECORDING


def view(run_folder: str | Path, *, out=None, web: bool = False, port: int | None = None) -> int:
    """``twin view RUN``: open the run's recording in a viewer, or (no display) print both ways to see it: the native
    viewer's command for a machine with a display and ``twin view RUN --web``; ``web``: serve it to a browser
    (:func:`serve_web`, on ``port``).

    Returns an exit code: 0 opened, served or commands printed, 2 no recording found.
    """
    out = out or sys.stdout
    recording = find_recording(run_folder)
    if not recording.is_file():
        print(f"twin: error: no recording at {recording} (was the run made with --no-record or record.rerun = false?)", file=sys.stderr)
        return 2
    if web:
        return serve_web(recording, port, out=out)
    reason = spawn_unavailable_reason()
    if reason is not None:
        print(f"cannot open a viewer here: {reason}. Two ways to see the recording:", file=out)
        print(f"  where a display is: {open_command(recording)}", file=out)
        print(
            f"  in a browser, served from here: twin view {shlex.quote(str(run_folder))} --web  (loopback only; from another machine: ssh -L)",
            file=out,
        )
        return 0
    if open_in_viewer(recording):
        print(f"opened {recording} in the Rerun viewer", file=out)
    return 0


def serve_web(recording: Path, port: int | None = None, *, out=None) -> int:
    """Serve ``recording`` to a browser until Ctrl-C: ``rerun --serve-web`` bound to 127.0.0.1 (the web viewer on
    ``port``, a free one when None; its gRPC proxy on another free one), the URL that opens the recording printed.
    Returns 0; 2 when the ``rerun`` command is not there."""
    from .live import LiveTarget, _free_ports, web_viewer_url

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
        command, stdin=subprocess.DEVNULL, env=quiet, start_new_session=True
    )  # its group: the rerun script and its viewer binary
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


def open_in_viewer(recording: Path) -> bool:
    """Start ``rerun RECORDING`` detached (no waiting); the caller checks :func:`can_spawn` first.

    Returns whether it started; a viewer that cannot be started is reported in one line, never raised:
    the recording is already saved.
    """
    executable = rerun_executable()
    if executable is None:
        print(
            f"twin: could not start the Rerun viewer (no rerun command found); open the recording later with: {open_command(recording)}",
            file=sys.stderr,
        )
        return False
    try:
        subprocess.Popen(
            [executable, str(recording)],
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    except OSError as err:
        print(f"twin: could not start the Rerun viewer ({err}); open the recording later with: {open_command(recording)}", file=sys.stderr)
        return False
    return True
