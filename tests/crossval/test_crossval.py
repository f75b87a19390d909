"""Cross-validation: the reference engine and LIGGGHTS on the same scenes, sample by sample.

Every output sample of the two engines must agree within 1e-6 relative
(same dt, float64, one LIGGGHTS rank).  ``compare`` normalises each probe
quantity by its largest magnitude over the run.
"""

import numpy as np
import pytest
from helpers import run_both, run_on

from demwf import Result, experiments
from demwf.analysis.compare import compare
from demwf.engines import RunOptions
from demwf.workflows import runs

from . import scenes

CASES = {f.__name__: f for f in scenes.IMPACTS + [scenes.open_close]}
CASES["rolling_cdt"] = lambda: scenes.rolling("cdt")
CASES["rolling_epsd2"] = lambda: scenes.rolling("epsd2")
CASES["staged_slide"] = scenes.staged_slide
CASES["rolling_cdt_tangential_reduce"] = lambda: scenes.rolling("cdt", tangential_reduce=True)
CASES["wall_sjkr2_cdt"] = lambda: scenes.wall_cohesive_rolling("cdt", "sjkr2")
CASES["wall_sjkr_epsd2"] = lambda: scenes.wall_cohesive_rolling("epsd2", "sjkr")
CASES["viscous_drop"] = scenes.viscous_drop


def _both(scene, tmp_path, **ref_options):
    return run_both(scene, tmp_path, reference=ref_options)


@pytest.mark.parametrize("case", sorted(CASES))
def test_sample_by_sample(case, tmp_path):
    lig, ref = _both(CASES[case](), tmp_path)
    c = compare(lig, ref)
    assert c["steps_equal"]
    assert c["max"] < 1e-6, c
    # the scene does something: the compared series are not trivially zero
    assert max(abs(ref.probe(n)["force"]).max() for n in ref.probe_names) > 0


def test_limit_force_and_tangential_reduce_act(tmp_path):
    """The options change the result (so the crossval cases above exercise them)."""
    with_lf = run_on("reference", scenes.normal_limit_force(), tmp_path / "lf").probe("p2")
    plain = scenes.two_spheres("x", [0.0, 0.0, -2.0], e=0.1)
    without = run_on("reference", plain, tmp_path / "plain").probe("p2")
    assert (without["force"][:, 2] < 0).any() and not (with_lf["force"][:, 2] < -1e-300).any()
    a = run_on("reference", scenes.rolling("cdt"), tmp_path / "a").probe("p2")["omega"]
    b = run_on("reference", scenes.rolling("cdt", tangential_reduce=True), tmp_path / "b").probe("p2")["omega"]
    assert np.abs(a - b).max() > 1e-3 * np.abs(a).max()


def test_stage_changes_take_effect(tmp_path):
    """In staged_slide the friction rise slows the slide harder and the tilted gravity speeds it up."""
    lig, _ = _both(scenes.staged_slide(), tmp_path)
    vx = lig.probe("p1")["velocity"][:, 0]
    st = lig.stage
    end = [np.nonzero(st == k)[0][-1] for k in range(3)]
    dv_slide = vx[0] - vx[end[0]]
    dv_grip = vx[end[0]] - vx[end[1]]
    assert dv_grip > 1.2 * dv_slide > 0  # measured 0.31 vs 0.21 m/s
    assert vx[end[2]] > vx[end[1]]


def test_open_close_recontacts(tmp_path):
    """The open-close scene really opens and closes its contact several times."""
    res = run_on("reference", scenes.open_close(), tmp_path / "oc")
    gap = (res.probe("p2")["position"][:, 2] - res.probe("p1")["position"][:, 2]) - 2 * scenes.R
    touching = gap < 0
    closings = int(np.sum(touching[1:] & ~touching[:-1]))
    assert closings >= 3


def test_stale_history_option_matters(tmp_path):
    """Zeroing history on separation (textbook) departs from LIGGGHTS in the open-close scene."""
    lig, ref = _both(scenes.open_close(), tmp_path, reset_history_on_separation=True)
    assert compare(lig, ref)["max"] > 1e-6


@pytest.mark.parametrize("name, overrides", [
    ("pair-tensile", {"restitution": "0.5", "cohesion": "sjkr"}),
    ("pair-tensile", {"restitution": "0.5", "gamma": "1e10"}),
    ("pair-shear", {"restitution": "0.5", "mu": "0.4"}),
])
def test_pair_experiments_interchangeable(name, overrides, tmp_path):
    exp = experiments.get(name)
    p = exp.resolve(overrides)
    a = runs.run_experiment(exp, p, engine="liggghts", root=tmp_path, options=RunOptions(progress=False))
    b = runs.run_experiment(exp, p, engine="reference", root=tmp_path, options=RunOptions(progress=False))
    assert a.path != b.path
    ra, rb = Result(a.path), Result(b.path)  # one reader for both
    assert ra.engine == "liggghts" and rb.engine == "reference"
    c = compare(ra, rb)
    assert c["steps_equal"] and c["max"] < 1e-6, c
    # every analysis gives the same numbers from either result
    for key, va in a.summary.items():
        if isinstance(va, float) and key not in ("wall_time", "compile_time", "setup_time", "prepare_time", "loop_time"):
            # error measures are round-off-sized numbers themselves: compare them absolutely
            tol = dict(abs=1e-9) if key.endswith("_rel_error") else dict(rel=1e-6, abs=1e-300)
            assert b.summary[key] == pytest.approx(va, **tol), key


def test_viscous_drag_is_the_analytic_decay(tmp_path):
    """Before the sphere lands, v_x decays as exp(-t c/m) under fix viscous (to first order in dt c/m), on both
    engines."""
    lig, ref = _both(scenes.viscous_drop(), tmp_path)
    sc = ref.scene
    m = float(ref.particles["mass"][0])
    for res in (lig, ref):
        vx = res.probe("p1")["velocity"][:, 0]
        t, st = res.time, res.stage
        airborne = np.cumsum(np.abs(ref.wall("floor")["force"][:, 2]) > 0) == 0
        drag = np.nonzero((st == 1) & airborne)[0]
        assert len(drag) > 50
        assert np.all(vx[st == 0] == 0.3)  # no drag before
        c = sc.stages[1].viscous_damping
        rate = -np.polyfit(t[drag], np.log(vx[drag]), 1)[0]
        # velocity Verlet with the half-step velocity decays at (c/m)(1 + dt c/(2m)) (measured +1.38 %)
        assert rate / (c / m) - 1 == pytest.approx(0.5 * sc.dt * c / m, rel=0.05)
    assert np.abs(ref.wall("floor")["force"][:, 2]).max() > 0  # it lands: drag and contact act together
