"""The biped as MuJoCo XML: a torso on a free joint and two 6-DOF legs with real link masses.

Frames (what the log's TF names): `base_link` is the torso body at hip height (the IMU sits at its
origin, axes aligned); `l_foot` / `r_foot` are the ankle F/T sensor sites on the foot bodies, FT_HEIGHT
above the sole, so the foot's own mass lies below the sensor as on a real robot. The sole centre is
straight below the sensor site.

Only the feet collide: with the floor, the friction patches and each other. MuJoCo mixes the friction of two
geoms by taking the larger, so the feet carry none of their own: each ground geom's μ is the contact's.
"""

from __future__ import annotations

from dataclasses import dataclass

THIGH = 0.35  # m, hip pitch axis to knee
SHANK = 0.35  # m, knee to ankle
ANKLE_HEIGHT = 0.07  # m, ankle axes above the sole
FT_HEIGHT = 0.04  # m, F/T sensor origin above the sole
HIP_WIDTH = 0.09  # m, hip joints at ±HIP_WIDTH from the torso's centre line
FOOT = (0.22, 0.12, 0.03)  # m, sole length, width, thickness
JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
# Link masses of the 60 kg reference robot; a robot of another mass scales every link alike.
REFERENCE_MASS = 60.0
_LINK_MASS = {"torso": 38.0, "hip_yaw": 0.8, "hip_roll": 0.8, "thigh": 4.5, "shank": 3.0,
              "ankle": 0.4, "foot": 1.5}  # fmt: skip
PREFIX = {"left": "l_", "right": "r_"}
GROUND_FRICTION = (0.005, 0.0001)  # torsional, rolling (unused with condim 3)


@dataclass(frozen=True)
class Patch:
    """A low-friction patch: a 1 mm sheet on the floor, centre (x, y) world, size (length, width), yaw."""

    x: float
    y: float
    length: float
    width: float
    mu: float
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class ModelSpec:
    mass: float = REFERENCE_MASS  # kg, whole robot
    mu: float = 0.8  # floor friction
    patches: tuple[Patch, ...] = ()
    kp: float = 15000.0  # N·m/rad per 60 kg, position servos (scaled with the mass)
    kv: float = 150.0  # N·m·s/rad per 60 kg, servo damping
    joint_damping: float = 1.0  # N·m·s/rad, passive (moderate: it lets a stuck foot creep)
    contact_timeconst: float = 0.004  # s, solref of the foot contacts (>= 2 timesteps)


def _leg(side: str, scale: float) -> str:
    p = PREFIX[side]
    y = HIP_WIDTH if side == "left" else -HIP_WIDTH
    m = {k: v * scale for k, v in _LINK_MASS.items()}
    sole = ANKLE_HEIGHT - FOOT[2] / 2
    half = [size / 2 for size in FOOT]
    return f"""
    <body name="{p}hip_yaw_link" pos="0 {y} 0">
      <joint name="{p}hip_yaw" axis="0 0 1"/>
      <geom type="sphere" size="0.04" mass="{m["hip_yaw"]}"/>
      <body name="{p}hip_roll_link">
        <joint name="{p}hip_roll" axis="1 0 0"/>
        <geom type="sphere" size="0.04" mass="{m["hip_roll"]}"/>
        <body name="{p}thigh">
          <joint name="{p}hip_pitch" axis="0 1 0"/>
          <geom type="capsule" fromto="0 0 -0.03 0 0 -{THIGH - 0.03}" size="0.05" mass="{m["thigh"]}"/>
          <body name="{p}shank" pos="0 0 -{THIGH}">
            <joint name="{p}knee" axis="0 1 0"/>
            <geom type="capsule" fromto="0 0 -0.03 0 0 -{SHANK - 0.03}" size="0.04" mass="{m["shank"]}"/>
            <body name="{p}ankle_link" pos="0 0 -{SHANK}">
              <joint name="{p}ankle_pitch" axis="0 1 0"/>
              <geom type="sphere" size="0.03" mass="{m["ankle"]}"/>
              <body name="{p}foot_link">
                <joint name="{p}ankle_roll" axis="1 0 0"/>
                <site name="{p}foot" pos="0 0 -{ANKLE_HEIGHT - FT_HEIGHT}"/>
                <geom name="{p}sole" type="box" pos="0 0 -{sole}" size="{half[0]} {half[1]} {half[2]}"
                      mass="{m["foot"]}" contype="1" conaffinity="1" condim="3" friction="0 0 0"
                      rgba="0.3 0.3 0.8 1"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>"""


def _patch(i: int, patch: Patch, timeconst: float) -> str:
    import math

    half = math.radians(patch.yaw_deg) / 2
    return (
        f'<geom name="patch{i}" type="box" pos="{patch.x} {patch.y} 0.0005" '
        f'size="{patch.length / 2} {patch.width / 2} 0.0005" quat="{math.cos(half)} 0 0 {math.sin(half)}" '
        f'friction="{patch.mu} {GROUND_FRICTION[0]} {GROUND_FRICTION[1]}" solref="{timeconst} 1" '
        f'contype="1" conaffinity="1" rgba="0.6 0.8 1 1"/>'
    )


def build_xml(spec: ModelSpec, base_height: float) -> str:
    """The model; the torso starts with its origin `base_height` above the floor."""
    scale = spec.mass / REFERENCE_MASS
    kp, kv = spec.kp * scale, spec.kv * scale
    actuators = "\n".join(
        f'    <position name="{PREFIX[s]}{j}" joint="{PREFIX[s]}{j}" kp="{kp}" kv="{kv}"/>'
        for s in ("left", "right")
        for j in JOINTS
    )
    sensors = "\n".join(
        f'    <force name="{PREFIX[s]}force" site="{PREFIX[s]}foot"/>\n'
        f'    <torque name="{PREFIX[s]}torque" site="{PREFIX[s]}foot"/>'
        for s in ("left", "right")
    )
    patches = "\n    ".join(_patch(i, p, spec.contact_timeconst) for i, p in enumerate(spec.patches))
    tc = spec.contact_timeconst
    m = _LINK_MASS["torso"] * scale
    return f"""<mujoco model="vsfs_biped">
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.806"/>
  <default>
    <joint damping="{spec.joint_damping}" armature="0.01"/>
    <geom contype="0" conaffinity="0" solref="{tc} 1"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" contype="1" conaffinity="1"
          friction="{spec.mu} {GROUND_FRICTION[0]} {GROUND_FRICTION[1]}"/>
    {patches}
    <body name="base_link" pos="0 0 {base_height}">
      <freejoint name="base"/>
      <site name="imu"/>
      <geom type="box" pos="0 0 0.22" size="0.1 0.14 0.2" mass="{m}" rgba="0.7 0.7 0.7 1"/>
      {_leg("left", scale)}
      {_leg("right", scale)}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
{sensors}
  </sensor>
</mujoco>
"""
