"""The compiled physics loop: air spring, valve lag, shaker drive and ``mj_step`` between control samples.

Between two control samples nothing in Python needs to run: the carrier and
table positions go into the stop check and the gas model, the gas model gives
the air-spring force, the valve opening follows its command, the shaker gets
its drive, and MuJoCo steps. :func:`advance_physics` does exactly that for a
run of physics steps in one compiled call (Numba), calling MuJoCo's C
``mj_step`` directly on the same ``mjModel``/``mjData`` the Python bindings
hold, so the per-step cost is the C step plus a few hundred nanoseconds
instead of the Python interpreter's overhead per step. At the end of the
run of steps it takes the control sample's physical side too: gas readings,
transducer A/D, the interlock checks and a row of every physical channel. The
controller and the event log stay in Python in :mod:`twin.sim`.

It returns early, before the step concerned, when the stroke leaves the
bump stops for the first time (a new hit, for the event log) or runs past
them by the overrun margin (an interlock); calling it again resumes.

MuJoCo reports a fatal error (an invalid option, an arena too small) through
``mju_error``; the Python bindings turn that into ``mujoco.FatalError`` around
their own calls, but called from compiled code it would end the process.
:func:`probe_step` therefore steps the model once through the bindings (on
scratch data) before a run: what would fail in the loop fails there, as an
exception. This model has no contacts, so its per-step memory does not grow
with the state, and a model that steps once steps every time.
"""

from __future__ import annotations

import ctypes.util
import glob
import os

import llvmlite.binding as llvm
import mujoco
import numpy as np
from numba import types

from . import channels as channels_module
from . import sensors as sensors_module
from . import valve as valve_module
from .channels import CHANNEL_NAMES
from .compiled import kernel, source_stamp
from .pneumatics import base as base_module
from .pneumatics import flow as flow_module
from .pneumatics import physical as physical_module
from .pneumatics import thesis as thesis_module
from .pneumatics.base import KIND_PHYSICAL, KIND_THESIS
from .pneumatics.physical import physical_gas_step, physical_readings
from .pneumatics.thesis import thesis_gas_step, thesis_readings
from .sensors import adc_sample
from .valve import OPENING, valve_step


def _load_mujoco_library() -> None:
    """Make the C symbols of the MuJoCo library the bindings use visible to compiled code.

    The wheel ships it inside the ``mujoco`` package; builds that link an
    external library are found through the system's library search.
    """
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")) + glob.glob(os.path.join(folder, "libmujoco*.dylib"))
                   + glob.glob(os.path.join(folder, "mujoco.dll")))
    path = found[0] if found else ctypes.util.find_library("mujoco")
    if not path:
        raise ImportError(f"twin: no MuJoCo shared library (libmujoco.so*, libmujoco*.dylib or mujoco.dll) in {folder} or on the library path")
    llvm.load_library_permanently(path)


_load_mujoco_library()
mj_step = types.ExternalFunction("mj_step", types.void(types.uintp, types.uintp))
"""``void mj_step(const mjModel* m, mjData* d)``, pointers passed as integers (``MjModel._address``)."""

# Layout of the ``track`` array: at a stop now (1) or not (0), stop hits so far, largest |Xr| [m],
# Xr [m] of the step that returned early.
AT_STOP, HITS, MAX_ABS_XR, EVENT_XR = range(4)
N_TRACK = 4
# Layout of the ``run`` array (:func:`run_constants`): physics step [s], ambient pressure [Pa], the spring's
# and the valve's interlock pressures [Pa abs], sensitivities [V/m, V/Pa], A/D step and range [V], bump-stop
# stroke and overrun limit [m], and the MuJoCo indices (qpos of carrier and table, their dofs, the spring's
# and the shaker's actuators), stored as floats.
(RUN_DT, RUN_PA, RUN_SPRING_LIMIT, RUN_VALVE_LIMIT, RUN_SX, RUN_SP, RUN_LSB, RUN_ADC_RANGE, RUN_STROKE, RUN_OVERRUN,
 RUN_QPOS_CARRIER, RUN_QPOS_TABLE, RUN_DOF_CARRIER, RUN_DOF_TABLE, RUN_ACT_SPRING, RUN_ACT_SHAKER) = range(16)
N_RUN = 16
# Why advance_physics returned: the end of its range with no sample due, a new stop hit, an overrun, a control
# sample taken, or a control sample that found the state outside the rig's safety limits (the interlocks).
REACHED, NEW_HIT, OVERRUN, SAMPLED, NON_FINITE, SPRING_OVERPRESSURE, VALVE_OVERPRESSURE, NON_POSITIVE_PRESSURE = range(8)
INTERLOCKS = (NON_FINITE, SPRING_OVERPRESSURE, VALVE_OVERPRESSURE, NON_POSITIVE_PRESSURE)
# Columns of a sample row: the physical channels of twin.channels, in their order.
(COL_T, COL_XD_CMD, COL_XD, COL_XS, COL_XR, COL_XR_DOT, COL_PS, COL_PR, COL_TS, COL_TR, COL_MS, COL_MR, COL_MDOT,
 COL_SPRING_FORCE, COL_SHAKER_FORCE, COL_VOLTS, COL_OPENING, COL_SENSOR_XS, COL_SENSOR_XD, COL_SENSOR_PS) = range(len(CHANNEL_NAMES))
assert CHANNEL_NAMES[COL_SENSOR_PS] == "sensor_ps_v" and CHANNEL_NAMES[COL_VOLTS] == "valve_voltage_v"


def run_constants(dt: float, ambient: float, spring_limit: float, valve_limit: float, sensors, stroke: float, overrun: float,
                  qpos_carrier: int, qpos_table: int, dof_carrier: int, dof_table: int, act_spring: int, act_shaker: int) -> np.ndarray:
    """The ``run`` array of :func:`advance_physics` (layout above); ``sensors``: a :class:`twin.sensors.Transducers`."""
    run = np.empty(N_RUN)
    run[RUN_DT], run[RUN_PA], run[RUN_SPRING_LIMIT], run[RUN_VALVE_LIMIT] = dt, ambient, spring_limit, valve_limit
    run[RUN_SX], run[RUN_SP], run[RUN_LSB], run[RUN_ADC_RANGE] = sensors.sx, sensors.sp, sensors.lsb, sensors.range
    run[RUN_STROKE], run[RUN_OVERRUN] = stroke, overrun
    run[RUN_QPOS_CARRIER], run[RUN_QPOS_TABLE], run[RUN_DOF_CARRIER], run[RUN_DOF_TABLE] = qpos_carrier, qpos_table, dof_carrier, dof_table
    run[RUN_ACT_SPRING], run[RUN_ACT_SHAKER] = act_spring, act_shaker
    return run


def _build_loop(stamp: int):
    """The compiled loop, its cache keyed to ``stamp`` (:func:`twin.compiled.source_stamp` of every module it takes code from)."""

    @kernel(nogil=True)
    def advance_physics(k: int, k_end: int, sample_at: int, j: int, kind: int, model_address: int, data_address: int,
                        qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, actuator_force: np.ndarray,
                        gas_state: np.ndarray, gas_constants: np.ndarray, valve: np.ndarray, inputs: np.ndarray,
                        track: np.ndarray, noise: np.ndarray, rows: np.ndarray, run: np.ndarray) -> tuple[int, int]:
        """Physics steps ``k`` .. ``k_end - 1``, then the control sample if ``k_end == sample_at``; returns ``(k reached, why)``.

        Per step: Xr = Xs - Xd from ``qpos`` [m]; the stop check (``|Xr| >
        stroke``: a hit, counted once per excursion in ``track``; ``> overrun``:
        stop); the valve lag (``valve``, :func:`twin.valve.valve_step`); the gas
        step of model ``kind`` (``gas_state`` advanced in place, force [N] into
        ``ctrl[act_spring]``); shaker drive ``inputs[0, k]`` into
        ``ctrl[act_shaker]``; ``mj_step``. On NEW_HIT and OVERRUN step ``k`` is
        not taken and ``track[EVENT_XR]`` holds its Xr; calling again continues
        (the hit is not counted twice).

        The control sample at step ``sample_at`` fills row ``j`` of ``rows``
        (every physical channel of :mod:`twin.channels` except the valve voltage
        the controller is about to choose; commanded base motion ``inputs[1, k]``;
        transducer volts with ``noise[j]``, :func:`twin.sensors.adc_sample`) and
        checks the interlocks: SAMPLED, or the interlock that trips (the row
        then holds the state that tripped it). ``run``: :func:`run_constants`.
        """
        if stamp < 0:  # never true: reading the stamp makes it part of the compiled cache's key
            return k, REACHED
        stroke, overrun = run[RUN_STROKE], run[RUN_OVERRUN]
        i_carrier, i_table = int(run[RUN_QPOS_CARRIER]), int(run[RUN_QPOS_TABLE])
        a_spring, a_shaker = int(run[RUN_ACT_SPRING]), int(run[RUN_ACT_SHAKER])
        while k < k_end:
            xr = qpos[i_carrier] - qpos[i_table]
            axr = xr if xr > 0.0 else -xr
            if axr > track[MAX_ABS_XR]:
                track[MAX_ABS_XR] = axr
            if axr <= stroke:
                track[AT_STOP] = 0.0
            else:
                if track[AT_STOP] == 0.0:
                    track[AT_STOP] = 1.0
                    track[HITS] += 1.0
                    track[EVENT_XR] = xr
                    return k, NEW_HIT
                if axr > overrun:
                    track[EVENT_XR] = xr
                    return k, OVERRUN
            opening = valve_step(valve)
            if kind == KIND_PHYSICAL:
                ctrl[a_spring] = physical_gas_step(gas_state, gas_constants, xr, opening)
            elif kind == KIND_THESIS:
                ctrl[a_spring] = thesis_gas_step(gas_state, gas_constants, xr, opening)
            else:
                raise ValueError("advance_physics: unknown pneumatic model kind")
            ctrl[a_shaker] = inputs[0, k]
            mj_step(model_address, data_address)
            k += 1
        if k != sample_at:
            return k, REACHED
        if kind == KIND_PHYSICAL:
            ps, pr, ts, tr, ms, mr, mdot = physical_readings(gas_state, gas_constants)
        else:
            ps, pr, ts, tr, ms, mr, mdot = thesis_readings(gas_state, gas_constants)
        xs, xd = qpos[i_carrier], qpos[i_table]
        pa = run[RUN_PA]
        v_xs, v_xd, v_ps = adc_sample(noise, j, xs, xd, ps - pa, run[RUN_SX], run[RUN_SP], run[RUN_LSB], run[RUN_ADC_RANGE])
        row = rows[j]
        row[COL_T], row[COL_XD_CMD], row[COL_XD], row[COL_XS], row[COL_XR] = k * run[RUN_DT], inputs[1, k], xd, xs, xs - xd
        row[COL_XR_DOT] = qvel[int(run[RUN_DOF_CARRIER])] - qvel[int(run[RUN_DOF_TABLE])]
        row[COL_PS], row[COL_PR], row[COL_TS], row[COL_TR], row[COL_MS], row[COL_MR], row[COL_MDOT] = ps, pr, ts, tr, ms, mr, mdot
        row[COL_SPRING_FORCE], row[COL_SHAKER_FORCE], row[COL_OPENING] = ctrl[a_spring], actuator_force[a_shaker], valve[OPENING]
        row[COL_SENSOR_XS], row[COL_SENSOR_XD], row[COL_SENSOR_PS] = v_xs, v_xd, v_ps
        if not np.isfinite(xs + xd + ps + pr):  # any NaN or inf propagates into the sum
            return k, NON_FINITE
        if ps > run[RUN_SPRING_LIMIT]:
            return k, SPRING_OVERPRESSURE
        if ps > run[RUN_VALVE_LIMIT] or pr > run[RUN_VALVE_LIMIT]:
            return k, VALVE_OVERPRESSURE
        if ps <= 0.0 or pr <= 0.0:
            return k, NON_POSITIVE_PRESSURE
        return k, SAMPLED

    return advance_physics


advance_physics = _build_loop(source_stamp(__file__, *(m.__file__ for m in (base_module, flow_module, physical_module, thesis_module,
                                                                            valve_module, sensors_module, channels_module))))


def probe_step(model: mujoco.MjModel) -> None:
    """Step ``model`` once through the Python bindings on scratch data; raises ``mujoco.FatalError`` where ``mj_step`` would fail."""
    mujoco.mj_step(model, mujoco.MjData(model))


def warm_up() -> None:
    """Load (first time in a fresh install: compile, ~1 s) the compiled loop without stepping anything."""
    if not advance_physics.signatures:
        z, z2 = np.zeros(N_RUN), np.zeros((1, 1))
        advance_physics(0, 0, 1, 0, KIND_PHYSICAL, 0, 0, z, z, z, z, z, z, z, z2, z, z2, z2, z)
