"""twin.batch: one default worker count, map_items in order on the local worker pool, a raising or dying item a Failed entry."""

from __future__ import annotations

import math
import os
import signal

import pytest

from twin import batch


# --------------------------------------------------------------------------- item functions (top-level: the workers import them)
def square_root(x: float) -> float:
    return math.sqrt(x)


def worker_pid(item: int) -> int:
    return os.getpid()


def die_on_negative(x: float) -> float:
    if x < 0:
        os.kill(os.getpid(), signal.SIGKILL)
    return x


def test_default_workers_is_twin_workers_else_the_cpu_affinity(monkeypatch):
    monkeypatch.setenv("TWIN_WORKERS", "3")
    assert batch.default_workers() == 3
    monkeypatch.delenv("TWIN_WORKERS")
    expected = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert batch.default_workers() == expected


def test_map_items_keeps_the_order_and_a_raising_item_is_failed_in_its_place():
    for workers in (1, 2):
        out = batch.map_items(square_root, [4.0, -1.0, 9.0, 16.0, 25.0], workers=workers, progress=False)
        assert out[0] == 2.0 and out[2:] == [3.0, 4.0, 5.0]
        assert isinstance(out[1], batch.Failed) and out[1].item == -1.0 and out[1].error == "ValueError: math domain error"
    assert batch.map_items(square_root, [], workers=2) == []


def test_map_items_reuses_its_workers_and_they_are_fresh_interpreters():
    first = set(batch.map_items(worker_pid, range(4), workers=2, progress=False))
    again = set(batch.map_items(worker_pid, range(4), workers=2, progress=False))
    assert os.getpid() not in first
    assert again <= first


def test_a_dying_item_is_failed_and_the_others_finish():
    out = batch.map_items(die_on_negative, [1.0, -1.0, 2.0], workers=2, progress=False)
    assert out[0] == 1.0 and out[2] == 2.0
    assert isinstance(out[1], batch.Failed) and "SIGKILL" in out[1].error and "2 attempts" in out[1].error


def test_map_items_wants_an_importable_function():
    with pytest.raises(ValueError, match="top-level function"):
        batch.map_items(lambda x: x, [1], workers=1)
