"""The source's settings as a preset (``--set preset=source``): the values it stands for, the user's values over
them, the substitutions it states, and the source's step reached exactly in a run on both engines."""

from pathlib import Path

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

STRIP = Path(__file__).resolve().parent / "data" / "strip"


def test_a_preset_sets_its_values_and_the_user_keeps_the_last_word():
    exp = experiments.get("pair-tensile")
    p = exp.resolve({"preset": "source"})
    assert (p["clamps"], p["clamp_radius_ratio"]) == ("four", 0.5)
    assert exp.resolve({})["clamps"] == "none"  # the default preset is the defaults
    assert exp.resolve({"preset": "source", "clamps": "none"})["clamps"] == "none"
    assert exp.preset_substitutions(p) and not exp.preset_substitutions(exp.resolve({}))
    b = experiments.get("bend-3pt").resolve({"preset": "source"})
    assert (b["speed"], b["rolling"], b["restitution"]) == (1e-3, "cdt", 0.5)
    i = experiments.get("indent-bed").resolve({"preset": "source"})
    assert (i["speed"], i["source_unloading"], i["dt"], i["restitution"]) == (8e-3, True, 1e-6, 0.01)


def test_a_preset_outside_its_choices_is_one_line():
    with pytest.raises(Exception, match=r"preset = exact: allowed range demwf \| source"):
        experiments.get("pair-shear").resolve({"preset": "exact"})


@pytest.mark.parametrize("engine", ["reference", "liggghts"])
def test_the_source_pair_runs_at_the_source_step(runs_root, engine, capsys):
    """E5 as the source ran it: 1.25e-10 s (a fraction of the clamps' Rayleigh step), four clamps per particle,
    1e-4 m/s; the bridge read through the clamps is the analytic one; the substitutions are printed and kept."""
    exp = experiments.get("pair-tensile")
    s = runs.run_experiment(exp, exp.resolve({"preset": "source"}), root=runs_root, engine=engine,
                            options=RunOptions(substitute_restitution=0.06, progress=False, threads=1)).summary
    assert s["dt"] == pytest.approx(1.25e-10, rel=1e-5)
    assert s["clamp_tangent_stiffness"] > 0  # read through the clamps
    assert abs(s["pull_off_force_rel_error"]) < 2e-3
    assert "funnels" in s["preset_substitutions"]
    assert "preset source" in capsys.readouterr().err


def test_the_source_bend_scene_has_the_source_speed_and_rolling(tmp_path):
    """bend-3pt preset=source on the stored strip: the indenter moves at 1 mm/s, the rolling model is cdt."""
    exp = experiments.get("bend-3pt")
    p = exp.resolve({"preset": "source", "specimen": str(STRIP), "span": "12e-6"})
    scene = runs.build(exp, p)
    assert scene.contact.rolling == "cdt"
    down = [st.wall_motions["indenter"].velocity[2] for st in scene.stages if "indenter" in st.wall_motions
            and st.wall_motions["indenter"].kind == "velocity"]
    assert min(down) == pytest.approx(-1e-3)
