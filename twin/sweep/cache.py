"""Resume: finished variants keyed by a hash of the resolved scenario and the package version.

The key is the SHA-256 of the variant's fully resolved scenario (every default
filled in, SI units; :func:`twin.scenario.dump_resolved`) without the fields
that cannot change the simulation (``name``, ``description``, ``expect`` and
``record``), the content of a ride file if the excitation plays one, that of the
file defining a plugin controller's class (``[controller] type = "python"``), and
``twin.__version__``. Each finished variant is one small JSON file,
``<out>/cache/<key>.json``, written atomically as soon as the variant finishes,
so an interrupted sweep resumes where it stopped.

The key does not cover the source code itself: an edited working copy with an
unchanged version would reuse results of the old code. Each entry therefore
also records :func:`source_fingerprint` (a hash of the package's Python files
and the rig model), and the sweep warns when it reuses entries made by other
source (``--fresh`` recomputes them).
"""

from __future__ import annotations

import hashlib
import json
from importlib import resources
from pathlib import Path

from ..control import PythonConfig
from ..control.plugins import source_sha256
from ..excitation import RideFileExcitation
from ..scenario import LoadedScenario, dump_resolved
from ..util.atomic import write_text
from ..version import __version__

# Outcomes a re-run would reproduce (deterministic given the key); a worker
# crash or an interrupted run is not cached.
CACHED_STATUSES = ("completed", "interlock", "diverged", "controller_error", "error")
_NOT_SIMULATED = ("name", "description", "expect", "record")


_ROOT = Path(str(resources.files("twin")))  # the package folder, wherever it is installed


def source_fingerprint() -> str:
    """Short SHA-256 of the package's ``.py`` files and its rig model ``twin/assets/*.xml`` (what the results depend on)."""
    digest = hashlib.sha256()
    files = sorted(_ROOT.rglob("*.py")) + sorted((_ROOT / "assets").glob("*.xml"))
    for path in files:
        try:
            data = path.read_bytes()
        except OSError:
            continue
        digest.update(str(path.relative_to(_ROOT.parent)).encode() + b"\0" + data)
    return digest.hexdigest()[:16]


def variant_key(loaded: LoadedScenario) -> str:
    """Hex SHA-256 of what determines a variant's result."""
    resolved = {k: v for k, v in dump_resolved(loaded).items() if k not in _NOT_SIMULATED}
    inputs: dict[str, str | None] = {}
    ex = loaded.scenario.excitation
    if isinstance(ex, RideFileExcitation):
        path = Path(ex.path) if Path(ex.path).is_absolute() else loaded.base_dir / ex.path
        try:
            inputs["ride_file_sha256"] = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            inputs["ride_file_sha256"] = None
    ctrl = loaded.scenario.controller
    if isinstance(ctrl, PythonConfig):  # an edited plugin is rerun
        inputs["controller_source_sha256"] = source_sha256(ctrl.class_, loaded.base_dir)
    blob = json.dumps({"twin": __version__, "scenario": resolved, "inputs": inputs}, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


class Cache:
    """Finished variants in ``folder`` (created on first write)."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def get(self, key: str) -> dict | None:
        """The stored outcome of ``key``, or None (unknown, unreadable or from another version)."""
        try:
            row = json.loads(self._path(key).read_text())
        except (OSError, ValueError):
            return None
        if not isinstance(row, dict) or row.get("key") != key or row.get("status") not in CACHED_STATUSES:
            return None
        return row

    def put(self, key: str, row: dict) -> bool:
        """Store ``row`` if its status is worth reusing; True if stored."""
        if row.get("status") not in CACHED_STATUSES:
            return False
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self._path(key)
        write_text(path, json.dumps({**row, "key": key}), shared=True)  # workers of one sweep may store the same row
        return True
