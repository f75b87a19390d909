"""Flatten a poured bed with a plate, as the source did for scene E2 (then the plate moves away).

Takes a finished pour (``specimen = RUN_DIR``).  A plate (a plane facing
down, across the whole periodic cross-section) starts at the top of the
highest sphere (or, with ``end_depth``, where its travel ends that far below
the 99th-percentile sphere top) and moves down at ``speed`` for ``time`` (E2: 0.01 m/s for
16 ms, 0.16 mm; E3: 0.07 m/s for 6 ms), then moves up at ``retract_speed``
for ``retract_time``, and the bed relaxes for ``relax_time`` with the plate
out of reach.  Material, contact model and box come from the specimen; the
box grows upward if the plate's path needs it.  The result's final state is
the flattened bed, the specimen of the indentation experiment.

Summary: the bed statistics of ``pour`` (packing fraction, coordination,
bed height, kinetic energy) and the plate's largest force.
"""

from __future__ import annotations

import numpy as np

from demwf import plotting
from demwf.errors import InputError
from demwf.experiments import Experiment, Param
from demwf.specimens.sources import open_run
from demwf.specimens.statistics import SHOWN, bed_statistics

PARAMS = (
    Param("specimen", None, "-", "the poured bed to flatten (RUN_DIR of a pour)", kind=str),
    Param("speed", 0.01, "m/s", "plate speed down", lo=0.0),
    Param("time", 16e-3, "s", "how long the plate moves down", lo=0.0),
    Param("retract_speed", 0.05, "m/s", "plate speed up", lo=0.0),
    Param("retract_time", 10e-3, "s", "how long the plate moves up", lo=0.0),
    Param("relax_time", 10e-3, "s", "relaxation with the plate away", lo=0.0, lo_open=False),
    Param("end_depth", None, "m", "start the plate so that it stops this far below the 99th-percentile sphere top "
          "(default: start at the highest sphere)", lo=0.0, lo_open=False),
    Param("restitution", None, "-", "coefficient of restitution (default: the specimen's)", lo=0.0, hi=1.0,
          hi_open=False),
    Param("dt", None, "s", "time step (default: the specimen's; the plate's load can make the pour's step unstable: "
          "docs/reports/specimens.md)", lo=0.0),
    Param("output_every", 1000, "steps", "interval of the output samples", kind=int, lo=1, lo_open=False),
)


def source_scene(p):
    if not p["specimen"]:
        raise InputError("specimen: a finished pour is needed (--set specimen=runs/pour/<hash>)")
    spec = open_run(p["specimen"], kinds=("pour",))
    return spec.scene, spec.final_table()


def build_scene(p):
    src, table = source_scene(p)
    dt = p["dt"] or src.dt
    tops = table.position[:, 2] + table.radius
    down = int(round(p["time"] / dt))
    top = float(tops.max())
    if p["end_depth"] is not None:  # the plate's travel ends end_depth below the bed's 99th-percentile top
        top = max(float(np.percentile(tops, 99)) - p["end_depth"] + p["speed"] * down * dt, top)  # never inside
    up = int(round(p["retract_time"] / dt))
    relax = int(round(p["relax_time"] / dt))
    if down < 1 or up < 1:
        raise InputError("time, retract_time: allowed range: at least one step each")
    lo, hi = np.array(src.box.lo), np.array(src.box.hi)
    end = top - p["speed"] * down * dt + p["retract_speed"] * up * dt
    hi_z = max(hi[2], top, end) + 4 * float(table.radius.max())
    centre = 0.5 * (lo + hi)
    plate = {"name": "plate", "kind": "plane", "type": 2, "point": [centre[0], centre[1], top],
             "direction": [0.0, 0.0, -1.0], "motion": {"kind": "velocity", "velocity": [0.0, 0.0, -p["speed"]]}}
    stages = [
        {"name": "flatten", "steps": down},
        {"name": "retract", "steps": up, "wall_motions": {"plate": {"kind": "velocity",
                                                                    "velocity": [0.0, 0.0, p["retract_speed"]]}}},
        {"name": "relax", "steps": relax, "wall_motions": {"plate": {"kind": "fixed"}}},
    ]
    if relax == 0:
        stages.pop()
    h = src.header()
    if p["restitution"] is not None:
        n = len(h["materials"])
        h["interactions"]["restitution"] = [[p["restitution"]] * n for _ in range(n)]
    h.update(name=f"flatten-{len(table)}", experiment="flatten-bed", particles=table, stages=stages,
             walls=[w for w in h["walls"] if w["name"] != "plate"] + [plate],
             box=dict(h["box"], hi=[hi[0], hi[1], hi_z]),
             output={"every": p["output_every"], "probes": [], "particles_every": "end"})
    if p["dt"]:
        h["timestep"] = {"value": dt}
    from demwf.scene.model import Scene

    return Scene.from_dict(h)


def analyse(result, p):
    sc = result.scene
    f = result.final
    out = bed_statistics(f["position"], result.particles["radius"], result.particles["mass"], f["velocity"],
                         f["omega"], sc.box.lo, sc.box.hi, sc.box.periodic, floor=0.0)
    out["plate_max_force"] = float(np.abs(result.wall("plate")["force"][:, 2]).max())
    return out


def plot(result, summary, p, out_dir):
    w = result.wall("plate")
    fig, ax = plotting.figure(f"flatten-bed ({result.engine}): plate force", "time [ms]", "force on the plate [mN]")
    ax.plot(result.time * 1e3, w["force"][:, 2] * 1e3, "-", lw=1)
    return [plotting.save(fig, out_dir / "plate_force.png")]


EXPERIMENT = Experiment(
    name="flatten-bed",
    title="flatten a poured bed with a plate (the source's E2/E3 preparation)",
    order=60,
    shown=SHOWN,
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    doc=__doc__,
)
