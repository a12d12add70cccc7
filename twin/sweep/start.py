"""``twin.sweep.run``: a sweep file's mode decides who runs it: :func:`twin.sweep.runner.run` for a grid, zip or
sampled sweep, :func:`twin.sweep.optimize.run_study` for ``mode = "optimize"``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .runner import SweepRun
from .runner import run as run_variants
from .spec import SweepError, SweepSpec
from .worker import run_variant


def run(spec: SweepSpec, out: str | Path | None = None, **options: Any) -> SweepRun:
    """Run ``spec`` into ``out`` (default ``sweeps/<spec.name>``); ``options`` as :func:`twin.sweep.runner.run`
    takes them (an optimization uses ``workers``, ``scheduler``, ``fresh``, ``progress``, ``plots``, ``log``,
    ``task_fn`` and ``calibration``; a sweep's ``record``, ``plot_timing``, ``frf`` and ``controllers`` do not apply to it)."""
    if spec.mode != "optimize":
        return run_variants(spec, out, **options)
    from .optimize import run_study

    unused = {"record", "plot_timing", "frf", "controllers"} & {k for k, v in options.items() if v}
    if unused:  # its trials keep no run folders: rerun a trial with its row's command
        raise SweepError(f"{spec.source}: mode: an optimization takes no {' or '.join(sorted(unused))} (rerun a trial with the command in its row)")
    return run_study(
        spec,
        Path(out) if out is not None else Path("sweeps") / spec.name,
        workers=options.get("workers"),
        scheduler=options.get("scheduler"),
        fresh=bool(options.get("fresh", False)),
        progress=options.get("progress"),
        plots=bool(options.get("plots", True)),
        log=options.get("log"),
        task_fn=options.get("task_fn", run_variant),
        calibration=options.get("calibration"),
    )
