"""How long align keeps a log's samples: to_grid leaves its caller's RawLog as it was, and frees the
samples and the TF table as it goes when the caller hands the log over (engine.compute.compute_raw does)."""

from __future__ import annotations

import gc
import weakref
from pathlib import Path

import numpy as np
import pytest

import vsfs_cli.align.grid as grid
from vsfs_cli.align.grid import to_grid
from vsfs_cli.config.loading import load_config
from vsfs_cli.engine import compute as engine
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.model.signals import RawLog
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate

SPEC = GaitSpec(steps=2, imu_rate=500.0, ft_rate=500.0, seed=4, publish_zmp=False, publish_tf=True,
                ft_height=0.1, wrench_frame="foot")  # fmt: skip


def _fingerprint(raw: RawLog) -> dict[str, object]:
    assert raw.transforms is not None
    out: dict[str, object] = {"tf": (raw.transforms.translation.copy(), raw.transforms.rotation.copy())}
    for role, ch in raw.channels.items():
        out[role] = (ch.header_ns.copy(), ch.log_ns.copy(), {k: v.copy() for k, v in ch.fields.items()})
    return out


def test_the_callers_rawlog_is_left_as_it_was() -> None:
    raw = simulate(SPEC).raw_log()
    before = _fingerprint(raw)
    first = to_grid(raw, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height, kinematics=True)
    after = _fingerprint(raw)
    assert before.keys() == after.keys()
    for key in before:  # every channel with its fields and stamps, and the TF table, unchanged
        np.testing.assert_equal(after[key], before[key])
    again = to_grid(raw, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height, kinematics=True)
    np.testing.assert_array_equal(again.left_force, first.left_force)  # turned into the world once only
    np.testing.assert_array_equal(again.zmp, first.zmp)


def test_a_handed_over_log_is_freed_before_alignment_ends(monkeypatch: pytest.MonkeyPatch) -> None:
    """While to_grid still works (at world_feet, after the tree is built), neither the RawLog handed
    to the engine, nor a channel of it, nor its TF table is alive any more."""
    refs: dict[str, weakref.ref[object]] = {}

    def made() -> RawLog:  # the log, referenced only by the call it is passed to (as compute() does)
        raw = simulate(SPEC).raw_log()
        refs.update(rawlog=weakref.ref(raw), channel=weakref.ref(raw.channels["imu"]),
                    table=weakref.ref(raw.transforms))  # fmt: skip
        return raw

    alive: dict[str, bool] = {}
    world_feet = grid.world_feet

    def spy(*args: object, **kwargs: object) -> object:
        gc.collect()
        alive.update({k: r() is not None for k, r in refs.items()})
        return world_feet(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(grid, "world_feet", spy)
    computed = engine.compute_raw(made(), load_config(None), Path("walk.mcap"), "walk", "0" * 64)
    assert alive == {"rawlog": False, "channel": False, "table": False}
    assert len(computed.signals) > 0


def test_the_tf_table_is_freed_before_the_channels_are_cleaned(monkeypatch: pytest.MonkeyPatch) -> None:
    """The tree is built first and keeps only its edges' poses (views) and each clock's stamps (a copy):
    by the first channel's cleaning (which copies its samples beside the raw ones: align's first peak on
    the hour) the TF table's other columns are gone."""
    refs: dict[str, weakref.ref[object]] = {}

    def made() -> RawLog:
        raw = simulate(SPEC).raw_log()
        assert raw.transforms is not None
        refs.update(table=weakref.ref(raw.transforms), stamps=weakref.ref(raw.transforms.stamp_ns),
                    parents=weakref.ref(raw.transforms.parent))  # fmt: skip
        return raw

    alive: list[dict[str, bool]] = []
    clean = grid._clean

    def spy(*args: object, **kwargs: object) -> object:
        gc.collect()
        alive.append({k: r() is not None for k, r in refs.items()})
        return clean(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(grid, "_clean", spy)
    engine.compute_raw(made(), load_config(None), Path("walk.mcap"), "walk", "0" * 64)
    assert alive[0] == {"table": False, "stamps": False, "parents": False}
