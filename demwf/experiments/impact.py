"""Impact benchmarks after Chung & Ooi (2011), tests 1-4.

Chung, Y.C. & Ooi, J.Y. (2011) Benchmark tests for verifying discrete element
modelling codes at particle impact level. Granular Matter 13, 643-656.

One sphere hits another equal sphere (``wall = false``: both move towards
each other, each at half the impact speed) or a plane (``wall = true``; the
plane has the sphere's material unless ``wall_youngs_modulus`` is given; a
large value makes it rigid).  ``angle`` is the incidence angle from the
normal [deg].  Nothing is simplified: the source tests are exactly such
two-body impacts.

Analyses (pure functions of the result): ``max_force`` [N] (largest normal
force), ``max_overlap`` [m], ``contact_time`` [s] (overlap zero crossings,
interpolated), ``restitution_normal`` = -v_n'/v_n of the relative centre
velocity, ``restitution_tangential`` = v_t'/v_t (centre velocity, NaN for a
normal impact), ``rebound_angle`` = atan(v_t'/v_n') [deg], ``spin_after``
[rad/s] (angular speed of the moving sphere after contact), and the Hertz
values for an elastic impact, ``analytic_max_force`` etc. (Johnson 1985):
delta_max = (15 m* v_n^2 / (16 E* sqrt(R*)))^(2/5), F_max = 4/3 E* sqrt(R*)
delta_max^(3/2), t_c = 2.868 (m*^2 / (R* E*^2 v_n))^(1/5).
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, plotting
from ..scene import Scene
from . import Experiment, Param

PARAMS = (
    Param("radius", 0.01, "m", "sphere radius", lo=0.0),
    Param("youngs_modulus", 4.8e10, "Pa", "Young's modulus of the sphere(s)", lo=0.0),
    Param("poisson", 0.2, "-", "Poisson ratio", lo=-1.0, hi=0.5),
    Param("density", 2800.0, "kg/m^3", "density", lo=0.0),
    Param("velocity", 10.0, "m/s", "impact speed (relative speed for two spheres)", lo=0.0),
    Param("angle", 0.0, "deg", "incidence angle from the normal", lo=0.0, hi=90.0, lo_open=False),
    Param("mu", 0.0, "-", "friction coefficient", lo=0.0, lo_open=False),
    Param("restitution", 1.0, "-", "coefficient of restitution (input of the damping law)", lo=0.05, hi=1.0,
          hi_open=False),
    Param("wall", False, "-", "impact on a plane instead of a second sphere", kind=bool),
    Param("wall_youngs_modulus", None, "Pa", "plane's Young's modulus (default: the sphere's)", lo=0.0),
    Param("wall_poisson", None, "-", "plane's Poisson ratio (default: the sphere's)", lo=-1.0, hi=0.5),
    Param("dt_fraction", 0.02, "-", "time step / Rayleigh step", lo=0.0, hi=1.0, hi_open=False),
)


def _materials(p):
    m = {"name": "sphere", "youngs_modulus": p["youngs_modulus"], "poisson": p["poisson"], "density": p["density"]}
    w = dict(m, name="plane")
    if p["wall_youngs_modulus"] is not None:
        w["youngs_modulus"] = p["wall_youngs_modulus"]
    if p["wall_poisson"] is not None:
        w["poisson"] = p["wall_poisson"]
    return m, w


def hertz(p) -> dict:
    """Elastic Hertz impact values for the normal speed component."""
    m, w = _materials(p)
    r = p["radius"]
    mass = analytic.sphere_mass(r, p["density"])
    if p["wall"]:
        Es = analytic.effective_youngs(m["youngs_modulus"], m["poisson"], w["youngs_modulus"], w["poisson"])
        Rs, ms = r, mass
    else:
        Es = analytic.effective_youngs(m["youngs_modulus"], m["poisson"], m["youngs_modulus"], m["poisson"])
        Rs, ms = r / 2, mass / 2
    vn = p["velocity"] * math.cos(math.radians(p["angle"]))
    dmax = (15.0 * ms * vn**2 / (16.0 * Es * math.sqrt(Rs))) ** 0.4
    return {"max_overlap": dmax, "max_force": 4.0 / 3.0 * Es * math.sqrt(Rs) * dmax**1.5,
            "contact_time": 2.868 * (ms**2 / (Rs * Es**2 * vn)) ** 0.2, "vn": vn}


def build_scene(p):
    r, v = p["radius"], p["velocity"]
    th = math.radians(p["angle"])
    vt, vn = v * math.sin(th), v * math.cos(th)
    if vn <= 0:
        raise ValueError("angle = 90 deg gives no normal approach")
    h = hertz(p)
    gap = 0.01 * h["max_overlap"] + 1e-12
    m, w = _materials(p)
    if p["wall"]:
        mats = [m, w]
        parts = [{"id": 1, "position": [0.0, 0.0, r + gap], "radius": r, "velocity": [vt, 0.0, -vn]}]
        walls = [{"name": "plane", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0]}]
        probes = [{"name": "sphere", "particle": 1}]
    else:
        mats = [m]
        parts = [{"id": 1, "position": [0.0, 0.0, 0.0], "radius": r, "velocity": [-vt / 2, 0.0, vn / 2]},
                 {"id": 2, "position": [0.0, 0.0, 2 * r + gap], "radius": r, "velocity": [vt / 2, 0.0, -vn / 2]}]
        walls = []
        probes = [{"name": "other", "particle": 1}, {"name": "sphere", "particle": 2}]
    n = len(mats)
    mm = lambda x: [[x] * n for _ in range(n)]  # noqa: E731
    G = p["youngs_modulus"] / (2.0 * (1.0 + p["poisson"]))
    dt = p["dt_fraction"] * analytic.rayleigh_timestep(r, p["density"], G, p["poisson"])
    duration = gap / vn + 1.6 * h["contact_time"]
    steps = int(math.ceil(duration / dt))
    travel = v * duration + 4 * r
    return Scene.from_dict({
        "name": f"impact-{'wall' if p['wall'] else 'pair'}-{p['angle']:g}deg", "experiment": "impact",
        "materials": mats, "particles": parts, "walls": walls,
        "contact": {"tangential": "history"},
        "interactions": {"restitution": mm(p["restitution"]), "friction": mm(p["mu"])},
        "box": {"lo": [-travel, -travel, -travel], "hi": [travel, travel, travel]},
        "timestep": {"rayleigh_fraction": p["dt_fraction"]},
        "stages": [{"name": "impact", "steps": steps, "output_every": 1}],
        "output": {"every": 1, "probes": probes, "particles_every": "none"},
    })


def _series(result):
    sc = result.scene
    up = result.probe("sphere")
    r = result.particles["radius"][-1]
    if sc.walls:
        n = np.tile([0.0, 0.0, 1.0], (len(result.step), 1))
        d = r - up["position"][:, 2]
        vrel = up["velocity"]
        om = up["omega"]
    else:
        lo = result.probe("other")
        dx = up["position"] - lo["position"]
        dist = np.linalg.norm(dx, axis=1)
        n = dx / dist[:, None]
        d = 2 * r - dist
        vrel = up["velocity"] - lo["velocity"]
        om = up["omega"]
    Fn = np.einsum("ij,ij->i", up["force"], n)
    vn = np.einsum("ij,ij->i", vrel, n)
    vt = vrel - vn[:, None] * n
    return d, Fn, vn, vt, om


def analyse(result, p):
    d, Fn, vn, vt, om = _series(result)
    t = result.time
    on = np.nonzero(d > 0)[0]
    if len(on) == 0:
        raise ValueError("the spheres never touched")
    i0, i1 = on[0], on[-1]
    if i1 == len(d) - 1:
        raise ValueError("the contact had not ended when the run stopped")
    # zero crossings of the overlap, linearly interpolated
    ta = t[i0 - 1] + (t[i0] - t[i0 - 1]) * (-d[i0 - 1]) / (d[i0] - d[i0 - 1])
    tb = t[i1] + (t[i1 + 1] - t[i1]) * d[i1] / (d[i1] - d[i1 + 1])
    vt0 = float(np.linalg.norm(vt[0]))
    vt1 = float(vt[-1, 0]) if vt0 == 0 else float(np.dot(vt[-1], vt[0]) / vt0)
    out = {
        "max_force": float(Fn.max()),
        "max_overlap": float(d.max()),
        "contact_time": float(tb - ta),
        "restitution_normal": float(-vn[-1] / vn[0]),
        "restitution_tangential": vt1 / vt0 if vt0 > 0 else math.nan,
        "rebound_angle": math.degrees(math.atan2(vt1, vn[-1])),
        "incident_angle": math.degrees(math.atan2(vt0, -vn[0])),
        "spin_after": float(np.linalg.norm(om[-1])),
    }
    h = hertz(p)
    for k in ("max_force", "max_overlap", "contact_time"):
        out[f"analytic_{k}"] = h[k]
        out[f"{k}_rel_error"] = (out[k] - h[k]) / h[k]
    return out


def plot(result, summary, p, out_dir):
    d, Fn, *_ = _series(result)
    fig, ax = plotting.figure(f"impact ({result.engine}), angle {p['angle']:g} deg, e = {p['restitution']:g}",
                              "time [us]", "normal force [N]")
    ax.plot(result.time * 1e6, Fn, "-", lw=1)
    ax.axhline(summary["analytic_max_force"], color="k", ls=":", lw=1, label="Hertz F_max (elastic)")
    ax.legend(fontsize=8)
    return [plotting.save(fig, out_dir / "impact_force.png")]


EXPERIMENT = Experiment(
    name="impact",
    title="Chung & Ooi (2011) impact tests: sphere-sphere and sphere-plane, normal and oblique",
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    doc=__doc__,
)
