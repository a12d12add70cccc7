"""Watching a run live: its Rerun recording streamed to a viewer while it runs (``twin run --live [ADDRESS]``).

The live stream logs what the saved ``recording.rrd`` logs (:class:`twin.files.record.rerun_log.RerunLog`: the same
entities, blueprint and ``sim_time`` timeline, each group at its rate, a long run's middle as envelopes), chunk by
chunk as the :class:`twin.files.record.Recorder` hands the chunks over (every control sample), into a second Rerun recording whose sink is a gRPC connection to a viewer. The
saved recording does not depend on it: it is written through its own stream, complete whatever the viewer does.

A viewer that is absent, slow or closed never stalls or fails the run:

* a live run hands its samples over every :data:`LIVE_CHUNK_S` of simulated time; the stream takes each such
  chunk, the files take them in batches of :data:`twin.run.simulation.CHUNK_S` as in any run (:class:`Batch`).
* the gRPC stream lives in a **sender process** of its own (``python -m twin.files.record.live``), fed through a
  bounded queue of :data:`QUEUE_CHUNKS` chunks (a thread of the run writes them to its stdin). The run only
  copies a chunk into the queue, or drops it when the queue is full (the sender behind). At the end the run
  waits at most :data:`CLOSE_TIMEOUT_S` for the sender, then ends it. (Rerun's gRPC client in the run's own process could not be bounded: with nothing
  listening, ``connect_grpc`` blocks about 5 s and the exit 5-10 s more; with a TCP peer that never answers,
  the process exit hangs; rerun-sdk 0.46.)
* the sender connects only once something accepts a TCP connection at the address (tried again every
  :data:`RETRY_S`), so a viewer started after the run began still gets the run from then on (the static rig
  and plots first). Until then, and while the connection is behind (a flush not done in
  :data:`FLUSH_TIMEOUT_S`), it drops the chunks it is given and sends nothing more, so Rerun's buffer holds at
  most one chunk the viewer has not taken.

``live_dropped`` (``metrics.json``) counts the run's control samples that were not handed to a
connected viewer: dropped by the run (queue full), by the sender (no viewer yet, connection behind), or sent
but not flushed by the end. What Rerun reports flushed is counted as delivered: a viewer killed mid-run loses
what its connection had accepted until the gRPC client notices, and the SDK does not say how much.

``ADDRESS`` (:func:`parse_address`): ``rerun+http://HOST:PORT/proxy`` (also ``rerun://``, ``rerun+https://``),
``HOST:PORT``, or nothing: the local viewer's default, ``rerun+http://127.0.0.1:9876/proxy``. ``serve`` starts
``rerun --serve-web --bind 127.0.0.1`` (the gRPC proxy and the web viewer, loopback only) for as long as the run
lasts, streams to it, and prints the web viewer's URL once.
"""

from __future__ import annotations

import math
import os
import pickle
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import quote, urlsplit

import numpy as np

LIVE_CHUNK_S = 0.2
"""Simulated time [s] of the chunks a live run hands over (:data:`twin.run.simulation.CHUNK_S` otherwise): 5 updates per second in real time."""
DEFAULT_ADDRESS = "rerun+http://127.0.0.1:9876/proxy"
"""Where ``--live`` streams without an address: a Rerun viewer on this machine (``rerun`` listens there by default)."""
SERVE = "serve"
QUEUE_CHUNKS = 25  # chunks waiting for the sender: 5 s of simulated time at LIVE_CHUNK_S
FLUSH_TIMEOUT_S = 1.0  # the most the sender waits for Rerun to hand a chunk to the viewer's connection
PROBE_TIMEOUT_S = 0.5  # the TCP connection that says a viewer listens
RETRY_S = 1.0  # the sender tries a viewer that is absent or behind again after this long
CLOSE_TIMEOUT_S = 10.0  # the most the end of a run waits for the sender (its start-up, the queued chunks, the last flush)
SERVER_MEMORY_LIMIT = "512MiB"  # what the served proxy keeps for a web viewer that connects late (Rerun drops the oldest beyond)
SCHEMES = ("rerun", "rerun+http", "rerun+https")
STARTING, NO_VIEWER, CONNECTED = 0, 1, 2  # the sender's state, as the run sees it


@dataclass(frozen=True)
class LiveTarget:
    """Where a run streams: the gRPC ``url`` of a viewer (or proxy) at ``host:port``; with ``web_port``, served by twin."""

    url: str
    host: str
    port: int
    web_port: int | None = None  # a served web viewer's port (``--live serve``)


def parse_address(address: str | None) -> LiveTarget:
    """The :class:`LiveTarget` of ``--live ADDRESS`` (None or ``""``: :data:`DEFAULT_ADDRESS`; ``serve``: a web viewer on
    free loopback ports); ValueError (one line) for anything else."""
    text = (address or DEFAULT_ADDRESS).strip()
    if text == SERVE:
        grpc, web = _free_ports(2)
        return LiveTarget(f"rerun+http://127.0.0.1:{grpc}/proxy", "127.0.0.1", grpc, web_port=web)
    url = text if "://" in text else f"rerun+http://{text}/proxy"
    expected = "expected 'serve', HOST:PORT or rerun+http://HOST:PORT/proxy"
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError:
        raise ValueError(f"--live {text!r}: {expected} (a port 1-65535)") from None
    if parts.scheme not in SCHEMES:
        raise ValueError(f"--live {text!r}: {expected} (scheme {parts.scheme!r}, not one of {', '.join(SCHEMES)})")
    if not parts.hostname or port is None or port == 0:
        raise ValueError(f"--live {text!r}: {expected} (no {'host' if not parts.hostname else 'port'})")
    if parts.path != "/proxy" or parts.query or parts.fragment:
        raise ValueError(f"--live {text!r}: {expected} (the path must be /proxy)")
    return LiveTarget(url, parts.hostname, port)


def _free_ports(n: int) -> list[int]:
    """``n`` distinct free TCP ports on the loopback interface (free when asked; Rerun binds them a moment later)."""
    socks = [socket.socket(socket.AF_INET, socket.SOCK_STREAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def web_viewer_url(target: LiveTarget) -> str:
    """The web viewer's address for a served ``target`` (it opens the run's stream)."""
    return f"http://127.0.0.1:{target.web_port}/?url={quote(target.url, safe='')}"


def listening(host: str, port: int, timeout: float = PROBE_TIMEOUT_S) -> bool:
    """Whether something accepts a TCP connection at ``host:port`` (within ``timeout`` [s])."""
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return True
    except OSError:
        return False


class LiveStream:
    """The run's Rerun recording streamed to ``target`` as it goes (see the module): :meth:`add` each chunk (every
    control sample), :meth:`close` with the run's final status gives ``live_dropped``.

    ``title``: the recording's name (the saved recording's). ``serve`` targets: the web viewer is started here,
    its URL printed on ``out`` (stderr) once. The sender is ``python -m twin.files.record.live``: the chunks go to its
    stdin, pickled, from a thread of the run; it reports its state and the samples sent on its stdout. ``network``:
    ``(rig.xml path, control rate [Hz])`` of a network rig's run, whose recording is
    :class:`twin.files.record.network_rerun.NetworkRerunLog`'s (the saved one's) instead of :class:`RerunLog`'s.
    """

    def __init__(self, target: LiveTarget, loaded, config, names: list[str], title: str, *, out=None, network=None) -> None:
        self.target = target
        self.samples = 0
        self.carried: list = []  # events of chunks dropped here, sent with the next chunk queued
        self.dropped: int | None = None
        self.state, self.sent = STARTING, 0
        self.server: subprocess.Popen | None = None
        if target.web_port is not None:
            self.server = _serve(target)
            print(f"twin: live: watch the run at {web_viewer_url(target)} (served on this machine while the run lasts)", file=out or sys.stderr)
        package = str(Path(__file__).resolve().parents[3])  # the folder holding twin/, for the sender's imports
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([package, *filter(None, [os.environ.get("PYTHONPATH")])])}
        self.sender = subprocess.Popen(
            [sys.executable, "-m", "twin.files.record.live"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,  # (Rerun's own complaints about a lost viewer: live_dropped says what they cost)
            env=env,
        )
        self.inbox: queue.Queue = queue.Queue(maxsize=QUEUE_CHUNKS)
        self.inbox.put((target, loaded, config, list(names), title, network))
        self.writer = threading.Thread(target=self._write, name="twin-live-write", daemon=True)
        self.reader = threading.Thread(target=self._read, name="twin-live-read", daemon=True)
        self.writer.start()
        self.reader.start()

    def _write(self) -> None:
        """The queued chunks into the sender's stdin (blocking here, never in the run); ends at the stop or a dead sender."""
        pipe = self.sender.stdin
        assert pipe is not None
        try:
            while (item := self.inbox.get()) is not None:
                pickle.dump(item, pipe, protocol=pickle.HIGHEST_PROTOCOL)
                pipe.flush()
        except OSError:  # the sender is gone
            pass
        finally:
            try:
                pipe.close()
            except OSError:
                pass

    def _read(self) -> None:
        """The sender's reports: ``state N`` and ``sent N`` lines."""
        assert self.sender.stdout is not None
        for line in self.sender.stdout:
            key, _, value = line.decode(errors="replace").partition(" ")
            if key == "state":
                self.state = int(value)
            elif key == "sent":
                self.sent = int(value)

    def add(self, channels: dict[str, np.ndarray], events, before: int) -> None:
        """One chunk (views of the run's buffer: copied here; ``before``: the run's samples before it) and its events;
        dropped when the sender is behind."""
        self.samples += len(channels["t_s"])
        chunk = ({name: np.array(values) for name, values in channels.items()}, self.carried + list(events), before)
        try:
            self.inbox.put_nowait(chunk)
            self.carried = []
        except queue.Full:
            self.carried = chunk[1]

    def close(self, status: str | None) -> int:
        """End the stream (``status``: the run's, for the recording's ``twin`` property; None: it did not finish) and
        return ``live_dropped``.

        Waits at most :data:`CLOSE_TIMEOUT_S` for the sender to start and, connected to a viewer, to send what it holds,
        then ends it (at once when it found no viewer: what it holds cannot reach one); stops a served web viewer.
        Again: the same count.
        """
        if self.dropped is not None:
            return self.dropped
        deadline = time.monotonic() + CLOSE_TIMEOUT_S
        while self.state == STARTING and self.sender.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        if self.state == CONNECTED:
            for item in ((None, (status, self.carried), 0), None):  # the end of the recording, then the end of the pipe
                try:
                    self.inbox.put(item, timeout=max(0.0, deadline - time.monotonic()))
                except queue.Full:
                    break
            try:
                self.sender.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        if self.sender.poll() is None:
            self.sender.kill()
            self.sender.wait()
        self.reader.join(CLOSE_TIMEOUT_S)  # (the sender's stdout ends with it)
        try:
            self.inbox.put_nowait(None)  # a writer still waiting for chunks ends (one blocked on the pipe got an error)
        except queue.Full:
            pass
        if self.server is not None:
            _stop(self.server)
            self.server = None
        self.dropped = max(0, self.samples - self.sent)
        return self.dropped


class Batch:
    """The small chunks of a live run gathered into batches of at least ``size`` samples for the files (their
    :data:`twin.run.simulation.CHUNK_S` chunks: each file chunk costs a flush and an fsync, too much every 0.2 s in real time)."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.parts: list[dict[str, np.ndarray]] = []
        self.events: list = []
        self.samples = 0

    def add(self, channels: dict[str, np.ndarray], events) -> tuple[dict[str, np.ndarray], list] | None:
        """Keep a copy of the chunk (views of the run's buffer) and its events; the batch once it holds ``size`` samples."""
        self.parts.append({name: np.array(values) for name, values in channels.items()})
        self.events += events
        self.samples += len(channels["t_s"])
        return self.take() if self.samples >= self.size else None

    def take(self) -> tuple[dict[str, np.ndarray], list] | None:
        """What is kept, as one chunk with its events (None when nothing came since the last batch); then empty."""
        if not self.parts:
            return None
        parts, events = self.parts, self.events
        self.parts, self.events, self.samples = [], [], 0
        return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}, events


def _serve(target: LiveTarget) -> subprocess.Popen:
    """``rerun --serve-web`` on the loopback ports of ``target``: the gRPC proxy the run streams to and the web viewer."""
    from .viewer import rerun_executable

    executable = rerun_executable()
    if executable is None:
        raise ValueError("--live serve: the 'rerun' viewer executable is not installed (pip install rerun-sdk)")
    command = [executable, "--serve-web", "--bind", "127.0.0.1", "--port", str(target.port), "--web-viewer-port", str(target.web_port)]
    return subprocess.Popen(
        [*command, "--server-memory-limit", SERVER_MEMORY_LIMIT],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its own process group: the wrapper script and the viewer binary it starts end together
    )


def _stop(server: subprocess.Popen) -> None:
    """End the served web viewer (its process group: ``rerun`` is a script starting the binary)."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(server.pid, signal.SIGTERM)
        else:  # pragma: no cover - Windows
            server.terminate()
        server.wait(timeout=5.0)
    except (OSError, subprocess.TimeoutExpired):
        if hasattr(os, "killpg"):
            try:
                os.killpg(server.pid, signal.SIGKILL)
            except OSError:
                pass
        server.kill()
        server.wait()


def _send(inbox, report) -> None:
    """The sender: the chunks pickled on ``inbox`` (after one ``(target, loaded, config, names, title, network)``) into a Rerun
    gRPC stream to the target while a viewer takes them. Reports on ``report``: ``state N`` (:data:`NO_VIEWER` while
    none listens, then :data:`CONNECTED`) and ``sent N``, the samples handed over and flushed."""
    import rerun as rr

    from .rerun_log import APPLICATION_ID, RerunLog

    def say(key: str, value: int) -> None:
        report.write(f"{key} {value}\n")
        report.flush()

    target, loaded, config, names, title, network = pickle.load(inbox)
    log: Any = None  # a RerunLog, or a network rig's NetworkRerunLog
    sent = unconfirmed = 0  # samples flushed to the viewer; logged since the last flush that went through
    behind = False
    retry = -math.inf  # when to try an absent or lagging viewer again
    carried: list = []

    def flushed() -> bool:
        try:
            log.rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
            return True
        except RuntimeError:  # timed out, or no connection
            return False

    while True:
        try:
            channels, events, before = pickle.load(inbox)
        except EOFError:  # the run ended this stream without a status
            return
        now = time.monotonic()
        if channels is None:  # the end: the run's status and the events it could not queue
            status, last = events
            if log is None:
                return
            if behind and flushed():  # caught up meanwhile
                sent, unconfirmed, behind = sent + unconfirmed, 0, False
            if not behind:
                log.add({"t_s": np.empty(0)}, carried + last, 0)
                if status is not None:  # (None: the run's files were discarded)
                    log.end(status)
                if flushed():
                    say("sent", sent + unconfirmed)
                    log.rec.disconnect()
                    return
            say("sent", sent)
            os._exit(0)  # a viewer that does not take the data: no disconnect (it would wait for it), nothing more to send
        if log is None:
            if now < retry or not listening(target.host, target.port):
                say("state", NO_VIEWER)
                retry = now + RETRY_S
                carried += events
                continue
            rec = rr.RecordingStream(APPLICATION_ID, recording_id=str(uuid.uuid4()))
            if network is None:
                log = RerunLog(rec, loaded, config, names, title)
            else:
                from .network_rerun import NetworkRerunLog

                log = NetworkRerunLog(rec, loaded, names, Path(network[0]), network[1])
            rec.connect_grpc(target.url, default_blueprint=log.layout)
            say("state", CONNECTED)
            log.begin()
        elif behind:
            if now < retry or not flushed():
                retry = now + RETRY_S
                carried += events
                continue
            sent, unconfirmed, behind = sent + unconfirmed, 0, False
        log.add(channels, carried + events, before)
        carried = []
        unconfirmed += len(channels["t_s"])
        if flushed():
            sent, unconfirmed = sent + unconfirmed, 0
            say("sent", sent)
        else:
            behind, retry = True, now + RETRY_S


if __name__ == "__main__":
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C at the terminal reaches the run's process group: the run ends this one
    _send(sys.stdin.buffer, sys.stdout)
