"""The run folder of a described network rig's run: what a single-circuit run's folder holds, by the rig's elements.

``scenario.toml`` (as given), ``scenario.resolved.json`` (the scenario resolved, with the rig's description as it
ran under ``rig_description``), ``rig.xml`` (the generated MJCF, loadable in plain MuJoCo), ``timeseries.npz``
(every channel of :mod:`twin.rig.description.channels`, SI, units in ``__units__``), with ``rerun`` the Rerun
recording ``recording.rrd`` (:mod:`twin.files.record.network_rerun`), with ``mcap`` the MCAP log ``log.mcap``
(:mod:`twin.files.record.network_mcap`), ``metrics.json`` (written after the others: its presence says they are
complete) and, with pictures, ``summary.png`` (:func:`twin.files.report.network_plots.draw_summary`).

Written as the run goes (:class:`NetworkFolderWriter`, the run's sink), as a single-circuit run's folder is: the
scenario files first, the time series and the recordings chunk by chunk (``<name>.part``, synced each chunk), renamed
into place at the end, ``metrics.json`` last. A run's memory does not grow with its duration: the metrics' inputs
(:class:`twin.run.network_metrics.NetworkMetricInputs`) and the picture's samples
(:class:`twin.files.report.network_plots.SummaryDigest`) are bounded.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..run.network_metrics import NetworkMetricInputs
from ..run.simulation import Event
from ..util.atomic import write_bytes, write_text
from .folder import LiveBatches, clear_run_files, resolved_document
from .record import MCAP_NAME, RRD_NAME
from .report.network_plots import SummaryDigest
from .run_record import Run
from .timeseries import TimeseriesWriter


class NetworkFolderWriter(LiveBatches):
    """A network run's folder written as the run goes: :meth:`add` is the run's :data:`twin.run.simulation.Sink`.

    Opening clears what an earlier run wrote, writes ``scenario.toml``, ``scenario.resolved.json`` and ``rig.xml``
    (``xml``) and opens the streamed files (the time series; with ``rerun`` / ``mcap`` the recordings). ``names``: the
    run's channels; ``n_samples``: its planned control samples, ``rate`` their rate [Hz]. :meth:`close` ends the files, ``metrics.json`` last; :meth:`discard` removes the streamed ones.
    A file that cannot be written raises :class:`twin.util.atomic.OutputError`. ``live``: with ``rerun``, the
    recording also streamed to a viewer (a :class:`twin.files.record.live.LiveTarget`): each (small) chunk to it at
    once, to the files in batches (:class:`twin.files.record.live.Batch`), as a single-circuit run does;
    :meth:`finish_live` ends it and gives ``live_dropped``."""

    def __init__(
        self,
        folder: Path,
        loaded,
        names: list[str],
        xml: str,
        *,
        rerun: bool,
        mcap: bool,
        n_samples: int,
        rate: float,
        live=None,
    ) -> None:
        self.folder, self.names = Path(folder), list(names)
        clear_run_files(self.folder)
        write_bytes(self.folder / "scenario.toml", loaded.text.encode())
        write_bytes(self.folder / "scenario.resolved.json", json.dumps(resolved_document(loaded), indent=2, default=str).encode())
        write_text(self.folder / "rig.xml", xml)
        self.inputs = NetworkMetricInputs(loaded.rig_description, self.names, loaded.scenario.settle_time)
        self.digest = SummaryDigest(n_samples)
        self.samples = 0
        self.series = TimeseriesWriter(self.folder, self.names)
        self.streams: list = []
        self.live = None
        self.live_samples = 0
        try:
            if rerun:
                from .record.network_rerun import NetworkRerunLog
                from .record.rerun_log import RrdStream

                def content(rec):
                    return NetworkRerunLog(rec, loaded, self.names, self.folder / "rig.xml", rate)

                self.streams.append(RrdStream(self.folder / RRD_NAME, loaded, loaded.scenario.record, self.names, content=content))
            if mcap:
                from .record.network_mcap import NetworkMcapStream

                self.streams.append(NetworkMcapStream(self.folder / MCAP_NAME, loaded, self.names))
            if live is not None and rerun:
                from .record import chunk_samples
                from .record.live import Batch, LiveStream

                title = f"{loaded.scenario.name} on {loaded.rig_description.name} ({self.folder.name})"
                self.live = LiveStream(live, loaded, loaded.scenario.record, self.names, title, network=(str(self.folder / "rig.xml"), rate))
                self.batch = Batch(chunk_samples(loaded))
        except BaseException:
            self.discard()
            raise

    def _live_add(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        assert self.live is not None
        self.live.add(channels, events, self.live_samples)
        self.live_samples += len(channels["t_s"])

    def _live_end(self, status: str | None) -> int | None:
        assert self.live is not None
        return self.live.close(status)

    def _write(self, channels: dict[str, np.ndarray], events: list[Event]) -> None:
        self.series.add(channels)
        self.inputs.add(channels, events)
        self.digest.add(channels, self.samples)
        for stream in self.streams:
            stream.add(channels, events, self.samples)
        self.samples += len(channels["t_s"])

    def close(self, result, document: dict) -> None:
        """End every file of the finished run ``result``; ``document``: the content of ``metrics.json``, written last."""
        try:
            self.finish_live(result.status)
            self.series.finish()
            for stream in self.streams:
                stream.close(result)
        except BaseException:
            self.discard()
            raise
        write_bytes(self.folder / "metrics.json", json.dumps(document, indent=2).encode())

    def discard(self) -> None:
        if self.live is not None:
            self.live.close(None)
        self.series.discard()
        for stream in self.streams:
            stream.discard()


def draw_network_summary(run: Run, folder: Path, digest: SummaryDigest) -> list[str]:
    """``summary.png`` of ``run`` in ``folder`` from ``digest``; notes (why it was not drawn). A picture that cannot be
    drawn (a bug, not a full disk) is a note, never a run folder without its metrics or recordings."""
    from ..util.atomic import OutputError
    from .report.network_plots import draw_summary

    try:
        return draw_summary(run, folder / "summary.png", digest)
    except OutputError:
        raise
    except Exception as err:  # noqa: BLE001 - a figure must not cost the run its folder
        return [f"plots not written: {type(err).__name__}: {' '.join(str(err).split())}"]
