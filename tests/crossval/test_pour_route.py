"""The pour's accelerated route on both engines: forming under 4 g and the six-step gravity ramp to 1 g.

A short pour (200 spheres; 1 ms under 4 g, a ramp of 6 x 0.1 ms, 0.2 ms at friction 0.2) in which the column is
still falling: the spheres' heights integrate gravity over the stages, so a stage that applied another gravity
on one engine would move every falling sphere by about (delta g) t^2 ~ 1e-7 m. The bottom layer has met the
floor and the column is still too young for the trajectories to part: the two engines agree to round-off.
"""

import numpy as np
from helpers import run_both

from demwf import experiments
from demwf.workflows import runs


def test_gravity_ramp_on_both_engines(tmp_path):
    exp = experiments.get("pour")
    p = exp.resolve({"n": "200", "width": "8e-4", "depth": "8e-4", "restitution": "0.06", "t_form": "1e-3",
                     "t_relax": "6e-4", "t_settle": "2e-4", "output_every": "100"})
    scene = runs.build(exp, p)
    g = [-s.gravity[2] / 9.81 for s in scene.stages if s.gravity is not None]
    assert len(g) == 8 and g[0] == 4.0 and g[-1] == 1.0
    lig, ref = run_both(scene, tmp_path)
    x0 = scene.particles.position
    a, b = lig.final["position"], ref.final["position"]
    drop = x0[:, 2] - b[:, 2]
    # free fall through the stages: 4 g for 1 ms, then 4^(5/6) ... 1 g for 0.1 ms each, then 1 g for 0.2 ms
    v, z = 0.0, 0.0
    for gk, dt in [(4.0, 1e-3)] + [(4.0 ** (1 - j / 6), 1e-4) for j in range(1, 7)] + [(1.0, 2e-4)]:
        z += v * dt + 0.5 * 9.81 * gk * dt * dt
        v += 9.81 * gk * dt
    falling = drop > 0.99 * z
    assert falling.sum() > 150 and np.allclose(drop[falling], z, rtol=1e-3)
    assert np.abs(a - b).max() < 1e-12, np.abs(a - b).max()
    vz = lig.final["velocity"][falling, 2]
    assert np.allclose(vz, -v, rtol=1e-3) and np.allclose(ref.final["velocity"][falling, 2], vz, rtol=1e-9, atol=1e-12)
