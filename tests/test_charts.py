"""Speed-accuracy charts: the Pareto front and the order fit on known data, and the impact chart end to end."""

import numpy as np
import pytest

from demwf.errors import DemwfError
from demwf.workflows import charts


def test_pareto_front_and_order_on_known_points():
    cost = np.array([1.0, 2.0, 3.0, 4.0, 2.5])
    err = np.array([1e-1, 1e-2, 1e-3, 1e-3, 5e-2])
    assert charts.pareto(cost, err).tolist() == [True, True, True, False, False]
    dt = np.array([0.01, 0.02, 0.05, 0.1, 0.2])
    assert charts.order(dt, 3.0 * dt ** 2) == __import__("pytest").approx(2.0, abs=1e-12)
    noisy = 3.0 * dt ** 2
    noisy[0] = 1e-3 * noisy[1]  # below 10 x the smallest: a floor, left out of the fit
    assert abs(charts.order(dt[1:], noisy[1:]) - 2.0) < 1e-9


def test_orders_are_fitted_only_above_the_noise_floor():
    """The issue's bend-3pt chart over dt (errors 0.19, 0.04, 0.08, "order 0.61") on a beam whose repeats
    scatter by 10 %: every error is within two floors, so there is no order; with a floor of 1e-3 the same points
    give the slope; a converging series keeps its order when the floor cuts its finest point."""
    dt = np.array([2.0, 4.0, 8.0])
    err = np.array([0.08, 0.04, 0.19])
    assert np.isnan(charts.order(dt, err, noise=0.1))
    assert charts.order(dt, err, noise=1e-3) == pytest.approx(np.polyfit(np.log(dt), np.log(err), 1)[0])
    dt = np.array([0.01, 0.02, 0.05, 0.1])
    e = 3.0 * dt ** 2
    assert charts.order(dt, e, noise=2e-4) == pytest.approx(2.0, abs=1e-12)  # 3e-4 < 2 floors: left out
    assert np.isnan(charts.order(dt, e, noise=0.02))  # only the coarsest is above 2 floors


def test_noise_floor_is_the_relative_spread_of_the_repeats():
    import pandas as pd

    t = pd.DataFrame({"engine": ["reference"] * 4, "status": ["ok", "ok", "ok", "failed"],
                      "f": [1.0, 1.1, 0.9, 50.0]})
    assert charts.noise_values(t, "dt", ["f"])[("reference", "f")] == pytest.approx(0.1)


def test_impact_chart_with_a_noise_floor(tmp_path):
    """A smooth problem: the knob perturbed by 1e-6 moves the peak force by far less than its dt^2 errors, so the
    floor is tiny and the order (fitted above it) stays 2; the band and the floor are in the table."""
    out = charts.speed_accuracy("impact", "dt_fraction", ["0.05", "0.1", "0.2"], ["reference"],
                                root=tmp_path / "runs", out_dir=tmp_path, noise=2)
    floor = out["noise"]["reference:max_force"]
    assert 0 <= floor < 1e-5
    assert 1.8 < out["orders"]["reference:max_force"] < 2.5
    t = out["table"]
    assert (t["noise_floor"] == t["noise_floor"]).all() and t[t["property"] == "max_force"]["above_noise"].sum() >= 2
    with pytest.raises(Exception, match="noise-from seeds: impact has no random specimen"):
        charts.speed_accuracy("impact", "dt_fraction", ["0.1", "0.2"], ["reference"], root=tmp_path / "runs",
                              noise=2, noise_from="seeds")
    # the repeats at another point (the default, where the reference is costly to repeat): that point's floor
    at = charts.speed_accuracy("impact", "dt_fraction", ["0.05", "0.1", "0.2"], ["reference"],
                               root=tmp_path / "runs", out_dir=tmp_path, noise=2, noise_at="0.2")
    assert 0 <= at["noise"]["reference:max_force"] < 1e-5 and at["noise"]["reference:max_force"] != floor
    with pytest.raises(Exception, match=r"--noise-at 0.3: not one of the knob's values \(0.05, 0.1, 0.2"):
        charts.speed_accuracy("impact", "dt_fraction", ["0.05", "0.1", "0.2"], ["reference"],
                              root=tmp_path / "runs", noise=2, noise_at="0.3")


def test_impact_chart_measures_the_integrators_order(tmp_path):
    """Hertz impact (the elastic, normal case): the peak force's error against the analytic Hertz value falls as
    dt^2 (velocity Verlet) between 0.05 and 0.2 T_R (measured 2.18; below 0.02 T_R the error stops at the
    1e-5 of the sampled peak); the PNG and the table are written."""
    out = charts.speed_accuracy("impact", "dt_fraction", ["0.05", "0.1", "0.2"], ["reference"],
                                root=tmp_path / "runs", out_dir=tmp_path)
    assert out["png"].exists() and out["csv"].exists()
    assert 1.8 < out["orders"]["reference:max_force"] < 2.5
    t = out["table"]
    assert set(t[t["property"] != "restitution_normal"]["reference_from"]) == {"analytic"}
    # the case's restitution is derived (no input column to compare with): the finest point is the reference
    assert set(t[t["property"] == "restitution_normal"]["reference_from"]) == {"the most expensive point (0)"}
    assert t[t["property"] == "max_force"]["pareto_particle_steps"].all()  # cheaper is always worse here


def test_stability_map_both_engines_fail_at_the_bonds_limit(tmp_path):
    """A driven harmonic chain (30 bonds): on both engines the last stable and the first failing step bracket
    the linearised 2 / omega_max of the bonds (2.04 T_R at k = 7.85e5 N/m; 0.81 T_R at 5e6 N/m, where the
    Rayleigh step itself is unstable), at the same grid step."""
    out = charts.stability_map("beam-bonded", ["0.75", "1", "2", "2.25"], "harmonic_stiffness", ["7.85e5", "5e6"],
                               ["reference", "liggghts"], {"test": "wave", "law": "harmonic", "n_bonds": "30"},
                               root=tmp_path / "runs", out_dir=tmp_path)
    b = out["boundaries"]
    assert out["png"].exists() and len(b) == 4
    for _, r in b.iterrows():
        assert r["largest_stable"] <= r["limit_2_over_omega_max"] < r["smallest_failed"], dict(r)
    for k, g in b.groupby("harmonic_stiffness"):
        assert g["smallest_failed"].nunique() == 1 and g["largest_stable"].nunique() == 1
    assert b[b["harmonic_stiffness"] == 5e6]["smallest_failed"].iloc[0] == 1.0  # the Rayleigh step fails


def test_impact_stability_map_same_on_both_engines(tmp_path):
    """A contact-only map: energy growth marks the fast impact at 0.5 T_R unstable on both engines, the slow one
    stays stable, and the expected limit is the Hertz contact at its peak overlap."""
    from demwf.workflows import charts

    out = charts.stability_map("impact", ["0.5", "2"], "velocity", ["0.2", "200"], engines=("reference", "liggghts"),
                               root=tmp_path / "runs", out_dir=tmp_path / "map")
    t = out["table"]
    status = {(r["engine"], float(r["velocity"]), float(r["dt_fraction"])): r["status"] for _, r in t.iterrows()}
    for v in (0.2, 200.0):
        for dt in (0.5, 2.0):
            assert status[("reference", v, dt)] == status[("liggghts", v, dt)]
    assert status[("reference", 0.2, 0.5)] == "ok" and status[("reference", 200.0, 0.5)] == "unstable"
    b = out["boundaries"]
    lim = b[(b["engine"] == "reference") & (b["velocity"] == 200.0)].iloc[0]
    assert lim["limit_set_by"] == "expected" and 0.9 < lim["limit_2_over_omega_max"] < 1.1


def test_cores_are_a_knob_each_core_count_its_own_run(tmp_path):
    """``--knob threads=1,2``: two runs (not one reused), the 1-thread point the reference, the 2-thread one within
    round-off of it (two spheres); a bad core count is refused at the door."""
    import pytest

    from demwf.errors import InputError

    out = charts.speed_accuracy("impact", "threads", ["1", "2"], ["reference"], root=tmp_path / "runs",
                                out_dir=tmp_path)
    t = out["table"]
    assert set(t["reference_from"].str.split(" \\(").str[0]) == {"threads = 1"}
    assert t["point"].nunique() == 2 and len(list((tmp_path / "runs" / "impact").glob("[0-9a-f]*"))) == 2
    assert (t["rel_error"] < 1e-12).all() and not out["orders"]
    with pytest.raises(InputError, match="threads=0: allowed values whole numbers in"):
        charts.speed_accuracy("impact", "threads", ["0", "1"], ["reference"], root=tmp_path / "runs")
    with pytest.raises(InputError, match="--reference 4: not one of"):
        charts.speed_accuracy("impact", "threads", ["1", "2"], ["reference"], root=tmp_path / "runs", reference="4")


def test_a_model_choice_is_charted_against_one_of_its_values(tmp_path):
    """``--knob cohesion=sjkr,sjkr2 --reference sjkr``: the lens-area model is the reference, and sjkr2's pull-off
    force differs from it by the ratio of the two variants' analytic pull-off forces (within 1e-3)."""
    out = charts.speed_accuracy("pair-tensile", "cohesion", ["sjkr", "sjkr2"], ["reference"], root=tmp_path / "runs",
                                out_dir=tmp_path, reference="sjkr")
    t = out["table"]
    f = t[t["property"] == "pull_off_force"].set_index("cohesion")
    assert f.loc["sjkr", "rel_error"] == 0.0
    from demwf import experiments
    from demwf.workflows import runs

    exp = experiments.get("pair-tensile")
    ana = {c: runs.run_experiment(exp, exp.resolve({"cohesion": c}), engine="reference",
                                  root=tmp_path / "runs").summary["analytic_pull_off_force"] for c in ("sjkr", "sjkr2")}
    assert abs(f.loc["sjkr2", "rel_error"] - abs(ana["sjkr2"] / ana["sjkr"] - 1.0)) < 1e-3 * ana["sjkr2"] / ana["sjkr"]


def test_a_numeric_reference_is_found_however_it_is_written():
    """``--reference 5e-7`` names the point the table holds as 5e-07 (a float column); text knobs compare as
    text; a value not in the table is refused by name."""
    import pandas as pd

    t = pd.DataFrame({"engine": ["reference"] * 2, "status": ["ok"] * 2, "radius": [1e-6, 5e-7],
                      "point": ["a", "b"], "particle_steps": [1, 2], "flexural_modulus": [3.0, 4.0]})
    ref = charts.reference_values(t, ["flexural_modulus"], "radius", "5e-7")
    assert ref[("reference", "flexural_modulus")][0] == 4.0
    t["cohesion"] = ["sjkr", "sjkr2"]
    assert charts.reference_values(t, ["flexural_modulus"], "cohesion", "sjkr")[("reference", "flexural_modulus")][0] == 3.0
    with pytest.raises(DemwfError, match="radius = 2e-7"):
        charts.reference_values(t, ["flexural_modulus"], "radius", "2e-7")


def test_a_zero_difference_is_drawn_below_the_smallest_other():
    assert charts.drawn_floor([0.0, 0.05, 0.3, float("nan")]) == pytest.approx(5e-4)
    assert charts.drawn_floor([0.0, 1e-15]) == charts.FLOOR and charts.drawn_floor([0.0]) == charts.FLOOR
