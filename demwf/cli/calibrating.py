"""``demwf calibrate pair``: the pair's parameters from target bridge properties (demwf.workflows.calibration)."""

from __future__ import annotations

import json
import math

from demwf.cli.common import parse_sets
from demwf.errors import InputError


def _bounds(items) -> dict:
    out = {}
    for item in items or []:
        name, _, rng = item.partition("=")
        lo, _, hi = rng.partition(":")
        try:
            out[name.strip()] = (float(lo), float(hi))
        except ValueError:
            raise InputError(f"--bound {item!r}: expected NAME=LO:HI (numbers)") from None
    return out


def cmd_calibrate(args) -> int:
    from demwf.workflows import calibration as cal

    if args.level == "bulk":
        return _bulk(args)

    targets = [cal.parse_target(t) for t in args.target or []]
    free = [f.strip() for f in (args.free or "").split(",") if f.strip()]
    overrides = {k: v[0] for k, v in parse_sets(args.set).items()}
    report, out = cal.run_pair(targets, free, overrides, _bounds(args.bound), args.runs, args.starts,
                               check=not args.no_verify, progress=not args.json)
    if args.json:
        print(json.dumps(report | {"directory": str(out)}, default=float, sort_keys=True))
        return 0
    _print(report, out)
    return 0


def _bulk(args) -> int:
    from demwf import experiments
    from demwf.workflows import bulk
    from demwf.workflows import calibration as cal

    exp = experiments.get(args.experiment)
    targets = [cal.parse_target(t, bulk.target_keys(exp)) for t in args.target or []]
    bounds = _bounds(args.bound)
    free = [f.strip() for f in (args.free or "").split(",") if f.strip()]
    missing = [f for f in free if f not in bounds]
    if missing:
        raise InputError(f"--free {missing[0]}: give its search range, --bound {missing[0]}=LO:HI")
    extra = [b for b in bounds if b not in free]
    if extra:
        raise InputError(f"--bound {extra[0]}: not a --free parameter")
    noise = {}
    for item in args.noise or []:
        k, _, v = item.partition("=")
        try:
            noise[k.strip()] = float(v)
        except ValueError:
            raise InputError(f"--noise {item!r}: expected TARGET=REL_STD (a number)") from None
        if k.strip() not in {t.name for t in targets} or not noise[k.strip()] >= 0:
            raise InputError(f"--noise {item!r}: a target's name and a relative scatter >= 0")
    fixed = {k: v[0] for k, v in parse_sets(args.set).items()}
    problem = bulk.BulkProblem(args.experiment, targets, [bulk.Free(f, *bounds[f]) for f in free], fixed, noise,
                               args.validate)
    rep, out = bulk.calibrate(problem, args.engine, args.runs, args.workers, args.budget, args.seed,
                              progress=not args.json)
    if args.json:
        print(json.dumps(rep | {"directory": str(out)}, default=float, sort_keys=True))
        return 0
    print(f"calibrate bulk {args.experiment} -> {out}: {rep['evaluations']} evaluations, {rep['finished']} finished, "
          f"{len(rep['failures'])} failed, {rep['wall_time']:.0f} s")
    for f, v in rep["best"].items():
        lo, hi = rep["intervals_95"][f]
        print(f"  {f:<18} {v:<12.5g} 95 % [{lo:.4g}, {hi:.4g}]" + ("  (at the edge of its range)"
                                                                   if f in rep["at_edge"] else ""))
    for t in rep["targets"]:
        print(f"  {t['name']:<28} target {t['target']:<11.5g} surrogate {t['predicted']:<11.5g} "
              f"simulated {t['simulated']:<11.5g}" + ("" if t["reached"] else f"  NOT REACHED: {t['why_not']}"))
    if "validation" in rep:
        v = rep["validation"]
        print(f"  left out: {v['key']} predicted {v['predicted']:.5g}, simulated {v['simulated']:.5g} "
              f"({v['rel_difference']:+.3g})")
    return 0


def _print(rep: dict, out) -> None:
    state = "reused" if rep.get("reused") else "new"
    print(f"calibrate pair ({state}) -> {out}")
    fit = rep["fit"]
    iv = rep.get("intervals_95", {})
    print("  parameter          fitted          95 % interval")
    for f, v in fit["params"].items():
        lo, hi = iv.get(f, (math.nan, math.nan))
        print(f"  {f:<18} {v:<15.6g} [{lo:.4g}, {hi:.4g}]")
    ver = rep.get("verification", {})
    print("  target                 target          closed form     simulated       sim./target - 1")
    for t in rep["targets"]:
        n = t["name"]
        sim = ver.get("measured", {}).get(n, math.nan)
        print(f"  {n:<22} {t['value']:<15.5g} {fit['predicted'][n]:<15.5g} {sim:<15.5g} {sim / t['value'] - 1:+.3g}")
    s = rep["singular_values"]
    print(f"  singular values {', '.join(f'{v:.3g}' for v in s)}; condition number {rep['condition_number']:.3g}; "
          f"rank {rep['rank']} of {len(fit['params'])}")
    for u in rep["unidentified"]:
        print(f"  not identified: {u['direction']}")
    for n, why in rep["unreachable"].items():
        print(f"  cannot reach {n}: {why}")
    costs = ", ".join(f"{st['cost']:.2g}" for st in rep["starts"])
    print(f"  {len(rep['starts'])} starts, final weighted costs {costs}; files: calibration.json, evaluations.csv, "
          "calibrated.toml, profiles.csv, *.png")


def add(sub) -> None:
    p = sub.add_parser("calibrate", help="fit model parameters to target properties (level 1: the pair; level 2: "
                       "the bulk, through a surrogate)")
    p.add_argument("level", choices=("pair", "bulk"), help="pair: bridge properties of pair-tensile and pair-shear; "
                   "bulk: summary keys of --experiment (bend-3pt: the flexural modulus and strength)")
    p.add_argument("--target", action="append", metavar="NAME=VALUE[+-U]",
                   help="a target summary value [Pa], with its uncertainty (absolute, or P%%; default 5%%): "
                        "bridge_modulus, bridge_strength, bridge_shear_modulus, shear_strength")
    p.add_argument("--free", metavar="A,B,...", help="parameters to fit: gamma, r_cohesion, tangential_scale, mu, "
                   "shear_modulus")
    p.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="a fixed parameter of the pair tests (also the start of a free one), e.g. radius, "
                        "ceramic_fraction, polymer_fraction, coordination")
    p.add_argument("--bound", action="append", metavar="NAME=LO:HI", help="search range of a free parameter "
                   "(r_cohesion: as the offset delta / d0, 0 at r_c = r)")
    p.add_argument("--starts", type=int, default=3, help="starting points (default 3)")
    p.add_argument("--no-verify", action="store_true", help="skip the two verification runs")
    p.add_argument("--runs", default="runs", metavar="DIR", help="root of the run directories (default runs)")
    p.add_argument("--json", action="store_true", help="print the report as one JSON object")
    p.add_argument("--experiment", default="bend-3pt", help="bulk: the experiment whose summary keys are the targets "
                   "(default bend-3pt)")
    p.add_argument("--engine", default="reference", help="bulk: the engine of the evaluations (default reference)")
    p.add_argument("--budget", type=int, default=60, help="bulk: evaluations at most (default 60)")
    p.add_argument("--workers", type=int, default=1, help="bulk: evaluations at a time (default 1)")
    p.add_argument("--noise", action="append", metavar="TARGET=REL_STD",
                   help="bulk: a target's scatter over specimens (relative standard deviation, e.g. from demwf run "
                        "--replicates), carried as the surrogate's noise")
    p.add_argument("--validate", default=None, metavar="KEY", help="bulk: a summary key left out of the fit, "
                   "predicted at the best set and compared with its run")
    p.add_argument("--seed", type=int, default=0, help="bulk: seed of the start design and the candidates")
    p.set_defaults(func=cmd_calibrate)
