"""Statistics over several runs' summaries (``demwf show DIR DIR ...``): known means and deviations."""

import json
import math
import subprocess
import sys

import numpy as np

from demwf.results import summaries


def _write(root, name, s):
    d = root / name
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(s))
    return d


def test_spread_matches_numpy_and_groups_by_engine():
    rng = np.random.default_rng(3)
    vals = rng.normal(2.8e9, 1e8, 5)
    ss = [{"experiment": "bend-3pt", "engine": "reference", "flexural_modulus": float(v), "seed": k,
           "failure_side": "tensile", "first_drop_deflection": float("nan") if k == 2 else 1e-7 * (k + 1)}
          for k, v in enumerate(vals)]
    ss.append({"experiment": "bend-3pt", "engine": "liggghts", "flexural_modulus": 3e9})
    res = summaries.spread(ss)
    ref = res["bend-3pt/reference"]["keys"]
    assert res["bend-3pt/reference"]["runs"] == 5 and "seed" not in ref and "failure_side" not in ref
    m = ref["flexural_modulus"]
    assert m["n"] == 5 and math.isclose(m["mean"], vals.mean(), rel_tol=1e-14)
    assert math.isclose(m["std"], vals.std(ddof=1), rel_tol=1e-12)
    assert m["min"] == vals.min() and m["max"] == vals.max()
    drop = ref["first_drop_deflection"]  # the NaN run is left out and counted
    assert drop["n"] == 4 and math.isclose(drop["mean"], 1e-7 * (1 + 2 + 4 + 5) / 4, rel_tol=1e-14)
    lig = res["bend-3pt/liggghts"]["keys"]["flexural_modulus"]
    assert lig["n"] == 1 and lig["mean"] == 3e9 and math.isnan(lig["std"])
    assert "bend-3pt/reference: 5 runs" in summaries.format_spread(res)


def test_show_several_runs_and_a_bad_one(tmp_path):
    a = _write(tmp_path, "a", {"experiment": "x", "engine": "reference", "k": 1.0, "run_dir": "a"})
    b = _write(tmp_path, "b", {"experiment": "x", "engine": "reference", "k": 3.0, "run_dir": "b"})
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "show", str(a), str(b), "--json", "--keys", "k"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    k = json.loads(p.stdout)["x/reference"]["keys"]["k"]
    assert k["mean"] == 2.0 and math.isclose(k["std"], math.sqrt(2.0))
    (tmp_path / "c.failed-20261215-1").mkdir()  # a kept failed run: left out, with a note
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "show", str(a), str(b), str(tmp_path / "c.failed-20261215-1"),
                        "--json"], capture_output=True, text=True)
    assert p.returncode == 0 and json.loads(p.stdout)["x/reference"]["runs"] == 2 and "left out 1" in p.stderr
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "show", str(a), str(tmp_path / "missing")],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "missing" in p.stderr and "no such file or directory" in p.stderr
    assert "Traceback" not in p.stderr


def test_show_prints_the_interval_a_property_inherits_from_the_elastic_limit(capsys):
    """A summary value with ``_low`` / ``_high`` is printed with its interval; one without, or with NaN bounds,
    alone."""
    from demwf.cli.common import print_summary

    s = {"experiment": "indent-bed", "run_dir": "x", "indentation_modulus": 1612.0,
         "indentation_modulus_low": 1574.0, "indentation_modulus_high": 1647.0, "tabor_yield": 210.6,
         "tabor_yield_low": math.nan, "tabor_yield_high": math.nan, "max_force": 7e-4}
    print_summary(s)
    lines = {ln.split()[0]: ln for ln in capsys.readouterr().out.splitlines()[1:]}
    assert "[1574, 1647] (elastic-limit fit, 95 %)" in lines["indentation_modulus"]
    assert "[" not in lines["tabor_yield"] and "[" not in lines["max_force"]
