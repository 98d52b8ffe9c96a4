"""A ROS 1 bag with /joint_states and /robot_description: the URDF is fetched in the fast walk (the
chunks holding it), never by opening rosbags' reader, which loads every chunk's index first."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("mujoco")

from vsfs_cli.model.params import ChannelParams
from vsfs_cli.readers.rosbag1_reader import Rosbag1Log
from vsfs_cli.sim.physics import PhysicsSimulation, write_physics


def test_the_urdf_of_a_bag_comes_by_the_index(
    layout_sims: dict[str, PhysicsSimulation], tmp_path: Path
) -> None:
    sim = layout_sims["joints"]
    bag = write_physics(sim, tmp_path / "walk.bag")[0]
    texts = []
    for fast in (True, False):
        log = Rosbag1Log(bag, ChannelParams(), fast=fast)
        try:
            texts.append(log.read({"robot_description": "/robot_description"}).robot_description)
            if fast:
                assert log._full is None  # rosbags' reader was never opened
        finally:
            log.close()
    assert texts[0] == texts[1] == sim.robot_description
