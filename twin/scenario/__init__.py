"""Scenario files (TOML): typed, validated description of one test.

A scenario names the excitation, the controller, rig/model overrides, rates,
duration, seed and expectations (bounds on metrics). Quantities are bare SI
numbers or strings with units (``"0.3 in"``, ``"71.2 psi"``, ``"5 gal"``,
``"11 rad/s"``). ``--set key=value`` overrides use the same dotted keys.

Errors are raised as :class:`ScenarioError`, one line naming the file, the
dotted key and what was expected (``<file>: <key>: <expected>``); a problem
caused by a ``--set`` item names that item too. Entries of arrays are shown
1-based, e.g. ``expect[2].max`` for the second ``[[expect]]`` table.

* :mod:`.model`: the schema (:class:`Scenario`, ``[physics]``, ``[[expect]]``) and :class:`LoadedScenario`;
* :mod:`.loading`: :func:`load` (a file), :func:`load_text`, :func:`load_dict`, :func:`validate`, the calibration choice;
* :mod:`.overrides`: ``--set`` items (:func:`parse_override`, :func:`apply_overrides`);
* :mod:`.errors`: the wording of the one-line errors;
* :mod:`.command`: the commanded base motion (:class:`Command` block by block, :func:`command_signal`) and the ride-file check.

The excitation tables are :mod:`twin.excitation`'s, the controller tables
:mod:`twin.control`'s, the rig table :class:`twin.rig.params.RigParams`, the metric
catalogue :data:`twin.scenario.metric_names.METRIC_NAMES`.

It may import :mod:`twin.control`, :mod:`twin.excitation`, :mod:`twin.rig` and :mod:`twin.util`, the layers below
it (docs/architecture.md); the simulation, the files and the apps import it.
"""

from __future__ import annotations

from ..util.errors import ScenarioError
from ..util.toml_files import read_toml
from .command import Command, check_inputs, command_signal
from .loading import load, load_dict, load_text, validate
from .model import MAX_PHYSICS_RATE, MIN_PHYSICS_RATE, Expectation, LoadedScenario, PhysicsConfig, Scenario, dump_resolved
from .overrides import apply_overrides, parse_override

__all__ = [
    "Scenario",
    "ScenarioError",
    "LoadedScenario",
    "Expectation",
    "PhysicsConfig",
    "MIN_PHYSICS_RATE",
    "MAX_PHYSICS_RATE",
    "load",
    "load_text",
    "load_dict",
    "validate",
    "apply_overrides",
    "parse_override",
    "read_toml",
    "check_inputs",
    "Command",
    "command_signal",
    "dump_resolved",
]
