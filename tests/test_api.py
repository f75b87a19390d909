"""The Python API (demwf.run, run_scene, sweep, load) and the tutorial script that walks through it."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import demwf
from demwf.physics import analytic

ROOT = Path(__file__).resolve().parents[1]


def test_run_returns_a_run_with_summary_result_plots_and_dir(tmp_path):
    run = demwf.run("pair-tensile", engine="reference", gamma=1e10, runs_dir=tmp_path, progress=False)
    assert run.dir.parent == tmp_path / "pair-tensile" and (run.dir / "summary.json").is_file()
    assert not run.reused and run.engine == "reference"
    # the pull-off force against Hertz + linear cohesion's closed form, computed here from the parameters
    p = run.summary["parameters"]
    law = analytic.PairLaw(p["radius"], p["radius"], 2 * p["shear_modulus"] * (1 + p["poisson"]), p["poisson"],
                           2 * p["shear_modulus"] * (1 + p["poisson"]), p["poisson"], p["gamma"], p["cohesion"])
    assert run["pull_off_force"] == pytest.approx(law.pull_off()[1], rel=1e-3)
    res = run.result
    assert isinstance(res.time, np.ndarray) and res.probe("upper")["force"].shape == (len(res.time), 3)
    assert run.plots and all(p.suffix == ".png" and p.is_file() for p in run.plots)
    again = demwf.run("pair-tensile", engine="reference", gamma="1e10", runs_dir=tmp_path, progress=False)
    assert again.reused and again.dir == run.dir  # a number or its text: the same parameter, the same hash
    loaded = demwf.load(run.dir)
    assert loaded.summary["pull_off_force"] == run.summary["pull_off_force"]


def test_run_scene_takes_a_scene_or_its_file(tmp_path):
    scene = demwf.load_scene(ROOT / "examples" / "cylinder_press.toml", {"stages.0.steps": 20})
    a = demwf.run_scene(scene, engine="reference", runs_dir=tmp_path, progress=False)
    b = demwf.run_scene(ROOT / "examples" / "cylinder_press.toml", engine="reference", runs_dir=tmp_path,
                        overrides={"stages.0.steps": 20}, progress=False)
    assert b.reused and a.dir == b.dir
    assert a.summary["steps"] == sum(s.steps for s in scene.stages)


def test_api_refuses_bad_input_in_one_line(tmp_path):
    with pytest.raises(demwf.InputError, match=r"gamma = -1: allowed range \(0, inf\) J/m\^3"):
        demwf.run("pair-tensile", engine="reference", gamma=-1, runs_dir=tmp_path)
    with pytest.raises(demwf.InputError, match="unknown parameter 'gama'"):
        demwf.run("pair-tensile", engine="reference", gama=1e10, runs_dir=tmp_path)
    with pytest.raises(demwf.InputError, match="--engine = 'lammps'"):
        demwf.run("pair-tensile", engine="lammps", runs_dir=tmp_path)
    with pytest.raises(demwf.InputError, match="run_dir = .*no such file"):
        demwf.load(tmp_path / "nowhere")
    with pytest.raises(demwf.InputError, match="grid"):
        demwf.sweep("pair-tensile", grid={}, engines=["reference"], runs_dir=tmp_path)
    assert not (tmp_path / "pair-tensile").exists()  # nothing was written


def test_tutorial_script_runs_and_plots(tmp_path):
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "tutorial.py"), str(tmp_path)], capture_output=True,
                       text=True, cwd=tmp_path)
    assert p.returncode == 0, p.stderr[-2000:]
    png = tmp_path / "pull_off_vs_gamma.png"
    assert png.is_file() and png.stat().st_size > 10_000
    assert "pull-off force" in p.stdout


def test_every_public_name_is_on_the_api_page():
    page = (ROOT / "docs" / "api.md").read_text()
    for name in demwf.__all__:
        assert f"demwf.{name}" in page or f"`{name}`" in page, name


def test_contact_variants_example_changes_one_sub_model_at_a_time():
    """examples/contact_variants.py (the E2 creep study): each variant changes only its own part of the law."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import contact_variants as cv
    finally:
        sys.path.pop(0)
    s = demwf.load_scene(ROOT / "examples" / "cylinder_press.toml")
    base = cv.variant(s, "base")
    assert base.contact == s.contact and base.interactions == s.interactions
    e = cv.variant(s, "elastic")
    assert e.interactions.restitution == [[0.9, 0.9], [0.9, 0.9]] and e.interactions.friction == s.interactions.friction
    nf = cv.variant(s, "nofriction")
    assert nf.interactions.friction == [[0.0, 0.0], [0.0, 0.0]] and nf.contact.rolling == "none"
    nr = cv.variant(s, "norolling")
    assert nr.contact.rolling == "none" and nr.interactions.friction == s.interactions.friction
    c = cv.variant(s, "cohesion2.5")
    assert c.interactions.cohesion_energy_density == [[2.5e4, 2.5e4], [2.5e4, 2.5e4]]
    assert c.interactions.restitution == s.interactions.restitution
    with pytest.raises(SystemExit, match="allowed values"):
        cv.variant(s, "cohesion-1")


def test_inserted_bed_example_makes_a_specimen_flatten_bed_takes(tmp_path):
    """examples/inserted_bed.py (the bed row of the gap to the source): spheres inserted at a rate on LIGGGHTS
    become a run of their own with every sphere kept, at rest on the floor, that flatten-bed accepts."""
    from demwf import experiments
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import inserted_bed as ib
    finally:
        sys.path.pop(0)
    pour = experiments.get("pour")
    p = pour.resolve({"n": "300", "width": "2e-3", "depth": "1e-3", **ib.SOURCE_ROUTE, "t_form": "0.21",
                      "t_settle": "0.005", "restitution": "0.06"})
    bed_dir, info = ib.inserted_pour(pour, p, tmp_path, 1, RunOptions(progress=False))
    assert info["n_inserted"] == 300 and info["stage_counts"] == {"form": 300, "settle": 300}
    bed = demwf.load(bed_dir).result
    x, r = bed.final["position"], bed.particles["radius"]
    assert len(x) == 300 and (x[:, 2] - r).min() > -1e-3 * r.max()  # none through the floor
    assert (x[:, 2] + r).max() < 0.55 * runs.build(pour, p).box.hi[2]  # all fell out of the insertion region
    flat = experiments.get("flatten-bed")
    scene = runs.build(flat, flat.resolve({"specimen": str(bed_dir)}))
    assert len(scene.particles) == 300
