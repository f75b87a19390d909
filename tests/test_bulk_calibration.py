"""Level 2 of the calibration (demwf.workflows.bulk) on a cheap stand-in for the beam: pair-tensile's bridge
strength as the bulk target, gamma free over a range whose top fails (an equilibrium overlap above 0.5 r).

Synthetic recovery: the target is the run at gamma = 5e9 J/m^3, so the fit must find 5e9 (within 1 %) with an
interval around it; the failed evaluations are recorded with their reason and left out; the left-out key
(the tangent stiffness) is predicted at the best set and checked against its run; a second call with a larger
budget resumes (no finished evaluation repeated); bad requests are one line."""

import pandas as pd
import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.workflows import bulk, runs
from demwf.workflows.calibration import Target

TRUE = 5e9


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    root = tmp_path_factory.mktemp("bulk")
    exp = experiments.get("pair-tensile")
    truth = runs.run_experiment(exp, exp.resolve({"gamma": str(TRUE)}), "reference", root=root,
                                options=RunOptions(progress=False)).summary
    problem = bulk.BulkProblem("pair-tensile", [Target("bridge_strength", truth["bridge_strength"], 0.01)],
                               [bulk.Free("gamma", 1e9, 1e11)], validate="tangent_stiffness")
    rep, out = bulk.calibrate(problem, "reference", root, workers=2, budget=12, progress=False)
    return root, problem, truth, rep, out


def test_the_true_gamma_is_recovered_with_its_interval(calibrated):
    _, _, truth, rep, _ = calibrated
    assert rep["best"]["gamma"] == pytest.approx(TRUE, rel=1e-2)
    lo, hi = rep["intervals_95"]["gamma"]
    assert lo <= TRUE <= hi
    t = rep["targets"][0]
    assert t["reached"] and t["simulated"] == pytest.approx(truth["bridge_strength"], rel=1e-2)
    v = rep["validation"]
    assert v["simulated"] == pytest.approx(truth["tangent_stiffness"], rel=2e-2)
    assert abs(v["rel_difference"]) < 2e-2


def test_failures_are_recorded_and_left_out(calibrated):
    _, _, _, rep, out = calibrated
    table = pd.read_csv(out / "evaluations.csv")
    assert len(table) == 12 and rep["evaluations"] == 12
    bad = table[table["status"] == "failed"]
    assert len(bad) >= 1 and (bad["gamma"] > 4.1e10).all()
    assert bad["reason"].str.contains("equilibrium overlap").all()
    assert rep["finished"] == (table["status"] == "ok").sum()
    for f in ("calibration.json", "calibrated.toml", "evaluations.parquet", "residuals.png", "traces.png",
              "slice_gamma.png", "predicted_vs_simulated.png"):
        assert (out / f).exists(), f
    assert 'gamma = "' in (out / "calibrated.toml").read_text()


def test_a_second_call_resumes(calibrated):
    root, problem, _, _, out = calibrated
    before = pd.read_csv(out / "evaluations.csv")
    rep, out2 = bulk.calibrate(problem, "reference", root, workers=1, budget=14, progress=False)
    after = pd.read_csv(out2 / "evaluations.csv")
    assert out2 == out and len(after) == 14
    pd.testing.assert_frame_equal(after.iloc[:12].reset_index(drop=True), before)  # nothing repeated
    assert set(after.iloc[12:]["kind"]) == {"surrogate"}


@pytest.mark.parametrize("build, words", [
    (lambda: bulk.BulkProblem("pair-tensile", [Target("bridge_strength", 4e7)], [bulk.Free("gamma", 1e10, 1e9)]),
     "allowed 0 < LO < HI"),
    (lambda: bulk.BulkProblem("pair-tensile", [Target("bridge_strength", 4e7)], [bulk.Free("gama", 1e9, 1e10)]),
     "--free gama: not a parameter of pair-tensile"),
    (lambda: bulk.BulkProblem("pair-tensile", [Target("flexural_modulus", 4e7)], [bulk.Free("gamma", 1e9, 1e10)]),
     "--target flexural_modulus: not a summary key pair-tensile reports"),
    (lambda: bulk.BulkProblem("pair-tensile", [], [bulk.Free("gamma", 1e9, 1e10)]), "at least one --target"),
])
def test_bad_requests_are_one_line(build, words):
    with pytest.raises(InputError, match=words):
        build()


def test_another_seed_is_another_calibration():
    """The seed sets the start design and the candidates, so it names the directory: three starts are three
    calibrations (before, seeds 2 and 3 reused seed 1's directory and report); seed 0 keeps its old name."""
    problem = bulk.BulkProblem("pair-tensile", [Target("bridge_strength", 4e7)], [bulk.Free("gamma", 1e9, 1e10)])
    names = {problem.hash(s) for s in (0, 1, 2, 3)}
    assert len(names) == 4 and problem.hash(2) == problem.hash(2)
