"""Indent one bed with one contact sub-model changed: which part of the contact law carries the response?

indent-bed's own scene and analysis, with the scene's interactions edited before the run (the bed itself is
not changed, only the law its contacts follow during the indentation).  This is how the creep study of
docs/reports/indentation.md ("The creep's mechanism, at the converged step") was run:

    python examples/contact_variants.py RUN_DIR_OF_A_FLATTENED_BED elastic 0.008 --runs runs

Other indent-bed parameters as ``--set KEY=VALUE`` (e.g. ``--set preset=source`` for the source's step and
unloading; the speed argument wins over the preset's).

Variants: ``base`` (unchanged), ``elastic`` (restitution 0.9: little damping), ``nofriction`` (sliding and
rolling friction off), ``norolling`` (rolling resistance off), ``cohesionK`` (K times the cohesion energy
density, e.g. ``cohesion10``).  Prints one JSON line with the headline figures and the run's directory.
"""

from __future__ import annotations

import argparse
import json

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

KEYS = ("indentation_stiffness", "initial_stiffness", "indentation_modulus", "indentation_modulus_low",
        "indentation_modulus_high", "elastic_limit_depth", "elastic_limit_stable", "max_force", "line_hardness",
        "wall_time")


def _all(v: float) -> list[list[float]]:
    return [[v, v], [v, v]]  # the bed's material and the indenter's


def _number(text: str) -> bool:
    try:
        return float(text) > 0
    except ValueError:
        return False


def variant(scene, name: str):
    """``scene`` with the contact law of variant ``name`` (see the module docstring)."""
    h = scene.header()
    it, ct = h["interactions"], h["contact"]
    if name == "elastic":
        it["restitution"] = _all(0.9)
    elif name == "nofriction":
        it["friction"], ct["rolling"], it["rolling_friction"] = _all(0.0), "none", None
    elif name == "norolling":
        ct["rolling"], it["rolling_friction"] = "none", None
    elif name.startswith("cohesion") and _number(name[len("cohesion"):]):
        k = float(name[len("cohesion"):])
        it["cohesion_energy_density"] = [[k * x for x in row] for row in it["cohesion_energy_density"]]
    elif name != "base":
        raise SystemExit(f"variant {name!r}: allowed values base, elastic, nofriction, norolling, cohesionK "
                         "(K a positive factor, e.g. cohesion10)")
    return scene.replace(interactions=it, contact=ct)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("bed", help="run directory of a flattened bed (flatten-bed)")
    ap.add_argument("variant")
    ap.add_argument("speed", help="loading speed [m/s]")
    ap.add_argument("--runs", default="runs")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="another indent-bed parameter")
    a = ap.parse_args()
    exp = experiments.get("indent-bed")
    sets = dict(kv.split("=", 1) for kv in a.set if "=" in kv)
    if len(sets) != len(a.set):
        raise SystemExit(f"--set {next(kv for kv in a.set if '=' not in kv)!r}: give KEY=VALUE")
    params = runs.prepared(exp, exp.resolve({**sets, "specimen": a.bed, "speed": a.speed}), a.runs)
    scene = variant(runs.build(exp, params), a.variant)
    out = runs.run_scene(scene, f"creep-{a.variant}", "reference", RunOptions(threads=a.threads, progress=False),
                         a.runs, analyse=lambda r: exp.analyse(r, params),
                         summary={"experiment": exp.name, "parameters": params, "variant": a.variant})
    print(json.dumps({"variant": a.variant, "speed": float(a.speed), "run": str(out.path),
                      **{k: out.summary.get(k) for k in KEYS}}))


if __name__ == "__main__":
    main()
