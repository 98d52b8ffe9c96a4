"""The physics bench: a MuJoCo walking biped with Coulomb friction, whose slips come from the contact
physics (low-μ patches, pushes, fast gaits) and are labelled from the contact-point velocity.

    model.py       the biped as MuJoCo XML (links, F/T sensor sites, friction patches)
    ik.py          analytic leg inverse kinematics
    plan.py        the LIPM footstep plan with swing-foot lifts
    controller.py  joint targets from the plan (whole-body CoM placed on the plan's)
    run.py         stepping MuJoCo, re-anchoring at touchdowns, recording sensors and truth
    truth.py       slip labels and events from the contact-point velocity
    channels.py    the robot's log: IMU, F/T, CoP, TF with leg odometry, joint states
    robot.py       the robot TF layout: joint chains, a turned and offset IMU, turned F/T frames
    logs.py        files: the log through vsfs_cli.sim.logfiles' writers, the truth beside it
    scenarios.py   scenarios from TOML
"""

from vsfs_cli.sim.physics.logs import PhysicsSimulation, simulate_physics, write_physics
from vsfs_cli.sim.physics.spec import PatchSpec, PushSpec, Scenario

__all__ = ["PatchSpec", "PhysicsSimulation", "PushSpec", "Scenario", "simulate_physics", "write_physics"]
