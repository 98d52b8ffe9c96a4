"""ZMP computed from the foot wrenches and TF, against the simulator's truth (issue 3)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.align import to_grid
from vsfs_cli.errors import InputError
from vsfs_cli.params import ChannelParams
from vsfs_cli.simlogs import write_simulation
from vsfs_cli.simulate import GaitSpec, simulate

SPEC = GaitSpec(steps=1, stand_start=0.6, stand_end=0.4, imu_rate=250.0, ft_rate=250.0, zmp_rate=125.0,
                seed=3, heading_deg=30.0, origin=(1.0, -2.0), publish_zmp=False, publish_tf=True,
                ft_height=0.1, wrench_frame="foot", force_noise=0.0, fz_noise=0.0)  # fmt: skip


def _truth_at(sim, stamps, values):
    return np.stack([np.interp(stamps, sim.truth.stamp_ns, values[:, i]) for i in range(values.shape[1])], -1)


def test_zmp_from_tf_matches_truth_and_forces_are_world() -> None:
    sim = simulate(SPEC)
    assert "zmp" not in sim.channels
    assert np.abs(sim.channels["left"].fields["ty"]).max() > 0  # torques consistent with the CoP
    sig = to_grid(sim.raw_log(), channels=ChannelParams(), ft_sensor_height=SPEC.ft_height)
    zmp = _truth_at(sim, sig.stamp_ns, sim.truth.zmp)
    assert np.abs(sig.zmp - zmp).max() < 2e-3  # a foot under CONTACT_MIN_N at lift-off: < 1.6 mm
    applied = _truth_at(sim, sig.stamp_ns, sim.truth.applied_left)
    assert np.abs(sig.left_force[:, :2] - applied).max() < 0.5  # rotated back from the foot frame


def test_zmp_from_tf_through_a_bag(tmp_path) -> None:
    sim = simulate(SPEC)
    path = write_simulation(sim, tmp_path / "tf_only.bag")[0]
    raw = readers.read_log(path, ChannelParams())
    assert raw.transforms is not None
    assert "zmp" not in raw.channels
    assert raw.channels["left"].frame_id == "l_ft"
    sig = to_grid(raw, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height)
    assert np.abs(sig.zmp - _truth_at(sim, sig.stamp_ns, sim.truth.zmp)).max() < 2e-3
    roles = {t.topic: t.role for t in readers.inventory(path, ChannelParams())}
    assert roles["/tf"] == "tf"
    assert roles["/tf_static"] == "tf_static"


def test_without_zmp_or_feet_the_error_says_what_to_log(tmp_path) -> None:
    sim = simulate(replace(SPEC, publish_tf=False, wrench_frame="world", ft_height=0.0))
    path = write_simulation(sim, tmp_path / "nofeet.mcap")[0]
    with pytest.raises(InputError, match=r"no ZMP.*compute it from the foot wrenches: log /tf"):
        readers.read_log(path, ChannelParams())


def test_wrong_foot_frame_names_the_frames() -> None:
    sim = simulate(SPEC)
    with pytest.raises(InputError, match=r"frame 'l_foot' is not in the log's TF \(frames: .*l_ft"):
        to_grid(sim.raw_log(), channels=ChannelParams(left_frame="l_foot"))
