"""Cohesive beds of scene E2's material: a poured bed that settles, and a lattice bed for benchmarks.

Material (``shared/spec/experiments.md``, E2): r = 1e-4 m, G = 9e7 Pa,
nu = 0.28, rho = 4240 kg/m^3, sjkr2 cohesion gamma = 1e4 J/m^3, cdt rolling
friction, friction 0.2, gravity -9.81 m/s^2 along z, dt = 1e-6 s, periodic in
x and y over a floor plane.  The source's restitution 0.01 is below LIGGGHTS'
limit; these beds use ``restitution`` = 0.06 by default on both engines.

Simplified, and why: the source inserted particles at a fixed rate from above;
here they start at random non-overlapping positions in a column (poured bed)
or on a simple-cubic lattice of touching spheres (benchmark bed: it is at
rest from the first step, so a fixed number of steps measures the settled
state without a long settling run first).
"""

from __future__ import annotations

import math

import numpy as np

from .scene import Scene

E2 = {"radius": 1e-4, "shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0, "gamma": 1e4,
      "friction": 0.2, "rolling_friction": 0.1, "restitution": 0.06, "dt": 1e-6}


def _scene(name, positions, lx, ly, lz, steps, every, p=E2, rolling="cdt"):
    r = p["radius"]
    mat = {"name": "TiO2", "shear_modulus": p["shear_modulus"], "poisson": p["poisson"], "density": p["density"]}
    m2 = lambda v: [[v, v], [v, v]]  # noqa: E731
    parts = [{"id": i + 1, "position": [float(c) for c in xyz], "radius": r} for i, xyz in enumerate(positions)]
    return Scene.from_dict({
        "name": name, "experiment": "bed",
        "materials": [mat, dict(mat, name="floor")],
        "particles": parts,
        "contact": {"cohesion": "sjkr2", "rolling": rolling},
        "interactions": {"restitution": m2(p["restitution"]), "friction": m2(p["friction"]),
                         "cohesion_energy_density": m2(p["gamma"]), "rolling_friction": m2(p["rolling_friction"])},
        "gravity": [0.0, 0.0, -9.81],
        "walls": [{"name": "floor", "kind": "plane", "type": 2, "point": [0.0, 0.0, 0.0],
                   "direction": [0.0, 0.0, 1.0]}],
        "box": {"lo": [0.0, 0.0, 0.0], "hi": [lx, ly, lz], "periodic": [True, True, False]},
        "timestep": {"value": p["dt"]},
        "stages": [{"name": "run", "steps": steps}],
        "output": {"every": every, "probes": [], "particles": True},
    })


def poured(n=200, width=8.0, seed=1, steps=40000, every=4000, fill=0.25):
    """``n`` spheres at random non-overlapping positions above the floor of a ``width`` r square box.

    ``fill`` is the solid fraction of the initial column; the bed settles
    under gravity in ``steps`` steps (the default lets 200 spheres come to
    rest; check with :func:`bed_statistics` over the last outputs).
    """
    r = E2["radius"]
    rng = np.random.default_rng(seed)
    lx = ly = width * r
    h = n * 4.0 / 3.0 * math.pi * r**3 / (lx * ly * fill)
    pos = np.empty((n, 3))
    k = 0
    tries = 0
    while k < n:
        tries += 1
        if tries > 200000:
            raise ValueError("could not place the particles: lower fill")
        c = rng.uniform((0, 0, 1.05 * r), (lx, ly, 1.05 * r + h))
        d = pos[:k] - c
        d[:, :2] -= np.round(d[:, :2] / [lx, ly]) * [lx, ly]
        if k == 0 or (np.einsum("ij,ij->i", d, d) >= (2.02 * r) ** 2).all():
            pos[k] = c
            k += 1
    return _scene(f"poured-{n}", pos, lx, ly, 2.0 * h + 4 * r, steps, every)


def lattice(n, overlap=1e-9, width=None, steps=1000, every=None):
    """About ``n`` touching spheres on a simple-cubic lattice (overlap [m]) resting on the floor.

    The box is square in x-y with ``width`` lattice sites (default: a cube of
    sites); every interior sphere has 6 contacts.
    """
    r = E2["radius"]
    a = 2.0 * r - overlap
    nx = width or max(3, round(n ** (1.0 / 3.0)))
    nz = max(1, round(n / nx**2))
    ii, jj, kk = np.meshgrid(np.arange(nx), np.arange(nx), np.arange(nz), indexing="ij")
    pos = np.stack([(ii + 0.5) * a, (jj + 0.5) * a, r - overlap / 2 + kk * a], axis=-1).reshape(-1, 3)
    return _scene(f"lattice-{len(pos)}", pos, nx * a, nx * a, (nz + 4) * a, steps, every or steps)


def bed_statistics(result, sample=-1) -> dict:
    """Packing fraction and mean coordination of a bed at output ``sample``.

    ``packing_fraction`` = N V / (2 A <z>) with <z> the mean centre height
    (exact for a uniform column from the floor); ``coordination`` = mean
    number of particle–particle contacts per particle.
    """
    sc = result.scene
    x = result.trajectory("position")[sample]
    r = result.particles["radius"]
    lx, ly = sc.box.hi[0] - sc.box.lo[0], sc.box.hi[1] - sc.box.lo[1]
    vol = (4.0 / 3.0 * math.pi * r**3).sum()
    phi = vol / (2.0 * lx * ly * x[:, 2].mean())
    d = x[:, None, :] - x[None, :, :]
    d[..., 0] -= np.round(d[..., 0] / lx) * lx
    d[..., 1] -= np.round(d[..., 1] / ly) * ly
    dist = np.sqrt((d**2).sum(-1))
    touch = dist < (r[:, None] + r[None, :])
    np.fill_diagonal(touch, False)
    ke = 0.5 * (result.particles["mass"][:, None] * result.trajectory("velocity")[sample] ** 2).sum()
    return {"packing_fraction": float(phi), "coordination": float(touch.sum() / len(x)), "kinetic_energy": float(ke)}
