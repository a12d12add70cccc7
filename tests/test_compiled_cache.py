"""The compiled kernels are compiled once and loaded by every later process (twin/rig/compiled.py): a process that
runs the single circuit and a network rig after one that did saves nothing to Numba's cache. A kernel whose cache
key changes from process to process (a compiled function in its closure: its pickle holds a fresh uuid) would compile
again in every run (1.5-5 s each for the network loop, as it did until 2026-12-25)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RUNS = f"""
import twin
twin.run_scenario({str(ROOT / "scenarios" / "default.toml")!r}, overrides={{"duration": "0.3 s", "settle_time": "0.1 s"}}, plots=False)
twin.run_scenario({str(ROOT / "scenarios" / "rigs" / "beam_two_springs_pitch.toml")!r}, overrides={{"duration": "0.3 s", "settle_time": "0.1 s"}}, plots=False)
"""


def _saved(env: dict) -> list[str]:
    proc = subprocess.run([sys.executable, "-c", RUNS], capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return [line for line in proc.stdout.splitlines() if line.startswith("[cache] data saved")]


def test_a_second_process_loads_every_kernel_from_the_cache_and_compiles_none():
    env = {**os.environ, "NUMBA_DEBUG_CACHE": "1"}
    _saved(env)  # compiles what the cache lacks (a fresh checkout, an edited module)
    assert _saved(env) == []
