"""The compiled physics loop: air spring, valve lag, shaker drive and ``mj_step`` between control samples.

Between two control samples nothing in Python needs to run: the carrier and
table positions go into the stop check and the gas model, the gas model gives
the air-spring force, the valve opening follows its command, the shaker gets
its drive, and MuJoCo steps. :func:`advance_physics` does exactly that for a
run of physics steps in one compiled call (Numba), calling MuJoCo's C
``mj_step`` directly on the same ``mjModel``/``mjData`` the Python bindings
hold, so the per-step cost is the C step plus a few hundred nanoseconds
instead of the Python interpreter's overhead per step. The control sample
(sensors, controller, recording) stays in Python in :mod:`twin.sim`.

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

from . import valve as valve_module
from .compiled import kernel, source_stamp
from .pneumatics import base as base_module
from .pneumatics import flow as flow_module
from .pneumatics import physical as physical_module
from .pneumatics import thesis as thesis_module
from .pneumatics.base import KIND_PHYSICAL, KIND_THESIS
from .pneumatics.physical import physical_gas_step
from .pneumatics.thesis import thesis_gas_step
from .valve import valve_step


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
# Why advance_physics returned.
REACHED, NEW_HIT, OVERRUN = range(3)


def _build_loop(stamp: int):
    """The compiled loop, its cache keyed to ``stamp`` (:func:`twin.compiled.source_stamp` of every module it takes code from)."""

    @kernel(nogil=True)
    def advance_physics(k: int, k_end: int, kind: int, gas_state: np.ndarray, gas_constants: np.ndarray, valve: np.ndarray,
                        qpos: np.ndarray, ctrl: np.ndarray, drive: np.ndarray, track: np.ndarray,
                        qpos_carrier: int, qpos_table: int, act_spring: int, act_shaker: int, stroke: float, overrun: float,
                        model_address: int, data_address: int) -> tuple[int, int]:
        """Physics steps ``k`` .. ``k_end - 1``; returns ``(k reached, REACHED | NEW_HIT | OVERRUN)``.

        Per step: Xr = Xs - Xd from ``qpos`` [m]; the stop check (``|Xr| >
        stroke``: a hit, counted once per excursion in ``track``; ``> overrun``:
        stop); the valve lag (``valve``, :func:`twin.valve.valve_step`); the gas
        step of model ``kind`` (``gas_state`` advanced in place, force [N] into
        ``ctrl[act_spring]``); ``drive[k]`` into ``ctrl[act_shaker]``; ``mj_step``.
        On NEW_HIT and OVERRUN step ``k`` is not taken and ``track[EVENT_XR]``
        holds its Xr; calling again continues (the hit is not counted twice).
        """
        if stamp < 0:  # never true: reading the stamp makes it part of the compiled cache's key
            return k, REACHED
        while k < k_end:
            xr = qpos[qpos_carrier] - qpos[qpos_table]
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
                ctrl[act_spring] = physical_gas_step(gas_state, gas_constants, xr, opening)
            elif kind == KIND_THESIS:
                ctrl[act_spring] = thesis_gas_step(gas_state, gas_constants, xr, opening)
            else:
                raise ValueError("advance_physics: unknown pneumatic model kind")
            ctrl[act_shaker] = drive[k]
            mj_step(model_address, data_address)
            k += 1
        return k, REACHED

    return advance_physics


advance_physics = _build_loop(source_stamp(__file__, *(m.__file__ for m in (base_module, flow_module, physical_module, thesis_module, valve_module))))


def probe_step(model: mujoco.MjModel) -> None:
    """Step ``model`` once through the Python bindings on scratch data; raises ``mujoco.FatalError`` where ``mj_step`` would fail."""
    mujoco.mj_step(model, mujoco.MjData(model))


def warm_up() -> None:
    """Load (first time in a fresh install: compile, ~1 s) the compiled loop without stepping anything."""
    if not advance_physics.signatures:
        z = np.zeros(N_TRACK)
        advance_physics(0, 0, KIND_PHYSICAL, z, z, z, z, z, z, z, 0, 0, 0, 0, 0.0, 0.0, 0, 0)
