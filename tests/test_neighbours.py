"""The neighbour list (engine.kernels.build_pairs) against a brute-force search over all pairs.

The list holds, for each particle i, the j > i closer than r_i + r_j + skin (minimum image along periodic
sides), sorted by j.  It is built in contiguous z runs of cells, on one or several threads with a buffer
per thread that is enlarged when a dense scene overflows it; none of that may change a single entry.
"""

import numpy as np
import pytest

from demwf_engine import kernels as K


def _brute(x, rad, lo, hi, per, skin):
    """Every pair i < j within r_i + r_j + skin, by the engine's minimum-image rule, as sorted rows."""
    d = x[:, None, :] - x[None, :, :]
    L = hi - lo
    for k in range(3):
        if per[k]:
            dk = d[..., k]
            d[..., k] = np.where(dk > 0.5 * L[k], dk - L[k], np.where(dk < -0.5 * L[k], dk + L[k], dk))
    r2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] + d[..., 2] * d[..., 2]
    cut = rad[:, None] + rad[None, :] + skin
    hit = np.triu(r2 < cut * cut, k=1)
    first = np.concatenate([[0], np.cumsum(hit.sum(axis=1))])
    return first, np.nonzero(hit)[1]


def _sorted(x, rad, lo, hi, cell):
    order, cid, start, nc = K.cell_order(x, lo, hi, cell)
    return x[order].copy(), rad[order].copy(), cid[order].copy(), start, nc


CASES = {  # box lengths [m] and periodic sides: many cells, fewer than 3 cells along an axis, every periodicity
    "cube, periodic x y": ((1.0, 1.0, 1.0), (True, True, False)),
    "slab, periodic everywhere": ((0.05, 1.0, 0.3), (True, True, True)),
    "thin, walls only": ((1.0, 0.1, 0.04), (False, False, False)),
    "column, periodic y z": ((0.3, 0.3, 1.0), (False, True, True)),
}


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("threads", [1, 2])
def test_list_equals_the_brute_force_search(case, threads):
    shape, per = CASES[case]
    rng = np.random.default_rng(len(case))
    n = 2500  # above PARALLEL_BUILD_N: two threads take the parallel path
    assert n >= K.PARALLEL_BUILD_N
    hi, lo, per = np.array(shape), np.zeros(3), np.array(per)
    x = rng.uniform(0.0, 1.0, (n, 3)) * hi
    rad = rng.uniform(0.01, 0.03, n)
    skin = 0.004
    xs, rs, cid, start, nc = _sorted(x, rad, lo, hi, 2 * rad.max() + skin)
    first, nbr = K.build_pairs(xs, rs, lo, hi, per, skin, cid, start, nc, threads)
    ref_first, ref_nbr = _brute(xs, rs, lo, hi, per, skin)
    assert len(nbr) > 1000  # the scene has neighbours to find
    np.testing.assert_array_equal(first, ref_first)
    np.testing.assert_array_equal(nbr, ref_nbr)


@pytest.mark.parametrize("threads", [1, 2])
def test_a_dense_scene_overflows_the_first_buffers_and_loses_nothing(threads):
    """About 90 entries per particle, where the buffers first hold 16."""
    rng = np.random.default_rng(7)
    n = 2500
    hi, lo, per = np.full(3, 0.2), np.zeros(3), np.array([True, False, True])
    x = rng.uniform(0.0, 0.2, (n, 3))
    rad = np.full(n, 0.01)
    xs, rs, cid, start, nc = _sorted(x, rad, lo, hi, 0.05)
    first, nbr = K.build_pairs(xs, rs, lo, hi, per, 0.03, cid, start, nc, threads)
    ref_first, ref_nbr = _brute(xs, rs, lo, hi, per, 0.03)
    assert len(nbr) > 32 * n
    np.testing.assert_array_equal(first, ref_first)
    np.testing.assert_array_equal(nbr, ref_nbr)
