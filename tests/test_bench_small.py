"""`demwf bench small`: the four small experiments end to end on both engines (fresh processes), in agreement."""

import json
import math
import subprocess
import sys

import pytest


def test_bench_small_runs_each_small_experiment_on_both_engines_and_they_agree():
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "bench", "small", "--repeats", "1", "--json"],
                       capture_output=True, text=True, timeout=900)
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(p.stdout)
    assert [r["experiment"] for r in res["rows"]] == ["pair-tensile", "pair-shear", "impact", "pair-bonded"]
    assert "cores" in res["host"]
    for row in res["rows"]:
        ref, lig = row["reference"], row["liggghts"]
        key = ref["property"]
        # the same scene on both engines: the same steps, and the headline property to round-off
        assert ref["steps"] == lig["steps"] > 0
        assert ref[key] == pytest.approx(lig[key], rel=1e-6), (row["experiment"], key)
        for r in (ref, lig):
            assert 0 < r["loop"] <= r["engine_wall"] < r["wall"] and r["other"] > 0
            assert r["step_cost"] == pytest.approx(r["loop"] / r["steps"])
        assert math.isclose(row["ratio_step"], lig["step_cost"] / ref["step_cost"])


def test_bench_small_refuses_zero_repeats():
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "bench", "small", "--repeats", "0"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "--repeats = 0: allowed range [1, inf)" in p.stderr
