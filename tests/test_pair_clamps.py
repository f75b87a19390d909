"""The source's clamped pair tests (``clamps = four``) on both engines against the analytic series stiffness.

Each particle sits in a tetrahedral cage of four clamp spheres preloaded to the analytic pull-off force;
the bridge's own figures (from the particles' positions and the clamps' force) must stay those of the
clamp-free test, and the stiffness against the clamps' travel must be the bridge in series with two cages
(Hertz springs of the clamps: sliding at mu = 1e-4, sticking at mu = 0.2).
"""

import numpy as np
import pytest

from demwf import Result, experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

SUB = 0.06  # LIGGGHTS needs e > 0.05


def _run(name, root, engine, **overrides):
    exp = experiments.get(name)
    return runs.run_experiment(exp, exp.resolve(overrides), root=root, engine=engine,
                               options=RunOptions(substitute_restitution=SUB, progress=False, threads=1))


@pytest.mark.parametrize("engine", ["reference", "liggghts"])
def test_clamped_tensile_is_the_bridge_in_series_with_the_cages(runs_root, engine):
    s = _run("pair-tensile", runs_root, engine, clamps="four", velocity="1e-3").summary
    # the bridge itself, read from the clamps' force and the particles' positions, is unchanged
    assert abs(s["pull_off_force_rel_error"]) < 2e-3
    assert abs(s["tangent_stiffness_rel_error"]) < 1e-3
    assert abs(s["equilibrium_overlap_rel_error"]) < 1e-3
    # what a clamped test records: about half the bridge's stiffness (clamps sliding at mu = 1e-4)
    assert s["clamp_tangent_stiffness"] / s["analytic_clamp_stiffness_slip"] - 1 == pytest.approx(0, abs=5e-3)
    assert s["clamp_tangent_stiffness"] < 0.5 * s["tangent_stiffness"]


@pytest.mark.parametrize("engine", ["reference", "liggghts"])
def test_clamped_shear_with_rotation_suppressed(runs_root, engine):
    s = _run("pair-shear", runs_root, engine, clamps="four", mu="0.2").summary
    assert s["spin_max"] == 0.0  # spin = false: nve without rotation on both engines
    assert abs(s["tangential_stiffness_rel_error"]) < 1e-3  # against the pair's relative displacement
    assert abs(s["plateau_rel_error"]) < 1e-3
    # the clamps stick at mu = 0.2: their Mindlin springs stiffen the cages
    assert s["clamp_tangential_stiffness"] / s["analytic_clamp_stiffness_stick"] - 1 == pytest.approx(0, abs=5e-3)


def test_clamped_shear_with_free_rotation_rolls(runs_root):
    """Without the suppression the lower particle rolls in its cage at v / r and the clamps' friction, not the
    bridge, sets the resisting force."""
    out = _run("pair-shear", runs_root, "reference", clamps="four", mu="0.2", rotation="free", shear_factor="20")
    s = out.summary
    res = Result(out.path)
    sel = res.stage == 1
    spin = res.probe("lower")["omega"][sel][-len(sel) // 4:, 1]
    v, r = 1e-4, 1e-6
    assert np.median(spin) == pytest.approx(v / r, rel=1e-2)
    assert s["shear_plateau_force"] < 0.6 * s["coulomb_limit"]


def test_free_rotation_needs_clamps():
    exp = experiments.get("pair-shear")
    with pytest.raises(Exception, match="rotation = free: allowed only with clamps = four"):
        runs.build(exp, exp.resolve({"rotation": "free"}))
