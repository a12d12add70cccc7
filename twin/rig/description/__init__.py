"""Rig descriptions: a rig as data — the carrier, its shaker posts, a pneumatic network of named elements, its instruments.

* :mod:`.schema`: the tables of a description file (``twin/assets/rigs/*.toml`` ships ``wang2012``, the thesis rig);
* :mod:`.network`: the chambers and flow paths, and the checks that refuse what cannot be a rig;
* :mod:`.catalogue`: finding a description by name or path and reading it (:func:`load_description`);
* :mod:`.single`: the thesis's single-circuit layout, run by the single-circuit model of :mod:`twin.rig.params`'s groups;
* :mod:`.trim`: the static equilibrium at nominal height (spring loads, pressures, gas masses);
* :mod:`.mjcf`: the MJCF of any description, at rest at its trim.

Part of :mod:`twin.rig`: it imports the rig's parameters and :mod:`twin.util`, nothing that runs.
"""

from __future__ import annotations

from .catalogue import DEFAULT_RIG, Described, load_description, rig_path, shipped_rigs
from .schema import RigDescription

__all__ = ["DEFAULT_RIG", "Described", "RigDescription", "load_description", "rig_path", "shipped_rigs"]
