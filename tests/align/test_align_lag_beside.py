"""to_grid estimates the TF's lag (align/lag.py: arrays only) on a second thread beside the wrenches'
turn into the world and the sensors' heights (the TfTree's, on the caller's), then takes it out (the
kinematics made again from copies of the wrenches as measured): the Signals must be the ones the
stages give one after the other, before the wrenches are turned, the lag found and taken out."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

import numpy as np
import pytest

import vsfs_cli.align.grid as grid
import vsfs_cli.align.lag as lag
from vsfs_cli.align.grid import to_grid
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate

SPEC = GaitSpec(steps=16, imu_rate=500.0, ft_rate=500.0, seed=4, publish_zmp=False, publish_tf=True,
                tf_base=True, ft_height=0.1, wrench_frame="foot")  # fmt: skip
LAG_NS = 8_000_000  # the TF's stamps this far behind the IMU's


class _InPlace:
    """An executor that runs what it is given at once, on the caller's thread."""

    def __init__(self, max_workers: int) -> None:
        self.calls = 0

    def __enter__(self) -> _InPlace:
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future[Any]:
        self.calls += 1
        done: Future[Any] = Future()
        done.set_result(fn(*args))
        return done


def _signals() -> Any:
    raw = simulate(SPEC).raw_log()
    assert raw.transforms is not None
    late = raw.transforms.stamp_ns + np.where(raw.transforms.static, 0, LAG_NS)
    raw = dataclasses.replace(raw, transforms=dataclasses.replace(raw.transforms, stamp_ns=late))
    return to_grid(raw, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height, kinematics=True)


@pytest.mark.parametrize("long_grid", [False, True], ids=["in-place executor", "past LAG_BESIDE_ROWS"])
def test_the_lag_beside_the_wrenches_gives_the_serial_signals(
    monkeypatch: pytest.MonkeyPatch, long_grid: bool
) -> None:
    # the LIPM walk gives one chunk of single support long enough, fewer than lag.py asks of a robot's
    # log: enough here, so that the lag is taken out of the kinematics (the second pass, after world_feet)
    monkeypatch.setattr(lag, "MIN_CHUNKS", 1)
    beside = _signals()
    pools: list[_InPlace] = []

    def in_place(max_workers: int) -> _InPlace:
        pools.append(_InPlace(max_workers))
        return pools[-1]

    monkeypatch.setattr(grid, "ThreadPoolExecutor", in_place)
    if long_grid:  # a grid longer than LAG_BESIDE_ROWS: the lag here, before the wrenches are turned
        monkeypatch.setattr(grid, "LAG_BESIDE_ROWS", 0)
    serial = _signals()
    assert [p.calls for p in pools] == [0 if long_grid else 1]
    assert beside.tf_lag is not None
    assert beside.tf_lag["applied"]
    for field in dataclasses.fields(serial):
        got, want = getattr(beside, field.name), getattr(serial, field.name)
        if isinstance(want, np.ndarray):
            np.testing.assert_array_equal(got, want, err_msg=field.name)
        else:
            assert got == want, field.name
