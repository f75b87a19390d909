"""``demwf clean``: list, then remove, the runs kept aside (failed, interrupted, replaced) older than an age."""

from __future__ import annotations

import re
import sys
from pathlib import Path

from demwf.errors import InputError
from demwf.workflows import rundirs

_UNITS = {"s": 1, "m": 60, "h": 3600, "d": 86400}


def parse_age(text: str) -> float:
    """``30m``, ``2h``, ``7d`` or seconds -> seconds."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*([smhd]?)\s*", text)
    if not m:
        raise InputError(f"--older-than {text!r}: a number with an optional unit s, m, h or d (e.g. 7d)")
    return float(m.group(1)) * _UNITS[m.group(2) or "s"]


def _size(n: int) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000


def cmd_clean(args) -> int:
    root = Path(args.runs)
    if not root.is_dir():
        raise InputError(f"--runs {root}: no such directory")
    kinds = tuple(args.kind or ("failed", "interrupted"))
    rundirs.recover_all(root)
    age = parse_age(args.older_than)
    found = [x for x in rundirs.leftovers(root, kinds) if x.age >= age]
    if not found:
        print(f"clean: nothing {'/'.join(kinds)} older than {args.older_than} under {root}")
        return 0
    for x in found:
        print(f"  {x.kind:<11} {x.age / 86400:7.2f} d  {_size(x.size):>9}  {x.path}")
    total = _size(sum(x.size for x in found))
    if not args.yes:
        if not sys.stdin.isatty():
            print(f"clean: {len(found)} runs ({total}) would be removed; give --yes to remove them without asking")
            return 0
        if input(f"remove these {len(found)} runs ({total})? [y/N] ").strip().lower() not in ("y", "yes"):
            print("clean: nothing removed")
            return 0
    rundirs.remove(found)
    print(f"clean: removed {len(found)} runs ({total})")
    return 0


def add(sub) -> None:
    p = sub.add_parser("clean", help="list and remove failed and interrupted runs older than an age")
    p.add_argument("--runs", default="runs", metavar="DIR", help="root of the run directories (default runs)")
    p.add_argument("--older-than", default="0s", metavar="AGE",
                   help="only runs kept aside at least this long ago: 30m, 12h, 7d (default: all)")
    p.add_argument("--kind", action="append", choices=rundirs.KEPT_ASIDE,
                   help="what to remove (repeatable; default failed and interrupted; 'old' = replaced by --force)")
    p.add_argument("--yes", action="store_true", help="remove without asking")
    p.set_defaults(func=cmd_clean)
