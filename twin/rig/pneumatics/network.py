"""The ``physical`` model of a whole pneumatic network: chambers joined by flow paths, stepped in one compiled call.

Chambers are the only states: each holds a gas mass and temperature in a volume (a spring's follows its stroke,
a volume's is fixed), or is a fixed pressure (a supply, the atmosphere: it gives and takes air without changing).
A path is a pipe, a valve, or a pipe with its valve inline, between two chambers: an algebraic, bidirectional
mass flow (:mod:`.flow`, the series law of the thesis circuit) that carries the upstream gas's enthalpy.

One physics step, :func:`network_gas_step`, is the single circuit's step (:mod:`.physical`) for every element:

1. each spring's volume changes isentropically to the mid-step stroke if a path at it is open, else to the
   step's end (exact, adiabatic);
2. each path, in the description's order, moves the mass its exponential update gives
   (:func:`~.physical.transferred_mass`, L-stable: it never overshoots equal pressures) between its two chambers,
   the upstream gas expanding isentropically and the downstream receiving its energy (mass and energy conserved
   to rounding; from a fixed pressure the inflow brings ``gamma T`` per unit mass, into one the outflow vanishes);
3. the springs that stopped at mid-step complete their volume change;
4. every gas chamber exchanges heat with its walls (time constant tau), and each spring's force comes out.

Paths are taken one after the other within a step (operator splitting). Each pairwise update is stable at any
step, so the network is too, whatever its volumes and conductances (a tiny volume between two wide paths
included); a chamber with several open paths sees them in turn, which is first-order accurate in dt like the
single circuit's step. With one spring, one path and one volume the step is the single circuit's, operation for
operation (a test holds the two bit for bit).
"""

from __future__ import annotations

import math

import numpy as np

from ..compiled import kernel, source_stamp
from . import flow as flow_module
from . import physical as physical_module
from .flow import N_FLOW_CONSTANTS, series_area
from .physical import moved_gas, transferred_mass

# Columns of the chamber table: gas mass [kg], temperature [K], volume [m^3] now, fixed pressure [Pa abs] (0: a gas chamber).
C_MASS, C_TEMPERATURE, C_VOLUME, C_FIXED_PRESSURE = range(4)
N_CHAMBER = 4
# Columns of the spring table: its chamber, geometry (volume at nominal height incl. its share of pipes [m^3], dV/dXr
# [m^2], half the area slope [m], Aeff0 [m^2], slope [m]), the last stroke [m], the step's end volume [m^3], and
# whether its volume stopped at mid-step this step (1.0) or not (0.0).
# A datasheet spring (S_TABLE >= 0: its row of the tables array) takes area and volume from its table instead, on a
# grid from stroke S_TABLE_X0 [m] at 1 / S_TABLE_INV_DX spacing; its S_V0 is then its share of pipes alone.
S_CHAMBER, S_V0, S_DVDX, S_HALF_SLOPE, S_AEFF0, S_SLOPE, S_XR, S_V_END, S_AT_MID, S_TABLE, S_TABLE_X0, S_TABLE_INV_DX = range(12)
N_SPRING = 12
# Columns of the path table: its two chambers, its valve (-1: none, always open), the opening of the last area update
# and the series area at it [m^2], the mass moved from end a to end b over the last step [kg]; the flow constants follow.
P_A, P_B, P_VALVE, P_OPENING, P_AREA, P_DM, P_FLOW = range(7)
N_PATH = P_FLOW + N_FLOW_CONSTANTS
# Columns of the levelling table: its spring (row of the spring table), the openings of its fill and exhaust paths,
# half the dead band [m], the error beyond it at full opening [m], the height average's decay per step, the average [m].
L_SPRING, L_FILL, L_EXHAUST, L_HALF_BAND, L_FULL, L_DECAY, L_AVERAGE = range(7)
N_LEVELLING = 7
# Columns of the check-valve table: its path, its opening, the cracking pressure difference [Pa], full open minus cracking [Pa].
K_PATH, K_OPENING, K_CRACK, K_SPAN = range(4)
N_CHECK = 4
# The constants array: gas constant, gamma, gamma - 1, ambient pressure, heat-exchange decay per step, wall temperature, dt.
K_R, K_GAMMA, K_GAMMA_M1, K_PA, K_DECAY, K_TW, K_DT = range(7)
N_CONSTANTS = 7


@kernel
def table_point(nodes: np.ndarray, x0: float, inv_dx: float, x: float) -> tuple[float, float, float, float]:
    """``(area [m^2], dA/dXr [m], volume [m^3], dV/dXr [m^2])`` of a datasheet spring's grid ``nodes`` at stroke ``x`` [m]:
    cubic Hermite between the two nodes around ``x`` (value and slope at each), linear beyond the table's ends."""
    n = nodes.shape[0]
    u = (x - x0) * inv_dx
    if u <= 0.0 or u >= n - 1:
        k = 0 if u <= 0.0 else n - 1
        d = (x - x0) - k / inv_dx
        return nodes[k, 0] + nodes[k, 1] * d, nodes[k, 1], nodes[k, 2] + nodes[k, 3] * d, nodes[k, 3]
    i = int(u)
    t = u - i
    h = 1.0 / inv_dx
    t2, t3 = t * t, t * t * t
    h00, h10, h01, h11 = 2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + t, -2 * t3 + 3 * t2, t3 - t2
    g00, g10, g01, g11 = (6 * t2 - 6 * t) * inv_dx, 3 * t2 - 4 * t + 1, (6 * t - 6 * t2) * inv_dx, 3 * t2 - 2 * t
    a0, da0, v0, dv0 = nodes[i, 0], nodes[i, 1], nodes[i, 2], nodes[i, 3]
    a1, da1, v1, dv1 = nodes[i + 1, 0], nodes[i + 1, 1], nodes[i + 1, 2], nodes[i + 1, 3]
    area = h00 * a0 + h10 * h * da0 + h01 * a1 + h11 * h * da1
    slope = g00 * a0 + g10 * da0 + g01 * a1 + g11 * da1
    volume = h00 * v0 + h10 * h * dv0 + h01 * v1 + h11 * h * dv1
    dvdx = g00 * v0 + g10 * dv0 + g01 * v1 + g11 * dv1
    return area, slope, volume, dvdx


@kernel
def spring_volume(sp: np.ndarray, j: int, tables: np.ndarray, x: float) -> float:
    """Gas volume [m^3] of spring ``j`` at stroke ``x`` [m]: its geometry's (SpringGeometry.volume) or its table's, plus its pipes' share."""
    table = int(sp[j, S_TABLE])
    if table < 0:
        return sp[j, S_V0] + x * (sp[j, S_DVDX] + sp[j, S_HALF_SLOPE] * x)
    return table_point(tables[table], sp[j, S_TABLE_X0], sp[j, S_TABLE_INV_DX], x)[2] + sp[j, S_V0]


@kernel
def spring_area(sp: np.ndarray, j: int, tables: np.ndarray, x: float) -> float:
    """Effective area [m^2] of spring ``j`` at stroke ``x`` [m]: linear in the stroke, or its table's."""
    table = int(sp[j, S_TABLE])
    if table < 0:
        return sp[j, S_AEFF0] + sp[j, S_SLOPE] * x
    return table_point(tables[table], sp[j, S_TABLE_X0], sp[j, S_TABLE_INV_DX], x)[0]


@kernel
def chamber_pressure(ch: np.ndarray, i: int, r: float) -> float:
    """Absolute pressure [Pa] of chamber ``i`` of the chamber table ``ch`` (gas constant ``r``)."""
    fixed = ch[i, C_FIXED_PRESSURE]
    return fixed if fixed > 0.0 else ch[i, C_MASS] * r * ch[i, C_TEMPERATURE] / ch[i, C_VOLUME]


@kernel
def _move(ch: np.ndarray, up: int, down: int, p_up: float, p_down: float, opening: float, area: float, flow: np.ndarray, c: np.ndarray) -> float:
    """Move gas over one step from chamber ``up`` to ``down`` through a path; returns the mass moved [kg] (> 0)."""
    g, g1, r, dt = c[K_GAMMA], c[K_GAMMA_M1], c[K_R], c[K_DT]
    up_fixed, down_fixed = ch[up, C_FIXED_PRESSURE] > 0.0, ch[down, C_FIXED_PRESSURE] > 0.0
    t_up = ch[up, C_TEMPERATURE]
    if not up_fixed and not down_fixed:  # the single circuit's case, its operations in its order
        dm = transferred_mass(p_up, t_up, ch[up, C_MASS], p_down, ch[down, C_VOLUME], opening, area, flow, g, r, dt)
        m_up, t_up_new, m_down, t_down = moved_gas(ch[up, C_MASS], t_up, ch[down, C_MASS], ch[down, C_TEMPERATURE], dm, g1)
        ch[up, C_MASS], ch[up, C_TEMPERATURE], ch[down, C_MASS], ch[down, C_TEMPERATURE] = m_up, t_up_new, m_down, t_down
        return dm
    # A fixed pressure on one side: kappa = d(dP)/d(dm) has only the other chamber's term (module docstring, step 2).
    dp = p_up - p_down
    kappa = g * (r * t_up / ch[down, C_VOLUME]) if up_fixed else g * (p_up / ch[up, C_MASS])
    mdot = flow_module.series_mass_flow(p_up, t_up, p_down, opening, area, flow)
    dm = -dp * math.expm1(-mdot / dp * kappa * dt) / kappa
    if up_fixed:  # the downstream gas receives the supply's enthalpy, gamma cv T per unit mass
        m_down = ch[down, C_MASS]
        ch[down, C_TEMPERATURE] = (m_down * ch[down, C_TEMPERATURE] + g * t_up * dm) / (m_down + dm)
        ch[down, C_MASS] = m_down + dm
    else:  # vented: the upstream gas expands isentropically as it empties
        m_up = ch[up, C_MASS]
        m_up_new = m_up - dm
        ch[up, C_TEMPERATURE] = t_up * (m_up_new / m_up) ** g1
        ch[up, C_MASS] = m_up_new
    return dm


@kernel
def automatic_openings(ch: np.ndarray, paths: np.ndarray, openings: np.ndarray, lev: np.ndarray, chk: np.ndarray, xr: np.ndarray, r: float) -> None:
    """The openings no command sets, for the coming step: each levelling valve's fill and exhaust from its spring's
    height error (``xr``, averaged: ``avg += (xr - avg)(1 - decay)``), each check valve's from its pressure difference."""
    for i in range(lev.shape[0]):
        e = xr[int(lev[i, L_SPRING])]
        average = e + (lev[i, L_AVERAGE] - e) * lev[i, L_DECAY]
        lev[i, L_AVERAGE] = average
        low = (-average - lev[i, L_HALF_BAND]) / lev[i, L_FULL]  # below trim: fill
        high = (average - lev[i, L_HALF_BAND]) / lev[i, L_FULL]  # above: exhaust
        openings[int(lev[i, L_FILL])] = 0.0 if low <= 0.0 else (1.0 if low >= 1.0 else low)
        openings[int(lev[i, L_EXHAUST])] = 0.0 if high <= 0.0 else (1.0 if high >= 1.0 else high)
    for i in range(chk.shape[0]):
        k = int(chk[i, K_PATH])
        dp = chamber_pressure(ch, int(paths[k, P_A]), r) - chamber_pressure(ch, int(paths[k, P_B]), r)
        u = (dp - chk[i, K_CRACK]) / chk[i, K_SPAN]
        openings[int(chk[i, K_OPENING])] = 0.0 if u <= 0.0 else (1.0 if u >= 1.0 else u)


def _build_network_step(stamp: int):
    """The compiled step, its cache keyed to ``stamp`` (this module, :mod:`.flow` and :mod:`.physical`)."""

    @kernel
    def network_gas_step(
        ch: np.ndarray, sp: np.ndarray, paths: np.ndarray, openings: np.ndarray, c: np.ndarray, xr: np.ndarray, force: np.ndarray, tables: np.ndarray
    ) -> None:
        """One physics step of the network (module docstring, steps 1-4).

        ``ch``, ``sp``, ``paths``: the chamber, spring and path tables (column layouts above), updated in place;
        ``openings``: each valve's opening 0..1 over the step; ``c``: the constants; ``xr``: each spring's stroke
        reached [m], extension positive; ``force``: each spring's force ``(Ps - Pa) Aeff(Xr)`` [N] out, positive
        pushing the carrier up; ``tables``: the datasheet springs' grids (:func:`table_point`; (0, 1, 4) for none).
        """
        if stamp < 0:  # never true: reading the stamp makes it part of the compiled cache's key
            return
        g1, r = c[K_GAMMA_M1], c[K_R]
        n_paths = paths.shape[0]
        for j in range(sp.shape[0]):
            i = int(sp[j, S_CHAMBER])
            x = xr[j]
            v_start = ch[i, C_VOLUME]
            v_end = spring_volume(sp, j, tables, x)
            sp[j, S_V_END] = v_end
            is_open = False
            for k in range(n_paths):
                if int(paths[k, P_A]) == i or int(paths[k, P_B]) == i:
                    valve = int(paths[k, P_VALVE])
                    if valve < 0 or openings[valve] > 0.0:
                        is_open = True
                        break
            if is_open:
                v_mid = spring_volume(sp, j, tables, 0.5 * (sp[j, S_XR] + x))
                ch[i, C_TEMPERATURE] *= (v_start / v_mid) ** g1
                ch[i, C_VOLUME] = v_mid
                sp[j, S_AT_MID] = 1.0
            else:
                if v_end != v_start:
                    ch[i, C_TEMPERATURE] *= (v_start / v_end) ** g1  # closed: the whole volume change at once (exact)
                ch[i, C_VOLUME] = v_end
                sp[j, S_AT_MID] = 0.0
            sp[j, S_XR] = x
        for k in range(n_paths):
            valve = int(paths[k, P_VALVE])
            opening = 1.0 if valve < 0 else openings[valve]
            dm = 0.0
            if opening > 0.0:
                flow = paths[k, P_FLOW:]
                if opening != paths[k, P_OPENING]:
                    paths[k, P_AREA] = series_area(opening, flow)
                    paths[k, P_OPENING] = opening
                area = paths[k, P_AREA]
                a, b = int(paths[k, P_A]), int(paths[k, P_B])
                p_a, p_b = chamber_pressure(ch, a, r), chamber_pressure(ch, b, r)
                if p_a > p_b:
                    dm = _move(ch, a, b, p_a, p_b, opening, area, flow, c)
                elif p_b > p_a:
                    dm = -_move(ch, b, a, p_b, p_a, opening, area, flow, c)
            paths[k, P_DM] = dm
        decay, tw = c[K_DECAY], c[K_TW]
        for j in range(sp.shape[0]):
            i = int(sp[j, S_CHAMBER])
            if sp[j, S_AT_MID] != 0.0:
                v_mid, v_end = ch[i, C_VOLUME], sp[j, S_V_END]
                ch[i, C_TEMPERATURE] *= (v_mid / v_end) ** g1  # the second half of the volume change
                ch[i, C_VOLUME] = v_end
        if decay != 1.0:
            for i in range(ch.shape[0]):
                if ch[i, C_FIXED_PRESSURE] <= 0.0:
                    ch[i, C_TEMPERATURE] = tw + (ch[i, C_TEMPERATURE] - tw) * decay
        pa = c[K_PA]
        for j in range(sp.shape[0]):
            i = int(sp[j, S_CHAMBER])
            force[j] = (ch[i, C_MASS] * r * ch[i, C_TEMPERATURE] / ch[i, C_VOLUME] - pa) * spring_area(sp, j, tables, xr[j])

    return network_gas_step


network_gas_step = _build_network_step(source_stamp(__file__, flow_module.__file__, physical_module.__file__))


class NetworkGas:
    """The network's tables, constants and names, advanced by :func:`network_gas_step`; built by
    :func:`twin.rig.description.gas.network_gas` from a description and its trim.

    ``chambers``, ``paths``, ``valves``, ``springs``: the names of the rows of each table, in order.
    """

    def __init__(
        self,
        ch: np.ndarray,
        sp: np.ndarray,
        paths: np.ndarray,
        constants: np.ndarray,
        names: dict[str, tuple[str, ...]],
        lev: np.ndarray | None = None,
        chk: np.ndarray | None = None,
        tables: np.ndarray | None = None,
    ) -> None:
        self.ch, self.sp, self.paths, self.constants = ch, sp, paths, constants
        self.chambers, self.springs, self.path_names, self.valves = names["chambers"], names["springs"], names["paths"], names["valves"]
        self.automatic = names.get("automatic", ())
        """The openings no command sets, after the commanded valves' in :attr:`openings`: ``<valve>_fill``, ``<valve>_exhaust``
        of a levelling valve, the check valves by name."""
        self.lev = lev if lev is not None else np.zeros((0, N_LEVELLING))
        self.chk = chk if chk is not None else np.zeros((0, N_CHECK))
        self.tables = tables if tables is not None else np.zeros((0, 1, 4))
        self.openings = np.zeros(len(self.valves) + len(self.automatic))
        self.pistons = names.get("pistons", ())
        """The piston volumes, rows of the spring table after the springs (their stroke the piston's position [m])."""
        self.force = np.zeros(sp.shape[0])

    def advance(self, xr: np.ndarray, openings: np.ndarray | None = None) -> np.ndarray:
        """One physics step to strokes ``xr`` [m] with the commanded valves at ``openings`` (default: as set; the
        levelling and check valves open by their own laws, :func:`automatic_openings`); the springs' forces [N]."""
        xr = np.asarray(xr, dtype=float)
        if openings is not None:
            self.openings[: len(openings)] = openings
        automatic_openings(self.ch, self.paths, self.openings, self.lev, self.chk, xr, self.constants[K_R])
        network_gas_step(self.ch, self.sp, self.paths, self.openings, self.constants, xr, self.force, self.tables)
        return self.force

    def pressure(self, chamber: str) -> float:
        """Absolute pressure [Pa] of ``chamber``."""
        return float(chamber_pressure(self.ch, self.chambers.index(chamber), self.constants[K_R]))

    def mass(self, chamber: str) -> float:
        """Gas mass [kg] in ``chamber`` (0 for a fixed pressure)."""
        i = self.chambers.index(chamber)
        return 0.0 if self.ch[i, C_FIXED_PRESSURE] > 0.0 else float(self.ch[i, C_MASS])

    def gas_mass(self) -> float:
        """Gas mass [kg] in all the gas chambers."""
        return float(self.ch[self.ch[:, C_FIXED_PRESSURE] <= 0.0, C_MASS].sum())

    def internal_energy(self) -> float:
        """cv times the sum of m T over the gas chambers [J] (cv = R / (gamma - 1))."""
        gas = self.ch[:, C_FIXED_PRESSURE] <= 0.0
        return float((self.ch[gas, C_MASS] * self.ch[gas, C_TEMPERATURE]).sum() * self.constants[K_R] / self.constants[K_GAMMA_M1])

    def mass_flow(self, path: str) -> float:
        """Mean mass flow [kg/s] through ``path`` over the last step, from its first end to its second positive."""
        return float(self.paths[self.path_names.index(path), P_DM] / self.constants[K_DT])
