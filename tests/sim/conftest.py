"""Physics logs shared by the tests of this folder: one MuJoCo run, published in either TF layout."""

from __future__ import annotations

from pathlib import Path

import pytest

from vsfs_cli.sim.physics import PatchSpec, PhysicsSimulation, Scenario

# The right foot on ice (mu 0.03) through the first single support; no /zmp, so the analysis builds
# the CoP from TF and the wrenches. No gyro noise: the robot layout's IMU sits 17 cm from the base's
# origin, and the analysis carries its readings there with the gyro (the lever arm), so gyro noise
# would be one more difference between the layouts' inputs, where the test wants their layouts only.
LAYOUT_SCENARIO = Scenario(name="layouts", steps=2, patches=(PatchSpec(mu=0.03, stance=-1),), seed=4,
                           publish_zmp=False, gyro_noise=0.0)  # fmt: skip
TF_RATE = 500.0


@pytest.fixture(scope="session")
def layout_sims() -> dict[str, PhysicsSimulation]:
    """ "simple", "robot" (11 transforms a /tf message), "robot30" and "joints" (/joint_states and
    /robot_description instead of the joints' TF): one recording, four layouts."""
    pytest.importorskip("mujoco")
    from vsfs_cli.sim.physics import simulate_physics
    from vsfs_cli.sim.physics.logs import with_layout

    simple = simulate_physics(LAYOUT_SCENARIO, "simple", tf_rate=TF_RATE)
    return {
        "simple": simple,
        "robot": with_layout(simple, "robot", 11),
        "robot30": with_layout(simple, "robot", 30),
        "joints": with_layout(simple, "joints"),
    }


@pytest.fixture(scope="session")
def layout_logs(
    layout_sims: dict[str, PhysicsSimulation], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """The simple and the robot (11) layouts as MCAP files (each in its folder, with its vsfs.toml)."""
    from vsfs_cli.sim.physics import write_physics

    root = tmp_path_factory.mktemp("layouts")
    return {
        name: write_physics(layout_sims[name], root / name / "walk.mcap")[0] for name in ("simple", "robot")
    }
