"""The F/T sensors' height above the soles as the log's TF gives it, for the check against `[robot]
ft_sensor_height` (engine/agreement.py): each foot's centre of pressure, hence the paper's ZMP and the
fused detector's contact point, is placed from that height (feet.py), and a wrong one moves it by the
error times f_x / f_z.

A leg's sensor frame is the one the height is measured from (feet.py): `[channels] left_frame` /
`right_frame`, else the wrench's frame_id. Its sole is the one frame of the tree named like that leg's
sole (model.frames: l_sole, left_sole, ...), another frame than the sensor's, in the same tree. The
height is the sensor's origin on the sole's z axis, read only where the two are rigidly joined (the
same offset at the first, middle and last rows): a joint between them gives no height to compare.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vsfs_cli.align.tftree import TfTree
from vsfs_cli.errors import InputError
from vsfs_cli.model.frames import named_like_foot
from vsfs_cli.model.rotation import conjugate, rotate
from vsfs_cli.model.signals import I64, SensorHeight

RIGID_M = 1e-4  # sole -> sensor offsets that agree to this over the run: the two are one body


def tf_sensor_heights(
    tree: TfTree | None, stamps: I64, sensors: Mapping[str, str]
) -> tuple[SensorHeight, ...]:
    """Per leg of `sensors` (leg -> the sensor frame), the height TF gives, where it gives one."""
    if tree is None or not len(stamps):
        return ()
    frames = set(tree.edges) | {e.parent for e in tree.edges.values()}
    rows = stamps[[0, len(stamps) // 2, len(stamps) - 1]]
    out = []
    for leg, sensor in sensors.items():
        if not sensor or not tree.has(sensor):
            continue
        soles = [f for f in sorted(frames) if f != sensor and named_like_foot(f, leg, "sole")]
        if len(soles) != 1:  # none, or which one is the sole's is a guess
            continue
        offset = _offset(tree, soles[0], sensor, rows)
        if offset is not None and float(np.ptp(offset[:, 2])) <= RIGID_M:
            out.append(SensorHeight(leg, soles[0], sensor, float(offset[0, 2])))
    return tuple(out)


def _offset(tree: TfTree, sole: str, sensor: str, rows: I64) -> np.ndarray | None:
    """The sensor's origin in the sole's frame at `rows`, composed only through their nearest common
    ancestor (never the robot's own odometry above it); None if they are not in one tree."""
    above_sensor = tree.chain(sensor)
    common = next((f for f in tree.chain(sole) if f in above_sensor), None)
    if common is None:
        return None
    try:
        p_sensor, _ = tree.pose_below(common, sensor, rows, keep=False)
        p_sole, q_sole = tree.pose_below(common, sole, rows, keep=False)
    except InputError:
        return None
    return rotate(conjugate(q_sole), p_sensor - p_sole)
