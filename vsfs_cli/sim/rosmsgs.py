"""A simulation as ROS messages of any rosbags typestore, in log-time order: shared by every ROS log
writer (logfiles.py for MCAP, bags.py for ROS 1 / ROS 2 bags and the other MCAP profiles)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from vsfs_cli.model.signals import Channel
from vsfs_cli.sim.gait import ACC_LSB
from vsfs_cli.sim.lipm import Simulation
from vsfs_cli.sim.tf import edges_message, tf_message

IMU_FRAME_ID = "imu_link"
WORLD_FRAME_ID = "world"
JOINT_FIELDS = ("position", "velocity", "effort")  # of a /joint_states channel (the physics engine's)


def ros_messages(sim: Simulation, store: Any) -> Iterator[tuple[str, str, int, Any]]:
    """(topic, msgtype, log_ns, message object of `store`) for every sample, in log-time order."""
    types = store.types
    header_t, time_t = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    vec_t, quat_t = types["geometry_msgs/msg/Vector3"], types["geometry_msgs/msg/Quaternion"]
    has_seq = "seq" in header_t.__dataclass_fields__  # ROS 1 headers carry a sequence number

    def header(stamp_ns: int, frame_id: str, seq: int) -> Any:
        stamp = time_t(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        if has_seq:
            return header_t(seq=seq, stamp=stamp, frame_id=frame_id)
        return header_t(stamp=stamp, frame_id=frame_id)

    acc_var = max(sim.spec.imu_noise**2, ACC_LSB**2)
    acc_cov = np.diag([acc_var] * 3).ravel()
    no_gyro = np.array([-1.0] + [0.0] * 8)  # ROS convention: covariance[0] = −1, field not provided
    ori_cov = np.diag([1e-6] * 3).ravel()
    gyro_cov = np.diag([max(getattr(sim.spec, "gyro_noise", 0.0), 1e-4) ** 2] * 3).ravel()
    zero = vec_t(x=0.0, y=0.0, z=0.0)

    def imu(ch: Channel, i: int) -> Any:
        f = ch.fields
        has_gyro = "gx" in f  # the physics simulator's IMU has a gyro; the LIPM one does not
        return types["sensor_msgs/msg/Imu"](
            header=header(int(ch.header_ns[i]), ch.frame_id or IMU_FRAME_ID, i),
            orientation=quat_t(x=f["qx"][i], y=f["qy"][i], z=f["qz"][i], w=f["qw"][i]),
            orientation_covariance=ori_cov,
            angular_velocity=vec_t(x=f["gx"][i], y=f["gy"][i], z=f["gz"][i]) if has_gyro else zero,
            angular_velocity_covariance=gyro_cov if has_gyro else no_gyro,
            linear_acceleration=vec_t(x=f["ax"][i], y=f["ay"][i], z=f["az"][i]),
            linear_acceleration_covariance=acc_cov,
        )

    def wrench(ch: Channel, i: int) -> Any:
        f = ch.fields
        return types["geometry_msgs/msg/WrenchStamped"](
            header=header(int(ch.header_ns[i]), ch.frame_id or WORLD_FRAME_ID, i),
            wrench=types["geometry_msgs/msg/Wrench"](
                force=vec_t(x=f["fx"][i], y=f["fy"][i], z=f["fz"][i]),
                torque=vec_t(x=f["tx"][i], y=f["ty"][i], z=f["tz"][i]),
            ),
        )

    def point(ch: Channel, i: int) -> Any:
        f = ch.fields
        return types["geometry_msgs/msg/PointStamped"](
            header=header(int(ch.header_ns[i]), WORLD_FRAME_ID, i),
            point=types["geometry_msgs/msg/Point"](x=f["x"][i], y=f["y"][i], z=0.0),
        )

    def joint_states(ch: Channel, i: int) -> Any:
        # fields "position:<joint>", "velocity:<joint>", "effort:<joint>", joints in insertion order
        names = [k.split(":", 1)[1] for k in ch.fields if k.startswith("position:")]
        values = {kind: np.array([ch.fields[f"{kind}:{n}"][i] for n in names]) for kind in JOINT_FIELDS}
        return types["sensor_msgs/msg/JointState"](
            header=header(int(ch.header_ns[i]), ch.frame_id, i), name=names, **values
        )

    def tf(role: str) -> Callable[[Channel, int], Any]:
        own = getattr(sim, "tf_edges", None)  # a simulation with its own frames (the physics engine's)
        if own is not None:
            return lambda ch, i: edges_message(store, own(role, i), i, header)
        return lambda ch, i: tf_message(sim.spec, sim.channels, store, role, i, header)

    def robot_description(ch: Channel, i: int) -> Any:
        return types["std_msgs/msg/String"](data=sim.robot_description)  # type: ignore[attr-defined]

    build: dict[str, Callable[[Channel, int], Any]] = {"imu": imu, "left": wrench, "right": wrench}
    build["robot_description"] = robot_description  # the physics engine's joints layout: its URDF
    build |= {"zmp": point, "tf": tf("tf"), "tf_static": tf("tf_static"), "joint_states": joint_states}
    roles = list(sim.channels)
    order_role = np.concatenate([np.full(len(sim.channels[r]), k) for k, r in enumerate(roles)])
    order_idx = np.concatenate([np.arange(len(sim.channels[r])) for r in roles])
    order_log = np.concatenate([sim.channels[r].log_ns for r in roles])
    for j in np.lexsort((order_idx, order_role, order_log)):
        role = roles[order_role[j]]
        ch, i = sim.channels[role], int(order_idx[j])
        yield ch.topic, ch.msgtype, int(ch.log_ns[i]), build[role](ch, i)


def simulation_metadata(sim: Simulation) -> dict[str, str]:
    s = sim.spec
    extra: dict[str, str] = getattr(sim, "extra_metadata", {})  # e.g. the physics engine's scenario
    return extra | {
        "generator": extra.get("generator", "vsfs simulate"),
        "seed": str(s.seed),
        "heading_deg": f"{s.heading_deg:g}",
        "imu_bias": ",".join(f"{b:g}" for b in s.imu_bias),
        "slips": " ".join(slip.describe() for slip in s.slips),
    }
