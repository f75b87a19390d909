"""Statistics over the summaries of several finished runs (e.g. beams of different seeds).

A summary is the ``summary.json`` of a run directory (a flat mapping, SI
units).  :func:`spread` groups summaries by experiment and engine and gives,
for every key that holds a finite number in each of them, the count, mean,
sample standard deviation (``ddof = 1``; NaN for one run), minimum and
maximum.  Keys that are NaN in some runs (a property not found, e.g. no load
drop) are counted over the runs that have a number, and ``n`` says how many.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from demwf.errors import InputError

#: bookkeeping keys that are numbers but no property of the specimen
SKIPPED = ("seed", "steps", "particle_steps", "compile_time", "prepare_time", "setup_time", "dt")


def unfinished(run_dir) -> bool:
    """Whether ``run_dir`` is a run kept after a failure or an interrupt (``<hash>.failed-*``,
    ``<hash>.interrupted-*``: demwf.workflows.runs)."""
    name = Path(run_dir).name
    return ".failed-" in name or ".interrupted-" in name


def load(run_dirs) -> list[dict]:
    """The summaries of finished run directories, with ``run_dir`` set; a clear error for any other path."""
    out = []
    for d in map(Path, run_dirs):
        f = d / "summary.json"
        if not d.exists():
            raise InputError(f"RUN_DIR = {str(d)!r}: no such file or directory")
        if not d.is_dir():
            raise InputError(f"RUN_DIR = {str(d)!r}: not a directory (give the run's directory)")
        if not f.exists():
            raise InputError(f"RUN_DIR = {str(d)!r}: holds no summary.json (not a finished demwf run)")
        try:
            s = json.loads(f.read_text())
        except (ValueError, UnicodeDecodeError):
            raise InputError(f"RUN_DIR = {str(d)!r}: its summary.json is not valid JSON (truncated?)") from None
        if not isinstance(s, dict):
            raise InputError(f"RUN_DIR = {str(d)!r}: its summary.json holds no summary")
        s.setdefault("run_dir", str(d))
        out.append(s)
    return out


def _number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def spread(summaries: list[dict], keys=None) -> dict:
    """Count, mean, standard deviation, minimum, maximum of every numeric key per (experiment, engine).

    Parameters
    ----------
    summaries : list of dict
        Run summaries (``summary.json`` contents).
    keys : sequence of str, optional
        The keys to reduce (default: every key that is a number in at least one summary, less
        :data:`SKIPPED`).

    Returns
    -------
    dict
        ``{"experiment/engine": {"runs": int, "keys": {key: {"n", "mean", "std", "min", "max"}}}}``; the
        values keep the summaries' units (SI).
    """
    groups: dict[str, list[dict]] = {}
    for s in summaries:
        groups.setdefault(f"{s.get('experiment', '?')}/{s.get('engine', '?')}", []).append(s)
    out = {}
    for g, ss in groups.items():
        ks = keys or sorted({k for s in ss for k, v in s.items() if _number(v) and k not in SKIPPED})
        table = {}
        for k in ks:
            vals = [float(s[k]) for s in ss if _number(s.get(k)) and math.isfinite(float(s[k]))]
            if not vals:
                table[k] = {"n": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan}
                continue
            n = len(vals)
            mean = math.fsum(vals) / n
            std = math.sqrt(math.fsum((v - mean) ** 2 for v in vals) / (n - 1)) if n > 1 else math.nan
            table[k] = {"n": n, "mean": mean, "std": std, "min": min(vals), "max": max(vals)}
        out[g] = {"runs": len(ss), "keys": table}
    return out


def format_spread(res: dict) -> str:
    """A plain-text table of :func:`spread`'s result, one block per experiment and engine."""
    lines = []
    for g, block in res.items():
        lines.append(f"{g}: {block['runs']} runs")
        lines.append(f"  {'key':34s} {'n':>3s} {'mean':>12s} {'std':>11s} {'std/mean':>9s} {'min':>12s} {'max':>12s}")
        for k, v in block["keys"].items():
            rel = abs(v["std"] / v["mean"]) if v["mean"] and v["std"] == v["std"] else math.nan
            lines.append(f"  {k:34s} {v['n']:3d} {v['mean']:12.5g} {v['std']:11.3g} {rel:9.2%} "
                         f"{v['min']:12.5g} {v['max']:12.5g}")
    return "\n".join(lines)
