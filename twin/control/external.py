"""An external controller in the loop: ``[controller] type = "external"``, over ZeroMQ, lock-step or in real time.

At every control sample the twin sends one request and waits for its reply (docs/controllers-yours.md, "An external
controller"); in real time (``realtime = true``, ``twin run --realtime``) it paces the samples to the wall clock and
waits for each reply only until the next sample is due (:meth:`ExternalController.update`, "Real time"). The twin is a DEALER socket connected to ``address``; the controller binds a REP socket there
(:func:`twin.client.serve`). DEALER rather than REQ: a REQ socket that timed out cannot send again, so it could not
tell the peer to stop, and it cannot skip a late reply; the DEALER sends the empty delimiter frame a REP expects and
matches each reply to its request by the sample index it echoes.

Messages are fixed little-endian structs, naturally aligned (no padding in C; :mod:`twin.wire`)::

    request  <IIQ7d  72 bytes  magic, kind, index, t [s], xs, xd [m], ps_gauge [Pa], sensor xs, xd, ps [V]
    reply    <IIQd   24 bytes  magic, status, index (echoed), volts [V]

``kind``: :data:`SAMPLE`, :data:`HELLO` (before the first sample, its ``t`` the control period [s]) or :data:`STOP`
(after the last one). ``status``: 0 (ok), anything else ends the run with ``controller_error``.

The peer may start after the twin: the hello waits ``timeout`` for it, at the first sample (``t = 0``). No answer
within ``timeout`` raises :class:`~.errors.ControllerTimeout` (event ``controller_timeout``); a reply of the wrong
size, magic or index, a non-zero status, or the peer disconnecting raises :class:`~.errors.ControllerFault`
(``controller_error``). Sockets have LINGER 0: closing never blocks.

The round trip of every answer applied (request sent to reply received) and, in real time, the deadline misses and
how late each request left (:meth:`ExternalController.timing`) become metrics of the run (:data:`twin.scenario.metric_names.TIMING_METRICS`).
"""

from __future__ import annotations

import itertools
import math
import select
import time
from array import array
from typing import Any

from ..util.realtime_priority import DEFAULT_PRIORITY, Raised
from ..wire import (
    BAD_REQUEST,
    DEFAULT_ADDRESS,
    HELLO,
    LAW_FAILED,
    MAGIC,
    MAGIC_2,
    OK,
    REPLY,
    REQUEST,
    SAMPLE,
    STOP,
    hello_2,
    reply_2,
    request_2,
    zmq_context,
)
from .base import Controller
from .errors import ControllerFault, ControllerTimeout
from .rig_controller import Readings, RigController, RigView

__all__ = ["ExternalController", "BAD_REQUEST", "DEFAULT_ADDRESS", "HELLO", "LAW_FAILED", "MAGIC", "OK", "REPLY", "REQUEST", "SAMPLE", "STOP"]

STOP_WAIT_AFTER_FAULT = 0.1  # s: how long the stop message may take after a fault
_MONITORS = itertools.count()


class ExternalController(Controller):
    """The valve voltage from another process, one request and reply per control sample (module docstring).

    ``address``: a ZeroMQ endpoint (``tcp://host:port``, ``ipc://path``); ``timeout`` [s]: the wait for each answer
    (in real time: the longest time without any answer); ``realtime``: pace the samples to the wall clock.

    **Real time.** The hello is answered lock-step (waiting ``timeout`` for the peer), and its answer starts the
    clock: sample ``k`` is due at ``t0 + k / rate`` (wall clock). The request leaves when it is due (the twin sleeps
    until then; if it is behind, at once) and its answer is awaited until the next sample is due, ``t0 + (k + 1) / rate``.
    An answer that misses that deadline is a deadline miss: the sample gets the voltage applied before (zero-order
    hold; 0 V before the first answer), and the late answer, recognised by its echoed index when it arrives, is
    discarded. No answer at all for ``timeout`` ends the run with ``controller_timeout``; a bad answer, late or not,
    with ``controller_error``. The thread that paces the samples asks for ``SCHED_FIFO`` at ``realtime_priority``
    from :meth:`reset` to :meth:`close` (:mod:`twin.util.realtime_priority`; 0: normal scheduling); refused, the run goes
    on at normal priority and ``realtime_priority`` in its metrics is 0.
    """

    name = "external"

    def __init__(
        self,
        rate: float,
        address: str = DEFAULT_ADDRESS,
        timeout: float = 2.0,
        realtime: bool = False,
        realtime_priority: int = DEFAULT_PRIORITY,
        channels: tuple[tuple[str, ...], tuple[str, ...]] | None = None,
    ) -> None:
        super().__init__(rate)
        self.channels = channels  # None: wire format 1 (one spring, one valve); (inputs, outputs): format 2 by name
        if channels is None:
            self._request, self._reply, self._magic, n_values = REQUEST, REPLY, MAGIC, 6
        else:
            self._request, self._reply, self._magic, n_values = request_2(len(channels[0])), reply_2(len(channels[1])), MAGIC_2, 2 * len(channels[0])
        self._zeros = (0.0,) * n_values
        self.address = address
        self.timeout = timeout
        self.realtime = realtime
        self.realtime_priority = realtime_priority
        self.priority: Raised | None = None  # real time: the pacing thread's scheduling while the run goes (reset to close)
        self._context: Any = None
        self._own_context = False  # a context of this controller's (real-time priority), terminated at close
        self._socket: Any = None
        self._monitor: Any = None
        self._fds: list[int] = []  # the sockets' notification descriptors (:meth:`_wait`)
        self._volts = (0.0, 0.0, 0.0)
        self._index = 0
        self._faulted = False
        self._t0 = 0.0  # wall clock [s, perf_counter] at which sample 0 is due (real time)
        self._heard = 0.0  # wall clock of the last answer received, applied or not
        self._held: tuple[float, ...] = (0.0,) * (1 if channels is None else len(channels[1]))  # the commands applied last
        self.latencies = array("d")  # round trip [s] of every answer applied, by sample
        self.lateness = array("d")  # real time: how late each request left after its due time [s]
        self.misses = 0  # real time: samples whose answer missed its deadline

    def reset(self) -> None:
        """Connect (a fresh socket each run); the handshake is at the first sample, so the peer may start later."""
        import zmq

        self.close()
        if self.realtime:
            self.priority = Raised(self.realtime_priority)
        context, self._own_context = zmq_context(self.priority.granted if self.priority is not None else 0)
        self._context = context
        sock: zmq.Socket = context.socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        endpoint = f"inproc://twin-external-monitor-{next(_MONITORS)}"  # unique: pyzmq's default names reuse file descriptors
        sock.monitor(endpoint, zmq.EVENT_DISCONNECTED)
        self._monitor = context.socket(zmq.PAIR)
        self._monitor.setsockopt(zmq.LINGER, 0)
        self._monitor.connect(endpoint)
        sock.connect(self.address)
        self._socket = sock
        self._fds = [int(s.getsockopt(zmq.FD)) for s in (sock, self._monitor)]
        self._index = 0
        self._faulted = False
        self._held = (0.0,) * len(self._held)
        self.latencies, self.lateness, self.misses = array("d"), array("d"), 0

    def sensor_volts(self, xs: float, xd: float, ps: float) -> None:
        """The transducers' outputs [V] of the coming sample (the simulator calls it before :meth:`update`)."""
        self._volts = (xs, xd, ps)

    def update(self, t: float, xs: float, xd: float, ps_gauge: float) -> float:
        return self.exchange(t, (xs, xd, ps_gauge, *self._volts))[0]

    def exchange(self, t: float, values: tuple[float, ...]) -> tuple[float, ...]:
        """One sample: ``values`` (the request's after ``t``) out, the commands of its answer back (in real time, the
        last ones applied when the answer misses its deadline). The hello goes first, at sample 0."""
        if self._socket is None:
            raise ControllerFault(f"the external controller at {self.address} was not connected (reset not called)")
        index = self._index
        what = f"sample {index}"
        try:
            if index == 0:
                if self.channels is None:
                    self._send(HELLO, 0, 1.0 / self.rate, *self._zeros)
                else:
                    self._socket.send_multipart((b"", hello_2(1.0 / self.rate, *self.channels)), copy=False)
                self._receive(0, "the hello", time.perf_counter() + self.timeout, self.timeout)
                self._t0 = self._heard
            if self.realtime:
                due = self._t0 + index * self.dt
                sent = time.perf_counter()
                if sent < due:
                    time.sleep(due - sent)
                    sent = time.perf_counter()
                self.lateness.append(sent - due)
                self._send(SAMPLE, index, t, *values)
                answer = self._receive(index, what, self._heard + self.timeout, self.timeout, due + self.dt)
            else:
                sent = time.perf_counter()
                self._send(SAMPLE, index, t, *values)
                answer = self._receive(index, what, sent + self.timeout, self.timeout)
        except ControllerFault:
            self._faulted = True
            raise
        self._index = index + 1
        if answer is None:  # missed its deadline: hold
            self.misses += 1
            return self._held
        self.latencies.append(self._heard - sent)
        self._held = answer
        return answer

    def timing(self) -> dict[str, float]:
        """The run's timing metrics (:data:`twin.scenario.metric_names.TIMING_METRICS`): round trip p50/p99 [s] of the answers
        applied (NaN without any); in real time also ``deadline_misses``, ``max_lateness_s`` (the most a request
        left after its due time; NaN without any) and ``realtime_priority`` (the SCHED_FIFO priority granted, 0: none)."""
        out = {"latency_p50_s": math.nan, "latency_p99_s": math.nan}
        if self.latencies:
            import numpy as np

            p50, p99 = np.percentile(np.frombuffer(self.latencies), (50, 99))
            out.update(latency_p50_s=float(p50), latency_p99_s=float(p99))
        if self.realtime:
            out.update(deadline_misses=self.misses, max_lateness_s=max(self.lateness) if self.lateness else math.nan)
            out.update(realtime_priority=self.priority.granted if self.priority is not None else 0)
        return out

    def close(self) -> None:
        """Tell the peer the run is over (:data:`STOP`, waiting for its answer at most ``timeout``), close the socket and
        give up real-time priority."""
        if self._socket is None:
            return
        try:
            if self._index > 0 or self._faulted:
                self._send(STOP, self._index, 0.0, *self._zeros)
                wait = min(self.timeout, STOP_WAIT_AFTER_FAULT) if self._faulted else self.timeout
                self._receive(self._index, "the stop", time.perf_counter() + wait, wait)
        except ControllerFault:
            pass  # the run is over; a peer that does not acknowledge the stop changes nothing
        finally:
            self._socket.disable_monitor()
            self._socket.close()
            self._monitor.close()
            if self._own_context:
                self._context.term()
            self._socket = self._monitor = self._context = None
            if self.priority is not None:
                self.priority.restore()

    def _send(self, kind: int, index: int, *values: float) -> None:
        self._socket.send_multipart((b"", self._request.pack(self._magic, kind, index, *values)), copy=False)

    def _receive(self, index: int, what: str, give_up: float, wait: float, deadline: float = math.inf) -> tuple[float, ...] | None:
        """The commands the answer to request ``index`` carries, or None when it arrives after ``deadline`` or not at all
        by then (wall clock, perf_counter [s]).

        Answers to earlier requests are discarded. Nothing received at all until ``give_up``: ControllerTimeout
        (``wait`` [s] is the time it stands for, in the message); a bad answer or the peer gone: ControllerFault.
        """
        import zmq
        from zmq.utils.monitor import recv_monitor_message

        while True:
            until = min(deadline, give_up)
            if not self._wait(until):
                if until == give_up:
                    raise ControllerTimeout(
                        f"no answer from the external controller at {self.address} (controller.address) to {what} within {wait:g} s"
                    )
                return None
            if self._monitor.getsockopt(zmq.EVENTS) & zmq.POLLIN:
                if recv_monitor_message(self._monitor)["event"] == zmq.EVENT_DISCONNECTED:
                    raise ControllerFault(f"the external controller at {self.address} disconnected before answering {what}")
            if self._socket.getsockopt(zmq.EVENTS) & zmq.POLLIN:
                frames = self._socket.recv_multipart()
                self._heard = time.perf_counter()
                payload = frames[-1]
                if len(frames) != 2 or frames[0] or len(payload) != self._reply.size:
                    sizes = "+".join(str(len(f)) for f in frames)
                    older = (
                        " (a wire-format-1 peer: it serves one spring and one valve)"
                        if self.channels is not None and len(payload) == REPLY.size
                        else ""
                    )
                    raise ControllerFault(
                        f"the external controller at {self.address} answered {what} with {sizes} bytes, expected a {self._reply.size}-byte reply{older}"
                    )
                magic, status, echoed, *commands = self._reply.unpack(payload)
                if magic != self._magic:
                    raise ControllerFault(
                        f"the external controller at {self.address} answered {what} with magic {magic:#010x}, expected {self._magic:#010x}"
                    )
                if status != OK:
                    late = f" (late, to sample {echoed})" if echoed < index else ""
                    raise ControllerFault(f"the external controller at {self.address} answered {what} with status {status}{late}")
                if echoed < index:
                    continue  # a late answer to an earlier request: discarded
                if echoed != index:
                    raise ControllerFault(f"the external controller at {self.address} answered {what} with sample index {echoed}")
                return tuple(commands) if self._heard <= deadline else None

    def _wait(self, until: float) -> bool:
        """Whether the socket or its monitor has something to read before ``until`` (perf_counter [s]).

        ``select`` on the sockets' notification descriptors rather than ``zmq_poll``: its timeout has microseconds,
        not milliseconds, so a real-time deadline is kept to the scheduler's precision. The descriptors only say that
        the sockets' state may have changed; their ``EVENTS`` say whether there is a message.
        """
        import zmq

        sockets = (self._socket, self._monitor)
        while True:
            if any(sock.getsockopt(zmq.EVENTS) & zmq.POLLIN for sock in sockets):
                return True
            left = until - time.perf_counter()
            if left <= 0:
                return False
            select.select(self._fds, [], [], left)


class ExternalRigController(RigController):
    """An external controller of a described rig's many actuators, wire format 2 (:mod:`twin.wire`): the hello names
    the transducers it gets (``inputs``, default every one of the rig's) and the actuators it answers for
    (``commands``, default every one), then every sample is one fixed-size request and reply, lock-step or in real
    time as for :class:`ExternalController` (whose connection, timeouts and timing it uses)."""

    name = "external"

    def __init__(
        self,
        rate: float,
        address: str = DEFAULT_ADDRESS,
        timeout: float = 2.0,
        realtime: bool = False,
        realtime_priority: int = DEFAULT_PRIORITY,
        inputs: tuple[str, ...] = (),
        commands: tuple[str, ...] = (),
    ) -> None:
        super().__init__(rate)
        self.wanted = (tuple(inputs), tuple(commands))
        self.settings = (address, timeout, realtime, realtime_priority)
        self.link: ExternalController | None = None
        self._volts: tuple[float, ...] = ()

    def bind(self, rig: RigView) -> None:
        self.inputs = self.wanted[0] or rig.transducers
        self.commands = self.wanted[1] or rig.actuators
        self.link = ExternalController(self.rate, *self.settings, channels=(self.inputs, self.commands))
        self._volts = (0.0,) * len(self.inputs)

    def reset(self) -> None:
        assert self.link is not None, "bind before reset"
        self.link.reset()

    def sensor_volts(self, volts) -> None:
        """The transducers' outputs [V] of the coming sample, in the order of :attr:`inputs` (the run calls it before :meth:`update`)."""
        self._volts = tuple(volts)

    def update(self, t: float, readings: Readings) -> tuple[float, ...]:
        assert self.link is not None, "bind before update"
        return self.link.exchange(t, (*readings.array.tolist(), *self._volts))

    def timing(self) -> dict[str, float]:
        return self.link.timing() if self.link is not None else {}

    def close(self) -> None:
        if self.link is not None:
            self.link.close()
