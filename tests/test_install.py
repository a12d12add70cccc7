"""A built wheel, installed in a fresh virtual environment, runs a scenario from a folder outside the repository.

The wheel is built from a copy of the package's sources (so the checkout gets no ``build/``), installed with
``--no-deps`` into a venv that borrows the dependencies (mujoco, numba, ...) of the interpreter running the tests
through a ``.pth`` line, and run with no ``PYTHONPATH`` from a temporary folder: the run can only use the installed
copy and its packaged rig model. Building needs the build backend (``setuptools>=77``): from this interpreter when it
has it, else from the package index; the test skips when that index cannot be reached.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = "Scripts" if os.name == "nt" else "bin"
OFFLINE = (
    "NewConnectionError",
    "Network is unreachable",
    "Temporary failure in name resolution",
    "Name or service not known",
    "No matching distribution found",
    "Could not find a version that satisfies",
    "ProxyError",
    "ConnectTimeout",
    "ReadTimeout",
)
"""pip's words for a package index it cannot reach (or one without the build backend)."""

pytestmark = pytest.mark.slow


def _has(dist: str, major: int = 0) -> bool:
    try:
        return int(metadata.version(dist).split(".")[0]) >= major
    except metadata.PackageNotFoundError:
        return False


def _run(cmd: list, cwd: Path, env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def _build_wheel(tmp: Path, env: dict) -> Path:
    """The wheel of a copy of pyproject.toml, README.md and twin/ (what the build reads)."""
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "twin", src / "twin", ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-cache-dir", "-w", tmp / "dist", src]
    local_backend = _has("setuptools", 77) and _has("wheel")
    if local_backend:
        cmd.append("--no-build-isolation")
    proc = _run(cmd, tmp, {**env, "PIP_RETRIES": "1", "PIP_TIMEOUT": "15"})
    if proc.returncode != 0 and not local_backend and any(word in proc.stdout + proc.stderr for word in OFFLINE):
        pytest.skip("no package index reachable for the build backend (setuptools>=77, wheel): " + (proc.stderr.strip().splitlines() or ["?"])[-1])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (wheel,) = (tmp / "dist").glob("twin-*.whl")
    return wheel


def _venv(tmp: Path, wheel: Path, env: dict) -> Path:
    """A fresh venv with ``wheel`` installed and this interpreter's site-packages behind it; its python."""
    venv = tmp / "venv"
    proc = _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp, env)
    assert proc.returncode == 0, proc.stderr
    python = venv / BIN / ("python.exe" if os.name == "nt" else "python")
    purelib = _run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp, env).stdout.strip()
    # the dependencies; a plain path line, so the .pth files there (an editable twin's finder) are not processed
    deps = site.getsitepackages() + ([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])
    Path(purelib, "_twin_test_dependencies.pth").write_text("".join(f"{d}\n" for d in deps))
    # --ignore-installed: the dependencies' folder may list a twin of its own; never uninstall it from there
    proc = _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index", "--ignore-installed", wheel], tmp, env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return python


def test_built_wheel_runs_a_scenario_and_a_sweep_outside_the_repository(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP")}
    wheel = _build_wheel(tmp_path, env)
    python = _venv(tmp_path, wheel, env)
    venv = python.parent.parent.resolve()
    work = tmp_path / "work"
    work.mkdir()

    probe = (
        "import json, mujoco, twin, twin.rig.model; mujoco.MjModel.from_xml_path(str(twin.rig.model.ASSETS / 'scene.xml'));"
        "print(json.dumps({'twin': twin.__file__, 'rig': str(twin.rig.model.RIG_XML)}))"
    )
    proc = _run([python, "-c", probe], work, env)
    assert proc.returncode == 0, proc.stderr
    where = json.loads(proc.stdout)
    for path in where.values():  # the installed copy and its packaged model, not the repository's
        assert Path(path).resolve().is_relative_to(venv), where
        assert not Path(path).resolve().is_relative_to(ROOT), where

    shutil.copy2(ROOT / "scenarios" / "default.toml", work / "default.toml")
    twin = venv / BIN / "twin"
    proc = _run([twin, "run", "default.toml", "--set", "duration='2 s'", "--set", "settle_time='1 s'", "--no-record", "--out", "X"], work, env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    metrics = json.loads((work / "X" / "metrics.json").read_text())
    assert metrics["status"] == "completed", metrics

    # a sweep: its worker processes (python -m twin.sweep.serve) import the installed copy too
    (work / "tiny.toml").write_text(
        'name = "tiny"\nbase = "default.toml"\nset = ["duration=\'2 s\'", "settle_time=\'1 s\'"]\n'
        'controllers = [{ type = "closed" }]\n\n[[parameter]]\nkey = "rig.carrier.mass"\nvalues = ["200 kg", "250 kg"]\n'
    )
    proc = _run([twin, "sweep", "tiny.toml", "--workers", "1", "--out", "S", "--progress", "off"], work, env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "2 completed" in proc.stdout, proc.stdout
