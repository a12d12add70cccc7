"""A painter process: a run's pictures drawn beside it, in parallel, so that the end of the run waits little for them.

A run that draws its pictures starts a painter (:class:`Painter`; a run of :data:`LATE_FROM_S` or more as it
begins to step, a shorter one before its set-up): a child Python (``twin.report.painter
PARENT_PID`` on its command line) that lowers its priority (``nice`` +10: it never competes with the stepping loop for
a core) and, while the run steps, imports numpy, matplotlib's Agg canvas and :mod:`twin.report.run_plots` and makes
the empty figure of each picture (:data:`twin.report.run_plots.BLANKS`, their ticks made ahead: about 1-1.2 s of CPU in
all, measured), then waits on its stdin for one job. At the end of the run :meth:`Painter.paint` sends it the run's
:class:`twin.report.run_plots.Picture` and the pictures to draw (pickled, ~0.7 MB). The painter forks a copy of itself
for each picture after the first (everything imported and each blank figure made already, shared copy-on-write: the
second picture costs no second import), draws the first, and answers with every picture's PNG bytes on its stdout; both draw at once, on two
cores. :meth:`Painter.take` waits for the answer (at most :data:`TIMEOUT_S` after the job was sent). The run's process
writes the files (:func:`twin.atomic.atomic_file`: a full disk is an OutputError there, as for every file of the
folder); a painter writes no file.

A painter that did not start, died, or did not answer in time, or a picture it could not draw, gives None: the caller
draws that picture itself, with the same code on the same Picture, which gives the same bytes (Agg is deterministic).
A painter waiting for its job reads EOF on its stdin when the run's process ends, however it ends (SIGKILL too), and
exits; one drawing ends at its answer, which finds no reader: none outlives its run by more than a picture's drawing.
It runs in a process group of its own, so a Ctrl-C at the terminal reaches only the run (which stops stepping and
finishes its files, pictures included).
"""

from __future__ import annotations

import gc
import math
import os
import pickle
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

from .run_plots import BLANKS, DRAW, Blank, Picture

TIMEOUT_S = 60.0
"""How long the end of a run waits for its painter's answer [s] (it takes about half a second) before drawing itself."""
NICE = 10
"""How much a painter lowers its priority (``os.nice``)."""
LATE_FROM_S = 30.0
"""A run scheduled to last at least this long [s of simulated time] starts its painter with its stepping, a shorter
one before its set-up. A painter needs about 1-1.2 s of CPU to get ready; started with the set-up it shares the
machine with it and makes it ~0.1 s slower (measured: ``benchmarks/plot_cost.py``; the stepping shows no such
cost), while a run that steps 30 s (over a second at the default scenario's pace, longer at any slower one)
gives it that time. A short run's painter needs the head start, else the end of the run waits for its imports."""
PNG_END = b"IEND\xaeB`\x82"
"""The last 8 bytes of every PNG file (the IEND chunk): an answer that ends otherwise is not used."""
ROOT = Path(__file__).resolve().parents[2]
"""The folder holding the ``twin`` package, put first on a painter's ``sys.path`` (a checkout run without installing)."""
MARK = "twin.report.painter"
"""The first argument on a painter's command line, before its parent's pid (how to find one: ``ps``)."""


class Painter:
    """A painter process, started here; ``OSError`` when it cannot be (no such interpreter, no more processes)."""

    def __init__(self) -> None:
        self.pngs: dict[str, bytes] = {}
        self.thread: threading.Thread | None = None
        self.deadline = math.inf
        code = f"import sys; sys.path.insert(0, {str(ROOT)!r}); from twin.report.painter import main; main()"
        self.proc = subprocess.Popen(
            [sys.executable, "-c", code, MARK, str(os.getpid())],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            process_group=0,  # the terminal's Ctrl-C goes to the run only
        )

    def paint(self, picture: Picture, names: Sequence[str]) -> None:
        """Send the painter ``picture`` and the ``names`` of the pictures to draw (of :data:`twin.report.run_plots.DRAW`); the
        answer is collected in a thread (a painter still importing reads its job later). No names: the painter is stopped."""
        if not names:
            self.stop()
            return
        job = pickle.dumps((picture, list(names)), protocol=pickle.HIGHEST_PROTOCOL)
        self.deadline = time.monotonic() + TIMEOUT_S
        self.thread = threading.Thread(target=self._exchange, args=(job,), name="twin-painter", daemon=True)
        self.thread.start()

    def _exchange(self, job: bytes) -> None:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        try:
            self.proc.stdin.write(job)
            self.proc.stdin.close()
            answer = pickle.loads(self.proc.stdout.read())  # noqa: S301 - from the painter this process started
        except Exception:  # noqa: BLE001 - it died (a broken pipe, a cut answer), or was stopped meanwhile: drawn here
            return
        self.pngs = {name: png for name, png in answer.items() if isinstance(png, bytes) and png.endswith(PNG_END)}

    def take(self, name: str) -> bytes | None:
        """The PNG bytes of the picture ``name`` the painter drew, waiting for its answer (until :data:`TIMEOUT_S` after the
        job was sent); None when there are none: the caller draws it."""
        if self.thread is not None:
            self.thread.join(max(0.0, self.deadline - time.monotonic()))
            self.stop()
        return self.pngs.get(name)

    def stop(self) -> None:
        """End the painter (killed if it still runs) and its pipes; its answer, if any came, stays for :meth:`take`."""
        if self.proc.poll() is None:
            self.proc.kill()
        if self.thread is not None:
            self.thread.join()  # its pipes end with the process
        self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                try:
                    pipe.close()
                except OSError:  # a job not fully sent to a process that is gone
                    pass


def start() -> Painter | None:
    """A painter for the run starting now; None when none can be started (its pictures are drawn in the run's process)."""
    try:
        return Painter()
    except OSError:
        return None


TICKS_AHEAD = 9
"""Ticks made ahead on each axis of a blank figure: as many as a time axis or a :class:`matplotlib.ticker.MaxNLocator`
(6 intervals) of the pictures shows, so that drawing makes none."""


def _draw(name: str, picture: Picture, blank: Blank | None) -> bytes | None:
    try:
        return DRAW[name](picture, blank)
    except Exception:  # noqa: BLE001 - the run's process draws it again, and reports why it cannot
        return None


def _forked(name: str, picture: Picture, blank: Blank | None, answer: int) -> tuple[int, int]:
    """Fork a copy of this painter that draws ``name`` into a pipe; its pid and the pipe's reading end."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the copy: draws, writes, exits (no interpreter teardown)
        os.close(read)
        os.close(answer)  # the run reads the painter's answer to its end: this copy must not hold it open
        png = _draw(name, picture, blank)
        try:
            with os.fdopen(write, "wb") as fh:
                fh.write(png or b"")
        finally:
            os._exit(0)
    os.close(write)
    return pid, read


def _blanks() -> dict[str, Blank]:
    """Each picture's blank figure (matplotlib imported on the way); none of one that cannot be made (drawn without)."""
    blanks = {}
    for name, make in BLANKS.items():
        try:
            blanks[name] = make(TICKS_AHEAD)
        except Exception:  # noqa: BLE001 - drawing it makes its own, and reports why it cannot
            pass
    return blanks


def main() -> None:
    """A painter (``argv``: [MARK, parent pid]): read ``(Picture, names)`` from stdin, answer ``{name: PNG bytes or None}``."""
    gc.disable()  # a short-lived process: collections would cost time, and copy the pages its forks share
    try:
        os.nice(NICE)
    except OSError:
        pass
    answer = os.dup(1)
    os.dup2(2, 1)  # anything else printed goes where stderr goes (nowhere), not into the answer
    blanks = _blanks()  # while the run steps
    job = sys.stdin.buffer.read()
    if not job:  # the run ended without a job for it
        os._exit(0)
    try:
        picture, names = pickle.loads(job)  # noqa: S301 - from the run's process, through a pipe only it holds
        forks = {name: _forked(name, picture, blanks.get(name), answer) for name in names[1:]}
        pngs = {names[0]: _draw(names[0], picture, blanks.get(names[0]))}
        for name, (pid, read) in forks.items():
            with os.fdopen(read, "rb") as fh:
                pngs[name] = fh.read() or None
            os.waitpid(pid, 0)
        with os.fdopen(answer, "wb") as fh:
            fh.write(pickle.dumps(pngs, protocol=pickle.HIGHEST_PROTOCOL))
    finally:  # answered, or not (the run's process gone): either way no interpreter teardown (~0.4 s with matplotlib)
        os._exit(0)


__all__ = ["Painter", "start", "TIMEOUT_S"]
