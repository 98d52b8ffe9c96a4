"""A made-up robot-state message read through field paths alone gives the standard-type answer (issue 3).

One `my_robot_msgs/msg/State` per sample carries the IMU (a sub-message), both feet (`feet[]` of
wrench + pose) and a header stamp. Written as MCAP (ROS 2, ros2msg schema) and as a ROS 1 bag, mapped
by a `vsfs.toml` of field paths only; the same samples as standard types (Imu, WrenchStamped,
PoseStamped) are the reference. No ZMP channel: it is computed from the foot wrenches and the poses.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from typer.testing import CliRunner

from vsfs_cli.cli.app import app
from vsfs_cli.sim.clocks import truth_at as _at
from vsfs_cli.sim.gait import GaitSpec, InjectedSlip
from vsfs_cli.sim.lipm import simulate

SPEC = GaitSpec(steps=1, stand_start=0.6, stand_end=0.4, imu_rate=500.0, ft_rate=500.0, seed=4,
                publish_zmp=False, slips=(InjectedSlip("right", 0.75, 0.2, 40.0),))  # fmt: skip
STATE = "my_robot_msgs/msg/State"
CUSTOM = {
    "my_robot_msgs/msg/ImuState": "geometry_msgs/Vector3 linear_acceleration\ngeometry_msgs/Quaternion orientation\n",
    "my_robot_msgs/msg/FootState": "geometry_msgs/Wrench wrench\ngeometry_msgs/Pose pose\n",
    STATE: "std_msgs/Header header\nmy_robot_msgs/ImuState imu\nmy_robot_msgs/FootState[] feet\n",
}
ROBOT = f"[robot]\nmass = {SPEC.mass}\ncom_height = {SPEC.com_height}\n"
PATHS = (
    ROBOT
    + """[channels]
imu = { topic = "/robot/state", acceleration = "imu.linear_acceleration", orientation = "imu.orientation", stamp = "header.stamp" }
left = { topic = "/robot/state", force = "feet[0].wrench.force", torque = "feet[0].wrench.torque", stamp = "header.stamp" }
right = { topic = "/robot/state", force = "feet[1].wrench.force", torque = "feet[1].wrench.torque", stamp = "header.stamp" }
left_pose = { topic = "/robot/state", position = "feet[0].pose.position", stamp = "header.stamp" }
right_pose = { topic = "/robot/state", position = "feet[1].pose.position", stamp = "header.stamp" }
"""
)


def _store(which: Stores) -> Any:
    store = get_typestore(which)
    for name, text in CUSTOM.items():
        store.register(get_types_from_msg(text, name))
    return store


def _samples() -> dict[str, Any]:
    """The simulation's IMU and wrench samples on the IMU's stamps, the feet's sole centres there."""
    sim = simulate(SPEC)
    imu, left, right = (sim.channels[r] for r in ("imu", "left", "right"))
    n = min(len(imu), len(left), len(right))
    header = imu.header_ns[:n]
    feet = {leg: _at(sim.truth, header, sim.truth.foot(leg)) for leg in ("left", "right")}
    return {"header": header, "log": imu.log_ns[:n], "imu": {k: v[:n] for k, v in imu.fields.items()},
            "left": {k: v[:n] for k, v in left.fields.items()},
            "right": {k: v[:n] for k, v in right.fields.items()}, "feet": feet}  # fmt: skip


class _Build:
    """Messages of one store for sample i."""

    def __init__(self, store: Any, s: dict[str, Any]) -> None:
        self.t, self.s = store.types, s
        self.seq = "seq" in self.t["std_msgs/msg/Header"].__dataclass_fields__

    def header(self, i: int) -> Any:
        ns = int(self.s["header"][i])
        stamp = self.t["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        extra = {"seq": i} if self.seq else {}
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id="world", **extra)

    def vec(self, f: dict[str, Any], keys: str, i: int) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](*(float(f[k][i]) for k in keys.split()))

    def quat(self, i: int) -> Any:
        f = self.s["imu"]
        return self.t["geometry_msgs/msg/Quaternion"](**{k: float(f[f"q{k}"][i]) for k in "xyzw"})

    def wrench(self, leg: str, i: int) -> Any:
        f = self.s[leg]
        return self.t["geometry_msgs/msg/Wrench"](
            force=self.vec(f, "fx fy fz", i), torque=self.vec(f, "tx ty tz", i)
        )

    def pose(self, leg: str, i: int) -> Any:
        x, y = (float(v) for v in self.s["feet"][leg][i])
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )

    def state(self, i: int) -> Any:
        imu = self.t["my_robot_msgs/msg/ImuState"](self.vec(self.s["imu"], "ax ay az", i), self.quat(i))
        feet = [
            self.t["my_robot_msgs/msg/FootState"](self.wrench(leg, i), self.pose(leg, i))
            for leg in ("left", "right")
        ]
        return self.t[STATE](header=self.header(i), imu=imu, feet=feet)

    def standard(self, i: int) -> dict[str, tuple[str, Any]]:
        T, h = self.t, self.header(i)
        cov = np.zeros(9)
        still = T["geometry_msgs/msg/Vector3"](0.0, 0.0, 0.0)
        imu = T["sensor_msgs/msg/Imu"](
            h, self.quat(i), cov, still, cov, self.vec(self.s["imu"], "ax ay az", i), cov
        )
        out = {"/imu/data": ("sensor_msgs/msg/Imu", imu)}
        for leg in ("left", "right"):
            out[f"/{leg}_foot/wrench"] = (
                "geometry_msgs/msg/WrenchStamped",
                T["geometry_msgs/msg/WrenchStamped"](h, self.wrench(leg, i)),
            )
            out[f"/{leg}_foot/pose"] = (
                "geometry_msgs/msg/PoseStamped",
                T["geometry_msgs/msg/PoseStamped"](h, self.pose(leg, i)),
            )
        return out


def _write_mcap(path: Path, store: Any, s: dict[str, Any], standard: bool) -> None:
    build = _Build(store, s)
    with path.open("wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="vsfs-tests")
        ids: dict[str, int] = {}
        for i in range(len(s["header"])):
            msgs = build.standard(i) if standard else {"/robot/state": (STATE, build.state(i))}
            for topic, (msgtype, msg) in msgs.items():
                if topic not in ids:
                    text = store.generate_msgdef(msgtype, ros_version=2)[0]
                    ids[topic] = w.register_channel(
                        topic, "cdr", w.register_schema(msgtype, "ros2msg", text.encode())
                    )
                t = int(s["log"][i])
                w.add_message(
                    ids[topic], log_time=t, publish_time=t, data=bytes(store.serialize_cdr(msg, msgtype))
                )
        w.finish()


def _write_bag(path: Path, store: Any, s: dict[str, Any]) -> None:
    from rosbags.rosbag1 import Writer as BagWriter

    build = _Build(store, s)
    with BagWriter(path) as w:
        conn = w.add_connection("/robot/state", STATE, typestore=store)
        for i in range(len(s["header"])):
            w.write(conn, int(s["log"][i]), bytes(store.serialize_ros1(build.state(i), STATE)))


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("custom")
    s = _samples()
    ros2 = _store(Stores.ROS2_HUMBLE)
    out = {}
    for name, toml in (("standard", ROBOT), ("custom_mcap", PATHS), ("custom_bag", PATHS)):
        (tmp / name).mkdir()
        (tmp / name / "vsfs.toml").write_text(toml, encoding="utf-8")
    out["standard"] = tmp / "standard" / "walk.mcap"
    _write_mcap(out["standard"], ros2, s, standard=True)
    out["custom_mcap"] = tmp / "custom_mcap" / "walk.mcap"
    _write_mcap(out["custom_mcap"], ros2, s, standard=False)
    out["custom_bag"] = tmp / "custom_bag" / "walk.bag"
    _write_bag(out["custom_bag"], _store(Stores.ROS1_NOETIC), s)
    return out


def _analyze(path: Path) -> pd.DataFrame:
    out = path.parent / "out"
    result = CliRunner().invoke(app, ["analyze", str(path), "--out", str(out), "--format", "csv"])
    assert result.exit_code == 0, result.output
    return pd.read_csv(out / f"{path.stem}.slip.csv")


@pytest.mark.parametrize("which", ["custom_mcap", "custom_bag"])
def test_custom_state_type_gives_the_standard_slip_csv(logs, which) -> None:
    ref, got = _analyze(logs["standard"]), _analyze(logs[which])
    assert list(got.columns) == list(ref.columns)
    assert len(got) == len(ref) > 1000
    np.testing.assert_array_equal(got["stamp_ns"], ref["stamp_ns"])
    slip = [c for c in ref.columns if c.startswith(("slip_", "est_", "meas_"))]
    assert np.abs(got[slip].to_numpy() - ref[slip].to_numpy()).max() <= 1e-6
    # every column, the ZMP from the poses too (NaN where both are: no kinematics in either)
    np.testing.assert_allclose(got.to_numpy(), ref.to_numpy(), rtol=0, atol=1e-6, equal_nan=True)
    assert ref["slip_right"].sum() > 0  # the injected slip is found


def test_a_custom_channel_without_stamp_path_says_it_uses_log_time(logs, tmp_path) -> None:
    toml = tmp_path / "vsfs.toml"
    toml.write_text(
        PATHS.replace(', torque = "feet[1].wrench.torque", stamp = "header.stamp"', ""), encoding="utf-8"
    )
    out = tmp_path / "out"
    args = ["analyze", str(logs["custom_mcap"]), "--config", str(toml), "--out", str(out), "--format", "csv"]
    result = CliRunner().invoke(app, [*args, "--json"])
    assert result.exit_code == 0, result.output
    assert (
        "topic '/robot/state' (right): no stamp path, so the log time is used; if the message has a stamp, "
        'add stamp = "header.stamp" (its path) to [channels] right'
    ) in result.output


def test_info_shows_the_roles_of_the_custom_topic(logs) -> None:
    result = CliRunner().invoke(app, ["info", str(logs["custom_mcap"])])
    assert result.exit_code == 0, result.output
    assert "/robot/state" in result.output
    assert STATE in result.output
