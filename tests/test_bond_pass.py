"""The blocked bond pass (engine.bonds.forces) does not depend on how it is cut: threads, blocks, serial path.

The first pass computes the loads in blocks of ``BLK`` bonds, each thread a contiguous range of bonds, and the
second sums them particle by particle; below ``SERIAL`` bonds, or on one thread, both run without a parallel
region.  Every way must give the same numbers bit for bit (forces, torques, every bond's state, output, flags
and break steps), on a lattice stressed and spinning enough that the parallel and objective bonds break in part.
The physics itself is tested against analytic values in tests/test_bonds.py and against LIGGGHTS in crossval.
"""

import numpy as np
import pytest
from demwf_engine import bonds as BD
from demwf_engine import sweep as SW

from demwf import experiments
from demwf.engines.reference.profiling import started


def _perturbed(law):
    exp = experiments.get("lattice-bonded")
    s, (mats, model, grav, dt) = started(exp.build_scene(exp.resolve({"preset": "small", "bond": law})), 1)
    rng = np.random.default_rng(3)
    P = s.P
    P[:, 0] += rng.normal(0.0, 3e-10, P[:, 0].shape)
    P[:, 1] = rng.normal(0.0, 2e-2, P[:, 1].shape)
    P[:, 2] = rng.normal(0.0, 10.0, P[:, 2].shape)
    q = np.column_stack([P[:, 8], P[:, 9, 0]]) + rng.normal(0.0, 1e-6, (len(P), 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    P[:, 8], P[:, 9, 0] = q[:, 0:3], q[:, 3]
    return s, dt


def _run(s, dt, threads):
    """Five passes with updates on copies, cut into ``threads`` ranges (the ranges, not Numba's thread count,
    decide the cut); returns everything the passes write."""
    P, pk = s.P.copy(), s.pk.copy()
    Bd = tuple(a.copy() for a in s.bonds)
    Lp, hL = SW.periodic_lengths(s.lo, s.hi, s.per)
    broken = 0
    for k in range(5):
        BD.rotate_quaternions(P, dt, threads)
        broken += BD.forces(P, s.I, Bd, Lp, hL, dt, k > 0, k, s.first, s.nbr, pk, threads)
    return broken, P, pk, Bd


@pytest.mark.parametrize("law", ["harmonic", "parallel", "objective"])
def test_threads_and_serial_path_give_the_same_bits(law):
    s, dt = _perturbed(law)
    nb = len(s.bonds[0])
    assert nb > BD.SERIAL and nb % BD.BLK != 0  # the threaded path, with a partial block at each range's end
    one = _run(s, dt, 1)
    two = _run(s, dt, 2)
    assert one[0] == two[0]
    if law != "harmonic":
        assert 0 < one[0] < nb, "the test wants some bonds broken, not all"
    for a, b in zip(one[1:3], two[1:3]):
        assert np.array_equal(a, b, equal_nan=True)
    for a, b in zip(one[3], two[3]):
        assert np.array_equal(a, b, equal_nan=True)


def test_bench_lattice_times_each_bond_law_on_its_own_scene():
    """`demwf bench lattice`'s second table: each bond law of lattice-bonded's bench role stepped on its own
    intact lattice (the scene's law is the variant's: a parallel-bond lattice has bonds with strengths, a
    harmonic one none), per thread count, against the first."""
    from demwf import experiments
    from demwf.workflows import bench

    exp = experiments.get("lattice-bonded")
    param, values = exp.bench.variants
    assert param == "bond" and values == ("harmonic", "parallel", "objective")
    laws = {v: exp.build_scene(exp.resolve({"preset": "small", "bond": v})).bond_model.law for v in values}
    assert laws == {v: v for v in values}
    res = bench.variants_table("lattice", "small", 1)
    row = res["rows"][1]
    assert list(row) == [f"bond={v}" for v in values]
    assert all(r["step"] > 0 and r["n"] == 384 and r["broken"] == 0 for r in row.values())
    text = bench.format_variants(res)
    assert "bond=harmonic" in text and "(1.00x)" in text


def test_quaternion_update_is_the_exact_exponential_on_both_sides_of_the_series_limit():
    """One step from the identity turns a sphere spinning at w by exp(w dt / 2) = (cos h, sin h w / |w|) with
    h = |w| dt / 2: the series (h below SERIES_H) and sin/cos (above) give it to round-off, and a sphere that
    does not spin keeps its quaternion bit for bit."""
    dt = 1e-6
    h = np.array([0.0, 1e-9, 1e-4, 0.5 * BD.SERIES_H, 0.999 * BD.SERIES_H, BD.SERIES_H, 0.3, 1.2])
    axis = np.random.default_rng(5).normal(size=(len(h), 3))
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    P = np.zeros((len(h), 10, 3))
    P[:, 8, 0] = 1.0
    P[:, 2] = axis * (2.0 * h / dt)[:, None]
    BD.rotate_quaternions(P, dt, 1)
    q = np.column_stack([P[:, 8], P[:, 9, 0]])
    exact = np.column_stack([np.cos(h), np.sin(h)[:, None] * axis])
    assert np.abs(q - exact).max() < 4e-16
    assert np.array_equal(q[0], [1.0, 0.0, 0.0, 0.0])
