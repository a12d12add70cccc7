"""The run folder: metrics.json, timeseries.npz, the scenario, and a summary table.

Files are written to a temporary name and renamed into place, so a run that is
interrupted while writing never leaves a truncated file behind.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from . import __version__
from .channels import CHANNELS
from .scenario import LoadedScenario, dump_resolved
from .sim import RunResult

UNITS = {c.name: c.unit for c in CHANNELS}


def run_folder(loaded: LoadedScenario, out: str | Path | None) -> Path:
    """``out`` if given, else ``runs/<scenario name>-<UTC timestamp>``; created."""
    if out is None:
        stamp = time.strftime("%Y%m%d-%H%M%S", time.gmtime())
        out = Path("runs") / f"{loaded.scenario.name}-{stamp}"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def _atomic_write(path: Path, write) -> None:
    tmp = path.with_name(path.name + ".part")
    write(tmp)
    os.replace(tmp, path)


def _json_safe(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def metrics_document(loaded: LoadedScenario, result: RunResult, metrics: dict, verdicts: list[dict]) -> dict:
    """The content of ``metrics.json``."""
    s = loaded.scenario
    passed = result.status == "completed" and all(v["passed"] for v in verdicts)
    doc = {
        "scenario": s.name,
        "model": s.physics.model,
        "controller": s.controller.type,
        "twin_version": __version__,
        "status": result.status,
        **metrics,
        "events": [e.as_dict() for e in result.events],
        "expectations": verdicts,
        "passed": passed,
        "mujoco_warnings": result.warnings,
    }
    return _json_safe(doc)


def write_run(folder: Path, loaded: LoadedScenario, result: RunResult, document: dict) -> None:
    """Write every file of a run into ``folder``."""
    _atomic_write(folder / "scenario.toml", lambda p: p.write_text(loaded.text))
    _atomic_write(folder / "scenario.resolved.json", lambda p: p.write_text(json.dumps(dump_resolved(loaded), indent=2, default=str)))

    def save_npz(p: Path) -> None:
        units = json.dumps({name: UNITS.get(name, "") for name in result.channels})
        with open(p, "wb") as fh:
            np.savez_compressed(fh, **result.channels, __units__=np.array(units))

    _atomic_write(folder / "timeseries.npz", save_npz)
    _atomic_write(folder / "metrics.json", lambda p: p.write_text(json.dumps(document, indent=2)))


def load_timeseries(folder: str | Path) -> dict[str, np.ndarray]:
    """Channels of a run folder's ``timeseries.npz`` (units under ``__units__`` as JSON)."""
    with np.load(Path(folder) / "timeseries.npz") as npz:
        return {k: npz[k] for k in npz.files if k != "__units__"}


def summary_table(document: dict) -> str:
    """Human-readable summary of a run's metrics and verdicts."""
    rows = [
        ("status", document["status"], ""),
        ("RMS Xd (base)", f"{document['rms_xd_m'] * 1000:.3f}" if document["rms_xd_m"] is not None else "-", "mm"),
        ("RMS Xs (carrier)", f"{document['rms_xs_m'] * 1000:.3f}" if document["rms_xs_m"] is not None else "-", "mm"),
        ("RMS Xr (stroke)", f"{document['rms_xr_m'] * 1000:.3f}" if document["rms_xr_m"] is not None else "-", "mm"),
        ("isolation RMS Xs/Xd", f"{document['isolation_ratio']:.3f}" if document["isolation_ratio"] is not None else "-", ""),
        ("max |Xr|", f"{document['max_abs_xr_m'] * 1000:.2f}", "mm"),
        ("bump-stop hits", str(document["bumpstop_hits"]), ""),
        ("Ps min / max", f"{document['ps_min_pa'] / 1e3:.1f} / {document['ps_max_pa'] / 1e3:.1f}" if document["ps_min_pa"] is not None else "-", "kPa abs"),
        ("Pr min / max", f"{document['pr_min_pa'] / 1e3:.1f} / {document['pr_max_pa'] / 1e3:.1f}" if document["pr_min_pa"] is not None else "-", "kPa abs"),
        ("valve voltage mean", f"{document['valve_voltage_mean_v']:.2f}" if document["valve_voltage_mean_v"] is not None else "-", "V"),
        ("sim / wall time", f"{document['sim_time_s']:.2f} / {document['wall_time_s']:.2f}", "s"),
        ("real-time factor", f"{document['realtime_factor']:.1f}" if document["realtime_factor"] is not None else "-", "x"),
    ]
    width = max(len(r[0]) for r in rows)
    lines = [f"  {name:<{width}}  {value} {unit}".rstrip() for name, value, unit in rows]
    for e in document["events"]:
        if e["terminal"]:
            lines.append(f"  event at {e['time_s']:.3f} s: {e['name']} - {e['detail']}")
    for v in document["expectations"]:
        bound = " and ".join(f"{'>=' if k == 'min' else '<='} {b:g}" for k, b in v["bound"].items())
        value = "n/a" if v["value"] is None else f"{v['value']:.6g}"
        lines.append(f"  [{'PASS' if v['passed'] else 'FAIL'}] {v['name']} = {value} (expected {bound})")
    lines.append(f"  => {'PASSED' if document['passed'] else 'FAILED'}")
    return "\n".join(lines)
