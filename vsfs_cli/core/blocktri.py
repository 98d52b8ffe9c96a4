"""Block-tridiagonal linear algebra with 2 × 2 blocks, vectorised over the blocks: the solve and the
inverse's diagonal blocks by cyclic reduction, O(n) in numpy operations, no Python loop over the blocks.
The base-velocity smoother's normal equations (core/motion.py) are such a system, one block per knot.
"""

from __future__ import annotations

import numpy as np

from vsfs_cli.model.signals import F64


def block_tridiagonal_inverse(diag: F64, upper: F64) -> F64:
    """The diagonal blocks (n, 2, 2) of H⁻¹, H as in `solve_block_tridiagonal`: by the same cyclic
    reduction (the reduced system's inverse is the even blocks' part of H⁻¹; each odd block's row of
    H⁻¹ follows from its neighbours'), vectorised, O(n)."""
    d, _ = _inverse_blocks(np.moveaxis(diag, 0, -1), np.moveaxis(upper, 0, -1))
    return np.ascontiguousarray(np.moveaxis(d, -1, 0))


def _inverse_blocks(diag: F64, upper: F64) -> tuple[F64, F64]:
    """(Σ_kk (2, 2, n), Σ_k,k+1 (2, 2, n − 1)) of H⁻¹, blocks' index last as in `_reduce`. An odd
    block o with neighbours e = o − 1 and e' = o + 1 (L = H_e,o, R = H_o,e'; R = 0 past the end) has
    Σ_o,· = D_o⁻¹ (I_o − Lᵀ Σ_e,· − R Σ_e',·)."""
    n = diag.shape[-1]
    if n == 1:
        return _inverse(diag), np.zeros((2, 2, 0))
    ne, no = (n + 1) // 2, n // 2
    d_odd = _inverse(diag[..., 1::2])
    left = upper[..., 0::2][..., :no]
    right = np.zeros((2, 2, no))
    right[..., : (n - 1) // 2] = upper[..., 1::2]
    pl = _matmul(left, d_odd)
    pr = _matmul(_transpose(right), d_odd)[..., : ne - 1]
    d2 = diag[..., 0::2].copy()
    d2[..., :no] -= _matmul(pl, _transpose(left))
    d2[..., 1:] -= _matmul(pr, right[..., : ne - 1])
    s_even, c_even = _inverse_blocks(d2, -_matmul(pl, right)[..., : ne - 1])  # Σ_e,e and Σ_e,e+2
    s_e, s_after = s_even[..., :no], np.zeros((2, 2, no))  # Σ of each odd block's neighbours
    s_after[..., : ne - 1] = s_even[..., 1:]
    c_pair = np.zeros((2, 2, no))  # Σ_e,e' (zero where there is no e')
    c_pair[..., : ne - 1] = c_even
    lt = _transpose(left)
    # Σ_o,e and Σ_o,e' (then Σ_o,o from them)
    s_oe = -_matmul(d_odd, _matmul(lt, s_e) + _matmul(right, _transpose(c_pair)))
    s_oe2 = -_matmul(d_odd, _matmul(lt, c_pair) + _matmul(right, s_after))
    s_oo = d_odd - _matmul(d_odd, _matmul(lt, _transpose(s_oe)) + _matmul(right, _transpose(s_oe2)))
    d_out: F64 = np.empty(diag.shape)
    d_out[..., 0::2], d_out[..., 1::2] = s_even, s_oo
    c_out: F64 = np.empty((2, 2, n - 1))
    c_out[..., 0::2] = _transpose(s_oe)  # Σ_e,o = Σ_o,eᵀ
    c_out[..., 1::2] = s_oe2[..., : (n - 1) // 2]  # Σ_o,e'
    return d_out, c_out


def solve_block_tridiagonal(diag: F64, upper: F64, g: F64) -> F64:
    """x (n, 2, m) of H x = g, H symmetric positive definite and block tridiagonal: diag (n, 2, 2) its
    diagonal blocks, upper (n − 1, 2, 2) the blocks (k, k + 1) (those below are their transposes).

    Cyclic reduction: the odd blocks are eliminated from the even blocks' equations, which leaves a
    block-tridiagonal system half the size; solved the same way, and the odd blocks follow from their
    neighbours. That is Cholesky of H with its blocks in odd-even order, so, H being positive definite,
    it needs no pivoting; each of the log2(n) levels is a few vectorised numpy operations (no Python
    loop over the knots, and no scipy import: solveh_banded cost ~0.5 s of imports for ~0.05 s of work).
    The blocks go as their entries, one (n,) array each (`reduce_symmetric`)."""
    x = reduce_symmetric(_symmetric(diag), _components(upper), np.ascontiguousarray(np.moveaxis(g, 0, -1)))
    return np.ascontiguousarray(np.moveaxis(x, -1, 0))


Sym = tuple[F64, F64, F64]  # a symmetric 2 × 2 block per knot [[a, b], [b, c]] as (a, b, c), (n,) each
Block = tuple[F64, F64, F64, F64]  # a 2 × 2 block per knot as its entries (00, 01, 10, 11), (n,) each


def _symmetric(blocks: F64) -> Sym:
    """(n, 2, 2) symmetric blocks as (a, b, c), the upper triangle's entries (contiguous copies)."""
    return (
        np.ascontiguousarray(blocks[:, 0, 0]),
        np.ascontiguousarray(blocks[:, 0, 1]),
        np.ascontiguousarray(blocks[:, 1, 1]),
    )


def _components(blocks: F64) -> Block:
    """(n, 2, 2) blocks as their four entries; a block broadcast over the knots (core/motion.py's
    upper blocks) stays a broadcast view."""
    return blocks[:, 0, 0], blocks[:, 0, 1], blocks[:, 1, 0], blocks[:, 1, 1]


def reduce_symmetric(diag: Sym, upper: Block, g: F64) -> F64:
    """The cyclic reduction of `solve_block_tridiagonal` on the blocks' entries: diag (a, b, c) (n,)
    each, upper (n − 1,) each, g (2, m, n) -> x (2, m, n). A 2 × 2 product is written out entry by
    entry on (n,) arrays, and the symmetric blocks (diag, D⁻¹, the reduced diag) keep three entries:
    about half the operations and temporaries of (2, 2, n) stacks (the smoother's IRLS rounds run it
    a dozen times on 30 k knots for a 5-minute log). Its estimates agree with the stacked form's
    (tests/core/motion_reference.py) to ~1e-14."""
    a, b, c = diag
    n = len(a)
    if n == 1:
        det = a * c - b * b
        return np.stack([(c * g[0] - b * g[1]) / det, (a * g[1] - b * g[0]) / det])
    no, nr = n // 2, (n - 1) // 2  # odd blocks; those with a right neighbour
    ao, bo, co = a[1::2], b[1::2], c[1::2]
    r = 1.0 / (ao * co - bo * bo)
    i00, i01, i11 = co * r, -bo * r, ao * r  # D_o⁻¹ (symmetric)
    u00, u01, u10, u11 = upper
    l00, l01, l10, l11 = u00[0::2], u01[0::2], u10[0::2], u11[0::2]  # L = H_(o−1, o), no each
    r00, r01, r10, r11 = u00[1::2], u01[1::2], u10[1::2], u11[1::2]  # R = H_(o, o+1), nr each
    pl00, pl01 = l00 * i00 + l01 * i01, l00 * i01 + l01 * i11  # L D_o⁻¹: the odd block's share in ...
    pl10, pl11 = l10 * i00 + l11 * i01, l10 * i01 + l11 * i11  # ... its left even neighbour's equation
    j00, j01, j11 = i00[:nr], i01[:nr], i11[:nr]
    pr00, pr01 = r00 * j00 + r10 * j01, r00 * j01 + r10 * j11  # Rᵀ D_o⁻¹: ... in its right one's
    pr10, pr11 = r01 * j00 + r11 * j01, r01 * j01 + r11 * j11
    a2, b2, c2 = a[0::2].copy(), b[0::2].copy(), c[0::2].copy()
    a2[:no] -= pl00 * l00 + pl01 * l01  # − L D_o⁻¹ Lᵀ
    b2[:no] -= pl00 * l10 + pl01 * l11
    c2[:no] -= pl10 * l10 + pl11 * l11
    a2[1 : 1 + nr] -= pr00 * r00 + pr01 * r10  # − Rᵀ D_o⁻¹ R
    b2[1 : 1 + nr] -= pr00 * r01 + pr01 * r11
    c2[1 : 1 + nr] -= pr10 * r01 + pr11 * r11
    q00, q01, q10, q11 = pl00[:nr], pl01[:nr], pl10[:nr], pl11[:nr]
    upper2 = (  # − L D_o⁻¹ R: the reduced system's block (e, e + 2)
        -(q00 * r00 + q01 * r10), -(q00 * r01 + q01 * r11),
        -(q10 * r00 + q11 * r10), -(q10 * r01 + q11 * r11),
    )  # fmt: skip
    go0, go1 = g[0][:, 1::2], g[1][:, 1::2]
    g2 = g[:, :, 0::2].copy()
    g2[0, :, :no] -= pl00 * go0 + pl01 * go1
    g2[1, :, :no] -= pl10 * go0 + pl11 * go1
    g2[0, :, 1 : 1 + nr] -= pr00 * go0[:, :nr] + pr01 * go1[:, :nr]
    g2[1, :, 1 : 1 + nr] -= pr10 * go0[:, :nr] + pr11 * go1[:, :nr]
    x_even = reduce_symmetric((a2, b2, c2), upper2, g2)
    # each odd block from its neighbours: x_o = D_o⁻¹ (g_o − Lᵀ x_(o−1) − R x_(o+1))
    left0, left1 = x_even[0][:, :no], x_even[1][:, :no]
    h0 = go0 - (l00 * left0 + l10 * left1)
    h1 = go1 - (l01 * left0 + l11 * left1)
    right0, right1 = x_even[0][:, 1 : 1 + nr], x_even[1][:, 1 : 1 + nr]
    h0[:, :nr] -= r00 * right0 + r01 * right1
    h1[:, :nr] -= r10 * right0 + r11 * right1
    x: F64 = np.empty(g.shape)
    x[:, :, 0::2] = x_even
    x[0, :, 1::2] = i00 * h0 + i01 * h1
    x[1, :, 1::2] = i01 * h0 + i11 * h1
    return x


def _transpose(a: F64) -> F64:
    out: F64 = a.swapaxes(0, 1)
    return out


def _matmul(a: F64, b: F64) -> F64:
    """a @ b for each knot: a (2, 2, n), b (2, m, n) -> (2, m, n)."""
    out: F64 = a[:, 0, None] * b[None, 0] + a[:, 1, None] * b[None, 1]
    return out


def _inverse(a: F64) -> F64:
    """The inverse of each knot's 2 × 2 matrix, a (2, 2, n), by the adjugate."""
    det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
    out: F64 = np.empty(a.shape)
    out[0, 0], out[0, 1], out[1, 0], out[1, 1] = a[1, 1] / det, -a[0, 1] / det, -a[1, 0] / det, a[0, 0] / det
    return out
