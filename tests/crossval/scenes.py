"""Scenes of the cross-validation suite: small, deterministic, one rank.

Material of the impact scenes: alumina of Chung & Ooi (2011), E = 3.8e11 Pa,
nu = 0.23, rho = 4000 kg/m^3, r = 0.01 m.  The rolling scenes use the E5
micro-pair (r = 1e-6 m, G = 2.83e11 Pa, sjkr2, gamma = 5e9 J/m^3).
"""

from demwf import Scene
from demwf.physics import analytic

ALUMINA = {"name": "alumina", "youngs_modulus": 3.8e11, "poisson": 0.23, "density": 4000.0}
TIO2 = {"name": "TiO2", "shear_modulus": 2.83e11, "poisson": 0.28, "density": 4240.0}
R = 0.01


def scene(name, particles, *, material=ALUMINA, walls=(), gravity=(0.0, 0.0, 0.0), e=0.5, mu=0.3, mur=0.0,
          cohesion="none", rolling="none", gamma=0.0, steps=400, every=1, box=0.1, motions=None, dt_frac=0.05,
          periodic=(False, False, False), limit_force=False, tangential_reduce=False):
    ntypes = 2 if walls else 1
    mats = [material] * ntypes
    m = lambda v: [[v] * ntypes for _ in range(ntypes)]  # noqa: E731
    inter = {"restitution": m(e), "friction": m(mu)}
    if cohesion != "none":
        inter["cohesion_energy_density"] = m(gamma)
    if rolling != "none":
        inter["rolling_friction"] = m(mur)
    return Scene.from_dict({
        "name": name, "experiment": "crossval",
        "materials": mats,
        "particles": particles,
        "motions": motions or {},
        "contact": {"cohesion": cohesion, "rolling": rolling, "limit_force": limit_force,
                    "tangential_reduce": tangential_reduce},
        "interactions": inter,
        "gravity": list(gravity),
        "walls": list(walls),
        "box": {"lo": [-box] * 3, "hi": [box] * 3, "periodic": list(periodic)},
        "timestep": {"rayleigh_fraction": dt_frac},
        "stages": [{"name": "run", "steps": steps}],
        "output": {"every": every, "probes": [{"name": f"p{p['id']}", "particle": p["id"]} for p in particles]},
    })


def two_spheres(name, v_rel, gap=1e-5, **kw):
    """Sphere 2 above sphere 1 on the z axis, approaching with relative velocity ``v_rel`` (of 2 w.r.t. 1)."""
    half = [0.5 * c for c in v_rel]
    parts = [
        {"id": 1, "position": [0.0, 0.0, 0.0], "radius": R, "velocity": [-c for c in half]},
        {"id": 2, "position": [0.0, 0.0, 2 * R + gap], "radius": R, "velocity": half},
    ]
    return scene(name, parts, **kw)


def normal_elastic():
    return two_spheres("normal-elastic", [0.0, 0.0, -2.0], e=1.0)


def normal_damped():
    return two_spheres("normal-damped", [0.0, 0.0, -2.0], e=0.5)


def oblique_sticking():
    return two_spheres("oblique-stick", [0.2, 0.0, -2.0], e=0.7, mu=0.9)


def oblique_sliding():
    return two_spheres("oblique-slide", [2.0, 0.0, -1.0], e=0.7, mu=0.1)


def sphere_plane():
    walls = [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0]}]
    parts = [{"id": 1, "position": [0.0, 0.0, R + 1e-5], "radius": R, "velocity": [0.3, 0.0, -1.0],
              "omega": [0.0, 5.0, 0.0]}]
    return scene("sphere-plane", parts, walls=walls, e=0.7, mu=0.3)


def sphere_cylinder():
    walls = [{"name": "post", "kind": "cylinder", "type": 2, "point": [0.0, 0.0, 0.0],
              "direction": [0.0, 0.0, 1.0], "radius": 0.02, "length": 1.0}]
    parts = [{"id": 1, "position": [0.03 + 1e-5, 0.0, 0.0], "radius": R, "velocity": [-1.0, 0.2, 0.0]}]
    return scene("sphere-cylinder", parts, walls=walls, e=0.7, mu=0.3)


def rolling(model, tangential_reduce=False):
    """A spinning micro-sphere held by cohesion on a fixed one; rolling friction brakes the spin."""
    r = 1e-6
    E = analytic.youngs_from_shear(TIO2["shear_modulus"], TIO2["poisson"])
    law = analytic.PairLaw(r, r, E, 0.28, E, 0.28, 5e9, "sjkr2")
    d = law.equilibrium_overlap()
    parts = [
        {"id": 1, "position": [0.0, 0.0, 0.0], "radius": r, "group": "base"},
        {"id": 2, "position": [0.0, 0.0, 2 * r - d], "radius": r, "omega": [2e3, 0.0, 500.0]},
    ]
    return scene(f"rolling-{model}", parts, material=TIO2, cohesion="sjkr2", gamma=5e9, rolling=model, mur=0.2,
                 mu=0.5, e=0.5, steps=3000, every=10, box=1e-5, motions={"base": {"kind": "fixed"}}, dt_frac=0.2,
                 tangential_reduce=tangential_reduce)


def normal_limit_force():
    """Strongly damped impact: without limitForce the force turns attractive before separation."""
    return two_spheres("normal-limitforce", [0.0, 0.0, -2.0], e=0.1, limit_force=True)


def open_close():
    """A sphere bouncing on a fixed one under gravity: the contact opens and closes several times."""
    parts = [
        {"id": 1, "position": [0.0, 0.0, 0.0], "radius": R, "group": "base"},
        {"id": 2, "position": [0.0, 0.0, 2 * R + 1e-6], "radius": R, "velocity": [0.02, 0.0, 0.0]},
    ]
    return scene("open-close", parts, gravity=(0.0, 0.0, -500.0), e=0.9, mu=0.3, steps=6000, every=5,
                 motions={"base": {"kind": "fixed"}}, dt_frac=0.1)


IMPACTS = [normal_elastic, normal_damped, normal_limit_force, oblique_sticking, oblique_sliding, sphere_plane,
           sphere_cylinder]
ALL = IMPACTS + [lambda: rolling("cdt"), lambda: rolling("epsd2"), open_close]


def wall_cohesive_rolling(rolling_model="cdt", cohesion="sjkr2"):
    """A spinning, sliding sphere landing on a cohesive floor (wall paths of cohesion and rolling)."""
    walls = [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0]}]
    r = 1e-4
    mat = {"name": "TiO2", "shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0}
    parts = [{"id": 1, "position": [0.0, 0.0, r + 1e-7], "radius": r, "velocity": [0.01, 0.0, -0.05],
              "omega": [30.0, 0.0, 20.0]}]
    return scene(f"wall-{cohesion}-{rolling_model}", parts, material=mat, walls=walls, e=0.3, mu=0.2, mur=0.1,
                 cohesion=cohesion, gamma=1e5, rolling=rolling_model, steps=4000, every=10, box=2e-3, dt_frac=0.3,
                 gravity=(0.0, 0.0, -9.81))


def staged_slide():
    """A sphere sliding on a plane; friction, gravity and rolling friction change between stages.

    Gravity is 2e4 m/s^2 so that friction acts visibly within the 1200 steps (0.3 ms).
    """
    walls = [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0], "direction": [0.0, 0.0, 1.0]}]
    parts = [{"id": 1, "position": [0.0, 0.0, R - 1e-8], "radius": R, "velocity": [0.5, 0.1, 0.0]}]
    base = scene("staged-slide", parts, walls=walls, e=0.5, mu=0.1, mur=0.05, rolling="cdt",
                 gravity=(0.0, 0.0, -2e4), steps=400, every=5)
    d = base.header()
    d["particles"] = base.particles
    d["stages"] = [
        {"name": "slide", "steps": 400},
        {"name": "grip", "steps": 400, "friction": 0.5, "rolling_friction": 0.2},
        {"name": "tilt", "steps": 400, "gravity": [2e4, 0.0, -2e4], "output_every": 4},
    ]
    return Scene.from_dict(d)


def pressed_sphere(held=True, plate_velocity=(0.0, 0.0, -0.01), later=((0.0, 0.0, 0.0), (0.0, 0.0, 0.02)),
                   normal=(0.0, 0.0, -1.0), cohesion="none", rolling="none", offset=(3e-4, 2e-4, 0.0)):
    """A sphere (r = 1 mm) pressed by a moving plate that then stops and moves on with ``later`` velocities.

    The plate is a mesh on LIGGGHTS and an exact plane on the reference engine.
    """
    r = 1e-3
    n = [c / sum(x * x for x in normal) ** 0.5 for c in normal]
    p0 = [0.0, 0.0, r + 2e-7]
    along = sum(offset[k] * n[k] for k in range(3))
    # the normal points at the sphere; the offset moves it along the plate, not away from it
    centre = [p0[k] + n[k] * (r + 2e-7) + offset[k] - along * n[k] for k in range(3)]
    mat = {"youngs_modulus": 1e9, "poisson": 0.3, "density": 2500.0}
    inter = {"restitution": [[0.5] * 2] * 2, "friction": [[0.3] * 2] * 2}
    if cohesion != "none":
        inter["cohesion_energy_density"] = [[1e5] * 2] * 2
    if rolling != "none":
        inter["rolling_friction"] = [[0.1] * 2] * 2
    stages = [{"name": "press", "steps": 400}]
    for k, v in enumerate(later):
        stages.append({"name": f"s{k + 1}", "steps": 300, "output_every": 7,
                       "wall_motions": {"plate": {"kind": "velocity" if any(v) else "fixed", "velocity": list(v)}}})
    return Scene.from_dict({
        "name": "pressed-sphere", "experiment": "crossval",
        "materials": [mat, mat],
        "particles": [{"id": 1, "position": centre, "radius": r, "group": "held" if held else "free"}],
        "motions": {"held": {"kind": "fixed"}} if held else {},
        "contact": {"cohesion": cohesion, "rolling": rolling},
        "interactions": inter,
        "walls": [{"name": "plate", "kind": "plane", "type": 2, "point": p0, "direction": n,
                   "motion": {"kind": "velocity", "velocity": list(plate_velocity)}}],
        "box": {"lo": [-0.004] * 3, "hi": [0.004] * 3},
        "timestep": {"value": 1e-7},
        "stages": stages,
        "output": {"every": 10, "probes": [{"name": "ball", "particle": 1}]},
    })


def viscous_drop():
    """A sphere falling onto a floor; viscous drag (fix viscous) switched on, changed and off between stages.

    Gravity 2e5 m/s^2 and a drag time m/c of 1e-5 s, so the drag acts within the run (4 x 300 steps of
    2.8e-7 s); the sphere lands on the floor 1 mm below while the drag acts.
    """
    walls = [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, -R - 1.0e-3],
              "direction": [0.0, 0.0, 1.0]}]
    parts = [{"id": 1, "position": [0.0, 0.0, 0.0], "radius": R, "velocity": [0.3, 0.0, 0.0]}]
    base = scene("viscous-drop", parts, walls=walls, e=0.5, mu=0.2, gravity=(0.0, 0.0, -2e5), steps=300, every=3)
    m = analytic.sphere_mass(R, ALUMINA["density"])
    d = base.header()
    d["particles"] = base.particles
    d["stages"] = [
        {"name": "free", "steps": 300},
        {"name": "drag", "steps": 300, "viscous_damping": m / 1e-5},
        {"name": "more", "steps": 300, "viscous_damping": m / 5e-6},
        {"name": "off", "steps": 300, "viscous_damping": 0.0},
    ]
    return Scene.from_dict(d)
