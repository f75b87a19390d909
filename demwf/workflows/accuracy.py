"""``demwf run NAME --accuracy TOL``: the cheapest settings that the stored convergence records say reach TOL.

A **convergence record** is one knob swept on one engine, the other parameters held: for every measured value
of the knob, the point's particle-steps and wall time, and each headline property's signed relative error
``value / reference - 1`` against the converged reference (the speed-accuracy chart's table,
demwf.workflows.charts: the analytic value where the experiment has one, else the most expensive point, which
has no error of its own and is not offered), with the noise floor where it was measured.  ``demwf chart speed-accuracy NAME --knob K=V1,... --record`` writes one
into ``ROOT/convergence/``; those that ship with demwf (``demwf/workflows/convergence/``) were made the same way
(their commands and dates: docs/reports/sweeps.md).  A user's record of the same experiment, knob and engine
replaces the shipped one.  A record made on one fixed specimen (``--set specimen=``, as a step sweep of a bulk
experiment must be) names it in ``specimen`` and holds for runs on other specimens of the same setting, which
the plan says.

A run made **at a recorded setting** (every parameter as the records held it, each knob at one of its measured
values) gets its numerical error bars from them without any extra run (:func:`error_bars`): the summary's
``<property>_numerical_error_rel`` is the predicted relative error of each headline property (never below the
noise floor a record measured for it: a smaller measured error is within the scatter of repeats), and
``numerical_error_from`` names the records.

The choice: every combination of the knobs' **measured** values (none is extrapolated beyond its record) has,
for each headline property, a predicted error (:func:`bound`: one knob's measured error at its value plus the
absolute shift each other knob's value makes from its default, the smallest such sum; the knobs' effects are
taken to add, their signs to be the worst), and the predicted cost
``particle-steps at the defaults x prod over knobs (particle-steps at the value / at the default)``.  The
cheapest combination whose every predicted error is at most TOL is taken; where none is, or where a noise
floor is above TOL, the choice is refused in one line that says which property stops it.  A knob given with
``--set`` is held at that value (it must be one the record measured).
"""

from __future__ import annotations

import itertools
import json
import math
import platform
from dataclasses import dataclass
from datetime import date
from pathlib import Path

from demwf.errors import InputError

#: the records that ship with demwf
SHIPPED = Path(__file__).resolve().parent / "convergence"
DIR = "convergence"


def record_name(experiment: str, knob: str, engine: str) -> str:
    return f"{experiment}--{knob}--{engine}.json"


def make_record(experiment: str, knob: str, engine: str, table, fixed: dict, default, noise: dict | None = None,
                command: str = "") -> dict:
    """A convergence record from a speed-accuracy error table (demwf.workflows.charts.error_table) of one engine;
    ``noise``: {(engine, property): relative noise floor}.  A point's error is NaN where it has none (the
    reference point itself)."""
    t = table[table["engine"] == engine]
    points = []
    for value, g in t.groupby(knob):
        errors = {r["property"]: (float(r["value"]) / float(r["reference"]) - 1.0 if math.isfinite(r["rel_error"])
                                  else math.nan) for _, r in g.iterrows()}
        points.append({"value": float(value), "particle_steps": float(g["particle_steps"].iloc[0]),
                       "wall_time": float(g["wall_time"].iloc[0]), "errors": errors})
    fixed = dict(fixed)
    specimen = fixed.pop("specimen", None)  # one specimen measured, not a setting a run must share
    return {"experiment": experiment, "knob": knob, "engine": engine, "default": float(default), "fixed": fixed,
            **({"specimen": str(specimen)} if specimen else {}),
            "noise": {p: v for (e, p), v in (noise or {}).items() if e == engine},
            "points": sorted(points, key=lambda p: p["value"]), "date": date.today().isoformat(),
            "host": platform.node() + " " + platform.processor(), "command": command}


def write_record(rec: dict, root="runs") -> Path:
    out = Path(root) / DIR
    out.mkdir(parents=True, exist_ok=True)
    path = out / record_name(rec["experiment"], rec["knob"], rec["engine"])
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(rec, indent=1, sort_keys=True))
    tmp.replace(path)
    return path


def records(experiment: str, engine: str, root="runs") -> dict[str, dict]:
    """{knob: record} of ``experiment`` on ``engine``: the user's (ROOT/convergence) over the shipped ones."""
    out = {}
    for where in (SHIPPED, Path(root) / DIR):
        for f in sorted(where.glob(f"{experiment}--*--{engine}.json")) if where.is_dir() else ():
            try:
                rec = json.loads(f.read_text())
                out[rec["knob"]] = rec
            except (OSError, ValueError, KeyError) as exc:
                raise InputError(f"convergence record {f}: unreadable ({exc})") from None
    return out


@dataclass
class Plan:
    """What ``--accuracy`` chose: the knob values, the predicted error of each headline property, the cost."""

    tolerance: float
    values: dict
    errors: dict
    particle_steps: float
    wall_time: float
    default_particle_steps: float
    default_wall_time: float
    records: dict
    others: tuple = ()
    unmeasured: tuple = ()

    def lines(self) -> list[str]:
        worst = max(self.errors, key=self.errors.get)
        out = [f"accuracy {self.tolerance:g}: " + ", ".join(f"{k} = {v:.4g}" for k, v in self.values.items())]
        out.append("  predicted errors (stored records, knobs' shifts added): "
                   + ", ".join(f"{k} {v:.2g}" for k, v in self.errors.items()) + f" (largest: {worst})")
        ratio = self.particle_steps / self.default_particle_steps
        out.append(f"  predicted cost: {self.particle_steps:.3g} particle-steps, {ratio:.3g} x the defaults "
                   f"(about {self.wall_time:.3g} s against {self.default_wall_time:.3g} s on the record's host)")
        if self.unmeasured:
            out.append("  not promised (no record measured their error): " + ", ".join(self.unmeasured))
        if self.others:
            out.append("  note: the records hold the other parameters at their own values; this run sets "
                       + ", ".join(self.others) + ", so the predicted errors assume these do not change them")
        for k, r in self.records.items():
            out.append(f"  record {k}: {r['engine']}, {r['date']}, {r['host'].strip()}, values "
                       + ", ".join(f"{p['value']:g}" for p in r["points"])
                       + (f"; measured on one specimen ({Path(r['specimen']).name}): another one's errors may "
                          "differ by the noise floor" if r.get("specimen") else ""))
        return out

    def summary(self) -> dict:
        return {"accuracy_tolerance": self.tolerance, **{f"accuracy_predicted_{k}": v for k, v in self.errors.items()},
                "accuracy_choice": "; ".join(f"{k} = {v:.6g}" for k, v in self.values.items()),
                "accuracy_predicted_particle_steps": self.particle_steps}


def _default_point(rec: dict) -> dict:
    pts = [p for p in rec["points"] if math.isclose(p["value"], rec["default"], rel_tol=1e-9)]
    if not pts:
        raise InputError(f"convergence record of {rec['experiment']} over {rec['knob']}: its default "
                         f"{rec['default']:g} was not measured (make the record again with demwf chart "
                         "speed-accuracy --record)")
    return pts[0]


def _signed(point: dict, prop: str) -> float:
    return point["errors"].get(prop, math.nan)


def _measured(point: dict) -> bool:
    """Whether the point has an error of its own (not the record's reference point)."""
    return any(math.isfinite(v) for v in point["errors"].values())


def noise_floor(prop: str, recs: dict) -> float:
    """The largest noise floor the records measured for ``prop`` (0 where none did): no measured error is
    smaller than the scatter of repeats of one setting, so a predicted error is at least this."""
    v = [r.get("noise", {}).get(prop, math.nan) for r in recs.values()]
    v = [x for x in v if math.isfinite(x)]
    return max(v) if v else 0.0


def bound(prop: str, chosen: dict, base: dict, recs: dict) -> float:
    """The predicted error of ``prop`` at the knob values ``chosen`` (knob -> record point): each record measured
    the whole error at its point, the other knobs at their defaults, so with the knobs' effects adding up, the
    error is that of one knob's point plus the shift each other knob makes from its default point; the bound
    takes the absolute value of each and the smallest over which knob comes first, and is never below the
    property's noise floor (:func:`noise_floor`).  A knob whose record has no error for ``prop`` at any point
    does not move it (nothing to add)."""
    shifts, totals = {}, {}
    for n, p in chosen.items():
        if not any(math.isfinite(_signed(q, prop)) for q in recs[n]["points"]):
            continue
        s, s0 = _signed(p, prop), _signed(base[n], prop)
        if not math.isfinite(s):
            return math.nan  # the record's reference point: no error of its own to promise
        totals[n] = abs(s)
        shifts[n] = abs(s - s0) if math.isfinite(s0) else abs(s)
    if not totals:
        return math.nan
    return max(min(totals[j] + sum(v for k, v in shifts.items() if k != j) for j in totals), noise_floor(prop, recs))


def choose(exp, tolerance: float, engine: str, given: dict, root="runs") -> Plan:
    """The cheapest measured settings predicted to reach ``tolerance`` on the headline properties (see the module
    docstring); a one-line InputError where the records cannot promise it."""
    if not (isinstance(tolerance, float) and math.isfinite(tolerance) and 0 < tolerance < 1):
        raise InputError(f"--accuracy {tolerance}: allowed range (0, 1) (a relative error)")
    recs = records(exp.name, engine, root)
    headline = list(exp.chart.properties) if exp.chart else []
    if not recs or not headline:
        raise InputError(f"--accuracy: no convergence record of {exp.name} on {engine} (make one with demwf chart "
                         f"speed-accuracy {exp.name} --engine {engine} --record)")
    for name, rec in recs.items():
        for prop, floor in rec.get("noise", {}).items():
            if prop in headline and math.isfinite(floor) and floor > tolerance:
                raise InputError(f"--accuracy {tolerance:g}: not reachable: the noise floor of {prop} is {floor:.3g} "
                                 f"(repeats of one setting scatter by that much: record over {name}); give "
                                 "replicates instead (--replicates)")
    # a property no record measured (an error at none of its points) is left out of the promise, and said so
    measured = [k for k in headline if any(math.isfinite(p["errors"].get(k, math.nan))
                                           for r in recs.values() for p in r["points"])]
    unmeasured = tuple(k for k in headline if k not in measured)
    headline = measured
    options = {}
    for name, rec in recs.items():
        pts = [p for p in rec["points"] if _measured(p)]
        if name in given:
            x = float(exp.param(name).parse(given[name]))
            pts = [p for p in pts if math.isclose(p["value"], x, rel_tol=1e-9)]
            if not pts:
                raise InputError(f"--set {name} = {given[name]} with --accuracy: the record measured "
                                 + ", ".join(f"{p['value']:g}" for p in rec["points"] if _measured(p))
                                 + " (give one of them, or leave it to --accuracy)")
        options[name] = pts
    base = {n: _default_point(r) for n, r in recs.items()}
    ps0 = min(b["particle_steps"] for b in base.values())
    w0 = min(b["wall_time"] for b in base.values())
    best, closest = None, None
    for combo in itertools.product(*options.values()):
        errs = {prop: bound(prop, dict(zip(options, combo)), base, recs) for prop in headline}
        ratio = math.prod(p["particle_steps"] / base[n]["particle_steps"] for n, p in zip(options, combo))
        wratio = math.prod(p["wall_time"] / base[n]["wall_time"] for n, p in zip(options, combo))
        worst = max(errs.values()) if all(math.isfinite(v) for v in errs.values()) else math.inf
        if closest is None or worst < closest[0]:
            closest = (worst, combo, errs)
        if worst <= tolerance and (best is None or ratio < best[0]):
            best = (ratio, combo, errs, wratio)
    if best is None:
        worst, combo, errs = closest
        prop = max(errs, key=lambda k: errs[k] if math.isfinite(errs[k]) else math.inf)
        at = ", ".join(f"{n} = {p['value']:g}" for n, p in zip(options, combo))
        raise InputError(f"--accuracy {tolerance:g}: not reachable from the stored records: their most accurate "
                         f"settings ({at}) give {errs[prop]:.3g} on {prop} ({exp.name}, {engine}); a record over "
                         "finer values may reach it (demwf chart speed-accuracy --record)")
    ratio, combo, errs, wratio = best
    others = tuple(sorted(k for k, v in given.items() if k not in recs and not any(
        str(r["fixed"].get(k)) == str(v) for r in recs.values())))
    return Plan(tolerance, {n: p["value"] for n, p in zip(options, combo)}, errs, ps0 * ratio, w0 * wratio, ps0, w0,
                recs, others, unmeasured)


def error_bars(exp, params: dict, engine: str, root="runs") -> dict:
    """Summary keys with the records' relative error of each headline property for a run at ``params``
    (resolved, before the experiment's prepare step), when that is a recorded setting; {} otherwise (see the
    module docstring)."""
    try:
        recs = records(exp.name, engine, root)
    except InputError:
        return {}
    headline = list(exp.chart.properties) if exp.chart else []
    # a knob with a derived default (None) takes the value the record measured as its default
    params = {**params, **{k: r["default"] for k, r in recs.items() if k in params and params[k] is None}}
    if not recs or not headline or not all(isinstance(params.get(k), (int, float)) for k in recs):
        return {}
    for rec in recs.values():  # every other parameter as this record held it
        held = exp.resolve({k: v for k, v in rec["fixed"].items()})
        if any(params.get(k) != v for k, v in held.items() if k not in recs):
            return {}
    chosen = {}
    for name, rec in recs.items():
        pts = [p for p in rec["points"] if math.isclose(p["value"], float(params[name]), rel_tol=1e-9)]
        if not pts:
            return {}
        chosen[name] = pts[0]
    try:
        base = {n: _default_point(r) for n, r in recs.items()}
    except InputError:
        return {}
    out = {f"{k}_numerical_error_rel": bound(k, chosen, base, recs) for k in headline}
    out = {k: v for k, v in out.items() if math.isfinite(v)}
    if out:
        out["numerical_error_from"] = "; ".join(f"record over {n} ({r['engine']}, {r['date']})"
                                                for n, r in recs.items())
    return out
