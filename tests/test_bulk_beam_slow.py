"""Level 2 of the calibration on a beam (slow: about 4 minutes per start on one core; `pytest -m slow
tests/test_bulk_beam_slow.py`).

Synthetic recovery on the stored 100-sphere strip (tests/data/strip, bent over a 12 um span to 0.2 um of indenter
travel, epsd2): the target is the chord modulus of the run at rolling_friction = 1e-3, where it is most sensitive
(3.79 GPa at 1e-4, 4.93 at 1e-3, 5.69 from 3e-3 on: the rolling spring's stiffness takes over once the torque
cap is out of reach).  From three starts (design seeds 1-3), each calibration finds it within 5 % with a 95 %
interval that holds it, its run within 2 % of the target, and predicts the left-out flexural strength within
1 % (measured 2026-12-23: 1.004e-3, 1.006e-3 and 1.026e-3, 12 evaluations each: docs/calibration.md).  A 5 %
error in the rolling friction is 1 % in the chord modulus here, against the 12.6 % scatter of E4's beams."""

from pathlib import Path

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import bulk, runs
from demwf.workflows.calibration import Target

STRIP = str(Path(__file__).resolve().parent / "data" / "strip")
FIXED = {"specimen": STRIP, "span": "1.2e-5", "depth": "2e-7"}
TRUE = 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_strip_rolling_friction_is_recovered(tmp_path_factory, seed):
    root = tmp_path_factory.getbasetemp() / "strip-calibration"
    exp = experiments.get("bend-3pt")
    truth = runs.run_experiment(exp, exp.resolve({**FIXED, "rolling_friction": str(TRUE)}), "reference",
                                root=root, options=RunOptions(progress=False)).summary
    problem = bulk.BulkProblem("bend-3pt", [Target("flexural_modulus_chord", truth["flexural_modulus_chord"], 0.02)],
                               [bulk.Free("rolling_friction", 1e-5, 1e-1)], fixed=FIXED, validate="flexural_strength")
    rep, _ = bulk.calibrate(problem, "reference", root, workers=1, budget=12, seed=seed, progress=False)
    best = rep["best"]["rolling_friction"]
    lo, hi = rep["intervals_95"]["rolling_friction"]
    assert best == pytest.approx(TRUE, rel=0.05) and lo <= TRUE <= hi
    t = rep["targets"][0]
    assert t["reached"] and abs(t["simulated"] / t["target"] - 1) < 0.02
    assert abs(rep["validation"]["rel_difference"]) < 0.01
    assert not rep["failures"]
