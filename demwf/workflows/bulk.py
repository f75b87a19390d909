"""Level 2 of the calibration: what level 1 leaves free, fitted to bulk targets through a Gaussian-process surrogate.

The problem: an experiment (by default bend-3pt), targets among its summary keys (e.g. the composite's flexural
modulus and strength), each with a relative uncertainty, and free parameters with bounds (searched in log
coordinates: each is positive).  The misfit of a parameter set is ``chi2 = sum ((log y - log target) / u)^2``.

The loop (sequential design, asynchronous):

* a Latin-hypercube start of ``max(5, 2 d + 1)`` points (scipy.stats.qmc, seeded);
* one Gaussian process per target on ``log y`` (scikit-learn: constant x Matern 5/2 with one length per
  parameter, the noise fixed at the measured specimen scatter: ``noise`` is the relative standard deviation of
  the targets over replicate specimens, carried as the GP's ``alpha``; a fitted white-noise term where none is
  given);
* as soon as one evaluation finishes (not in epochs), the GPs are refitted and the next point is the minimum,
  over 4 096 Sobol candidates (those nearer a finished evaluation than a failed one: failures mark where runs
  fail), of the lower confidence bound ``chi2(mean) - kappa * sqrt(sum (2 r_i s_i / u_i)^2)``
  (``r_i`` the normalised residual, ``s_i`` the GP's standard deviation of ``log y_i``), away from the points
  evaluated or running;
* every evaluation is a hashed run (demwf.workflows.runs: reused when finished, so a killed calibration resumes
  without repeating any); a failed or unstable run is a recorded failure with its reason, left out of the
  surrogate and never retried; the loop stops at ``budget`` evaluations.

The report: the best parameter set (the minimum of the surrogate's chi2 over the candidates and the evaluated
points), a 95 % interval per parameter (the range of the candidates whose surrogate chi2 is within 3.84 of the
minimum: a profile-likelihood region on the surrogate), the predicted and, after a run at the best set, the
simulated targets, and a **left-out validation**: a summary key not among the targets (``validate``), predicted
by its own GP and compared with the run.  Files in ``ROOT/calibrations/bulk/<hash>/``: ``evaluations.csv`` and
``.parquet`` (written after every evaluation), ``calibration.json``, ``calibrated.toml`` (for ``demwf run
--params``) and plots (residuals per evaluation, parameter traces, surrogate slices, predicted against simulated).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import warnings
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from demwf.errors import DemwfError, InputError

#: the lower-confidence-bound weight of the acquisition
KAPPA = 2.0
#: candidate points per proposal
CANDIDATES = 4096
#: a proposal closer than this (in the unit cube) to a point evaluated or running is skipped
MIN_DISTANCE = 0.02
#: the 95 % region of one parameter on the surrogate: chi2 within this of its minimum
CHI2_95 = 3.84


@dataclass(frozen=True)
class Free:
    name: str
    lo: float
    hi: float


def target_keys(exp) -> list[str]:
    """The summary keys of experiment ``exp`` a bulk calibration may target: those it shows and charts."""
    return sorted({k for k, _ in exp.shown} | set(exp.chart.properties if exp.chart else ()))


class BulkProblem:
    """Targets (demwf.workflows.calibration.Target, named by summary keys of ``experiment``), free parameters
    with bounds, the fixed rest; ``noise`` {target: relative scatter over specimens}."""

    def __init__(self, experiment: str, targets, free, fixed=None, noise=None, validate=None):
        from demwf import experiments

        self.exp = experiments.get(experiment)
        if not targets:
            raise InputError("calibrate bulk: give at least one --target NAME=VALUE")
        if not free:
            raise InputError("calibrate bulk: give at least one --free NAME and its --bound NAME=LO:HI")
        names = {p.name for p in self.exp.params}
        for f in free:
            if f.name not in names:
                raise InputError(f"--free {f.name}: not a parameter of {experiment}; allowed: "
                                 f"{', '.join(sorted(names))}")
            if not (0 < f.lo < f.hi and math.isfinite(f.hi)):
                raise InputError(f"--bound {f.name}={f.lo:g}:{f.hi:g}: allowed 0 < LO < HI (searched in log)")
            self.exp.param(f.name).check(f.lo)
            self.exp.param(f.name).check(f.hi)
        shown = target_keys(self.exp)
        for t in targets:
            if t.name not in shown:
                raise InputError(f"--target {t.name}: not a summary key {experiment} reports; allowed: "
                                 f"{', '.join(sorted(shown))}")
        if validate is not None and (validate not in shown or validate in {t.name for t in targets}):
            raise InputError(f"--validate {validate}: a summary key of {experiment} that is not a target")
        self.targets, self.free = list(targets), list(free)
        self.fixed = {k: str(v) for k, v in (fixed or {}).items() if k not in {f.name for f in free}}
        self.exp.resolve(self.fixed)  # one line for a bad fixed value, before any run
        self.noise = {t.name: float((noise or {}).get(t.name, 0.0)) for t in self.targets}
        self.validate = validate

    def hash(self, seed: int = 0) -> str:
        """The calibration directory's name: the problem and the ``seed`` of its design (another seed is
        another calibration, from other starting points)."""
        data = {"experiment": self.exp.name, "targets": [asdict(t) for t in self.targets],
                "free": [asdict(f) for f in self.free], "fixed": self.fixed, "noise": self.noise,
                "validate": self.validate}
        if seed:  # seed 0 keeps the name it had before the seed was part of it
            data["seed"] = seed
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def value(self, j: int, x: float) -> float:
        """The value of free parameter ``j`` at unit coordinate ``x`` (log-uniform between its bounds)."""
        f = self.free[j]
        return math.exp(math.log(f.lo) + float(x) * (math.log(f.hi) - math.log(f.lo)))

    def to_params(self, u) -> dict:
        """Parameter values (text, as --set takes them) of the unit-cube point ``u``."""
        return {**self.fixed, **{f.name: f"{self.value(j, x):.10g}" for j, (f, x) in enumerate(zip(self.free, u))}}

    def to_unit(self, values: dict) -> np.ndarray:
        return np.array([(math.log(float(values[f.name])) - math.log(f.lo)) / (math.log(f.hi) - math.log(f.lo))
                         for f in self.free])

    def chi2(self, logy: np.ndarray) -> np.ndarray:
        """chi2 of predicted ``log y`` (points x targets)."""
        t = np.array([math.log(x.value) for x in self.targets])
        u = np.array([x.uncertainty for x in self.targets])
        return (((logy - t) / u) ** 2).sum(axis=-1)


def _evaluate(experiment: str, params: dict, engine: str, root: str, keys: list[str]) -> dict:
    """One evaluation (in a worker process): the run's values of ``keys``, or its failure."""
    from demwf import experiments
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    exp = experiments.get(experiment)
    t0 = time.perf_counter()
    try:
        out = runs.run_experiment(exp, exp.resolve(params), engine=engine, root=root,
                                  options=RunOptions(progress=False))
    except DemwfError as exc:
        return {"status": "failed", "reason": str(exc).splitlines()[0][:300], "time": time.perf_counter() - t0}
    s = out.summary
    vals = {k: float(s.get(k, math.nan)) for k in keys}
    bad = [k for k, v in vals.items() if not (math.isfinite(v) and v > 0)]
    if s.get("stable") is False or bad:
        why = "unstable run" if s.get("stable") is False else f"{bad[0]} = {vals[bad[0]]:g} (not positive)"
        return {"status": "failed", "reason": why, "time": time.perf_counter() - t0, "run_dir": str(out.path)}
    return {"status": "ok", **vals, "time": time.perf_counter() - t0, "run_dir": str(out.path),
            "reused": bool(out.reused)}


def _fit(problem: BulkProblem, X, Y, key_noise):
    """One GP per column of Y (log values)."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    gps = []
    d = X.shape[1]
    for j, noise in enumerate(key_noise):
        kernel = ConstantKernel(1.0, (1e-4, 1e3)) * Matern(length_scale=[0.5] * d, length_scale_bounds=(1e-2, 1e2),
                                                           nu=2.5)
        if noise > 0:  # alpha acts on the normalised values: the scatter in log y over their spread, squared
            gp = GaussianProcessRegressor(kernel, alpha=noise ** 2 / max(float(np.var(Y[:, j])), 1e-12),
                                          normalize_y=True, n_restarts_optimizer=2, random_state=0)
        else:
            gp = GaussianProcessRegressor(kernel + WhiteKernel(1e-4, (1e-10, 1e-1)), alpha=1e-10, normalize_y=True,
                                          n_restarts_optimizer=2, random_state=0)
        with warnings.catch_warnings():  # a length scale at its bound is a flat direction, reported as such
            warnings.simplefilter("ignore", ConvergenceWarning)
            gp.fit(X, Y[:, j])
        gps.append(gp)
    return gps


def _predict(gps, X):
    mus, sds = zip(*(gp.predict(X, return_std=True) for gp in gps))
    return np.array(mus).T, np.array(sds).T


def _propose(problem, gps, taken, rng, ok=(), failed=()):
    from scipy.stats import qmc

    C = qmc.Sobol(len(problem.free), seed=rng).random(CANDIDATES)
    if len(failed):  # feasibility by the nearest neighbour: no candidate nearer a failure than a finished point
        d_ok = np.min(np.linalg.norm(C[:, None, :] - np.array(ok)[None, :, :], axis=2), axis=1)
        d_bad = np.min(np.linalg.norm(C[:, None, :] - np.array(failed)[None, :, :], axis=2), axis=1)
        if (d_ok < d_bad).any():
            C = C[d_ok < d_bad]
    mu, sd = _predict(gps, C)
    t = np.array([math.log(x.value) for x in problem.targets])
    u = np.array([x.uncertainty for x in problem.targets])
    r = (mu - t) / u
    lcb = (r ** 2).sum(1) - KAPPA * np.sqrt(((2 * np.abs(r) + 1) * sd / u) ** 2).sum(1)
    if len(taken):
        far = np.min(np.linalg.norm(C[:, None, :] - np.array(taken)[None, :, :], axis=2), axis=1) > MIN_DISTANCE
        lcb = np.where(far, lcb, np.inf)
    return C[int(np.argmin(lcb))]


def calibrate(problem: BulkProblem, engine: str = "reference", root="runs", workers: int = 1, budget: int = 60,
              seed: int = 0, progress: bool = True) -> tuple[dict, Path]:
    """Run the loop (module docstring) until ``budget`` evaluations have finished; returns (report, directory)."""
    import pandas as pd
    from scipy.stats import qmc

    if not (isinstance(budget, int) and budget >= 3):
        raise InputError(f"--budget {budget}: allowed range [3, inf) evaluations")
    if not (isinstance(workers, int) and workers >= 1):
        raise InputError(f"--workers {workers}: allowed range [1, inf)")
    out = Path(root) / "calibrations" / "bulk" / problem.hash(seed)
    out.mkdir(parents=True, exist_ok=True)
    table_path = out / "evaluations.csv"
    rows = pd.read_csv(table_path).to_dict("records") if table_path.exists() else []  # resume
    keys = [t.name for t in problem.targets] + ([problem.validate] if problem.validate else [])
    d = len(problem.free)
    rng = np.random.default_rng(seed)
    start = qmc.LatinHypercube(d, seed=seed).random(max(5, 2 * d + 1))
    done_units = [problem.to_unit(r) for r in rows]
    queue = [u for u in start if not any(np.allclose(u, v, atol=1e-9) for v in done_units)]
    t0 = time.perf_counter()

    def record(params, res, kind):
        rows.append({"evaluation": len(rows), "kind": kind, **{f.name: float(params[f.name]) for f in problem.free},
                     **{k: res.get(k, math.nan) for k in keys}, "status": res["status"],
                     "reason": res.get("reason", ""), "time": res["time"], "run_dir": res.get("run_dir", "")})
        t = pd.DataFrame(rows)
        tmp = table_path.with_suffix(".tmp")
        t.to_csv(tmp, index=False)
        tmp.replace(table_path)
        t.to_parquet(out / "evaluations.parquet", index=False)
        if progress:
            vals = ", ".join(f"{k} {res[k]:.4g}" for k in keys if k in res)
            print(f"  evaluation {len(rows)}/{budget} ({kind}): "
                  + ", ".join(f"{f.name} = {params[f.name]}" for f in problem.free)
                  + f" -> {vals or res.get('reason', '')}", flush=True)

    def surrogate():
        ok = [r for r in rows if r["status"] == "ok"]
        if len(ok) < 2:
            return None
        X = np.array([problem.to_unit(r) for r in ok])
        Y = np.log(np.array([[r[k] for k in keys] for r in ok], float))
        return _fit(problem, X, Y, [problem.noise.get(k, 0.0) for k in keys])

    running = {}
    from demwf.workflows.sweeps import pool_context

    with ProcessPoolExecutor(max_workers=workers, mp_context=pool_context()) as pool:
        while len(rows) < budget:
            while len(running) < workers and len(rows) + len(running) < budget:
                if queue:
                    u, kind = queue.pop(0), "start"
                else:
                    gps = surrogate()
                    if gps is None:
                        u, kind = rng.random(d), "random"
                    else:
                        taken = [problem.to_unit(r) for r in rows] + [v[1] for v in running.values()]
                        ok = [problem.to_unit(r) for r in rows if r["status"] == "ok"]
                        bad = [problem.to_unit(r) for r in rows if r["status"] != "ok"]
                        u, kind = _propose(problem, gps[:len(problem.targets)], taken, rng, ok, bad), "surrogate"
                params = problem.to_params(u)
                fut = pool.submit(_evaluate, problem.exp.name, params, engine, str(root), keys)
                running[fut] = (params, u, kind)
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in finished:
                params, u, kind = running.pop(fut)
                try:
                    res = fut.result()
                except Exception as exc:  # a worker that died: a recorded failure, not retried
                    res = {"status": "failed", "reason": f"worker lost: {type(exc).__name__}", "time": 0.0}
                record(params, res, kind)
    gps = surrogate()
    if gps is None:
        raise DemwfError(f"calibrate bulk: fewer than 2 of {len(rows)} evaluations finished, nothing to fit "
                         f"(table: {table_path})")
    report = _report(problem, rows, gps, keys, engine, root, out, time.perf_counter() - t0, seed)
    (out / "calibration.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
    lines = [f"# demwf calibrate bulk ({problem.exp.name}): the fitted parameters "
             f"(use: demwf run {problem.exp.name} --params calibrated.toml)", "[parameters]"]
    lines += [f"{k} = {json.dumps(v)}" for k, v in {**problem.fixed, **{f: f"{v:.6g}" for f, v in
                                                                         report["best"].items()}}.items()]
    (out / "calibrated.toml").write_text("\n".join(lines) + "\n")
    _plots(problem, rows, gps, report, out)
    return report, out


def _report(problem, rows, gps, keys, engine, root, out, wall, seed) -> dict:
    from scipy.stats import qmc

    nt = len(problem.targets)
    C = qmc.Sobol(len(problem.free), seed=1).random(CANDIDATES)
    ok = [r for r in rows if r["status"] == "ok"]
    C = np.vstack([C, [problem.to_unit(r) for r in ok]])
    mu, sd = _predict(gps, C)
    chi = problem.chi2(mu[:, :nt])
    k = int(np.argmin(chi))
    best_u = C[k]
    best = {f.name: float(problem.to_params(best_u)[f.name]) for f in problem.free}
    region = C[chi <= chi[k] + CHI2_95]
    intervals = {f.name: [problem.value(j, region[:, j].min()), problem.value(j, region[:, j].max())]
                 for j, f in enumerate(problem.free)}
    at_edge = [f.name for j, f in enumerate(problem.free) if best_u[j] < 0.01 or best_u[j] > 0.99]
    check = _evaluate(problem.exp.name, problem.to_params(best_u), engine, str(root), keys)
    predicted = {key: float(math.exp(mu[k, j])) for j, key in enumerate(keys)}
    targets = []
    for j, t in enumerate(problem.targets):
        sim = check.get(t.name, math.nan)
        reach = abs(math.log(predicted[t.name] / t.value)) <= t.uncertainty
        targets.append({"name": t.name, "target": t.value, "uncertainty": t.uncertainty,
                        "predicted": predicted[t.name], "simulated": sim,
                        "reached": bool(reach),
                        "why_not": "" if reach else (f"the surrogate's best is {predicted[t.name] / t.value - 1:+.3g} "
                                                     "from it" + (f", with {', '.join(at_edge)} at the edge of its "
                                                                  "range" if at_edge else ""))})
    failures = [{"evaluation": r["evaluation"], "reason": r["reason"]} for r in rows if r["status"] != "ok"]
    rep = {"experiment": problem.exp.name, "engine": engine, "hash": problem.hash(seed), "seed": seed, "best": best,
           "intervals_95": intervals, "at_edge": at_edge, "targets": targets, "evaluations": len(rows),
           "finished": len(ok), "failures": failures, "wall_time": wall, "best_run": check.get("run_dir", ""),
           "best_run_status": check["status"], "noise": problem.noise, "fixed": problem.fixed}
    if problem.validate:
        pv, sv = predicted[problem.validate], check.get(problem.validate, math.nan)
        rep["validation"] = {"key": problem.validate, "predicted": pv, "simulated": sv,
                             "rel_difference": sv / pv - 1 if pv else math.nan,
                             "predicted_sd_log": float(sd[k, len(keys) - 1])}
    return rep


def _plots(problem, rows, gps, report, out) -> None:
    from demwf import plotting

    ev = [r["evaluation"] for r in rows]
    fig, ax = plotting.figure(f"calibrate bulk ({problem.exp.name}): residuals per evaluation", "evaluation",
                              "|value / target - 1|")
    for t in problem.targets:
        ax.semilogy(ev, [abs(r[t.name] / t.value - 1) + 1e-12 if r["status"] == "ok" else np.nan for r in rows],
                    "o-", ms=3, lw=0.8, label=t.name)
    ax.legend(fontsize=7)
    plotting.save(fig, out / "residuals.png")
    fig, ax = plotting.figure("calibrate bulk: parameter traces", "evaluation", "value")
    for f in problem.free:
        ax.semilogy(ev, [r[f.name] for r in rows], "o-", ms=3, lw=0.8, label=f.name)
        ax.axhline(report["best"][f.name], lw=0.6, color="k")
    ax.legend(fontsize=7)
    plotting.save(fig, out / "traces.png")
    best_u = problem.to_unit({k: str(v) for k, v in report["best"].items()})
    for j, f in enumerate(problem.free):
        grid = np.linspace(0, 1, 101)
        U = np.tile(best_u, (len(grid), 1))
        U[:, j] = grid
        mu, sd = _predict(gps, U)
        x = [float(problem.to_params(u)[f.name]) for u in U]
        fig, ax = plotting.figure(f"calibrate bulk: surrogate slice through the best point along {f.name}", f.name,
                                  "value / target")
        for i, t in enumerate(problem.targets):
            m = np.exp(mu[:, i]) / t.value
            ax.plot(x, m, label=t.name)
            ax.fill_between(x, m * np.exp(-2 * sd[:, i]), m * np.exp(2 * sd[:, i]), alpha=0.2)
        ax.axhline(1.0, color="k", lw=0.6)
        ax.set_xscale("log")
        ax.legend(fontsize=7)
        plotting.save(fig, out / f"slice_{f.name}.png")
    fig, ax = plotting.figure("calibrate bulk: surrogate against simulation", "simulated / target",
                              "predicted / target")
    for i, t in enumerate(problem.targets):
        ok = [r for r in rows if r["status"] == "ok"]
        X = np.array([problem.to_unit(r) for r in ok])
        mu, _ = _predict(gps[i:i + 1], X)
        ax.loglog([r[t.name] / t.value for r in ok], np.exp(mu[:, 0]) / t.value, "o", ms=4, label=t.name)
    ax.plot([0.1, 10], [0.1, 10], "k-", lw=0.6)
    ax.legend(fontsize=7)
    plotting.save(fig, out / "predicted_vs_simulated.png")
