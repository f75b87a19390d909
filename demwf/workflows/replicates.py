"""Replicates: one experiment on N random specimens (seeds), and each property's mean, spread and interval.

A replicate set is a sweep over ``seed`` (demwf.workflows.sweeps: hashed runs, reused when finished, run in
parallel on local processes or dask).  Per property it reports the number of replicates that finished, the
mean, the sample standard deviation (ddof 1), the standard error and the 95 % confidence interval of the
mean from Student's t with N - 1 degrees of freedom (as ISO 178 / ASTM D790 report a mean and a standard
deviation over at least 5 specimens).  ``replicates.json`` (the statistics) sits beside the sweep's
``results.csv`` in ``ROOT/sweeps/<id>/``; ``demwf show`` reads it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from demwf.errors import InputError

FILE = "replicates.json"


def seeds(first: int, n: int) -> list[str]:
    return [str(first + k) for k in range(n)]


def statistics(table, keys) -> dict:
    """key -> {n, mean, std, sem, ci95: [lo, hi]} over the rows with status ok (nan where fewer than 2)."""
    from scipy import stats

    ok = table[table["status"] == "ok"] if len(table) else table
    out = {}
    for k in keys:
        if k not in ok or not len(ok) or ok[k].dtype.kind not in "fiu":
            continue  # text and flags (outcome, stable) have no mean
        v = ok[k].astype(float).dropna().to_numpy()
        n = len(v)
        if n == 0:
            continue
        mean = float(v.mean())
        std = float(v.std(ddof=1)) if n > 1 else math.nan
        sem = std / math.sqrt(n) if n > 1 else math.nan
        half = float(stats.t.ppf(0.975, n - 1)) * sem if n > 1 else math.nan
        out[k] = {"n": n, "mean": mean, "std": std, "sem": sem, "ci95": [mean - half, mean + half],
                  "rel_std": std / abs(mean) if mean else math.nan}
    return out


def run(exp, n: int, engine: str, fixed: dict, root="runs", workers: int = 1, executor: str = "local",
        scheduler=None, options=None, progress: bool = True):
    """``n`` replicates of experiment ``exp`` (seeds ``seed``, ``seed + 1``, ...; ``fixed``: the other
    parameters, one value each); returns (report, table, sweep directory)."""
    from demwf.engines import RunOptions
    from demwf.workflows import sweeps

    if "seed" not in {p.name for p in exp.params}:
        raise InputError(f"--replicates: {exp.name} has no random specimen (no seed parameter), so every replicate "
                         "would be the same run")
    if not (isinstance(n, int) and n >= 2):
        raise InputError(f"--replicates {n}: allowed range [2, inf) (a spread needs two specimens)")
    first = int(exp.resolve({k: v for k, v in fixed.items() if k == "seed"})["seed"])
    grid = {k: [str(v)] for k, v in fixed.items() if k != "seed"} | {"seed": seeds(first, n)}
    table, out = sweeps.run(exp.name, grid, [engine], root=root, workers=workers, executor=executor,
                            scheduler=scheduler, options=options or RunOptions(), progress=progress)
    keys = [k for k, _ in exp.shown] or [c for c in table.columns if table[c].dtype.kind == "f"]
    report = {"experiment": exp.name, "engine": engine, "replicates": n, "seeds": grid["seed"],
              "fixed": {k: v for k, v in fixed.items() if k != "seed"},
              "finished": int((table["status"] == "ok").sum()),
              "failed": {str(r["seed"]): r["reason"] for _, r in table.iterrows() if r["status"] != "ok"},
              "statistics": statistics(table, keys), "units": dict(exp.shown), "sweep_dir": str(out)}
    (out / FILE).write_text(json.dumps(report, indent=1, default=float) + "\n")
    return report, table, out


def load(directory) -> dict | None:
    """The replicate report in ``directory`` (a sweep directory), or None when it holds none."""
    p = Path(directory) / FILE
    return json.loads(p.read_text()) if p.exists() else None


def lines(report: dict) -> list[str]:
    """The report as text lines (for ``demwf run --replicates`` and ``demwf show``)."""
    out = [f"{report['experiment']}: {report['finished']} of {report['replicates']} replicates on "
           f"{report['engine']} (seeds {report['seeds'][0]}..{report['seeds'][-1]}) -> {report['sweep_dir']}",
           f"  {'property':<28} {'mean':>13} {'std':>11} {'rel.std':>8}   95 % interval of the mean"]
    for k, s in report["statistics"].items():
        unit = report["units"].get(k, "")
        lo, hi = s["ci95"]
        out.append(f"  {k:<28} {s['mean']:>13.6g} {s['std']:>11.4g} {s['rel_std']:>8.3g}   [{lo:.6g}, {hi:.6g}] "
                   f"{unit}".rstrip())
    for seed, why in report["failed"].items():
        out.append(f"  seed {seed} failed: {why}")
    return out
