"""Level 1 of the calibration: the pair's parameters from target bridge properties.

Least squares in the fit coordinates (the logarithm of gamma, tangential_scale, mu and shear_modulus; for
r_cohesion the cohesion overlap offset ``delta = 2 (r - r_c)`` over the plain law's equilibrium overlap, which
is 0 at r_c = r), on the residuals ``log(predicted / target) / u`` with ``u`` each target's relative
uncertainty.  The predictions are the closed form of :mod:`demwf.physics.pair_targets`, exact for the pair law;
the fitted set is then run as pair-tensile and pair-shear on the reference engine (hashed runs, reused), and
the measured values are compared with the targets.

The report: the fit from each start, the residuals, the Jacobian's singular values and condition number, a
linearised 95 % interval per parameter (the covariance ``(J^T J)^-1`` of the weighted residuals), a profile
per parameter (the others re-fitted), the parameter combinations that are not identified (right singular
vectors of vanishing singular values), and every target that cannot be reached, with its reason.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass

import numpy as np

from demwf.errors import InputError
from demwf.physics import pair_targets

#: parameters a pair calibration may free, and what each is
FREE = {"gamma": "cohesion energy density [J/m^3]", "r_cohesion": "cohesion radius [m] (at most the radius)",
        "tangential_scale": "factor on the tangential stiffness [-]", "mu": "sliding friction [-]",
        "shear_modulus": "the particle's shear modulus [Pa] (fixed by the ceramic, normally)"}
#: relative uncertainty of a target given without one
DEFAULT_UNCERTAINTY = 0.05
#: a target counts as reached when its relative residual is below this fraction of its uncertainty
REACHED = 0.1
#: singular values below this fraction of the largest mark an unidentified direction
SINGULAR = 1e-6
#: the cohesion offset coordinate's upper bound (delta over the plain law's equilibrium overlap d0): the pull-off
#: force 4 c^3 / (27 Kh^2) - c delta vanishes at delta = 4 d0 / 27
OFFSET_MAX = 4.0 / 27.0 * (1.0 - 1e-6)


@dataclass(frozen=True)
class Target:
    name: str
    value: float
    uncertainty: float = DEFAULT_UNCERTAINTY  # relative


def parse_target(text: str, allowed=None) -> Target:
    """``NAME=VALUE``, ``NAME=VALUE+-U`` (U absolute) or ``NAME=VALUE+-P%``; one line for anything else.
    ``allowed``: the target names (default: the pair's, demwf.physics.pair_targets.TARGETS)."""
    m = re.fullmatch(r"\s*([A-Za-z_]\w*)\s*=\s*([^+]+?)\s*(?:(?:\+-|±)\s*([0-9.eE+-]+)\s*(%?))?\s*", text)
    if not m:
        raise InputError(f"--target {text!r}: expected NAME=VALUE, NAME=VALUE+-U or NAME=VALUE+-P%")
    name, value, unc, pct = m.groups()
    allowed = pair_targets.TARGETS if allowed is None else allowed
    if name not in allowed:
        raise InputError(f"--target {name}: unknown target; allowed: {', '.join(allowed)}")
    try:
        v = float(value)
        u = DEFAULT_UNCERTAINTY if unc is None else float(unc) / (100.0 if pct else v)
    except (ValueError, ZeroDivisionError):
        raise InputError(f"--target {text!r}: VALUE and U must be numbers") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"--target {name} = {value}: allowed range (0, inf)")
    if not (math.isfinite(u) and u > 0):
        raise InputError(f"--target {name}: uncertainty {unc}{pct or ''}: allowed range (0, inf)")
    return Target(name, v, u)


@dataclass
class Fit:
    """One least-squares solution."""

    start: dict
    params: dict
    coordinates: list
    predicted: dict
    residuals: dict  # relative: predicted / target - 1
    cost: float
    evaluations: int


class PairProblem:
    """Targets, free parameters and the fixed rest (the pair experiments' parameters), with bounds.

    Parameters
    ----------
    targets : list of Target
    free : list of str
        Names of :data:`FREE`.
    base : dict
        Every other parameter (pair-tensile's, resolved), and the start of the free ones.
    bounds : dict, optional
        name -> (lo, hi) in the parameter's units.
    """

    def __init__(self, targets, free, base, bounds=None):
        if not targets:
            raise InputError("calibrate: give at least one --target NAME=VALUE")
        names = [t.name for t in targets]
        if len(set(names)) != len(names):
            raise InputError(f"--target: {sorted(n for n in names if names.count(n) > 1)[0]} given twice")
        unknown = [f for f in free if f not in FREE]
        if unknown:
            raise InputError(f"--free {unknown[0]}: unknown free parameter; allowed: {', '.join(FREE)}")
        if not free:
            raise InputError(f"--free: name at least one of {', '.join(FREE)}")
        self.targets, self.free, self.base = list(targets), list(free), dict(base)
        self.base.setdefault("r_cohesion", None)
        self.r = float(self.base["radius"])
        self.bounds = self._bounds(bounds or {})
        self.log: list = []
        self._moved()

    # -- coordinates ----------------------------------------------------------------------------------------
    def _plain_overlap(self, params) -> float:
        """The equilibrium overlap [m] of ``params`` without the cohesion radius (the offset's unit)."""
        return pair_targets.law_of({**params, "r_cohesion": None}).equilibrium_overlap()

    def to_coordinates(self, params) -> np.ndarray:
        out = []
        for f in self.free:
            if f == "r_cohesion":
                rc = params.get("r_cohesion") or self.r
                out.append(2.0 * (self.r - rc) / self._plain_overlap(params))
            else:
                out.append(math.log(params[f]))
        return np.array(out)

    def to_params(self, x) -> dict:
        p = dict(self.base)
        for f, v in zip(self.free, x):
            if f != "r_cohesion":
                p[f] = math.exp(v)
        if "r_cohesion" in self.free:
            p["r_cohesion"] = self.r - 0.5 * x[self.free.index("r_cohesion")] * self._plain_overlap(p)
        return p

    def _bounds(self, given) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = [], []
        for f in self.free:
            if f == "r_cohesion":
                a, b = 0.0, OFFSET_MAX
            elif f == "mu":
                a, b = math.log(1e-6), math.log(10.0)
            else:
                v = self.base[f]
                a, b = math.log(v) - math.log(1e4), math.log(v) + math.log(1e4)
            if f in given:
                glo, ghi = given[f]
                if not (glo < ghi):
                    raise InputError(f"--bound {f}={glo:g}:{ghi:g}: the lower bound must be below the upper")
                if f == "r_cohesion":
                    if not 0 <= glo < ghi:
                        raise InputError(f"--bound r_cohesion={glo:g}:{ghi:g}: give it as the offset delta / d0 "
                                         f"(0 at r_c = r), within [0, {OFFSET_MAX:.4g}]")
                    a, b = max(a, glo), min(b, ghi)
                else:
                    if glo <= 0:
                        raise InputError(f"--bound {f}={glo:g}:{ghi:g}: allowed range (0, inf)")
                    a, b = max(a, math.log(glo)), min(b, math.log(ghi))
                if not a < b:
                    raise InputError(f"--bound {f}={glo:g}:{ghi:g}: no value left between it and the search range "
                                     "(an infeasible bound)")
            lo.append(a)
            hi.append(b)
        return np.array(lo), np.array(hi)

    # -- model ----------------------------------------------------------------------------------------------
    def predict(self, x) -> dict:
        return pair_targets.predict(self.to_params(x))

    def residuals(self, x) -> np.ndarray:
        pred = self.predict(x)
        out = np.array([math.log(pred[t.name] / t.value) / t.uncertainty if pred[t.name] > 0 else 1e3
                        for t in self.targets])
        self.log.append((np.array(x, float), pred, out))
        return out

    def jacobian(self, x, h=1e-6) -> np.ndarray:
        """d residual / d coordinate, central differences (one-sided at a bound)."""
        x = np.array(x, float)
        lo, hi = self.bounds
        J = np.zeros((len(self.targets), len(x)))
        for k in range(len(x)):
            a, b = x.copy(), x.copy()
            step = h * max(1.0, abs(x[k])) if self.free[k] != "r_cohesion" else 1e-6
            a[k] = max(lo[k], x[k] - step)
            b[k] = min(hi[k], x[k] + step)
            J[:, k] = (self.residuals(b) - self.residuals(a)) / (b[k] - a[k])
        return J

    def _moved(self) -> None:
        """A one-line error for a target that no free parameter moves (at the start)."""
        x0 = np.clip(self.to_coordinates(self.base), *self.bounds)
        J = self.jacobian(x0)
        self.log.clear()
        for i, t in enumerate(self.targets):
            if not np.any(np.abs(J[i]) > 1e-9):
                movers = [f for f in FREE if pair_targets.EXPONENTS[t.name].get(f, 0) or f == "r_cohesion"]
                raise InputError(f"--target {t.name}: none of the free parameters ({', '.join(self.free)}) moves it; "
                                 f"free one of {', '.join(movers)}")


def _hash(problem: PairProblem) -> str:
    data = {"targets": [asdict(t) for t in problem.targets], "free": problem.free, "bounds": [
        problem.bounds[0].tolist(), problem.bounds[1].tolist()],
        "base": {k: v for k, v in problem.base.items() if isinstance(v, (int, float, str, type(None)))}}
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]


def starts(problem: PairProblem, n: int = 3) -> list[np.ndarray]:
    """``n`` starting points: the given values, then spread inside the bounds (log parameters x0.3 and x3,
    the cohesion offset at 0.03 and 0.08 of the plain equilibrium overlap)."""
    x0 = np.clip(problem.to_coordinates(problem.base), *problem.bounds)
    out = [x0]
    for k in range(1, n):
        x = x0.copy()
        for j, f in enumerate(problem.free):
            x[j] = (0.03 if k % 2 else 0.08) if f == "r_cohesion" else x0[j] + math.log(0.3 if k % 2 else 3.0) * (
                1 + (k - 1) // 2)
        out.append(np.clip(x, *problem.bounds))
    return out


def solve(problem: PairProblem, x0) -> Fit:
    from scipy.optimize import least_squares

    sol = least_squares(problem.residuals, x0, bounds=problem.bounds, x_scale="jac", xtol=1e-14, ftol=1e-14,
                        gtol=1e-14, max_nfev=2000)
    pred = problem.predict(sol.x)
    p = problem.to_params(sol.x)
    return Fit(start={f: problem.to_params(x0)[f] for f in problem.free}, params={f: p[f] for f in problem.free},
               coordinates=sol.x.tolist(), predicted={t.name: pred[t.name] for t in problem.targets},
               residuals={t.name: pred[t.name] / t.value - 1.0 for t in problem.targets}, cost=float(sol.cost),
               evaluations=int(sol.nfev))


def analyse(problem: PairProblem, fit: Fit) -> dict:
    """Singular values, condition number, intervals, unidentified directions and unreachable targets."""
    x = np.array(fit.coordinates)
    J = problem.jacobian(x)
    U, s, Vt = np.linalg.svd(J, full_matrices=True)
    smax = float(s.max()) if len(s) else 0.0
    rank = int(np.sum(s > SINGULAR * smax)) if smax > 0 else 0
    unidentified = []
    for k in range(len(problem.free)):
        sv = float(s[k]) if k < len(s) else 0.0
        if sv <= SINGULAR * smax:
            v = Vt[k]
            terms = [f"{v[j]:+.3g} {problem.free[j]}" for j in np.argsort(-np.abs(v)) if abs(v[j]) > 1e-3]
            unidentified.append({"direction": " ".join(terms), "singular_value": sv,
                                 "meaning": "the targets do not change along this combination of the fit "
                                            "coordinates (log parameters; r_cohesion: the offset)"})
    lo, hi = problem.bounds
    at_bound = [problem.free[j] for j in range(len(x)) if x[j] <= lo[j] + 1e-9 or x[j] >= hi[j] - 1e-9]
    intervals = {}
    if rank == len(problem.free):
        cov = np.linalg.inv(J.T @ J)
        for j, f in enumerate(problem.free):
            sd = math.sqrt(max(cov[j, j], 0.0))
            a, b = x[j] - 1.96 * sd, x[j] + 1.96 * sd
            if f == "r_cohesion":
                d0 = problem._plain_overlap({**problem.base, **fit.params})
                lo_p, hi_p = problem.r - 0.5 * b * d0, min(problem.r, problem.r - 0.5 * a * d0)
            else:
                lo_p, hi_p = math.exp(a), math.exp(b)
            intervals[f] = (lo_p, hi_p)
    unreachable = {}
    for t in problem.targets:
        rel = fit.residuals[t.name]
        if abs(rel) > REACHED * t.uncertainty:
            unreachable[t.name] = _why(problem, fit, t, at_bound, rank)
    return {"jacobian": J.tolist(), "singular_values": s.tolist(), "rank": rank,
            "condition_number": float(s.max() / s.min()) if len(s) and s.min() > 0 else math.inf,
            "intervals_95": intervals, "unidentified": unidentified, "at_bound": at_bound,
            "unreachable": unreachable}


def _why(problem, fit, t, at_bound, rank) -> str:
    rel = fit.residuals[t.name]
    words = f"{t.name} stays {100 * rel:+.3g} % from {t.value:.4g} Pa"
    p = {**problem.base, **fit.params}
    names = {x.name: x for x in problem.targets}
    if "bridge_modulus" in names and t.name in ("bridge_modulus", "bridge_strength") \
            and "shear_modulus" not in problem.free:
        Eb, top = names["bridge_modulus"].value, pair_targets.modulus_ceiling(p)
        if Eb > top["bridge_modulus"]:
            return (f"{words}: a bridge modulus of {Eb:.4g} Pa needs an equilibrium overlap of "
                    f"{pair_targets.overlap_for_modulus(p, Eb):.3g} r; the pair law holds to "
                    f"{pair_targets.MAX_OVERLAP_RATIO:g} r, where the bridge modulus is at most "
                    f"{top['bridge_modulus']:.4g} Pa (gamma = {top['gamma']:.4g} J/m^3) for this particle and "
                    "bridge: the Hertz stiffness caps the contact's (Kh sqrt(d0) / 2). What moves it: a longer or "
                    "thinner bridge (a larger l / A), a stiffer or larger particle, or bonds (the parallel bond's "
                    "stiffness is free of the overlap)")
    if {"bridge_modulus", "bridge_strength"} <= set(names) and t.name in ("bridge_modulus", "bridge_strength") \
            and "shear_modulus" not in problem.free:
        Eb, sb = names["bridge_modulus"].value, names["bridge_strength"].value
        locked = pair_targets.locked_strength(p, Eb)
        length, A = pair_targets.geometry(p)
        need = math.sqrt(sb / locked) * A  # strength ~ A^2 / l^3 at a fixed modulus: the A that would match
        if sb < locked:
            return (f"{words}: at the particle's modulus a bridge modulus of {Eb:.4g} Pa implies a strength of "
                    f"{locked:.4g} Pa (32 E_b^3 A^2 / (27 Kh^2 l^3)); a cohesion radius below r raises the strength at "
                    f"a given modulus and cannot lower it. What moves it: the bridge geometry (A^2 / l^3; at "
                    f"l = {length:.3g} m, A = {need:.3g} m^2 instead of {A:.3g}: the composition) or a stiffer "
                    "particle")
        return (f"{words}: the strength {sb:.4g} Pa is above the {locked:.4g} Pa the modulus implies at r_c = r; the "
                "cohesion radius raises it" + (" (free r_cohesion)" if "r_cohesion" not in problem.free else
                                              ", but r_cohesion is at the edge of its range"))
    if at_bound:
        return f"{words}: {', '.join(at_bound)} at the edge of the search range"
    if rank < len(problem.free) or len(problem.targets) > len(problem.free):
        return f"{words}: more targets than independent parameter directions (rank {rank}); the fit is a compromise"
    return words


def calibrate(problem: PairProblem, n_starts: int = 3) -> dict:
    """Fit from ``n_starts`` starts; the best fit, its analysis and every start's result."""
    fits = [solve(problem, x0) for x0 in starts(problem, n_starts)]
    best = min(fits, key=lambda f: f.cost)
    report = analyse(problem, best)
    return {"hash": _hash(problem), "targets": [asdict(t) for t in problem.targets], "free": problem.free,
            "fit": asdict(best), "starts": [asdict(f) for f in fits], **report}


def profile(problem: PairProblem, best: Fit, name: str, points: int = 21) -> list[dict]:
    """The weighted cost along parameter ``name``, the other free parameters re-fitted at each point: over
    half a decade either side of the fit (a log parameter) or the whole offset range (r_cohesion)."""
    from scipy.optimize import least_squares

    j = problem.free.index(name)
    lo, hi = problem.bounds
    x = np.array(best.coordinates)
    if name == "r_cohesion":
        grid = np.linspace(lo[j], hi[j] * (1 - 1e-3), points)
    else:
        w = 0.5 * math.log(10.0)
        grid = np.linspace(max(lo[j], x[j] - w), min(hi[j], x[j] + w), points)
    out = []
    others = [k for k in range(len(problem.free)) if k != j]
    for v in grid:
        def res(y, v=v):
            z = x.copy()
            z[j] = v
            z[others] = y
            return problem.residuals(z)
        if others:
            sol = least_squares(res, x[others], bounds=(lo[others], hi[others]), x_scale="jac", max_nfev=500)
            cost = float(sol.cost)
        else:
            cost = 0.5 * float(np.sum(res(np.zeros(0)) ** 2))
        z = x.copy()
        z[j] = v
        out.append({"parameter": name, "value": problem.to_params(z)[name], "coordinate": float(v), "cost": cost})
    return out


# -- the calibration directory --------------------------------------------------------------------------------
def pair_base(overrides: dict | None = None) -> dict:
    """The fixed parameters: pair-shear's resolved defaults (a superset of pair-tensile's but for its own
    stage knobs) updated with ``overrides`` (strings or values)."""
    from demwf import experiments

    return experiments.get("pair-shear").resolve(overrides or {})


def _experiment_params(name: str, p: dict) -> dict:
    from demwf import experiments

    exp = experiments.get(name)
    known = {q.name for q in exp.params}
    return exp.resolve({k: v for k, v in p.items() if k in known and v is not None})


def verify(params: dict, root, progress: bool = False) -> dict:
    """Run pair-tensile and pair-shear at ``params`` on the reference engine (hashed runs, reused): the
    measured targets and the run directories."""
    from demwf import experiments
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    out, dirs = {}, {}
    for name in ("pair-tensile", "pair-shear"):
        exp = experiments.get(name)
        o = runs.run_experiment(exp, _experiment_params(name, params), "reference", root=root,
                                options=RunOptions(progress=progress))
        dirs[name] = str(o.path)
        out.update({t: o.summary[t] for t in pair_targets.TARGETS if pair_targets.SOURCE[t] == name})
    return {"measured": out, "run_dirs": dirs}


def run_pair(targets, free, overrides=None, bounds=None, root="runs", n_starts: int = 3, check: bool = True,
             progress: bool = True):
    """``demwf calibrate pair``: fit, analyse, profile, verify by simulation, and write the calibration
    directory ``ROOT/calibrations/pair/<hash>/`` (atomically; an existing one is reused).  Returns
    (report, directory)."""
    import os
    import shutil
    import tempfile
    from pathlib import Path

    if not (isinstance(n_starts, int) and n_starts >= 1):
        raise InputError(f"--starts {n_starts}: allowed range [1, inf)")
    problem = PairProblem(targets, free, pair_base(overrides), bounds)
    base_dir = Path(root) / "calibrations" / "pair"
    final = base_dir / _hash(problem)
    if (final / "calibration.json").exists():
        return json.loads((final / "calibration.json").read_text()) | {"reused": True}, final
    report = calibrate(problem, n_starts)
    evaluations = list(problem.log)
    fit = Fit(**report["fit"])
    profiles = [row for f in problem.free for row in profile(problem, fit, f)]
    params = {**problem.base, **fit.params}
    if check:
        report["verification"] = verify(params, root, progress)
        report["verification"]["rel_error_to_target"] = {
            t.name: report["verification"]["measured"][t.name] / t.value - 1.0 for t in problem.targets}
        report["verification"]["rel_error_to_closed_form"] = {
            t.name: report["verification"]["measured"][t.name] / fit.predicted[t.name] - 1.0 for t in problem.targets}
    report["base"] = {k: v for k, v in problem.base.items() if isinstance(v, (int, float, str, type(None)))}
    base_dir.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.tmp-", dir=base_dir))
    try:
        _write(tmp, problem, report, evaluations, profiles, params, overrides or {})
        (tmp / "calibration.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
        try:
            os.rename(tmp, final)
        except OSError:  # another process finished the same calibration first: keep its directory
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return report | {"reused": False}, final


def _write(out, problem, report, evaluations, profiles, params, overrides) -> None:
    import pandas as pd

    rows = []
    for k, (x, pred, res) in enumerate(evaluations):
        q = problem.to_params(x)
        rows.append({"evaluation": k, **{f: q[f] for f in problem.free},
                     **{f"{t.name}_predicted": pred[t.name] for t in problem.targets},
                     **{f"{t.name}_residual": float(res[i] * t.uncertainty) for i, t in enumerate(problem.targets)}})
    table = pd.DataFrame(rows)
    table.to_csv(out / "evaluations.csv", index=False)
    table.to_parquet(out / "evaluations.parquet", index=False)
    pd.DataFrame(profiles).to_csv(out / "profiles.csv", index=False)
    fitted = {f: params[f] for f in problem.free}
    fixed = {k: problem.base[k] for k in overrides if k not in fitted}
    lines = ["# demwf calibrate pair: the fitted parameters (use: demwf run pair-tensile --params calibrated.toml)",
             "[parameters]"] + [f"{k} = {_toml(v)}" for k, v in {**fixed, **fitted}.items()]
    (out / "calibrated.toml").write_text("\n".join(lines) + "\n")
    _plots(out, problem, report, table, profiles)


def _toml(v) -> str:
    return json.dumps(v) if isinstance(v, str) else repr(float(v)) if isinstance(v, float) else str(v)


def _plots(out, problem, report, table, profiles) -> None:
    from demwf import plotting

    fig, ax = plotting.figure("calibrate pair: residuals per evaluation", "evaluation", "|predicted / target - 1|")
    for t in problem.targets:
        ax.semilogy(table["evaluation"], table[f"{t.name}_residual"].abs() + 1e-16, lw=1, label=t.name)
    ax.legend(fontsize=7)
    plotting.save(fig, out / "residuals.png")
    fig, ax = plotting.figure("calibrate pair: parameter traces", "evaluation", "value / fitted value")
    for f in problem.free:
        ax.plot(table["evaluation"], table[f] / report["fit"]["params"][f], lw=1, label=f)
    ax.legend(fontsize=7)
    plotting.save(fig, out / "traces.png")
    for f in problem.free:
        rows = [r for r in profiles if r["parameter"] == f]
        fig, ax = plotting.figure(f"calibrate pair: profile of {f} (others re-fitted)", f"{f}", "cost")
        ax.semilogy([r["value"] for r in rows], [r["cost"] + 1e-30 for r in rows], "o-", ms=3)
        if f != "r_cohesion":
            ax.set_xscale("log")
        ax.axvline(report["fit"]["params"][f], color="k", lw=0.8)
        plotting.save(fig, out / f"profile_{f}.png")
    ver = report.get("verification")
    if ver:
        fig, ax = plotting.figure("calibrate pair: closed form against simulation", "target [Pa]", "value [Pa]")
        names = [t.name for t in problem.targets]
        xs = range(len(names))
        ax.semilogy(xs, [t.value for t in problem.targets], "ks", label="target")
        ax.semilogy(xs, [report["fit"]["predicted"][n] for n in names], "o", mfc="none", label="closed form")
        ax.semilogy(xs, [ver["measured"][n] for n in names], "x", label="simulated (reference engine)")
        ax.set_xticks(list(xs), names, rotation=15, fontsize=7)
        ax.legend(fontsize=7)
        plotting.save(fig, out / "predicted_vs_simulated.png")
