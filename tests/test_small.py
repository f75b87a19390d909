"""The small scenes' step loop (engine.small) against the block sweep (engine.sweep) from identical states.

Both use the same lists, histories and order of summation; the small loop computes each contact with the
scalar law of engine.kernels, the block sweep with its vectorised restructuring of the same law, so they
agree at round-off.  Deviations are measured per quantity relative to its largest magnitude.
"""

import itertools

import numba
import numpy as np
import pytest
from demwf_engine import small
from demwf_engine.system import System

from demwf import Scene, experiments
from demwf.engines.reference.arrays import material_table, model_codes, system_of
from demwf.scene.plan import stage_plan
from demwf.specimens import beds


def _dev(a, b):
    scale = np.abs(a).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(b).max())


def _run(scene, use_small, steps, chunks=1):
    numba.set_num_threads(1)
    sp = stage_plan(scene)[0]
    mats, model = material_table(scene, sp), model_codes(scene)
    grav = np.array(tuple(sp.gravity) + (sp.viscous_damping,))
    s = system_of(scene, 1)
    s.small = use_small
    held = scene.particles.id[scene.particles.group_of("held")] if "held" in scene.particles.group_names else []
    if len(held):
        s.set_motion(s.rows_of(held), True, (0.0, 0.0, 0.0))
    for name, m in scene.motions.items():  # prescribed kinematics (pair-bonded)
        if name != "held" and m.kind != "fixed":
            s.set_motion(s.rows_of(scene.particles.id[scene.particles.group_of(name)]), True, m.velocity,
                         m.angular_velocity)
        elif name != "held":
            s.set_motion(s.rows_of(scene.particles.id[scene.particles.group_of(name)]), True, (0.0, 0.0, 0.0),
                         m.angular_velocity)
    s.setup(mats, model, False, grav, scene.dt)
    for k, w in enumerate(scene.walls):
        s.W[3, k] = w.motion.velocity if w.motion is not None and w.motion.kind == "velocity" else 0.0
    assert s.loop(model) == ("small" if use_small else "sweep")
    for _ in range(chunks):
        s.advance(steps // chunks, scene.dt, mats, model, False, grav)
    ids, st = s.state()
    return st, s


def _stack(tangential="history", cohesion="sjkr2", rolling="cdt", limit_force=False, tangential_reduce=False,
           speed=0.05, seed=5):
    """27 jittered, overlapping spheres of two types on a cohesive floor, moving and spinning at random, under a
    moving cohesive cylinder, periodic in x and y; two held fixed."""
    rng = np.random.default_rng(seed)
    r = 1e-4
    a = 1.9 * r
    pts = np.array(list(itertools.product(range(3), range(3), range(3))), float)[:, ::-1]
    pos = (pts + 0.5) * a + rng.normal(0, 0.04 * r, (27, 3))
    pos[:, 2] += 0.9 * r - 0.5 * a  # the bottom layer overlaps the floor
    rad = r * rng.uniform(0.9, 1.1, 27)
    parts = [{"id": i + 1, "position": list(pos[i]), "radius": float(rad[i]), "type": 1 + (i % 3 == 0),
              "velocity": list(rng.normal(0, speed, 3)), "omega": list(rng.normal(0, 300, 3)),
              "group": "held" if i in (4, 13) else "free"} for i in range(27)]
    mat = {"shear_modulus": 9e7, "poisson": 0.3, "density": 4000.0}
    L = 3 * a
    top = float(pos[:, 2].max())
    return Scene.from_dict({
        "name": "small-stack", "experiment": "user",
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
                  {"name": "roller", "kind": "cylinder", "type": 3, "point": [0.5 * L, 0.5 * L, top + 4.9 * r],
                   "direction": [0, 1, 0], "radius": 4 * r, "length": L,
                   "motion": {"kind": "velocity", "velocity": [0.0, 0.0, -0.5]}}],
        "box": {"lo": [0.0, 0.0, 0.0], "hi": [L, L, top + 12 * r], "periodic": [True, True, False]},
        "timestep": {"value": 2e-8},
        "stages": [{"name": "run", "steps": 100}],
        "output": {"every": 100},
    })


MODELS = list(itertools.product(("no_history", "history"), ("none", "sjkr", "sjkr2", "doubled"),
                                ("none", "cdt", "epsd2")))


@pytest.mark.parametrize("tangential,cohesion,rolling", MODELS)
def test_small_loop_equals_block_sweep_on_every_model(tangential, cohesion, rolling):
    scene = _stack(tangential=tangential, cohesion=cohesion, rolling=rolling, limit_force=rolling == "epsd2",
                   tangential_reduce=cohesion == "sjkr")
    ref, s_ref = _run(scene, False, 60, chunks=3)
    got, s_got = _run(scene, True, 60, chunks=3)
    assert s_got.contacts == s_ref.contacts and s_got.rebuilds == s_ref.rebuilds
    for q in ("force", "velocity", "omega", "position"):
        assert _dev(ref[q], got[q]) < 1e-11, (q, _dev(ref[q], got[q]))
    np.testing.assert_allclose(s_got.wforce, s_ref.wforce, rtol=1e-10, atol=1e-12 * np.abs(s_ref.wforce).max())
    np.testing.assert_allclose(s_got.hist, s_ref.hist, rtol=0, atol=1e-11 * max(np.abs(s_ref.hist).max(), 1e-300))
    # the scene exercises what it claims: pair contacts, both walls
    assert s_ref.contacts >= 20 and np.abs(s_ref.wforce).max(axis=1).min() > 0


def test_small_loop_equals_block_sweep_through_rebuilds():
    """Fast spheres: the lists are rebuilt (particles permuted, histories carried) inside the small loop."""
    scene = _stack(speed=3.0)
    ref, s_ref = _run(scene, False, 400, chunks=4)
    got, s_got = _run(scene, True, 400, chunks=4)
    assert s_ref.rebuilds > 3 and s_got.rebuilds == s_ref.rebuilds
    for q in ("force", "velocity", "omega", "position"):
        assert _dev(ref[q], got[q]) < 1e-9, (q, _dev(ref[q], got[q]))


@pytest.mark.parametrize("mode,law", [("tension", "harmonic"), ("tension", "parallel"), ("shear", "parallel"),
                                      ("bending", "parallel"), ("twisting", "objective"), ("bending", "objective"),
                                      ("shear", "objective")])
def test_small_loop_equals_block_sweep_with_bonds(mode, law):
    """pair-bonded's scenes, through the break: the bond pass inside the small loop and inside the block sweep."""
    exp = experiments.get("pair-bonded")
    scene = exp.build_scene(exp.resolve({"mode": mode, "law": law}))
    steps = scene.stages[0].steps
    ref, s_ref = _run(scene, False, steps, chunks=5)
    got, s_got = _run(scene, True, steps, chunks=5)
    for q in ("force", "velocity", "omega", "position"):
        assert _dev(ref[q], got[q]) < 1e-11, (q, _dev(ref[q], got[q]))
    assert s_got.broken == s_ref.broken and np.array_equal(s_got.bonds[6], s_ref.bonds[6])  # the break step
    assert _dev(np.nan_to_num(s_ref.bonds[4]), np.nan_to_num(s_got.bonds[4])) < 1e-11  # (harmonic: no stresses)
    if law != "harmonic":
        assert s_ref.broken == 1  # the run reaches the break


def test_loop_is_chosen_by_size_and_model():
    pair = experiments.get("pair-tensile")
    sc = pair.build_scene(pair.resolve({}))
    s = system_of(sc, 1)
    model = model_codes(sc)
    assert s.loop(model) == "small"
    assert s.loop(np.array([1, 4, 0, 0, 0])) == "sweep"  # the cohesion radius: block sweep only
    big = beds.lattice(small.SMALL_N + 30, steps=1)
    assert len(big.particles) > small.SMALL_N and system_of(big, 1).loop(model_codes(big)) == "sweep"
    assert system_of(sc, 1, "scalar").loop(model) == "scalar"
    assert isinstance(s, System)
