"""The run folder of a described network rig's run: what a single-circuit run's folder holds, by the rig's elements.

``scenario.toml`` (as given), ``scenario.resolved.json`` (the scenario resolved, with the rig's description as it
ran under ``rig_description``), ``rig.xml`` (the generated MJCF, loadable in plain MuJoCo), ``timeseries.npz``
(every channel of :mod:`twin.rig.description.channels`, SI, units in ``__units__``), with ``rerun`` the Rerun
recording ``recording.rrd`` (:mod:`twin.files.record.network_rerun`), with ``mcap`` the MCAP log ``log.mcap``
(:mod:`twin.files.record.network_mcap`), ``metrics.json`` (written
after the others: its presence says they are complete) and, with pictures, ``summary.png``
(:func:`twin.files.report.network_plots.draw_summary`).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..util.atomic import write_bytes, write_text
from .folder import clear_run_files, resolved_document
from .run_record import Run
from .timeseries import TimeseriesWriter


def write_network_folder(run: Run, folder: Path, xml: str, *, plots: bool, rerun: bool = False, mcap: bool = False) -> Path:
    """Write ``run``'s folder (module docstring) and set ``run.folder``; a picture that cannot be drawn is a note in ``run.notes``."""
    loaded = run.loaded
    clear_run_files(folder)
    write_bytes(folder / "scenario.toml", loaded.text.encode())
    write_bytes(folder / "scenario.resolved.json", json.dumps(resolved_document(loaded), indent=2, default=str).encode())
    write_text(folder / "rig.xml", xml)
    series = TimeseriesWriter(folder, list(run.result.channels))
    try:
        series.add(dict(run.result.channels))
        series.finish()
    except BaseException:
        series.discard()
        raise
    if rerun:
        from .record.network_rerun import write_network_rrd

        write_network_rrd(run, folder)
    if mcap:
        from .record.network_mcap import write_network_mcap

        write_network_mcap(run, folder)
    write_bytes(folder / "metrics.json", json.dumps(run.document, indent=2).encode())
    run.notes = []
    if plots:
        from ..util.atomic import OutputError
        from .report.network_plots import draw_summary

        try:
            run.notes += draw_summary(run, folder / "summary.png")
        except OutputError:
            raise
        except Exception as err:  # noqa: BLE001 - a figure must not cost the run its folder
            run.notes.append(f"plots not written: {type(err).__name__}: {' '.join(str(err).split())}")
    run.folder = folder
    return folder
