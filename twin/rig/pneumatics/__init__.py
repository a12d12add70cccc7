"""Thermodynamics of air spring + pipe + valve + accumulator, free of MuJoCo.

Two models share one interface (:class:`~twin.rig.pneumatics.base.PneumaticModel`):

* ``physical`` (default): mass and energy balance per chamber with wall heat
  exchange, compressible flow through the valve and pipe (:mod:`.flow`).
* ``thesis``: the thesis's Eq. 3.25 family (laminar pipe conductance scaled by
  Kcr = g(V)), implemented as published, with its unit reading documented.

:mod:`.network` is the ``physical`` model of a whole described network (chambers joined by flow paths), with
the single circuit's step for every element (bit for bit the ``physical`` model on the thesis's layout).

Part of :mod:`twin.rig`: it may import the rig's parameters, the compiled-kernel settings and :mod:`twin.util`;
neither the stepping loop nor the MuJoCo model (an import contract).
"""

from __future__ import annotations

from ..params import RigParams
from .base import PneumaticModel
from .physical import PhysicalModel
from .thesis import ThesisModel

MODELS: dict[str, type[PneumaticModel]] = {"physical": PhysicalModel, "thesis": ThesisModel}


def make_model(name: str, params: RigParams) -> PneumaticModel:
    """Build the pneumatic model ``name`` ('physical' or 'thesis') at its operating point."""
    try:
        cls = MODELS[name]
    except KeyError:
        raise ValueError(f"unknown pneumatic model {name!r}; expected one of {sorted(MODELS)}") from None
    return cls(params)


__all__ = ["MODELS", "PneumaticModel", "PhysicalModel", "ThesisModel", "make_model"]
