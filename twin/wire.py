"""The external controller's wire format (docs/controllers-yours.md, "The wire format"): one place for both ends.

The twin (:mod:`twin.control.external`) and the client (:mod:`twin.client`) import it; it needs only the standard
library, so a controller process that imports :mod:`twin.client` loads neither pydantic nor numpy.

Fixed little-endian structs, naturally aligned (no padding in C). Version 1, one spring and one valve::

    request  <IIQ7d  72 bytes  magic, kind, index, t [s], xs, xd [m], ps_gauge [Pa], sensor xs, xd, ps [V]
    reply    <IIQd   24 bytes  magic, status, index (echoed), volts [V]

Version 2 (magic b"TWN2"), a described rig's N transducers and M actuators: a hello that names them, then frames
of a size fixed by the hello::

    hello    <IIQdII + names   magic, HELLO, 0, control period [s], N, M, then N + M names (UTF-8, NUL-terminated)
    request  <IIQd{2N}d        magic, kind, index, t [s], N readings (SI), N transducer outputs [V]
    reply    <IIQ{M}d          magic, status, index (echoed), M commands (V for a valve, m for a piston)
"""

from __future__ import annotations

import os
import struct
from typing import Any

MAGIC = 0x314E5754  # the bytes b"TWN1" on the wire: the protocol and its version
SAMPLE, HELLO, STOP = 0, 1, 2  # request kind
REQUEST = struct.Struct("<IIQ7d")
REPLY = struct.Struct("<IIQd")

MAGIC_2 = 0x324E5754  # b"TWN2": version 2, many channels (a described rig's transducers and actuators)
HELLO_2 = struct.Struct("<IIQdII")  # magic, HELLO, 0, control period [s], inputs, outputs; then the names (:func:`hello_2`)


def request_2(inputs: int) -> struct.Struct:
    """Version 2's sample (and stop) request for ``inputs`` transducers: magic, kind, index, t [s], each reading in SI
    (m; Pa gauge) in the hello's order, then each transducer's output [V]: ``24 + 16 inputs`` bytes."""
    return struct.Struct(f"<IIQd{2 * inputs}d")


def reply_2(outputs: int) -> struct.Struct:
    """Version 2's reply for ``outputs`` actuators: magic, status, index (echoed), one command each in the hello's order
    (volts for a valve, metres for a piston): ``16 + 8 outputs`` bytes (the hello's answer carries zeros)."""
    return struct.Struct(f"<IIQ{outputs}d")


def hello_2(period: float, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> bytes:
    """Version 2's hello: :data:`HELLO_2` then the input names and the output names, each UTF-8 and NUL-terminated."""
    names = b"".join(name.encode() + b"\0" for name in (*inputs, *outputs))
    return HELLO_2.pack(MAGIC_2, HELLO, 0, period, len(inputs), len(outputs)) + names


def read_hello_2(message: bytes) -> tuple[float, tuple[str, ...], tuple[str, ...]]:
    """``(period, inputs, outputs)`` of a version-2 hello; ValueError for one that is not well formed."""
    magic, kind, _, period, n_in, n_out = HELLO_2.unpack_from(message)
    names = message[HELLO_2.size :].split(b"\0")
    if magic != MAGIC_2 or kind != HELLO or len(names) != n_in + n_out + 1 or names[-1] != b"":
        raise ValueError("not a version-2 hello")
    decoded = tuple(n.decode() for n in names[:-1])
    return period, decoded[:n_in], decoded[n_in:]


OK, LAW_FAILED, BAD_REQUEST = 0, 1, 2  # reply status: what twin.client.serve answers
DEFAULT_ADDRESS = "tcp://127.0.0.1:5555"


def zmq_context(priority: int) -> tuple[Any, bool]:
    """A ZeroMQ context for one end of the loop and whether it is the caller's to terminate.

    ``priority`` 0: the process's shared context. Above 0 (a SCHED_FIFO priority the calling thread was granted,
    :class:`twin.util.realtime_priority.Raised`): a context of its own whose I/O thread runs at that priority too, since
    every message passes through it. Only ask with a granted priority: libzmq aborts the process when its thread
    cannot take the priority it was given.
    """
    import zmq

    if priority <= 0:
        return zmq.Context.instance(), False
    context = zmq.Context()
    context.set(zmq.THREAD_SCHED_POLICY, os.SCHED_FIFO)
    context.set(zmq.THREAD_PRIORITY, priority)
    return context, True
