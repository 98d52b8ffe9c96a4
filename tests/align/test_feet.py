"""ZMP computed from the foot wrenches and TF, against the simulator's truth (issue 3)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from vsfs_cli import readers
from vsfs_cli.align.grid import to_grid
from vsfs_cli.errors import InputError
from vsfs_cli.model.params import ChannelParams
from vsfs_cli.sim.gait import GaitSpec
from vsfs_cli.sim.lipm import simulate
from vsfs_cli.sim.logfiles import write_simulation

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


def _tf_cut(raw, end_ns):
    """The raw log with every dynamic TF sample after end_ns dropped (a TF publisher that died)."""
    tf = raw.transforms
    keep = tf.static | (tf.stamp_ns <= end_ns)
    cut = replace(tf, stamp_ns=tf.stamp_ns[keep], log_ns=tf.log_ns[keep], translation=tf.translation[keep],
                  rotation=tf.rotation[keep], static=tf.static[keep],
                  parent=tf.parent[keep], child=tf.child[keep])  # fmt: skip
    return replace(raw, transforms=cut)


def test_tf_running_out_before_the_log_is_warned() -> None:
    sim = simulate(SPEC)
    raw = sim.raw_log()
    full = to_grid(raw, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height)
    assert not [w for w in full.warnings if w.startswith("TF ")]  # TF covers the run: no warning
    end = int(full.stamp_ns[-1]) - 500_000_000  # TF stops half a second before the other channels
    cut = _tf_cut(raw, end)
    sig = to_grid(cut, channels=ChannelParams(), ft_sensor_height=SPEC.ft_height)
    held = [w for w in sig.warnings if w.startswith("TF ")]
    assert len(held) == 2, sig.warnings  # world -> l_sole and world -> r_sole; /tf_static is constant
    last = int(cut.transforms.stamp_ns[~cut.transforms.static].max())
    rows = int((sig.stamp_ns > last).sum())
    late = (int(sig.stamp_ns[-1]) - last) / 1e9
    assert held[0] == (
        f"TF world -> l_sole ends {late:.3f} s before the log ends: its last pose is held for {rows} rows: "
        "foot positions and wrench rotations there are stale; log TF for the whole run, or trim the log"
    )
    assert held[1].startswith("TF world -> r_sole ends")
