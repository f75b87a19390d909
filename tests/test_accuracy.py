"""``--accuracy TOL``: the choice from convergence records (planted records: the cheapest measured setting that
reaches TOL, the refusals), and on pair-tensile and impact end to end: a record made by the chart, the choice at
5, 2 and 1 %, and the chosen run against a run four times finer in every knob, within TOL in every case."""

import json
import math

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.workflows import accuracy, charts, runs


def _plant(root, exp, knob, default, order, c, values, noise=None):
    """A record whose error is c * value^order, cost 1 / value (as a step or a speed)."""
    pts = [{"value": v, "particle_steps": 1e6 * default / v, "wall_time": 10.0 * default / v,
            "errors": {p: c * v ** order for p in experiments.get(exp).chart.properties}} for v in values]
    rec = {"experiment": exp, "knob": knob, "engine": "reference", "default": default, "fixed": {},
           "noise": noise or {}, "points": pts, "date": "2026-12-23", "host": "test", "command": "planted"}
    accuracy.write_record(rec, root)


def test_the_cheapest_measured_setting_that_reaches_tol(tmp_path):
    exp = experiments.get("impact")
    _plant(tmp_path, "impact", "dt_fraction", 0.3, 2.0, 0.1, [0.05, 0.1, 0.2, 0.3, 0.5, 1.0])
    plan = accuracy.choose(exp, 0.01, "reference", {}, tmp_path)  # 0.1 * 0.3^2 = 0.009
    assert plan.values == {"dt_fraction": 0.3}
    assert plan.particle_steps == pytest.approx(1e6)
    plan = accuracy.choose(exp, 0.05, "reference", {}, tmp_path)  # 0.1 * 0.5^2 = 0.025; 1.0 gives 0.1
    assert plan.values == {"dt_fraction": 0.5} and plan.particle_steps == pytest.approx(0.6e6)
    assert "0.6 x the defaults" in "\n".join(plan.lines())
    with pytest.raises(InputError, match=r"--accuracy 1e-05: not reachable .*dt_fraction = 0.05\) give 0.00025"):
        accuracy.choose(exp, 1e-5, "reference", {}, tmp_path)
    with pytest.raises(InputError, match=r"--set dt_fraction = 0.4 with --accuracy: the record measured"):
        accuracy.choose(exp, 0.05, "reference", {"dt_fraction": "0.4"}, tmp_path)
    with pytest.raises(InputError, match=r"allowed range \(0, 1\)"):
        accuracy.choose(exp, 2.0, "reference", {}, tmp_path)


def test_two_knobs_share_the_tolerance_and_the_cost_multiplies(tmp_path):
    exp = experiments.get("pair-tensile")
    _plant(tmp_path, "pair-tensile", "velocity", 1e-4, 1.0, 1.0, [1e-5, 1e-4, 1e-3, 1e-2])
    _plant(tmp_path, "pair-tensile", "dt_fraction", 0.3, 1.0, 0.01, [0.1, 0.3, 1.0])
    plan = accuracy.choose(exp, 0.02, "reference", {}, tmp_path)
    # the coarsest of both (1/100 x 0.3 of the steps) is within 0.02
    assert plan.values == {"velocity": 1e-2, "dt_fraction": 1.0}
    assert plan.particle_steps == pytest.approx(1e6 * 0.01 * 0.3)
    # velocity first: 0.01 + |0.01 - 0.003| of the step (dt first: 0.01 + |0.01 - 1e-4|)
    assert max(plan.errors.values()) == pytest.approx(0.017)


def test_a_noise_floor_above_tol_and_a_missing_record_are_one_line(tmp_path):
    with pytest.raises(InputError, match="no convergence record of pair-tensile on liggghts"):
        accuracy.choose(experiments.get("pair-tensile"), 0.05, "liggghts", {}, tmp_path)
    exp = experiments.get("impact")
    _plant(tmp_path, "impact", "dt_fraction", 0.3, 2.0, 0.1, [0.1, 0.3], noise={"max_force": 0.03})
    with pytest.raises(InputError, match="noise floor of max_force is 0.03"):
        accuracy.choose(exp, 0.02, "reference", {}, tmp_path)


def test_a_users_record_replaces_the_shipped_one(tmp_path):
    shipped = accuracy.records("impact", "reference", tmp_path / "none")
    assert "dt_fraction" in shipped  # demwf/workflows/convergence ships it
    _plant(tmp_path, "impact", "dt_fraction", 0.3, 2.0, 0.1, [0.3, 1.0])
    assert accuracy.records("impact", "reference", tmp_path)["dt_fraction"]["command"] == "planted"


def _finer(exp, params, plan):
    return {**params, **{k: v / 4.0 for k, v in plan.values.items()}}


@pytest.mark.parametrize("name,knob,values", [("pair-tensile", "velocity", "1e-5,1e-4,1e-3,1e-2,3e-2"),
                                              ("impact", "dt_fraction", "0.02,0.05,0.1,0.2,0.5,1")])
def test_accuracy_holds_its_promise(tmp_path, name, knob, values):
    """A record from the chart (reference engine), then at 5, 2 and 1 % the chosen run against one four times
    finer in each chosen knob: every headline property within TOL of it."""
    root = tmp_path / "runs"
    out = charts.speed_accuracy(name, knob, values.split(","), ["reference"], root=root, out_dir=tmp_path,
                                record=True)
    rec = json.loads(out["records"][0].read_text())
    assert rec["knob"] == knob and any(math.isclose(p["value"], rec["default"]) for p in rec["points"])
    exp = experiments.get(name)
    opts = RunOptions(progress=False, threads=1)
    for tol in (0.05, 0.02, 0.01):
        plan = accuracy.choose(exp, tol, "reference", {}, root)
        p = exp.resolve({k: f"{v:.12g}" for k, v in plan.values.items()})
        s = runs.run_experiment(exp, p, engine="reference", root=root, options=opts).summary
        f = runs.run_experiment(exp, exp.resolve({k: f"{v:.12g}" for k, v in _finer(exp, p, plan).items()
                                                  if k in plan.values}),
                                engine="reference", root=root, options=opts).summary
        for prop in exp.chart.properties:
            assert abs(s[prop] / f[prop] - 1) <= tol, (tol, prop, plan.values)


def test_a_run_at_a_recorded_setting_carries_the_records_error_bars(tmp_path):
    """The defaults are a recorded setting: the summary holds each headline property's error from the shipped
    records (at the defaults: the default point's own error); another gamma is not, and gets none."""
    exp = experiments.get("pair-tensile")
    opts = RunOptions(progress=False, threads=1)
    s = runs.run_experiment(exp, exp.resolve({}), engine="reference", root=tmp_path, options=opts).summary
    rec = accuracy.records("pair-tensile", "reference", tmp_path)["velocity"]
    at = next(p for p in rec["points"] if math.isclose(p["value"], 1e-4))
    assert s["pull_off_force_numerical_error_rel"] == pytest.approx(abs(at["errors"]["pull_off_force"]), rel=1e-6)
    assert abs(s["pull_off_force_rel_error"]) == pytest.approx(s["pull_off_force_numerical_error_rel"], rel=1e-3)
    assert "record over velocity" in s["numerical_error_from"]
    other = runs.run_experiment(exp, exp.resolve({"gamma": "1e10"}), engine="reference", root=tmp_path,
                                options=opts).summary
    assert not any(k.endswith("_numerical_error_rel") for k in other)


def test_a_record_on_one_specimen_holds_for_the_setting_and_says_so(tmp_path):
    """A bulk record fixes its specimen (a step sweep must): the specimen is named apart from the settings, so a
    run at the same settings on another specimen is offered the record, with the caveat printed; the shipped
    indent-bed record refuses 5 % on its peak force's noise floor (one bed perturbed by 1e-6 scatters by 8.8 %)."""
    import pandas as pd

    t = pd.DataFrame([{"engine": "reference", "dt": v, "property": "max_force", "value": 1.0 + v, "reference": 1.0,
                       "rel_error": v, "wall_time": 1.0 / v, "particle_steps": 1e6 / v} for v in (0.1, 0.2)])
    rec = accuracy.make_record("impact", "dt_fraction", "reference", t.rename(columns={"dt": "dt_fraction"}),
                               {"specimen": "/somewhere/flatten-bed/abc"}, 0.2)
    assert rec["fixed"] == {} and rec["specimen"] == "/somewhere/flatten-bed/abc"
    with pytest.raises(InputError, match="noise floor of max_force is 0.088"):
        accuracy.choose(experiments.get("indent-bed"), 0.05, "reference", {}, tmp_path)
    shipped = accuracy.records("indent-bed", "reference", tmp_path)["dt"]
    assert shipped["specimen"] and shipped["fixed"] == {}
    for k in ("dt", "speed"):  # the specimen is no setting a run must share: a default run gets the error bars
        assert k not in shipped["fixed"]
    bars = accuracy.error_bars(experiments.get("indent-bed"), experiments.get("indent-bed").resolve({}), "reference",
                               tmp_path)
    # the step error at the default (0.16 %) is below the floor of repeats (1.3 %): the floor is the bar
    assert bars["indentation_stiffness_numerical_error_rel"] == pytest.approx(0.0132, abs=1e-4)
    assert bars["max_force_numerical_error_rel"] == pytest.approx(0.0882, abs=1e-4)


def test_a_knob_with_a_derived_default_is_recorded_against_the_value_the_defaults_take(tmp_path, monkeypatch):
    """bend-3pt's step is derived from its spheres (None): the record's default is the value the defaults run
    used (read from its summary), and a run at the defaults (dt None) gets the error bars of that point."""
    from types import SimpleNamespace

    exp = experiments.get("bend-3pt")
    monkeypatch.setattr(runs, "run_experiment", lambda *a, **k: SimpleNamespace(summary={"dt": 3e-11}))
    assert charts.derived_default(exp, "dt", {}, "reference", tmp_path) == 3e-11
    props = exp.chart.properties
    pts = [{"value": v, "particle_steps": 1e9 * 3e-11 / v, "wall_time": 500 * 3e-11 / v,
            "errors": {p: (0.01 if v == 3e-11 else 0.04) if v > 1.5e-11 else math.nan for p in props}}
           for v in (1.5e-11, 3e-11, 6e-11)]
    accuracy.write_record({"experiment": "bend-3pt", "knob": "dt", "engine": "reference", "default": 3e-11,
                           "fixed": {}, "noise": {}, "points": pts, "date": "2026-12-24", "host": "test",
                           "command": "planted"}, tmp_path)
    bars = accuracy.error_bars(exp, exp.resolve({}), "reference", tmp_path)
    assert {f"{p}_numerical_error_rel" for p in props} <= set(bars)
    assert bars["flexural_modulus_numerical_error_rel"] == pytest.approx(0.01)
    plan = accuracy.choose(exp, 0.05, "reference", {}, tmp_path)
    assert plan.values == {"dt": 6e-11}
