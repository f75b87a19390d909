"""Pour: a cohesive bed of scene E2's material formed under gravity in a periodic box on a floor.

Scene E2 (docs/reports/physics.md): r = 1e-4 m, G = 9e7 Pa, gamma = 1e4 J/m^3
(sjkr2), restitution 0.01, friction and rolling friction 1e-4 while the bed
forms, then 0.2 and 0.1; gravity -9.81 m/s^2; dt = 1e-6 s; periodic in x
and y.  The source inserted 10 000 spheres at 5e4 /s into a 15 x 1 x 6 mm
box; the default here is 2 000 spheres in 3 x 1 mm (same depth), a few
minutes on 2 cores.  ``n = 10000`` with ``width = 0.015`` is the source's size.

Simplified from the source, and why: instead of insertion at a rate from
above, the spheres start as a loose random column (``loose_column``: every
sphere in its own cell of a grid at solid fraction ``fill``, displaced at
random, no overlaps) that falls onto the floor as a whole and forms for the
source's 0.27 s at low friction.  Against the source's route (insertion at
E2's rate from above, LIGGGHTS, 3 seeds) the bed has the same coordination
(-3.1 %, within the seed scatter) and height (+1.3 %) and a 0.9 % lower
packing fraction (docs/reports/specimens.md).

Stages: ``form`` (t_form, low friction), ``settle`` (t_settle, 0.2 / 0.1).
With ``specimen = RUN_DIR`` the bed of a finished pour continues instead
(same box; its material must match): the same two stages run from that
state, e.g. ``--set t_form=0 --set t_settle=1e-4`` for 100 more steps.
Contact history starts at zero (see docs/reports/specimens.md).

Summary: ``n_particles``, ``packing_fraction`` (solid fraction between 0.25
and 0.75 of the bed height, exact sphere-slab volumes), ``coordination``
(particle-particle contacts per particle), ``bed_height`` [m] (where the
horizontally averaged solid fraction falls below half of its bulk value),
``kinetic_energy`` [J], ``max_speed`` [m/s]; all in O(N log N).
"""

from __future__ import annotations

import math

import numpy as np

from demwf import plotting
from demwf.errors import InputError
from demwf.experiments import Experiment, Param
from demwf.specimens.beds import E2, bed_scene
from demwf.specimens.recipes import loose_column
from demwf.specimens.sources import check_compatible, open_run
from demwf.specimens.statistics import SHOWN, bed_statistics

PARAMS = (
    Param("n", 2000, "-", "number of spheres", kind=int, lo=1, lo_open=False, hi=1e7, hi_open=False),
    Param("width", 3e-3, "m", "box length along x (periodic)", lo=0.0),
    Param("depth", 1e-3, "m", "box length along y (periodic)", lo=0.0),
    Param("radius", E2["radius"], "m", "sphere radius", lo=0.0),
    Param("fill", 0.25, "-", "solid fraction of the loose column", lo=1e-6, hi=0.45, lo_open=False,
          hi_open=False),
    Param("seed", 1, "-", "random seed of the column", kind=int, lo=0, lo_open=False),
    Param("restitution", E2["restitution"], "-", "coefficient of restitution (source 0.01; LIGGGHTS needs > 0.05)",
          lo=0.0, hi=1.0, hi_open=False),
    Param("gamma", E2["gamma"], "J/m^3", "cohesion energy density", lo=0.0, lo_open=False),
    Param("t_form", 0.27, "s", "forming time at low friction (the source's 0.27 s)", lo=0.0, lo_open=False),
    Param("t_settle", 0.04, "s", "settling time at friction 0.2, rolling friction 0.1", lo=0.0, lo_open=False),
    Param("dt", E2["dt"], "s", "time step", lo=0.0),
    Param("output_every", 1000, "steps", "interval of the output samples", kind=int, lo=1, lo_open=False),
    Param("particles_every", "end", "steps", "particle frames: an interval in steps, 'end' or 'none'", kind=str),
    Param("specimen", None, "-", "continue the bed of this finished pour (RUN_DIR) instead of a new column", kind=str),
)


def _frames(text):
    if text in ("end", "none"):
        return text
    try:
        v = int(text)
    except ValueError:
        raise InputError(f"particles_every = {text!r}: allowed: an interval in [1, inf) steps, 'end' or 'none'") from None
    if v < 1:
        raise InputError(f"particles_every = {v}: allowed: an interval in [1, inf) steps, 'end' or 'none'")
    return v


def build_scene(p):
    steps_form = int(round(p["t_form"] / p["dt"]))
    steps_settle = int(round(p["t_settle"] / p["dt"]))
    if steps_form + steps_settle == 0:
        raise InputError("t_form + t_settle = 0: allowed range: at least one step in all")
    stages = []
    if steps_form:
        stages.append({"name": "form", "steps": steps_form, "friction": E2["friction_form"],
                       "rolling_friction": E2["rolling_friction_form"]})
    if steps_settle:
        stages.append({"name": "settle", "steps": steps_settle, "friction": E2["friction"],
                       "rolling_friction": E2["rolling_friction"]})
    mat = {"radius": p["radius"], "gamma": p["gamma"], "dt": p["dt"]}
    if p["specimen"]:
        spec = open_run(p["specimen"], kinds=("pour",))
        table, src = spec.final_table(), spec.scene
        hi = src.box.hi
        scene = bed_scene(f"pour-continue-{len(table)}", table, hi, stages, experiment="pour", p=mat,
                          every=p["output_every"], particles_every=_frames(p["particles_every"]),
                          restitution=p["restitution"])
        check_compatible(src, scene.materials, where=f"specimen = {p['specimen']!r}")
        return scene
    r = p["radius"]
    lx, ly = p["width"], p["depth"]
    if lx < 2.2 * r or ly < 2.2 * r:
        raise InputError(f"width, depth = {lx:g}, {ly:g} m: allowed range [{2.2 * r:g}, inf) m (wider than a sphere)")
    height = p["n"] * 4.0 / 3.0 * math.pi * r**3 / (lx * ly * p["fill"])
    top = 0.1 * r + 3.0 * height + 10 * r  # room enough; the column uses what it needs from the bottom
    table = loose_column(p["n"], r, (0.0, 0.0, 0.1 * r), (lx, ly, top), fill=p["fill"], seed=p["seed"],
                         periodic=(True, True, False))
    hi_z = float(table.position[:, 2].max()) + 2 * r
    return bed_scene(f"pour-{p['n']}-seed{p['seed']}", table, (lx, ly, hi_z), stages, experiment="pour", p=mat,
                     every=p["output_every"], particles_every=_frames(p["particles_every"]),
                     restitution=p["restitution"])


def analyse(result, p):
    sc = result.scene
    f = result.final
    return bed_statistics(f["position"], result.particles["radius"], result.particles["mass"], f["velocity"],
                          f["omega"], sc.box.lo, sc.box.hi, sc.box.periodic, floor=0.0)


def plot(result, summary, p, out_dir):
    f = result.final
    x = f["position"]
    fig, ax = plotting.figure(f"pour: {summary['n_particles']} spheres ({result.engine}), packing "
                              f"{summary['packing_fraction']:.3f}, coordination {summary['coordination']:.2f}",
                              "x [mm]", "z [mm]")
    speed = np.linalg.norm(f["velocity"], axis=1)
    sc = ax.scatter(x[:, 0] * 1e3, x[:, 2] * 1e3, c=speed, s=2, cmap="viridis")
    ax.axhline(summary["bed_height"] * 1e3, color="C3", ls=":", lw=1, label="bed height")
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    fig.colorbar(sc, ax=ax, label="speed [m/s]", shrink=0.7)
    return [plotting.save(fig, out_dir / "bed.png")]


EXPERIMENT = Experiment(
    name="pour",
    title="cohesive bed of E2's material poured into a periodic box (a specimen for bulk tests)",
    order=50,
    shown=SHOWN,
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    doc=__doc__,
)
