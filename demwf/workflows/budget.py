"""The numerical error budget of a run: each accuracy knob refined, each headline property's error.

``demwf run NAME --error-budget`` runs the experiment at its setting, then, for each knob the experiment
declares (:class:`demwf.experiments.Knob`: a time step, a loading speed, ...), the same run with that knob
divided by its ratio once and twice (``levels = 3``; 2: once, with the knob's formal order), every other
parameter held, the specimen included (the refined runs reuse the setting's specimen, so they differ in the
knob alone).  Every run is a hashed run of a sweep (reused when finished, in parallel with ``workers``).
Per headline property and knob it reports the error of the setting's value by Richardson extrapolation
with the observed order (:mod:`demwf.analysis.convergence`), and the knobs' combined error (root sum of
squares), in the summary's units.

``budget.json`` and ``budget.csv`` go to ``ROOT/budgets/<id>/``; the summary keys are
``<property>_error_<knob>`` and ``<property>_error_numerical``.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from pathlib import Path

from demwf.analysis import convergence
from demwf.errors import InputError

FILE = "budget.json"


def _numeric(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def run(exp, engine: str, fixed: dict, knobs=None, levels: int = 3, root="runs", workers: int = 1,
        options=None, noise: dict | None = None, progress: bool = True) -> dict:
    """The error budget of ``exp`` at the parameters ``fixed`` (strings, as ``--set`` gives them) on
    ``engine``; ``knobs`` (names) selects among the experiment's knobs; ``noise`` maps a property to its
    noise floor (its unit).  Returns the report (also written to ``ROOT/budgets/<id>/``)."""
    from demwf.engines import RunOptions
    from demwf.workflows import runs, sweeps

    declared = {k.param: k for k in exp.knobs}
    if not declared:
        raise InputError(f"--error-budget: {exp.name} declares no accuracy knobs")
    chosen = list(declared) if not knobs else list(knobs)
    for name in chosen:
        if name not in declared:
            raise InputError(f"--error-budget {name}: not a knob of {exp.name}; allowed: {', '.join(declared)}")
    if levels not in (2, 3):
        raise InputError(f"--levels = {levels}: allowed values 2 (one refinement, the formal order) or 3")
    for name in chosen:
        if levels == 2 and declared[name].order is None:
            raise InputError(f"--levels 2: knob {name} of {exp.name} has no formal order; use 3 levels")
    options = options or RunOptions()
    base = runs.run_experiment(exp, exp.resolve(fixed), engine=engine, root=root, options=options)
    s0 = base.summary
    # hold every parameter the setting's run resolved (its specimen too), so a refinement moves its knob alone
    held = {k: str(v) for k, v in s0.get("parameters", {}).items() if v is not None}
    # the headline properties (not the checks among them that are themselves errors)
    keys = [k for k, _ in exp.shown if _numeric(s0.get(k)) and not k.endswith("_error")]
    rows, per_knob = [], {}
    for name in chosen:
        knob = declared[name]
        v0 = s0["parameters"].get(name)
        if v0 is None:
            v0 = s0.get(knob.summary_key) if knob.summary_key else None
        if not _numeric(v0) or v0 <= 0:
            raise InputError(f"--error-budget {name}: its value in the run is {v0!r}, not a positive number")
        values = [v0 / knob.ratio**k for k in range(1, levels)]
        grid = {k: [v] for k, v in held.items() if k != name} | {name: [repr(float(v)) for v in values]}
        table, _ = sweeps.run(exp.name, grid, [engine], root=root, workers=workers, options=options,
                              progress=progress)
        if (table["status"] != "ok").any():
            bad = table[table["status"] != "ok"].iloc[0]
            raise InputError(f"--error-budget {name}: the refined run at {name} = {bad[name]} failed: {bad['reason']}")
        table = table.assign(_v=table[name].astype(float)).sort_values("_v", ascending=False)
        per_knob[name] = {}
        for key in keys:
            series = [s0[key]] + [float(v) for v in table[key]]
            e = convergence.estimate(series, knob.ratio, knob.order, (noise or {}).get(key, 0.0))
            per_knob[name][key] = e
            rows.append({"property": key, "unit": exp.unit(key), "knob": name, "setting": v0,
                         "values": series, **e})
    combined = {k: convergence.combined([per_knob[n][k]["error"] for n in chosen]) for k in keys}
    summary_keys = {f"{k}_error_{n}": per_knob[n][k]["error"] for n in chosen for k in keys}
    summary_keys |= {f"{k}_error_numerical": combined[k] for k in keys}
    ident = hashlib.sha256(json.dumps([exp.name, engine, held, chosen, levels], sort_keys=True).encode()).hexdigest()
    out = Path(root) / "budgets" / ident[:16]
    out.mkdir(parents=True, exist_ok=True)
    report = {"experiment": exp.name, "engine": engine, "run_dir": str(base.path), "levels": levels,
              "knobs": {n: {"ratio": declared[n].ratio, "formal_order": declared[n].order} for n in chosen},
              "values": {k: s0[k] for k in keys}, "units": {k: exp.unit(k) for k in keys},
              "budget": per_knob, "combined": combined, "summary": summary_keys, "dir": str(out)}
    (out / FILE).write_text(json.dumps(report, indent=1, default=float) + "\n")
    with open(out / "budget.csv", "w", newline="") as fh:
        cols = ["property", "unit", "knob", "setting", "values", "error", "rel_error", "order", "observed_order",
                "extrapolated", "gci", "method", "levels"]
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({c: r[c] for c in cols})
    return report


def load(directory) -> dict | None:
    """The budget report in ``directory`` (``ROOT/budgets/<id>``), or None when it holds none."""
    p = Path(directory) / FILE
    return json.loads(p.read_text()) if p.exists() else None


def lines(report: dict) -> list[str]:
    """The report as text lines (``demwf run --error-budget``)."""
    out = [f"{report['experiment']} on {report['engine']}: numerical error budget ({report['levels']} levels per "
           f"knob) -> {report['dir']}",
           f"  {'property':<28} {'value':>12} {'knob':>12} {'error':>11} {'rel.':>8} {'order':>6}  method"]
    for key, value in report["values"].items():
        unit = report["units"].get(key, "")
        for knob, per in report["budget"].items():
            e = per[key]
            order = e["order"] if math.isfinite(e["order"]) else e["observed_order"]
            out.append(f"  {key:<28} {value:>12.6g} {knob:>12} {e['error']:>11.3g} {e['rel_error']:>8.2%} "
                       f"{order:>6.2f}  {e['method']} {unit}".rstrip())
        c = report["combined"][key]
        out.append(f"  {'':<28} {'':>12} {'combined':>12} {c:>11.3g} "
                   f"{(c / abs(value) if value else math.nan):>8.2%}")
    return out
