"""One variant, run where a worker runs it (a local worker process or a Dask worker).

:func:`run_variant` never raises: whatever goes wrong becomes the row's
``status`` and ``error``. Its input (a *task*: the validated scenario,
pickled) and its output (an *outcome*: plain data) travel through a pipe or
Dask unchanged; the worker needs no file but the package itself (a ride file
excepted).

Outcome statuses (the run statuses of docs/outputs.md, and the variant's own): ``completed`` (the run completed),
``interlock`` (the rig's safety chain stopped it: over-pressure, stroke overrun), ``diverged`` (non-finite or
non-positive states, or a control law that lost convergence), ``controller_error`` (the controller's ``update``
raised or returned no finite number), ``error`` (an exception; the message and where it was raised), ``interrupted`` (Ctrl-C,
SIGTERM or SIGHUP reached the worker; ``error`` names the event, ``interrupted``
or ``terminated``, and for the latter the signal), ``invalid`` (the run refused the variant before stepping, with
``twin check``'s one line: a command beyond the shaker's stroke, a rig that cannot be built).
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from pathlib import Path
from typing import Any

from ..version import __version__

DIVERGED_EVENTS = ("non_finite_state", "non_positive_pressure", "diverged", "controller_diverged")


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _short(filename: str) -> str:
    parts = Path(filename).parts
    return "/".join(parts[len(parts) - 1 - parts[::-1].index("twin") :]) if "twin" in parts else "/".join(parts[-2:])


def _where(err: BaseException) -> str:
    """Where ``err`` was raised (``file:line``), and the innermost package frame on the way if that is elsewhere."""
    frames = traceback.extract_tb(err.__traceback__)
    if not frames:
        return "unknown place"
    last = frames[-1]
    where = f"{_short(last.filename)}:{last.lineno}"
    ours = [f for f in frames if f"{os.sep}twin{os.sep}" in f.filename]
    if ours and ours[-1] is not last:
        where += f" via {_short(ours[-1].filename)}:{ours[-1].lineno}"
    return where


def make_task(loaded, key: str, record_dir: str | None, frf: bool = False, controller: Any = None) -> dict[str, Any]:
    """The task for one resolved variant (``loaded``: a LoadedScenario; ``frf``: also return its transmissibility as
    ``frf``, :class:`twin.files.report.response.Transmissibility` as a dict, or why there is none as ``frf_note``;
    ``controller``: a controller instance or a zero-argument factory of one to run in the scenario's controller's
    place: such a task runs in the sweep's own process).

    The validated scenario itself travels (pickled), not its text: the worker
    runs exactly what the sweep hashed, whatever its environment would resolve
    differently (e.g. ``TWIN_CALIBRATION`` on a Dask worker).
    """
    return {"key": key, "loaded": loaded, "record_dir": record_dir, "frf": frf, "controller": controller}


def _with_variant_header(loaded):
    """``loaded`` with a first line in its scenario text saying it is a sweep variant and its overrides."""
    header = "# twin sweep variant: the base scenario below with --set " + " --set ".join(loaded.overrides) + "\n"
    return loaded.model_copy(update={"text": header + loaded.text})


def instance_of(given: Any) -> Any:
    """A controller object to run: ``given`` itself, or a factory's fresh instance (None: the scenario's own)."""
    from ..control.base import Controller
    from ..control.rig_controller import RigController

    if given is None or isinstance(given, (Controller, RigController)) or isinstance(given, type):
        return given  # a class is refused by the run with its named error
    return given()


def _frf(run) -> dict[str, Any]:
    """The run's transmissibility (``frf``) or why it has none (``frf_note``), as plain data."""
    from dataclasses import asdict

    from ..files.report.response import transmissibility

    scenario = run.loaded.scenario
    h = transmissibility(run.channels, scenario.settle_time, getattr(scenario, "excitation", None))
    return {"frf_note": h} if isinstance(h, str) else {"frf": asdict(h)}


def run_variant(task: dict[str, Any]) -> dict[str, Any]:
    """Build, run and measure one variant; return its outcome (never raises)."""
    t0 = time.perf_counter()
    out: dict[str, Any] = {
        "key": task.get("key"),
        "status": "error",
        "error": "",
        "metrics": {},
        "stop_time_s": None,
        "elapsed_s": math.nan,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "twin_version": __version__,
    }
    try:
        from ..api import run_scenario, write_folder

        loaded = task["loaded"]
        controller = instance_of(task.get("controller"))
        run = run_scenario(_with_variant_header(loaded) if task.get("record_dir") else loaded, progress=False, controller=controller)
        result = run.result
        out["metrics"] = run.metrics
        terminal = [e for e in result.events if e.terminal]
        if result.status in ("completed", "interrupted", "controller_error"):  # the run's own word (twin.run_scenario's)
            out["status"] = result.status
        else:  # an interlock, or a divergence of the states or of the control law
            event = terminal[-1] if terminal else None
            diverged = result.status == "diverged" or (event is not None and event.name in DIVERGED_EVENTS)
            out["status"] = "diverged" if diverged else "interlock"
        if terminal:
            e = terminal[-1]
            out["error"] = _one_line(f"{e.name} at {e.time_s:.3f} s: {e.detail}")
            out["stop_time_s"] = e.time_s
        if task.get("frf"):
            out.update(_frf(run))
        if task.get("record_dir"):
            try:
                write_folder(run, task["record_dir"])
            except Exception as err:  # the variant ran; say that its files did not get written
                out["error"] = _one_line(f"{out['error']}; " if out["error"] else "") + _one_line(f"recording failed: {type(err).__name__}: {err}")
    except KeyboardInterrupt as err:  # also twin.util.stop_signals.Terminated (SIGTERM, SIGHUP)
        from ..util.stop_signals import signal_of, stop_event

        name, detail = stop_event(signal_of(err))
        out["status"], out["error"] = "interrupted", f"{name} while setting up: {detail}"
    except Exception as err:  # noqa: BLE001 - the point is to report anything
        from ..scenario import ScenarioError

        if isinstance(err, ScenarioError):  # refused before stepping, as twin check refuses it (a command beyond the stroke)
            out["error"] = _one_line(str(err))
            out["status"] = "invalid"
        else:
            out["error"] = _one_line(f"{type(err).__name__}: {err} (at {_where(err)})")
            # a control law that lost convergence and was not turned into an event by the simulator
            out["status"] = "diverged" if type(err).__name__ == "ControllerDiverged" else "error"
    out["elapsed_s"] = time.perf_counter() - t0
    return out
