"""``demwf show``, ``demwf analyse`` and ``demwf export``: finished runs and tables, read."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from demwf.cli.common import print_summary
from demwf.errors import InputError


def cmd_show(args) -> int:
    from demwf.results import summaries

    if len(args.run_dir) > 1:
        dirs = [d for d in args.run_dir if not summaries.unfinished(d)]
        if len(dirs) < len(args.run_dir):
            print(f"demwf: left out {len(args.run_dir) - len(dirs)} failed or interrupted run(s)", file=sys.stderr)
        res = summaries.spread(summaries.load(dirs), args.keys.split(",") if args.keys else None)
        print(json.dumps(res, sort_keys=True) if args.json else summaries.format_spread(res))
        return 0
    path = Path(args.run_dir[0])
    from demwf.workflows import budget, replicates

    for kind in (replicates, budget):  # a replicate set or an error budget (demwf run --replicates, --error-budget)
        rep = kind.load(path) if path.is_dir() else None
        if rep is not None:
            print(json.dumps(rep, sort_keys=True, default=float) if args.json else "\n".join(kind.lines(rep)))
            return 0
    if summaries.unfinished(path):
        raise InputError(f"RUN_DIR = {str(path)!r}: an unfinished run (failed or interrupted); its log and inputs "
                         "are kept there, it has no summary")
    s = summaries.load([path])[0]
    s["reused"] = True
    if args.json:
        print(json.dumps(s, sort_keys=True))
        return 0
    print_summary(s)
    print("  files: " + ", ".join(sorted(p.name for p in path.iterdir())))
    return 0


def cmd_analyse(args) -> int:
    from demwf.workflows.tables import SHOWN, analyse

    s = analyse(args.kind, args)
    if args.json:
        print(json.dumps(s, sort_keys=True, default=str))
    else:
        print_summary(s, SHOWN[args.kind])
    return 0


def cmd_export(args) -> int:
    from demwf.results.vtk import export

    if args.format != "vtk":
        raise InputError(f"export format = {args.format!r}: allowed values vtk")
    if args.every < 1:
        raise InputError(f"--every = {args.every}: allowed range [1, inf) frames")
    out = export(args.run_dir, args.output, every=args.every)
    print(out)
    return 0


def add(sub) -> None:
    p = sub.add_parser("show", help="print the summary of a finished run; of several: mean, standard deviation, "
                       "min and max of every property per experiment and engine")
    p.add_argument("run_dir", nargs="+")
    p.add_argument("--keys", default=None, help="several runs: only these summary keys (comma-separated)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_show)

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
