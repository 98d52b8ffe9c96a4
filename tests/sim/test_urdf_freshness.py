"""Results never mix: an edited URDF file makes the outputs of a joints-layout log stale, so a batch
recomputes them with the new URDF (and `vsfs view` would not reuse them)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

pytest.importorskip("mujoco")

from vsfs_cli.batch.execute import execute
from vsfs_cli.config.options import Options
from vsfs_cli.engine.record import fresh_outputs, up_to_date
from vsfs_cli.sim.physics import PhysicsSimulation, write_physics

VELOCITY = ["vel_left_x", "vel_left_y", "vel_right_x", "vel_right_y"]


def test_an_edited_urdf_recomputes_the_outputs(
    layout_sims: dict[str, PhysicsSimulation], tmp_path: Path
) -> None:
    log = write_physics(layout_sims["joints"], tmp_path / "logs" / "walk.mcap")[0]
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(log.with_suffix(".urdf").read_text())
    out = tmp_path / "out"
    options = Options(urdf=urdf, formats=("csv",), detector="fused")

    def batch() -> int:
        result = execute([log], out, options, show_progress=False, jobs=1)
        assert result.exit_code == 0
        return result.skipped

    assert batch() == 0
    slip = out / "walk.slip.csv"
    first = pd.read_csv(slip)
    assert batch() == 1  # same log, same URDF: fresh
    # the same path, a shank 2 cm longer: the feet move otherwise, the results must too
    text = urdf.read_text()
    assert text.count('xyz="0.0 0.0 -0.35"') >= 2
    urdf.write_text(text.replace('xyz="0.0 0.0 -0.35"', 'xyz="0.0 0.0 -0.37"'))
    view_options = Options(urdf=urdf, out_dir=out, formats=("csv",), detector="fused")
    assert up_to_date(log, view_options).facts is None  # stale for batch and check
    assert fresh_outputs(log, view_options) is None  # and for vsfs view
    assert batch() == 0  # recomputed
    second = pd.read_csv(slip)
    assert len(second) == len(first)
    moved = (second[VELOCITY] - first[VELOCITY]).abs().max().max()
    assert moved > 1e-4  # m/s: the contact points' velocities come from the new URDF
    assert batch() == 1
