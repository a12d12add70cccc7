"""The channels a described rig records, named after its elements, and where each sits in a sample row.

Names carry the element and the SI unit (as :mod:`twin.rig.channels` does for the single circuit):

* ``t_s``; per post ``xd_cmd_<post>_m``, ``xd_<post>_m``, ``shaker_force_<post>_n``;
* the carrier: ``xs_m`` (heave of its centre of mass, up), ``as_m_s2`` (its acceleration, gravity excluded),
  ``pitch_rad`` and ``pitch_rate_rad_s`` (front down positive), ``roll_rad`` and ``roll_rate_rad_s`` (left up
  positive) for the freedoms it has;
* per spring ``xs_<spring>_m`` (the carrier above it), ``xr_<spring>_m`` (its stroke, extension positive),
  ``xr_dot_<spring>_m_s``, ``spring_force_<spring>_n``;
* per gas chamber (spring or volume) ``p_<name>_pa`` (absolute), ``t_<name>_k``, ``m_<name>_kg``;
* per path ``mdot_<path>_kg_s`` (from its ``between[0]`` to ``between[1]`` positive);
* per commanded valve (proportional, on/off) ``valve_voltage_<valve>_v``, ``valve_opening_<valve>`` (0..1); per
  levelling valve ``valve_opening_<valve>_fill``, ``valve_opening_<valve>_exhaust`` and ``levelling_error_<valve>_m``
  (the averaged height error it acts on, above trim positive); per check valve ``valve_opening_<valve>``;
* per piston volume ``piston_command_<volume>_m`` (the commanded position, 0 at ``volume``), ``piston_position_<volume>_m``
  and ``piston_force_<volume>_n`` (the load on its actuator, ``(P - Pa) A``, positive pushing the piston out);
* the transducers ``sensor_<instrument>_v`` of the ``[instruments]`` table (:func:`instruments`); without one a
  position transducer above each spring (``sensor_xs_<spring>_v``) and on each post (``sensor_xd_<post>_v``), a
  pressure transducer on each spring (``sensor_p_<spring>_v``, gauge), with the ``[sensors]`` sensitivities,
  noise and A/D.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..channels import unit_of
from .catalogue import Described
from .network import measured

CARRIER_CHANNELS = ("xs_m", "as_m_s2", "pitch_rad", "pitch_rate_rad_s", "roll_rad", "roll_rate_rad_s")
"""The carrier's channels, in the order of :attr:`Columns.carrier`."""


@dataclass(frozen=True)
class Columns:
    """Column of each channel in a sample row (-1: the rig has no such quantity), per element in the description's order."""

    names: tuple[str, ...]
    posts: np.ndarray  # (posts, 3): xd_cmd, xd, shaker_force
    carrier: np.ndarray  # (6,): CARRIER_CHANNELS
    springs: np.ndarray  # (springs, 4): xs above it, xr, xr_dot, force
    chambers: np.ndarray  # (chambers, 3): p, t, m (-1 for a fixed pressure)
    paths: np.ndarray  # (paths,): mdot
    valves: np.ndarray  # (commanded valves, 2): voltage, opening
    sensors: np.ndarray  # (instruments,): sensor_<instrument>_v of each transducer (:func:`instruments`)
    automatic: np.ndarray  # (automatic openings,): valve_opening_<name> of each levelling valve's two ways and each check valve
    levelling: np.ndarray  # (levelling valves,): levelling_error_<valve>_m, the averaged height error it acts on
    pistons: np.ndarray  # (piston volumes, 3): piston_command_<volume>_m, piston_position_<volume>_m, piston_force_<volume>_n

    def unit(self, name: str) -> str:
        """The SI unit of channel ``name`` (:func:`twin.rig.channels.unit_of`, by its suffix; ``1`` for a valve opening)."""
        return unit_of(name)


def columns(
    described: Described,
    chambers: tuple[str, ...],
    paths: tuple[str, ...],
    valves: tuple[str, ...],
    automatic: tuple[str, ...],
    pistons: tuple[str, ...] = (),
) -> Columns:
    """The row layout of ``described`` (``chambers``, ``paths``, ``valves`` (commanded), ``automatic``, ``pistons``: the network model's orders)."""
    d = described.description
    names: list[str] = []

    def add(name: str) -> int:
        names.append(name)
        return len(names) - 1

    add("t_s")
    posts = np.array([[add(f"xd_cmd_{p}_m"), add(f"xd_{p}_m"), add(f"shaker_force_{p}_n")] for p in d.posts], dtype=np.int64).reshape(-1, 3)
    has = {"xs_m": True, "as_m_s2": True, "pitch_rad": d.carrier.dof != "heave", "pitch_rate_rad_s": d.carrier.dof != "heave"}
    has["roll_rad"] = has["roll_rate_rad_s"] = d.carrier.dof == "heave_pitch_roll"
    carrier = np.array([add(name) if has[name] else -1 for name in CARRIER_CHANNELS], dtype=np.int64)
    springs = np.array(
        [[add(f"xs_{s}_m"), add(f"xr_{s}_m"), add(f"xr_dot_{s}_m_s"), add(f"spring_force_{s}_n")] for s in d.springs], dtype=np.int64
    ).reshape(-1, 4)
    kinds = described.network.chambers
    table = [[add(f"p_{c}_pa"), add(f"t_{c}_k"), add(f"m_{c}_kg")] if kinds[c] in ("springs", "volumes") else [-1, -1, -1] for c in chambers]
    chamber_cols = np.array(table, dtype=np.int64).reshape(-1, 3)
    path_cols = np.array([add(f"mdot_{p}_kg_s") for p in paths], dtype=np.int64)
    valve_cols = np.array([[add(f"valve_voltage_{v}_v"), add(f"valve_opening_{v}")] for v in valves], dtype=np.int64).reshape(-1, 2)
    automatic_cols = np.array([add(f"valve_opening_{a}") for a in automatic], dtype=np.int64)
    levelling = np.array([add(f"levelling_error_{v}_m") for v, spec in d.valves.items() if spec.kind == "levelling"], dtype=np.int64)
    sensors = np.array([add(f"sensor_{name}_v") for name, _, _ in instruments(described)], dtype=np.int64)
    piston_cols = np.array(
        [[add(f"piston_command_{v}_m"), add(f"piston_position_{v}_m"), add(f"piston_force_{v}_n")] for v in pistons], dtype=np.int64
    ).reshape(-1, 3)
    return Columns(tuple(names), posts, carrier, springs, chamber_cols, path_cols, valve_cols, sensors, automatic_cols, levelling, piston_cols)


def LEVELLING_METRICS(valve: str) -> tuple[str, ...]:  # noqa: N802 - a table by valve name
    """A levelling valve's metrics: ``relevel_time_<valve>_s`` (from the last load change until its spring's height error
    stays inside the dead band; NaN if it is outside at the end), ``peak_height_error_<valve>_m`` (the largest |Xr|
    after the first load change, over the whole run without one), ``air_used_<valve>_kg`` and ``air_used_<valve>_nl``
    (the air it filled in, in normal litres at 0 degC and 1013.25 hPa, DIN 1343), ``air_vented_<valve>_kg``."""
    return (f"relevel_time_{valve}_s", f"peak_height_error_{valve}_m", f"air_used_{valve}_kg", f"air_used_{valve}_nl", f"air_vented_{valve}_kg")


def PISTON_METRICS(volume: str) -> tuple[str, ...]:  # noqa: N802 - a table by volume name
    """A piston volume's metrics: ``piston_energy_<volume>_j`` (the work its actuator did on the gas where it pushed: what
    an actuator that cannot take energy back spends) and ``piston_work_<volume>_j`` (the net work on the gas), both
    over the whole run (the settle time spends energy too); ``rms_piston_position_<volume>_m`` and
    ``max_abs_piston_force_<volume>_n`` (the largest load on the actuator, ``|P - Pa| A``) after the settle time."""
    return (f"piston_energy_{volume}_j", f"piston_work_{volume}_j", f"rms_piston_position_{volume}_m", f"max_abs_piston_force_{volume}_n")


def metric_names(described: Described) -> tuple[str, ...]:
    """The metrics of a run of ``described``, in the order of ``metrics.json`` (:mod:`twin.run.network_metrics` computes them).

    Per post ``rms_xd_<post>_m``, ``shaker_tracking_rms_<post>_m``; the carrier's ``rms_xs_m``, the comfort metrics
    of its heave acceleration (``rms_as_m_s2``, ``rms_as_wk_m_s2``, ``vdv_m_s1_75``, ``crest_factor``) and the RMS of
    its pitch and roll and their rates; per spring ``rms_xs_<spring>_m``, ``rms_xr_<spring>_m``,
    ``max_abs_xr_<spring>_m``, ``bumpstop_hits_<spring>``; per gas chamber ``p_min_<name>_pa``, ``p_max_<name>_pa``;
    per levelling valve (:data:`LEVELLING_METRICS`) the time to re-level, the peak height error and the air used; per
    piston volume (:data:`PISTON_METRICS`) its actuator's energy and work, its position and load; the
    totals ``bumpstop_hits`` and ``max_abs_xr_m``; ``sim_time_s``, ``wall_time_s``, ``realtime_factor``.
    """
    d = described.description
    names = [m for p in d.posts for m in (f"rms_xd_{p}_m", f"shaker_tracking_rms_{p}_m")]
    names += ["rms_xs_m", "rms_as_m_s2", "rms_as_wk_m_s2", "vdv_m_s1_75", "crest_factor"]
    if d.carrier.dof != "heave":
        names += ["rms_pitch_rad", "rms_pitch_rate_rad_s"]
    if d.carrier.dof == "heave_pitch_roll":
        names += ["rms_roll_rad", "rms_roll_rate_rad_s"]
    names += [m for s in d.springs for m in (f"rms_xs_{s}_m", f"rms_xr_{s}_m", f"max_abs_xr_{s}_m", f"bumpstop_hits_{s}")]
    gas = [c for c, kind in described.network.chambers.items() if kind in ("springs", "volumes")]
    names += [m for c in gas for m in (f"p_min_{c}_pa", f"p_max_{c}_pa")]
    levelling = [v for v, spec in d.valves.items() if spec.kind == "levelling"]
    names += [m for v in levelling for m in LEVELLING_METRICS(v)]
    names += [m for v, spec in d.volumes.items() if spec.is_piston for m in PISTON_METRICS(v)]
    return (*names, "bumpstop_hits", "max_abs_xr_m", "sim_time_s", "wall_time_s", "realtime_factor")


def instruments(described: Described) -> list[tuple[str, str, str]]:
    """The rig's transducers as ``(name, kind, element)``: its ``[instruments]`` table, or the defaults (module docstring).

    ``kind``: ``above_spring`` (the carrier's position above that spring), ``on_post`` (the post's table), ``pressure``
    (the chamber's gauge pressure)."""
    d = described.description
    if not d.instruments:
        return (
            [(f"xs_{s}", "above_spring", s) for s in d.springs]
            + [(f"xd_{p}", "on_post", p) for p in d.posts]
            + [(f"p_{s}", "pressure", s) for s in d.springs]
        )
    out = []
    for name, spec in d.instruments.items():
        table, element = measured(d, name)
        out.append((name, "pressure" if spec.kind == "pressure" else ("above_spring" if table == "springs" else "on_post"), element))
    return out
