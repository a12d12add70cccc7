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


def view(run_folder: str | Path, *, out=None) -> int:
    """``twin view RUN``: open the run's recording in a viewer, or (no display) print both ways to see it: the native
    viewer's command for a machine with a display and ``twin view RUN --web``
    (:func:`twin.files.record.web_view.serve_web`).

    Returns an exit code: 0 opened or commands printed, 2 no recording found.
    """
    out = out or sys.stdout
    recording = find_recording(run_folder)
    if not recording.is_file():
        print(f"twin: error: no recording at {recording} (was the run made with --no-record or record.rerun = false?)", file=sys.stderr)
        return 2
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
