"""Does the bed's route change E2's indentation?  The source's insertion against demwf's loose column.

The source grew its E2 bed by inserting spheres at a constant rate from above (LIGGGHTS ``fix
insert/rate/region``); demwf's ``pour`` lets a loose column fall as a whole.  For each seed this script makes
both beds on LIGGGHTS with the source's forming (0.27 s at 1 g and low friction, then 0.04 s of settling):

* the column: ``demwf run pour`` with the source's route (``form_gravity=1 t_form=0.27 t_relax=0
  t_settle=0.04``), on LIGGGHTS;
* the inserted bed: :func:`demwf.engines.liggghts.insertion.pour`, E2's flux per area (``n`` spheres at
  ``n / 0.2 s`` into the column's box above 55 % of its height), the same stages.

LIGGGHTS needs a restitution above 0.05, so both beds form at 0.06.  Each bed is then flattened and indented
in the same way on the reference engine (flatten-bed at its defaults and indent-bed's plate step; indent-bed
at the step and restitution of its defaults and the given speed), and the script prints one JSON line per bed:
the bed's statistics, the headline figures with ``initial_stiffness`` (the slope over the first 100 um) and the
slope from 100 to 200 um, which do not move with the automatic elastic limit.  This is the "bed" row of the gap to the source in
docs/reports/indentation.md:

    python examples/inserted_bed.py --seeds 1 2 3 --runs runs-bed
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from demwf import experiments
from demwf.analysis.indentation import window_slope
from demwf.engines import RunOptions
from demwf.engines.liggghts.insertion import pour as insert_pour
from demwf.experiments.indent_bed import PLATE_DT, load_depth
from demwf.results.result import open_run
from demwf.workflows import runs

#: the source's route on the pour (docs/reports/specimens.md)
SOURCE_ROUTE = {"form_gravity": "1", "t_form": "0.27", "t_relax": "0", "t_settle": "0.04"}
#: E2 small as indent-bed makes it
SMALL = {"n": "4000", "width": "6e-3"}
KEYS = ("indentation_stiffness", "initial_stiffness", "indentation_modulus", "indentation_modulus_low",
        "indentation_modulus_high", "elastic_limit_depth", "elastic_limit_stable", "max_force", "line_hardness",
        "packing_fraction", "coordination", "bed_height", "wall_time")
#: the deeper window [m of depth] (the first 100 um are the summary's ``initial_stiffness``)
DEEP = (1e-4, 2e-4)


def deeper(run_dir, threshold: float = 0.01) -> dict:
    """The loading curve's least-squares slope [N/m] over DEEP and the force [N] at 100 and 200 um."""
    h, F, names, _ = load_depth(open_run(run_dir), threshold)
    load = (names == "load") & (h >= 0)
    h, F = h[load], F[load]
    return {"slope_100_200um": window_slope(h, F, *DEEP), "force_at_100um": float(np.interp(DEEP[0], h, F)),
            "force_at_200um": float(np.interp(DEEP[1], h, F))}


def inserted_pour(exp, p, root: Path, seed: int, engine_options: RunOptions):
    """The inserted bed as a run of its own (a pour scene, continued for one settling step on the reference
    engine so that flatten-bed can take it as a specimen): (run directory, insertion info)."""
    scene = runs.build(exp, p)
    n = int(p["n"])
    table, info = insert_pour(scene, n, n / 0.2, 0.55 * scene.box.hi[2], root / "inserted-raw" / f"seed{seed}",
                              seed=seed, options=engine_options)
    if info["n_inserted"] != n:
        raise SystemExit(f"seed {seed}: only {info['n_inserted']} of {n} spheres were inserted")
    settle = scene.stages[-1].model_copy(update={"name": "rest", "steps": 1, "gravity": (0.0, 0.0, -9.81)})
    bed = scene.replace(name=f"inserted-{n}-seed{seed}", particles=table, stages=[settle])
    out = runs.run_scene(bed, "inserted-bed", "reference", RunOptions(progress=False), root)
    return out.path, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--speed", default="8e-3", help="indentation speed [m/s] (default the source's)")
    ap.add_argument("--route", choices=("column", "inserted", "both"), default="both")
    ap.add_argument("--runs", default="runs")
    a = ap.parse_args()
    root = Path(a.runs)
    lig = RunOptions(progress=False, np_ranks=1)
    ref = RunOptions(progress=False, threads=1)
    pour, flat, indent = (experiments.get(n) for n in ("pour", "flatten-bed", "indent-bed"))
    for seed in a.seeds:
        p = pour.resolve({**SMALL, **SOURCE_ROUTE, "seed": str(seed), "restitution": "0.06"})
        for route in ("column", "inserted") if a.route == "both" else (a.route,):
            if route == "column":
                bed = runs.run_experiment(pour, p, engine="liggghts", root=root, options=lig)
                bed_dir, wall = bed.path, bed.summary.get("wall_time")
            else:
                bed_dir, info = inserted_pour(pour, p, root, seed, lig)
                wall = info["wall_time"]
            f = runs.run_experiment(flat, flat.resolve({"specimen": str(bed_dir), "dt": str(PLATE_DT)}),
                                    engine="reference", root=root, options=ref)
            q = indent.resolve({"specimen": str(f.path), "speed": a.speed, "source_unloading": "true"})
            r = runs.run_experiment(indent, q, engine="reference", root=root, options=ref)
            print(json.dumps({"seed": seed, "route": route, "bed": str(bed_dir), "bed_wall_time": wall,
                              "indent": str(r.path), **{k: r.summary.get(k) for k in KEYS}, **deeper(r.path)}),
                  flush=True)


if __name__ == "__main__":
    main()
