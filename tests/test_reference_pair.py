"""Reference engine on E5 where LIGGGHTS cannot go: the doubled-overlap area and the source's e = 1e-4."""

import pytest

from demwf import InputError, experiments
from demwf.engines import RunOptions
from demwf.workflows import runs


def _run(root, engine="reference", **kw):
    exp = experiments.get("pair-tensile")
    return runs.run_experiment(exp, exp.resolve({k: str(v) for k, v in kw.items()}), engine=engine, root=root,
                               options=RunOptions(progress=False)).summary


@pytest.mark.parametrize("gamma", [1e9, 1e10])
def test_doubled_area_against_analytic(tmp_path, gamma):
    s = _run(tmp_path, cohesion="doubled", gamma=gamma, restitution=0.9)
    assert s["cohesion"] == "doubled"
    assert s["force_law_max_rel_error"] < 1e-6
    assert abs(s["pull_off_force_rel_error"]) < 5e-3
    assert abs(s["equilibrium_overlap_rel_error"]) < 1e-3


def test_source_restitution_runs_on_the_reference_engine(tmp_path):
    s = _run(tmp_path, restitution=1e-4)
    assert s["substitutions"] == {}
    assert s["force_law_max_rel_error"] < 1e-6
    # the damped law at e = 1e-4 puts the pull-off 8.6e-5 above the quasi-static value (docs/reports/validation.md)
    assert s["pull_off_force_rel_error"] == pytest.approx(8.63e-5, rel=0.05)


def test_liggghts_refuses_the_doubled_area(tmp_path):
    with pytest.raises(InputError, match="contact.cohesion = 'doubled'"):
        _run(tmp_path, engine="liggghts", cohesion="doubled", restitution=0.5)
