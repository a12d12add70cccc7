"""A Dask distributed cluster as a batch backend (``--scheduler tcp://HOST:8786``; needs the ``dask`` extra).

:class:`DaskBackend` submits one task per item to the scheduler at
``address``. Dask reschedules a task whose worker died on another worker (up
to the scheduler's ``distributed.scheduler.allowed-failures``, default 3) and
then gives up with ``KilledWorker``, which goes to ``on_crash``.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Callable
from typing import Any

from .pool import BatchError, OnCrash, OnOutcome, failed

SCHEDULER_ADDRESS = re.compile(r"^(inproc://.+|((tcp|tls|ws|wss|ucx)://)?(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9._-]+):\d{1,5}/?)$", re.IGNORECASE)
"""A Dask scheduler address: [scheme://]host:port (or inproc://...)."""


class DaskBackend:
    """A Dask distributed cluster at ``address`` (e.g. ``tcp://HOST:8786``)."""

    name = "dask"

    def __init__(
        self,
        address: str,
        task_fn: Callable[[Any], Any],
        timeout: float = 10.0,
        on_crash: OnCrash = failed,
        label: Callable[[Any], str] = lambda task: "task",
    ) -> None:
        self.address = address
        self.task_fn = task_fn
        self.timeout = timeout
        self.on_crash = on_crash
        self.label = label  # a task's name in the Dask dashboard
        self.workers = 0
        self.warnings: list[str] = []

    def describe(self) -> str:
        return f"Dask scheduler {self.address} ({self.workers} worker thread{'s' if self.workers != 1 else ''})"

    def connect(self):
        try:
            from distributed import Client
        except ImportError:
            raise BatchError(
                f"--scheduler {self.address}: Dask is not installed; install it with pip install 'twin[dask]' (dask[distributed])"
            ) from None
        if not SCHEDULER_ADDRESS.match(self.address):  # before Client: a malformed address leaves its thread hanging at exit
            raise BatchError(f"--scheduler {self.address}: expected a Dask scheduler address like tcp://HOST:8786 (scheme optional, port required)")
        try:
            client = Client(self.address, timeout=self.timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as err:
            raise BatchError(
                f"--scheduler {self.address}: expected a reachable Dask scheduler (start one with: dask scheduler), got {type(err).__name__}: {' '.join(str(err).split())}"
            ) from None
        threads = client.nthreads()
        self.workers = sum(threads.values())
        if not threads:
            self.warnings.append("the Dask cluster has no workers yet; tasks wait until one joins (dask worker ADDRESS)")
        multi = [w for w, n in threads.items() if n > 1]
        if multi:
            self.warnings.append(
                f"{len(multi)} Dask worker(s) run several threads in one process; a simulation holds Python's GIL, so "
                "threads of one process do not run tasks in parallel. Start workers as: dask worker ADDRESS --nworkers -1 --nthreads 1"
            )
        return client

    def run(self, tasks: list[Any], on_outcome: OnOutcome) -> None:
        if not tasks:
            return
        from distributed import as_completed

        client = self.connect()
        token = uuid.uuid4().hex[:8]
        futures: dict = {}
        try:
            for i, task in enumerate(tasks):
                key = f"twin-{self.label(task)[:24]}-{i:05d}-{token}"
                futures[client.submit(self.task_fn, task, key=key, pure=False, priority=-i)] = i
            for future in as_completed(list(futures), loop=client.loop):
                i = futures[future]
                try:
                    outcome = future.result()
                except Exception as err:  # KilledWorker, lost scheduler, a worker without the package ...
                    on_outcome(i, self.on_crash(tasks[i], f"{type(err).__name__}: {err}", 0), 0)
                else:
                    on_outcome(i, outcome, 1)
                future.release()
        except BaseException:
            for future in futures:
                future.cancel()
            raise
        finally:
            client.close()
