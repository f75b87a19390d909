"""A 200-particle cohesive bed poured into a periodic box, on both engines (statistical agreement).

The scene is chaotic: the two engines agree to round-off for the first few
thousand steps, then the trajectories part, and any change of round-off
(another compiler optimisation of the same kernels, e.g. Numba code compiled
fresh against code loaded from its cache) gives another member of the same
ensemble.  What must agree is the settled state's statistics over an
ensemble of twelve pours (seeds 1-12), one LIGGGHTS rank, restitution 0.06
on both.  The pours form at 1 g (``form_gravity = 1``, no ramp), the ensemble measured below: under the
default 4 g this 4-diameter-wide box compacts into beds whose packing scatters from 0.63 to 0.72 (it can
order), too wide for twelve seeds to resolve a bias.  The 4 g route's stages are checked on both engines
to round-off in tests/crossval/test_pour_route.py.

The tolerance is the ensemble's own: the difference of the two means must
lie within four standard errors of that difference.  Measured over 24 seeds
per engine (2026-12-22): one pour scatters by 0.0073 in packing fraction
(1.2 %) and 0.085 in coordination (1.9 %); the means were 0.5921 vs 0.5912
and 4.488 vs 4.511 (LIGGGHTS vs reference), differences of 0.3 and 1.1
standard errors.  With twelve seeds the standard error of the difference is
about 0.5 % (packing) and 0.8 % (coordination), so the test fails on an
engine bias above about 2 % and 3 %; the test also fails if the scatter
grows so large that it could no longer see such a bias.  (Six seeds with
fixed floors of 1 % and 3 % failed whenever the chaotic draw was unlucky,
and passed or failed with the state of Numba's cache.)  The 2 000-particle
version with 3 seeds per engine is the slow test tests/test_pour_slow.py;
figures in docs/reports/specimens.md.
"""

import numpy as np
from helpers import run_on

from demwf import experiments
from demwf.experiments.pour import analyse
from demwf.workflows import runs

SEEDS = range(1, 13)
#: the largest standard error of the difference, relative to the mean, at which the test still resolves a bias
RESOLVES = {"packing_fraction": 0.008, "coordination": 0.012}


def test_settled_bed_statistics(tmp_path):
    exp = experiments.get("pour")
    stats = {"liggghts": [], "reference": []}
    for seed in SEEDS:
        p = exp.resolve({"n": "200", "width": "8e-4", "depth": "8e-4", "seed": str(seed), "restitution": "0.06",
                         "t_form": "0.02", "t_settle": "0.02", "form_gravity": "1", "t_relax": "0",
                         "output_every": "40000"})
        scene = runs.build(exp, p)
        for name in stats:
            s = analyse(run_on(name, scene, tmp_path / f"{name}-{seed}"), p)
            assert s["kinetic_energy"] < 1e-9  # settled (it starts near 3e-8 J during the fall)
            stats[name].append(s)
    lig_pack = np.mean([s["packing_fraction"] for s in stats["liggghts"]])
    assert 0.45 < lig_pack < 0.65
    for q, resolves in RESOLVES.items():
        lig, ref = (np.array([s[q] for s in stats[k]]) for k in ("liggghts", "reference"))
        se = np.sqrt(lig.var(ddof=1) / len(lig) + ref.var(ddof=1) / len(ref))  # Welch: standard error of the gap
        assert se / lig.mean() < resolves, (q, se)
        assert abs(ref.mean() - lig.mean()) < 4 * se, (q, lig.mean(), ref.mean(), se)
