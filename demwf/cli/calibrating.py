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
    p = sub.add_parser("calibrate", help="fit model parameters to target properties (level 1: the pair)")
    p.add_argument("level", choices=("pair",), help="pair: bridge properties of pair-tensile and pair-shear")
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
    p.set_defaults(func=cmd_calibrate)
