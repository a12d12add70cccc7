"""Where variants run: local worker processes (default) or a Dask distributed cluster.

Both backends take a list of tasks and call ``on_outcome(i, outcome)`` as each
finishes, in completion order.

:class:`LocalPool` keeps ``workers`` long-lived worker processes
(``python -m twin.sweep.serve``: a fresh interpreter that never re-imports the
caller's main script, so a sweep can be started from any script or notebook),
each running one variant at a time over its own stdin/stdout pipe. The sweep
therefore knows which variant every worker holds: when a worker dies (killed,
out of memory, a crash in native code) only that variant is charged; it is
retried once on a fresh worker and, if that one dies too, reported as
``crashed``. (A ``concurrent.futures.ProcessPoolExecutor`` cannot do this: one
dead worker breaks the whole pool and every pending future with it.)

:class:`DaskBackend` submits one task per variant to the scheduler at
``address``. Dask reschedules a task whose worker died on another worker (up
to the scheduler's ``distributed.scheduler.allowed-failures``, default 3) and
then gives up with ``KilledWorker``, which becomes a ``crashed`` row.
"""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import threading
import uuid
from collections import deque
from typing import Any, Callable

from . import frames
from .spec import SweepError
from .worker import run_variant

OnOutcome = Callable[[int, dict], None]
TaskFn = Callable[[dict], dict]
MAX_START_FAILURES = 3  # workers that die before they are ready (none ready yet): give up


SCHEDULER_ADDRESS = re.compile(r"^(inproc://.+|((tcp|tls|ws|wss|ucx)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9._-]+):\d{1,5}/?)$", re.IGNORECASE)
"""A Dask scheduler address: [scheme://]host:port (or inproc://...)."""

def default_workers() -> int:
    """Cores this process may use (its CPU affinity where the OS tells it)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def crashed(task: dict, error: str, attempts: int) -> dict[str, Any]:
    """The outcome of a variant whose worker died on every attempt."""
    return {"key": task.get("key"), "status": "crashed", "error": " ".join(error.split()), "metrics": {},
            "stop_time_s": None, "elapsed_s": None, "worker": "", "twin_version": "", "attempts": attempts}


def _death(exitcode: int | None) -> str:
    if exitcode is None:
        return "worker process died"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"worker process killed by {name}"
    return f"worker process exited with code {exitcode}"


def function_ref(fn: Callable) -> str:
    """``module:qualname`` of an importable top-level function."""
    module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
    if not module or module == "__main__" or "<" in name:
        raise ValueError(f"task function {fn!r} must be a top-level function of an importable module")
    return f"{module}:{name}"


class _Worker:
    """One worker process and the thread that reads its answers into the pool's queue."""

    def __init__(self, ref: str, events: queue.Queue) -> None:
        env = dict(os.environ)
        paths = [p or os.getcwd() for p in sys.path]  # what this interpreter imports from, as spawn would pass it
        if env.get("PYTHONPATH"):
            paths.append(env["PYTHONPATH"])
        env["PYTHONPATH"] = os.pathsep.join(paths)
        self.proc = subprocess.Popen([sys.executable, "-m", "twin.sweep.serve", ref], stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env)
        self.busy: int | None = None
        self.ready = False
        self.events = events
        self.thread = threading.Thread(target=self._read, daemon=True, name="twin-sweep-reader")
        self.thread.start()

    def _read(self) -> None:
        try:
            while True:
                self.events.put((self, frames.receive(self.proc.stdout)))
        except Exception:  # EOF, broken pipe, a garbled frame: the worker is gone
            self.events.put((self, frames.DEAD))

    def send(self, message: Any) -> None:
        try:
            frames.send(self.proc.stdin, message)
        except (OSError, ValueError):
            pass  # the worker is gone: its reader reports it

    def exitcode(self) -> int | None:
        try:
            return self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            return None

    def close(self) -> None:
        self.send(None)
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self.kill()

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            pass


class LocalPool:
    """``workers`` local processes; a dead worker costs only its variant (retried ``retries`` times)."""

    name = "local"

    def __init__(self, workers: int | None = None, retries: int = 1, task_fn: TaskFn = run_variant) -> None:
        self.workers = max(1, int(workers)) if workers else default_workers()
        self.retries = retries
        self.ref = function_ref(task_fn)

    def describe(self) -> str:
        return f"{self.workers} local worker process{'es' if self.workers != 1 else ''}"

    def run(self, tasks: list[dict], on_outcome: OnOutcome) -> None:
        if not tasks:
            return
        events: queue.Queue = queue.Queue()
        pending = deque(range(len(tasks)))
        attempts = [0] * len(tasks)
        pool = [_Worker(self.ref, events) for _ in range(min(self.workers, len(tasks)))]
        start_failures = 0
        any_ready = False

        def feed(w: _Worker) -> None:
            if pending and w.busy is None:
                i = pending.popleft()
                attempts[i] += 1
                w.busy = i
                w.send((i, tasks[i]))

        try:
            for w in pool:
                feed(w)
            while any(w.busy is not None for w in pool):
                try:
                    w, message = events.get(timeout=0.5)  # a timeout keeps Ctrl-C responsive everywhere
                except queue.Empty:
                    continue
                if w not in pool:
                    continue  # a late word from a worker already replaced
                if isinstance(message, str) and message == frames.READY:
                    w.ready = any_ready = True
                    continue
                if message is not frames.DEAD:
                    i, outcome = message
                    w.busy = None
                    outcome.setdefault("attempts", attempts[i])
                    on_outcome(i, outcome)
                    feed(w)
                    continue
                # the worker died, holding w.busy (or idle)
                why = _death(w.exitcode())
                w.kill()
                pool.remove(w)
                if not w.ready:
                    start_failures += 1
                    if start_failures >= MAX_START_FAILURES * (1 if not any_ready else 10 * self.workers):
                        raise SweepError(f"local sweep workers cannot start ({why}; python -m twin.sweep.serve, see its error above)")
                i = w.busy
                if i is not None:
                    if not w.ready:
                        attempts[i] -= 1  # the variant never reached a working worker: not its fault
                    if attempts[i] <= self.retries:
                        pending.appendleft(i)
                    else:
                        on_outcome(i, crashed(tasks[i], f"{why} on each of {attempts[i]} attempts", attempts[i]))
                if pending:
                    fresh = _Worker(self.ref, events)
                    pool.append(fresh)
                for other in pool:
                    feed(other)
        except BaseException:
            for w in pool:
                w.kill()
            raise
        for w in pool:
            w.close()


class DaskBackend:
    """A Dask distributed cluster at ``address`` (e.g. ``tcp://HOST:8786``)."""

    name = "dask"

    def __init__(self, address: str, task_fn: TaskFn = run_variant, timeout: float = 10.0) -> None:
        self.address = address
        self.task_fn = task_fn
        self.timeout = timeout
        self.workers = 0
        self.warnings: list[str] = []

    def describe(self) -> str:
        return f"Dask scheduler {self.address} ({self.workers} worker thread{'s' if self.workers != 1 else ''})"

    def connect(self):
        try:
            from distributed import Client
        except ImportError:
            raise SweepError(f"--scheduler {self.address}: Dask is not installed; install it with pip install 'twin[dask]' (dask[distributed])") from None
        if not SCHEDULER_ADDRESS.match(self.address):  # before Client: a malformed address leaves its thread hanging at exit
            raise SweepError(f"--scheduler {self.address}: expected a Dask scheduler address like tcp://HOST:8786 (scheme optional, port required)")
        try:
            client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as err:
            raise SweepError(f"--scheduler {self.address}: expected a reachable Dask scheduler (start one with: dask scheduler), got {type(err).__name__}: {' '.join(str(err).split())}") from None
        threads = client.nthreads()
        self.workers = sum(threads.values())
        if not threads:
            self.warnings.append("the Dask cluster has no workers yet; variants wait until one joins (dask worker ADDRESS)")
        multi = [w for w, n in threads.items() if n > 1]
        if multi:
            self.warnings.append(
                f"{len(multi)} Dask worker(s) run several threads in one process; a simulation holds Python's GIL, so "
                "threads of one process do not run variants in parallel. Start workers as: dask worker ADDRESS --nworkers -1 --nthreads 1"
            )
        return client

    def run(self, tasks: list[dict], on_outcome: OnOutcome) -> None:
        if not tasks:
            return
        from distributed import as_completed

        client = self.connect()
        token = uuid.uuid4().hex[:8]
        futures: dict = {}
        try:
            for i, task in enumerate(tasks):
                key = f"twin-variant-{i:05d}-{str(task.get('key'))[:12]}-{token}"
                futures[client.submit(self.task_fn, task, key=key, pure=False, priority=-i)] = i
            for future in as_completed(list(futures), loop=client.loop):
                i = futures[future]
                try:
                    outcome = future.result()
                except Exception as err:  # KilledWorker, lost scheduler, a worker without the package ...
                    outcome = crashed(tasks[i], f"{type(err).__name__}: {err}", 0)
                outcome.setdefault("attempts", 1)
                on_outcome(i, outcome)
                future.release()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        finally:
            client.close()
