"""Reference engine: a plane moving on a piecewise schedule presses a held sphere (analytic check)."""

import numpy as np
from helpers import run_on

from demwf import Scene
from demwf.physics import analytic

R, E, NU, RHO = 1e-3, 1e9, 0.3, 2500.0
V1, V2, N1, N2 = 0.01, 0.02, 400, 400
E_REST = 0.5


def _scene():
    return Scene.from_dict({
        "name": "press", "experiment": "user",
        "materials": [{"youngs_modulus": E, "poisson": NU, "density": RHO}] * 2,
        "particles": [{"id": 1, "position": [0, 0, 0], "radius": R, "group": "held"}],
        "motions": {"held": {"kind": "fixed"}},
        "interactions": {"restitution": [[E_REST] * 2] * 2, "friction": [[0.3] * 2] * 2},
        "walls": [{"name": "plate", "kind": "plane", "type": 2, "point": [0, 0, R], "direction": [0, 0, -1],
                   "motion": {"kind": "velocity", "velocity": [0, 0, -V1]}}],
        "box": {"lo": [-0.01] * 3, "hi": [0.01] * 3},
        "timestep": {"value": 1e-7},
        "stages": [{"name": "down", "steps": N1},
                   {"name": "up", "steps": N2, "wall_motions": {"plate": {"kind": "velocity", "velocity": [0, 0, V2]}}}],
        "output": {"every": 10, "probes": [{"name": "ball", "particle": 1}]},
    })


def test_piecewise_plate_force_is_hertz_plus_damping(tmp_path):
    scene = _scene()
    res = run_on("reference", scene, tmp_path)
    w = res.wall("plate")
    t = res.step * scene.dt
    z_expected = np.where(res.step <= N1, R - V1 * t, R - V1 * N1 * scene.dt + V2 * (t - N1 * scene.dt))
    np.testing.assert_allclose(w["position"][:, 2], z_expected, rtol=0, atol=1e-15)
    d = R - w["position"][:, 2]
    Es = analytic.effective_youngs(E, NU, E, NU)
    m = analytic.sphere_mass(R, RHO)
    # the plate sets its velocity at the start of a stage; steps inside a stage have a constant approach speed
    vapp = np.where(res.step <= N1, V1, -V2)
    Fz = analytic.hertz_force(d, Es, R) + analytic.normal_damping_coefficient(d, Es, R, m, E_REST) * vapp
    Fz = np.where(d > 0, Fz, 0.0)
    inside = (res.step % 400 != 0) & (res.step > 0)
    np.testing.assert_allclose(w["force"][inside, 2], Fz[inside], rtol=1e-9, atol=1e-12)
    # the force on the ball is the opposite of the force on the plate
    np.testing.assert_allclose(res.probe("ball")["force"][inside, 2], -w["force"][inside, 2], rtol=1e-12)
    assert w["force"][:, 2].max() > 0

