"""What the sub-commands share: reading ``--set``, run options, printing a summary."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from demwf import experiments
from demwf.engines import RunOptions
from demwf.errors import InputError


def scene_overrides(items: list[str]) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected PATH=VALUE (e.g. stages.0.steps=200)")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def options(args, **extra) -> RunOptions:
    return RunOptions(np_ranks=getattr(args, "np", 1), threads=getattr(args, "threads", None),
                      substitute_restitution=args.substitute_restitution, timeout=getattr(args, "timeout", None),
                      progress=not getattr(args, "json", False), wait=not getattr(args, "no_wait", False), **extra)


def parse_sets(items: list[str]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        out[name.strip()] = [v.strip() for v in value.split(",")] if value else [""]
    return out


def given_parameters(args) -> dict[str, list[str]]:
    """``--params FILE`` (a TOML file with a ``[parameters]`` table, e.g. a calibration's ``calibrated.toml``)
    updated with ``--set`` (which wins)."""
    out: dict[str, list[str]] = {}
    path = getattr(args, "params", None)
    if path:
        import tomllib

        try:
            data = tomllib.loads(Path(path).read_text())
        except FileNotFoundError:
            raise InputError(f"--params {path}: no such file") from None
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise InputError(f"--params {path}: not a readable TOML file ({' '.join(str(exc).split())})") from None
        table = data.get("parameters")
        if not isinstance(table, dict):
            raise InputError(f"--params {path}: expected a [parameters] table of NAME = VALUE")
        out = {k: [str(v)] for k, v in table.items()}
    return out | parse_sets(getattr(args, "set", None))


def combinations(exp, sets: dict[str, list[str]]) -> list[dict]:
    names = list(sets)
    combos = []
    for values in itertools.product(*(sets[n] for n in names)):
        combos.append(exp.resolve(dict(zip(names, values))))
    return combos


def fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def shown(s: dict) -> tuple[tuple[str, str], ...]:
    """The (key, unit) pairs to print of summary ``s``: those its experiment shows (``Experiment.shown``)."""
    name = s.get("experiment", "")
    return experiments.get(name).shown if name in experiments.names() else ()


def print_summary(s: dict, keys: tuple[tuple[str, str], ...] | None = None) -> None:
    """Print a run's summary: where it is, its engine figures, then ``keys`` ((key, unit) pairs; default: its
    experiment's shown keys), or every number when none of them is in it."""
    state = "reused" if s.get("reused") else "new"
    print(f"{s['experiment']} ({state} run) -> {s['run_dir']}")
    if "engine" in s:
        subs = s.get("substitutions") or {}
        print(f"  engine {s['engine']} {s.get('engine_version', '')}: {s['steps']} steps, "
              f"{s['particle_steps']} particle-steps, {s['wall_time']:.3g} s, dt {s['dt']:.4g} s")
        if "prepare_time" in s:
            print(f"  time before the first step: {s['prepare_time'] + s.get('setup_time', 0.0):.3g} s "
                  f"(demwf {s['prepare_time']:.3g} s, engine setup {s.get('setup_time', 0.0):.3g} s)")
        for k, v in subs.items():
            print(f"  SUBSTITUTION {k}: {v['requested']} -> {v['used']}")
    units = dict(shown(s) if keys is None else keys)
    keys = [k for k in units if k in s] or [k for k in s if isinstance(s[k], float)]
    keys += [k for k in sorted(s) if k.endswith(("_max_force", "_final_force_z")) and k not in keys]
    for k in keys:
        extra = ""
        err = s.get(f"{k}_rel_error", s.get(f"{k}_error"))
        if f"analytic_{k}" in s and k != "tangential_stiffness" and isinstance(s[f"analytic_{k}"], float):
            extra = f"   (analytic {s[f'analytic_{k}']:.6g}" + (f", rel. error {err:+.2e})" if isinstance(err, float)
                                                                else ")")
        elif k == "tangential_stiffness":
            extra = f"   (rel. error {s['tangential_stiffness_rel_error']:+.2e})"
        elif k == "shear_plateau_force":
            extra = f"   (vs Coulomb limit: {s['plateau_rel_error']:+.2e})"
        unit = units.get(k) or ("N" if k.endswith(("_max_force", "_final_force_z")) else "")
        lo, hi = s.get(f"{k}_low"), s.get(f"{k}_high")
        if not extra and isinstance(lo, float) and isinstance(hi, float) and math.isfinite(lo) and math.isfinite(hi):
            extra = f"   [{lo:.4g}, {hi:.4g}] (elastic-limit fit, 95 %)"
        print(f"  {k:28s} {fmt(s[k]):>14s} {unit}{extra}")
    bars = {k[:-len("_numerical_error_rel")]: v for k, v in s.items() if k.endswith("_numerical_error_rel")}
    if bars:
        print("  numerical error at this setting (stored convergence records, relative): "
              + ", ".join(f"{k} {v:.2g}" for k, v in bars.items()))
    if s.get("warning"):
        print(f"  WARNING: {s['warning']}")
