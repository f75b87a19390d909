"""The model extensions of issue 27 against their analytic effect on the pair curves.

- cohesion radius r_c: cohesion between spheres of radius r_c at the same centres (PairLaw's cohesion offset);
- tangential scale s_t: the Mindlin stiffness times s_t, the Coulomb cap unchanged.

Each is neutral by default (the scene, and so the run hash, is the one without it: tests/test_run_hashes.py),
runs on the reference engine's block kernel, and is refused in one line where it cannot run.
"""

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.workflows import runs

R = 1e-6


def _run(name, root, **params):
    exp = experiments.get(name)
    return runs.run_experiment(exp, exp.resolve(params), "reference", root=root,
                               options=RunOptions(progress=False)).summary


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    root = tmp_path_factory.mktemp("plain")
    return _run("pair-tensile", root), _run("pair-shear", root)


@pytest.mark.parametrize("ratio", [0.99996, 0.9999])
def test_cohesion_radius_against_analytic(tmp_path, plain, ratio):
    s = _run("pair-tensile", tmp_path, r_cohesion=ratio * R)
    for key in ("pull_off_force", "equilibrium_overlap", "tangent_stiffness"):
        assert abs(s[f"{key}_rel_error"]) < 3e-4, (key, s[f"{key}_rel_error"])
    assert s["force_law_max_rel_error"] < 1e-9  # the recorded force against the extended law, sample by sample
    # the cohesion radius lowers the strength more than the modulus (it moves them apart: not a gamma rescaling)
    dF = s["pull_off_force"] / plain[0]["pull_off_force"]
    dk = s["tangent_stiffness"] / plain[0]["tangent_stiffness"]
    assert dF < dk < 1.0


def test_tangential_scale_against_analytic(tmp_path, plain):
    s = _run("pair-shear", tmp_path, tangential_scale=0.3)
    assert abs(s["tangential_stiffness_rel_error"]) < 1e-3
    assert s["tangential_stiffness"] / plain[1]["tangential_stiffness"] == pytest.approx(0.3, rel=1e-3)
    assert abs(s["plateau_rel_error"]) < 1e-3  # the plateau is still the Coulomb limit


def test_neutral_values_are_the_plain_scene():
    exp = experiments.get("pair-tensile")
    a = runs.build(exp, exp.resolve())
    b = runs.build(exp, exp.resolve({"r_cohesion": R, "tangential_scale": 1.0}))
    assert a.to_json() == b.to_json()
    assert "cohesion_radius_ratio" not in a.to_json()


@pytest.mark.parametrize("param,value,match", [
    ("r_cohesion", 0.9999 * R, "interactions.cohesion_radius_ratio = .*LIGGGHTS 3.8.0 has no such setting"),
    ("tangential_scale", 0.5, "interactions.tangential_scale = .*LIGGGHTS 3.8.0 has no such setting"),
])
def test_liggghts_refuses_in_one_line(tmp_path, param, value, match):
    exp = experiments.get("pair-tensile")
    with pytest.raises(InputError, match=match) as info:
        runs.run_experiment(exp, exp.resolve({param: value}), "liggghts", root=tmp_path,
                            options=RunOptions(progress=False, substitute_restitution=0.06))
    assert "\n" not in str(info.value) and not list(tmp_path.iterdir())


def test_bad_values_are_one_line(tmp_path):
    exp = experiments.get("pair-tensile")
    with pytest.raises(InputError, match=r"r_cohesion = 2e-06 m: allowed range \(0, 1e-06\] m"):
        runs.build(exp, exp.resolve({"r_cohesion": 2 * R}))
    with pytest.raises(InputError, match="kernel = 'scalar': cohesion_radius_ratio runs on the 'block' kernel"):
        runs.run_experiment(exp, exp.resolve({"r_cohesion": 0.9999 * R}), "reference", root=tmp_path,
                            options=RunOptions(progress=False, kernel="scalar"))
    scene = runs.build(exp, exp.resolve({"r_cohesion": 0.9999 * R}))
    with pytest.raises(InputError, match="needs contact.cohesion = 'sjkr2'"):
        scene.replace(contact=dict(scene.header()["contact"], cohesion="sjkr"))
