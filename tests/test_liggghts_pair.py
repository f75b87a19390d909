"""LIGGGHTS on E5/E6 against the analytic force laws (the issue's acceptance figures)."""

import json

import numpy as np
import pytest

from demwf import Result, experiments
from demwf.engines import RunOptions
from demwf.physics import analytic
from demwf.workflows import runs

SUB = 0.06  # LIGGGHTS needs e > 0.05; the source's 1e-4 is substituted


def _run(name, root, sub=SUB, **overrides):
    exp = experiments.get(name)
    return runs.run_experiment(exp, exp.resolve(overrides), root=root, options=RunOptions(substitute_restitution=sub, progress=False))


@pytest.mark.parametrize("sub", [0.06, 0.9])
@pytest.mark.parametrize("cohesion", ["sjkr", "sjkr2"])
@pytest.mark.parametrize("gamma", ["1e9", "5e9", "1e10"])
def test_tensile_pull_off_and_force_law(runs_root, cohesion, gamma, sub):
    out = _run("pair-tensile", runs_root, sub=sub, cohesion=cohesion, gamma=gamma)
    s = out.summary
    # every attached sample equals the force law plus LIGGGHTS' normal damping at the pulling speed
    assert s["force_law_max_rel_error"] < 1e-6
    assert s["attached_samples"] > 1000
    if sub == 0.9:
        # near-elastic damping: pull-off within 0.5 % of the quasi-static Hertz + cohesion value
        assert abs(s["pull_off_force_rel_error"]) < 5e-3
        assert abs(s["equilibrium_overlap_rel_error"]) < 1e-3
    else:
        # heavy damping resists the separation: the measured pull-off exceeds the quasi-static one
        # (by 1.9 % for the weakest bridge, sjkr at gamma 1e9: see docs/reports/validation.md)
        assert 0 < s["pull_off_force_rel_error"] < 2.5e-2
    # the substitution is recorded in the summary and in the result file
    assert s["substitutions"] == {"restitution": {"requested": [1e-4], "used": sub}}
    assert Result(out.path).substitutions == s["substitutions"]
    assert s["cohesion"] == cohesion


def test_tensile_force_law_check_can_fail(runs_root):
    """The 1e-6 check sees a wrong mass in the damping term (guards the comparison itself)."""
    from demwf.analysis import pair

    out = _run("pair-tensile", runs_root)
    res = Result(out.path)
    g = pair.geometry(res)
    law, ms, e = pair.pair_law_of(res)
    att = g["d"] > 0
    wrong = law.force(g["d"][att], vn=g["vn"][att], ms=2 * ms, e=e)
    rel = np.abs(g["Fn"][att] - wrong) / np.abs(wrong)
    assert rel[np.abs(wrong) > 1e-3 * np.abs(wrong).max()].max() > 1e-6


@pytest.mark.parametrize("mu", ["1e-4", "0.2", "0.4", "0.6"])
def test_shear_stiffness_and_plateau(runs_root, mu):
    s = _run("pair-shear", runs_root, mu=mu).summary
    assert s["friction"] == float(mu)
    assert abs(s["tangential_stiffness_rel_error"]) < 1e-2
    assert abs(s["plateau_rel_error"]) < 1e-2
    # and the plateau is mu times the Hertz force at the held overlap (no cohesion in the cap)
    exp = experiments.get("pair-shear")
    law = experiments.pair_common.pair_law(exp.resolve())
    fn = float(analytic.hertz_force(s["held_overlap"], law.Es, law.Rs))
    assert s["shear_plateau_force"] == pytest.approx(float(mu) * fn, rel=1e-2)


def test_substitution_effect_is_small(runs_root):
    """Measured for the docs: e = 0.06 vs 0.9 on LIGGGHTS, and the analytic law at the source's 1e-4."""
    a = _run("pair-tensile", runs_root, sub=0.06).summary
    b = _run("pair-tensile", runs_root, sub=0.9).summary
    assert a["run_dir"] != b["run_dir"]
    rel = abs(a["pull_off_force"] - b["pull_off_force"]) / b["pull_off_force"]
    assert 0 < rel < 1e-4
    # the source's e = 1e-4: evaluate LIGGGHTS' law (verified above to 1e-6) with that damping
    from demwf.analysis import pair

    res = Result(a["run_dir"])
    g = pair.geometry(res)
    law, ms, _ = pair.pair_law_of(res)
    att = g["d"] > 0
    f_src = -law.force(g["d"][att], vn=g["vn"][att], ms=ms, e=1e-4).min()
    assert abs(a["pull_off_force"] - f_src) / f_src < 1e-4


def test_restitution_below_liggghts_range_is_a_clear_error(runs_root):
    from demwf import InputError

    with pytest.raises(InputError, match=r"restitution = 0.0001: LIGGGHTS 3.8.0 requires 0.05 < e <= 1"):
        _run("pair-tensile", runs_root, sub=None)
    assert not runs_root.exists()


def test_rerun_reuses_and_force_keeps_old(runs_root):
    first = _run("pair-tensile", runs_root)
    again = _run("pair-tensile", runs_root)
    assert again.reused and again.path == first.path
    exp = experiments.get("pair-tensile")
    forced = runs.run_experiment(exp, exp.resolve(), root=runs_root, force=True, options=RunOptions(substitute_restitution=SUB, progress=False))
    assert not forced.reused and forced.path == first.path
    olds = list(first.path.parent.glob(first.path.name + ".old-*"))
    assert len(olds) == 1 and (olds[0] / "result.h5").exists()
    assert json.loads((olds[0] / "summary.json").read_text())["hash"] == first.summary["hash"]
