"""Analytic inverse kinematics of one leg (hip yaw, roll, pitch intersecting; knee; ankle pitch, roll).

The foot is kept parallel to the ground. Input: the ankle position relative to the hip joint, in the
torso's frame (torso upright), and the foot's yaw relative to the torso. Output: the six joint angles in
model.JOINTS order. Checked against MuJoCo's forward kinematics in the tests.
"""

from __future__ import annotations

import math

import numpy as np

from vsfs_cli.sim.physics.model import SHANK, THIGH

F64 = np.ndarray


def leg_ik(ankle: F64, yaw: float = 0.0) -> F64:
    """Joint angles (6,) putting the ankle at `ankle` (3,) from the hip, the foot flat and yawed by `yaw`."""
    c, s = math.cos(yaw), math.sin(yaw)
    # Into the frame after hip yaw: r = Rz(−yaw)·ankle.
    x, y, z = c * ankle[0] + s * ankle[1], -s * ankle[0] + c * ankle[1], ankle[2]
    roll = math.atan2(y, -z)  # hip roll about x: rotating −z towards +y
    zr = -math.hypot(y, z)  # the leg's length along its rolled axis (negative: downwards)
    d = min(math.hypot(x, zr), THIGH + SHANK - 1e-6)
    cos_knee = (THIGH**2 + SHANK**2 - d**2) / (2 * THIGH * SHANK)
    knee = math.pi - math.acos(max(-1.0, min(1.0, cos_knee)))  # > 0 bends the shank backwards
    # Hip pitch about y (positive tilts −z towards −x): the thigh's angle from the leg axis, minus
    # the leg axis's forward lean.
    alpha = math.asin(max(-1.0, min(1.0, SHANK * math.sin(knee) / d)))
    lean = math.atan2(x, -zr)  # forward lean of the hip-ankle line
    hip_pitch = -(lean + alpha)
    ankle_pitch = -(hip_pitch + knee)
    return np.array([yaw, roll, hip_pitch, knee, ankle_pitch, -roll])
