"""Level 0 and level 1 of the calibration (issue 27): the closed form, its identifiability table confirmed by the
Jacobian, synthetic recovery from 3 starts, one-line refusals, and `demwf calibrate pair` end to end with its
verification runs, its calibrated.toml, and a second call that reuses everything."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from demwf import experiments
from demwf.errors import InputError
from demwf.physics import composition, pair_targets
from demwf.workflows import calibration as cal

BASE = experiments.get("pair-shear").resolve()
FOUR = ["gamma", "r_cohesion", "tangential_scale", "mu"]


def _targets(p, unc=0.05):
    return [cal.Target(k, v, unc) for k, v in pair_targets.predict(p).items()]


def test_closed_form_equals_the_pair_law_summary():
    """The closed form's bridge modulus and strength are the pair law's tangent stiffness and pull-off force
    through l/A, and the locked strength formula is the predicted strength at r_c = r."""
    law = pair_targets.law_of(BASE)
    length, A = pair_targets.geometry(BASE)
    got = pair_targets.predict(BASE)
    assert got["bridge_modulus"] == pytest.approx(law.tangent_stiffness() * length / A, rel=1e-12)
    assert got["bridge_modulus"] == pytest.approx(0.4 * BASE["gamma"], rel=1e-9)  # k = pi r gamma, l/A = 0.4/(pi r)
    locked = pair_targets.locked_strength(BASE, got["bridge_modulus"])
    assert locked == pytest.approx(got["bridge_strength"], rel=1e-9)
    ratio = got["bridge_shear_modulus"] / got["bridge_modulus"]
    assert ratio == pytest.approx(pair_targets.shear_ratio(BASE), rel=1e-9)
    assert got["shear_strength"] / got["bridge_strength"] == pytest.approx(27 * BASE["mu"] / 4, rel=1e-9)


def test_jacobian_confirms_the_exponent_table():
    """At r_c = r, the level-1 Jacobian in log coordinates (times each target's uncertainty) is the level-0
    table of exponents, to 1e-5."""
    free = ["gamma", "shear_modulus", "tangential_scale", "mu"]
    problem = cal.PairProblem(_targets(BASE), free, BASE)
    J = problem.jacobian(problem.to_coordinates(BASE)) * 0.05
    table = np.array([[pair_targets.EXPONENTS[t][f] for f in free] for t in pair_targets.TARGETS])
    assert np.abs(J - table).max() < 1e-5


def test_locked_pair_shows_as_a_vanishing_singular_value():
    """Free gamma and tangential_scale against bridge_modulus and bridge_strength: the tangential scale moves
    neither, one singular value vanishes and the unidentified direction is the tangential scale; a strength
    off the locked value is unreachable, and the reason names the lock."""
    E_b = pair_targets.predict(BASE)["bridge_modulus"]
    targets = [cal.Target("bridge_modulus", E_b), cal.Target("bridge_strength", 0.5 * pair_targets.predict(BASE)[
        "bridge_strength"])]
    problem = cal.PairProblem(targets, ["gamma", "tangential_scale"], BASE)
    rep = cal.calibrate(problem)
    s = rep["singular_values"]
    assert rep["rank"] == 1 and s[-1] < 1e-6 * s[0]
    assert "tangential_scale" in rep["unidentified"][0]["direction"]
    assert "implies a strength of" in rep["unreachable"]["bridge_strength"]


def test_modulus_ceiling_of_the_hertz_stiffness():
    """At the realistic composition (55 % ceramic, 45 % polymer, Z = 8) and E4's particle (G = 9e10 Pa), PMMA's
    3 GPa needs an overlap far beyond 0.5 r: the ceiling is Kh sqrt(0.5 r) l / (2 A), the calibration leaves
    the modulus unreached and its reason names the overlap, not the locked strength."""
    p = {**BASE, "shear_modulus": 9e10, "ceramic_fraction": 0.55, "polymer_fraction": 0.45, "coordination": 8}
    top = pair_targets.modulus_ceiling(p)
    law = pair_targets.law_of({**p, "gamma": top["gamma"]})
    assert law.equilibrium_overlap() == pytest.approx(0.5 * p["radius"], rel=1e-9)
    length, A = pair_targets.geometry(p)
    kh = 4.0 / 3.0 * law.Es * math.sqrt(law.Rs)
    assert top["bridge_modulus"] == pytest.approx(kh * math.sqrt(0.5 * p["radius"]) * length / (2 * A), rel=1e-9)
    assert pair_targets.overlap_for_modulus(p, top["bridge_modulus"]) == pytest.approx(0.5, rel=1e-9)
    targets = [cal.Target("bridge_modulus", 3e9, 0.08), cal.Target("bridge_strength", 70e6, 0.1)]
    rep = cal.calibrate(cal.PairProblem(targets, ["gamma"], p))
    why = rep["unreachable"]["bridge_modulus"]
    assert "needs an equilibrium overlap of 2.38 r" in why and "at most 1.374e+09 Pa" in why


@pytest.mark.parametrize("true", [
    dict(gamma=7e9, offset=0.08, tangential_scale=0.2, mu=0.15),
    dict(gamma=3e9, offset=0.02, tangential_scale=1.5, mu=0.4),
])
def test_synthetic_recovery_from_three_starts(true):
    p = dict(BASE, gamma=true["gamma"], tangential_scale=true["tangential_scale"], mu=true["mu"])
    d0 = pair_targets.law_of(p).equilibrium_overlap()
    p["r_cohesion"] = BASE["radius"] - 0.5 * true["offset"] * d0
    problem = cal.PairProblem(_targets(p), FOUR, BASE)
    rep = cal.calibrate(problem, 3)
    for st in rep["starts"]:  # every start, not only the best
        for f in FOUR:
            if f == "r_cohesion":
                assert (BASE["radius"] - st["params"][f]) == pytest.approx(BASE["radius"] - p[f], rel=1e-2)
            else:
                assert st["params"][f] == pytest.approx(p[f], rel=1e-2), (f, st)
    assert rep["rank"] == 4 and not rep["unreachable"]
    for f, (lo, hi) in rep["intervals_95"].items():
        assert lo <= p[f] <= hi


def test_composition_geometry():
    g = composition.bridge_geometry(1e-6, 0.5, 0.1, 6)
    assert g["l_bridge"] == pytest.approx(2e-6 * ((0.64 / 0.5) ** (1 / 3) - 1))
    assert g["A_bridge"] * g["l_bridge"] == pytest.approx(8 * math.pi * 1e-18 * 0.1 / (3 * 0.5 * 6))
    assert g["sensitivity"]["A_bridge"]["polymer_fraction"] == 1.0 and not g["capped"]
    assert composition.bridge_geometry(1e-6, 0.55, 0.4, 6)["excess_polymer"] > 0.5  # a matrix, not necks
    p = dict(BASE, ceramic_fraction=0.5, polymer_fraction=0.1, coordination=6)
    assert pair_targets.geometry(p) == (g["l_bridge"], g["A_bridge"])
    with pytest.raises(InputError, match="ceramic_fraction = 0.7: allowed range"):
        composition.bridge_geometry(1e-6, 0.7, 0.1, 6)
    with pytest.raises(InputError, match="coordination: needed with"):
        pair_targets.geometry(dict(BASE, ceramic_fraction=0.5, polymer_fraction=0.1))


@pytest.mark.parametrize("args,match", [
    (["--target", "bridge_stiffness=3e9", "--free", "gamma"], "unknown target"),
    (["--target", "bridge_modulus=0", "--free", "gamma"], r"allowed range \(0, inf\)"),
    (["--target", "bridge_modulus=-3e9", "--free", "gamma"], r"allowed range \(0, inf\)"),
    (["--target", "bridge_modulus=3e9", "--free", "mu"], "none of the free parameters .* moves it"),
    (["--target", "bridge_modulus=3e9", "--free", "gamma,omega"], "unknown free parameter"),
    (["--target", "bridge_modulus=3e9", "--free", "gamma", "--bound", "gamma=5e9:1e9"], "lower bound must be below"),
    (["--target", "bridge_modulus=3e9", "--free", "gamma", "--bound", "gamma=1e20:1e21"], "infeasible bound"),
])
def test_bad_input_is_one_line(tmp_path, args, match):
    out = subprocess.run([sys.executable, "-m", "demwf.cli", "calibrate", "pair", *args, "--runs", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert __import__("re").search(match, out.stderr), out.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_calibrate_pair_end_to_end(tmp_path):
    """The PMMA targets with a bridge cross-section that makes them consistent (A = 0.698 pi (r/2)^2, what
    the unreachable report of the default geometry asks for): every target reached in closed form, the
    verification runs within 1 % of the targets, calibrated.toml runs as it was fitted, and a second call
    reuses the calibration."""
    args = [sys.executable, "-m", "demwf.cli", "calibrate", "pair", "--target", "bridge_modulus=3e9+-0.25e9",
            "--target", "bridge_strength=70e6+-7e6", "--target", "bridge_shear_modulus=1.1e9+-10%",
            "--target", "shear_strength=55e6+-10%", "--free", ",".join(FOUR), "--set", "A_bridge=5.4844e-13",
            "--runs", str(tmp_path), "--json"]
    out = subprocess.run(args, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert not rep["unreachable"] and not rep["reused"]
    assert all(abs(v) < 1e-3 for v in rep["fit"]["residuals"].values())
    assert all(abs(v) < 1e-2 for v in rep["verification"]["rel_error_to_target"].values())
    d = tmp_path / "calibrations" / "pair" / rep["hash"]
    for f in ("calibration.json", "evaluations.csv", "evaluations.parquet", "calibrated.toml", "profiles.csv",
              "residuals.png", "traces.png", "predicted_vs_simulated.png", "profile_gamma.png"):
        assert (d / f).exists(), f
    run = subprocess.run([sys.executable, "-m", "demwf.cli", "run", "pair-tensile", "--engine", "reference",
                          "--params", str(d / "calibrated.toml"), "--runs", str(tmp_path), "--json"],
                         capture_output=True, text=True)
    s = json.loads(run.stdout)
    assert s["reused"] and s["run_dir"] == rep["verification"]["run_dirs"]["pair-tensile"]
    again = json.loads(subprocess.run(args, capture_output=True, text=True).stdout)
    assert again["reused"] and again["fit"] == rep["fit"]
