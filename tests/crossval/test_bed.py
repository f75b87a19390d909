"""A 200-particle cohesive bed poured into a periodic box, on both engines (statistical agreement).

The scene is chaotic: the two engines agree to round-off for the first few
thousand steps, then the trajectories part.  What must agree is the settled
state's statistics over an ensemble of six pours (seeds 1-6), one LIGGGHTS
rank, restitution 0.06 on both: mean packing fraction within 1 %, mean
coordination within 3 %.  (The 2 000-particle version with 3 seeds per
engine is the slow test tests/test_specimens_slow.py; figures in
docs/specimens.md.)
"""

import numpy as np
from helpers import run_on

from demwf import experiments
from demwf.experiments.pour import analyse
from demwf.workflows import runs

SEEDS = range(1, 7)


def test_settled_bed_statistics(tmp_path):
    exp = experiments.get("pour")
    stats = {"liggghts": [], "reference": []}
    for seed in SEEDS:
        p = exp.resolve({"n": "200", "width": "8e-4", "depth": "8e-4", "seed": str(seed), "restitution": "0.06",
                         "t_form": "0.02", "t_settle": "0.02", "output_every": "40000"})
        scene = runs.build(exp, p)
        for name in stats:
            s = analyse(run_on(name, scene, tmp_path / f"{name}-{seed}"), p)
            assert s["kinetic_energy"] < 1e-9  # settled (it starts near 3e-8 J during the fall)
            stats[name].append(s)
    mean = {k: {q: np.mean([s[q] for s in v]) for q in ("packing_fraction", "coordination")}
            for k, v in stats.items()}
    lig, ref = mean["liggghts"], mean["reference"]
    assert 0.45 < lig["packing_fraction"] < 0.65
    assert abs(ref["packing_fraction"] / lig["packing_fraction"] - 1) < 0.01
    assert abs(ref["coordination"] / lig["coordination"] - 1) < 0.03
