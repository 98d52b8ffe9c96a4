"""A synthetic kinematic log with a known answer: a base moving and turning, two feet that hold still
in the world except where told to slide at a known velocity. Everything the fused detector reads (IMU
specific force, orientation, gyro, feet in the IMU frame, contact) follows exactly from the truth."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from vsfs_cli.model.signals import GRAVITY

F64 = np.ndarray


@dataclass(frozen=True)
class Slide:
    leg: int  # 0 left, 1 right
    start_s: float
    end_s: float
    velocity: tuple[float, float]  # m/s, world, constant while sliding


@dataclass(frozen=True)
class KinLog:
    t: F64  # (N,) s
    acc: F64  # (N, 3) specific force, IMU frame
    quat: F64  # (N, 4) IMU to world
    gyro: F64  # (N, 3) IMU frame
    feet_imu: F64  # (N, 2, 3) contact points in the IMU frame
    contact: F64  # (N, 2) bool
    base_vel: F64  # (N, 3) truth, world
    foot_vel: F64  # (N, 2, 3) truth, world
    slides: tuple[Slide, ...] = field(default=())


def _rot_z(yaw: F64) -> F64:
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((len(yaw), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def kin_log(duration: float = 6.0, slides: tuple[Slide, ...] = (), swing: tuple[float, float] = (1.0, 1.6),
            T: float = 1e-3, yaw_amp: float = 0.2) -> KinLog:  # fmt: skip
    t = np.arange(round(duration / T)) * T
    w = 2 * np.pi * 0.8
    pos = np.column_stack([0.3 * t + 0.02 * np.sin(w * t), 0.03 * np.sin(0.5 * w * t), 0.9 + 0 * t])
    vel = np.column_stack([0.3 + 0.02 * w * np.cos(w * t), 0.015 * w * np.cos(0.5 * w * t), 0 * t])
    acc = np.column_stack([-0.02 * w * w * np.sin(w * t), -0.0075 * w * w * np.sin(0.5 * w * t), 0 * t])
    yaw = yaw_amp * np.sin(0.5 * t)
    yaw_rate = 0.5 * yaw_amp * np.cos(0.5 * t)
    R = _rot_z(yaw)
    quat = np.column_stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)])
    gyro = np.column_stack([0 * t, 0 * t, yaw_rate])
    f_world = acc + np.array([0.0, 0.0, GRAVITY])
    f_imu = np.einsum("nji,nj->ni", R, f_world)
    feet = np.zeros((len(t), 2, 3))
    foot_vel = np.zeros((len(t), 2, 3))
    for leg, y in ((0, 0.1), (1, -0.1)):
        v = np.zeros((len(t), 3))
        for s in slides:
            if s.leg == leg:
                on = (t >= s.start_s) & (t < s.end_s)
                v[on, :2] = s.velocity
        foot_vel[:, leg] = v
        feet[:, leg] = np.array([0.2, y, 0.0]) + np.cumsum(v, axis=0) * T
    contact = np.ones((len(t), 2), dtype=bool)
    contact[(t >= swing[0]) & (t < swing[1]), 1] = False  # the right foot swings once
    feet_imu = np.einsum("nji,nkj->nki", R, feet - pos[:, None, :])
    return KinLog(t, f_imu, quat, gyro, feet_imu, contact, vel, foot_vel, tuple(slides))


MASS = 60.0
MU = 0.1  # the sliding feet's kinetic friction


def kin_signals(log: KinLog, kinematics: bool = True, stamp0_ns: int = 10**18):
    """Signals of the log for the core: each foot carries half the weight (all of it while the other
    swings); a sliding foot gets Coulomb friction MU·F_z against its sliding; a held one 0.05·F_z."""
    from vsfs_cli.model.signals import Signals

    n = len(log.t)
    share = np.where(log.contact[:, [1, 0]], 0.5, 1.0) * log.contact
    fz = share * MASS * GRAVITY
    forces = []
    for j in range(2):
        v = log.foot_vel[:, j, :2]
        sp = np.hypot(v[:, 0], v[:, 1])
        dirn = np.divide(v, sp[:, None], out=np.zeros_like(v), where=sp[:, None] > 0)
        ft = np.where(sp[:, None] > 0, -MU * fz[:, j, None] * dirn, np.array([0.05, 0.0]) * fz[:, j, None])
        forces.append(np.column_stack([ft, fz[:, j]]))
    stamps = stamp0_ns + np.arange(n, dtype=np.int64) * 1_000_000
    extra = {}
    if kinematics:
        extra = dict(imu_gyro=log.gyro, left_in_imu=log.feet_imu[:, 0], right_in_imu=log.feet_imu[:, 1],
                     kinematics="base_link: imu base_link, left l_sole, right r_sole")  # fmt: skip
    return Signals(stamp_ns=stamps, imu_acc=log.acc, imu_quat=log.quat, left_force=forces[0],
                   right_force=forces[1], zmp=np.zeros((n, 2)), **extra)  # fmt: skip
