"""The commanded base motion of a loaded scenario, and the load-time check that its inputs exist.

The command is generated with NumPy's floating-point warnings silenced: a command that overflows is refused in
one line (:func:`command_signal`), never announced by a screenful of ``RuntimeWarning``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..control import PythonConfig
from ..control.plugins import PluginError
from ..excitation import RideFileError, RideFileExcitation
from ..units import INCH
from .model import LoadedScenario


def check_inputs(loaded: LoadedScenario) -> None:
    """Checks that need the file system (e.g. that a ride file exists and covers the run, that a plugin controller loads and builds)."""
    ctrl = loaded.scenario.controller
    if isinstance(ctrl, PythonConfig):
        try:
            ctrl.build(loaded.base_dir)
        except PluginError as err:
            raise loaded.error(err.key, err.message) from None
    ex = loaded.scenario.excitation
    if isinstance(ex, RideFileExcitation):
        path = Path(ex.path)
        if not path.is_absolute():
            path = loaded.base_dir / path
        try:
            is_file = path.is_file()
        except (OSError, ValueError):  # a name too long for the file system, a NUL character
            is_file = False
        if not is_file:
            raise loaded.error(
                "excitation.path", f"expected a ride file (CSV time,displacement; relative paths start at the scenario's folder), {path} not found"
            )
        t = np.array([0.0, loaded.scenario.duration])
        try:
            with np.errstate(all="ignore"):
                ex._generate(t, loaded.scenario.seed, loaded.base_dir)
        except RideFileError as err:
            raise loaded.error("excitation.path", str(err)) from None


def command_signal(loaded: LoadedScenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Commanded base displacement [m] and velocity [m/s] at times ``t`` [s].

    Raises :class:`~.errors.ScenarioError` on ``excitation`` when the command is not finite or leaves the
    shaker's stroke (``rig.shaker.stroke``, either side of mid-stroke).
    """
    s = loaded.scenario
    try:
        with np.errstate(all="ignore"):
            x, v = s.excitation.generate(t, s.seed, loaded.base_dir)
    except RideFileError as err:
        raise loaded.error("excitation.path", str(err)) from None
    except ValueError as err:
        raise loaded.error("excitation", f"expected a valid excitation: {err}") from None
    if not np.all(np.isfinite(x)):
        raise loaded.error("excitation", "expected a finite command; this one overflows (check the amplitudes, the scale, the ride file's values)")
    stroke = s.rig.shaker.stroke
    if x.size and np.max(np.abs(x)) > stroke:
        i = int(np.argmax(np.abs(x)))
        raise loaded.error(
            "excitation",
            f"expected a base motion within the shaker's stroke (rig.shaker.stroke = +-{stroke * 1000:g} mm, {stroke / INCH:g} in), "
            f"the command reaches {x[i] * 1000:.6g} mm ({x[i] / INCH:.4g} in) at t = {t[i]:g} s",
        )
    if not np.all(np.isfinite(v)):
        raise loaded.error("excitation", "expected a finite command; its velocity is not finite")
    return x, v
