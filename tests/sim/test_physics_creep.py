"""Micro-slips on the physics bench: μ just under the gait's friction demand, so that a foot creeps a
few mm at a few cm/s; the fused detector finds the creeps and nothing where no foot moved. One short
case by default; the bench's micro_* scenarios with -m slow."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco")

import vsfs_cli
from vsfs_cli.sim.physics import PatchSpec, PhysicsSimulation, Scenario, simulate_physics, write_physics
from vsfs_cli.sim.physics.scenarios import load_scenarios
from vsfs_cli.sim.physics.truth import slip_labels, speeds

# μ = 0.14 under the second footstep (right) of a three-step walk: the clean walk's traction peaks at
# 0.16 in single support, so the foot skids 3.7 mm as it lands and creeps 4.3 mm (6 cm/s at most) in
# single support, and holds between.
SHORT = Scenario(name="short_creep", steps=3, patches=(PatchSpec(mu=0.14, stance=2),))
SLACK_S = 0.05


def _motion(sim: PhysicsSimulation, min_distance: float) -> list[tuple[str, float, float]]:
    """(leg, start s, end s) of the truth's sliding runs (its 30 ms joining) travelling min_distance."""
    labels, speed = slip_labels(sim.record), speeds(sim.record)
    out = []
    for i, leg in enumerate(("left", "right")):
        m = np.concatenate([[False], labels[i], [False]])
        edges = np.flatnonzero(m[1:] != m[:-1])
        joined: list[list[int]] = []
        for a, b in zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True):
            if joined and a - joined[-1][1] <= 30:
                joined[-1][1] = b
            else:
                joined.append([a, b])
        for a, b in joined:
            if speed[i, a:b][labels[i, a:b]].sum() / 1000 >= min_distance:
                out.append((leg, a / 1000, b / 1000))
    return out


def _detected(sim: PhysicsSimulation, folder: Path) -> list[tuple[str, float, float]]:
    log = write_physics(sim, folder / f"{sim.scenario.name}.mcap")[0]
    t0 = int(sim.stamp_ns[0])
    result = vsfs_cli.analyze(log, detector="fused")
    return [(e.leg, (e.start_ns - t0) / 1e9, (e.end_ns - t0) / 1e9) for e in result.analysis.events]


def _meets(a: tuple[str, float, float], b: tuple[str, float, float]) -> bool:
    return a[0] == b[0] and a[1] - SLACK_S <= b[2] and b[1] - SLACK_S <= a[2]


@pytest.fixture(scope="module")
def short() -> PhysicsSimulation:
    return simulate_physics(SHORT)


def test_the_short_walk_creeps_a_few_mm(short: PhysicsSimulation) -> None:
    assert not short.record.fell
    assert short.events
    assert all(0.002 <= e.distance <= 0.006 for e in short.events)
    assert {e.phase for e in short.events} == {"single", "double"}


def test_every_creep_of_the_short_walk_is_found(short: PhysicsSimulation, tmp_path: Path) -> None:
    creeps, moved = _motion(short, 0.002), _motion(short, 0.0003)
    detected = _detected(short, tmp_path)
    assert all(any(_meets(c, d) for d in detected) for c in creeps)
    assert all(any(_meets(d, m) for m in moved) for d in detected)  # no event where no foot moved


MICRO = [name for name, scn in load_scenarios().items() if "micro" in scn.tags]


@pytest.mark.slow
@pytest.mark.parametrize("name", MICRO)
def test_the_bench_micro_slips_are_found_and_nothing_else(name: str, tmp_path: Path) -> None:
    """Each micro_* scenario: 80 % of its >= 2 mm creeps found, no event where no foot moved, and none
    at all on micro_hold (friction used near μ at touch-down, no foot moving 1 mm)."""
    scn = load_scenarios()[name]
    sim = simulate_physics(scn)
    assert not sim.record.fell
    detected = _detected(sim, tmp_path)
    if not scn.expect_slip:
        assert detected == []
        return
    creeps, moved = _motion(sim, 0.002), _motion(sim, 0.0003)
    assert creeps
    assert all(any(_meets(d, m) for m in moved) for d in detected)
    found = sum(any(_meets(c, d) for d in detected) for c in creeps)
    assert found >= 0.8 * len(creeps)
