"""Frames between a local pool and its workers: an 8-byte little-endian length and a pickle."""

from __future__ import annotations

import pickle
import struct
from typing import IO, Any

READY = "twin-batch-worker-ready"  # a worker's first frame, once its imports are done
DEAD = object()  # never sent: what a pool's reader reports when a worker is gone
_HEADER = struct.Struct("<Q")


def send(stream: IO[bytes], message: Any) -> None:
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(_HEADER.pack(len(data)) + data)
    stream.flush()


def receive(stream: IO[bytes]) -> Any:
    header = stream.read(_HEADER.size)
    if len(header) < _HEADER.size:
        raise EOFError("worker pipe closed")
    (n,) = _HEADER.unpack(header)
    data = stream.read(n)
    if len(data) < n:
        raise EOFError("worker pipe closed mid-frame")
    return pickle.loads(data)
