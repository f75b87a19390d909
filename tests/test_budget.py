"""The numerical error budget: Richardson arithmetic against planted orders, and `demwf run --error-budget`
against a brute-force finer run."""

import json
import math
import subprocess
import sys

import pytest

from demwf import experiments
from demwf.analysis import convergence
from demwf.engines import RunOptions
from demwf.workflows import budget, runs


@pytest.mark.parametrize("p", [1.0, 1.5, 2.0, 4.0])
def test_planted_order_is_recovered_with_the_exact_error(p):
    f_star, C, h = 3.7, -0.8, 0.1
    f = [f_star + C * (h / 2**k) ** p for k in range(3)]
    e = convergence.estimate(f, 2.0)
    assert e["method"] == "richardson" and e["observed_order"] == pytest.approx(p, rel=1e-9)
    assert e["extrapolated"] == pytest.approx(f_star, rel=1e-12)
    assert e["error"] == pytest.approx(C * h**p, rel=1e-9)  # the setting's own error, signed
    assert e["gci"] == pytest.approx(1.25 * abs(C * h**p) / abs(f[0]), rel=1e-9)
    two = convergence.estimate(f[:2], 2.0, order=p)  # one refinement, the formal order
    assert two["method"] == "richardson-assumed" and two["error"] == pytest.approx(C * h**p, rel=1e-9)
    assert two["gci"] == pytest.approx(3.0 * abs(C * h**p) / abs(f[0]), rel=1e-9)
    wrong = convergence.estimate(f[:2], 2.0, order=2 * p)  # a wrong formal order gives a wrong estimate
    assert abs(wrong["error"] / (C * h**p) - 1) > 0.05


def test_what_is_not_convergence_is_not_fitted():
    assert convergence.estimate([1.0, 1.1, 0.95])["method"] == "not-asymptotic"  # oscillating
    e = convergence.estimate([1.0, 1.01, 1.03])  # diverging: order < 0
    assert e["method"] == "not-asymptotic" and e["error"] == pytest.approx(0.02)
    e = convergence.estimate([2.0, 2.0 + 1e-14, 2.0])  # round-off: the knob does not move it
    assert e["method"] == "converged" and e["error"] == 0
    e = convergence.estimate([1.0, 1.004, 1.001], noise=0.01)  # below the replicate scatter
    assert e["method"] == "noise" and e["error"] == 0.01
    assert convergence.estimate([1.0, math.nan, 1.0])["method"] == "unavailable"
    assert convergence.estimate([1.0, 1.1])["method"] == "unavailable"  # two levels, no formal order
    assert convergence.combined([3.0, math.nan, 4.0]) == pytest.approx(5.0)


def test_pair_tensile_budget_against_a_run_eight_times_finer(tmp_path):
    """The loading speed of E5 is a first-order knob (the damping force grows with it); the budget measures
    order 1.00, and its predicted error of the setting agrees within a factor 2 with the difference to a run at
    an eighth of the speed.  Both spheres are driven, so the step does not move the curve: 'converged'."""
    exp = experiments.get("pair-tensile")
    rep = budget.run(exp, "reference", {}, None, 3, str(tmp_path), progress=False)
    e = rep["budget"]["velocity"]["pull_off_force"]
    assert e["method"] == "richardson" and e["observed_order"] == pytest.approx(1.0, abs=0.05)
    assert rep["budget"]["dt_fraction"]["pull_off_force"]["method"] == "converged"
    v8 = exp.param("velocity").default / 8
    fine = runs.run_experiment(exp, exp.resolve({"velocity": str(v8)}), engine="reference", root=str(tmp_path),
                               options=RunOptions(progress=False)).summary["pull_off_force"]
    brute = rep["values"]["pull_off_force"] - fine
    assert 0.5 < e["error"] / brute < 2.0
    assert rep["summary"]["pull_off_force_error_numerical"] == pytest.approx(abs(e["error"]))
    saved = json.loads((tmp_path / "budgets" / rep["dir"].split("/")[-1] / "budget.json").read_text())
    assert saved["summary"] == pytest.approx(rep["summary"], nan_ok=True)
    shown = subprocess.run([sys.executable, "-m", "demwf.cli", "show", rep["dir"]], capture_output=True, text=True)
    assert shown.returncode == 0 and "numerical error budget" in shown.stdout and "richardson" in shown.stdout


@pytest.mark.parametrize("args,words", [
    (["pair-tensile", "--error-budget", "speed"], "--error-budget speed: not a knob of pair-tensile; allowed"),
    (["pair-tensile", "--error-budget", "velocity", "--levels", "2"], "knob velocity of pair-tensile has no formal"),
    (["pair-tensile", "--error-budget", "--levels", "4"], "--levels = 4: allowed values 2"),
    (["pour", "--error-budget"], "--error-budget: pour declares no accuracy knobs"),
])
def test_bad_budget_requests_fail_in_one_line(tmp_path, args, words):
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "run", *args, "--engine", "reference", "--runs",
                        str(tmp_path)], capture_output=True, text=True)
    assert p.returncode == 2 and words in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len([ln for ln in p.stderr.splitlines() if ln.strip()]) == 1
