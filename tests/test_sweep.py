"""The block sweep (engine.sweep) against the scalar contact loop (engine.kernels) from identical states.

Both compute the same law of LIGGGHTS 3.8.0 (the scalar loop is the one the
cross-validation against LIGGGHTS pinned down); the block sweep reorders only
the arithmetic (vectorised lanes, FMA contraction) and, on several threads,
the summation order of deferred contributions.  Deviations are measured per
quantity relative to its largest magnitude over all particles.
"""

import itertools
import json
import subprocess
import sys

import numba
import numpy as np
import pytest

from demwf import Scene
from demwf.engines.reference import profiling
from demwf.engines.reference.arrays import material_table, model_codes, system_of
from demwf.scene.plan import stage_plan
from demwf.specimens import beds

THREADS = sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)})


def _dev(a, b):
    return float(np.abs(a - b).max() / np.abs(a).max())


def _run(scene, kernel, threads, steps):
    numba.set_num_threads(threads)
    sp = stage_plan(scene)[0]
    mats, model = material_table(scene, sp), model_codes(scene)
    grav = np.array(tuple(sp.gravity) + (sp.viscous_damping,))
    s = system_of(scene, threads, kernel)
    held = scene.particles.id[scene.particles.group_of("held")] if "held" in scene.particles.group_names else []
    if len(held):
        s.set_motion(s.rows_of(held), True, (0.0, 0.0, 0.0))
    s.setup(mats, model, False, grav, scene.dt)
    for k, w in enumerate(scene.walls):
        s.W[3, k] = w.motion.velocity if w.motion is not None and w.motion.kind == "velocity" else 0.0
    s.advance(steps, scene.dt, mats, model, False, grav)
    ids, st = s.state()
    return st, s


def _random_bed(n=1024, seed=3, tangential="history", cohesion="sjkr2", rolling="cdt", limit_force=False,
                tangential_reduce=False):
    """Jittered, overlapping spheres of two types moving and spinning at random, on a cohesive floor, under a
    moving cohesive cylinder, periodic in x and y; some held fixed; one sphere 5 times larger first in its corner cell (its
    half-list row is longer than a block)."""
    rng = np.random.default_rng(seed)
    r = 1e-4
    nx = 16
    a = 1.9 * r
    pts = np.array([(i, j, k) for k in range(n // nx**2 + 1) for j in range(nx) for i in range(nx)][:n], float)
    pos = (pts + 0.5) * a + rng.normal(0, 0.04 * r, (n, 3))
    pos[:, 2] += 0.2 * r
    rad = np.full(n, r) * rng.uniform(0.9, 1.1, n)
    big = np.array([2.6 * r, 2.6 * r, 4.95 * r])
    keep = np.linalg.norm(pos - big, axis=1) > 5.8 * r
    pos = np.vstack([big, pos[keep]])
    rad = np.concatenate([[5 * r], rad[keep]])
    n = len(pos)
    parts = [{"id": i + 1, "position": list(pos[i]), "radius": float(rad[i]), "type": 1 + (i % 3 == 0),
              "velocity": list(rng.normal(0, 0.05, 3)), "omega": list(rng.normal(0, 300, 3)),
              "group": "held" if i % 17 == 5 else "free"} for i in range(n)]
    mat = {"shear_modulus": 9e7, "poisson": 0.3, "density": 4000.0}
    L = nx * a
    return Scene.from_dict({
        "name": "random-bed", "experiment": "user",
        "materials": [mat, dict(mat, shear_modulus=3e8, density=3000.0), dict(mat, shear_modulus=1e9)],
        "particles": parts,
        "motions": {"held": {"kind": "fixed"}},
        "contact": {"tangential": tangential, "cohesion": cohesion, "rolling": rolling, "limit_force": limit_force,
                    "tangential_reduce": tangential_reduce},
        "interactions": {"restitution": [[0.3, 0.4, 0.5], [0.4, 0.6, 0.5], [0.5, 0.5, 0.5]],
                         "friction": [[0.2, 0.3, 0.4], [0.3, 0.1, 0.4], [0.4, 0.4, 0.4]],
                         "cohesion_energy_density": [[1e5, 2e5, 3e4], [2e5, 5e4, 6e4], [3e4, 6e4, 0.0]],
                         "rolling_friction": [[0.1, 0.2, 0.1], [0.2, 0.05, 0.1], [0.1, 0.1, 0.1]]},
        "gravity": [0.0, 0.0, -9.81],
        "walls": [{"name": "floor", "kind": "plane", "type": 3, "point": [0.0, 0.0, 0.0], "direction": [0, 0, 1]},
                  {"name": "roller", "kind": "cylinder", "type": 3, "point": [0.5 * L, 0.5 * L, pos[:, 2].max() + 3 * r],
                   "direction": [0, 1, 0], "radius": 4 * r, "length": L,
                   "motion": {"kind": "velocity", "velocity": [0.0, 0.0, -0.5]}}],
        "box": {"lo": [0.0, 0.0, 0.0], "hi": [L, L, pos[:, 2].max() + 12 * r], "periodic": [True, True, False]},
        "timestep": {"value": 2e-8},
        "stages": [{"name": "run", "steps": 100}],
        "output": {"every": 100},
    })


MODELS = [m for m in itertools.product(("no_history", "history"), ("none", "sjkr", "sjkr2", "doubled"),
                                       ("none", "cdt", "epsd2"))]


@pytest.mark.parametrize("tangential,cohesion,rolling", MODELS)
def test_block_sweep_equals_scalar_loop_on_every_model(tangential, cohesion, rolling):
    scene = _random_bed(tangential=tangential, cohesion=cohesion, rolling=rolling,
                        limit_force=rolling == "epsd2", tangential_reduce=cohesion == "sjkr")
    ref, s_ref = _run(scene, "scalar", 1, 40)
    for threads in THREADS:
        blk, s_blk = _run(scene, "block", threads, 40)
        assert s_blk.contacts == s_ref.contacts and s_blk.rebuilds == s_ref.rebuilds
        for q in ("force", "velocity", "omega", "position"):
            assert _dev(ref[q], blk[q]) < 1e-11, (q, threads, _dev(ref[q], blk[q]))
        np.testing.assert_allclose(s_blk.wforce, s_ref.wforce, rtol=1e-10, atol=1e-12 * np.abs(s_ref.wforce).max())
    # the scene exercises what it claims: sliding and sticking contacts, both walls, long rows, deferred pairs
    assert s_ref.contacts > 600
    assert np.abs(s_ref.wforce).max(axis=1).min() > 0
    assert np.diff(s_ref.first).max() > 64  # engine.sweep.BLK


@pytest.mark.parametrize("threads", THREADS)
def test_one_step_from_identical_states_on_the_bench_bed(threads):
    """The bench bed (demwf bench): one step, block vs scalar, within 1e-14 per force component."""
    scene = beds.lattice(10000, steps=1)
    ref, _ = _run(scene, "scalar", threads, 1)
    blk, s = _run(scene, "block", threads, 1)
    assert s.contacts > 25000
    # (the bed is at rest and symmetric: its spins, about 1e-13 rad/s, are round-off, not compared here)
    for q in ("force", "velocity", "position"):
        assert _dev(ref[q], blk[q]) < 1e-14, (q, _dev(ref[q], blk[q]))


def test_bench_parts_and_compile_report_each_part():
    """`demwf bench parts` separates the sweep's parts (they add up to the step) and `demwf bench compile`
    runs a model combination in a fresh process within the 2 s warm-compile budget."""
    from demwf.workflows import bench

    res = bench.parts_table(n=1000)
    (row,) = res["rows"]
    assert list(row["parts"]) == ["touch test, gather and compaction", "second gather (epsd2, several types)", "law", "scatter",
                                  "integration and body forces", "walls"]
    assert row["contacts"] > 2000 and sum(row["parts"].values()) <= row["step"] * (1 + 1e-12)
    assert "ns per contact" in bench.format_parts(res)
    # the warm compile is measured in a fresh process loading the cache; this process fills the cache first (in a
    # fresh clone the small loop may not have been compiled by any test yet: cold, it takes a minute)
    k = len(bench.MODELS) - 1
    bench._compile_worker(k)
    p = subprocess.run([sys.executable, "-m", "demwf.workflows.bench", "--compile-worker", str(k)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["model"] == "history/doubled/epsd2/limitForce/tangential_reduce" and out["compile_time"] < 2.0


@pytest.mark.skipif(max(THREADS) < 2, reason="needs two numba threads")
def test_bench_threads_times_each_share_and_restores_the_state():
    """`demwf bench threads`: the 2-thread partition splits the list entries evenly, each share is timed alone,
    and the measurements leave the system's state as they found it."""
    from demwf.workflows import bench
    from demwf_engine import sweep

    res = bench.threads_table(n=1000, threads=2)
    (row,) = res["rows"]
    assert row["threads"] == 2 and abs(row["entries"][0] - row["entries"][1]) <= 0.1 * sum(row["entries"])
    assert set(row["shares"]) == {"range 0", "range 1", "second region 0", "second region 1"}
    assert all(v > 0 for v in row["shares"].values()) and row["step"] > 0 and 0 < row["second_region_fraction"] < 0.5
    assert "together they take" in bench.format_threads(res) and "host: a compute-only loop" in bench.format_threads(res)
    assert res["host"]["compute_speedup"] > 0 and set(res["host"]["stream_slowdown"]) == {0.25, 2.0, 8.0, 64.0}
    s, law = profiling.started(beds.lattice(1000, steps=10), 2)
    before = s.P.copy()
    sweep.thread_shares(s, *law, steps=2, repeats=1)
    assert np.array_equal(s.P, before) and numba.get_num_threads() == 2


def test_bench_speed_table_interleaves_and_reports_ratios(monkeypatch):
    """`demwf bench` runs the four configurations in turn per round and keeps the fastest of each; the ratios
    are those of the kept rates (real LIGGGHTS and reference processes on a small lattice bed)."""
    from demwf.workflows import bench

    order = []
    measure = bench.measure

    def spy(engine, n, steps, par):
        order.append((engine, par))
        return measure(engine, n, steps, par)

    monkeypatch.setattr(bench, "measure", spy)
    res = bench.run(sizes=(300,), steps=100, repeats=2)
    assert order == list(bench.CONFIGS) * 2
    (row,) = res["rows"]
    assert row["n"] > 200 and row["steps"] == 100
    rates = [row[k] for k in ("reference_1thread_rate", "reference_2threads_rate", "liggghts_1rank_rate",
                              "liggghts_2ranks_rate")]
    assert all(r > 1e4 for r in rates)
    assert row["ratio_1"] == rates[0] / rates[2] and row["ratio_2"] == rates[1] / rates[3]
    assert "ref/LIG 1" in bench.format_table(res)
