"""The twin quantities a channel map may name for a scenario's rig: the single-spring rig's, or a described network rig's.

The single-spring rig's are :data:`twin.measured.channel_map.QUANTITIES` (``xd``, ``xs``, ``xr``, ``ps``, ``pr``,
``valve_voltage``, ``as``). A network rig's are named after its elements, as its channels are
(:mod:`twin.rig.description.channels`): ``xd_<post>`` (each post's achieved displacement), ``xs`` (the carrier's
heave at its centre of mass), ``as`` (its acceleration), ``pitch`` and ``roll`` (where it has them, rad),
``xs_<spring>`` (the carrier above a spring), ``xr_<spring>`` (its stroke), ``p_<chamber>`` (a spring's or volume's
pressure) and ``valve_voltage_<valve>`` (each commanded valve's driver voltage).
"""

from __future__ import annotations

from ..rig.description.gas import COMMANDED
from .channel_map import QUANTITIES


def quantities_of(loaded) -> dict[str, tuple[str, str, str]]:
    """Twin quantity -> (its channel name, SI unit, what it is) for the rig of the loaded scenario ``loaded``."""
    if not loaded.is_network:
        return dict(QUANTITIES)
    described = loaded.rig_description
    d = described.description
    out: dict[str, tuple[str, str, str]] = {f"xd_{p}": (f"xd_{p}_m", "m", f"achieved displacement of post {p}") for p in d.posts}
    out["xs"] = ("xs_m", "m", "carrier heave at its centre of mass")
    out["as"] = ("as_m_s2", "m/s**2", "carrier heave acceleration")
    if d.carrier.dof != "heave":
        out["pitch"] = ("pitch_rad", "rad", "carrier pitch, front down")
    if d.carrier.dof == "heave_pitch_roll":
        out["roll"] = ("roll_rad", "rad", "carrier roll, left up")
    for s in d.springs:
        out[f"xs_{s}"] = (f"xs_{s}_m", "m", f"carrier displacement above spring {s}")
        out[f"xr_{s}"] = (f"xr_{s}_m", "m", f"stroke of spring {s}")
    for c, kind in described.network.chambers.items():
        if kind in ("springs", "volumes"):
            out[f"p_{c}"] = (f"p_{c}_pa", "Pa", f"pressure of {kind[:-1]} {c}")
    for v, spec in d.valves.items():
        if spec.kind in COMMANDED:
            out[f"valve_voltage_{v}"] = (f"valve_voltage_{v}_v", "V", f"driver voltage of valve {v}")
    return out
