"""What a run folder holds: ``twin check-run RUN``.

A run that ended (completed, stopped by an interlock, interrupted) has ``metrics.json``, written last:
its ``status`` says how it ended and every other file is complete: each is read back whole to show it (the time
series' archive members against their CRCs, the MCAP log to its summary, the Rerun recording by ``rerun rrd
verify``). A folder whose ``metrics.json`` is not a JSON object, or one of whose files does not read back (cut,
overwritten, damaged on disk), is ``damaged``: the line names the file and what its reader said (exit 1). A run that did not end (killed with
SIGKILL, a power cut, the machine gone) has no ``metrics.json``: its status is ``incomplete`` and its
streamed files are still under their ``.part`` names, each readable up to its last complete chunk
(:data:`twin.run.simulation.CHUNK_S` of simulated time): the time series (:func:`twin.files.folder.load_timeseries` reads it),
the MCAP log (any streaming MCAP reader; :func:`twin.files.record.read_mcap_channels`), the Rerun recording (without
its footer: Rerun reads it, ``rerun rrd verify`` reports the missing footer, shown as it is).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .record import MCAP_NAME, RRD_NAME
from .timeseries import NPZ_NAME, read_partial


@dataclass
class FolderReport:
    """What :func:`check_run` found: the run's ``status`` (``incomplete`` without metrics.json) and one line per file."""

    folder: Path
    status: str
    lines: list[str] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.status not in ("incomplete", "damaged")


def _span(t) -> str:
    return f"{len(t)} samples, t = {t[0]:.3f} .. {t[-1]:.3f} s" if len(t) else "no samples"


def check_run(folder: str | Path) -> FolderReport:
    """Inspect the run folder ``folder`` (a ``FileNotFoundError`` if it is not one: no scenario.toml)."""
    folder = Path(folder)
    if not (folder / "scenario.toml").is_file():
        raise FileNotFoundError(f"{folder}: not a run folder (no scenario.toml)")
    metrics = folder / "metrics.json"
    if metrics.is_file():
        doc, problem = _metrics_document(metrics)
        if problem is not None:
            return FolderReport(folder, "damaged", [f"metrics.json: {problem}"])
        report = FolderReport(folder, str(doc.get("status")))
        report.lines.append(f"metrics.json: status {report.status}, sim time {doc.get('sim_time_s')} s, passed {doc.get('passed')}")
        for name, check in ((NPZ_NAME, _npz_problem), (RRD_NAME, _rrd_problem), (MCAP_NAME, _mcap_problem)):
            path = folder / name
            if path.is_file():
                problem = check(path)
                if problem is None:
                    report.lines.append(f"{name}: complete ({path.stat().st_size / 1e6:.1f} MB), read back whole")
                else:
                    report.status = "damaged"
                    report.lines.append(f"{name}: damaged: {problem}")
        return report
    report = FolderReport(folder, "incomplete")
    report.lines.append("metrics.json: missing (the run did not end: killed, or its machine stopped)")
    part = folder / (NPZ_NAME + ".part")
    if part.is_file():
        try:
            channels, clean = read_partial(part)
            tail = "" if clean else " (then a cut chunk, ignored)"
            report.lines.append(f"{part.name}: readable, {_span(channels.get('t_s', []))}{tail}")
        except ValueError as err:
            report.lines.append(f"{part.name}: unreadable: {err}")
    part = folder / (MCAP_NAME + ".part")
    if part.is_file():
        from .record.readback import read_mcap_series

        try:
            times = [t for t, _ in read_mcap_series(part).values()]
            report.lines.append(f"{part.name}: readable, {_span(max(times, key=len, default=[]))}")
        except Exception as err:  # noqa: BLE001 - whatever the reader says about a cut file is the report
            report.lines.append(f"{part.name}: unreadable: {type(err).__name__}: {err}")
    part = folder / (RRD_NAME + ".part")
    if part.is_file():
        report.lines.append(f"{part.name}: {rrd_verify(part)}")
    return report


def _metrics_document(path: Path) -> tuple[dict, str | None]:
    """``metrics.json`` as a dict, or what is wrong with it (not UTF-8 JSON, not an object)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        return {}, f"not readable as JSON ({err})"
    if not isinstance(doc, dict):
        return {}, f"expected a JSON object (the run's metrics), got {type(doc).__name__} {json.dumps(doc)[:40]}"
    return doc, None


def _npz_problem(path: Path) -> str | None:
    """What keeps the time series from being read back whole (a cut or corrupt archive), None when every member checks."""
    import zipfile

    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
    except (OSError, zipfile.BadZipFile, EOFError) as err:
        return f"{type(err).__name__}: {err}"
    return f"member {bad} fails its CRC check" if bad is not None else None


def _mcap_problem(path: Path) -> str | None:
    """What keeps the MCAP log from being read back whole (no footer, a cut chunk), None when it reads."""
    from mcap.reader import make_reader

    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            if reader.get_summary() is None:
                return "no summary section (the file was cut before its end)"
            for _ in reader.iter_messages():
                pass
    except Exception as err:  # noqa: BLE001 - whatever the reader says of the file is the report
        return f"{type(err).__name__}: {err}"
    return None


def _rrd_problem(path: Path) -> str | None:
    """What ``rerun rrd verify`` finds wrong with the Rerun recording, None when it verifies."""
    said = rrd_verify(path)
    return None if said.startswith("rerun rrd verify: ok") or said.startswith("not verified") else said


def rrd_verify(path: Path) -> str:
    """What ``rerun rrd verify`` says of ``path``, on one line (or that the ``rerun`` command is not there)."""
    rerun = shutil.which("rerun") or str(Path(sys.executable).with_name("rerun"))
    try:
        proc = subprocess.run([rerun, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as err:
        return f"not verified ({err})"
    said = " / ".join(line.strip() for line in (proc.stdout + proc.stderr).splitlines() if line.strip() and "WARN" not in line)
    if proc.returncode == 0 and said.startswith("0 files verified"):  # an empty file, or its header only: nothing to verify, nothing there
        return f"rerun rrd verify: failed: the file holds no recording ({said})"
    return f"rerun rrd verify: {'ok' if proc.returncode == 0 else 'failed'}: {said}"


__all__ = ["check_run", "FolderReport", "rrd_verify"]
