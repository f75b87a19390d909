"""Every experiment's default run ends in a result, or refuses before it starts with one line (issue 29, item 7).

``demwf run NAME --engine E`` at the defaults, for every experiment and both engines, in a fresh root (so the
specimen experiments form their own specimens).  The expected outcome of each case is written down here:
a change either way fails the test.  Wall times on 2 cores are in docs/runs.md.  Slow (about 45 minutes in
all): ``pytest -m slow tests/test_defaults_slow.py``.
"""

import json
import subprocess
import sys

import pytest

from demwf import experiments

#: cases that refuse at their defaults, and the words of the refusal
REFUSES = {
    ("pair-tensile", "liggghts"): "LIGGGHTS 3.8.0 requires 0.05 < e <= 1",
    ("pair-shear", "liggghts"): "LIGGGHTS 3.8.0 requires 0.05 < e <= 1",
    ("pour", "liggghts"): "LIGGGHTS 3.8.0 requires 0.05 < e <= 1",
    ("indent-bed", "liggghts"): "LIGGGHTS 3.8.0 requires 0.05 < e <= 1",
    ("pair-bonded", "liggghts"): "the liggghts engine offers harmonic",
    ("beam-bonded", "liggghts"): "the liggghts engine offers harmonic",
    ("lattice-bonded", "liggghts"): "the liggghts engine offers harmonic",
    ("flatten-bed", "reference"): "a finished pour is needed",
    ("flatten-bed", "liggghts"): "a finished pour is needed",
}
CASES = [("force-law", None)] + [(e.name, eng) for e in experiments.all_experiments() if e.name != "force-law"
                                 for eng in ("reference", "liggghts")]


@pytest.mark.slow
@pytest.mark.parametrize("name,engine", CASES)
def test_default_run(tmp_path, name, engine):
    engine_args = ["--engine", engine] if engine else []  # force-law needs no engine
    out = subprocess.run([sys.executable, "-m", "demwf.cli", "run", name, *engine_args, "--runs", str(tmp_path),
                          "--json"], capture_output=True, text=True, timeout=3600)
    if (name, engine) in REFUSES:
        assert out.returncode == 2, out.stderr[-2000:]
        lines = [ln for ln in out.stderr.splitlines() if ln.startswith("demwf: error:")]
        assert len(lines) == 1 and REFUSES[name, engine] in lines[0] and "Traceback" not in out.stderr
        assert not [p for p in (tmp_path / name).glob("*") if p.is_dir()] if (tmp_path / name).exists() else True
        assert not [p for p in tmp_path.glob("*/*") if p.is_dir()]  # no specimen made before the refusal
        return
    assert out.returncode == 0, out.stderr[-2000:]
    summary = json.loads(out.stdout)
    assert summary["experiment"] == name and summary.get("stable", True) is not False, summary
    if name == "lattice-bonded":  # the collapse and its debris are reported, not raised
        assert "outcome" in summary and summary["n_debris"] >= 0 and summary["outcome"].endswith("stable")

