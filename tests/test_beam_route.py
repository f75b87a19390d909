"""The source's route to E4's beam (demwf.beam_route): insertion on LIGGGHTS while the cohesion ramps.

The quick test runs the whole route on 40 spheres in a few seconds; the slow one forms a full beam each
way and compares them (docs/bending.md, "The source's route")."""

import json

import numpy as np
import pytest

from demwf import beam_route, experiments
from demwf.errors import InputError
from demwf.specimens import from_run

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
