"""``module:qualname`` references to top-level functions: how a task function reaches a fresh worker process."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any


def function_ref(fn: Callable) -> str:
    """``module:qualname`` of an importable top-level function."""
    module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "")
    if not module or module == "__main__" or "<" in name:
        raise ValueError(f"task function {fn!r} must be a top-level function of an importable module")
    return f"{module}:{name}"


def resolve(ref: str) -> Callable:
    """The function a :func:`function_ref` names (imports its module)."""
    module, _, name = ref.partition(":")
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj
