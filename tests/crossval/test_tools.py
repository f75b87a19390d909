"""Moving tools on both engines: plates sample by sample, and what faceting does to a cylinder.

A plate is a triangle mesh on LIGGGHTS (fix move/mesh, forces from fix
mesh/surface/stress) and an exact plane on the reference engine: forces,
positions and the sphere's motion must agree within 1e-6 relative over
every sample, through stops, reversals, in-plane sliding with friction,
cohesion and rolling friction.  Measured (docs/reports/tools.md): 1e-16 to 6e-16 for
axis-aligned plates, 5e-7 for a tilted one (float32 STL vertices).

A cylinder is faceted on LIGGGHTS and exact on the reference engine: the
tests pin the two regimes measured in docs/reports/tools.md (edges of facets finer
than LIGGGHTS' curvature of 0.256 deg are inactive; coarser ones are active).
"""

import numpy as np
import pytest
from helpers import run_both, run_on

from demwf.workflows import facets

from . import scenes

PLATES = {
    "held, down-stop-up": dict(),
    "free, sliding, sjkr2 + cdt": dict(held=False, plate_velocity=(0.005, 0.0, -0.01),
                                       later=((0.002, 0.0, -0.01), (-0.01, 0.003, 0.02)), cohesion="sjkr2",
                                       rolling="cdt"),
    "free, sliding, epsd2": dict(held=False, plate_velocity=(0.005, 0.0, -0.01),
                                 later=((0.005, 0.0, -0.02), (-0.01, 0.003, 0.02)), rolling="epsd2"),
    "tilted, sliding, sjkr": dict(held=False, normal=(0.0, 0.6, -0.8), plate_velocity=(0.005, 0.0, -0.01),
                                  later=((0.0, 0.0, 0.0), (-0.01, 0.003, 0.02)), cohesion="sjkr"),
}


@pytest.mark.parametrize("case", sorted(PLATES))
def test_plate_sample_by_sample(case, tmp_path):
    lig, ref = run_both(scenes.pressed_sphere(**PLATES[case]), tmp_path)
    assert np.array_equal(lig.step, ref.step)
    a, b = lig.wall("plate"), ref.wall("plate")
    scale = np.abs(b["force"]).max()
    assert scale > 1e-4  # the plate really presses (about 3e-3 N)
    assert np.abs(a["force"] - b["force"]).max() / scale < 1e-6
    assert np.abs(a["position"] - b["position"]).max() < 1e-12
    for q in ("position", "velocity", "omega", "force"):
        pa, pb = lig.probe("ball")[q], ref.probe("ball")[q]
        s = np.abs(pb).max()
        assert s == 0 or np.abs(pa - pb).max() / s < 1e-6, q
    if not PLATES[case].get("held", True) and PLATES[case].get("rolling"):
        assert np.abs(ref.probe("ball")["omega"]).max() > 1.0  # sliding with friction spins the sphere


def test_force_on_plate_is_minus_force_on_sphere(tmp_path):
    res = run_on("liggghts", scenes.pressed_sphere(), tmp_path)
    inside = (res.step % 400 != 0) & (res.step % 300 != 100)
    np.testing.assert_allclose(res.wall("plate")["force"][inside], -res.probe("ball")["force"][inside], rtol=1e-12,
                               atol=1e-18)


def _ratios(angle, overlap, positions, tmp_path):
    t = facets.study(angles=(angle,), overlaps=(overlap,), positions=positions, workdir=tmp_path)
    return t.ratio.to_numpy()


def test_fine_facets_are_exact_except_above_edges(tmp_path):
    """0.2 deg facets: edges inactive; faces within 1 % of the exact cylinder at 1 um overlap;
    a sphere centred above an edge gets no force at all (LIGGGHTS 3.8.0)."""
    r = _ratios(0.2, 1e-6, (0.0, 0.1, 0.25, 0.5), tmp_path)
    assert r[0] == 0.0
    assert np.all(np.abs(r[1:] - 1) < 0.01)


def test_coarse_facets_count_edges_twice(tmp_path):
    """1 deg facets (the default): edges active; near an edge a face and an edge contact both push (up to 2x)."""
    r = _ratios(1.0, 1e-6, (0.0, 0.1, 0.5), tmp_path)
    assert abs(r[0] - 1) < 0.01  # on the vertex line: the vertices lie on the true surface
    assert r[1] > 1.5
