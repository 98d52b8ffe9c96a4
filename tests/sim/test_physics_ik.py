"""The leg IK against MuJoCo's forward kinematics of the model."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from vsfs_cli.sim.physics.ik import leg_ik  # noqa: E402
from vsfs_cli.sim.physics.model import JOINTS, ModelSpec, build_xml  # noqa: E402


@pytest.mark.parametrize("side", ["l_", "r_"])
def test_ik_puts_the_ankle_where_asked_with_the_foot_flat(side: str) -> None:
    model = mujoco.MjModel.from_xml_string(build_xml(ModelSpec(), 1.0))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(1)
    for _ in range(20):
        target = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.08, 0.08), rng.uniform(-0.68, -0.45)])
        yaw = rng.uniform(-0.3, 0.3)
        data.qpos[:] = 0.0
        data.qpos[2], data.qpos[3] = 1.0, 1.0
        for j, name in enumerate(JOINTS):
            data.qpos[model.jnt_qposadr[model.joint(side + name).id]] = leg_ik(target, yaw)[j]
        mujoco.mj_kinematics(model, data)
        hip = data.xpos[model.body(side + "hip_yaw_link").id]
        foot = model.body(side + "foot_link").id
        rot = data.xmat[foot].reshape(3, 3)
        np.testing.assert_allclose(data.xpos[foot] - hip, target, atol=1e-9)
        np.testing.assert_allclose(rot[:, 2], [0, 0, 1], atol=1e-9)  # sole parallel to the ground
        assert np.arctan2(rot[1, 0], rot[0, 0]) == pytest.approx(yaw, abs=1e-9)
