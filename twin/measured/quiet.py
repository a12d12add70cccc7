"""Keep a reader library's console output in: its log messages captured (so a reader can judge them: a
truncated TDMS file is only a warning to npTDMS), and the errors of its objects' destructors after a failed
open (asammdf) silenced, so that bad input ends in one line, never a traceback."""

from __future__ import annotations

import gc
import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager


class _Keep(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextmanager
def library_output(package: str) -> Iterator[list[str]]:
    """Within the block, the warnings ``package``'s loggers emit are collected in the list given, not shown."""
    keep = _Keep()
    saved = []
    for name in [package, *(n for n in list(logging.Logger.manager.loggerDict) if n.startswith(package + "."))]:
        log = logging.getLogger(name)
        saved.append((log, log.handlers[:], log.propagate))
        log.handlers, log.propagate = [keep], False
    hook = sys.unraisablehook
    sys.unraisablehook = lambda _: None
    try:
        yield keep.messages
    finally:
        gc.collect()  # a half-built object's destructor runs now, under the silent hook
        sys.unraisablehook = hook
        for log, handlers, propagate in saved:
            log.handlers, log.propagate = handlers, propagate
