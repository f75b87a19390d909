"""A 200-particle cohesive bed settling in a periodic box, on both engines (statistical agreement).

The scene is chaotic: the two engines agree to round-off for the first few
thousand steps (1.5e-12 in kinetic energy after 4000 steps), then the
trajectories part.  What must agree is the settled state's statistics over an
ensemble of six pours (seeds 1-6), one LIGGGHTS rank: mean packing fraction
within 1 %, mean coordination number within 2 %.  Measured: 0.5736 vs
0.5736 (1e-4) and 4.58 vs 4.51 (1.5 %); per-pour spread 0.6 % and 2 %.
"""

import numpy as np

from demwf import Result, beds
from demwf.engines import liggghts
from demwf.result import write_result
from engine import driver

SEEDS = range(1, 7)


def test_settled_bed_statistics(tmp_path):
    stats = {"liggghts": [], "reference": []}
    for seed in SEEDS:
        scene = beds.poured(200, seed=seed, steps=40000, every=40000)
        for name, eng in (("liggghts", liggghts), ("reference", driver)):
            d = tmp_path / f"{name}-{seed}"
            d.mkdir()
            frames, meta = eng.run(scene, "base.in.j2", d, progress=False)
            write_result(d / "result.h5", frames, scene, meta)
            s = beds.bed_statistics(Result(d))
            assert s["kinetic_energy"] < 1e-9  # settled (it starts near 3e-8 J during the fall)
            stats[name].append(s)
    mean = {k: {q: np.mean([s[q] for s in v]) for q in ("packing_fraction", "coordination")}
            for k, v in stats.items()}
    lig, ref = mean["liggghts"], mean["reference"]
    assert 0.5 < lig["packing_fraction"] < 0.65
    assert abs(ref["packing_fraction"] / lig["packing_fraction"] - 1) < 0.01
    assert abs(ref["coordination"] / lig["coordination"] - 1) < 0.02
