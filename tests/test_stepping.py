"""The compiled physics loop against the same steps taken one by one from Python."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from tests.conftest import make_scenario
from twin.sim import Simulation
from twin.stepping import AT_STOP, EVENT_XR, HITS, MAX_ABS_XR, N_TRACK, NEW_HIT, OVERRUN, REACHED, advance_physics

SINE = {"duration": 1.0, "excitation": {"type": "sine", "amplitude": "0.5 in", "frequency": "2 Hz"}, "controller": {"type": "fixed", "voltage": 6.5}}


def _fresh(model: str) -> Simulation:
    sim = Simulation(make_scenario(SINE, [f"physics.model='{model}'"]))
    sim.rig.reset()
    sim.model.reset()
    sim.valve.settle(0.0)
    sim.valve.command(7.5)  # the opening moves through the lag and the rate limit during the test
    return sim


def _compiled(sim: Simulation, steps: int, stroke: float = 1.0) -> np.ndarray:
    rig, d = sim.rig, sim.rig.data
    drive = sim.shaker.servo_input(sim.x_cmd, sim.v_cmd)
    track = np.zeros(N_TRACK)
    k, why = advance_physics(0, steps, sim.model.kind, sim.model.state, sim.model.constants(sim.dt), sim.valve.state, d.qpos, d.ctrl, drive, track,
                             rig.qpos_carrier, rig.qpos_table, rig.act_spring, rig.act_shaker, stroke, stroke + 1.0, sim.rig.model._address, d._address)
    assert (k, why) == (steps, REACHED)
    return np.concatenate([d.qpos, d.qvel, sim.model.state, sim.valve.state])


def _interpreted(sim: Simulation, steps: int) -> np.ndarray:
    """The same per-step sequence written out in Python with the models' own methods."""
    rig, m, d = sim.rig, sim.rig.model, sim.rig.data
    drive = sim.shaker.servo_input(sim.x_cmd, sim.v_cmd)
    for k in range(steps):
        xr = d.qpos[rig.qpos_carrier] - d.qpos[rig.qpos_table]
        opening = sim.valve.step()
        d.ctrl[rig.act_spring] = sim.model.advance(float(xr), opening, sim.dt)
        d.ctrl[rig.act_shaker] = drive[k]
        mujoco.mj_step(m, d)
    return np.concatenate([d.qpos, d.qvel, sim.model.state, sim.valve.state])


@pytest.mark.parametrize("model", ["physical", "thesis"])
def test_compiled_loop_takes_exactly_the_python_steps(model):
    steps = 1500  # 0.75 s at 2 kHz: the valve opens, gas flows, the table moves
    compiled = _compiled(_fresh(model), steps)
    interpreted = _interpreted(_fresh(model), steps)
    np.testing.assert_array_equal(compiled, interpreted)
    assert abs(compiled[0]) > 1e-3  # something moved


def test_compiled_loop_stops_before_a_new_hit_and_an_overrun_then_resumes():
    sim = _fresh("physical")
    rig, d = sim.rig, sim.rig.data
    d.qpos[rig.qpos_carrier] = 0.03  # Xr = +30 mm, past a 20 mm "stroke", inside 20 + 15 mm
    drive = np.zeros(10)
    track = np.zeros(N_TRACK)
    args = (sim.model.kind, sim.model.state, sim.model.constants(sim.dt), sim.valve.state, d.qpos, d.ctrl, drive, track,
            rig.qpos_carrier, rig.qpos_table, rig.act_spring, rig.act_shaker)
    addresses = (rig.model._address, d._address)
    k, why = advance_physics(0, 5, *args, 0.02, 0.035, *addresses)
    assert (k, why) == (0, NEW_HIT)  # step 0 not taken
    assert track[HITS] == 1 and track[AT_STOP] == 1 and track[EVENT_XR] == pytest.approx(0.03) and track[MAX_ABS_XR] == pytest.approx(0.03)
    k, why = advance_physics(0, 1, *args, 0.02, 0.035, *addresses)
    assert (k, why) == (1, REACHED) and track[HITS] == 1  # still at the stop: not counted again
    d.qpos[rig.qpos_carrier] = d.qpos[rig.qpos_table] - 0.04  # Xr = -40 mm: beyond 20 + 15 mm
    k, why = advance_physics(1, 5, *args, 0.02, 0.035, *addresses)
    assert (k, why) == (1, OVERRUN) and track[HITS] == 1  # outside the stroke ever since the hit: no new one
    assert track[EVENT_XR] == pytest.approx(-0.04) and math.isclose(track[MAX_ABS_XR], 0.04)


def test_a_mujoco_error_raises_before_the_compiled_loop_instead_of_ending_the_process():
    sim = Simulation(make_scenario(SINE))
    sim.rig.model.opt.integrator = 99  # mj_step calls mju_error("invalid integrator")
    with pytest.raises(mujoco.FatalError, match="integrator"):
        sim.run(progress=False)


def test_read_only_install_gets_a_writable_cache_folder(tmp_path, monkeypatch):
    from pathlib import Path

    from twin import compiled

    package = str(Path(compiled.__file__).parent)
    real_access = compiled.os.access
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setattr(compiled.Path, "home", classmethod(lambda cls: tmp_path))
    monkeypatch.setattr(compiled.os, "access", lambda path, mode: False if str(path) == package else real_access(path, mode))
    assert compiled._cache_dir_for_read_only_install() == str(tmp_path / ".cache" / "twin-numba")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert compiled._cache_dir_for_read_only_install() is None  # the user's choice stands


def test_kernel_caches_are_keyed_to_every_source_they_take_code_from(tmp_path):
    from twin.compiled import source_stamp

    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("x = 1\n")
    b.write_text("y = 2\n")
    before = source_stamp(a, b)
    b.write_text("y = 3\n")  # an edit in a dependency, not in the kernel's own file
    assert source_stamp(a, b) != before and source_stamp(a, b) >= 0
