"""Stepping the biped through a scenario and recording, at every 1 ms step, what its sensors read and
what really happened (contacts, ground forces, contact-point velocities, CoM, pushes).

Nothing here adds noise or picks rates: that is the log's business (channels.py).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.physics.controller import Anchors, Controller
from vsfs_cli.sim.physics.model import FT_HEIGHT, PREFIX, ModelSpec, Patch, build_xml
from vsfs_cli.sim.physics.plan import Reference, reference
from vsfs_cli.sim.physics.spec import Scenario

F64 = np.ndarray
HIP_HEIGHT = 0.69  # m, torso origin above the floor while walking (knees bent)
CONTACT_MIN_FRACTION = 0.01  # a foot is in contact when the ground pushes it with > 1 % of the weight
VEL_GAIN = 0.3  # share of the CoM velocity error in the balance error (see _dcm_error)
DCM_FILTER = 1 / 50  # per step: a 50 ms low-pass (touchdown impacts shake the CoM velocity)
SETTLE_STEPS = 1500  # 1.5 s standing, not recorded: the servos and contacts settle first
FELL_BELOW = 0.5  # m, torso origin height below which the robot has fallen


@dataclass(frozen=True)
class Record:
    """Per 1 ms step (N rows). Sensor readings as MuJoCo gives them, noise-free:
    acc, gyro (N, 3) in the IMU frame (acc = specific force); quat (N, 4) w, x, y, z, IMU frame to world;
    force, torque (2, N, 3) [left, right] in the foot sensor frame, acting on the leg above the sensor;
    joints, joint_vel, joint_effort (N, 12); fk_pos (2, N, 3), fk_quat (2, N, 4): foot sensor frame in
    base_link, from the joint angles.
    Truth, world frame: base_pos (N, 3), base_quat (N, 4); com, com_vel (N, 3); contact (N, 2);
    grf (2, N, 3) ground force on each foot; cop (2, N, 3) its centre of pressure; point_vel (2, N, 3)
    velocity of the foot's material point at the CoP (the sole centre when airborne); sole (2, N, 3) the
    sole centre's position; push (N, 3)."""

    acc: F64
    gyro: F64
    quat: F64
    force: F64
    torque: F64
    joints: F64
    joint_vel: F64
    joint_effort: F64
    fk_pos: F64
    fk_quat: F64
    base_pos: F64
    base_quat: F64
    com: F64
    com_vel: F64
    contact: F64
    grf: F64
    cop: F64
    point_vel: F64
    sole: F64
    push: F64
    joint_names: tuple[str, ...]
    com_height: float
    mass: float

    def __len__(self) -> int:
        return len(self.acc)

    @property
    def fell(self) -> bool:
        return bool(np.min(self.base_pos[:, 2]) < FELL_BELOW)


def gait_of(scn: Scenario, com_height: float) -> GaitSpec:
    return GaitSpec(
        mass=scn.mass, com_height=com_height, steps=scn.steps, step_length=scn.step_length,
        step_width=scn.step_width, single_support=scn.single_support, double_support=scn.double_support,
        stand_start=scn.stand_start, stand_end=scn.stand_end, heading_deg=scn.heading_deg,
    )  # fmt: skip


def footsteps(ref: Reference) -> list[tuple[str, F64]]:
    """Planned footholds in order: the two starting feet (left, right), then each step's landing."""
    out = [("left", ref.feet[0, 0, :2]), ("right", ref.feet[1, 0, :2])]
    landings = sorted((b, i) for i in (0, 1) for _, b in ref.swings[i])
    out += [(("left", "right")[i], ref.feet[i, min(b, len(ref) - 1), :2]) for b, i in landings]
    return out


def _patches(scn: Scenario, ref: Reference) -> tuple[Patch, ...]:
    """The scenario's low-mu patches placed on the ground, each turned to the walk's heading: a patch
    with a `stance` is centred on that planned foothold of `footsteps(ref)` (0 = where the left foot
    stands at the start, -1 = the right one, k >= 1 = the k-th step's landing), one without at its
    world (x, y). A stance the plan does not reach (spec.Scenario refuses it first) is a ValueError."""
    holds = footsteps(ref)  # [left start, right start, landing 1, landing 2, ...]
    out = []
    for p in scn.patches:
        if p.stance is not None:
            index = {0: 0, -1: 1}.get(p.stance, p.stance + 1)  # landing k is holds[k + 1]
            if not 0 <= index < len(holds):
                raise ValueError(f"no stance {p.stance} (-1, 0 or 1..{len(holds) - 2})")
            x, y = holds[index][1]
        else:
            x, y = float(p.x), float(p.y)  # type: ignore[arg-type]
        out.append(Patch(x, y, p.length, p.width, p.mu, scn.heading_deg))
    return tuple(out)


def _com_height(scn: Scenario) -> float:
    """Whole-body CoM height of the walking pose (a one-step plan is enough to build the pose)."""
    probe = reference(gait_of(scn, 0.7), scn.lift)
    model = mujoco.MjModel.from_xml_string(build_xml(ModelSpec(mass=scn.mass), HIP_HEIGHT))
    data = mujoco.MjData(model)
    data.qpos[:] = Controller(model, probe, HIP_HEIGHT).qpos(probe.com[0], probe.feet[:, 0])
    mujoco.mj_kinematics(model, data)
    return float((model.body_mass * data.xipos[:, 2]).sum() / model.body_mass.sum())


def robot_of(scn: Scenario) -> tuple[float, float]:
    """The mass and CoM height that `run(scn)` records, from the model alone (no simulation): what a
    caller checks a vsfs.toml against before the seconds of simulating."""
    model = mujoco.MjModel.from_xml_string(build_xml(ModelSpec(mass=scn.mass), HIP_HEIGHT))
    return float(model.body_subtreemass[model.body("base_link").id]), _com_height(scn)


def run(scn: Scenario) -> tuple[Record, Reference]:
    """Simulate the scenario; returns the recording and the plan it followed. Scenarios that differ only
    in their sensors (spec.SENSOR_FIELDS) share one run: the last few are kept (a bench runs a parent
    and its imperfect-sensor copies one after another)."""
    try:
        return _run(scn.physics)
    except ValueError as err:
        raise ValueError(f"scenario {scn.name}: {err}") from err


@functools.lru_cache(maxsize=2)
def _run(scn: Scenario) -> tuple[Record, Reference]:
    return simulate_walk(scn)


def simulate_walk(scn: Scenario) -> tuple[Record, Reference]:
    """The MuJoCo run itself, never cached (run.run shares it between sensor variants)."""
    zc = _com_height(scn)
    ref = reference(gait_of(scn, zc), scn.lift)
    model = mujoco.MjModel.from_xml_string(
        build_xml(ModelSpec(mass=scn.mass, mu=scn.mu, patches=_patches(scn, ref)), HIP_HEIGHT)
    )
    data = mujoco.MjData(model)
    ctl = Controller(model, ref, HIP_HEIGHT)
    return _Stepper(model, data, ctl, scn, zc).go(), ref


class _Stepper:
    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, ctl: Controller, scn: Scenario,
                 zc: float) -> None:  # fmt: skip
        self.m, self.d, self.ctl, self.scn, self.zc = model, data, ctl, scn, zc
        self.base = model.body("base_link").id
        self.feet = [model.body(PREFIX[s] + "foot_link").id for s in ("left", "right")]
        self.sites = [model.site(PREFIX[s] + "foot").id for s in ("left", "right")]
        self.imu_site = model.site("imu").id
        self.soles = [model.geom(PREFIX[s] + "sole").id for s in ("left", "right")]
        # the feet also collide with each other (a swing toe clipping the stance foot): only the floor
        # and the patches are ground, so only their contacts make truth contacts, forces and slips
        names = (model.geom(g).name or "" for g in range(model.ngeom))
        self.ground = {g for g, name in enumerate(names) if name.startswith(("floor", "patch"))}
        self.sensor = {name: model.sensor_adr[model.sensor(name).id] for name in (
            "imu_acc", "imu_gyro", "imu_quat", "l_force", "l_torque", "r_force", "r_torque")}  # fmt: skip
        self.joint_names = tuple(model.actuator(i).name for i in range(model.nu))
        self.qadr = ctl.qadr
        self.dadr = np.array([model.jnt_dofadr[model.joint(n).id] for n in self.joint_names])
        self.omega = math.sqrt(9.806 / zc)
        self.plan_vel = np.gradient(ctl.ref.com, 0.001, axis=0)

    def go(self) -> Record:
        m, d, ctl, ref = self.m, self.d, self.ctl, self.ctl.ref
        n = len(ref)
        out = {k: np.zeros(s) for k, s in {
            "acc": (n, 3), "gyro": (n, 3), "quat": (n, 4), "force": (2, n, 3), "torque": (2, n, 3),
            "joints": (n, 12), "joint_vel": (n, 12), "joint_effort": (n, 12), "fk_pos": (2, n, 3),
            "fk_quat": (2, n, 4), "base_pos": (n, 3), "base_quat": (n, 4), "com": (n, 3), "com_vel": (n, 3),
            "contact": (n, 2), "grf": (2, n, 3), "cop": (2, n, 3), "point_vel": (2, n, 3), "sole": (2, n, 3),
            "push": (n, 3),
        }.items()}  # fmt: skip
        d.qpos[:] = ctl.qpos(ctl.torso[0], ref.feet[:, 0])
        d.qpos[2] += 0.0005
        q0 = ctl.joints(ctl.torso[0], ref.feet[:, 0])
        for _ in range(SETTLE_STEPS):  # let the feet settle onto the floor before the log starts
            d.ctrl[:] = q0
            mujoco.mj_step(m, d)
        anchor = Anchors(ref)
        push_rot = np.array([[math.cos(ref.heading), -math.sin(ref.heading)],
                             [math.sin(ref.heading), math.cos(ref.heading)]])  # fmt: skip
        dcm = np.zeros(2)
        for k in range(n):
            if anchor.touchdown(k):
                anchor.reanchor(k, np.array([self._sole(i)[:2] for i in (0, 1)]))
            torso, feet = anchor.targets(k, ctl.torso[k], ref.feet[:, k])
            dcm += (self._dcm_error(k, anchor) - dcm) * DCM_FILTER  # low-pass: impacts shake the velocity
            feet[:, :2] += anchor.step_adjustment(k, dcm)
            d.ctrl[:] = ctl.joints(torso, feet)
            push = np.zeros(2)
            for p in self.scn.pushes:
                if p.start_s <= k / 1000 < p.start_s + p.duration_s:
                    push += push_rot @ np.array([p.fx, p.fy])
            d.xfrc_applied[self.base, :2] = push
            v0 = d.qvel[:3].copy()
            mujoco.mj_step(m, d)
            mujoco.mj_subtreeVel(m, d)  # MuJoCo fills subtree_linvel only on request
            self._record(out, k, push, (d.qvel[:3] - v0) / m.opt.timestep - m.opt.gravity)
        return Record(**out, joint_names=self.joint_names, com_height=self.zc,
                      mass=float(m.body_subtreemass[self.base]))  # fmt: skip

    def _dcm_error(self, k: int, anchor: Anchors) -> F64:
        """Balance error, horizontal: the CoM against the re-anchored plan, plus VEL_GAIN times its
        velocity error over ω (a damped capture point: the full one, gain 1, made slides worse)."""
        com, vel = self.d.subtree_com[self.base, :2], self.d.subtree_linvel[self.base, :2]
        position = com - (self.ctl.ref.com[k] + anchor.torso_offset(k))
        return np.asarray(position + VEL_GAIN * (vel - self.plan_vel[k]) / self.omega)

    def _sole(self, i: int) -> F64:
        return np.asarray(
            self.d.site_xpos[self.sites[i]] - self.d.site_xmat[self.sites[i]].reshape(3, 3)[:, 2] * FT_HEIGHT
        )

    def _record(self, out: dict[str, F64], k: int, push: F64, specific_force: F64) -> None:
        """specific_force (3,), world: the base's velocity change over the step, less gravity. MuJoCo's
        accelerometer gives the acceleration before the implicit integrator's damping and contact
        correction, which the motion does not follow (its 100 ms integral is off by 3 to 7 cm/s); a real
        IMU measures the motion. The IMU site sits at the base's origin, whose world velocity qvel[:3] is."""
        d, s = self.d, self.sensor
        out["acc"][k] = d.site_xmat[self.imu_site].reshape(3, 3).T @ specific_force
        out["gyro"][k] = d.sensordata[s["imu_gyro"] : s["imu_gyro"] + 3]
        out["quat"][k] = d.sensordata[s["imu_quat"] : s["imu_quat"] + 4]
        rb = d.xmat[self.base].reshape(3, 3)
        pb = d.xpos[self.base]
        for i, p in enumerate(("l_", "r_")):
            # MuJoCo reports the force on the child (the foot) from the parent; the leg feels its opposite.
            out["force"][i, k] = -d.sensordata[s[p + "force"] : s[p + "force"] + 3]
            out["torque"][i, k] = -d.sensordata[s[p + "torque"] : s[p + "torque"] + 3]
            site_r = d.site_xmat[self.sites[i]].reshape(3, 3)
            out["fk_pos"][i, k] = rb.T @ (d.site_xpos[self.sites[i]] - pb)
            mujoco.mju_mat2Quat(out["fk_quat"][i, k], (rb.T @ site_r).ravel())
        out["joints"][k] = d.qpos[self.qadr]
        out["joint_vel"][k] = d.qvel[self.dadr]
        out["joint_effort"][k] = d.actuator_force
        out["base_pos"][k] = pb
        out["base_quat"][k] = d.qpos[3:7]
        out["com"][k] = d.subtree_com[self.base]
        out["push"][k, :2] = push
        self._contacts(out, k)

    def _contacts(self, out: dict[str, F64], k: int) -> None:
        m, d = self.m, self.d
        grf = np.zeros((2, 3))
        moment = np.zeros((2, 3))
        wrench = np.zeros(6)
        for j in range(d.ncon):
            c = d.contact[j]
            for i, g in enumerate(self.soles):
                if g in (c.geom1, c.geom2) and (c.geom1 if c.geom2 == g else c.geom2) in self.ground:
                    mujoco.mj_contactForce(m, d, j, wrench)
                    f = c.frame.reshape(3, 3).T @ wrench[:3] * (1.0 if c.geom2 == g else -1.0)
                    grf[i] += f
                    moment[i] += c.pos * f[2]
        weight = m.body_subtreemass[self.base] * 9.806
        jacp = np.zeros((3, m.nv))
        for i in (0, 1):
            touching = grf[i, 2] > CONTACT_MIN_FRACTION * weight
            point = moment[i] / grf[i, 2] if touching else self._sole(i)
            mujoco.mj_jac(m, d, jacp, None, point, self.feet[i])
            out["contact"][k, i] = touching
            out["grf"][i, k] = grf[i]
            out["cop"][i, k] = point
            out["sole"][i, k] = self._sole(i)
            out["point_vel"][i, k] = jacp @ d.qvel
        out["com_vel"][k] = d.subtree_linvel[self.base]
