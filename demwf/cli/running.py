"""``demwf generate`` and ``demwf run``: one experiment or scene file, one run per combination of values."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from demwf import engines, experiments
from demwf.cli.common import combinations, given_parameters, options, print_summary, scene_overrides
from demwf.errors import InputError
from demwf.scene.files import is_scene_file
from demwf.specimens.sources import load_scene
from demwf.workflows import rundirs, runs


def cmd_generate(args) -> int:
    if is_scene_file(args.experiment):
        scene = load_scene(args.experiment, scene_overrides(args.set))
        out = args.output or Path("runs") / scene.experiment / f"deck-{scene.digest({'engine': runs.DECK_ENGINE})}"
        print(runs.generate(scene, out, options(args)) / "deck.in")
        return 0
    exp = experiments.get(args.experiment)
    if exp.compute is not None:
        raise InputError(f"{exp.name} needs no engine: there is no deck to generate (use 'demwf run {exp.name}')")
    combos = combinations(exp, given_parameters(args))
    if len(combos) > 1 and args.output:
        raise InputError("-o DIR takes one scene; drop the value lists or -o")
    for params in combos:
        scene = runs.build(exp, params)
        opts = options(args, template=exp.template or "base.in.j2")
        out = args.output or Path("runs") / exp.name / f"deck-{scene.digest({'engine': runs.DECK_ENGINE})}"
        print(runs.generate(scene, out, opts) / "deck.in")
    return 0


def cmd_run(args) -> int:
    opts = options(args)
    rundirs.recover_all(Path(args.runs))
    summaries = []
    if is_scene_file(args.experiment):
        import time

        t0 = time.perf_counter()
        scene = load_scene(args.experiment, scene_overrides(args.set))
        fixed = {"scene_file": str(args.experiment), "experiment": scene.experiment}
        if getattr(args, "auto", False):
            scene, dropped = _least_physics(scene, args)
            fixed["least_physics"] = "; ".join(c.reason for c in dropped) or "nothing to drop"
        out = runs.run_scene(scene, scene.experiment, args.engine, opts, args.runs, args.force, summary=fixed,
                             t_start=t0, vtk=args.vtk)
        summaries.append(dict(out.summary, reused=out.reused))
    else:
        exp = experiments.get(args.experiment)
        given = given_parameters(args)
        if getattr(args, "replicates", None) is not None or getattr(args, "error_budget", None) is not None:
            return _replicates_and_budget(exp, given, args, opts)
        plan = None
        if getattr(args, "accuracy", None) is not None:
            from demwf.workflows import accuracy

            if getattr(args, "auto", False):
                raise InputError("--accuracy and --auto: give one (--accuracy chooses from measured records, "
                                 "--auto from stability and quasi-static bounds)")
            many = [k for k, v in given.items() if len(v) > 1]
            if many:
                raise InputError(f"--set {many[0]}: one value with --accuracy (several: demwf sweep)")
            plan = accuracy.choose(exp, args.accuracy, args.engine, {k: v[0] for k, v in given.items()}, args.runs)
            print("\n".join(plan.lines()), file=sys.stderr)
            given = {**given, **{k: [f"{v:.12g}"] for k, v in plan.values.items()}}
        combos = combinations(exp, given)
        for params in combos:
            auto = getattr(args, "auto", False)
            if auto:
                params = _auto(exp, params, given, args, opts)
                _least_physics(runs.build(exp, params), args)
            out = runs.run_experiment(exp, params, engine=args.engine, root=args.runs, force=args.force,
                                      options=opts, vtk=args.vtk, least_physics=auto)
            summaries.append(dict(out.summary, reused=out.reused, **(plan.summary() if plan else {})))
            if not args.json:
                print_summary(summaries[-1])
        if not args.json:
            return 0
    if args.json:
        print(json.dumps(summaries[0] if len(summaries) == 1 else summaries, sort_keys=True, default=str))
    else:
        print_summary(summaries[0])
    return 0


def _replicates_and_budget(exp, given, args, opts) -> int:
    """``--replicates N`` (the statistical spread), ``--error-budget`` (the numerical error), or both: then the
    replicates' standard deviations are the budget's noise floor."""
    from demwf.workflows import budget, replicates

    many = [k for k, v in given.items() if len(v) > 1]
    if many:
        raise InputError(f"--set {many[0]}: one value with --replicates or --error-budget (several: demwf sweep)")
    fixed = {k: v[0] for k, v in given.items()}
    out, noise = {}, {}
    if args.replicates is not None:
        rep, _, _ = replicates.run(exp, args.replicates, args.engine, fixed, args.runs, args.workers, options=opts,
                                   progress=not args.json)
        out["replicates"] = rep
        noise = {k: st["std"] for k, st in rep["statistics"].items() if st["std"] == st["std"]}
        if not args.json:
            print("\n".join(replicates.lines(rep)))
    if args.error_budget is not None:
        knobs = [k for k in args.error_budget.split(",") if k] or None
        rep = budget.run(exp, args.engine, fixed, knobs, args.levels, args.runs, args.workers, options=opts,
                         noise=noise, progress=not args.json)
        out["error_budget"] = rep
        if not args.json:
            print("\n".join(budget.lines(rep)))
    if args.json:
        print(json.dumps(out if len(out) > 1 else next(iter(out.values())), sort_keys=True, default=float))
    return 0


def _auto(exp, params: dict, given, args, opts) -> dict:
    """``params`` with demwf.workflows.auto's choices for what was not given, and the specimen they were chosen on (so a
    new step does not make a new specimen); prints them (to stderr with --json)."""
    from demwf.workflows.auto import prepared_choices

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
    """demwf.physics.economy.least_physics of ``scene``, printed (to stderr with --json)."""
    from demwf.physics.economy import least_physics

    scene, dropped = least_physics(scene)
    out = sys.stderr if args.json else sys.stdout
    for c in dropped:
        print(f"  auto {c.name} = {c.value}: {c.reason}", file=out)
    if not dropped:
        print("  auto: the least physics - every contact sub-model of the scene can act, none dropped", file=out)
    return scene, dropped


def add(sub) -> None:
    for name, func, hlp in (("generate", cmd_generate, "write the LIGGGHTS deck, data file and meshes only"),
                            ("run", cmd_run, "generate, run, analyse, plot")):
        p = sub.add_parser(name, help=hlp)
        p.add_argument("experiment", metavar="EXPERIMENT|SCENE_FILE")
        p.add_argument("--set", action="append", metavar="NAME=VALUE", help="set a parameter (VALUE may be a list a,b,c)")
        p.add_argument("--params", metavar="FILE", help="parameters from a TOML file's [parameters] table (e.g. the "
                       "calibrated.toml of demwf calibrate); --set wins")
        p.add_argument("--substitute-restitution", type=float, metavar="E",
                       help="run LIGGGHTS with restitution E (0.05 < E <= 1) where the scene's value is out of its range")
        p.set_defaults(func=func)
        if name == "generate":
            p.add_argument("-o", "--output", metavar="DIR", help="directory for deck.in and scene.json")
            continue
        p.add_argument("--engine", default=engines.DEFAULT,
                       help=f"engine: {', '.join(engines.names())} (default {engines.DEFAULT})")
        p.add_argument("--np", type=int, default=1, help="MPI ranks for LIGGGHTS (default 1)")
        p.add_argument("--threads", type=int, default=None,
                       help="threads of the reference engine (default: 1 below 2000 particles, else all cores)")
        p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
        p.add_argument("--force", action="store_true", help="run again even if a finished run exists")
        p.add_argument("--runs", default="runs", metavar="DIR", help="root of the run directories (default runs)")
        p.add_argument("--timeout", type=float, default=None, metavar="S", help="time limit of one run [s]")
        p.add_argument("--no-wait", action="store_true",
                       help="fail at once, with one line, when another process is making the same run (default: "
                            "wait for it and reuse its result)")
        p.add_argument("--vtk", action="store_true", help="also write VTK files of the frames and tools (vtk/)")
        p.add_argument("--replicates", type=int, default=None, metavar="N",
                       help="run N random specimens (seeds seed .. seed+N-1) and report each property's mean, "
                            "standard deviation and 95 %% interval (experiments with a seed)")
        p.add_argument("--error-budget", nargs="?", const="", default=None, metavar="KNOBS",
                       help="the numerical error of each headline property: the run again with each accuracy knob "
                            "(comma-separated; default: the experiment's knobs) halved once and twice, Richardson "
                            "with the observed order; with --replicates their scatter is the noise floor")
        p.add_argument("--levels", type=int, default=3, help="--error-budget: 3 levels per knob (the order measured) "
                       "or 2 (one refinement, the knob's formal order)")
        p.add_argument("--workers", type=int, default=1, help="replicates or refined runs at a time (default 1)")
        p.add_argument("--accuracy", type=float, default=None, metavar="TOL",
                       help="the cheapest settings that the stored convergence records say keep every headline "
                            "property within the relative error TOL (printed with the predicted error and cost; "
                            "refused in one line where no record reaches it: demwf.workflows.accuracy)")
        p.add_argument("--auto", action="store_true",
                       help="choose the time step from the stiffest interaction and a quasi-static loading "
                            "speed for what --set does not give, drop contact sub-models that cannot act "
                            "(a scene file: only that), and print the choices (demwf.workflows.auto)")
