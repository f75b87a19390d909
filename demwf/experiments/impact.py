"""Impact benchmarks after Chung & Ooi (2011), tests 1-4.

Chung, Y.C. & Ooi, J.Y. (2011) Benchmark tests for verifying discrete element
modelling codes at particle impact level. Granular Matter 13, 643-656.

One sphere hits another equal sphere (``wall = false``: both move towards
each other, each at half the impact speed) or a plane (``wall = true``; the
plane has the sphere's material unless ``wall_youngs_modulus`` is given; a
large value makes it rigid).  ``angle`` is the incidence angle from the
normal [deg].  Nothing is simplified: the source tests are exactly such
two-body impacts.

``case = NAME`` (:data:`CASES`) sets the material, radius, speed, friction,
restitution and plane of one published test (tests 1-4; each swept quantity
-- test 3's restitution, test 4's angle -- is left to ``--set``); a
parameter given explicitly still wins.  The values are those of the open
implementations of the tests (LIGGGHTS-PFM's ``chung`` examples, Yade's
``Benchmarks_Chung_and_Ooi``, PySPH's and Kratos' DEM benchmarks), which
agree on them; their "ideally rigid" plane is ``RIGID`` times the sphere's
Young's modulus here (E* within 1e-6 of E/(1 - nu^2)).  Tests 5-8 (initial
spin, tangential speed at fixed normal speed) are not offered.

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

from demwf import plotting
from demwf.experiments import Bench, Chart, Experiment, Knob, Param
from demwf.physics import analytic
from demwf.scene.model import Scene

#: the plane of a case's "ideally rigid" wall: this many times the sphere's Young's modulus
RIGID = 1e6

#: Chung & Ooi (2011) tests 1-4 by name: radius [m], E [Pa], nu, rho [kg/m^3], speed [m/s] (relative for a
#: pair: test 1's spheres each move at 10 m/s), friction, restitution, plane (rigid) or a second sphere
CASES = {
    "test1-glass": dict(radius=0.010, youngs_modulus=4.8e10, poisson=0.20, density=2800.0, velocity=20.0, mu=0.35,
                        restitution=1.0, wall=False),
    "test1-limestone": dict(radius=0.010, youngs_modulus=2.0e10, poisson=0.25, density=2500.0, velocity=20.0,
                            mu=0.35, restitution=1.0, wall=False),
    "test2-al-alloy": dict(radius=0.10, youngs_modulus=7.0e10, poisson=0.30, density=2699.0, velocity=0.2, mu=0.0,
                           restitution=1.0, wall=True),
    "test2-mg-alloy": dict(radius=0.10, youngs_modulus=4.0e10, poisson=0.35, density=1800.0, velocity=0.2, mu=0.0,
                           restitution=1.0, wall=True),
    "test3-alumina": dict(radius=0.0025, youngs_modulus=3.8e11, poisson=0.23, density=4000.0, velocity=3.9, mu=0.0,
                          wall=True),
    "test3-cast-iron": dict(radius=0.0025, youngs_modulus=1.0e11, poisson=0.25, density=7000.0, velocity=3.9,
                            mu=0.0, wall=True),
    "test4-alumina": dict(radius=0.0025, youngs_modulus=3.8e11, poisson=0.23, density=4000.0, velocity=3.9,
                          mu=0.092, restitution=0.98, wall=True),
    "test4-al-alloy": dict(radius=0.0025, youngs_modulus=7.0e10, poisson=0.33, density=2700.0, velocity=3.9,
                           mu=0.092, restitution=0.98, wall=True),
}
#: the free parameters' defaults (no case)
FREE = dict(radius=0.01, youngs_modulus=4.8e10, poisson=0.2, density=2800.0, velocity=10.0, mu=0.0,
            restitution=1.0, wall=False)

PARAMS = (
    Param("case", "none", "-", "a published test by name (Chung & Ooi 2011; sets the parameters marked 'derived')",
          kind=str, choices=("none",) + tuple(CASES)),
    Param("radius", None, "m", "sphere radius (default: the case's, else 0.01)", lo=0.0),
    Param("youngs_modulus", None, "Pa", "Young's modulus of the sphere(s) (default: the case's, else 4.8e10)",
          lo=0.0),
    Param("poisson", None, "-", "Poisson ratio (default: the case's, else 0.2)", lo=-1.0, hi=0.5),
    Param("density", None, "kg/m^3", "density (default: the case's, else 2800)", lo=0.0),
    Param("velocity", None, "m/s", "impact speed, relative speed for two spheres (default: the case's, else 10)",
          lo=0.0),
    Param("angle", 0.0, "deg", "incidence angle from the normal", lo=0.0, hi=90.0, lo_open=False),
    Param("mu", None, "-", "friction coefficient (default: the case's, else 0)", lo=0.0, lo_open=False),
    Param("restitution", None, "-", "coefficient of restitution, input of the damping law (default: the case's, "
          "else 1)", lo=0.05, hi=1.0, hi_open=False),
    Param("wall", None, "-", "impact on a plane instead of a second sphere (default: the case's, else false)",
          kind=bool),
    Param("wall_youngs_modulus", None, "Pa", "plane's Young's modulus (default: RIGID x the sphere's for a "
          "case, else the sphere's)", lo=0.0),
    Param("wall_poisson", None, "-", "plane's Poisson ratio (default: the sphere's)", lo=-1.0, hi=0.5),
    Param("dt_fraction", 0.02, "-", "time step / Rayleigh step (above 1 allowed: an impact's own limit, "
          "critical_step_expected, lies far above it)", lo=0.0),
)


def effective(p) -> dict:
    """The parameters with every 'derived' one filled in from the case (or the free defaults)."""
    q = dict(p)
    base = CASES.get(p["case"], FREE)
    for k, v in FREE.items():
        if q.get(k) is None:
            q[k] = base.get(k, v)
    if p["case"] != "none" and q["wall"] and q["wall_youngs_modulus"] is None:
        q["wall_youngs_modulus"] = RIGID * q["youngs_modulus"]
    return q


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
    p = effective(p)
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
            "contact_time": 2.868 * (ms**2 / (Rs * Es**2 * vn)) ** 0.2, "vn": vn, "Es": Es, "Rs": Rs, "ms": ms}


def critical_step_expected(p) -> float:
    """``2 / omega_max`` [s] of the stiffest interaction the impact will have: the Hertz contact linearised at
    the analytic peak overlap, normal ``omega_n^2 = S_n / m*`` (S_n = 2 E* sqrt(R* delta_max)) and, with
    friction, the tangential spring with the spheres' rotation, ``omega_t^2 = k_t (1/m* + sum R^2/I)``
    (k_t = 8 G* sqrt(R* delta_max); sum R^2/I = 2.5/m for the plane, 5/m for two equal spheres); damped by
    the contact damping ratio zeta = sqrt(5/6) |beta(e)| of LIGGGHTS' Hertz model: (2/omega)(sqrt(1 +
    zeta^2) - zeta) (velocity Verlet, demwf.physics.stability)."""
    q = effective(p)
    h = hertz(q)
    m, w = _materials(q)
    d = h["max_overlap"]
    omega = math.sqrt(float(analytic.hertz_stiffness(d, h["Es"], h["Rs"])) / h["ms"])
    if q["mu"] > 0:
        Gs = analytic.effective_shear(m["youngs_modulus"], m["poisson"], w["youngs_modulus"], w["poisson"])
        mass = analytic.sphere_mass(q["radius"], q["density"])
        rot = (2.5 if q["wall"] else 5.0) / mass
        omega = max(omega, math.sqrt(float(analytic.mindlin_stiffness(d, Gs, h["Rs"])) * (1.0 / h["ms"] + rot)))
    zeta = analytic.SQRT_5_6 * abs(float(analytic.damping_beta(q["restitution"])))
    return 2.0 / omega * (math.sqrt(1.0 + zeta**2) - zeta)


def build_scene(p):
    p = effective(p)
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
        "timestep": {"rayleigh_fraction": p["dt_fraction"], **({"allow_above_rayleigh": True}
                                                                if p["dt_fraction"] > 1 else {})},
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
    if result.scene.walls and vt0 > 0:
        out.update(_oblique(result, p, vt, om, vn, out))
    out["energy_ratio"] = _kinetic(result, -1) / _kinetic(result, 0)
    out["stable"] = bool(np.isfinite(out["energy_ratio"]) and out["energy_ratio"] <= 1.0 + ENERGY_GROWTH)
    out["stable_criterion"] = f"kinetic energy after / before <= 1 + {ENERGY_GROWTH:g}"
    return out


#: an impact whose kinetic energy grows by more than this fraction is unstable (the contact can only dissipate)
ENERGY_GROWTH = 1e-2


def _kinetic(result, k: int) -> float:
    """Kinetic energy [J] (translation and rotation) of the probed spheres at sample ``k``."""
    m, r = result.particles["mass"], result.particles["radius"]
    e = 0.0
    for pr in result.scene.output.probes:  # impact's particles are ids 1, 2 in table order
        s, j = result.probe(pr.name), pr.particle - 1
        e += 0.5 * m[j] * float(np.sum(s["velocity"][k] ** 2))
        e += 0.2 * m[j] * r[j] ** 2 * float(np.sum(s["omega"][k] ** 2))  # I = 2/5 m r^2
    return e


def _oblique(result, p, vt, om, vn, out) -> dict:
    """Test 4's figures of an oblique impact on the plane: the rebound angle of the contact point [deg] and,
    in gross sliding (tan a > 3.5 mu (1 + e), e the measured normal restitution), the rigid-body values
    (Chung & Ooi 2011; Maw, Barber & Fawcett 1976): e_t = 1 - mu (1 + e) cot a, spin 2.5 mu (1 + e) v_n / R,
    tan(rebound at the contact point) = (tan a - 3.5 mu (1 + e)) / e."""
    q = effective(p)
    r = float(result.particles["radius"][-1])
    t = vt[0] / np.linalg.norm(vt[0])
    n = np.array([0.0, 0.0, 1.0])
    vc = vt[-1] + np.cross(om[-1], -r * n)
    res = {"rebound_angle_contact": math.degrees(math.atan2(float(np.dot(vc, t)), float(vn[-1])))}
    e, mu, a = out["restitution_normal"], q["mu"], math.radians(out["incident_angle"])
    sliding = math.tan(a) > 3.5 * mu * (1.0 + e)
    res["gross_sliding"] = bool(sliding)
    vn0 = -float(vn[0])
    nan = math.nan
    res["analytic_restitution_tangential"] = 1.0 - mu * (1.0 + e) / math.tan(a) if sliding else nan
    res["analytic_spin_after"] = 2.5 * mu * (1.0 + e) * vn0 / r if sliding else nan
    res["analytic_rebound_angle_contact"] = (math.degrees(math.atan((math.tan(a) - 3.5 * mu * (1.0 + e)) / e))
                                             if sliding else nan)
    return res


def plot(result, summary, p, out_dir):
    p = effective(p)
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
    order=40,
    shown=(
        ("max_force", "N"),
        ("max_overlap", "m"),
        ("contact_time", "s"),
        ("restitution_normal", ""),
        ("restitution_tangential", ""),
        ("rebound_angle", "deg"),
        ("spin_after", "rad/s"),
        ("stable", ""),
    ),
    chart=Chart("dt_fraction", ("0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1"),
                ("max_force", "max_overlap", "contact_time", "restitution_normal")),
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    bench=Bench("small", {}, "restitution_normal"),
    knobs=(Knob("dt_fraction"),),
    doc=__doc__,
    critical_step=critical_step_expected,
)
