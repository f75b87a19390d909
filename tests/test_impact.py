"""Chung & Ooi (2011) impact tests 1-4 on both engines, against Hertz theory and rigid-body limits.

Parameters (after Chung & Ooi 2011): test 1 glass spheres (E = 4.8e10 Pa,
nu = 0.2, rho = 2800 kg/m^3, R = 0.01 m), 10 m/s relative speed; test 2
aluminium alloy (7.0e10, 0.33, 2699) and magnesium alloy (4.5e10, 0.35, 1800)
spheres, R = 0.1 m, 0.2 m/s onto a rigid plane (E_plane = 1000 E); test 3
the glass sphere on the rigid plane with input restitution 0.1-0.9; test 4
alumina (3.8e11, 0.23, 4000), R = 2.5e-3 m, 3.9 m/s, mu = 0.092, at
incidence angles 5-80 deg.
"""

import math

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

GLASS = {"youngs_modulus": "4.8e10", "poisson": "0.2", "density": "2800", "radius": "0.01"}
AL = {"youngs_modulus": "7e10", "poisson": "0.33", "density": "2699", "radius": "0.1"}
MG = {"youngs_modulus": "4.5e10", "poisson": "0.35", "density": "1800", "radius": "0.1"}
ALUMINA = {"youngs_modulus": "3.8e11", "poisson": "0.23", "density": "4000", "radius": "2.5e-3"}
ENGINES = ["liggghts", "reference"]


def _run(root, engine, **kw):
    exp = experiments.get("impact")
    p = exp.resolve({k: str(v) for k, v in kw.items()})
    return runs.run_experiment(exp, p, engine=engine, root=root, options=RunOptions(progress=False)).summary


def _rigid(mat):
    return dict(mat, wall="true", wall_youngs_modulus=str(1000 * float(mat["youngs_modulus"])),
                wall_poisson=mat["poisson"])


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", ["test1-glass-pair", "test2-al-plane", "test2-mg-plane"])
def test_elastic_hertz(tmp_path, engine, case):
    kw = {"test1-glass-pair": dict(GLASS, velocity=10.0),
          "test2-al-plane": dict(_rigid(AL), velocity=0.2),
          "test2-mg-plane": dict(_rigid(MG), velocity=0.2)}[case]
    s = _run(tmp_path, engine, **kw)
    for key in ("max_force", "max_overlap", "contact_time"):
        assert abs(s[f"{key}_rel_error"]) < 0.01, (key, s[f"{key}_rel_error"])
    assert s["restitution_normal"] == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("e", [0.1, 0.3, 0.5, 0.7, 0.9])
def test_restitution_engines_agree(tmp_path, e):
    """Test 3: measured normal restitution against the input of the log-based damping law."""
    a = _run(tmp_path, "liggghts", **_rigid(GLASS), velocity=3.9, restitution=e)
    b = _run(tmp_path, "reference", **_rigid(GLASS), velocity=3.9, restitution=e)
    assert b["restitution_normal"] == pytest.approx(a["restitution_normal"], rel=1e-6)
    # the Hertz + (Tsuji-type) damping with beta(e) from the linear-spring formula returns
    # a restitution close to, but not equal to, e: 1.4e-3 below it at e = 0.1 (table in docs)
    assert abs(a["restitution_normal"] - e) < 5e-3


@pytest.mark.parametrize("angle", [5, 20, 40, 60, 80])
def test_oblique_rigid_body_limits(tmp_path, angle):
    """Test 4: in gross sliding (tan a > 3.5 mu (1 + e)) rigid-body theory is exact."""
    kw = dict(_rigid(ALUMINA), velocity=3.9, mu=0.092, restitution=0.98, angle=angle)
    a = _run(tmp_path, "liggghts", **kw)
    b = _run(tmp_path, "reference", **kw)
    for key in ("restitution_tangential", "rebound_angle", "spin_after", "restitution_normal"):
        assert b[key] == pytest.approx(a[key], rel=1e-6), key
    en = a["restitution_normal"]
    mu = 0.092
    ta = math.tan(math.radians(angle))
    if ta > 3.5 * mu * (1 + en):
        et = 1 - mu * (1 + en) / ta
        assert a["restitution_tangential"] == pytest.approx(et, rel=2e-3)
        assert math.tan(math.radians(a["rebound_angle"])) == pytest.approx(ta * et / en, rel=2e-3)
    else:
        # sticking ends in rolling: between the rigid-body 5/7 and full reversal by tangential compliance
        assert -1.0 < a["restitution_tangential"] < 1.0


#: Hertz figures of the published tests 1 and 2 (contact time [s], peak force [N], peak overlap [m]) to the
#: three digits they are quoted with; derived from Hertz theory with each case's published parameters and
#: matching the paper's curves as digitised in PySPH's chung_test_1/2 data (origin: docs/reports/reference-engine.md)
PUBLISHED_HERTZ = {"test1-glass": (40.4e-6, 10.7e3, 274e-6), "test1-limestone": (54.2e-6, 7.11e3, 368e-6),
                   "test2-al-alloy": (732e-6, 11.4e3, 49.7e-6), "test2-mg-alloy": (768e-6, 7.23e3, 52.1e-6)}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("case", list(experiments.get("impact").param("case").choices[1:]))
def test_cases_by_name(tmp_path, engine, case):
    extra = {"test4-alumina": {"angle": 60}, "test4-al-alloy": {"angle": 60}}.get(case, {})
    s = _run(tmp_path, engine, case=case, **extra)
    for key in ("max_force", "max_overlap", "contact_time"):
        if not extra:
            assert abs(s[f"{key}_rel_error"]) < 2e-3, (key, s[f"{key}_rel_error"])
    if case in PUBLISHED_HERTZ:
        tc, fmax, dmax = PUBLISHED_HERTZ[case]
        assert s["contact_time"] == pytest.approx(tc, rel=2e-3)
        assert s["max_force"] == pytest.approx(fmax, rel=5e-3)
        assert s["max_overlap"] == pytest.approx(dmax, rel=2e-3)
    if extra:  # test 4 at 60 deg: gross sliding, rigid-body theory exact
        assert s["gross_sliding"]
        for key in ("restitution_tangential", "spin_after", "rebound_angle_contact"):
            assert s[key] == pytest.approx(s[f"analytic_{key}"], rel=3e-3), key


def test_a_given_parameter_wins_over_the_case():
    from demwf.experiments import impact

    exp = experiments.get("impact")
    sc = runs.build(exp, exp.resolve({"case": "test2-al-alloy", "velocity": "0.4"}))
    assert sc.particles.velocity[0][2] == pytest.approx(-0.4)
    assert sc.materials[1].youngs_modulus == impact.RIGID * 7.0e10
    free = runs.build(exp, exp.resolve({}))  # no case: the free defaults, plane-free pair at 10 m/s
    assert len(free.walls) == 0 and free.particles.velocity[1][2] == pytest.approx(-5.0)
