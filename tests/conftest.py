"""Shared helpers: build scenarios in memory without files; the Hypothesis profiles; default stop signals.

A suite started in the background (``nohup … &`` from a script) inherits SIGINT and SIGHUP ignored, and so would
every twin it starts, which rightly leaves an ignored signal alone: ``pytest_configure`` restores their defaults so
the signal tests see what a user's terminal gives.

Hypothesis profiles: "ci" (the default suite: a fixed, small number of examples, derandomized so every run of the
suite tries the same ones, no deadline since a run's first example compiles), "slow" (loaded for ``-m slow``, or
with ``HYPOTHESIS_PROFILE=slow``: more examples, also derandomized, so CI stays deterministic) and "explore"
(``HYPOTHESIS_PROFILE=explore``: many random examples, a new search each time, for a fuzz campaign by hand).
"""

from __future__ import annotations

import os
import signal
import subprocess

import pytest
from hypothesis import settings

from twin.scenario import LoadedScenario, apply_overrides, validate

settings.register_profile("ci", max_examples=40, derandomize=True, deadline=None, print_blob=True)
settings.register_profile("slow", max_examples=500, derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", max_examples=2000, derandomize=False, deadline=None, print_blob=True)


STOP_SIGNALS = (signal.SIGINT, signal.SIGHUP, signal.SIGTERM)


def default_stop_signals() -> None:
    """``preexec_fn`` of a child process a test signals: SIGINT, SIGHUP and SIGTERM at their defaults in the child,
    whatever the suite inherited (``nohup``, a CI runner's background job), so a Python child installs its own
    KeyboardInterrupt handler as on a user's terminal."""
    for signum in STOP_SIGNALS:
        signal.signal(signum, signal.SIG_DFL)


def pytest_configure(config):
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGHUP, signal.SIG_DFL)
    marks = config.getoption("markexpr", default="") or ""
    settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE") or ("slow" if marks.strip() == "slow" else "ci"))


def short_sine(controller: str, name: str = "short", duration: str = "0.5 s") -> str:
    """Scenario text of a short, fast run: ``duration`` of a 0.3 in sine at 11 rad/s (0.1 s ramp, 0.1 s settle), with
    ``controller`` as the body of its ``[controller]`` table (TOML lines; it may open further tables after it)."""
    return (
        f'name = "{name}"\nduration = "{duration}"\nsettle_time = "0.1 s"\nseed = 1\n'
        '[excitation]\ntype = "sine"\namplitude = "0.3 in"\nfrequency = "11 rad/s"\nramp_time = "0.1 s"\n'
        f"[controller]\n{controller}\n"
    )


def make_scenario(raw: dict, overrides: list[str] | None = None) -> LoadedScenario:
    """Validate a scenario given as a dict (plus ``--set``-style overrides)."""
    raw = apply_overrides(raw, overrides or [])
    raw.setdefault("name", "test")
    return LoadedScenario(scenario=validate(raw, "<test>"), path=None, raw=raw, text="")


@pytest.fixture
def receiver():
    """Start a process group with ``subprocess.Popen``'s arguments; every one started is ended when the test ends, on
    every path (SIGKILL to its group: a receiver left behind would outlive the suite)."""
    started: list[subprocess.Popen] = []

    def start(*args, **kwargs) -> subprocess.Popen:
        started.append(subprocess.Popen(*args, **kwargs, preexec_fn=default_stop_signals))
        return started[-1]

    yield start
    for process in started:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
