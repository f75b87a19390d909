"""The golden decks: (file name, experiment, parameter overrides, substitute restitution).

Regenerate after an intended change of the templates or the scene builders with

    python tests/regen_golden.py

and review the diff of tests/golden/ before committing it.
"""

CASES = [
    ("pair_tensile_default.in", "pair-tensile", {}, 0.06),
    ("pair_tensile_sjkr_gamma1e10.in", "pair-tensile", {"cohesion": "sjkr", "gamma": "1e10"}, 0.06),
    ("pair_tensile_e05.in", "pair-tensile", {"restitution": "0.5"}, None),
    ("pair_shear_mu02.in", "pair-shear", {"mu": "0.2"}, 0.06),
]


def render(exp_name, overrides, substitute):
    from demwf import experiments
    from demwf.engines import liggghts

    exp = experiments.get(exp_name)
    scene = exp.build_scene(exp.resolve(overrides))
    ctx, _ = liggghts.deck_context(scene, substitute)
    return liggghts.render(exp.template, ctx)
