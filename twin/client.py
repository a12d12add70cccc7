"""Your Python function as an external controller: the other end of ``[controller] type = "external"``.

::

    from twin.client import serve

    def law(t, xs, xd, ps_gauge):  # SI readings in, valve volts out
        return 6.5

    serve(law)  # binds tcp://127.0.0.1:5555; returns at the twin's stop message, or on Ctrl-C

A :class:`~twin.control.Controller` instance works too (``serve(Skyhook(...))``): its :meth:`reset` runs at each run's
hello, its :meth:`update` at every sample. The wire format is in :mod:`twin.control.external`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from .control.base import Controller
from .control.external import BAD_REQUEST, DEFAULT_ADDRESS, HELLO, LAW_FAILED, MAGIC, OK, REPLY, REQUEST, STOP

POLL_MS = 100  # a blocking wait this long at most, so Ctrl-C is seen


def serve(fn: Callable[[float, float, float, float], float] | Controller, address: str = DEFAULT_ADDRESS, runs: int = 1) -> int:
    """Answer the twin's requests at ``address`` (a REP socket bound there) with ``fn(t, xs, xd, ps_gauge)`` [V].

    Parameters
    ----------
    fn : callable or Controller
        The law: the readings ``xs``, ``xd`` [m] and ``ps_gauge`` [Pa] at time ``t`` [s] -> valve voltage [V].
        A law that raises or returns no finite number answers status 1: the twin's run ends with ``controller_error``.
    address : str
        ZeroMQ endpoint to bind (``tcp://127.0.0.1:5555``: loopback).
    runs : int
        Return after this many runs' stop messages (0: serve until Ctrl-C, which raises KeyboardInterrupt).

    Returns
    -------
    int
        The number of samples answered.
    """
    import zmq

    law = fn.update if isinstance(fn, Controller) else fn
    sock: zmq.Socket = zmq.Context.instance().socket(zmq.REP)
    sock.setsockopt(zmq.LINGER, 0)
    answered = stops = 0
    try:
        sock.bind(address)
        while True:
            if not sock.poll(POLL_MS):
                continue
            message = sock.recv()
            if len(message) != REQUEST.size:
                sock.send(REPLY.pack(MAGIC, BAD_REQUEST, 0, math.nan))
                continue
            magic, kind, index, t, xs, xd, ps_gauge, *_volts = REQUEST.unpack(message)
            status, volts = (OK, 0.0) if magic == MAGIC else (BAD_REQUEST, math.nan)
            if status == OK and kind == HELLO and isinstance(fn, Controller):
                fn.reset()
            elif status == OK and kind not in (HELLO, STOP):
                try:
                    volts = float(law(t, xs, xd, ps_gauge))
                    status = OK if math.isfinite(volts) else LAW_FAILED
                except Exception:  # noqa: BLE001 - the twin ends its run with controller_error; this end keeps serving
                    status = LAW_FAILED
                answered += 1
            sock.send(REPLY.pack(MAGIC, status, index, volts))
            if kind == STOP and magic == MAGIC:
                stops += 1
                if stops == runs:
                    return answered
    finally:
        sock.close()
