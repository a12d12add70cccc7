"""A finished run in memory (:class:`Run`): what its run folder holds, the type every reader of a run shares (the run
API returns it, the pictures and the JUnit report read it). ``twin.Run`` and ``twin.api.Run`` are this class."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from ..run.simulation import Event, RunResult
    from ..scenario import LoadedScenario
    from .baseline.diff import Verdict


@dataclass
class Run:
    """One finished run: what the run folder holds, in memory.

    Attributes
    ----------
    loaded : the validated scenario that ran (:class:`~twin.scenario.LoadedScenario`)
    result : the simulation's :class:`~twin.run.simulation.RunResult` (channels, events, counters)
    metrics : the run's metrics (SI, the unit in each name; :data:`twin.scenario.METRIC_NAMES`), NaN where undefined
    document : the content of ``metrics.json`` (metrics, events, verdicts, ``passed``; NaN as None)
    folder : the run folder written, or None when the run was not written to disk
    notes : one line for each file the folder's writing left out on purpose (a plot a run too short cannot have)
    """

    loaded: LoadedScenario
    result: RunResult
    metrics: dict[str, Any]
    document: dict[str, Any]
    folder: Path | None = None
    notes: list[str] = field(default_factory=list)
    """What writing the folder left out and why (e.g. ``no spectra.png: 40 samples after the settle time ...``)."""
    baseline: Verdict | None = None
    """The run held against a baseline (``run_scenario(baseline=...)``): :class:`twin.files.baseline.diff.Verdict`, else None."""

    @property
    def status(self) -> str:
        """``completed``, ``interlock``, ``diverged``, ``controller_error`` or ``interrupted``."""
        return self.result.status

    @property
    def passed(self) -> bool:
        """The run completed, every expectation held and, held against a baseline, it stayed inside (what makes ``twin run`` exit 0)."""
        return bool(self.document["passed"])

    @property
    def verdicts(self) -> list[dict[str, Any]]:
        """One entry per expectation: ``name``, ``value``, ``bound``, ``passed``."""
        return self.document["expectations"]

    @property
    def warnings(self) -> list[str]:
        """One line each about a verdict a reader should not take at face value (stops hit, no isolation, near an interlock)
        and about values read in a unit the writer may not have meant (:mod:`twin.files.report.cautions`); also in ``metrics.json``."""
        return self.document["warnings"]

    @property
    def events(self) -> list[Event]:
        """What happened, in time order (bump-stop hits, the stopping event)."""
        return self.result.events

    @property
    def channels(self) -> dict[str, np.ndarray]:
        """Every recorded channel, one sample per control period: ``{name: array}``, SI, the unit in the name."""
        return self.result.channels

    @property
    def as_written(self) -> dict[str, str]:
        """Every quantity the scenario (file and overrides) gave in a unit of its own, as given: ``{"rig.accumulator.volume":
        "2 gal", "duration": "8 s"}`` beside the SI values of :attr:`loaded` (``run.loaded.scenario.rig.accumulator.volume``
        is 0.00757 m³); also ``as_written`` in ``scenario.resolved.json``."""
        from ..scenario.written import written_quantities

        return written_quantities(self.loaded.raw)

    @property
    def units(self) -> dict[str, str]:
        """SI unit of each channel (``"1"`` for a ratio and for a controller's signal whose name ends in no unit)."""
        from ..rig.channels import unit_of

        return {name: unit_of(name) for name in self.result.channels}

    def to_pandas(self):
        """The channels as a ``pandas.DataFrame`` indexed by ``t_s`` (needs pandas: ``pip install 'twin[frames]'``)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Run.to_pandas needs pandas: pip install 'twin[frames]' (or pandas)") from None
        frame = pd.DataFrame(
            {name: values for name, values in self.channels.items() if name != "t_s"}, index=pd.Index(self.channels["t_s"], name="t_s")
        )
        frame.attrs["units"] = self.units
        frame.attrs["scenario"] = self.loaded.scenario.name
        return frame

    def to_xarray(self):
        """The channels as an ``xarray.Dataset`` on the time coordinate ``t_s``, each variable's unit in ``attrs["units"]``
        (needs xarray: ``pip install 'twin[frames]'``)."""
        try:
            import xarray as xr
        except ImportError:
            raise ImportError("Run.to_xarray needs xarray: pip install 'twin[frames]' (or xarray)") from None
        units = self.units
        variables = {name: ("t_s", values, {"units": units[name]}) for name, values in self.channels.items() if name != "t_s"}
        return xr.Dataset(
            variables,
            coords={"t_s": ("t_s", self.channels["t_s"], {"units": "s"})},
            attrs={"scenario": self.loaded.scenario.name, "status": self.status},
        )
