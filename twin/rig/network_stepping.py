"""The compiled physics loop of a described rig: every spring, valve, post and chamber between control samples.

The single circuit's loop (:mod:`twin.rig.stepping`) for any network: per physics step each spring's stroke from
``qpos`` (its tendon's coefficients), the bump-stop check per spring, every valve's lag, every piston volume's
actuator towards its command (the valve's lag and rate limit; the work it does on the gas), the network's gas step
(:func:`twin.rig.pneumatics.network.network_gas_step`), each spring's force into its actuator, each post's servo
input, ``mj_step``; at a control sample, a row of every channel (:mod:`twin.rig.description.channels`) with the
transducers' A/D, and the interlocks. It returns early, as the single loop does, on a spring's new bump-stop hit
(``EVENT[0]`` says which spring) and on an overrun past the stops.
"""

from __future__ import annotations

import inspect

import numpy as np

from . import layout as layout_module
from . import sensors as sensors_module
from . import valve as valve_module
from .compiled import kernel, source_stamp
from .layout import positions
from .pneumatics import flow as flow_module
from .pneumatics import network as network_module
from .pneumatics import physical as physical_module
from .pneumatics.network import C_FIXED_PRESSURE, C_MASS, C_TEMPERATURE, K_R, L_AVERAGE, P_DM, automatic_openings, chamber_pressure, network_gas_step
from .stepping import mj_step
from .valve import OPENING, valve_step

WHY_NETWORK = positions("WhyNetwork", ("reached", "new_hit", "overrun", "sampled", "non_finite", "overpressure", "non_positive_pressure"))
"""The codes :func:`advance_network` returns."""
# The float constants (``lp``): physics step [s], ambient pressure [Pa], A/D step and range [V], overrun margin
# beyond the stops [m]; the whole-number ones (``li``): the mjModel and
# mjData addresses, the step of inputs[:, 0], the sample of rows[0] and noise[0] (a run handed over in chunks); the event record (``ev``): spring (or chamber) of the last event, its Xr [m].
L_DT, L_PA, L_LSB, L_RANGE, L_MARGIN = range(5)
# Columns of the instrument table (``inst``): what it measures (INSTRUMENT_*), which element (a spring, post or chamber
# row), its sensitivity [V per SI unit].
INST_KIND, INST_WHICH, INST_SENSITIVITY = range(3)
INSTRUMENT_ABOVE_SPRING, INSTRUMENT_ON_POST, INSTRUMENT_PRESSURE = range(3)
"""Position of the carrier above a spring [m], of a post's table [m], gauge pressure of a chamber [Pa]."""
I_MODEL, I_DATA, I_INPUT_STEP, I_ROW = range(4)
E_WHICH, E_XR = range(2)


def _build_steps(stamp: int):
    """The physics steps to the next control sample and the sample, compiled, its cache keyed to ``stamp``."""

    @kernel(nogil=True)
    def advance_to(k, k_end, sample_at, j, lp, li, ev, qpos, qvel, qacc, ctrl, actuator_force, ch, sp, paths, openings, gas_c, valves, lev, chk, moved, tables,
                   xr, force, at_stop, hits, max_abs, stroke_qpos, stroke_dof, stroke_coef, stroke_limit, spring_act, spring_post,
                   chamber_limit, post_qpos, post_act, carrier_qpos, carrier_dof, inputs, noise, rows, col_posts, col_carrier,
                   col_springs, col_chambers, col_paths, col_valves, col_sensors, col_automatic, col_levelling, inst,
                   pistons, piston_geom, piston_work, col_pistons):  # fmt: skip
        """Physics steps ``k`` .. ``k_end - 1``, then the control sample if ``k_end == sample_at``; returns ``(k reached, why)``."""
        if stamp < 0:  # never true: reading the stamp makes it part of the compiled cache's key
            return k, WHY_NETWORK.reached
        n_springs, n_posts, n_valves, n_pistons = stroke_qpos.shape[0], post_qpos.shape[0], valves.shape[0], pistons.shape[0]
        k_in = li[I_INPUT_STEP]
        while k < k_end:
            for s in range(n_springs):
                x = 0.0
                for w in range(stroke_qpos.shape[1]):
                    q = stroke_qpos[s, w]
                    if q >= 0:
                        x += stroke_coef[s, w] * qpos[q]
                xr[s] = x
                ax = x if x > 0.0 else -x
                if ax > max_abs[s]:
                    max_abs[s] = ax
                if ax <= stroke_limit[s]:
                    at_stop[s] = False
                else:
                    if not at_stop[s]:
                        at_stop[s] = True
                        hits[s] += 1
                        ev[E_WHICH], ev[E_XR] = s, x
                        return k, WHY_NETWORK.new_hit
                    if ax > stroke_limit[s] + lp[L_MARGIN]:
                        ev[E_WHICH], ev[E_XR] = s, x
                        return k, WHY_NETWORK.overrun
            for v in range(n_valves):
                openings[v] = valve_step(valves[v])
            for q in range(n_pistons):  # each piston towards its command (the valve's lag and rate limit); its actuator's work on the gas
                x_old = xr[n_springs + q]
                x_new = piston_geom[q, 0] + piston_geom[q, 1] * valve_step(pistons[q])
                xr[n_springs + q] = x_new
                dw = force[n_springs + q] * (x_old - x_new)
                piston_work[q, 0] += dw
                if dw > 0.0:
                    piston_work[q, 1] += dw
            automatic_openings(ch, paths, openings, lev, chk, xr, gas_c[K_R])
            network_gas_step(ch, sp, paths, openings, gas_c, xr, force, tables)
            for q in range(paths.shape[0]):  # the mass each path moved, either way, over the run [kg]
                dm = paths[q, P_DM]
                if dm > 0.0:
                    moved[q, 0] += dm
                elif dm < 0.0:
                    moved[q, 1] -= dm
            for s in range(n_springs):
                ctrl[spring_act[s]] = force[s]
            for p in range(n_posts):
                ctrl[post_act[p]] = inputs[2 * p, k - k_in]
            mj_step(li[I_MODEL], li[I_DATA])
            k += 1
        if k != sample_at:
            return k, WHY_NETWORK.reached
        j_row = j - li[I_ROW]  # this sample's row of the chunk's rows and noise
        row = rows[j_row]
        r, pa, dt = gas_c[K_R], lp[L_PA], lp[L_DT]
        row[0] = k * dt
        finite = 0.0
        for p in range(n_posts):
            row[col_posts[p, 0]] = inputs[2 * p + 1, k - k_in]
            row[col_posts[p, 1]] = qpos[post_qpos[p]]
            row[col_posts[p, 2]] = actuator_force[post_act[p]]
            finite += qpos[post_qpos[p]]
        for c in range(3):  # heave, pitch, roll: the position, then (heave) the acceleration or (pitch, roll) the rate
            q = carrier_qpos[c]
            if q >= 0:
                row[col_carrier[2 * c]] = qpos[q]
                row[col_carrier[2 * c + 1]] = qacc[carrier_dof[c]] if c == 0 else qvel[carrier_dof[c]]
                finite += qpos[q]
        for s in range(n_springs):
            x = rate = 0.0  # Xr and dXr/dt: the tendon's coefficients on qpos and on qvel
            for w in range(stroke_qpos.shape[1]):
                q = stroke_qpos[s, w]
                if q >= 0:
                    x += stroke_coef[s, w] * qpos[q]
                    rate += stroke_coef[s, w] * qvel[stroke_dof[s, w]]
            xs_point = x + qpos[post_qpos[spring_post[s]]]
            row[col_springs[s, 0]] = xs_point
            row[col_springs[s, 1]] = x
            row[col_springs[s, 3]] = force[s]
            row[col_springs[s, 2]] = rate
        lsb, lim = lp[L_LSB], lp[L_RANGE]
        for i in range(inst.shape[0]):  # the transducers: sensitivity x quantity + noise, clipped to the A/D range, quantized
            kind, which = int(inst[i, INST_KIND]), int(inst[i, INST_WHICH])
            if kind == INSTRUMENT_ABOVE_SPRING:
                quantity = row[col_springs[which, 0]]
            elif kind == INSTRUMENT_ON_POST:
                quantity = qpos[post_qpos[which]]
            else:
                quantity = chamber_pressure(ch, which, r) - pa
            volts = inst[i, INST_SENSITIVITY] * quantity + noise[j_row, i]
            volts = lim if volts > lim else (-lim if volts < -lim else volts)
            row[col_sensors[i]] = np.rint(volts / lsb) * lsb if lsb != 0.0 else volts
        for i in range(ch.shape[0]):
            if ch[i, C_FIXED_PRESSURE] > 0.0:
                continue
            p = chamber_pressure(ch, i, r)
            row[col_chambers[i, 0]] = p
            row[col_chambers[i, 1]] = ch[i, C_TEMPERATURE]
            row[col_chambers[i, 2]] = ch[i, C_MASS]
            finite += p
        for q in range(paths.shape[0]):
            row[col_paths[q]] = paths[q, P_DM] / dt
        for v in range(n_valves):
            row[col_valves[v, 1]] = valves[v, OPENING]
        for a in range(col_automatic.shape[0]):
            row[col_automatic[a]] = openings[n_valves + a]
        for i in range(col_levelling.shape[0]):
            row[col_levelling[i]] = lev[i, L_AVERAGE]
        for q in range(n_pistons):
            row[col_pistons[q, 1]] = xr[n_springs + q]
            row[col_pistons[q, 2]] = force[n_springs + q]
        if not np.isfinite(finite):
            return k, WHY_NETWORK.non_finite
        for i in range(ch.shape[0]):
            if ch[i, C_FIXED_PRESSURE] > 0.0:
                continue
            p = chamber_pressure(ch, i, r)
            if p > chamber_limit[i]:
                ev[E_WHICH] = i
                return k, WHY_NETWORK.overpressure
            if p <= 0.0:
                ev[E_WHICH] = i
                return k, WHY_NETWORK.non_positive_pressure
        return k, WHY_NETWORK.sampled

    return advance_to


def _build(stamp: int):
    """The control samples of one call, compiled, its cache keyed to ``stamp``. It calls the module's
    :data:`_advance_to` as a global: a compiled function in its closure would key Numba's cache to that
    function's per-process identity (its pickle holds a fresh uuid), and every process would compile it again
    (1.5-5 s a network run, measured 2026-12-25)."""

    @kernel(nogil=True)
    def advance_network(k, k_end, ratio, j, j_end, lp, li, ev, qpos, qvel, qacc, ctrl, actuator_force, ch, sp, paths, openings, gas_c, valves, lev, chk, moved, tables,
                        xr, force, at_stop, hits, max_abs, stroke_qpos, stroke_dof, stroke_coef, stroke_limit, spring_act, spring_post,
                        chamber_limit, post_qpos, post_act, carrier_qpos, carrier_dof, inputs, noise, rows, col_posts, col_carrier,
                        col_springs, col_chambers, col_paths, col_valves, col_sensors, col_automatic, col_levelling, inst,
                   pistons, piston_geom, piston_work, col_pistons):  # fmt: skip
        """Control samples ``j`` .. ``j_end - 1`` (sample ``j`` at physics step ``j * ratio``) and the steps between, up to
        step ``k_end`` at most; returns ``(k, j, why)``: the step reached, the samples taken, why it returned (``sampled``:
        sample ``j_end - 1`` taken or ``k_end`` reached at a sample; ``reached``: ``k_end`` between samples; a hit, an
        overrun or an interlock: at once, the tripping sample counted). One call covers many samples: nothing in
        Python runs between them (the valves hold their voltages), so the call's cost (about 6 us to pass its ~50
        arrays) is spread over them all: four_post_body at 2 kHz / 1 kHz stepped 11.8 us a physics step with a call
        per sample, 6.25 us with a call per 0.1 s (bare mj_step 5-6 us; measured 2026-12-25)."""
        if stamp < 0:  # never true: reading the stamp makes it part of the compiled cache's key
            return k, j, WHY_NETWORK.reached
        while True:
            sample_at = j * ratio
            k, why = _advance_to(
                k, min(sample_at, k_end), sample_at, j, lp, li, ev, qpos, qvel, qacc, ctrl, actuator_force, ch, sp, paths, openings, gas_c,
                valves, lev, chk, moved, tables, xr, force, at_stop, hits, max_abs, stroke_qpos, stroke_dof, stroke_coef, stroke_limit, spring_act, spring_post,
                chamber_limit, post_qpos, post_act, carrier_qpos, carrier_dof, inputs, noise, rows, col_posts, col_carrier,
                col_springs, col_chambers, col_paths, col_valves, col_sensors, col_automatic, col_levelling, inst,
                pistons, piston_geom, piston_work, col_pistons,
            )  # fmt: skip
            if why == WHY_NETWORK.sampled:
                j += 1
                if j < j_end and k < k_end:
                    continue
                return k, j, why
            if why == WHY_NETWORK.new_hit or why == WHY_NETWORK.overrun or why == WHY_NETWORK.reached:
                return k, j, why
            return k, j + 1, why  # an interlock at a sample: its row is filled

    return advance_network


_STAMP = source_stamp(
    __file__, *(inspect.getfile(m) for m in (network_module, flow_module, physical_module, valve_module, sensors_module, layout_module))
)
_advance_to = _build_steps(_STAMP)
advance_network = _build(_STAMP)
