"""The walking controller: joint targets for the position servos from the plan, by analytic IK.

Targets come from the plan's geometry: the torso (placed so that the whole-body CoM, legs included,
follows the LIPM CoM) and the soles. The plan is shifted by an anchor offset that is re-measured at each
touchdown: where the landing foot really is minus where the plan put it. After a slide the robot keeps
walking from where it is, and the balance feedback (CoM error against the re-anchored plan, fed into the
torso target) never tries to undo a slip.
"""

from __future__ import annotations

import math

import mujoco  # type: ignore[import-untyped]
import numpy as np

from vsfs_cli.sim.physics.ik import leg_ik
from vsfs_cli.sim.physics.model import ANKLE_HEIGHT, HIP_WIDTH, JOINTS, PREFIX
from vsfs_cli.sim.physics.plan import Reference

F64 = np.ndarray
CORRECTION_EVERY = 10  # samples between whole-body CoM corrections of the torso (interpolated between)


def _rz(yaw: float) -> F64:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Controller:
    """Joint targets (12,) in actuator order for a torso position and two sole positions (world)."""

    def __init__(self, model: mujoco.MjModel, ref: Reference, hip_height: float) -> None:
        self.model = model
        self.ref = ref
        self.hip_height = hip_height
        self.rot = _rz(ref.heading)
        self.qadr = np.array(
            [model.jnt_qposadr[model.joint(PREFIX[s] + j).id] for s in ("left", "right") for j in JOINTS]
        )
        self.torso = self._torso_path()

    def joints(self, torso_xy: F64, feet: F64) -> F64:
        """IK for the torso at (x, y, hip_height), upright, yawed by the heading; feet (2, 3) soles."""
        base = np.array([torso_xy[0], torso_xy[1], self.hip_height])
        out = np.empty(12)
        for i, side in enumerate((1.0, -1.0)):
            hip = base + self.rot @ np.array([0.0, side * HIP_WIDTH, 0.0])
            ankle = feet[i] + np.array([0.0, 0.0, ANKLE_HEIGHT])
            out[6 * i : 6 * i + 6] = leg_ik(self.rot.T @ (ankle - hip))
        return out

    def qpos(self, torso_xy: F64, feet: F64) -> F64:
        """A full qpos (free joint + legs) for the pose."""
        q = np.zeros(self.model.nq)
        q[:3] = (torso_xy[0], torso_xy[1], self.hip_height)
        q[3:7] = (math.cos(self.ref.heading / 2), 0.0, 0.0, math.sin(self.ref.heading / 2))
        q[self.qadr] = self.joints(torso_xy, feet)
        return q

    def _torso_path(self) -> F64:
        """(N, 2) torso positions putting the whole-body CoM on the plan's CoM (two fixed-point passes)."""
        model, ref = self.model, self.ref
        data = mujoco.MjData(model)
        mass = model.body_mass[:, None]
        idx = np.arange(0, len(ref), CORRECTION_EVERY)
        torso = ref.com[idx].copy()
        for _ in range(2):
            for j, k in enumerate(idx):
                data.qpos[:] = self.qpos(torso[j], ref.feet[:, k])
                mujoco.mj_kinematics(model, data)
                com = (mass * data.xipos).sum(axis=0)[:2] / mass.sum()
                torso[j] += ref.com[k] - com
        t = np.arange(len(ref))
        return np.column_stack([np.interp(t, idx, torso[:, 0]), np.interp(t, idx, torso[:, 1])])
