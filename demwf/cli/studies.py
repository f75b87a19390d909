"""``demwf sweep`` and ``demwf chart``: many runs, a results table, speed against accuracy, stability maps."""

from __future__ import annotations

from demwf import engines
from demwf.engines import RunOptions
from demwf.errors import InputError


def cmd_sweep(args) -> int:
    from demwf.workflows import sweeps

    grid = sweeps.parse_grid(args.grid)
    opts = RunOptions(np_ranks=args.np, threads=args.threads, substitute_restitution=args.substitute_restitution,
                      timeout=args.timeout, progress=False)
    table, out_dir = sweeps.run(args.experiment, grid, args.engine or [engines.DEFAULT], root=args.runs,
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
    from demwf.workflows import charts, sweeps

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
        out = charts.stability_map(args.experiment, dts, name, vals, args.engine or [engines.CHART_DEFAULT], fixed, args.runs,
                                   args.workers, args.output, opts)
        print(f"chart: {out['png']}\ntable: {out['csv']}")
        print(out["boundaries"].to_string(index=False))
        return 0
    out = charts.speed_accuracy(args.experiment, knob, values, args.engine or [engines.CHART_DEFAULT], fixed, args.runs,
                                args.workers, args.output, opts, with_auto=args.auto, reference=args.reference,
                                noise=args.noise_floor, noise_from=args.noise_from, record=args.record,
                                noise_at=args.noise_at)
    print(f"chart: {out['png']}\ntable: {out['csv']}")
    if out["auto"] is not None:
        print(f"  --auto's choice (starred): {out['auto'].name} = {out['auto'].value:.4g} ({out['auto'].reason})")
    for k, v in out["orders"].items():
        floor = out["noise"].get(k)
        band = "" if floor is None else f" (noise floor {floor:.3g}; fitted above {charts.ABOVE_NOISE:g} floors)"
        text = "none: every error is within the noise floor" if floor is not None and v != v else f"{v:.3f}"
        print(f"  measured order {k}: {text}{band}")
    for f in out.get("records", []):
        print(f"  convergence record: {f} (demwf run {args.experiment} --accuracy TOL reads it)")
    for f in out["failed"]:
        print(f"  failed or unstable point {f['point']}: {f['reason']}")
    return 0


def add(sub) -> None:
    p = sub.add_parser("sweep", help="every combination of a grid, one run each (resumable); a results table")
    p.add_argument("experiment", metavar="EXPERIMENT|SCENE_FILE")
    p.add_argument("--grid", action="append", required=True, metavar="NAME=V1,V2,...",
                   help="values of one parameter (an experiment's, or a dotted path of a scene file)")
    p.add_argument("--engine", action="append", default=None,
                   help=f"engine(s): {', '.join(engines.names())} (repeat for several; default {engines.DEFAULT})")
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
                   help="the knob and its values (default: the experiment's own, see its reference page)")
    p.add_argument("--dt", default="0.25,0.5,1,1.5,2,3", metavar="F1,F2,...",
                   help="stability: time steps as fractions of the Rayleigh step")
    p.add_argument("--stiffness", default=None, metavar="NAME=V1,V2,...",
                   help="stability: the stiffness parameter and its values")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="a fixed parameter")
    p.add_argument("--engine", action="append", default=None,
                   help=f"engine(s): {', '.join(engines.names())} (default {engines.CHART_DEFAULT})")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--auto", action="store_true",
                   help="speed-accuracy: add the value demwf run --auto chooses for the knob (starred)")
    p.add_argument("--reference", default=None, metavar="VALUE",
                   help="speed-accuracy: the knob value whose point is the reference (a model choice, e.g. "
                   "--knob cohesion=sjkr,sjkr2 --reference sjkr; the cores threads / np: default their smallest)")
    p.add_argument("--noise-floor", type=int, default=0, metavar="N",
                   help="speed-accuracy: repeat the reference point N times to measure each property's noise "
                   "floor (a band; orders fitted above it)")
    p.add_argument("--noise-at", default=None, metavar="VALUE",
                   help="speed-accuracy: make the --noise-floor repeats at this knob value (e.g. the default) "
                   "instead of the reference point, the costliest one")
    p.add_argument("--record", action="store_true",
                   help="speed-accuracy: store the errors as a convergence record (RUNS/convergence) for "
                   "demwf run --accuracy (the knob's default is added to the values)")
    p.add_argument("--noise-from", default="perturb", choices=("perturb", "seeds"),
                   help="the repeats: the knob changed by a relative 1e-6 on the same specimen (default), or the "
                   "next seeds' specimens")
    p.add_argument("--np", type=int, default=1)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--substitute-restitution", type=float, metavar="E")
    p.add_argument("--runs", default="runs", metavar="DIR")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="where the PNG and CSV go (default: the "
                   "sweep's directory)")
    p.set_defaults(func=cmd_chart)
