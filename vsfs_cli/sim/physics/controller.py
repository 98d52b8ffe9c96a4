"""The walking controller: joint targets for the position servos from the plan, by analytic IK.

Controller: targets from the plan's geometry, the torso placed so that the whole-body CoM (legs
included) follows the LIPM CoM, and the soles. Anchors: the plan is shifted per foot by an offset
re-measured at every touchdown and lift-off (where the feet really are minus where the plan put them),
and the torso by a blend of the two (the stance foot's in single support, a ramp in double support).
After a slide the robot keeps walking from where it is: no joint target ever tries to undo a slip.
Balance: the swing foot steps by the balance error (CoM against the re-anchored plan, see
run._dcm_error), at most MAX_STEP_ADJUST, never closer than MIN_STEP_WIDTH beside the stance foot.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from vsfs_cli.sim.physics.ik import leg_ik
from vsfs_cli.sim.physics.model import ANKLE_HEIGHT, HIP_WIDTH, JOINTS, PREFIX
from vsfs_cli.sim.physics.plan import Reference

F64 = np.ndarray
CORRECTION_EVERY = 10  # samples between whole-body CoM corrections of the torso (interpolated between)
STEP_GAIN = 1.0  # stepping: the swing foot moves by the balance error (run._dcm_error) times this
MAX_STEP_ADJUST = 0.08  # m
MIN_STEP_WIDTH = 0.14  # m, sole centres across the walking line (the soles are 0.12 wide)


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


class Anchors:
    """The plan's offsets: re-measured at each touchdown from where the feet really are (see controller)."""

    def __init__(self, ref: Reference) -> None:
        self.ref = ref
        self.offset = np.zeros((2, 2))  # per foot: actual − planned sole position at its last anchoring
        self.lift_offset = np.zeros((2, 2))
        n = len(ref)
        # Touchdowns, and lift-offs too: a foot that slid in double support is taken where it is.
        self.touchdowns = {k for i in (0, 1) for run in ref.swings[i] for k in run if k < n}
        self.swing_of = np.full(n, -1)
        self.swing_s = np.zeros(n)
        self.landing = np.zeros(n, dtype=int)  # the touchdown sample of the swing under way
        for i in (0, 1):
            for a, b in ref.swings[i]:
                self.swing_of[a:b] = i
                self.landing[a:b] = min(b, n - 1)
                self.swing_s[a:b] = np.linspace(0, 1, b - a + 2)[1:-1]
        # Weight of the left foot's offset in the torso's: 1 / 0 in single support, a ramp in double.
        single = ref.contact[:, 0] != ref.contact[:, 1]
        idx = np.flatnonzero(single)
        w = ref.contact[idx, 0].astype(float)
        self.w_left = np.interp(np.arange(n), idx, w) if len(idx) else np.full(n, 0.5)

    def touchdown(self, k: int) -> bool:
        return k in self.touchdowns

    def reanchor(self, k: int, soles: F64) -> None:
        self.offset = soles - self.ref.feet[:, k, :2]

    def targets(self, k: int, torso: F64, feet: F64) -> tuple[F64, F64]:
        feet = feet.copy()
        swing = self.swing_of[k]
        for i in (0, 1):
            if i == swing:
                s = self.swing_s[k]
                blend = s**3 * (10 - 15 * s + 6 * s**2)
                if k == 0 or self.swing_of[k - 1] != i:  # first sample of this swing
                    self.lift_offset[i] = self.offset[i]
                feet[i, :2] += self.lift_offset[i] + (self.offset[1 - i] - self.lift_offset[i]) * blend
            else:
                feet[i, :2] += self.offset[i]
        return torso + self.torso_offset(k), feet

    def torso_offset(self, k: int) -> F64:
        w = self.w_left[k]
        return np.asarray(w * self.offset[0] + (1 - w) * self.offset[1])

    def step_adjustment(self, k: int, dcm_error: F64) -> F64:
        """(2, 2) extra sole displacement: the swing foot steps towards the capture point's error
        (gain STEP_GAIN, at most MAX_STEP_ADJUST), blended in over the swing."""
        out = np.zeros((2, 2))
        i = self.swing_of[k]
        if i >= 0:
            s = self.swing_s[k]
            # Not held fixed late in the swing: holding it delays the feedback and the walk goes unstable.
            adjust = np.clip(STEP_GAIN * dcm_error, -MAX_STEP_ADJUST, MAX_STEP_ADJUST)
            out[i] = self._keep_width(i, k, adjust) * s**3 * (10 - 15 * s + 6 * s**2)
        return out

    def _keep_width(self, i: int, k: int, adjust: F64) -> F64:
        """The adjustment, limited so the swing foot lands at least MIN_STEP_WIDTH beside the stance
        foot (on its own side, heading frame): the legs never cross."""
        b = self.landing[k]
        land = self.ref.feet[i, b, :2] + self.offset[1 - i] + adjust
        stance = self.ref.feet[1 - i, k, :2] + self.offset[1 - i]
        c, s = math.cos(self.ref.heading), math.sin(self.ref.heading)
        side = 1.0 if i == 0 else -1.0  # the left foot belongs on the stance foot's left
        lateral = side * (-s * (land[0] - stance[0]) + c * (land[1] - stance[1]))
        if lateral >= MIN_STEP_WIDTH:
            return adjust
        return np.asarray(adjust + side * (MIN_STEP_WIDTH - lateral) * np.array([-s, c]))
