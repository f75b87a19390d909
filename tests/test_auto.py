"""``demwf run --auto``: the time step from the stiffest interaction, a quasi-static speed, and what they cost."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.experiments.pair_common import pair_law
from demwf.physics import analytic, economy
from demwf.physics.stability import time_step_limit
from demwf.workflows import auto, runs


def _choices(name, given=None):
    exp = experiments.get(name)
    p = exp.resolve(given or {})
    sc = runs.build(exp, p)
    return exp, p, sc, {c.name: c for c in auto.choose(exp, p, set(given or {}), sc)}


def test_driven_pair_takes_the_largest_step_and_a_damping_bounded_speed(runs_root):
    exp, p, sc, ch = _choices("pair-tensile")
    assert ch["dt_fraction"].value == exp.param("dt_fraction").hi == 1.0
    law = pair_law(p)
    gn = analytic.normal_damping_coefficient(law.equilibrium_overlap(), law.Es, law.Rs,
                                             analytic.effective_mass(*sc.masses[:2]), p["restitution"])
    assert ch["velocity"].value == pytest.approx(economy.TOLERANCE * law.pull_off()[1] / gn, rel=1e-12)
    # run with the choices: the pull-off force within the stated tolerance, at a small part of the default's steps
    q = {**p, "dt_fraction": ch["dt_fraction"].value, "velocity": ch["velocity"].value}
    fast = runs.run_experiment(exp, q, engine="reference", root=runs_root, options=RunOptions(progress=False))
    slow = runs.run_experiment(exp, p, engine="reference", root=runs_root, options=RunOptions(progress=False))
    assert abs(fast.summary["pull_off_force_rel_error"]) < 1.5 * economy.TOLERANCE
    assert fast.summary["steps"] < slow.summary["steps"] / 20


def test_impact_step_is_a_tenth_of_its_peak_hertz_limit(runs_root):
    exp, p, sc, ch = _choices("impact")
    from demwf.experiments.impact import critical_step_expected

    assert ch["dt_fraction"].value == pytest.approx(economy.SAFETY * critical_step_expected(p) / sc.rayleigh_step)
    s = runs.run_experiment(exp, {**p, "dt_fraction": ch["dt_fraction"].value}, engine="reference",
                            root=runs_root, options=RunOptions(progress=False)).summary
    assert s["stable"] and abs(s["max_force_rel_error"]) < 5e-3


def test_bonded_chain_step_follows_the_bonds():
    exp, p, sc, ch = _choices("beam-bonded", {"test": "wave", "law": "harmonic", "n_bonds": "30"})
    lim = time_step_limit(sc)
    assert lim["set_by"] == "bonds"
    assert ch["dt_fraction"].value == pytest.approx(economy.SAFETY * lim["dt_critical"] / sc.rayleigh_step)


def test_a_given_parameter_is_never_changed():
    _, _, _, ch = _choices("pair-tensile", {"dt_fraction": "0.3", "velocity": "1e-4"})
    assert ch == {}


def test_cli_prints_the_choices(tmp_path):
    cmd = [sys.executable, "-m", "demwf.cli", "run", "impact", "--engine", "reference", "--auto", "--json",
           "--runs", str(tmp_path)]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert "auto dt_fraction = " in out.stderr and "stiffest interaction (expected)" in out.stderr
    s = json.loads(out.stdout)
    assert math.isclose(s["parameters"]["dt_fraction"], float(out.stderr.split("auto dt_fraction = ")[1].split(":")[0]),
                        rel_tol=1e-3)


def _with_rolling(scene, mu_r=0.1):
    n = len(scene.interactions.restitution)
    it = scene.interactions.model_copy(update={"rolling_friction": [[mu_r] * n for _ in range(n)]}).model_dump()
    return scene.replace(contact=scene.contact.model_copy(update={"rolling": "cdt"}).model_dump(), interactions=it)


def test_least_physics_drops_rolling_where_nothing_spins_and_the_run_is_unchanged(runs_root):
    """The clamped shear test with rolling resistance added: rotation suppressed, nothing spins, so --auto drops
    the rolling model and the recorded forces are those of the full model to round-off; with rotation free,
    or with rolling friction that can act, it is kept; a zero cohesion energy density drops the cohesion."""
    exp = experiments.get("pair-shear")
    held = _with_rolling(runs.build(exp, exp.resolve({"clamps": "four"})))
    lean, dropped = economy.least_physics(held)
    assert lean.contact.rolling == "none" and [c.name for c in dropped] == ["contact.rolling"]
    free = _with_rolling(runs.build(exp, exp.resolve({"clamps": "four", "rotation": "free"})))
    assert economy.least_physics(free)[0].contact.rolling == "cdt"
    assert economy.least_physics(_with_rolling(free, 0.0))[0].contact.rolling == "none"
    it = free.interactions.model_copy(update={"cohesion_energy_density": [[0.0] * 2] * 2}).model_dump()
    assert economy.least_physics(free.replace(interactions=it))[0].contact.cohesion == "none"
    opts = RunOptions(progress=False)
    full = runs.run_scene(held, "pair-shear", "reference", opts, runs_root)
    cheap = runs.run_scene(lean, "pair-shear", "reference", opts, runs_root)
    from demwf.results.result import Result

    ra, rb = Result(full.path), Result(cheap.path)
    assert ra.probe_names and ra.probe_names == rb.probe_names
    for name in ra.probe_names:
        a, b = ra.probe(name)["force"], rb.probe(name)["force"]
        assert len(a) > 10 and np.abs(a - b).max() <= 1e-12 * np.abs(a).max()
    # the command line: a scene file run with --auto says what it dropped and records it
    held.save(runs_root / "held")
    cmd = [sys.executable, "-m", "demwf.cli", "run", str(runs_root / "held"), "--engine", "reference", "--auto",
           "--runs", str(runs_root / "cli"), "--json"]
    p = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert "auto contact.rolling = none: cdt dropped: no particle ever spins" in p.stderr
    assert json.loads(p.stdout)["least_physics"].startswith("cdt dropped")


def test_the_preset_is_kept_with_its_measured_verdict():
    """bend-3pt: --auto keeps the small preset and says what it keeps within 5 % of full; a given preset is
    left alone (the time step given, so no scene is needed)."""
    exp = experiments.get("bend-3pt")
    p = exp.resolve({})
    (c,) = auto.choose(exp, p, {"dt"}, None)
    assert c.name == "preset" and c.value == "small" and "flexural modulus within 3.5 %" in c.reason
    assert auto.choose(exp, p, {"dt", "preset"}, None) == []
