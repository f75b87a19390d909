"""Cohesive beds of scene E2's material: the scene pieces shared by pours, continuations and the benchmark.

Material (scene E2, see docs/reports/physics.md): r = 1e-4 m, G = 9e7 Pa, nu = 0.28,
rho = 4240 kg/m^3, sjkr2 cohesion gamma = 1e4 J/m^3, cdt rolling friction,
friction 0.2 and rolling friction 0.1 (1e-4 and 1e-4 while the bed forms),
restitution 0.01 (below LIGGGHTS' floor of 0.05: substitute it there, or use
the same substitute on both engines to compare them), gravity -9.81 m/s^2
along z, dt = 1e-6 s, periodic in x and y over a floor plane at z = 0.
"""

from __future__ import annotations

from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable
from demwf.specimens.recipes import lattice as lattice_table

E2 = {"radius": 1e-4, "shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0, "gamma": 1e4,
      "friction": 0.2, "rolling_friction": 0.1, "friction_form": 1e-4, "rolling_friction_form": 1e-4,
      "restitution": 0.01, "dt": 1e-6}


def bed_scene(name: str, particles: ParticleTable, box_hi, stages, *, experiment="bed", p=None, every=1000,
              particles_every="end", probes=(), walls=(), restitution=None, rolling="cdt") -> Scene:
    """A scene of E2's material: ``particles`` in a box from (0, 0, 0) to ``box_hi`` [m], periodic in x, y,
    over a floor at z = 0, with the given stages (dicts) and extra walls (dicts)."""
    p = dict(E2, **(p or {}))
    mat = {"name": "TiO2", "shear_modulus": p["shear_modulus"], "poisson": p["poisson"], "density": p["density"]}
    m2 = lambda v: [[v, v], [v, v]]  # noqa: E731
    e = p["restitution"] if restitution is None else restitution
    return Scene.from_dict({
        "name": name, "experiment": experiment,
        "materials": [mat, dict(mat, name="tool")],
        "particles": particles,
        "contact": {"cohesion": "sjkr2", "rolling": rolling},
        "interactions": {"restitution": m2(e), "friction": m2(p["friction"]),
                         "cohesion_energy_density": m2(p["gamma"]), "rolling_friction": m2(p["rolling_friction"])},
        "gravity": [0.0, 0.0, -9.81],
        "walls": [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0],
                   "direction": [0.0, 0.0, 1.0]}] + list(walls),
        "box": {"lo": [0.0, 0.0, 0.0], "hi": list(box_hi), "periodic": [True, True, False]},
        "timestep": {"value": p["dt"]},
        "stages": list(stages),
        "output": {"every": every, "probes": list(probes), "particles_every": particles_every},
    })


def lattice(n, overlap=1e-9, width=None, steps=1000, every=None, restitution=0.06) -> Scene:
    """About ``n`` touching spheres on a simple-cubic lattice (overlap [m]) resting on the floor (benchmark bed).

    The box is square in x-y with ``width`` lattice sites (default: a cube of
    sites); every interior sphere has 6 contacts.  It is at rest from the
    first step, so a fixed number of steps measures the settled state
    without a long settling run first.
    """
    r = E2["radius"]
    a = 2.0 * r - overlap
    nx = width or max(3, round(n ** (1.0 / 3.0)))
    nz = max(1, round(n / nx**2))
    table = lattice_table(nx, nx, nz, r, spacing=a, origin=(0.5 * a, 0.5 * a, r - overlap / 2))
    return bed_scene(f"lattice-{len(table)}", table, (nx * a, nx * a, (nz + 4) * a),
                     [{"name": "run", "steps": steps}], every=every or steps, restitution=restitution)


def press(n, steps=200, speed=0.5, tool_radius=None, restitution=0.06) -> Scene:
    """About ``n`` spheres on a lattice with a cylinder (axis along y, across the periodic width) moving down
    into the top layer at ``speed`` [m/s] for ``steps`` steps: the scale test of moving tools and setup."""
    r = E2["radius"]
    a = 2.0 * r - 1e-9
    nx = max(3, round(n ** (1.0 / 3.0)))
    nz = max(1, round(n / nx**2))
    R = tool_radius or 5 * r
    table = lattice_table(nx, nx, nz, r, spacing=a, origin=(0.5 * a, 0.5 * a, r - 0.5e-9))
    top = float(table.position[:, 2].max()) + r
    lx = nx * a
    zc = top + R + 0.2 * r
    travel = speed * steps * E2["dt"]
    cyl = {"name": "tool", "kind": "cylinder", "type": 2, "point": [0.5 * lx, 0.5 * lx, zc],
           "direction": [0.0, 1.0, 0.0], "radius": R, "length": lx,
           "motion": {"kind": "velocity", "velocity": [0.0, 0.0, -speed]}}
    return bed_scene(f"press-{len(table)}", table, (lx, lx, zc + R + 4 * r + travel), [{"name": "press", "steps": steps}],
                     experiment="press", every=max(1, steps // 20), walls=[cyl], restitution=restitution)
