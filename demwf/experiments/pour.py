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
random, no overlaps) that falls onto the floor as a whole.  Against the
source's route (insertion at E2's rate from above, LIGGGHTS, 3 seeds) the
column forming for the source's 0.27 s gives the same coordination (-3.1 %,
within the seed scatter) and height (+1.3 %) and a 0.9 % lower packing
fraction (docs/reports/specimens.md).

The accelerated route (the default): the column falls and the bed compacts
under ``form_gravity`` times 9.81 m/s^2 (4 by default), then gravity steps
down to 9.81 m/s^2 in 6 geometric steps over ``t_relax`` at low friction,
then the bed settles at 0.2 / 0.1.  The fall and the compaction are driven by
gravity and take 1 / sqrt(form_gravity) of their time at 1 g; the forming
time is the column's free fall under form_gravity plus 0.06 s /
sqrt(form_gravity) (``T_COMPACT``: after the column lands, the bed's
coordination stops rising within 0.06 s at 1 g; its packing fraction within
0.01 s).  The source's 0.27 s at 1 g were spent mostly on a bed that had
formed: its coordination wanders by +-0.2 while the spheres, almost without
friction, keep rearranging.  ``--set form_gravity=1 --set t_form=0.27 --set
t_relax=0 --set t_settle=0.04`` is the source's route (the scene, and the hash,
of the pours made before the accelerated route).

Stages: ``form`` (t_form, low friction, form_gravity), ``relax0``-``relax5``
(t_relax, low friction, gravity stepping down), ``settle`` (t_settle, 0.2 / 0.1).
With ``specimen = RUN_DIR`` the bed of a finished pour continues instead
(same box; its material must match): the same stages run from that
state (forming for T_COMPACT / sqrt(form_gravity) unless ``t_form`` is given),
e.g. ``--set t_form=0 --set t_relax=0 --set t_settle=1e-4`` for 100 more steps.
Contact history starts at zero (see docs/reports/specimens.md).

Summary: ``n_particles``, ``packing_fraction`` (solid fraction between 0.25
and 0.75 of the bed height, exact sphere-slab volumes), ``coordination``
(particle-particle contacts per particle), ``fabric_anisotropy``, ``force_cv``
and ``force_p90`` (the contact normals' anisotropy about the vertical and the
spread of the normal forces, demwf.specimens.statistics.contact_fabric),
``bed_height`` [m] (where the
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

#: steps of the gravity ramp after forming under form_gravity
RAMP = 6
#: time [s] the bed takes at 1 g to compact after the column lands (coordination from 4.5 to 5.7 on E2's bed at
#: 5e-7 s: docs/reports/specimens.md); under k g it takes T_COMPACT / sqrt(k)
T_COMPACT = 0.06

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
    Param("t_form", None, "s", "forming time at low friction (default: the column's free fall under form_gravity plus "
          "0.06 s / sqrt(form_gravity) for the bed to compact; the source's 0.27 s at 1 g: --set form_gravity=1 --set "
          "t_form=0.27 --set t_relax=0 --set t_settle=0.04)", lo=0.0, lo_open=False),
    Param("form_gravity", 4.0, "-", "gravity while forming, in multiples of 9.81 m/s^2: the fall and the compaction "
          "take 1 / sqrt(form_gravity) of their time at 1 g (docs/reports/specimens.md)", lo=1.0, lo_open=False,
          hi=16.0, hi_open=False),
    Param("t_relax", 0.02, "s", "time at low friction in which gravity steps down from form_gravity to 9.81 m/s^2 "
          f"(in {RAMP} geometric steps; a sudden drop makes the bed spring up and lose contacts, and a ramp of 6 ms "
          "lost 3.7 % of the contacts on E2 small, one of 20 ms 0.9 %)", lo=0.0, lo_open=False),
    Param("t_settle", 0.01, "s", "settling time at friction 0.2, rolling friction 0.1 (the kinetic energy falls below "
          "1e-15 J within 5 ms at 5e-7 s)", lo=0.0, lo_open=False),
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


def _stages(p, t_form, frames):
    """The pour's stages: form (low friction, form_gravity), the gravity ramp down to 1 g, settle (0.2 / 0.1)."""
    k, dt = p["form_gravity"], p["dt"]
    n_form, n_relax, n_settle = (int(round(t / dt)) for t in (t_form, p["t_relax"], p["t_settle"]))
    if n_form + n_relax + n_settle == 0:
        raise InputError("t_form + t_relax + t_settle = 0: allowed range: at least one step in all")
    low = {"friction": E2["friction_form"], "rolling_friction": E2["rolling_friction_form"]}

    def g(f):  # a stage's gravity, f times 9.81 m/s^2; at 1 g throughout no stage sets one (the source's scene)
        return {"gravity": [0.0, 0.0, -9.81 * f]} if k != 1.0 else {}

    stages = [dict(name="form", steps=n_form, **low, **g(k))] if n_form else []
    ramp = RAMP if k != 1.0 and n_relax >= RAMP else 1
    for j in range(ramp if n_relax else 0):  # friction stays low; no frames in between unless asked for
        stages.append(dict(name=f"relax{j}", steps=n_relax * (j + 1) // ramp - n_relax * j // ramp,
                           **({} if stages else low), **g(k ** (1.0 - (j + 1) / ramp)),
                           **({"particles_every": "none"} if frames == "end" else {})))
    if n_settle:
        stages.append(dict(name="settle", steps=n_settle, friction=E2["friction"],
                           rolling_friction=E2["rolling_friction"], **g(1.0)))
    return stages


def build_scene(p):
    k = p["form_gravity"]
    frames = _frames(p["particles_every"])
    mat = {"radius": p["radius"], "gamma": p["gamma"], "dt": p["dt"]}
    if p["specimen"]:
        spec = open_run(p["specimen"], kinds=("pour",))
        table, src = spec.final_table(), spec.scene
        hi = src.box.hi
        t_form = T_COMPACT / math.sqrt(k) if p["t_form"] is None else p["t_form"]
        scene = bed_scene(f"pour-continue-{len(table)}", table, hi, _stages(p, t_form, frames), experiment="pour",
                          p=mat, every=p["output_every"], particles_every=frames,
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
    t_form = p["t_form"]
    if t_form is None:  # the column's top falls to the floor, then the bed compacts
        t_form = math.sqrt(2.0 * (hi_z - r) / (9.81 * k)) + T_COMPACT / math.sqrt(k)
    return bed_scene(f"pour-{p['n']}-seed{p['seed']}", table, (lx, ly, hi_z), _stages(p, t_form, frames),
                     experiment="pour", p=mat, every=p["output_every"], particles_every=frames,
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
