"""The ``demwf`` command line.

    demwf list
    demwf params EXPERIMENT
    demwf generate EXPERIMENT|SCENE_FILE [--set NAME=VALUE ...] [-o DIR]
    demwf run EXPERIMENT|SCENE_FILE [--engine liggghts|reference] [--set NAME=VALUE ...] [--np N]
              [--threads N] [--json] [--force] [--vtk] [--auto]
    demwf show RUN_DIR                    (several: mean and spread per engine, --keys k1,k2)
    demwf sweep EXPERIMENT|SCENE_FILE --grid NAME=V1,V2 [--grid ...] [--engine E ...] [--workers N]
                [--executor local|dask] [--scheduler ADDRESS] [--retry-failed]
    demwf chart speed-accuracy EXPERIMENT [--knob NAME=V1,V2,...] [--reference V] [--set NAME=V] [--engine E ...]
    demwf chart stability EXPERIMENT --stiffness NAME=V1,V2 [--dt F1,F2,...] [--set NAME=V] [--engine E ...]
    demwf export vtk RUN_DIR [-o DIR] [--every K]
    demwf analyse indentation FILE --radius R --width W [--depth-column C --force-column C]
    demwf analyse bending FILE --span L --width W --height H [--deflection-column C --force-column C]
    demwf bench [--sizes 1000,10000,50000] [--steps N] [--json]
    demwf bench setup [--sizes 10000,50000,200000]
    demwf bench indent|bend [--preset small|full] [--specimen RUN_DIR] [--parallel 2]
    demwf bench parts [--specimen RUN_DIR]
    demwf bench threads [--specimen RUN_DIR] [--parallel 2]
    demwf bench compile

For an experiment, a value list ``--set mu=0.1,0.2`` runs one scene per value
(all combinations when several parameters have lists).  For a scene file
(``.toml``, ``.json`` or a directory with ``scene.json``), ``--set`` takes a
dotted path into the file and a JSON value: ``--set stages.0.steps=200``,
``--set particles.nx=40``.  Errors are one line on stderr with a non-zero
exit code: 2 bad input, 3 engine failure; an interrupted run (Ctrl-C or
SIGTERM) stops the engine's processes, is kept as ``*.interrupted-*`` and
exits with 130 (SIGINT) or 143 (SIGTERM).
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

from . import __version__, experiments, runs
from .engines import RunOptions
from .errors import DemwfError, InputError

#: summary keys printed by ``demwf run`` (when present), in this order
SHOWN = (
    "pull_off_force", "equilibrium_overlap", "tangent_stiffness", "secant_stiffness", "bridge_modulus",
    "bridge_strength", "force_law_max_rel_error", "tangential_stiffness", "analytic_tangential_stiffness",
    "shear_plateau_force", "coulomb_limit", "bridge_shear_modulus", "shear_strength",
    "max_force", "max_overlap", "contact_time", "restitution_normal", "restitution_tangential", "rebound_angle",
    "spin_after", "indentation_stiffness", "elastic_limit_depth", "elastic_limit_force", "indentation_modulus",
    "tabor_yield", "unloading_stiffness", "contact_depth", "indentation_modulus_unloading", "hardness",
    "contact_half_width", "line_contact_modulus", "line_hardness", "max_depth", "unloading_reason",
    "flexural_stiffness", "flexural_modulus", "flexural_modulus_timoshenko", "elastic_limit_deflection",
    "elastic_limit_stress", "n_load_drops", "first_drop_deflection", "first_drop_force", "flexural_yield",
    "first_drop_reason", "flexural_strength", "flexural_stress_conventional", "failure_side",
    "residual_deflection", "beam_width", "beam_height", "span",
    "n_particles", "packing_fraction", "coordination", "bed_height", "kinetic_energy", "max_speed", "rms_speed",
    "settle_rms_speed", "stable",
)
UNITS = {
    "pull_off_force": "N", "equilibrium_overlap": "m", "tangent_stiffness": "N/m", "secant_stiffness": "N/m",
    "bridge_modulus": "Pa", "bridge_strength": "Pa", "tangential_stiffness": "N/m",
    "analytic_tangential_stiffness": "N/m", "shear_plateau_force": "N", "coulomb_limit": "N",
    "bridge_shear_modulus": "Pa", "shear_strength": "Pa", "wall_time": "s", "dt": "s",
    "max_force": "N", "max_overlap": "m", "contact_time": "s", "rebound_angle": "deg", "spin_after": "rad/s",
    "bed_height": "m", "kinetic_energy": "J", "max_speed": "m/s", "indentation_stiffness": "N/m",
    "elastic_limit_depth": "m", "elastic_limit_force": "N", "indentation_modulus": "Pa", "tabor_yield": "Pa",
    "unloading_stiffness": "N/m", "contact_depth": "m", "indentation_modulus_unloading": "Pa", "hardness": "Pa",
    "contact_half_width": "m", "line_contact_modulus": "Pa", "line_hardness": "Pa", "max_depth": "m",
    "flexural_stiffness": "N/m", "flexural_modulus": "Pa", "flexural_modulus_timoshenko": "Pa",
    "elastic_limit_deflection": "m", "elastic_limit_stress": "Pa", "first_drop_deflection": "m",
    "first_drop_force": "N", "flexural_yield": "Pa", "flexural_strength": "Pa",
    "flexural_stress_conventional": "Pa", "conventional_deflection": "m", "residual_deflection": "m",
    "beam_width": "m",
    "beam_height": "m", "span": "m",
}


def is_scene_file(target: str) -> bool:
    """True when ``target`` names a scene file or a directory with one (rather than an experiment)."""
    p = Path(target)
    return p.suffix in (".toml", ".json") or (p.is_dir() and (p / "scene.json").exists())


def _scene_overrides(items: list[str]) -> dict:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected PATH=VALUE (e.g. stages.0.steps=200)")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _options(args, **extra) -> RunOptions:
    return RunOptions(np_ranks=getattr(args, "np", 1), threads=getattr(args, "threads", None),
                      substitute_restitution=args.substitute_restitution, timeout=getattr(args, "timeout", None),
                      progress=not getattr(args, "json", False), **extra)


def _parse_sets(items: list[str]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for item in items or []:
        if "=" not in item:
            raise InputError(f"--set {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        out[name.strip()] = [v.strip() for v in value.split(",")] if value else [""]
    return out


def _combinations(exp, sets: dict[str, list[str]]) -> list[dict]:
    names = list(sets)
    combos = []
    for values in itertools.product(*(sets[n] for n in names)):
        combos.append(exp.resolve(dict(zip(names, values))))
    return combos


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def cmd_list(args) -> int:
    for name in experiments.names():
        exp = experiments.get(name)
        print(f"{name:14s} {exp.title}")
    return 0


def cmd_params(args) -> int:
    exp = experiments.get(args.experiment)
    print(f"{exp.name}: {exp.title}")
    print(f"{'name':16s} {'unit':8s} {'default':>10s}  {'allowed':22s} description")
    for p in exp.params:
        default = "derived" if p.default is None else _fmt(p.default)
        print(f"{p.name:16s} {p.unit:8s} {default:>10s}  {p.range_text():22s} {p.doc}")
    return 0


def cmd_generate(args) -> int:
    from .scene import Scene

    if is_scene_file(args.experiment):
        scene = Scene.load(args.experiment, _scene_overrides(args.set))
        out = args.output or Path("runs") / scene.experiment / f"deck-{scene.digest({'engine': 'liggghts'})}"
        print(runs.generate(scene, out, _options(args)) / "deck.in")
        return 0
    exp = experiments.get(args.experiment)
    if exp.compute is not None:
        raise InputError(f"{exp.name} needs no engine: there is no deck to generate (use 'demwf run {exp.name}')")
    combos = _combinations(exp, _parse_sets(args.set))
    if len(combos) > 1 and args.output:
        raise InputError("-o DIR takes one scene; drop the value lists or -o")
    for params in combos:
        scene = runs.build(exp, params)
        opts = _options(args, template=exp.template or "base.in.j2")
        out = args.output or Path("runs") / exp.name / f"deck-{scene.digest({'engine': 'liggghts'})}"
        print(runs.generate(scene, out, opts) / "deck.in")
    return 0


def cmd_run(args) -> int:
    from .scene import Scene

    opts = _options(args)
    summaries = []
    if is_scene_file(args.experiment):
        import time

        t0 = time.perf_counter()
        scene = Scene.load(args.experiment, _scene_overrides(args.set))
        fixed = {"scene_file": str(args.experiment), "experiment": scene.experiment}
        if getattr(args, "auto", False):
            scene, dropped = _least_physics(scene, args)
            fixed["least_physics"] = "; ".join(c.reason for c in dropped) or "nothing to drop"
        out = runs.run_scene(scene, scene.experiment, args.engine, opts, args.runs, args.force, summary=fixed,
                             t_start=t0, vtk=args.vtk)
        summaries.append(dict(out.summary, reused=out.reused))
    else:
        exp = experiments.get(args.experiment)
        given = _parse_sets(args.set)
        combos = _combinations(exp, given)
        for params in combos:
            auto = getattr(args, "auto", False)
            if auto:
                params = _auto(exp, params, given, args, opts)
                _least_physics(runs.build(exp, params), args)
            out = runs.run_experiment(exp, params, engine=args.engine, root=args.runs, force=args.force,
                                      options=opts, vtk=args.vtk, least_physics=auto)
            summaries.append(dict(out.summary, reused=out.reused))
            if not args.json:
                _print_summary(summaries[-1])
        if not args.json:
            return 0
    if args.json:
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries, sort_keys=True, default=str))
    else:
        _print_summary(summaries[0])
    return 0


def _auto(exp, params: dict, given, args, opts) -> dict:
    """``params`` with demwf.auto's choices for what was not given, and the specimen they were chosen on (so a
    new step does not make a new specimen); prints them (to stderr with --json)."""
    from .auto import prepared_choices

    p, choices = prepared_choices(exp, params, given, args.runs, opts)
    out = sys.stderr if args.json else sys.stdout
    for c in choices:
        unit = exp.param(c.name).unit
        value = c.value if isinstance(c.value, str) else f"{c.value:.4g}"
        print(f"  auto {c.name} = {value}{'' if unit == '-' else ' ' + unit}: {c.reason}", file=out)
    if not choices:
        print("  auto: nothing to choose (every knob given, or none the experiment has)", file=out)
    return {**p, **{c.name: exp.param(c.name).parse(c.value) for c in choices}}


def _least_physics(scene, args):
    """demwf.auto.least_physics of ``scene``, printed (to stderr with --json)."""
    from .auto import least_physics

    scene, dropped = least_physics(scene)
    out = sys.stderr if args.json else sys.stdout
    for c in dropped:
        print(f"  auto {c.name} = {c.value}: {c.reason}", file=out)
    if not dropped:
        print("  auto: the least physics - every contact sub-model of the scene can act, none dropped", file=out)
    return scene, dropped


def _print_summary(s: dict) -> None:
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
    keys = [k for k in SHOWN if k in s] or [k for k in s if isinstance(s[k], float)]
    keys += [k for k in sorted(s) if k.endswith(("_max_force", "_final_force_z")) and k not in keys]
    for k in keys:
        extra = ""
        if f"analytic_{k}" in s and k != "tangential_stiffness":
            extra = f"   (analytic {s[f'analytic_{k}']:.6g}, rel. error {s[f'{k}_rel_error']:+.2e})"
        elif k == "tangential_stiffness":
            extra = f"   (rel. error {s['tangential_stiffness_rel_error']:+.2e})"
        elif k == "shear_plateau_force":
            extra = f"   (vs Coulomb limit: {s['plateau_rel_error']:+.2e})"
        unit = UNITS.get(k, "N" if k.endswith(("_max_force", "_final_force_z")) else "")
        print(f"  {k:28s} {_fmt(s[k]):>14s} {unit}{extra}")
    if s.get("warning"):
        print(f"  WARNING: {s['warning']}")


def cmd_sweep(args) -> int:
    from . import sweeps

    grid = sweeps.parse_grid(args.grid)
    opts = RunOptions(np_ranks=args.np, threads=args.threads, substitute_restitution=args.substitute_restitution,
                      timeout=args.timeout, progress=False)
    table, out_dir = sweeps.run(args.experiment, grid, args.engine or ["liggghts"], root=args.runs,
                                workers=args.workers, executor=args.executor, scheduler=args.scheduler,
                                options=opts, retry_failed=args.retry_failed, progress=not args.json)
    if args.json:
        print(table.to_json(orient="records", default_handler=str))
        return 0
    counts = table["status"].value_counts().to_dict() if len(table) else {}
    reused = int(table["reused"].fillna(False).astype(bool).sum()) if len(table) else 0
    print(f"sweep {args.experiment}: {len(table)} points ({', '.join(f'{v} {k}' for k, v in counts.items())}; "
          f"{reused} taken from earlier runs)")
    print(f"table: {out_dir / 'results.csv'} and {out_dir / 'results.parquet'}")
    for _, r in table[table["status"] == "failed"].iterrows():
        print(f"  failed point {r['point']}: {r['reason']}")
    return 0


def cmd_chart(args) -> int:
    from . import charts, sweeps

    knob, values = None, None
    if args.knob:
        (knob, values), = sweeps.parse_grid([args.knob]).items()
    fixed = {k: v[0] for k, v in sweeps.parse_grid(args.set).items()} if args.set else {}
    opts = RunOptions(np_ranks=args.np, threads=args.threads, substitute_restitution=args.substitute_restitution,
                      progress=False)
    if args.kind == "stability":
        if not args.stiffness:
            raise InputError("chart stability: give --stiffness NAME=V1,V2,... (e.g. harmonic_stiffness=1e5,1e6)")
        (name, vals), = sweeps.parse_grid([args.stiffness]).items()
        dts = [v.strip() for v in args.dt.split(",") if v.strip()]
        out = charts.stability_map(args.experiment, dts, name, vals, args.engine or ["reference"], fixed, args.runs,
                                   args.workers, args.output, opts)
        print(f"chart: {out['png']}\ntable: {out['csv']}")
        print(out["boundaries"].to_string(index=False))
        return 0
    out = charts.speed_accuracy(args.experiment, knob, values, args.engine or ["reference"], fixed, args.runs,
                                args.workers, args.output, opts, with_auto=args.auto, reference=args.reference)
    print(f"chart: {out['png']}\ntable: {out['csv']}")
    if out["auto"] is not None:
        print(f"  --auto's choice (starred): {out['auto'].name} = {out['auto'].value:.4g} ({out['auto'].reason})")
    for k, v in out["orders"].items():
        print(f"  measured order {k}: {v:.3f}")
    for f in out["failed"]:
        print(f"  failed or unstable point {f['point']}: {f['reason']}")
    return 0


def cmd_show(args) -> int:
    from . import summaries

    if len(args.run_dir) > 1:
        dirs = [d for d in args.run_dir if not summaries.unfinished(d)]
        if len(dirs) < len(args.run_dir):
            print(f"demwf: left out {len(args.run_dir) - len(dirs)} failed or interrupted run(s)", file=sys.stderr)
        res = summaries.spread(summaries.load(dirs), args.keys.split(",") if args.keys else None)
        print(json.dumps(res, sort_keys=True) if args.json else summaries.format_spread(res))
        return 0
    path = Path(args.run_dir[0])
    s = summaries.load([path])[0]
    s["reused"] = True
    if args.json:
        print(json.dumps(s, sort_keys=True))
        return 0
    _print_summary(s)
    print("  files: " + ", ".join(sorted(p.name for p in path.iterdir())))
    return 0


def cmd_analyse(args) -> int:
    from .user_tables import analyse

    s = analyse(args.kind, args)
    if args.json:
        print(json.dumps(s, sort_keys=True, default=str))
    else:
        _print_summary(s)
    return 0


def cmd_export(args) -> int:
    from .vtk import export

    if args.format != "vtk":
        raise InputError(f"export format = {args.format!r}: allowed values vtk")
    if args.every < 1:
        raise InputError(f"--every = {args.every}: allowed range [1, inf) frames")
    out = export(args.run_dir, args.output, every=args.every)
    print(out)
    return 0


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--sizes = {text!r}: expected a comma-separated list of particle counts") from None
    if any(n < 8 for n in sizes):
        raise InputError(f"--sizes = {text}: allowed range [8, inf) particles each")
    return sizes


def cmd_bench(args) -> int:
    from . import bench

    if args.steps is not None and args.steps < 1:
        raise InputError(f"--steps = {args.steps}: allowed range [1, inf)")
    if args.what in bench.END_TO_END:
        res = bench.end_to_end_table(args.preset, args.specimen, parallel=args.parallel, repeats=args.repeats,
                                     what=args.what)
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_end_to_end(res))
        return 0
    if args.what == "parts":
        res = bench.parts_table(args.specimen)
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_parts(res))
        return 0
    if args.what == "threads":
        if args.parallel < 2:
            raise InputError(f"--parallel = {args.parallel}: allowed range [2, inf) threads for bench threads")
        res = bench.threads_table(args.specimen, threads=args.parallel)
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_threads(res))
        return 0
    if args.what == "compile":
        res = bench.compile_table()
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_compile(res))
        return 0
    if args.what == "setup":
        res = bench.setup_table(_sizes(args.sizes or "10000,50000,200000"), steps=args.steps or 200)
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_setup(res))
        return 0
    res = bench.run(_sizes(args.sizes or "1000,10000,50000"), args.steps, args.repeats)
    print(json.dumps(res, sort_keys=True) if args.json else bench.format_table(res))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="demwf", description="Virtual material tests with DEM.")
    ap.add_argument("--version", action="version", version=f"demwf {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the experiments").set_defaults(func=cmd_list)
    p = sub.add_parser("params", help="parameters of an experiment: unit, default, allowed range")
    p.add_argument("experiment")
    p.set_defaults(func=cmd_params)
    for name, func, hlp in (("generate", cmd_generate, "write the LIGGGHTS deck, data file and meshes only"),
                            ("run", cmd_run, "generate, run, analyse, plot")):
        p = sub.add_parser(name, help=hlp)
        p.add_argument("experiment", metavar="EXPERIMENT|SCENE_FILE")
        p.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter (VALUE may be a list a,b,c)")
        p.add_argument("--substitute-restitution", type=float, metavar="E",
                       help="run LIGGGHTS with restitution E (0.05 < E <= 1) where the scene's value is out of its range")
        p.set_defaults(func=func)
        if name == "generate":
            p.add_argument("-o", "--output", metavar="DIR", help="directory for deck.in and scene.json")
        else:
            p.add_argument("--engine", default="liggghts", help="engine (default liggghts)")
            p.add_argument("--np", type=int, default=1, help="MPI ranks for LIGGGHTS (default 1)")
            p.add_argument("--threads", type=int, default=None,
                           help="threads of the reference engine (default: 1 below 2000 particles, else all cores)")
            p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
            p.add_argument("--force", action="store_true", help="run again even if a finished run exists")
            p.add_argument("--runs", default="runs", metavar="DIR", help="root of the run directories (default runs)")
            p.add_argument("--timeout", type=float, default=None, metavar="S", help="time limit of one run [s]")
            p.add_argument("--vtk", action="store_true", help="also write VTK files of the frames and tools (vtk/)")
            p.add_argument("--auto", action="store_true",
                           help="choose the time step from the stiffest interaction and a quasi-static loading "
                                "speed for what --set does not give, drop contact sub-models that cannot act "
                                "(a scene file: only that), and print the choices (demwf.auto)")
    p = sub.add_parser("bench", help="reference engine vs LIGGGHTS: speed on a settled bed, or setup time and memory")
    p.add_argument("what", nargs="?", default="speed", choices=("speed", "setup", "indent", "bend", "parts", "threads",
                                                                     "compile"))
    p.add_argument("--sizes", default=None, help="particle counts (default 1000,10000,50000; setup: 10000,50000,200000)")
    p.add_argument("--steps", type=int, default=None, help="steps per run (default 2e7 / N, at least 200)")
    p.add_argument("--repeats", type=int, default=1, help="runs per configuration; the fastest counts")
    p.add_argument("--preset", default="small", choices=("small", "full"),
                   help="indent, bend: the preset of indent-bed or bend-3pt")
    p.add_argument("--specimen", default=None, metavar="RUN_DIR",
                   help="indent: a flattened E2 bed, bend: a formed beam (default: made as demwf run does); "
                   "parts, threads: a saved bed profiled beside the bench bed")
    p.add_argument("--parallel", type=int, default=2,
                   help="indent, bend: reference threads = LIGGGHTS ranks; threads: the threads (default 2)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench)
    p = sub.add_parser("analyse", help="analyse a force-depth or force-deflection table demwf did not produce")
    p.add_argument("kind", choices=("indentation", "bending"))
    p.add_argument("file", help="CSV with a header naming the columns (SI units unless scaled), or a number "
                   "table such as a LIGGGHTS fix print file (columns by 0-based index)")
    p.add_argument("--radius", type=float, help="indentation: indenter radius [m]")
    p.add_argument("--width", type=float, help="indentation: indenter length in contact (the periodic width) [m]; "
                   "bending: beam width [m]")
    p.add_argument("--span", type=float, help="bending: distance between the supports [m]")
    p.add_argument("--height", type=float, help="bending: beam height [m]")
    p.add_argument("--poisson", type=float, default=0.25, help="bending: the beam's Poisson ratio for the shear "
                   "(Timoshenko) correction (default 0.25)")
    p.add_argument("--depth-column", default=None, help="indentation: depth column (name in a CSV, index otherwise)")
    p.add_argument("--deflection-column", default=None, help="bending: deflection column (name or index)")
    p.add_argument("--force-column", default=None, help="force column (name in a CSV, 0-based index otherwise)")
    p.add_argument("--depth-scale", type=float, default=1.0, help="multiply depths by this to get m (default 1)")
    p.add_argument("--deflection-scale", type=float, default=1.0, help="multiply deflections by this to get m")
    p.add_argument("--force-scale", type=float, default=1.0, help="multiply forces by this to get N (default 1)")
    p.add_argument("--resolution", type=float, default=0.0, help="indentation: depth resolution [m]: a smaller "
                   "elastic recovery is reported as not resolved")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="output directory (default FILE-KIND)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_analyse)
    p = sub.add_parser("export", help="write a finished run's frames and tools for ParaView")
    p.add_argument("format", choices=("vtk",))
    p.add_argument("run_dir")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="output directory (default RUN_DIR/vtk)")
    p.add_argument("--every", type=int, default=1, help="every K-th frame (default 1)")
    p.set_defaults(func=cmd_export)
    p = sub.add_parser("sweep", help="every combination of a grid, one run each (resumable); a results table")
    p.add_argument("experiment", metavar="EXPERIMENT|SCENE_FILE")
    p.add_argument("--grid", action="append", required=True, metavar="NAME=V1,V2,...",
                   help="values of one parameter (an experiment's, or a dotted path of a scene file)")
    p.add_argument("--engine", action="append", default=None, help="engine(s) (repeat for several; default liggghts)")
    p.add_argument("--workers", type=int, default=1, help="points run at once (default 1)")
    p.add_argument("--executor", default="local", choices=("local", "dask"),
                   help="local processes, or a dask.distributed cluster (default local)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="dask: the scheduler's address (default: start a local cluster of --workers processes)")
    p.add_argument("--retry-failed", action="store_true", help="run the points that failed before again")
    p.add_argument("--np", type=int, default=1, help="MPI ranks per LIGGGHTS point (default 1)")
    p.add_argument("--threads", type=int, default=None, help="threads per reference-engine point")
    p.add_argument("--substitute-restitution", type=float, metavar="E", help="as for demwf run")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="time limit of one point [s]")
    p.add_argument("--runs", default="runs", metavar="DIR", help="root of the run directories (default runs)")
    p.add_argument("--json", action="store_true", help="print the table as JSON records")
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser("chart", help="speed against accuracy: a knob swept, each property's error against its cost")
    p.add_argument("kind", choices=("speed-accuracy", "stability"))
    p.add_argument("experiment")
    p.add_argument("--knob", default=None, metavar="NAME=V1,V2,...",
                   help="the knob and its values (default per experiment: dt_fraction 0.02 to 1)")
    p.add_argument("--dt", default="0.25,0.5,1,1.5,2,3", metavar="F1,F2,...",
                   help="stability: time steps as fractions of the Rayleigh step")
    p.add_argument("--stiffness", default=None, metavar="NAME=V1,V2,...",
                   help="stability: the stiffness parameter and its values")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter")
    p.add_argument("--engine", action="append", default=None, help="engine(s) (default reference)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--auto", action="store_true",
                   help="speed-accuracy: add the value demwf run --auto chooses for the knob (starred)")
    p.add_argument("--reference", default=None, metavar="VALUE",
                   help="speed-accuracy: the knob value whose point is the reference (a model choice, e.g. "
                   "--knob cohesion=sjkr,sjkr2 --reference sjkr; the cores threads / np: default their smallest)")
    p.add_argument("--np", type=int, default=1)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--substitute-restitution", type=float, metavar="E")
    p.add_argument("--runs", default="runs", metavar="DIR")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="where the PNG and CSV go (default: the "
                   "sweep's directory)")
    p.set_defaults(func=cmd_chart)
    p = sub.add_parser("show", help="print the summary of a finished run; of several: mean, standard deviation, "
                       "min and max of every property per experiment and engine")
    p.add_argument("run_dir", nargs="+")
    p.add_argument("--keys", default=None, help="several runs: only these summary keys (comma-separated)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_show)
    return ap


def main(argv=None) -> int:
    from .interrupts import Terminated, install

    args = build_parser().parse_args(argv)
    install()
    try:
        return args.func(args)
    except DemwfError as exc:
        print(f"demwf: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt as exc:
        name = "SIGTERM" if isinstance(exc, Terminated) else "interrupt"
        print(f"demwf: {name}: the engine was stopped; the unfinished run was kept as *.interrupted-* and is not "
              "reused", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130


if __name__ == "__main__":
    sys.exit(main())
