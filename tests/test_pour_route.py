"""The pour's accelerated route (issue 30, item 3) and the bed statistics it is judged by.

The statistics are checked against exact values on networks whose fabric is known; the route's stages against
what its parameters say; the source's route at 1 g against the scene the pour built before the route existed
(its pinned hash: runs made with it are reused). The measured comparison of the two routes (3 seeds, packing,
coordination, fabric, forces, indentation) is a long run: docs/reports/specimens.md.
"""

import math

import numpy as np
import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.engines import get as engine
from demwf.errors import InputError
from demwf.specimens.recipes import lattice
from demwf.specimens.statistics import bed_statistics, contact_fabric
from demwf.workflows import runs

POUR = experiments.get("pour")


def _fabric(normals, overlaps):
    n = np.asarray(normals, float)
    d = 2e-4 * n / np.linalg.norm(n, axis=1)[:, None]
    r = np.full(len(n), 1e-4)
    return contact_fabric(d, np.asarray(overlaps, float), r, r, np.zeros(len(n)), 4e-4)


def test_fabric_of_known_networks():
    axes = np.eye(3)
    assert _fabric(axes, [1e-8] * 3)["fabric_anisotropy"] == pytest.approx(0.0, abs=1e-15)
    assert _fabric(axes[2:], [1e-8])["fabric_anisotropy"] == pytest.approx(5.0)  # all normals vertical
    assert _fabric(axes[:2], [1e-8] * 2)["fabric_anisotropy"] == pytest.approx(-2.5)  # all horizontal
    # E(n) = (1 + a (3 cos^2 - 1) / 2) / 4 pi sampled by rejection: a recovered within its sampling error
    rng = np.random.default_rng(3)
    v = rng.normal(size=(400000, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    a = 0.4
    keep = rng.uniform(0, 1 + a, len(v)) < 1 + a * (3 * v[:, 2] ** 2 - 1) / 2
    assert _fabric(v[keep], np.full(keep.sum(), 1e-8))["fabric_anisotropy"] == pytest.approx(a, abs=0.01)
    # forces: equal overlaps spread nothing; overlaps 1 and 4 give forces 1 and 8 (Hertz, d^1.5)
    assert _fabric(axes, [1e-8] * 3)["force_cv"] == pytest.approx(0.0, abs=1e-12)
    two = _fabric(axes[:2], [1e-8, 4e-8])
    assert two["force_cv"] == pytest.approx(np.std([1, 8]) / 4.5)
    assert math.isnan(_fabric(np.zeros((0, 3)), [])["fabric_anisotropy"])


def test_bed_statistics_of_a_cubic_lattice():
    r = 1e-4
    a = 2 * r - 1e-9
    t = lattice(6, 6, 6, r, spacing=a, origin=(0.5 * a, 0.5 * a, r))
    s = bed_statistics(t.position, t.radius, np.ones(len(t)), t.velocity, t.velocity, (0, 0, 0),
                       (6 * a, 6 * a, 1.0), (True, True, False), floor=0.0)
    assert s["coordination"] == pytest.approx((6 * 216 - 2 * 36) / 216)  # periodic in x, y; top and bottom open
    # 2 x 216 horizontal and 180 vertical contacts: F_zz = 180 / 612, (F_xx + F_yy) / 2 = 216 / 612
    assert s["fabric_anisotropy"] == pytest.approx(5 * (180 - 216) / 612)
    assert s["force_cv"] == pytest.approx(0.0, abs=1e-6) and s["force_p90"] == pytest.approx(1.0, abs=1e-6)


def _scene(**sets):
    return POUR.build_scene(POUR.resolve({k: str(v) for k, v in sets.items()}))


def test_route_stages():
    sc = _scene(n=200, width=1e-3, depth=1e-3, dt=1e-6)
    names = [s.name for s in sc.stages]
    assert names == ["form"] + [f"relax{j}" for j in range(6)] + ["settle"]
    g = [-s.gravity[2] / 9.81 for s in sc.stages]
    assert g[0] == pytest.approx(4.0) and g[-2:] == pytest.approx([1.0, 1.0])
    assert np.allclose(np.diff(np.log(g[:7])), -math.log(4) / 6)  # geometric steps down
    assert sum(s.steps for s in sc.stages[1:7]) == 20000 and sc.stages[-1].steps == 10000
    # friction stays at the forming value through the ramp; the ramp writes no frames
    assert sc.stages[0].friction == 1e-4 and all(s.friction is None for s in sc.stages[1:7])
    assert sc.stages[-1].friction == 0.2
    assert all(s.particles_every == "none" for s in sc.stages[1:7])
    # forming: the column's top falls to the floor under 4 g, then 0.06 s / 2 to compact
    top = sc.box.hi[2] - 1e-4
    assert sc.stages[0].steps == round((math.sqrt(2 * top / (4 * 9.81)) + 0.03) / 1e-6)
    # under 1 g there is no ramp and no stage sets gravity
    one = _scene(n=200, width=1e-3, depth=1e-3, dt=1e-6, form_gravity=1)
    assert [s.name for s in one.stages] == ["form", "relax0", "settle"]
    assert all(s.gravity is None for s in one.stages)


def test_source_route_keeps_its_hash():
    """The 1 g route with the source's times is the scene the pour built before the accelerated route (its
    default hash until then, tests/test_run_hashes.py), so its stored runs and specimens are reused."""
    p = POUR.resolve({"form_gravity": "1", "t_form": "0.27", "t_relax": "0", "t_settle": "0.04"})
    opts = runs._with_template(POUR, RunOptions())
    assert runs.scene_digest(POUR.build_scene(p), engine("reference"), opts, {}) == "1fa0ea2835a7f1a9"


def test_route_refuses_bad_times():
    with pytest.raises(InputError, match="at least one step"):
        _scene(n=50, width=1e-3, depth=1e-3, t_form=0, t_relax=0, t_settle=0)
    with pytest.raises(InputError, match=r"form_gravity = 40: allowed range \[1, 16\]"):
        _scene(n=50, width=1e-3, depth=1e-3, form_gravity=40)
