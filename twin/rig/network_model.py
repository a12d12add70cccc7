"""The MuJoCo side of a described rig: the generated MJCF loaded, and the indices the compiled loop reads.

Each spring's stroke is its tendon's length, a fixed combination of joint coordinates; the loop computes it from
``qpos`` with the coefficients MuJoCo itself holds for the tendon (``wrap_objid``, ``wrap_prm``), so the stroke the
gas model sees and the one the bump stops limit are the same number.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .description.catalogue import Described
from .description.mjcf import mjcf, names
from .description.trim import Trim


class NetworkRig:
    """Model + data of a described rig at its trim (``free_stroke``: the springs' bump stops out of the way)."""

    def __init__(self, described: Described, t: Trim, timestep: float, free_stroke: bool = False) -> None:
        self.described = described
        self.xml = mjcf(described, timestep, t)
        self.model = m = mujoco.MjModel.from_xml_string(self.xml)
        n = names(described)
        d = described.description

        def ident(kind, name: str) -> int:
            return mujoco.mj_name2id(m, kind, name)

        joint, actuator, tendon = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR, mujoco.mjtObj.mjOBJ_TENDON
        posts = [ident(joint, n["posts"][p]) for p in d.posts]
        self.post_qpos = np.array([m.jnt_qposadr[i] for i in posts], dtype=np.int64)
        self.post_dof = np.array([m.jnt_dofadr[i] for i in posts], dtype=np.int64)
        self.post_actuator = np.array([ident(actuator, n["posts"][p]) for p in d.posts], dtype=np.int64)
        self.spring_actuator = np.array([ident(actuator, n["springs"][s]) for s in d.springs], dtype=np.int64)
        self.carrier_body = ident(mujoco.mjtObj.mjOBJ_BODY, "carrier")
        self.carrier_mass, self.carrier_inertia = float(m.body_mass[self.carrier_body]), m.body_inertia[self.carrier_body].copy()
        carrier = [ident(joint, name) for name in ("carrier", "carrier_pitch", "carrier_roll")]
        self.carrier_qpos = np.array([m.jnt_qposadr[i] if i >= 0 else -1 for i in carrier], dtype=np.int64)
        self.carrier_dof = np.array([m.jnt_dofadr[i] if i >= 0 else -1 for i in carrier], dtype=np.int64)
        tendons = [ident(tendon, n["strokes"][s]) for s in d.springs]
        width = max(int(m.tendon_num[i]) for i in tendons)
        self.stroke_qpos = np.full((len(tendons), width), -1, dtype=np.int64)
        self.stroke_dof = np.full((len(tendons), width), -1, dtype=np.int64)
        self.stroke_coef = np.zeros((len(tendons), width))
        for row, i in enumerate(tendons):
            for w in range(int(m.tendon_num[i])):
                address = int(m.tendon_adr[i]) + w
                self.stroke_qpos[row, w] = m.jnt_qposadr[m.wrap_objid[address]]
                self.stroke_dof[row, w] = m.jnt_dofadr[m.wrap_objid[address]]
                self.stroke_coef[row, w] = m.wrap_prm[address]
        self.stroke_limit = np.array([np.inf if free_stroke else d.springs[s].stroke for s in d.springs])
        if free_stroke:
            m.tendon_limited[tendons] = 0
        self.home = ident(mujoco.mjtObj.mjOBJ_KEY, "home")
        self.data = mujoco.MjData(m)
        self.reset()

    def add_mass(self, mass: float) -> None:
        """Lay ``mass`` [kg] on the carrier at its centre of mass (negative: take it off): its mass and, in proportion, its
        inertia change; MuJoCo takes both from the model at every step. ValueError if the carrier would weigh nothing."""
        m = self.model
        new = m.body_mass[self.carrier_body] + mass
        if new <= 0.0:
            raise ValueError(f"taking {-mass:g} kg off a {m.body_mass[self.carrier_body]:g} kg carrier leaves nothing")
        m.body_inertia[self.carrier_body] *= new / m.body_mass[self.carrier_body]
        m.body_mass[self.carrier_body] = new

    def warnings(self) -> list[str]:
        """MuJoCo warnings raised so far in this rig's data, as text (counts of each kind)."""
        return [f"{mujoco.mjtWarning(i).name}: {w.number} time(s)" for i, w in enumerate(self.data.warning) if w.number]

    def reset(self) -> None:
        """Put the rig at the ``home`` keyframe (the trim)."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home)
        mujoco.mj_forward(self.model, self.data)
