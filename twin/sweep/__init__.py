"""Design what-if sweeps: many variants of a scenario, in parallel, on one machine or a Dask cluster.

A sweep file (``SWEEP.toml``, :mod:`.spec`) names a base scenario and the
scenario keys to vary; :mod:`.variants` turns it into variants (each the base
plus ``--set`` overrides); :mod:`.runner` resolves them, reuses finished ones
(:mod:`.cache`), runs the rest on a backend (:mod:`.backends`, the shared :mod:`twin.batch`
backends: local worker processes by default, Dask with a scheduler address), each through
:func:`.worker.run_variant`, and writes the results table (:mod:`.table`) and
plots (:mod:`.plots`). ``mode = "optimize"`` (:mod:`.study`) is searched by Optuna instead (:mod:`.optimize`,
its pictures :mod:`.optimize_plots`); :mod:`.start` sends each to its runner.

    >>> from twin import sweep
    >>> run = sweep.run(sweep.load("scenarios/sweeps/accumulator_voltage.toml"))
    >>> run.counts

An app (docs/architecture.md): it may import the run API, the batch runner, everything below them and the other
apps.
"""

from __future__ import annotations

from .pareto import pareto_front
from .runner import SweepRun
from .spec import SweepError, SweepSpec, load, parse
from .start import run
from .table import read
from .variants import Variant, generate

__all__ = ["SweepError", "SweepSpec", "SweepRun", "Variant", "load", "parse", "generate", "run", "read", "pareto_front"]
