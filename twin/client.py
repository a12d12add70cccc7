"""Your Python function as an external controller: the other end of ``[controller] type = "external"``.

::

    from twin.client import serve

    def law(t, xs, xd, ps_gauge):  # SI readings in, valve volts out
        return 6.5

    serve(law)  # binds tcp://127.0.0.1:5555; returns at the twin's stop message, or on Ctrl-C

A :class:`~twin.control.Controller` instance works too (``serve(Skyhook(...))``): its :meth:`reset` runs at each run's
hello, its :meth:`update` at every sample. The wire format is in :mod:`twin.wire`.

A described network rig's run speaks wire format 2 (the hello names its transducers and actuators): the same
``serve`` answers it with ``law(t, readings) -> commands`` (``readings`` a dict by transducer name, SI; the commands
a list in the hello's actuator order or a dict by name), or with a :class:`~twin.control.RigController` instance.

From the command line, without writing the loop (one-line errors, exit 2 on bad input)::

    python -m twin.client fixed:6.5                                  # a built-in demo law: closed, fixed:VOLTS, skyhook
    python -m twin.client my_law.py:law --address tcp://127.0.0.1:5556   # a function, or a Controller class built at --rate
    python -m twin.client my_package.laws:MyLaw --rate "1 kHz" --runs 0  # serve run after run until Ctrl-C
    python -m twin.client fixed:6.5 --realtime-priority 40              # answer a real-time run at SCHED_FIFO priority 40

Importing this module loads only the standard library and pyzmq (when serving): no pydantic, no numpy.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .util.realtime_priority import HIGHEST, Raised
from .wire import (
    BAD_REQUEST,
    DEFAULT_ADDRESS,
    HELLO,
    LAW_FAILED,
    MAGIC,
    MAGIC_2,
    OK,
    REPLY,
    REQUEST,
    STOP,
    read_hello_2,
    reply_2,
    request_2,
    zmq_context,
)

if TYPE_CHECKING:
    from .control.base import Controller

POLL_MS = 100  # a blocking wait this long at most, so Ctrl-C is seen
DEMOS = {
    "closed": "valve shut, 0 V",
    "fixed:VOLTS": "the valve held at VOLTS (0-10 V)",
    "skyhook": "the built-in continuous skyhook (c_sky 1500 N*s/m) at --rate",
}


def serve(
    fn: Callable[[float, float, float, float], float] | Controller, address: str = DEFAULT_ADDRESS, runs: int = 1, realtime_priority: int = 0
) -> int:
    """Answer the twin's requests at ``address`` (a REP socket bound there) with ``fn(t, xs, xd, ps_gauge)`` [V].

    Parameters
    ----------
    fn : callable or Controller
        The law: the readings ``xs``, ``xd`` [m] and ``ps_gauge`` [Pa] at time ``t`` [s] -> valve voltage [V]; or an
        object with that ``update`` method (a Controller), whose ``reset()`` runs at each hello.
        A law that raises or returns no finite number answers status 1: the twin's run ends with ``controller_error``.
    address : str
        ZeroMQ endpoint to bind (``tcp://127.0.0.1:5555``: loopback).
    runs : int
        Return after this many runs' stop messages (0: serve until Ctrl-C, which raises KeyboardInterrupt).
    realtime_priority : int
        SCHED_FIFO priority (1-99) for the serving thread while it serves (:mod:`twin.util.realtime_priority`; Linux, needs
        root, CAP_SYS_NICE or an rtprio limit); refused, a one-line note on stderr and normal priority. 0: normal.

    Returns
    -------
    int
        The number of samples answered.
    """
    import zmq

    stateful = not callable(fn)  # a Controller (or any object with update and reset)
    law = fn if callable(fn) else fn.update
    many = _ManyChannels(fn)
    priority = Raised(realtime_priority)
    if priority.refused:
        print(f"twin.client: note: {priority.refused}; serving at normal priority", file=sys.stderr, flush=True)
    context, own = zmq_context(priority.granted)
    sock: zmq.Socket = context.socket(zmq.REP)
    sock.setsockopt(zmq.LINGER, 0)
    answered = stops = 0
    try:
        sock.bind(address)
        while True:
            if not sock.poll(POLL_MS):
                continue
            message = sock.recv()
            if message[:4] == MAGIC_2.to_bytes(4, "little"):  # wire format 2: a described rig's channels by name
                kind, reply = many.answer(message)
                answered += kind not in (HELLO, STOP)
                sock.send(reply)
                if kind == STOP:
                    stops += 1
                    if stops == runs:
                        return answered
                continue
            if len(message) != REQUEST.size:
                sock.send(REPLY.pack(MAGIC, BAD_REQUEST, 0, math.nan))
                continue
            magic, kind, index, t, xs, xd, ps_gauge, *_volts = REQUEST.unpack(message)
            status, volts = (OK, 0.0) if magic == MAGIC else (BAD_REQUEST, math.nan)
            if status == OK and kind == HELLO and stateful:
                fn.reset()  # type: ignore[union-attr]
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
        if own:
            context.term()
        priority.restore()


class _ManyChannels:
    """Wire format 2 (:mod:`twin.wire`) at the serving end: the hello's names, then one reply per request.

    The law is ``fn(t, readings) -> commands``: ``readings`` a dict of the hello's input names to their SI values
    (``readings["volts"]`` is not there: the transducers' outputs go to ``fn.sensor_volts(dict)`` if it has one),
    ``commands`` a sequence in the hello's output order or a dict by name; or a
    :class:`~twin.control.RigController` (its ``reset`` at each hello, its ``update`` with
    :class:`~twin.control.rig_controller.Readings` of its ``inputs``, its ``commands`` by name). A hello whose names
    lack what the law reads or answers for is answered ``BAD_REQUEST`` (the twin's run ends with ``controller_error``)."""

    def __init__(self, fn: Any) -> None:
        self.fn = fn
        self.rig_law = hasattr(fn, "update") and hasattr(fn, "commands") and hasattr(fn, "inputs")
        self.inputs: tuple[str, ...] = ()
        self.outputs: tuple[str, ...] = ()
        self.request = request_2(0)
        self.reply = reply_2(0)
        self.ready = False

    def answer(self, message: bytes) -> tuple[int, bytes]:
        """``(kind, reply)`` of one version-2 message."""
        kind = int.from_bytes(message[4:8], "little")
        if kind == HELLO:
            return kind, self._hello(message)
        index = int.from_bytes(message[8:16], "little") if len(message) >= 16 else 0
        if not self.ready or len(message) != self.request.size:
            return kind, self.reply.pack(MAGIC_2, BAD_REQUEST, index, *([math.nan] * len(self.outputs)))
        if kind == STOP:
            return kind, self.reply.pack(MAGIC_2, OK, index, *([0.0] * len(self.outputs)))
        _, _, index, t, *values = self.request.unpack(message)
        n = len(self.inputs)
        try:
            commands = self._law(t, values[:n], values[n:])
            status = OK if len(commands) == len(self.outputs) and all(math.isfinite(c) for c in commands) else LAW_FAILED
        except Exception:  # noqa: BLE001 - the twin ends its run with controller_error; this end keeps serving
            commands, status = [math.nan] * len(self.outputs), LAW_FAILED
        if status != OK:
            commands = [math.nan] * len(self.outputs)
        return kind, self.reply.pack(MAGIC_2, status, index, *commands)

    def _hello(self, message: bytes) -> bytes:
        try:
            _, self.inputs, self.outputs = read_hello_2(message)
        except Exception:  # noqa: BLE001 - a hello that is not well formed (sizes, names): refused
            self.ready = False
            return REPLY.pack(MAGIC_2, BAD_REQUEST, 0, math.nan)
        self.request, self.reply = request_2(len(self.inputs)), reply_2(len(self.outputs))
        fn = self.fn
        wanted_in = tuple(fn.inputs) if self.rig_law else ()
        wanted_out = tuple(fn.commands) if self.rig_law else ()
        self.ready = set(wanted_in) <= set(self.inputs) and set(wanted_out) <= set(self.outputs)
        if self.ready and self.rig_law:
            from .control.rig_controller import Readings

            self.readings = Readings(wanted_in)
            self.take = [self.inputs.index(n) for n in wanted_in]
            self.place = [wanted_out.index(n) if n in wanted_out else -1 for n in self.outputs]
        if self.ready and callable(getattr(fn, "reset", None)):
            fn.reset()
        status = OK if self.ready else BAD_REQUEST
        return self.reply.pack(MAGIC_2, status, 0, *([0.0] * len(self.outputs)))

    def _law(self, t: float, values: list[float], volts: list[float]) -> list[float]:
        fn = self.fn
        if callable(getattr(fn, "sensor_volts", None)):
            fn.sensor_volts(dict(zip(self.inputs, volts)))
        if self.rig_law:
            for i, k in enumerate(self.take):
                self.readings.array[i] = values[k]
            answer = list(fn.update(t, self.readings))
            return [float(answer[k]) if k >= 0 else 0.0 for k in self.place]  # an actuator the law does not name: 0 (shut)
        answer = fn(t, dict(zip(self.inputs, values)))
        if isinstance(answer, dict):
            return [float(answer.get(name, 0.0)) for name in self.outputs]
        return [float(c) for c in answer]


class ClientError(ValueError):
    """Bad input to ``python -m twin.client``: one line."""


def _demo(name: str, rate: float) -> Any:
    if name == "closed":
        return lambda t, xs, xd, ps_gauge: 0.0
    if name.startswith("fixed:"):
        try:
            volts = float(name.removeprefix("fixed:"))
        except ValueError:
            volts = math.nan
        if not 0 <= volts <= 10:
            raise ClientError(f"expected fixed:VOLTS with VOLTS from 0 to 10, got {name!r}")
        return lambda t, xs, xd, ps_gauge: volts
    if name == "skyhook":
        from .control import SkyhookConfig

        return SkyhookConfig(type="skyhook", mode="continuous", rate=rate).build()
    return None


def _module(where: str) -> Any:
    """The module ``where`` names: a Python file (``.py`` or a path) or an importable module."""
    is_file = where.endswith(".py") or "/" in where or "\\" in where
    if is_file and not Path(where).is_file():
        raise ClientError(f"{where}: no such file")
    loaded = importlib.util.spec_from_file_location(f"_twin_client_{Path(where).stem}", where) if is_file else None
    try:
        if loaded is None or loaded.loader is None:
            return importlib.import_module(where)
        module = importlib.util.module_from_spec(loaded)
        sys.modules[loaded.name] = module  # dataclasses and pickle look classes up by module
        loaded.loader.exec_module(module)
        return module
    except Exception as err:  # noqa: BLE001 - the user's file or module: its error in one line
        raise ClientError(f"{where} raised {type(err).__name__} while loading: {' '.join(str(err).split())}") from None


def _load(spec: str, rate: float) -> Any:
    """The law ``spec`` names: a demo, or ``file.py:name`` / ``module:name`` (a function, a Controller class or instance)."""
    law = _demo(spec, rate)
    if law is not None:
        return law
    where, colon, name = spec.rpartition(":")
    if not colon or not where or not name.isidentifier():
        raise ClientError(f"expected a demo law ({', '.join(DEMOS)}), file.py:function or module:function, got {spec!r}")
    module = _module(where)
    if not hasattr(module, name):
        raise ClientError(f"{where} has no {name!r}")
    law = getattr(module, name)
    if isinstance(law, type):
        from .control.base import Controller
        from .control.rig_controller import RigController

        if not issubclass(law, (Controller, RigController)):
            raise ClientError(f"{spec}: expected a function or a twin.control.Controller (or RigController) subclass, got the class {law.__name__}")
        try:
            return law(rate)
        except Exception as err:  # noqa: BLE001
            raise ClientError(f"{spec}({rate:g}) raised {type(err).__name__}: {' '.join(str(err).split())}") from None
    if not callable(law) and not callable(getattr(law, "update", None)):
        raise ClientError(f"{spec}: expected a function (t, xs, xd, ps_gauge) -> volts or a Controller, got {type(law).__name__}")
    return law


def _rate(text: str) -> float:
    """``--rate``: Hz, a bare number or a quantity (``"1 kHz"``)."""
    number, _, unit = text.strip().partition(" ")
    scale = {"": 1.0, "Hz": 1.0, "kHz": 1e3}.get(unit.strip())
    try:
        rate = float(number) * scale if scale is not None else math.nan
    except ValueError:
        rate = math.nan
    if not rate >= 1 or math.isinf(rate):
        raise argparse.ArgumentTypeError(f"expected a rate of at least 1 Hz (e.g. 1000, '1 kHz'), got {text!r}")
    return rate


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # noqa: D401 - argparse API: one line, exit 2
        self.exit(2, f"twin.client: error: {message}\n")


def main(argv: list[str] | None = None) -> int:
    """``python -m twin.client LAW [--address A] [--runs N] [--rate R]``: serve LAW; 0 when done, 2 on bad input."""
    parser = _Parser(
        prog="python -m twin.client",
        description="Serve a control law as the twin's external controller ([controller] type = 'external').",
        epilog="demo laws: " + "; ".join(f"{k}: {v}" for k, v in DEMOS.items()),
    )
    parser.add_argument("law", help="a demo law (closed, fixed:VOLTS, skyhook), file.py:function or module:function (or :ControllerClass)")
    parser.add_argument("--address", default=DEFAULT_ADDRESS, help=f"ZeroMQ endpoint to bind (default {DEFAULT_ADDRESS}: loopback)")
    parser.add_argument("--runs", type=int, default=1, help="return after this many runs (0: serve until Ctrl-C; default 1)")
    parser.add_argument(
        "--rate", type=_rate, default=1000.0, help="rate a Controller class is built at; the scenario's controller.rate (default 1 kHz)"
    )
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        metavar="N",
        help=f"serve at SCHED_FIFO priority N (1-{HIGHEST}; Linux, needs root, CAP_SYS_NICE or an rtprio limit) for a real-time run (default 0: normal)",
    )
    args = parser.parse_args(argv)
    import zmq

    try:
        if args.runs < 0:
            raise ClientError(f"--runs: expected 0 (until Ctrl-C) or more, got {args.runs}")
        if not 0 <= args.realtime_priority <= HIGHEST:
            raise ClientError(f"--realtime-priority: expected 0 (normal) to {HIGHEST}, got {args.realtime_priority}")
        law = _load(args.law, args.rate)
        print(f"twin.client: serving {args.law} at {args.address} (Ctrl-C to stop)", file=sys.stderr, flush=True)
        answered = serve(law, args.address, args.runs, args.realtime_priority)
    except ClientError as err:
        print(f"twin.client: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("twin.client: stopped", file=sys.stderr)
        return 0
    except zmq.ZMQError as err:  # an address that cannot be bound (in use, no such interface, not an endpoint)
        print(f"twin.client: error: --address {args.address}: {' '.join(str(err).split())}", file=sys.stderr)
        return 2
    print(f"twin.client: answered {answered} samples", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
