"""Names, units and meaning of every recorded channel.

A run's time series is a dict of equal-length arrays keyed by these names
(unit suffix in the name). Controllers add their own channels with the prefix
``ctrl_`` (see :class:`twin.control.base.Controller.signals`).

The physical channels of :data:`CHANNELS` are, in their order, the columns of
the simulator's sample rows (:data:`COL`). Adding one is its line here plus
its value in the control sample of :func:`twin.rig.stepping.advance_physics`
(``row[COL.name] = ...``).
"""

from __future__ import annotations

from dataclasses import dataclass

from .layout import positions


@dataclass(frozen=True)
class Channel:
    name: str
    unit: str
    description: str


CHANNELS: tuple[Channel, ...] = (
    Channel("t_s", "s", "simulation time"),
    Channel("xd_cmd_m", "m", "commanded base (shaker table) displacement"),
    Channel("xd_m", "m", "achieved base displacement Xd"),
    Channel("xs_m", "m", "carrier (sprung mass) displacement Xs"),
    Channel("xr_m", "m", "air-spring stroke Xr = Xs - Xd, extension positive"),
    Channel("xr_dot_m_s", "m/s", "stroke rate dXr/dt"),
    Channel(
        "as_m_s2",
        "m/s^2",
        "carrier acceleration d2Xs/dt2, up positive, gravity excluded (an accelerometer reads as_m_s2 + g): MuJoCo's qacc of the "
        "carrier joint in the physics step before the sample",
    ),
    Channel("ps_pa", "Pa", "air-spring absolute pressure Ps"),
    Channel("pr_pa", "Pa", "accumulator absolute pressure Pr"),
    Channel("ts_k", "K", "air-spring gas temperature"),
    Channel("tr_k", "K", "accumulator gas temperature"),
    Channel("ms_kg", "kg", "air mass in the spring (and its side of the pipe)"),
    Channel("mr_kg", "kg", "air mass in the accumulator (and its side of the pipe)"),
    Channel("mdot_kg_s", "kg/s", "mass flow spring -> accumulator"),
    Channel("spring_force_n", "N", "air-spring force (Ps - Pa) Aeff, positive pushing the carrier up"),
    Channel("shaker_force_n", "N", "shaker cylinder force on the table, positive up"),
    Channel("valve_voltage_v", "V", "valve driver command voltage"),
    Channel("valve_opening", "1", "valve opening, fraction of the full flow area"),
    Channel("sensor_xs_v", "V", "carrier position transducer output"),
    Channel("sensor_xd_v", "V", "base position transducer output"),
    Channel("sensor_ps_v", "V", "spring pressure transducer output (gauge)"),
)

CHANNEL_NAMES: tuple[str, ...] = tuple(c.name for c in CHANNELS)
COL = positions("Columns", CHANNEL_NAMES)
"""Column of each channel in the simulator's sample rows, by name (``COL.xs_m``); compiled code reads it as constants."""


_UNITS = {c.name: c.unit for c in CHANNELS}
# SI unit by name suffix, longest first: controllers name their signals this way (``f_adj_n``, ``c_n_s_m``).
_SUFFIX_UNITS: tuple[tuple[str, str], ...] = (
    ("_n_s_m", "N*s/m"),
    ("_rad_s", "rad/s"),
    ("_rad", "rad"),
    ("_m_s2", "m/s^2"),
    ("_kg_s", "kg/s"),
    ("_m_s", "m/s"),
    ("_kg", "kg"),
    ("_pa", "Pa"),
    ("_m", "m"),
    ("_n", "N"),
    ("_v", "V"),
    ("_k", "K"),
    ("_s", "s"),
)


def unit_of(name: str) -> str:
    """SI unit of channel ``name``: from :data:`CHANNELS`, else from its suffix (``ctrl_f_adj_n`` -> ``N``); ``"1"``
    (dimensionless, the spelling of ``valve_opening``) when the name ends in no unit: names carry their units."""
    if name in _UNITS:
        return _UNITS[name]
    return next((unit for suffix, unit in _SUFFIX_UNITS if name.endswith(suffix)), "1")
