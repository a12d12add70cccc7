"""Where variants run: the shared batch backends (:mod:`twin.batch`), with the sweep's row for a variant whose worker died.

Local worker processes by default (:class:`twin.batch.LocalPool`: a dead worker costs only its
variant, retried once on a fresh worker, then ``crashed``), a Dask distributed cluster with a
scheduler address (:class:`twin.batch.DaskBackend`: Dask's own rescheduling, then ``KilledWorker``
becomes a ``crashed`` row). Each calls the runner's ``on_outcome(i, outcome, attempts)`` as a variant finishes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..batch import DaskBackend, LocalPool

TaskFn = Callable[[dict], dict]


def crashed(task: dict, error: str, attempts: int) -> dict[str, Any]:
    """The outcome of a variant whose worker died on every attempt."""
    return {
        "key": task.get("key"),
        "status": "crashed",
        "error": " ".join(error.split()),
        "metrics": {},
        "stop_time_s": None,
        "elapsed_s": None,
        "worker": "",
        "twin_version": "",
        "attempts": attempts,
    }


def backend(task_fn: TaskFn, workers: int | None = None, scheduler: str | None = None) -> LocalPool | DaskBackend:
    """The Dask cluster at ``scheduler`` if given, else ``workers`` local processes (default :func:`twin.batch.default_workers`)."""
    if scheduler:
        return DaskBackend(scheduler, task_fn=task_fn, on_crash=crashed, label=_label)
    return LocalPool(task_fn, workers=workers, on_crash=crashed)


def _label(task: dict) -> str:
    return f"variant-{str(task.get('key'))[:12]}"
