"""A baseline on disk: one Parquet file per scenario, its channels as columns, everything else in its metadata.

``<scenario name>.baseline.parquet`` (the name made a file name: :func:`twin.files.folder.safe_name`) holds

* columns: ``t_s`` (float64) and the chosen channels (float32: 7 significant digits, far inside any tolerance; a run
  is rounded the same way before it is compared, so an identical run differs by exactly 0), at the recorded rate or
  every k-th recorded sample from t = 0, zstd-compressed with byte-stream-split floats (a 60 s default run with
  every channel: 3.6 MB);
* the schema metadata key ``twin.baseline``: JSON with ``format`` (``twin-baseline``), ``version``, the
  ``scenario`` (name, source file, its folder, its text, the ``--set`` overrides, the calibration choice, the
  resolved scenario), the run's ``status``, ``events`` and ``metrics``, the stored ``channels`` (unit, kind), the
  rates, the SHA-256 of every recorded channel at the recorded rate (``hashes``: what exact mode compares), the
  ``tolerances`` saved with it (:mod:`twin.files.baseline.tolerance`), the ``provenance`` (twin version, git commit,
  Python, NumPy, MuJoCo, Numba, SciPy, the rig parameters' hash, the calibration file's hash, the machine) and when
  it was saved.

Any Parquet reader opens it (``pandas.read_parquet``, ``pyarrow.parquet.read_table``: the metadata is the schema's).
A file that is missing, not Parquet, not a twin baseline or damaged is a :class:`BaselineError` naming it and the
field, before anything runs.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import platform
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ...rig.channels import unit_of
from ...scenario.baseline_table import KINDS, kind_of
from ...util.arguments import UsageError
from .tolerance import select_channels

FORMAT, VERSION = "twin-baseline", 1
META_KEY = b"twin.baseline"
SUFFIX = ".baseline.parquet"
REQUIRED = ("scenario", "metrics", "status", "channels", "hashes", "rate_hz", "recorded_rate_hz", "tolerances", "provenance")


class BaselineError(UsageError):
    """A baseline that cannot be read or used (one line naming the file and the field; ``twin`` exits 2)."""


@dataclass
class Baseline:
    """A stored run: ``meta`` (the metadata above), ``t`` [s] and ``channels`` (float32 arrays) at ``meta["rate_hz"]``."""

    meta: dict[str, Any]
    t: np.ndarray
    channels: dict[str, np.ndarray]
    path: Path | None = None

    @property
    def name(self) -> str:
        return str(self.meta["scenario"]["name"])

    @property
    def where(self) -> str:
        return str(self.path) if self.path is not None else f"<baseline of {self.name}>"

    @property
    def metrics(self) -> dict[str, Any]:
        return self.meta["metrics"]

    @property
    def tolerances(self) -> dict[str, dict[str, float]]:
        return self.meta["tolerances"]


def file_name(scenario_name: str) -> str:
    """The baseline file's name for a scenario."""
    from ...util.naming import safe_name

    return safe_name(scenario_name) + SUFFIX


def channel_hash(values: np.ndarray) -> str:
    """SHA-256 of a channel's samples as float64 little-endian bytes (what exact mode compares)."""
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()


def parameter_hash(resolved: dict[str, Any]) -> str:
    """SHA-256 of the resolved rig parameters as canonical JSON (what tells two rigs apart)."""
    return hashlib.sha256(json.dumps(resolved.get("rig", {}), sort_keys=True).encode()).hexdigest()


VECTOR_FEATURES = ("avx512f", "avx2", "fma", "avx", "sse4_2", "asimd", "sve")
"""CPU flags that choose the BLAS kernels (OpenBLAS picks one per CPU) and the compiled kernels' instructions: two
machines that differ in them may differ in the last bits of a linear-algebra result (the H-infinity synthesis, the
modal form), and a switching controller can grow those bits into visibly different runs."""


def _cpu() -> str:
    """``model name (family F model M; flags)`` from /proc/cpuinfo, the flags those of :data:`VECTOR_FEATURES` it has."""
    fields: dict[str, str] = {}
    try:
        for line in Path("/proc/cpuinfo").read_text(errors="replace").splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if not key and fields:
                break  # the first processor's block is enough
            fields.setdefault(key, value.strip())
    except OSError:
        pass
    name = fields.get("model name") or platform.processor() or platform.machine()
    flags = set((fields.get("flags") or fields.get("Features") or "").split())
    vector = " ".join(f for f in VECTOR_FEATURES if f in flags)
    family = f"family {fields['cpu family']} model {fields.get('model', '?')}; " if "cpu family" in fields else ""
    return f"{name} ({family}{vector or 'no vector flags'})" if fields else name


def _version(module: str) -> str | None:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(module)
    except PackageNotFoundError:
        return None


def provenance(resolved: dict[str, Any], run_provenance: dict[str, Any]) -> dict[str, Any]:
    """What a baseline records of where it came from: versions, commit, parameter and calibration hashes, machine."""
    from ...version import __version__
    from ..provenance import git_commit

    return {
        "twin_version": __version__,
        "git_commit": run_provenance.get("git_commit") or git_commit(),
        "python": platform.python_version(),
        **{name: _version(name) for name in ("numpy", "mujoco", "numba", "scipy")},
        "parameter_sha256": parameter_hash(resolved),
        "calibration": run_provenance.get("calibration"),
        "calibration_sha256": run_provenance.get("calibration_sha256"),
        "machine": {"hostname": socket.gethostname(), "platform": platform.platform(), "cpu": _cpu()},
    }


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise BaselineError(f"{path.parent}: not a finished run folder (no {path.name}: a run that was killed, or not a run folder)") from None
    except (OSError, ValueError) as err:
        raise BaselineError(f"{path}: expected the JSON a run writes, could not read it ({err})") from None


def run_folder_data(folder: str | Path) -> dict[str, Any]:
    """What a finished run folder holds for a baseline: ``document`` (metrics.json), ``resolved``, ``text``, ``t``, ``channels``.

    BaselineError naming the folder and file for one that is not a finished run or is damaged."""
    from ..timeseries import NPZ_NAME

    folder = Path(folder)
    if not folder.is_dir():
        raise BaselineError(
            f"{folder}: expected a run folder (with metrics.json and timeseries.npz), got {'a file' if folder.exists() else 'nothing'}"
        )
    document = _read_json(folder / "metrics.json")
    resolved = _read_json(folder / "scenario.resolved.json")
    try:
        text = (folder / "scenario.toml").read_text()
    except OSError:
        text = ""
    try:
        with np.load(folder / NPZ_NAME) as npz:
            channels = {k: np.asarray(npz[k], dtype=np.float64) for k in npz.files if k != "__units__"}
    except FileNotFoundError:
        raise BaselineError(f"{folder}: not a finished run folder (no {NPZ_NAME})") from None
    except (OSError, ValueError) as err:
        raise BaselineError(f"{folder / NPZ_NAME}: expected the run's time series, could not read it ({err})") from None
    if "t_s" not in channels:
        raise BaselineError(f"{folder / NPZ_NAME}: t_s: expected the time channel, the file has none")
    return {"folder": folder, "document": document, "resolved": resolved, "text": text, "channels": channels}


def decimation(t: np.ndarray, rate_hz: float | None) -> tuple[int, float]:
    """``(k, recorded rate)``: keep every k-th sample for ``rate_hz`` (None: k = 1); ValueError if it does not divide."""
    recorded = float(f"{1.0 / float(np.median(np.diff(t))):.9g}") if len(t) > 1 else 0.0  # (9 digits: 1000 Hz, not 999.99999997)
    if rate_hz is None or recorded == 0:
        return 1, recorded
    k = recorded / rate_hz
    if abs(k - round(k)) > 1e-6 * k or round(k) < 1:
        raise ValueError(f"expected a rate that divides the recorded {recorded:g} Hz (e.g. {recorded / 5:g} Hz), got {rate_hz:g} Hz")
    return int(round(k)), recorded


def from_run(data: dict[str, Any], *, channels: list[str] | None = None, rate_hz: float | None = None, tolerances=None) -> Baseline:
    """The baseline of a finished run (:func:`run_folder_data`): ``channels`` (names or sets, None: the scenario's
    ``[baseline] channels``, else every channel), every k-th sample for ``rate_hz`` (None: the scenario's
    ``[baseline] rate``, else the recorded rate), ``tolerances`` entries on top of the scenario's ``[baseline]`` table."""
    document, resolved, series = data["document"], data["resolved"], data["channels"]
    table = resolved.get("baseline") or {}
    where = data.get("folder", "<run>")
    t = series["t_s"]
    try:
        names = select_channels(channels if channels is not None else table.get("channels"), list(series))
        k, recorded = decimation(t, rate_hz if rate_hz is not None else table.get("rate"))
    except ValueError as err:
        raise BaselineError(f"{where}: {err}") from None
    for name in names:
        if not np.all(np.isfinite(series[name])):
            raise BaselineError(f"{where}: {name}: expected finite samples, the run has NaN or inf (a diverged run is no baseline)")
    stored_tolerances = {kind: {"abs": spec.abs, "rel": spec.rel, "lag": spec.lag} for kind, spec in KINDS.items()}
    for layer in (scenario_entries(table), tolerances or {}):
        for key, fields in layer.items():
            stored_tolerances.setdefault(key, {}).update(fields)
    run_provenance = resolved.get("provenance") or document.get("provenance") or {}
    scenario = {
        "name": document.get("scenario") or resolved.get("name"),
        "source": resolved.get("source"),
        "base_dir": resolved.get("base_dir"),
        "text": data.get("text", ""),
        "overrides": list(resolved.get("overrides") or document.get("overrides") or []),
        "calibration": run_provenance.get("calibration"),
        "calibration_file": run_provenance.get("calibration_file"),
        "resolved": {key: value for key, value in resolved.items() if key not in ("overrides", "provenance", "source", "base_dir", "as_written")},
    }
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "scenario": scenario,
        "status": document.get("status"),
        "events": document.get("events", []),
        "metrics": {key: document.get(key) for key in _metric_keys(document)},
        "channels": {name: {"unit": unit_of(name), "kind": kind_of(name)} for name in names},
        "rate_hz": recorded / k if recorded else 0.0,
        "recorded_rate_hz": recorded,
        "decimation": k,
        "recorded_samples": len(t),
        "hashes": {name: channel_hash(values) for name, values in series.items()},
        "tolerances": stored_tolerances,
        "provenance": provenance(scenario["resolved"], run_provenance),
        "saved_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }
    return Baseline(meta, t[::k].copy(), {name: series[name][::k].astype(np.float32) for name in names})


def scenario_entries(table: dict[str, Any]) -> dict[str, dict[str, float]]:
    return {key: {f: v for f, v in fields.items() if v is not None} for key, fields in (table.get("tolerances") or {}).items()}


def _metric_keys(document: dict[str, Any]) -> list[str]:
    from ...scenario.metric_names import METRIC_NAMES

    return [key for key in (*METRIC_NAMES, "live_dropped") if key in document]


def to_bytes(baseline: Baseline) -> bytes:
    """The baseline as the bytes of its Parquet file."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = {"t_s": pa.array(baseline.t, type=pa.float64())}
    columns.update({name: pa.array(values, type=pa.float32()) for name, values in baseline.channels.items()})
    from ...util.json_values import json_safe

    table = pa.table(columns).replace_schema_metadata({META_KEY: json.dumps(json_safe(baseline.meta)).encode()})
    buffer = io.BytesIO()
    pq.write_table(table, buffer, compression="zstd", compression_level=9, use_dictionary=False, use_byte_stream_split=True)
    return buffer.getvalue()


def write(baseline: Baseline, path: str | Path) -> Path:
    """Write ``baseline`` to ``path`` (complete or not at all); its scenario's ``base_dir`` is stored relative to the
    file's folder (a baseline committed beside its scenarios works in any clone)."""
    from ...util.atomic import write_bytes

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scenario = baseline.meta["scenario"]
    if scenario.get("base_dir") and Path(scenario["base_dir"]).is_absolute():
        scenario["base_dir"] = os.path.relpath(scenario["base_dir"], path.parent.resolve())
    write_bytes(path, to_bytes(baseline))
    baseline.path = path
    return path


def base_dir(baseline: Baseline) -> Path:
    """Where the baseline's scenario's relative paths start (stored relative to the baseline file's folder)."""
    stored = Path(baseline.meta["scenario"].get("base_dir") or ".")
    if stored.is_absolute() or baseline.path is None:
        return stored
    return (baseline.path.parent / stored).resolve()


def read(path: str | Path) -> Baseline:
    """The baseline in ``path``; BaselineError naming the file and the field for one that cannot be used."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    if not path.is_file():
        raise BaselineError(f"{path}: expected a baseline file ({SUFFIX}), got {'a folder' if path.is_dir() else 'nothing'}")
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as err:
        raise BaselineError(f"{path}: expected a baseline (a Parquet file), could not read it: {' '.join(str(err).split())[:200]}") from None
    raw = (table.schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise BaselineError(f"{path}: expected a twin baseline, the Parquet file has no {META_KEY.decode()} metadata")
    try:
        meta = json.loads(raw)
    except ValueError as err:
        raise BaselineError(f"{path}: {META_KEY.decode()}: expected JSON, got damaged metadata ({err})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise BaselineError(f"{path}: format: expected {FORMAT!r}, got {meta.get('format') if isinstance(meta, dict) else meta!r}")
    if not isinstance(meta.get("version"), int) or meta["version"] > VERSION:
        raise BaselineError(f"{path}: version: expected at most {VERSION} (this twin's), got {meta.get('version')!r}: a newer twin wrote it")
    for key in REQUIRED:
        if key not in meta:
            raise BaselineError(f"{path}: {key}: expected it in the baseline's metadata, it is missing")
    names = list(meta["channels"])
    if "t_s" not in table.column_names:
        raise BaselineError(f"{path}: t_s: expected the time column, the file has none")
    columns = {}
    for name in names:
        if name not in table.column_names:
            raise BaselineError(f"{path}: {name}: the metadata lists the channel, the file has no column of it")
        values = table.column(name).to_numpy().astype(np.float32, copy=False)
        if not np.all(np.isfinite(values)):
            raise BaselineError(f"{path}: {name}: expected finite samples, the baseline has NaN or inf")
        columns[name] = values
    t = table.column("t_s").to_numpy().astype(np.float64, copy=False)
    if not np.all(np.isfinite(t)) or (len(t) > 1 and not np.all(np.diff(t) > 0)):
        raise BaselineError(f"{path}: t_s: expected increasing finite times")
    return Baseline(meta, t, columns, path)


def locate(where: str | Path, scenario_name: str) -> Path:
    """The baseline file of ``scenario_name``: ``where`` itself if it is a file, else ``where/<name>.baseline.parquet``."""
    where = Path(where)
    if where.is_file():
        return where
    if where.is_dir():
        path = where / file_name(scenario_name)
        if not path.is_file():
            raise BaselineError(f"{path}: expected the baseline of scenario {scenario_name!r} in {where}, there is none (twin baseline save)")
        return path
    raise BaselineError(f"{where}: expected a baseline file or a folder of them, got nothing")


def in_folder(folder: str | Path) -> list[Path]:
    """Every baseline file of ``folder``, sorted; BaselineError if it is not a folder or holds none."""
    folder = Path(folder)
    if not folder.is_dir():
        raise BaselineError(f"{folder}: expected a folder of baselines ({SUFFIX}), got {'a file' if folder.exists() else 'nothing'}")
    paths = sorted(folder.glob("*" + SUFFIX))
    if not paths:
        raise BaselineError(f"{folder}: expected baseline files ({SUFFIX}) in it, found none")
    return paths


__all__ = [
    "Baseline",
    "BaselineError",
    "from_run",
    "run_folder_data",
    "read",
    "write",
    "locate",
    "in_folder",
    "channel_hash",
    "file_name",
    "base_dir",
]
