"""The golden decks: (file name, experiment or scene builder, parameter overrides, substitute restitution).

Regenerate after an intended change of the templates or the scene builders with

    python tests/regen_golden.py

and review the diff of tests/golden/ before committing it.
"""

CASES = [
    ("pair_tensile_default.in", "pair-tensile", {}, 0.06),
    ("pair_tensile_sjkr_gamma1e10.in", "pair-tensile", {"cohesion": "sjkr", "gamma": "1e10"}, 0.06),
    ("pair_tensile_e05.in", "pair-tensile", {"restitution": "0.5"}, None),
    ("pair_shear_mu02.in", "pair-shear", {"mu": "0.2"}, 0.06),
    # a bed with two stages (friction switch) and frames at stage ends
    ("pour_small.in", "pour", {"n": "40", "width": "1e-3", "depth": "1e-3", "t_form": "1e-3", "t_settle": "1e-3"}, 0.06),
    # a lattice bed pressed by a moving cylinder mesh
    ("press_mesh.in", "press", {"n": 27, "steps": 10}, None),
]


def scene_of(exp_name, overrides):
    from demwf import experiments
    from demwf.specimens import beds

    if exp_name == "press":
        return beds.press(**overrides)
    exp = experiments.get(exp_name)
    return exp.build_scene(exp.resolve(overrides))


def render(exp_name, overrides, substitute):
    from demwf import experiments
    from demwf.engines import RunOptions
    from demwf.engines.liggghts import deck as liggghts

    scene = scene_of(exp_name, overrides)
    template = experiments.get(exp_name).template if exp_name != "press" else "base.in.j2"
    opts = RunOptions(substitute_restitution=substitute, template=template)
    ctx, _ = liggghts.deck_context(scene, opts)
    return liggghts.render(template, ctx)
