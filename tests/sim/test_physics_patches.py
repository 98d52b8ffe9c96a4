"""sim/physics/run.py's _patches: where a scenario's `stance = N` puts its low-mu patch (0: the left
foot's start, -1: the right foot's, k >= 1: the k-th step's landing), from the plan alone."""

from __future__ import annotations

import dataclasses

import numpy as np

from vsfs_cli.sim.physics import PatchSpec
from vsfs_cli.sim.physics.plan import reference
from vsfs_cli.sim.physics.run import _patches, gait_of
from vsfs_cli.sim.physics.scenarios import load_scenarios


def test_a_stance_is_its_planned_foothold() -> None:
    stances = [PatchSpec(0.05, stance=k) for k in (0, -1, 1, 2)]
    scn = dataclasses.replace(
        load_scenarios()["patch_one"], patches=(*stances, PatchSpec(0.05, x=1.5, y=-0.25))
    )
    ref = reference(gait_of(scn, 0.8), scn.lift)
    first_landing = min((b, i) for i in (0, 1) for _, b in ref.swings[i])
    second_landing = sorted((b, i) for i in (0, 1) for _, b in ref.swings[i])[1]
    want = [ref.feet[0, 0, :2], ref.feet[1, 0, :2],
            *(ref.feet[i, b, :2] for b, i in (first_landing, second_landing)), (1.5, -0.25)]  # fmt: skip
    got = [(p.x, p.y) for p in _patches(scn, ref)]
    np.testing.assert_array_equal(got, want)
    assert not np.allclose(want[0], want[1])  # the two starting feet are apart: the order is seen
