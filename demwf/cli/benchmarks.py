"""``demwf bench``: speed, setup time and memory of the engines, measured back to back."""

from __future__ import annotations

import json

from demwf.errors import InputError


def _sizes(text: str) -> tuple[int, ...]:
    try:
        sizes = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--sizes = {text!r}: expected a comma-separated list of particle counts") from None
    if any(n < 8 for n in sizes):
        raise InputError(f"--sizes = {text}: allowed range [8, inf) particles each")
    return sizes


def cmd_bench(args) -> int:
    from demwf.workflows import bench

    if args.repeats is None:
        args.repeats = 3 if args.what == bench.SMALL else 1

    if args.steps is not None and args.steps < 1:
        raise InputError(f"--steps = {args.steps}: allowed range [1, inf)")
    if args.what == bench.SMALL:
        if args.repeats < 1:
            raise InputError(f"--repeats = {args.repeats}: allowed range [1, inf)")
        res = bench.small_table(repeats=args.repeats)
        print(json.dumps(res, sort_keys=True) if args.json else bench.format_small(res))
        return 0
    if args.what in bench.end_to_end():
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


def add(sub) -> None:
    # the experiments' bench roles, read here without importing demwf.workflows.bench (Numba: 0.35 s per start)
    from demwf import experiments

    roles = list(dict.fromkeys(e.bench.name for e in experiments.all_experiments() if e.bench is not None))
    p = sub.add_parser("bench", help="reference engine vs LIGGGHTS: speed on a settled bed, or setup time and memory")
    p.add_argument("what", nargs="?", default="speed",
                   choices=("speed", "setup", *roles, "parts", "threads", "compile"))
    p.add_argument("--sizes", default=None, help="particle counts (default 1000,10000,50000; setup: 10000,50000,200000)")
    p.add_argument("--steps", type=int, default=None, help="steps per run (default 2e7 / N, at least 200)")
    p.add_argument("--repeats", type=int, default=None,
                   help="runs per configuration; the fastest counts (default 1; small: 3)")
    p.add_argument("--preset", default="small", choices=("small", "full"),
                   help="end-to-end benches: the experiment's preset")
    p.add_argument("--specimen", default=None, metavar="RUN_DIR",
                   help="end-to-end benches: the experiment's specimen (indent: a flattened E2 bed, bend: a formed "
                   "beam; default: made as demwf run does); parts, threads: a saved bed profiled beside the bench bed")
    p.add_argument("--parallel", type=int, default=2,
                   help="end-to-end: reference threads = LIGGGHTS ranks; threads: the threads (default 2)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_bench)
