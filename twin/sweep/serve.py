"""A local sweep worker: ``python -m twin.sweep.serve MODULE:FUNCTION``.

Reads ``(index, task)`` frames from stdin, runs ``FUNCTION(task)`` on each and
writes ``(index, outcome)`` frames to stdout, until stdin closes or a ``None``
frame arrives (frames: :mod:`.frames`). The worker says :data:`READY` once its imports are done; anything the simulation
prints goes to stderr, so it cannot corrupt the frames. Ctrl-C is ignored:
the sweep that started the worker handles it.
"""

from __future__ import annotations

import importlib
import os
import signal
import sys

from .frames import READY, receive, send


def _resolve(ref: str):
    module, _, name = ref.partition(":")
    obj = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    inp = sys.stdin.buffer
    out = os.fdopen(os.dup(sys.stdout.fileno()), "wb")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())  # stray output (Python or C) goes to stderr
    sys.stdout = sys.stderr
    fn = _resolve(argv[0] if argv else "twin.sweep.worker:run_variant")
    import twin.sim  # noqa: F401  - pay the import before the first variant
    from twin.stepping import warm_up

    warm_up()  # and the compiled loop's load

    send(out, READY)
    while True:
        try:
            message = receive(inp)
        except EOFError:
            return 0
        if message is None:
            return 0
        i, task = message
        send(out, (i, fn(task)))


if __name__ == "__main__":
    sys.exit(main())
