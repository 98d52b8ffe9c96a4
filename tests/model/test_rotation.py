"""model/rotation.py, the one set of quaternion helpers: against rotation matrices, across blocks of
rows, a single row broadcast, and in place."""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.rotation import BLOCK, conjugate, quat_mul, rotate


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # fmt: skip


def test_rotate_and_compose_are_the_rotation_matrices() -> None:
    rng = np.random.default_rng(1)
    n = 2 * BLOCK + 17  # more than one block, and a short last one
    a, b, v = _unit(rng, n), _unit(rng, n), rng.normal(size=(n, 3))
    rows = [0, BLOCK - 1, BLOCK, n - 1]
    want = np.array([_matrix(a[k]) @ v[k] for k in rows])
    np.testing.assert_allclose(rotate(a, v)[rows], want, atol=1e-12)
    ab = quat_mul(a, b)
    for k in rows:
        np.testing.assert_allclose(_matrix(ab[k]), _matrix(a[k]) @ _matrix(b[k]), atol=1e-12)
    np.testing.assert_allclose(rotate(conjugate(a), rotate(a, v)), v, atol=1e-12)


def test_a_single_row_is_broadcast_to_the_same_values() -> None:
    rng = np.random.default_rng(2)
    n = BLOCK + 5
    q, v = _unit(rng, n), rng.normal(size=(n, 3))
    one_q, one_v = q[:1], v[:1]
    np.testing.assert_array_equal(rotate(one_q, v), rotate(np.repeat(one_q, n, axis=0), v))
    np.testing.assert_array_equal(rotate(q, one_v), rotate(q, np.repeat(one_v, n, axis=0)))
    np.testing.assert_array_equal(quat_mul(one_q, q), quat_mul(np.repeat(one_q, n, axis=0), q))
    np.testing.assert_array_equal(quat_mul(q, one_q), quat_mul(q, np.repeat(one_q, n, axis=0)))


def test_in_place_gives_the_same_values_in_either_memory_order() -> None:
    rng = np.random.default_rng(3)
    n = BLOCK + 9
    q, v = _unit(rng, n), rng.normal(size=(n, 3))
    want = rotate(q, v)
    for layout in (np.ascontiguousarray(v), np.asfortranarray(v)):
        got = layout.copy(order="K")
        assert rotate(q, got, out=got) is got
        np.testing.assert_array_equal(got, want)
