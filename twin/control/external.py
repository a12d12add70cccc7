"""An external controller in the loop, lock-step: ``[controller] type = "external"``, over ZeroMQ.

At every control sample the twin sends one request and waits for its reply (docs/controllers-yours.md, "An external
controller"). The twin is a DEALER socket connected to ``address``; the controller binds a REP socket there
(:func:`twin.client.serve`). DEALER rather than REQ: a REQ socket that timed out cannot send again, so it could not
tell the peer to stop, and it cannot skip a late reply; the DEALER sends the empty delimiter frame a REP expects and
matches each reply to its request by the sample index it echoes.

Messages are fixed little-endian structs, naturally aligned (no padding in C)::

    request  <IIQ7d  72 bytes  magic, kind, index, t [s], xs, xd [m], ps_gauge [Pa], sensor xs, xd, ps [V]
    reply    <IIQd   24 bytes  magic, status, index (echoed), volts [V]

``kind``: :data:`SAMPLE`, :data:`HELLO` (before the first sample, its ``t`` the control period [s]) or :data:`STOP`
(after the last one). ``status``: 0 (ok), anything else ends the run with ``controller_error``.

The peer may start after the twin: the hello waits ``timeout`` for it, at the first sample (``t = 0``). No answer
within ``timeout`` raises :class:`~.errors.ControllerTimeout` (event ``controller_timeout``); a reply of the wrong
size, magic or index, a non-zero status, or the peer disconnecting raises :class:`~.errors.ControllerFault`
(``controller_error``). Sockets have LINGER 0: closing never blocks.
"""

from __future__ import annotations

import itertools
import struct
import time
from typing import Any

from .base import Controller
from .errors import ControllerFault, ControllerTimeout

MAGIC = 0x314E5754  # the bytes b"TWN1" on the wire: the protocol and its version
SAMPLE, HELLO, STOP = 0, 1, 2
REQUEST = struct.Struct("<IIQ7d")
REPLY = struct.Struct("<IIQd")
OK, LAW_FAILED, BAD_REQUEST = 0, 1, 2  # reply status: what twin.client.serve answers
DEFAULT_ADDRESS = "tcp://127.0.0.1:5555"
STOP_WAIT_AFTER_FAULT = 0.1  # s: how long the stop message may take after a fault
_MONITORS = itertools.count()


class ExternalController(Controller):
    """The valve voltage from another process, one request and reply per control sample (module docstring).

    ``address``: a ZeroMQ endpoint (``tcp://host:port``, ``ipc://path``); ``timeout`` [s]: the wait for each answer.
    """

    name = "external"

    def __init__(self, rate: float, address: str = DEFAULT_ADDRESS, timeout: float = 2.0) -> None:
        super().__init__(rate)
        self.address = address
        self.timeout = timeout
        self._socket: Any = None
        self._monitor: Any = None
        self._volts = (0.0, 0.0, 0.0)
        self._index = 0
        self._faulted = False

    def reset(self) -> None:
        """Connect (a fresh socket each run); the handshake is at the first sample, so the peer may start later."""
        import zmq

        self.close()
        sock: zmq.Socket = zmq.Context.instance().socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        endpoint = f"inproc://twin-external-monitor-{next(_MONITORS)}"  # unique: pyzmq's default names reuse file descriptors
        sock.monitor(endpoint, zmq.EVENT_DISCONNECTED)
        self._monitor = zmq.Context.instance().socket(zmq.PAIR)
        self._monitor.setsockopt(zmq.LINGER, 0)
        self._monitor.connect(endpoint)
        sock.connect(self.address)
        self._socket = sock
        self._index = 0
        self._faulted = False

    def sensor_volts(self, xs: float, xd: float, ps: float) -> None:
        """The transducers' outputs [V] of the coming sample (the simulator calls it before :meth:`update`)."""
        self._volts = (xs, xd, ps)

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        if self._socket is None:
            raise ControllerFault(f"the external controller at {self.address} was not connected (reset not called)")
        try:
            if self._index == 0:
                self._send(HELLO, 0, 1.0 / self.rate, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                self._receive(0, "the hello")
            self._send(SAMPLE, self._index, t, xs, xd, ps_gauge, *self._volts)
            volts = self._receive(self._index, f"sample {self._index}")
        except ControllerFault:
            self._faulted = True
            raise
        self._index += 1
        return volts

    def close(self) -> None:
        """Tell the peer the run is over (:data:`STOP`, waiting for its answer at most ``timeout``) and close the socket."""
        if self._socket is None:
            return
        try:
            if self._index > 0 or self._faulted:
                self._send(STOP, self._index, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                self._receive(self._index, "the stop", min(self.timeout, STOP_WAIT_AFTER_FAULT) if self._faulted else self.timeout)
        except ControllerFault:
            pass  # the run is over; a peer that does not acknowledge the stop changes nothing
        finally:
            self._socket.disable_monitor()
            self._socket.close()
            self._monitor.close()
            self._socket = self._monitor = None

    def _send(self, kind: int, index: int, *values: float) -> None:
        self._socket.send_multipart((b"", REQUEST.pack(MAGIC, kind, index, *values)), copy=False)

    def _receive(self, index: int, what: str, timeout: float | None = None) -> float:
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        wait = self.timeout if timeout is None else timeout
        deadline = time.monotonic() + wait
        poller = zmq.Poller()
        poller.register(self._socket, zmq.POLLIN)
        poller.register(self._monitor, zmq.POLLIN)
        while True:
            left = deadline - time.monotonic()
            ready = dict(poller.poll(max(0, int(left * 1000)))) if left > 0 else {}
            if not ready:
                raise ControllerTimeout(f"no answer from the external controller at {self.address} (controller.address) to {what} within {wait:g} s")
            if self._monitor in ready:
                if recv_monitor_message(self._monitor)["event"] == zmq.EVENT_DISCONNECTED:
                    raise ControllerFault(f"the external controller at {self.address} disconnected before answering {what}")
            if self._socket in ready:
                frames = self._socket.recv_multipart()
                payload = frames[-1]
                if len(frames) != 2 or frames[0] or len(payload) != REPLY.size:
                    sizes = "+".join(str(len(f)) for f in frames)
                    raise ControllerFault(
                        f"the external controller at {self.address} answered {what} with {sizes} bytes, expected a {REPLY.size}-byte reply"
                    )
                magic, status, echoed, volts = REPLY.unpack(payload)
                if magic != MAGIC:
                    raise ControllerFault(
                        f"the external controller at {self.address} answered {what} with magic {magic:#010x}, expected {MAGIC:#010x}"
                    )
                if echoed < index:
                    continue  # a late answer to an earlier request
                if echoed != index:
                    raise ControllerFault(f"the external controller at {self.address} answered {what} with sample index {echoed}")
                if status != OK:
                    raise ControllerFault(f"the external controller at {self.address} answered {what} with status {status}")
                return volts
