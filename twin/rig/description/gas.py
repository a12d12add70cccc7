"""A description's pneumatic network as the compiled model's tables (:class:`twin.rig.pneumatics.network.NetworkGas`).

A piston volume (:attr:`~twin.rig.description.schema.VolumeSpec.is_piston`) is a row of the spring table after the
springs: its "stroke" the piston's position, dV/dx and its "area" the piston's, so the step changes its volume as a
spring's (isentropic, with the work the piston does) and its "force" is the load on the actuator, ``(P - Pa) A``.

Volumes: a spring's is its own at nominal height (its datasheet table's, against the stroke, for a table spring) plus its share of the pipes at it, a volume's likewise; a pipe's
volume is shared between its two ends, ``valve_position`` of it at ``between[0]`` (where its valve sits; half
each without a valve); a share at a supply or the atmosphere is lost in its fixed pressure. Every gas chamber
starts at its trim pressure (:mod:`.trim`) and the gas temperature; the walls stay at the gas temperature.
"""

from __future__ import annotations

import math

import numpy as np

from ..pneumatics.flow import FlowPath
from ..pneumatics.network import (
    C_FIXED_PRESSURE,
    C_MASS,
    C_TEMPERATURE,
    C_VOLUME,
    K_DECAY,
    K_DT,
    K_GAMMA,
    K_GAMMA_M1,
    K_PA,
    K_R,
    K_TW,
    N_CHAMBER,
    N_CHECK,
    N_CONSTANTS,
    N_LEVELLING,
    N_PATH,
    N_SPRING,
    P_A,
    P_B,
    P_FLOW,
    P_VALVE,
    S_AEFF0,
    S_CHAMBER,
    S_DVDX,
    S_HALF_SLOPE,
    S_SLOPE,
    S_TABLE,
    S_TABLE_INV_DX,
    S_TABLE_X0,
    S_V0,
    S_XR,
    NetworkGas,
)
from .catalogue import Described
from .network import pipe_shares
from .trim import Trim, trim


def network_gas(described: Described, dt: float, t: Trim | None = None) -> NetworkGas:
    """The network of ``described`` at its trim (module docstring), for physics step ``dt`` [s]."""
    d, net = described.description, described.network
    t = t or trim(described)
    gas = d.gas
    chambers = tuple(net.chambers)
    index = {name: i for i, name in enumerate(chambers)}
    share = pipe_shares(d, net)
    r, t0 = gas.gas_constant, gas.temperature
    ch = np.zeros((len(chambers), N_CHAMBER))
    for name, i in index.items():
        kind = net.chambers[name]
        ch[i, C_TEMPERATURE] = t0
        if kind == "springs":
            st = t.springs[name]
            v = (d.springs[name].volume0 if st.stroke == 0.0 else st.volume) + share[name]  # at the trim's stroke
            ch[i, C_VOLUME], ch[i, C_MASS] = v, st.pressure * v / (r * t0)
        elif kind == "volumes":
            v = d.volumes[name].volume + share[name]
            ch[i, C_VOLUME], ch[i, C_MASS] = v, t.volumes[name] * v / (r * t0)
        else:
            ch[i, C_VOLUME] = 1.0
            ch[i, C_FIXED_PRESSURE] = d.supplies[name].pressure if kind == "supplies" else gas.ambient_pressure
    springs = tuple(d.springs)
    sp = np.zeros((len(springs), N_SPRING))
    grids: list[np.ndarray] = []
    for j, name in enumerate(springs):
        s = d.springs[name]
        sp[j, S_CHAMBER] = index[name]
        sp[j, S_V0], sp[j, S_DVDX], sp[j, S_HALF_SLOPE] = s.volume0 + share[name], s.dvdx, 0.5 * s.aeff_slope
        sp[j, S_AEFF0], sp[j, S_SLOPE] = s.aeff0, s.aeff_slope
        sp[j, S_TABLE], sp[j, S_XR] = -1, t.springs[name].stroke
        table = described.tables.get(name)
        if table is not None:  # the table's volume, this share of pipes on top
            sp[j, S_V0], sp[j, S_TABLE], sp[j, S_TABLE_X0], sp[j, S_TABLE_INV_DX] = share[name], len(grids), table.x0, 1.0 / table.dx
            grids.append(table.nodes)
    pistons = tuple(name for name, v in d.volumes.items() if v.is_piston)
    for name in pistons:  # a piston volume steps as a spring row does, its stroke the piston's position, its force the actuator's load
        vol = d.volumes[name]
        row = np.zeros((1, N_SPRING))
        row[0, S_CHAMBER], row[0, S_V0], row[0, S_DVDX], row[0, S_AEFF0], row[0, S_TABLE] = (
            index[name],
            vol.volume + share[name],
            vol.piston_area,
            vol.piston_area,
            -1,
        )
        sp = np.vstack([sp, row])
    valves = tuple(name for name, v in d.valves.items() if v.kind in COMMANDED)
    automatic = tuple(automatic_names(described))
    paths = np.zeros((len(net.paths), N_PATH))
    lev, chk = [], []
    for k, path in enumerate(net.paths):
        paths[k, P_A], paths[k, P_B] = index[path.ends[0]], index[path.ends[1]]
        if path.valve is None:
            paths[k, P_VALVE] = -1
        elif path.role == "valve":
            paths[k, P_VALVE] = valves.index(path.valve)
        else:
            paths[k, P_VALVE] = len(valves) + automatic.index(path.valve if path.role == "check" else f"{path.valve}_{path.role}")
        paths[k, P_FLOW:] = FlowPath.from_parts(d.pipes.get(path.pipe or ""), d.valves.get(path.valve or ""), gas).constants
        if path.role == "check":
            check = d.valves[path.valve or ""]
            chk.append([k, paths[k, P_VALVE], check.cracking_pressure, check.full_open_pressure - check.cracking_pressure])
    for name, level in d.valves.items():
        if level.kind == "levelling":
            decay = 0.0 if level.delay == 0.0 else math.exp(-dt / level.delay)
            fill, exhaust = (len(valves) + automatic.index(f"{name}_{way}") for way in ("fill", "exhaust"))
            lev.append([springs.index(level.spring), fill, exhaust, 0.5 * level.dead_band, level.full_flow_error, decay, 0.0])
    c = np.zeros(N_CONSTANTS)
    tau = d.thermal.time_constant
    c[K_R], c[K_GAMMA], c[K_GAMMA_M1], c[K_PA] = r, gas.gamma, gas.gamma - 1.0, gas.ambient_pressure
    c[K_DECAY] = 0.0 if tau == 0.0 else (1.0 if math.isinf(tau) else math.exp(-dt / tau))
    c[K_TW], c[K_DT] = t0, dt
    names = {
        "chambers": chambers,
        "springs": springs,
        "paths": tuple(p.name for p in net.paths),
        "valves": valves,
        "automatic": automatic,
        "pistons": pistons,
    }
    tables = np.array(grids) if grids else np.zeros((0, 1, 4))
    return NetworkGas(
        ch, sp, paths, c, names, np.array(lev, dtype=float).reshape(-1, N_LEVELLING), np.array(chk, dtype=float).reshape(-1, N_CHECK), tables
    )


COMMANDED = ("proportional", "on_off")
"""The valve kinds a command (a voltage) opens; the others open by their own laws."""


def automatic_names(described: Described) -> list[str]:
    """The openings no command sets, in the network's order: ``<valve>_fill`` and ``<valve>_exhaust`` of each levelling
    valve, then each check valve's name."""
    d = described.description
    out = [f"{name}_{way}" for name, v in d.valves.items() if v.kind == "levelling" for way in ("fill", "exhaust")]
    return out + [name for name, v in d.valves.items() if v.kind == "check"]
