"""The source's route to E4's beam (demwf.workflows.beam_route): insertion on LIGGGHTS while the cohesion ramps.

The quick test runs the whole route on 40 spheres in a few seconds; the slow one forms a full beam each
way and compares them (docs/reports/bending.md, "The source's route")."""

import json

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.specimens.sources import from_run
from demwf.workflows import beam_route

TINY = dict(beam_route.ROUTE, length=15e-6, insert_depth=5e-6, t_fill=6e-6, batch=7, t_ramp=0.3e-6, t_land=3e-6, batch_every=0.5e-6)


def test_route_inserts_ramps_and_releases_a_specimen(tmp_path):
    """40 spheres inserted in 6 batches into the far end of a 15 um strip, fall onto the end wall, stick at the
    cohesive equilibrium and are released: all 40 inserted and in the specimen, every contact at the
    analytic equilibrium overlap of 1e10 J/m^3 (0.2842 um) within 2 %, the files a bend-3pt specimen reads.
    (Not asserted: rest.  This loose cluster, coordination 3, keeps spheres that roll about a neighbour at
    up to 1.7e4 rad/s after 1 us of release: the drag acts on translation only.)"""
    s = beam_route.form({"n": 40, "seed": 1, "periodic_width": True, "t_release": "1e-6"}, tmp_path / "b", route=TINY)
    assert s["route"] == "insertion" and s["n_inserted"] == 40 and s["n_particles"] == 40
    assert s["coordination"] > 2.0
    assert s["mean_overlap"] == pytest.approx(s["equilibrium_overlap"], rel=0.02)
    table = from_run(tmp_path / "b" / "release")
    assert len(table) == 40 and table.position[:, 0].max() < 8e-6  # on the end wall, not at the lid
    saved = json.loads((tmp_path / "b" / "release" / "summary.json").read_text())
    assert saved["experiment"] == "form-beam" and saved["summary"]["n_inserted"] == 40
    route = json.loads((tmp_path / "b" / "route.json").read_text())
    assert route["insertion"]["n_inserted"] == 40 and list(route["insertion"]["stage_counts"]) == \
        ["fill", "gamma1", "gamma2", "gamma3", "land"]
    assert route["insertion"]["stage_counts"]["land"] == 40


def test_route_refuses_an_existing_directory_and_a_bad_region(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(InputError, match="exists already"):
        beam_route.form({"n": 40}, tmp_path / "b", route=TINY)
    exp = experiments.get("form-beam")
    from demwf.experiments.form_beam import resolved

    with pytest.raises(InputError, match=r"insert_depth = 1e-06 m: allowed range \[2.2e-06, 1.5e-05\] m"):
        beam_route.scenes(resolved(exp.resolve({})), dict(TINY, insert_depth=1e-6))


@pytest.mark.slow
def test_inserted_beam_matches_the_loose_column_beam(tmp_path):
    """The full strip (seed 1) by the source's route on LIGGGHTS (about 9 min on one core) against
    form-beam's loose column (the reference engine, about 2 min).  Measured (docs/reports/bending.md, "The source's
    route"): 748 against 730 spheres (+2.5 %), packing fraction 0.556 against 0.549 (+1.3 %), coordination
    7.89 against 8.11 (-2.7 %), mean overlap 0.2784 um on both, length 48.5 against 48.0 um.  Asserted: the
    count, length and coordination within 5 %, packing within 3 %, mean overlap within 1 %."""
    from demwf.workflows import runs

    ins = beam_route.form({"seed": 1, "n": 1000, "periodic_width": True}, tmp_path / "insert")
    exp = experiments.get("form-beam")
    col = runs.run_experiment(exp, exp.resolve({"seed": "1", "periodic_width": "true"}), engine="reference",
                              root=tmp_path / "runs", options=RunOptions(progress=False, threads=1)).summary
    print(json.dumps({k: (ins[k], col[k]) for k in ("n_particles", "beam_length", "packing_fraction",
                                                    "coordination", "mean_overlap", "stable")}, indent=1))
    assert ins["stable"] and col["stable"]
    for key, tol in (("n_particles", 0.05), ("beam_length", 0.05), ("coordination", 0.05),
                     ("packing_fraction", 0.03), ("mean_overlap", 0.01)):
        assert abs(ins[key] / col[key] - 1) < tol, (key, ins[key], col[key])
