"""Speed against accuracy: a knob swept (demwf.workflows.sweeps), each property's error against its cost, the Pareto front.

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
out of the error plot.  For a knob that is a modelling choice (the cohesion
area variant, the bond law) or the cores (``threads``, ``np``: run options,
demwf.workflows.sweeps) the reference is instead **one of the knob's own values**
(``reference``: the fullest model, or one core), the point of that value on
the same engine; the cores' default reference is their smallest value, so
their error is what threads or ranks change (round-off, or its growth on a
chaotic packing) and the chart is their speed-up.  The **measured order**
of each property is the slope of log(error) against log(knob) (the time step:
the integrator's order; a loading speed: the rate effect's) fitted over the
points whose error is at least 10 times the smallest one (below that the error
is round-off or the reference's own).

The **noise floor** (``noise = N``, ``demwf chart speed-accuracy --noise-floor N``) is the scatter a
property shows where the knob makes no difference: the reference point is run again N times, each with
its knob changed by a relative 1e-6 (``noise_from = "perturb"``: the same specimen; a smooth problem moves
by about 1e-6, a chaotic one, a packing or a breaking beam, by its whole scatter), or on the N specimens of
the next seeds (``noise_from = "seeds"``: the specimen's scatter, for experiments with a ``seed``).  The
floor of each property is the sample standard deviation of those N + 1 values over their mean, drawn as a
band; orders are then fitted only over the points whose error exceeds twice the floor (two points are
enough), and a property with fewer such points has no order (NaN: its errors are noise, not convergence).
"""

from __future__ import annotations

import math

import numpy as np

from demwf.errors import DemwfError, InputError
from demwf.physics.stability import time_step_limit

#: errors below this are drawn at it (a reference point against itself, round-off)
FLOOR = 1e-16


def drawn_floor(err) -> float:
    """Where errors of zero are drawn: a hundredth of the smallest error above zero (so that the axis spans the
    errors, not 16 decades), never below :data:`FLOOR`."""
    e = np.asarray(err, float)
    e = e[np.isfinite(e) & (e > 0)]
    return max(FLOOR, float(e.min()) / 100.0) if len(e) else FLOOR


def _save(fig, table, out_dir, stem):
    """``stem.png`` and ``stem.csv`` (the chart's table) into ``out_dir``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    png, csv = out_dir / f"{stem}.png", out_dir / f"{stem}.csv"
    fig.savefig(png, dpi=110)
    plt.close(fig)
    table.to_csv(csv, index=False)
    return png, csv


def _matches(column, value):
    """Mask of the rows of ``column`` equal to ``value`` (text): as numbers within 1e-12 where both are."""
    try:
        x = float(value)
        col = column.astype(float)
    except (TypeError, ValueError):
        return column.astype(str) == str(value)
    return np.isclose(col, x, rtol=1e-12, atol=0.0)


def reference_values(table, props, knob: str | None = None, reference=None) -> dict:
    """{(engine, property): (reference value, how)} (see the module docstring); ``reference``: the knob's value
    whose point is the reference (text; compared as a number where the knob's column holds numbers, so that
    ``5e-7`` finds ``5e-07``)."""
    out = {}
    for eng, t in table[table["status"] == "ok"].groupby("engine"):
        if reference is not None:
            sel = t[_matches(t[knob], reference)]
            if not len(sel):
                raise DemwfError(f"chart: the reference point {knob} = {reference} of engine {eng} did not finish "
                                 f"(or is not in the sweep)")
            top = sel.iloc[0]
            for p in props:
                if p in t:
                    out[(eng, p)] = (float(top[p]), f"{knob} = {reference} ({top['point']})")
            continue
        top = t.loc[t["particle_steps"].astype(float).idxmax()]
        for p in props:
            a = f"analytic_{p}"
            if a in t and np.isfinite(t[a].astype(float)).any():
                out[(eng, p)] = (float(t[a].astype(float).dropna().iloc[0]), "analytic")
            elif (p == "restitution_normal" and "restitution" in t
                  and np.isfinite(t["restitution"].astype(float)).any()):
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


#: orders are fitted over the points whose error exceeds this many noise floors (2 sigma)
ABOVE_NOISE = 2.0

#: the relative change of the knob that makes one perturbed repeat of the reference point
PERTURBATION = 1e-6


def order(knob_values, err, noise: float | None = None) -> float:
    """Slope of log(error) against log(knob).  Without a measured ``noise`` floor (relative): over the points
    with error >= 10 x the smallest (NaN: < 3 points); with one: over the points whose error exceeds
    :data:`ABOVE_NOISE` floors (NaN: < 2 such points)."""
    x, e = np.asarray(knob_values, float), np.asarray(err, float)
    ok = np.isfinite(e) & (e > 0)
    if noise is not None and math.isfinite(noise):
        sel = ok & (e > ABOVE_NOISE * noise)
        if sel.sum() < 2:
            return math.nan
        return float(np.polyfit(np.log(x[sel]), np.log(e[sel]), 1)[0])
    if ok.sum() < 3:
        return math.nan
    sel = ok & (e >= 10.0 * e[ok].min())
    if sel.sum() < 3:
        sel = ok
    return float(np.polyfit(np.log(x[sel]), np.log(e[sel]), 1)[0])


def _same(a, b) -> bool:
    """Two knob values as text: equal as numbers where both are, else as text."""
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-9)
    except ValueError:
        return str(a) == str(b)


def derived_default(exp, knob: str, fixed: dict, engine: str, root, options=None) -> float:
    """The value a knob with a derived default (None: set by the scene, e.g. bend-3pt's step from its spheres)
    takes at ``fixed``: the defaults run (or reused: the point of that value has the same scene and hash) and the
    value read from its summary (the knob's ``summary_key``)."""
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    k = next((k for k in exp.knobs if k.param == knob and k.summary_key), None)
    if k is None:
        raise InputError(f"--record: {knob} has a derived default and {exp.name} names no summary key for it; "
                         f"chart it with --set {knob}=VALUE to record it against that value")
    base = runs.run_experiment(exp, exp.resolve(fixed), engine=engine, root=root,
                               options=options or RunOptions(progress=False))
    return float(base.summary[k.summary_key])


def noise_values(table, knob: str, props) -> dict:
    """{(engine, property): relative noise floor}: the sample standard deviation over the mean of the points
    of ``table`` (the reference point and its repeats, status ok), nan with fewer than two."""
    out = {}
    for eng, t in table[table["status"] == "ok"].groupby("engine"):
        for p in props:
            if p in t:
                v = t[p].astype(float).dropna().to_numpy()
                out[(eng, p)] = float(np.std(v, ddof=1) / abs(v.mean())) if len(v) > 1 and v.mean() else math.nan
    return out


def _repeats(exp, knob: str, value: str, n: int, noise_from: str, fixed: dict) -> dict:
    """The grid of the n repeats of the reference point ``knob = value`` (see the module docstring)."""
    if noise_from == "seeds":
        if "seed" not in {p.name for p in exp.params}:
            raise InputError(f"--noise-from seeds: {exp.name} has no random specimen (no seed parameter); "
                             "use --noise-from perturb")
        from demwf.workflows.replicates import seeds

        first = int(exp.resolve({k: v for k, v in fixed.items() if k == "seed"})["seed"])
        return {knob: [value], "seed": seeds(first, n + 1)}
    if noise_from != "perturb":
        raise InputError(f"--noise-from {noise_from}: allowed values perturb, seeds")
    try:
        x = float(value)
    except ValueError:
        raise InputError(f"--noise-floor: the knob {knob} = {value} is not a number to perturb; use "
                         "--noise-from seeds") from None
    return {knob: [value] + [f"{x * (1.0 + PERTURBATION * k):.12g}" for k in range(1, n + 1)]}


def error_table(table, knob: str, props, reference=None):
    """Long table: one row per point and property with the value, reference, relative error, costs, Pareto."""
    import pandas as pd

    refs = reference_values(table, props, knob, reference)
    rows = []
    ok = table[table["status"] == "ok"]
    for _, r in ok.iterrows():
        for p in props:
            if (r["engine"], p) not in refs or p not in r:
                continue
            ref, how = refs[(r["engine"], p)]
            v = float(r[p])
            is_ref = how.startswith("the most expensive") and how.endswith(f"({r['point']})")
            err = abs(v / ref - 1.0) if ref and not is_ref else math.nan
            run_time = float(r["wall_time"]) - float(r.get("compile_time", 0.0) or 0.0)
            kv = float(r[knob]) if isinstance(r[knob], (int, float, np.number)) else r[knob]
            rows.append({"engine": r["engine"], knob: kv, "property": p, "value": v, "reference": ref,
                         "reference_from": how, "rel_error": err, "wall_time": run_time,
                         "particle_steps": float(r["particle_steps"]), "point": int(r["point"])})
    t = pd.DataFrame(rows, columns=["engine", knob, "property", "value", "reference", "reference_from", "rel_error",
                                    "wall_time", "particle_steps", "point"])
    t["rel_error_drawn"] = t["rel_error"].clip(lower=drawn_floor(t["rel_error"]))
    t["pareto_wall_time"] = False
    t["pareto_particle_steps"] = False
    for (_eng, _p), g in t.groupby(["engine", "property"]):
        for cost in ("wall_time", "particle_steps"):
            t.loc[g.index, f"pareto_{cost}"] = pareto(g[cost], g["rel_error"])
    return t


def auto_value(exp, knob: str, fixed: dict, root="runs", options=None):
    """The value ``demwf run --auto`` takes for ``knob`` with the other parameters ``fixed`` (None: no choice)."""
    from demwf.workflows.auto import prepared_choices

    _, choices = prepared_choices(exp, exp.resolve(fixed), fixed, root, options)
    return next((c for c in choices if c.name == knob), None)


def speed_accuracy(experiment: str, knob: str | None = None, values=None, engines=("reference",), fixed=None,
                   root="runs", workers: int = 1, out_dir=None, options=None, with_auto: bool = False,
                   reference=None, noise: int = 0, noise_from: str = "perturb", record: bool = False,
                   noise_at=None):
    """Sweep the knob, chart every property's error against wall time and particle-steps; return the paths and
    the measured orders.  ``with_auto`` adds the value ``demwf run --auto`` chooses for the knob (a star on the
    chart, ``auto`` in the table); ``reference`` makes the point of that knob value the reference (the
    cores' default: their smallest value; see the module docstring); ``noise`` repeats of the reference
    point (``noise_from``: perturb or seeds; ``noise_at``: of that knob value instead, e.g. the default, where the
    reference is the costliest point to repeat) measure the noise floor, drawn as a band; ``record`` stores the
    table as a convergence record per engine in ``root/convergence`` (demwf.workflows.accuracy), the knob's
    default added to the sweep."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from demwf.engines import RunOptions
    from demwf.experiments import all_experiments, get
    from demwf.workflows import sweeps

    exp = get(experiment)
    if exp.chart is None and (knob is None or values is None):
        charted = [e.name for e in all_experiments() if e.chart is not None]
        raise InputError(f"chart speed-accuracy {experiment}: no default knob; give --knob NAME=V1,V2,... "
                         f"(charted by default: {', '.join(charted)})")
    dk, dv, props = (exp.chart.knob, exp.chart.values, exp.chart.properties) if exp.chart else (None, None, ())
    knob = knob or dk
    values = values or dv
    if not props:
        raise InputError(f"chart speed-accuracy {experiment}: no properties known for this experiment")
    values = list(values)
    cores = bool(sweeps.option_knobs(experiment, [knob]))
    if cores:
        for v in values:
            sweeps.cores_value(knob, v)
        reference = reference if reference is not None else min(values, key=int)
    else:
        exp.param(knob)
    if reference is not None and str(reference) not in values:
        raise InputError(f"--reference {reference}: not one of the knob's values ({', '.join(values)})")
    chosen = auto_value(exp, knob, dict(fixed or {}), root, options) if with_auto and not cores else None
    if chosen is not None and isinstance(chosen.value, str):
        chosen = None  # a kept text choice (the preset) is no point of its own
    if chosen is not None:
        auto_text = f"{chosen.value:.4g}"
        if all(abs(float(v) / float(auto_text) - 1) > 1e-9 for v in values):
            values.append(auto_text)
    if record:
        if cores or reference is not None:
            raise InputError("--record: a record is of an accuracy knob, not of the cores or a model choice")
        default = exp.param(knob).default
        if knob in (fixed or {}):
            default = float(exp.param(knob).parse(fixed[knob]))
        elif default is None:
            default = derived_default(exp, knob, dict(fixed or {}), engines[0], root, options)
        if not isinstance(default, (int, float)) or isinstance(default, bool):
            raise InputError(f"--record: {knob}'s default {default!r} is not a number to put the record's cost "
                             "against; chart a numerical accuracy knob")
        if all(abs(float(v) / default - 1) > 1e-9 for v in values):
            values.append(f"{default:.12g}")
    grid = {knob: list(values), **{k: [v] for k, v in (fixed or {}).items()}}
    table, sweep_dir = sweeps.run(experiment, grid, list(engines), root=root, workers=workers,
                                  options=options or RunOptions(progress=False), progress=True)
    bad = table[table["status"] != "ok"]
    if not (table["status"] == "ok").any():
        reasons = "; ".join(sorted({f"{r['status']}: {r['reason']}"[:160] for _, r in bad.iterrows()}))
        raise DemwfError(f"chart speed-accuracy {experiment}: no point of the sweep is stable, nothing to chart "
                         f"(table: {sweep_dir / 'results.csv'}; {reasons})")
    t = error_table(table, knob, props, reference)
    floors = {}
    if noise:
        if not isinstance(noise, int) or noise < 2:
            raise InputError(f"--noise-floor {noise}: allowed range [2, inf) repeats (a spread needs three points)")
        if reference is not None:
            raise InputError("--noise-floor: not with --reference (a model choice's difference is no convergence)")
        if noise_at is not None and not any(_same(noise_at, v) for v in values):
            raise InputError(f"--noise-at {noise_at}: not one of the knob's values ({', '.join(values)})")
        for eng in t["engine"].unique():
            g = t[(t["engine"] == eng)]
            ref_value = g.loc[g["particle_steps"].idxmax(), knob] if noise_at is None else noise_at
            text = f"{ref_value:.12g}" if isinstance(ref_value, (int, float, np.number)) else str(ref_value)
            rgrid = {**_repeats(exp, knob, text, noise, noise_from, dict(fixed or {})),
                     **{k: [v] for k, v in (fixed or {}).items() if k != "seed" or noise_from != "seeds"}}
            rtable, _ = sweeps.run(experiment, rgrid, [eng], root=root, workers=workers,
                                   options=options or RunOptions(progress=False), progress=True)
            floors.update(noise_values(rtable, knob, props))
    t["noise_floor"] = [floors.get((e, p), math.nan) for e, p in zip(t["engine"], t["property"])]
    t["above_noise"] = t["rel_error"] > ABOVE_NOISE * t["noise_floor"]
    t["auto"] = np.isclose(t[knob].astype(float), float(auto_text), rtol=1e-9) if chosen is not None else False
    from pathlib import Path

    out_dir = Path(out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"speed-accuracy-{experiment}-{knob}"
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), sharey=True)
    orders = {}
    for k, ((eng, p), g) in enumerate(t.groupby(["engine", "property"], sort=False)):
        g = g.sort_values(knob)
        floor = floors.get((eng, p))
        if pd.api.types.is_numeric_dtype(g[knob]) and reference is None:
            orders[f"{eng}:{p}"] = order(g[knob], g["rel_error"], floor if noise else None)
        for ax, cost in zip(axes, ("wall_time", "particle_steps")):
            o = orders.get(f"{eng}:{p}")
            lab = f"{p} ({eng})" + ("" if o is None or ax is not axes[0] else
                                    ", noise: no order" if noise and not math.isfinite(o) else f", order {o:.2f}")
            ax.loglog(g[cost], g["rel_error_drawn"], "o-" if reference is None else "o", ms=4, color=f"C{k}",
                      label=lab)
            if floor is not None and math.isfinite(floor):
                ax.axhspan(drawn_floor(t["rel_error"]), max(floor, drawn_floor(t["rel_error"])), color=f"C{k}",
                           alpha=0.12, lw=0)
            front = g[g[f"pareto_{cost}"]]
            ax.loglog(front[cost], front["rel_error_drawn"], "o", ms=9, mfc="none", mec="k")
            star = g[g["auto"].astype(bool)]
            ax.loglog(star[cost], star["rel_error_drawn"], "*", ms=13, mfc="none", mec=f"C{k}")
            if reference is not None:
                for _, r in g.iterrows():
                    v = r[knob]
                    ax.annotate(f"{v:g}" if isinstance(v, (int, float, np.number)) else str(v),
                                (r[cost], r["rel_error_drawn"]), fontsize=6,
                                xytext=(3, 3), textcoords="offset points")
    axes[0].set_xlabel("wall time [s]")
    axes[1].set_xlabel("particle-steps")
    axes[0].set_ylabel("relative error against the reference" if reference is None else
                       f"relative difference from {knob} = {reference}")
    axes[0].legend(fontsize=7)
    star = f"; stars: --auto's {knob} = {auto_text}" if chosen is not None else ""
    if floors:
        star += f"; bands: noise floor over {noise} repeats ({noise_from})"
    if reference is not None:
        star += f"; {knob} = {reference} is the reference, drawn at {drawn_floor(t['rel_error']):.0e}"
    fig.suptitle(f"{experiment}: speed against accuracy over {knob} = {', '.join(values)} (black rings: Pareto front"
                 f"{star})", fontsize=10)
    png, csv = _save(fig, t, out_dir, stem)
    stored = []
    if record:
        from demwf.workflows import accuracy

        for eng in t["engine"].unique():
            rec = accuracy.make_record(experiment, knob, eng, t, dict(fixed or {}), default, floors,
                                       command=f"demwf chart speed-accuracy {experiment} --knob {knob}="
                                       + ",".join(values) + f" --engine {eng}"
                                       + (f" --noise-floor {noise}" if noise else "")
                                       + (f" --noise-at {noise_at}" if noise and noise_at is not None else ""))
            stored.append(accuracy.write_record(rec, root))
    return {"png": png, "csv": csv, "orders": orders, "records": stored,
            "failed": bad[["point", "reason"]].to_dict("records"), "table": t, "auto": chosen, "noise": {f"{e}:{p}": v for (e, p), v in floors.items()}}


# ------------------------------------------------------------------ stability maps
def stability_map(experiment: str, dt_values, stiffness: str, stiffness_values, engines=("reference",),
                  fixed=None, root="runs", workers: int = 1, out_dir=None, options=None):
    """A sweep over the time step (as a fraction of the Rayleigh step) and one stiffness parameter: every point
    stable or not by the engines' detectors (a run fails on NaN or a particle leaving the box; ``stable =
    False`` in the summary), with each stiffness's ``2 / omega_max`` (:func:`time_step_limit`) and the
    Rayleigh step drawn; returns the paths and the boundaries per engine and stiffness."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    from demwf.engines import RunOptions
    from demwf.experiments import get
    from demwf.workflows import runs, sweeps

    exp = get(experiment)
    exp.param("dt_fraction")
    exp.param(stiffness)
    fixed = dict(fixed or {})
    grid = {"dt_fraction": list(dt_values), stiffness: list(stiffness_values), **{k: [v] for k, v in fixed.items()}}
    table, sweep_dir = sweeps.run(experiment, grid, list(engines), root=root, workers=workers,
                                  options=options or RunOptions(progress=False), progress=True)
    table["stable_point"] = (table["status"] == "ok")
    limits = {}
    for s in stiffness_values:
        p = exp.resolve({**fixed, stiffness: s, "dt_fraction": dt_values[0]})
        lim = time_step_limit(runs.build(exp, p), exp.critical_step(p) if exp.critical_step else math.inf)
        limits[float(s)] = {"limit_over_rayleigh": lim["dt_critical"] / lim["rayleigh_step"], "set_by": lim["set_by"]}
    rows = []
    for (eng, s), g in table.groupby(["engine", stiffness]):
        g = g.sort_values("dt_fraction")
        ok = g[g["stable_point"]]["dt_fraction"].astype(float)
        bad = g[~g["stable_point"]]["dt_fraction"].astype(float)
        rows.append({"engine": eng, stiffness: float(s), "largest_stable": float(ok.max()) if len(ok) else math.nan,
                     "smallest_failed": float(bad.min()) if len(bad) else math.nan,
                     "limit_2_over_omega_max": limits[float(s)]["limit_over_rayleigh"],
                     "limit_set_by": limits[float(s)]["set_by"]})
    bounds = pd.DataFrame(rows)
    from pathlib import Path

    out_dir = Path(out_dir or sweep_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stem = f"stability-{experiment}-{stiffness}"
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    marks = {0: ("o", "C0"), 1: ("s", "C1"), 2: ("^", "C2")}
    for k, eng in enumerate(engines):
        g = table[table["engine"] == eng]
        mk, col = marks.get(k, ("o", f"C{k}"))
        y = g[stiffness].astype(float) * (1.0 + 0.04 * k)
        st = g["stable_point"].to_numpy()
        ax.scatter(g["dt_fraction"].astype(float)[st], y[st], marker=mk, facecolors="none", edgecolors=col,
                   label=f"{eng}: stable")
        ax.scatter(g["dt_fraction"].astype(float)[~st], y[~st], marker="x", color=col, label=f"{eng}: failed")
    sv = sorted(limits)
    ax.plot([limits[s]["limit_over_rayleigh"] for s in sv], sv, "k-", label="2 / omega_max (linearised)")
    ax.axvline(1.0, color="r", ls="--", label="Rayleigh step")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("time step / Rayleigh step")
    ax.set_ylabel(stiffness)
    ax.set_title(f"{experiment}: stability over the time step and {stiffness}", fontsize=10)
    ax.legend(fontsize=7)
    png, csv = _save(fig, table, out_dir, stem)
    bounds.to_csv(out_dir / f"{stem}-boundaries.csv", index=False)
    return {"png": png, "csv": csv, "boundaries": bounds, "table": table}
