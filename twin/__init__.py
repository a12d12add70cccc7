"""twin: digital twin of a semi-active pneumatic-suspension test rig.

The rig (J. Wang, Iowa State University, 2012): a hydraulic shaker moves a base
table; a 229.6 kg carrier rides on a sleeve air spring between vertical guides;
the air spring breathes through a pipe and a proportional solenoid valve into a
5 gal accumulator. MuJoCo carries the mechanics, :mod:`twin.rig.pneumatics` the
thermodynamics, :mod:`twin.run.simulation` steps them together, and :func:`twin.run_scenario`
(:mod:`twin.api`) runs a scenario end to end as ``twin run`` does.

Conventions: SI units; Xr = Xs - Xd (air-spring extension positive); pressures
absolute unless the name ends in ``_gauge``.
"""

from .version import __version__

__all__ = ["Run", "run_scenario", "load_scenario", "linearize", "__version__"]


def __getattr__(name: str):
    """``twin.run_scenario``, ``twin.Run`` and ``twin.load_scenario`` (:mod:`twin.api`) and ``twin.linearize``
    (:mod:`twin.analysis.linear_twin`), imported on first use so that ``import twin`` stays cheap."""
    if name in ("Run", "run_scenario", "load_scenario"):
        from . import api

        return getattr(api, name)
    if name == "linearize":
        from .analysis.linear_twin import linearize

        return linearize
    raise AttributeError(f"module 'twin' has no attribute {name!r}")
