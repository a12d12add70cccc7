"""The commanded base motion of a loaded scenario, and the load-time check that its inputs exist."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..excitation import RideFileError, RideFileExcitation
from .model import LoadedScenario


def check_inputs(loaded: LoadedScenario) -> None:
    """Checks that need the file system (e.g. that a ride file exists and covers the run)."""
    ex = loaded.scenario.excitation
    if isinstance(ex, RideFileExcitation):
        path = Path(ex.path)
        if not path.is_absolute():
            path = loaded.base_dir / path
        if not path.is_file():
            raise loaded.error(
                "excitation.path", f"expected a ride file (CSV time,displacement; relative paths start at the scenario's folder), {path} not found"
            )
        t = np.array([0.0, loaded.scenario.duration])
        try:
            ex._generate(t, loaded.scenario.seed, loaded.base_dir)
        except RideFileError as err:
            raise loaded.error("excitation.path", str(err)) from None


def command_signal(loaded: LoadedScenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commanded base displacement [m] and velocity [m/s] at times ``t`` [s]."""
    s = loaded.scenario
    try:
        x, v = s.excitation.generate(t, s.seed, loaded.base_dir)
    except RideFileError as err:
        raise loaded.error("excitation.path", str(err)) from None
    except ValueError as err:
        raise loaded.error("excitation", f"expected a valid excitation: {err}") from None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise loaded.error("excitation", "expected a finite command; this one is not finite")
    return x, v
