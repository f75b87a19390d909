"""Speed against accuracy: a knob swept (demwf.sweeps), each property's error against its cost, the Pareto front.

``demwf chart speed-accuracy EXPERIMENT`` sweeps one knob that trades cost
for accuracy (default: the time step as a fraction of the Rayleigh step,
0.02 to 1) on the chosen engines and, for every property of the experiment,
plots its relative error against the run's wall time (less the one-off
Numba compile of the reference engine's first run in a process) and against
its particle-steps, marks the Pareto front (the points no other point beats in
both cost and error) and writes the table beside the PNG.

The converged reference of a property is its **analytic value** where the
experiment reports one (``analytic_<property>`` in the summary; the
restitution's is the scene's input), otherwise the value of the most
expensive point of the same engine (most particle-steps), which is then left
out of the error plot.  With a time-step knob the **measured order** of each
property is the slope of log(error) against log(dt) fitted over the points
whose error is at least 10 times the smallest one (below that the error is
round-off or the reference's own).
"""

from __future__ import annotations

import math

import numpy as np

from .errors import InputError

#: per experiment: the default knob and its values, and the properties charted
CHARTS = {
    "impact": ("dt_fraction", ["0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"],
               ("max_force", "max_overlap", "contact_time", "restitution_normal")),
    "pair-tensile": ("dt_fraction", ["0.02", "0.05", "0.1", "0.2", "0.5", "1"],
                     ("pull_off_force", "equilibrium_overlap", "tangent_stiffness", "secant_stiffness")),
    "pair-shear": ("dt_fraction", ["0.02", "0.05", "0.1", "0.2", "0.5", "1"],
                   ("tangential_stiffness", "shear_plateau_force")),
    "pair-bonded": ("dt_fraction", ["0.02", "0.1", "0.5", "1"], ("axial_stiffness", "break_force")),
    "beam-bonded": ("dt_fraction", ["0.02", "0.05", "0.1", "0.3", "0.6"], ("tip_deflection",)),
}
DT_KNOBS = ("dt_fraction", "dt")


def reference_values(table, props) -> dict:
    """{(engine, property): (reference value, how)} (see the module docstring)."""
    out = {}
    for eng, t in table[table["status"] == "ok"].groupby("engine"):
        top = t.loc[t["particle_steps"].astype(float).idxmax()]
        for p in props:
            a = f"analytic_{p}"
            if a in t and np.isfinite(t[a].astype(float)).any():
                out[(eng, p)] = (float(t[a].astype(float).dropna().iloc[0]), "analytic")
            elif p == "restitution_normal" and "restitution" in t:
                out[(eng, p)] = (float(t["restitution"].astype(float).iloc[0]), "input")
            elif p in t:
                out[(eng, p)] = (float(top[p]), f"the most expensive point ({top['point']})")
    return out


def pareto(cost, err) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (ties kept)."""
    cost, err = np.asarray(cost, float), np.asarray(err, float)
    keep = np.ones(len(cost), bool)
    for k in range(len(cost)):
        better = (cost <= cost[k]) & (err <= err[k]) & ((cost < cost[k]) | (err < err[k]))
        keep[k] = not better.any()
    return keep & np.isfinite(err)


def order(knob_values, err) -> float:
    """Slope of log(error) against log(knob) over the points with error >= 10 x the smallest (NaN: < 3 points)."""
    x, e = np.asarray(knob_values, float), np.asarray(err, float)
    ok = np.isfinite(e) & (e > 0)
    if ok.sum() < 3:
        return math.nan
    sel = ok & (e >= 10.0 * e[ok].min())
    if sel.sum() < 3:
        sel = ok
    return float(np.polyfit(np.log(x[sel]), np.log(e[sel]), 1)[0])


def error_table(table, knob: str, props):
    """Long table: one row per point and property with the value, reference, relative error, costs, Pareto."""
    import pandas as pd

    refs = reference_values(table, props)
    rows = []
    ok = table[table["status"] == "ok"]
    for _, r in ok.iterrows():
        for p in props:
            if (r["engine"], p) not in refs or p not in r:
                continue
            ref, how = refs[(r["engine"], p)]
            v = float(r[p])
            is_ref = how.startswith("the most expensive") and f"({r['point']})" in how
            err = abs(v / ref - 1.0) if ref and not is_ref else math.nan
            run_time = float(r["wall_time"]) - float(r.get("compile_time", 0.0) or 0.0)
            rows.append({"engine": r["engine"], knob: float(r[knob]), "property": p, "value": v, "reference": ref,
                         "reference_from": how, "rel_error": err, "wall_time": run_time,
                         "particle_steps": float(r["particle_steps"]), "point": int(r["point"])})
    t = pd.DataFrame(rows)
    t["pareto_wall_time"] = False
    t["pareto_particle_steps"] = False
    for (_eng, _p), g in t.groupby(["engine", "property"]):
        for cost in ("wall_time", "particle_steps"):
            t.loc[g.index, f"pareto_{cost}"] = pareto(g[cost], g["rel_error"])
    return t


def speed_accuracy(experiment: str, knob: str | None = None, values=None, engines=("reference",), fixed=None,
                   root="runs", workers: int = 1, out_dir=None, options=None):
    """Sweep the knob, chart every property's error against wall time and particle-steps; return the paths and
    the measured orders."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import sweeps
    from .engines import RunOptions
    from .experiments import get

    exp = get(experiment)
    if experiment not in CHARTS and (knob is None or values is None):
        raise InputError(f"chart speed-accuracy {experiment}: no default knob; give --knob NAME=V1,V2,... "
                         f"(charted by default: {', '.join(CHARTS)})")
    dk, dv, props = CHARTS.get(experiment, (None, None, ()))
    knob = knob or dk
    values = values or dv
    if not props:
        raise InputError(f"chart speed-accuracy {experiment}: no properties known for this experiment")
    exp.param(knob)
    grid = {knob: list(values), **{k: [v] for k, v in (fixed or {}).items()}}
    table, sweep_dir = sweeps.run(experiment, grid, list(engines), root=root, workers=workers,
                                  options=options or RunOptions(progress=False), progress=True)
    bad = table[table["status"] != "ok"]
    t = error_table(table, knob, props)
    from pathlib import Path

    out_dir = Path(out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"speed-accuracy-{experiment}-{knob}"
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    orders = {}
    for k, ((eng, p), g) in enumerate(t.groupby(["engine", "property"], sort=False)):
        g = g.sort_values(knob)
        if knob in DT_KNOBS:
            orders[f"{eng}:{p}"] = order(g[knob], g["rel_error"])
        for ax, cost in zip(axes, ("wall_time", "particle_steps")):
            lab = f"{p} ({eng})" + (f", order {orders[f'{eng}:{p}']:.2f}" if f"{eng}:{p}" in orders and ax is axes[0]
                                    else "")
            ax.loglog(g[cost], g["rel_error"], "o-", ms=4, color=f"C{k}", label=lab)
            front = g[g[f"pareto_{cost}"]]
            ax.loglog(front[cost], front["rel_error"], "o", ms=9, mfc="none", mec="k")
    axes[0].set_xlabel("wall time [s]")
    axes[1].set_xlabel("particle-steps")
    axes[0].set_ylabel("relative error against the reference")
    axes[0].legend(fontsize=7)
    fig.suptitle(f"{experiment}: speed against accuracy over {knob} = {', '.join(values)} (black rings: Pareto front)")
    fig.tight_layout()
    png = out_dir / f"{stem}.png"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    csv = out_dir / f"{stem}.csv"
    t.to_csv(csv, index=False)
    return {"png": png, "csv": csv, "orders": orders, "failed": bad[["point", "reason"]].to_dict("records"),
            "table": t}
