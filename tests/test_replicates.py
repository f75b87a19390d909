"""Replicates (issue 28, item 1): N random specimens through the sweep machinery, each property's mean, spread
and 95 % interval, reuse, `demwf show`, and one-line refusals.  A 60-sphere pour keeps it to seconds."""

import json
import math
import subprocess
import sys

import pytest
from scipy import stats

import demwf

SMALL = {"n": "60", "t_form": "0.02", "t_settle": "0.005"}


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    report, table = demwf.replicates("pour", 3, "reference", params=SMALL, runs_dir=root, workers=2, progress=False)
    return root, report, table


def test_statistics_are_those_of_the_table(three):
    """Each property's figures, recomputed here from the replicate rows: mean, std (ddof 1), t interval."""
    _, report, table = three
    assert report["finished"] == 3 and sorted(table["seed"].astype(int)) == [1, 2, 3]
    for key in ("packing_fraction", "coordination", "bed_height"):
        v = table[key].to_numpy(float)
        s = report["statistics"][key]
        half = stats.t.ppf(0.975, 2) * v.std(ddof=1) / math.sqrt(3)
        assert s["mean"] == pytest.approx(v.mean(), rel=1e-12)
        assert s["std"] == pytest.approx(v.std(ddof=1), rel=1e-12)
        assert s["ci95"] == pytest.approx([v.mean() - half, v.mean() + half], rel=1e-12)
    assert len(set(table["kinetic_energy"])) == 3  # three different specimens


def test_finished_replicates_are_reused_and_shown(three):
    root, report, _ = three
    again, table = demwf.replicates("pour", 3, "reference", params=SMALL, runs_dir=root, progress=False)
    assert table["reused"].all() and again["statistics"] == report["statistics"]
    more, table = demwf.replicates("pour", 4, "reference", params=SMALL, runs_dir=root, progress=False)
    assert table["reused"].sum() == 3 and more["finished"] == 4  # only the new seed runs
    out = subprocess.run([sys.executable, "-m", "demwf.cli", "show", report["sweep_dir"], "--json"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and json.loads(out.stdout)["statistics"] == report["statistics"]


@pytest.mark.parametrize("args,match", [
    (["pair-tensile", "--replicates", "3"], "has no random specimen"),
    (["pour", "--replicates", "1"], r"allowed range \[2, inf\)"),
    (["pour", "--replicates", "3", "--set", "n=50,60"], "one value with --replicates"),
])
def test_refusals_are_one_line(tmp_path, args, match):
    out = subprocess.run([sys.executable, "-m", "demwf.cli", "run", *args, "--engine", "reference", "--runs",
                          str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2 and match in out.stderr or __import__("re").search(match, out.stderr), out.stderr
    assert len(out.stderr.strip().splitlines()) == 1 and not list(tmp_path.glob("*/*"))
