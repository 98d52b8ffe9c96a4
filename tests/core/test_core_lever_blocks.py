"""The lever arm's acceleration taken to the base in blocks of rows (issue 20: an hour's segment needs
no full-length temporaries) gives the same bits as one pass over the segment."""

from __future__ import annotations

import numpy as np
import pytest

from vsfs_cli.core.fused import _BLOCK, _at_base, _lever_acceleration
from vsfs_cli.model.rotation import rotate


@pytest.mark.parametrize("n", [2, 3, _BLOCK - 1, _BLOCK, _BLOCK + 1, 2 * _BLOCK + 2])
def test_blocks_give_the_one_pass_bits(n: int) -> None:
    rng = np.random.default_rng(n)
    acc, gyro = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    lever = np.array([0.1, -0.05, 0.17])
    one_pass = acc + rotate(quat, _lever_acceleration(gyro, lever, 0.001))
    np.testing.assert_array_equal(_at_base(acc, quat, gyro, lever, 0.001), one_pass)


def test_in_place_gives_the_same_bits() -> None:
    rng = np.random.default_rng(7)
    n = _BLOCK + 5
    acc, gyro = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    lever = np.array([0.0, 0.02, 0.3])
    expected = _at_base(acc, quat, gyro, lever, 0.002)
    moved = _at_base(acc, quat, gyro, lever, 0.002, out=acc)
    assert moved is acc
    np.testing.assert_array_equal(acc, expected)
