"""The command line: bad input gives one clear line and touches nothing; JSON output; show."""

import json
import os
import subprocess
import sys

import pytest

SUB = ["--substitute-restitution", "0.06"]


def demwf(args, env, cwd, check=False):
    p = subprocess.run([sys.executable, "-m", "demwf.cli", *args], capture_output=True, text=True, env=env, cwd=cwd)
    if check and p.returncode != 0:
        raise AssertionError(p.stderr)
    return p


def snapshot(root):
    if not root.exists():
        return []
    return sorted((str(p.relative_to(root)), p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file())


@pytest.fixture(scope="module")
def existing(tmp_path_factory):
    """A finished default pair-tensile run that bad commands must leave alone."""
    cwd = tmp_path_factory.mktemp("cli")
    env = dict(os.environ)
    p = demwf(["run", "pair-tensile", *SUB, "--json"], env, cwd, check=True)
    return cwd, json.loads(p.stdout)


@pytest.mark.parametrize("args, words", [
    (["run", "pair-tensile", "--set", "radius=-1e-6", *SUB], ["radius = -1e-06", "(0, inf) m"]),
    (["run", "pair-tensile", "--set", "radius=0", *SUB], ["radius = 0", "(0, inf) m"]),
    (["run", "pair-tensile", "--set", "poisson=0.5", *SUB], ["poisson = 0.5", "(-1, 0.5)"]),
    (["run", "pair-tensile", "--set", "poisson=-1", *SUB], ["poisson = -1", "(-1, 0.5)"]),
    (["run", "pair-tensile", "--set", "gamma=-5e9", *SUB], ["gamma = -5e+09", "(0, inf) J/m^3"]),
    (["run", "pair-tensile", "--set", "gamma=abc", *SUB], ["gamma = abc", "allowed range"]),
    (["run", "pair-tensile", "--set", "dt_fraction=1.5", *SUB], ["dt_fraction = 1.5", "(0, 1]"]),
    (["run", "pair-tensile", "--set", "radiuss=1", *SUB], ["unknown parameter 'radiuss'", "allowed: radius"]),
    (["run", "pair-tensil"], ["unknown experiment 'pair-tensil'", "allowed: force-law, pair-tensile"]),
    (["params", "nope"], ["unknown experiment 'nope'"]),
    (["run", "pair-tensile"], ["restitution = 0.0001", "0.05 < e <= 1", "--substitute-restitution"]),
    (["run", "pair-tensile", "--substitute-restitution", "0.01"], ["substitute_restitution = 0.01", "(0.05, 1]"]),
    (["run", "pair-tensile", "--engine", "lammps", *SUB], ["--engine = 'lammps'", "allowed values"]),
    (["run", "pair-tensile", "--np", "0", *SUB], ["--np = 0", "[1, inf)"]),
    (["run", "pair-tensile", "--engine", "reference", "--threads", "0"], ["--threads = 0", "[1, inf)"]),
    (["run", "impact", "--set", "angle=95"], ["angle = 95", "[0, 90)"]),
    (["bench", "--sizes", "10,x"], ["--sizes", "comma-separated"]),
    (["bench", "threads", "--parallel", "1"], ["--parallel = 1", "[2, inf)"]),
    (["generate", "force-law"], ["needs no engine"]),
])
def test_bad_input_one_line_nothing_touched(existing, args, words):
    cwd, _ = existing
    before = snapshot(cwd / "runs")
    p = demwf(args, dict(os.environ), cwd)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("demwf: error: "), p.stderr
    for w in words:
        assert w in lines[0]
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert snapshot(cwd / "runs") == before


def test_dt_above_rayleigh_in_scene_file(existing, tmp_path):
    """A finished run's scene.json + particles.h5 run again as a user scene, with too large a time step."""
    import shutil

    cwd, summary = existing
    run = cwd / summary["run_dir"]
    exp_scene = json.loads((run / "scene.json").read_text())
    exp_scene["timestep"] = {"rayleigh_fraction": 1.2}
    (tmp_path / "scene.json").write_text(json.dumps(exp_scene))
    shutil.copy(run / "particles.h5", tmp_path / "particles.h5")
    before = snapshot(cwd / "runs")
    p = demwf(["run", str(tmp_path / "scene.json"), "--engine", "reference"], dict(os.environ), cwd)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1
    assert "timestep: dt = " in p.stderr and "above the Rayleigh step; allowed range (0, " in p.stderr
    assert snapshot(cwd / "runs") == before


def test_missing_binary(existing):
    cwd, _ = existing
    before = snapshot(cwd / "runs")
    env = dict(os.environ, DEMWF_LIGGGHTS="/nonexistent/liggghts")
    p = demwf(["run", "pair-tensile", "--set", "gamma=1e10", *SUB], env, cwd)
    assert p.returncode == 3
    assert "DEMWF_LIGGGHTS = '/nonexistent/liggghts'" in p.stderr and "allowed" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    env = dict(os.environ, PATH=os.path.dirname(sys.executable))
    env.pop("DEMWF_LIGGGHTS", None)
    p = demwf(["run", "pair-tensile", "--set", "gamma=1e10", *SUB], env, cwd)
    assert p.returncode == 3 and "LIGGGHTS binary not found" in p.stderr
    # the failed attempts are kept aside, the finished run is untouched
    after = dict(snapshot(cwd / "runs"))
    for name, mtime in before:
        assert after[name] == mtime


def test_json_summary_keys_and_reuse(existing):
    cwd, s = existing
    for key in ("pull_off_force", "equilibrium_overlap", "tangent_stiffness", "secant_stiffness", "bridge_modulus",
                "bridge_strength", "engine", "steps", "particle_steps", "wall_time"):
        assert key in s
    assert s["engine"] == "liggghts" and s["reused"] is False
    p = demwf(["run", "pair-tensile", *SUB, "--json"], dict(os.environ), cwd, check=True)
    again = json.loads(p.stdout)
    assert again["reused"] is True and again["run_dir"] == s["run_dir"]
    assert again["pull_off_force"] == s["pull_off_force"]


def test_show_list_params_generate(existing, tmp_path):
    cwd, s = existing
    env = dict(os.environ)
    p = demwf(["show", s["run_dir"]], env, cwd, check=True)
    assert "pull_off_force" in p.stdout and "result.h5" in p.stdout and "force_overlap.png" in p.stdout
    assert "pair-shear" in demwf(["list"], env, cwd, check=True).stdout
    out = demwf(["params", "pair-shear"], env, cwd, check=True).stdout
    assert "mu" in out and "J/m^3" in out
    p = demwf(["generate", "pair-shear", "--set", "mu=0.4", *SUB, "-o", str(tmp_path / "d")], env, cwd, check=True)
    deck = (tmp_path / "d" / "deck.in").read_text()
    assert "coefficientFriction peratomtypepair 1 0.4" in deck and "run" in deck
    p = demwf(["generate", "pair-shear", *SUB, "-o", str(tmp_path / "d")], env, cwd)
    assert p.returncode == 2 and "already holds deck.in" in p.stderr
    assert (tmp_path / "d" / "deck.in").read_text() == deck


def test_shear_sweep_on_command_line(existing):
    cwd, _ = existing
    p = demwf(["run", "pair-shear", "--set", "mu=1e-4,0.6", *SUB, "--json"], dict(os.environ), cwd, check=True)
    out = json.loads(p.stdout)
    assert [o["friction"] for o in out] == [1e-4, 0.6]
    for key in ("tangential_stiffness", "shear_plateau_force", "bridge_shear_modulus", "shear_strength"):
        assert all(key in o for o in out)


def test_force_law_outputs(existing):
    cwd, _ = existing
    p = demwf(["run", "force-law", "--json"], dict(os.environ), cwd, check=True)
    s = json.loads(p.stdout)
    d = cwd / s["run_dir"]
    for f in ("curves.png", "surface_sjkr.png", "surface_doubled.png", "surface_sjkr2.png", "force_law.csv",
              "equilibrium.csv"):
        assert (d / f).stat().st_size > 0
    rows = (d / "equilibrium.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 3  # header + 3 variants x 3 gammas
    # the lens area is about half of 4 pi R* d: it needs more gamma for the same overlap
    assert s["sjkr_sensible_gamma_max"] > s["doubled_sensible_gamma_max"] > s["sjkr2_sensible_gamma_max"] > 0


def test_an_experiment_name_run_from_inside_its_run_root(existing):
    """Run from inside the run root, whose ``pair-tensile/`` folder holds its runs: the name is still the experiment
    (a replicate set run this way once read bend-3pt/ as a scene directory from its third seed on)."""
    cwd, first = existing
    root = cwd / "runs"
    p = demwf(["run", "pair-tensile", *SUB, "--runs", ".", "--json"], dict(os.environ), root)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["run_dir"].endswith(first["run_dir"].split("/")[-1])
