"""Slow validation (pytest -m slow): poured beds of E2's material on both engines.

2 000 spheres in a 3 x 1 mm periodic box (the source's depth), seeds 1-3 per
engine, the default (accelerated) route, restitution 0.06 on both (LIGGGHTS' floor is 0.05), one LIGGGHTS rank
and one reference thread: mean packing fraction within 1 % and mean
coordination within 3 % between the engines.  Then one 10 000-sphere pour
(the source's 15 x 1 mm box) per engine on both cores, wall times recorded.  The source's insertion against
the column forming for the source's 0.27 s at 1 g; the accelerated route against that column.
Figures: docs/reports/specimens.md.  Prints a table (run with -s to see it).
"""

import json
import time

import numpy as np
import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

pytestmark = pytest.mark.slow
SEEDS = (1, 2, 3)
#: the column forming for the source's 0.27 s at 1 g (the default route until 2026-12-24)
SOURCE_ROUTE = {"form_gravity": 1, "t_form": 0.27, "t_relax": 0, "t_settle": 0.04}


def _pour(tmp_path, engine, np_ranks=1, **sets):
    exp = experiments.get("pour")
    p = exp.resolve({"restitution": "0.06", **{k: str(v) for k, v in sets.items()}})
    opts = RunOptions(progress=False, np_ranks=np_ranks)
    t0 = time.perf_counter()
    out = runs.run_experiment(exp, p, engine=engine, root=tmp_path, options=opts)
    return dict(out.summary, elapsed=time.perf_counter() - t0)


def test_poured_bed_statistics(tmp_path):
    rows = {e: [_pour(tmp_path, e, seed=s) for s in SEEDS] for e in ("liggghts", "reference")}
    mean = {e: {q: float(np.mean([r[q] for r in v])) for q in ("packing_fraction", "coordination", "bed_height")}
            for e, v in rows.items()}
    keys = ("packing_fraction", "coordination", "bed_height", "kinetic_energy", "wall_time")
    print(json.dumps({"mean": mean, "runs": {e: [{k: r[k] for k in keys} for r in v] for e, v in rows.items()}},
                     indent=1))
    for v in rows.values():
        assert all(r["kinetic_energy"] < 1e-10 for r in v)  # settled
    lig, ref = mean["liggghts"], mean["reference"]
    assert abs(ref["packing_fraction"] / lig["packing_fraction"] - 1) < 0.01
    assert abs(ref["coordination"] / lig["coordination"] - 1) < 0.03


def test_source_size_pour(tmp_path):
    out = {}
    for engine, extra in (("liggghts", {"np_ranks": 2}), ("reference", {})):
        s = _pour(tmp_path, engine, n=10000, width=0.015, **extra)
        out[engine] = {k: s[k] for k in ("n_particles", "packing_fraction", "coordination", "bed_height",
                                         "kinetic_energy", "wall_time", "prepare_time", "setup_time")}
    print(json.dumps(out, indent=1))
    for s in out.values():
        assert s["kinetic_energy"] < 1e-9 and 0.5 < s["packing_fraction"] < 0.7


def test_loose_column_bed_equals_insertion_bed(tmp_path):
    """The source's route (insertion at a rate from above, E2's flux per area: 1e4 /s into 3 x 1 mm for 0.2 s,
    then forming until 0.27 s and settling) against demwf's loose column (forming 0.27 s too), both on
    LIGGGHTS, 3 seeds each.  Measured (docs/reports/specimens.md): packing fraction -0.9 % (significant: the
    inserted bed is denser), coordination -3.1 % (within the seed scatter: +-2.8 % at two standard errors),
    bed height +1.3 %.  Asserted: packing within 1.5 %, coordination within 5 %, height within 3 %
    (at t_form = 0.08 s the column's coordination was 8 % lower: this test would fail there)."""
    from demwf.engines.liggghts.insertion import pour
    from demwf.specimens.statistics import bed_statistics

    exp = experiments.get("pour")
    column = [_pour(tmp_path, "liggghts", seed=s, **SOURCE_ROUTE) for s in SEEDS]
    inserted = []
    for s in SEEDS:
        p = exp.resolve({"restitution": "0.06", "seed": str(s), **{k: str(v) for k, v in SOURCE_ROUTE.items()}})
        scene = runs.build(exp, p)
        table, info = pour(scene, 2000, 1e4, 0.55 * scene.box.hi[2], tmp_path / f"insert-{s}", seed=s)
        st = bed_statistics(table.position, table.radius, np.full(len(table), scene.masses[0]), table.velocity,
                            table.omega, scene.box.lo, scene.box.hi, scene.box.periodic, floor=0.0)
        inserted.append(dict(st, wall_time=info["wall_time"]))
    keys = ("n_particles", "packing_fraction", "coordination", "bed_height", "kinetic_energy", "wall_time")
    print(json.dumps({"column": [{k: r[k] for k in keys} for r in column],
                      "inserted": [{k: r[k] for k in keys} for r in inserted]}, indent=1))
    assert all(r["n_particles"] == 2000 and r["kinetic_energy"] < 1e-10 for r in inserted)
    for q, tol in (("packing_fraction", 0.015), ("coordination", 0.05), ("bed_height", 0.03)):
        a, b = np.mean([r[q] for r in column]), np.mean([r[q] for r in inserted])
        assert abs(a / b - 1) < tol, (q, a, b)


def test_accelerated_route_equals_source_route(tmp_path):
    """The default route (forming under 4 g, gravity stepped down to 1 g) against the column forming for the
    source's 0.27 s at 1 g: reference engine, one thread, e = 0.01, dt = 5e-7 s (indent-bed's step), seeds 1-3
    (issue 30, item 3; docs/reports/specimens.md#the-accelerated-pour-2026-12-24).  Asserted: the issue's floors, mean
    packing within 0.5 % and mean coordination within 2 %; the fabric anisotropy and the force spread within
    the seed scatter (their mean difference below twice the pooled standard deviation of one bed); the
    accelerated pours at least 3 times faster."""
    sets = {"restitution": 0.01, "dt": 5e-7}
    old = [_pour(tmp_path, "reference", seed=s, **sets, **SOURCE_ROUTE) for s in SEEDS]
    new = [_pour(tmp_path, "reference", seed=s, **sets) for s in SEEDS]
    keys = ("packing_fraction", "coordination", "fabric_anisotropy", "force_cv", "force_p90", "bed_height",
            "kinetic_energy", "wall_time")
    print(json.dumps({"source route": [{k: r[k] for k in keys} for r in old],
                      "accelerated": [{k: r[k] for k in keys} for r in new]}, indent=1))
    for q, tol in (("packing_fraction", 0.005), ("coordination", 0.02)):
        a, b = np.mean([r[q] for r in old]), np.mean([r[q] for r in new])
        assert abs(b / a - 1) < tol, (q, a, b)
    for q in ("fabric_anisotropy", "force_cv", "force_p90"):
        a, b = np.array([r[q] for r in old]), np.array([r[q] for r in new])
        sd = np.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2)
        assert abs(b.mean() - a.mean()) < 2 * sd, (q, a, b)
    assert sum(r["wall_time"] for r in old) > 3 * sum(r["wall_time"] for r in new)
