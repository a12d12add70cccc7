"""Every command the README and the docs/ pages show in a code block runs and exits as documented (issue 28, item 9).

The commands are found as a reader finds them (:mod:`tests.docs_commands`); each runs in a folder of its own where
``scenarios/``, ``examples/`` and ``assets/`` are the repository's, so what it writes (``runs/``, ``sweeps/``,
``baselines/``, ``validation/``...) stays there. A command runs as written unless :data:`TABLE` says otherwise:

* :class:`Run` — shortened (``command``: a short ``duration``, fewer frequencies), after ``setup`` (the run folders
  or baselines it reads: the page's earlier commands, shortened), beside a controller process (``beside``: started
  first, awaited after), with its exit code, and ``slow`` for the ``-m slow`` suite;
* :class:`Beside` — a helper started with ``&`` that the named command's test runs beside it;
* :class:`Skip` — not run, and why (a display, a server until Ctrl-C, another host, the reader's own files).

A command the table does not name runs as written in the default suite, and must finish within
:data:`UNLISTED_LIMIT` seconds: a new documented command that takes longer fails until it is listed. A table entry
no page shows any more fails too. The synopses (``[--out DIR]``, ``SCENARIO...``) and the README's *command line at
a glance* are not run: ``tests/test_docs.py`` checks their options and that every command is named.
"""

from __future__ import annotations

import glob
import os
import shlex
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from tests.docs_commands import ROOT, Documented, documented_commands, is_synopsis

SHORT = "--set duration='2 s' --set settle_time='1 s'"
"""Two seconds of a run, one of them settling (every shipped scenario's settle time is below its duration)."""
UNLISTED_LIMIT = 60.0
"""Seconds a command the table does not name may take (the default suite's budget for this file is about a minute)."""
SLOW_LIMIT = 900.0
SHARED = ("scenarios", "examples", "assets")
"""The repository's folders each command's folder links to (read only; nothing a command writes goes into them)."""
QUICK_RUN = "--no-record --no-plots"


@dataclass(frozen=True)
class Run:
    """How a documented command runs: ``command`` in its place (None: as written; ``{port}``: a free TCP port), after
    each of ``setup``, beside ``beside`` (a controller process: started first, its port awaited, its exit 0 awaited
    after), expecting ``exit``; ``slow``: only in ``-m slow``."""

    command: str | None = None
    setup: tuple[str, ...] = ()
    beside: str | None = None
    exit: int = 0
    slow: bool = False


@dataclass(frozen=True)
class Beside:
    """A helper the page starts with ``&`` before ``of``, whose test runs it (:attr:`Run.beside`)."""

    of: str


@dataclass(frozen=True)
class Skip:
    """Not run: ``why``."""

    why: str


def _short(command: str, extra: str = SHORT) -> Run:
    return Run(f"{command} {extra}", slow=True)


EXTERNAL = "--set controller.address='tcp://127.0.0.1:{port}'"


def _beside_lqr(command: str) -> Run:
    """``command``, shortened and pointed at the example external LQR, which runs beside it on a free port."""
    return Run(f"{command} {EXTERNAL} {SHORT}", beside="python examples/controllers/external_lqr.py tcp://127.0.0.1:{port}", slow=True)


YOUR_RIG = Skip("the reader's own records and map (sweep_0.7in.mf4, rig.map.toml, fits/rig): the same steps run on the shipped synthetic records")

TABLE: dict[str, Run | Beside | Skip] = {
    # README.md: the first command, a 60 s run, as 10 s of it (the tour's next commands run 10 s as written)
    "twin run scenarios/default.toml": Run("twin run scenarios/default.toml --set duration='10 s'"),
    "twin run scenarios/default.toml --set duration='10 s' --set rig.accumulator.volume='10 gal'": Run(slow=True),
    # docs/baselines.md: each command after the ones whose folders it reads, shortened
    "twin run scenarios/default.toml --save-baseline baselines/": _short("twin run scenarios/default.toml --save-baseline baselines/"),
    "twin run scenarios/default.toml --baseline baselines/": Run(
        f"twin run scenarios/default.toml --baseline baselines/ {SHORT}",
        setup=(f"twin run scenarios/default.toml --save-baseline baselines/ --out runs/first {SHORT} {QUICK_RUN}",),
        slow=True,
    ),
    "twin diff runs/default-hybrid-20261224-101500 baselines/": Run(
        setup=(f"twin run scenarios/default.toml --out runs/default-hybrid-20261224-101500 --save-baseline baselines/ {SHORT} {QUICK_RUN}",),
        slow=True,
    ),
    "twin diff runs/new runs/old": Run(
        setup=(
            f"twin run scenarios/default.toml --out runs/old {SHORT} {QUICK_RUN}",
            f"twin run scenarios/default.toml --out runs/new {SHORT} {QUICK_RUN}",
        ),
        slow=True,
    ),
    "twin baseline save runs/a runs/b --to baselines/": Run(
        setup=(
            f"twin run scenarios/default.toml --out runs/a {SHORT} {QUICK_RUN}",
            f"twin run scenarios/thesis/step_0.2in_closed.toml --out runs/b {SHORT} {QUICK_RUN}",
        ),
        slow=True,
    ),
    "twin run scenarios/default.toml scenarios/thesis/*.toml --out runs/shipped --no-record --no-plots": _short(
        "twin run scenarios/default.toml scenarios/thesis/*.toml --out runs/shipped --no-record --no-plots", "--set duration='10 s'"
    ),  # 41 scenarios; 2 s is too short for two thesis expectations (exit 1), 10 s holds them all
    "twin baseline save runs/shipped/* --to validation/baselines --channels key --rate 200 --force": Run(
        setup=(f"twin run scenarios/default.toml scenarios/thesis/step_0.2in_closed.toml --out runs/shipped {SHORT} {QUICK_RUN}",), slow=True
    ),
    "twin run scenarios/*.toml --out runs/ci --no-record --baseline baselines/ --junit runs/ci/junit.xml": Run(
        f"twin run scenarios/*.toml --out runs/ci --no-record --baseline baselines/ --junit runs/ci/junit.xml {SHORT}",
        setup=(f"twin run scenarios/*.toml --out runs/accepted --save-baseline baselines/ {SHORT} {QUICK_RUN}",),
        slow=True,
    ),
    "twin run scenarios/default.toml scenarios/thesis/*.toml --out runs/ci --no-record --progress off --junit runs/ci/junit.xml": Run(
        slow=True
    ),  # docs/ci.md's job, as written: every shipped scenario holds its expectations (about 40 s)
    # docs/controllers-many.md
    "twin compare scenarios/rigs/four_post_body_road.toml --controllers closed,fixed:6V,decentralized:skyhook,decentralized:hybrid,"
    "modal_skyhook,modal_skyhook:continuous": _short(
        "twin compare scenarios/rigs/four_post_body_road.toml --controllers closed,fixed:6V,decentralized:skyhook,decentralized:hybrid,"
        "modal_skyhook,modal_skyhook:continuous"
    ),
    "twin run examples/controllers/beam_skyhook.toml": _short("twin run examples/controllers/beam_skyhook.toml"),
    "PYTHONPATH=examples/controllers twin run examples/controllers/beam_skyhook.toml --set \"controller.class='beam_skyhook:BeamSkyhook'\"": _short(
        "PYTHONPATH=examples/controllers twin run examples/controllers/beam_skyhook.toml --set \"controller.class='beam_skyhook:BeamSkyhook'\""
    ),
    "python -m twin.client examples/controllers/beam_skyhook.py:BeamSkyhook &": Beside(
        "twin run examples/controllers/beam_skyhook.toml --set \"controller={type='external'}\""
    ),
    "twin run examples/controllers/beam_skyhook.toml --set \"controller={type='external'}\"": Run(
        f"twin run examples/controllers/beam_skyhook.toml --set \"controller={{type='external'}}\" {EXTERNAL} {SHORT}",
        beside="python -m twin.client examples/controllers/beam_skyhook.py:BeamSkyhook --address tcp://127.0.0.1:{port}",
        slow=True,
    ),
    "twin compare examples/controllers/beam_skyhook.toml --controllers closed,fixed:6V,decentralized:skyhook,modal_skyhook,"
    "python:examples/controllers/beam_skyhook.py:BeamSkyhook": _short(
        "twin compare examples/controllers/beam_skyhook.toml --controllers closed,fixed:6V,decentralized:skyhook,modal_skyhook,"
        "python:examples/controllers/beam_skyhook.py:BeamSkyhook"
    ),
    # docs/controllers-yours.md
    "twin run examples/controllers/skyhook_plugin.toml --out runs/skyhook-plugin": _short(
        "twin run examples/controllers/skyhook_plugin.toml --out runs/skyhook-plugin"
    ),
    "twin compare scenarios/default.toml --controllers skyhook:continuous,python:examples/controllers/skyhook_plugin.py:SkyhookPlugin+c_sky=1500": _short(
        "twin compare scenarios/default.toml --controllers skyhook:continuous,python:examples/controllers/skyhook_plugin.py:SkyhookPlugin+c_sky=1500"
    ),
    "twin sweep examples/controllers/skyhook_c_sky.toml": _short("twin sweep examples/controllers/skyhook_c_sky.toml"),
    "twin run examples/controllers/clipped_lqr.toml --out runs/lqr": _short("twin run examples/controllers/clipped_lqr.toml --out runs/lqr"),
    "python examples/controllers/external_lqr.py &": Beside("twin run examples/controllers/external_lqr.toml --out runs/lqr-external"),
    "twin run examples/controllers/external_lqr.toml --out runs/lqr-external": _beside_lqr(
        "twin run examples/controllers/external_lqr.toml --out runs/lqr-external"
    ),
    "twin compare scenarios/default.toml --controllers fixed:9V,python:examples/controllers/clipped_lqr.py:ClippedLQR --out runs/compare": _short(
        "twin compare scenarios/default.toml --controllers fixed:9V,python:examples/controllers/clipped_lqr.py:ClippedLQR --out runs/compare"
    ),
    "python -m twin.client fixed:6.5": Run(
        f"twin run scenarios/default.toml --set \"controller={{type='external'}}\" {EXTERNAL} {SHORT} {QUICK_RUN}",
        beside="python -m twin.client fixed:6.5 --address tcp://127.0.0.1:{port}",
    ),
    "python -m twin.client my_law.py:law --address tcp://127.0.0.1:5556": Skip("my_law.py is the reader's own law; the demo laws run above"),
    'python -m twin.client my_package.laws:MyLaw --rate "1 kHz"': Skip("my_package is the reader's own package"),
    "python -m twin.client my_law.py:law --runs 0": Skip("the reader's own law, served until Ctrl-C"),
    "twin run examples/controllers/external_lqr.toml --realtime --live": _beside_lqr(
        "twin run examples/controllers/external_lqr.toml --realtime --live"
    ),  # no viewer listens: the run goes on and counts live_dropped
    "twin run examples/controllers/clipped_lqr.toml --live viewer.lab:9876": Skip("streams to a viewer on another host (viewer.lab)"),
    "twin run examples/controllers/clipped_lqr.toml --live serve": _short("twin run examples/controllers/clipped_lqr.toml --live serve"),
    # docs/controllers.md
    "twin design smc": _short("twin design smc", "--check-seconds 1"),
    "twin design smc --velocity-bandwidth 100": _short("twin design smc --velocity-bandwidth 100", "--check-seconds 1"),
    "twin compare scenarios/default.toml --controllers closed,fixed:7V,hybrid,skyhook": _short(
        "twin compare scenarios/default.toml --controllers closed,fixed:7V,hybrid,skyhook"
    ),
    "twin compare scenarios/default.toml --controllers closed,fixed:7V,hybrid:1,hybrid:2 --frequencies": Run(
        "twin compare scenarios/default.toml --controllers closed,fixed:7V,hybrid:1,hybrid:2 --frequencies '11,25'", slow=True
    ),  # each sine runs at least 20 s: two of the six frequencies
    "twin compare scenarios/default.toml --controllers closed,fixed:7V --frequencies '5,10,15,20,4 Hz' --record": Run(
        "twin compare scenarios/default.toml --controllers closed,fixed:7V --frequencies '5,4 Hz' --record", slow=True
    ),
    # docs/iterate.md: 20 s of road, as written
    "twin iterate examples/iterate/road_c_20ms.csv --map examples/iterate/road.map.toml --response xd --out runs/iterate-road": Run(slow=True),
    "twin iterate examples/iterate/road_c_20ms.csv --map examples/iterate/road.map.toml --response xs --tolerance 0.01 --out runs/iterate-body": Run(
        slow=True
    ),
    # docs/outputs.md
    "twin view runs/default-hybrid-20261214-120000": Run(
        setup=(f"twin run scenarios/default.toml --out runs/default-hybrid-20261214-120000 {SHORT} --no-plots",), slow=True
    ),  # no display here: it prints both routes
    "twin view runs/default-hybrid-20261214-120000 --web": Skip(
        "serves the recording to a browser until Ctrl-C (tests/test_view_web.py starts and stops it)"
    ),
    # docs/records.md: the shipped records, as written
    "twin replay examples/records/synthetic_sweep.mf4 --map examples/records/synthetic.map.toml --out runs/replay-sweep": Run(slow=True),
    "twin replay examples/records/synthetic_sweep.csv --map examples/records/synthetic.map.toml": Run(slow=True),
    "twin replay examples/records/synthetic_sweep.rsp --map examples/records/synthetic.map.toml --set rig.accumulator.volume='4 gal'": Run(slow=True),
    "twin replay examples/records/synthetic_sweep.csv --map examples/records/synthetic.map.toml --record --out runs/replay-sweep": Run(slow=True),
    "twin replay sweep_0.7in.mf4 --map rig.map.toml --out runs/before": YOUR_RIG,
    'twin fit sweep_0.7in.mf4 step_0.5in.mf4 --map rig.map.toml --params "rig.spring.bag_damping,rig.valve.discharge_coefficient,'
    'rig.accumulator.volume=2 gal:8 gal" --starts 4 --out fits/rig': YOUR_RIG,
    "twin replay sweep_0.7in.mf4 --map rig.map.toml --calibration fits/rig/parameters.toml --out runs/after": YOUR_RIG,
    "twin run scenarios/thesis/sine_1in_11rads_hybrid_m2.toml --calibration fits/rig/parameters.toml": YOUR_RIG,
    "twin validate --calibration fits/rig/parameters.toml": YOUR_RIG,
    "twin fit examples/records/synthetic_sweep.csv examples/records/synthetic_step.csv --map examples/records/synthetic.map.toml "
    "--params rig.spring.bag_damping --out fits/synthetic": Run(slow=True),
    # docs/rigs.md
    "twin run scenarios/rigs/beam_two_springs_pitch.toml": _short("twin run scenarios/rigs/beam_two_springs_pitch.toml"),
    "twin run scenarios/rigs/four_post_body_road.toml": _short("twin run scenarios/rigs/four_post_body_road.toml"),
    "twin run scenarios/rigs/levelled_spring_load_step.toml": Run(slow=True),  # as written: its load goes on at 5 s and off at 35 s
    # docs/scenarios.md, docs/sweeps.md: 56 variants of 2 s
    "twin sweep scenarios/sweeps/accumulator_voltage.toml --set physics.free_stroke=true": _short(
        "twin sweep scenarios/sweeps/accumulator_voltage.toml --set physics.free_stroke=true"
    ),
    "twin sweep scenarios/sweeps/accumulator_voltage.toml --scheduler tcp://HOST:8786": Skip(
        "needs a Dask scheduler at HOST (tests/test_batch.py runs a sweep's items on a local Dask cluster)"
    ),
    "twin sweep scenarios/sweeps/accumulator_voltage.toml": _short("twin sweep scenarios/sweeps/accumulator_voltage.toml"),
    # docs/sweeps.md: 15 variants of a 65 s swept sine (45 s on 2 cores), 12 s of each
    "twin sweep scenarios/sweeps/accumulator_frf.toml": _short("twin sweep scenarios/sweeps/accumulator_frf.toml", "--set duration='12 s'"),
}
"""How each documented command that does not run as written, or not in the default suite, runs (or why not)."""


def _runnable() -> list[Documented]:
    """The documented commands, each once (its first place), synopses left out."""
    seen: dict[str, Documented] = {}
    for doc in documented_commands():
        if not is_synopsis(doc.text):
            seen.setdefault(doc.text, doc)
    return list(seen.values())


RUNNABLE = _runnable()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _folder(tmp_path: Path) -> Path:
    for name in SHARED:
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    return tmp_path


def _argv(text: str, cwd: Path) -> tuple[list[str], dict[str, str]]:
    """The process a shell would start for ``text`` in ``cwd``: the interpreter for ``twin`` and ``python``, globs
    expanded, leading ``NAME=value`` settings in its environment (a relative PYTHONPATH in ``cwd``)."""
    words = shlex.split(text.removesuffix(" &"))
    env = {}
    while "=" in words[0] and words[0].split("=")[0].isupper():
        name, value = words.pop(0).split("=", 1)
        env[name] = str(cwd / value) if name == "PYTHONPATH" else value
    program = {"twin": [sys.executable, "-m", "twin"], "python": [sys.executable]}[words[0]]
    args = []
    for word in words[1:]:
        matched = sorted(glob.glob(word, root_dir=cwd)) if any(c in word for c in "*?") else []
        args += matched or [word]
    return program + args, env


def _environment(extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}  # no viewer window opens
    env["MPLBACKEND"] = "Agg"
    env["PYTHONPATH"] = os.pathsep.join(p for p in (extra.pop("PYTHONPATH", None), str(ROOT), env.get("PYTHONPATH")) if p)
    env.update(extra)
    return env


def _run(text: str, cwd: Path, limit: float) -> subprocess.CompletedProcess:
    argv, extra = _argv(text, cwd)
    try:
        return subprocess.run(argv, cwd=cwd, env=_environment(extra), capture_output=True, text=True, timeout=limit, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        pytest.fail(f"`{text}` ran longer than {limit:.0f} s: list it in TABLE (shortened, or slow)")


def _said(done: subprocess.CompletedProcess) -> str:
    return "\n".join((done.stdout + done.stderr).strip().splitlines()[-15:])


def _start_beside(text: str, cwd: Path, port: int) -> subprocess.Popen:
    """Start the controller process ``text`` and wait until it listens on ``port``."""
    argv, extra = _argv(text, cwd)
    process = subprocess.Popen(argv, cwd=cwd, env=_environment(extra), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        try:
            socket.create_connection(("127.0.0.1", port), timeout=1).close()
            return process
        except OSError:
            time.sleep(0.1)
    process.kill()
    pytest.fail(f"`{text}` did not listen on port {port}: {process.communicate()[0]}")


def _params():
    for doc in RUNNABLE:
        how = TABLE.get(doc.text, Run())
        slow = isinstance(how, Run) and how.slow
        yield pytest.param(doc, id=doc.where, marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("doc", list(_params()))
def test_the_documented_command_exits_as_documented(doc: Documented, tmp_path: Path):
    how = TABLE.get(doc.text)
    if isinstance(how, Skip):
        pytest.skip(how.why)
    if isinstance(how, Beside):
        beside = TABLE[how.of]
        assert isinstance(beside, Run) and beside.beside and beside.beside.startswith(doc.text.removesuffix(" &")), how
        pytest.skip(f"runs beside `{how.of}`")
    run = how or Run()
    limit = SLOW_LIMIT if how is not None else UNLISTED_LIMIT
    cwd, port = _folder(tmp_path), _free_port()
    for step in run.setup:
        done = _run(step.replace("{port}", str(port)), cwd, limit)
        assert done.returncode == 0, f"{doc.where}: its setup `{step}` exited {done.returncode}:\n{_said(done)}"
    helper = _start_beside(run.beside.replace("{port}", str(port)), cwd, port) if run.beside else None
    try:
        text = (run.command or doc.text).replace("{port}", str(port))
        done = _run(text, cwd, limit)
        assert done.returncode == run.exit, f"{doc.where}: `{text}` exited {done.returncode}, documented {run.exit}:\n{_said(done)}"
        if helper is not None:
            said = helper.communicate(timeout=30)[0]
            assert helper.returncode == 0, f"{doc.where}: `{run.beside}` exited {helper.returncode}: {said}"
    finally:
        if helper is not None and helper.poll() is None:
            helper.kill()
            helper.wait(10)


def test_every_entry_of_the_table_is_a_documented_command():
    """An entry whose command no page shows any more goes with it."""
    documented = {doc.text for doc in RUNNABLE}
    assert [text for text in TABLE if text not in documented] == []


def test_the_pages_show_commands_enough_to_be_checked():
    """The finder still finds them (a changed fence or prompt would otherwise leave this test with nothing to run)."""
    assert len(RUNNABLE) >= 60
    fast = [doc.text for doc in RUNNABLE if not isinstance(TABLE.get(doc.text), (Skip, Beside)) and not getattr(TABLE.get(doc.text), "slow", False)]
    assert len(fast) >= 8, fast
