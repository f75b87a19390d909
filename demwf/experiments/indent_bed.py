"""E2/E3 — cylindrical indentation of a cohesive bed: moduli, yield and hardness, on both engines.

Scenes E2 and E3 (docs/reports/physics.md): a bed of E2's material in a box periodic
in x and y on a floor; a cylinder (axis along y, across the periodic width,
the bed's material) moves down at 8 mm/s, and back up.  The bed is a
specimen, formed once and reused by every indentation run on it:

1. ``pour`` — the spheres fall as a loose column and form at friction 1e-4
   under 4 g, gravity steps down to 1 g, and they settle at 0.2 / 0.1 (the
   pour's accelerated route; ``preset=source`` forms for the source's 0.27 s,
   E3: 0.35 s, at 1 g; the source inserted them at a rate from above:
   docs/reports/specimens.md compares the beds);
2. ``flatten-bed`` — the source's plate (E2: 0.01 m/s for 16 ms from the
   highest sphere; E3: 0.07 m/s for 6 ms, ending 50 um, half a radius,
   below the 99th-percentile sphere top — from the highest sphere its
   0.42 mm crushed the bed, 3.5 N, and lost a sphere), then away, at a
   step of 1.25e-7 s (``PLATE_DT``: at the source's 1e-6 s the loaded bed
   goes unstable);
3. this experiment — the indenter starts ``gap`` above the highest sphere
   under it, moves down ``gap + depth`` at ``speed``, holds for ``hold``,
   and moves back up at ``unload_speed`` for ``fine_unload`` (sampled every
   step: the bed's elastic recovery is below a micrometre), then lifts off at
   ``lift_speed`` until it is clear of the bed.

``demwf run indent-bed`` makes (or reuses, by hash) steps 1 and 2 on
``specimen_engine`` unless ``specimen`` names a flattened bed, so the two
engines indent the same bed.  Presets: ``full`` is the source's size (E2:
10 000 spheres in 15 x 1 mm, R = 2 mm; E3: 40 000 in 30 x 1 mm, R = 3 mm);
``small`` (the default) keeps the material, the bed height, the depth
direction and the indenter, and narrows the box (E2: 4 000 spheres in
6 x 1 mm; E3: 12 000 in 9 x 1 mm) — the periodic images of the indenter come
closer (docs/reports/indentation.md measures what that changes).

Simplified from the source, and why: the source reversed the indenter at
once at 40 mm/s; the force then collapses within a sample and the unloading
curve is not resolved (``source_unloading = true`` does that and the summary
says so).  By default the indenter holds and unloads at half the loading
speed, which Oliver–Pharr needs.  The depth is set (``depth``) instead of a
time at constant speed from an unknown start.

Analyses (demwf.analysis.indentation): depth from first contact (the first
sample whose force exceeds ``contact_threshold`` of the peak); the elastic
limit by segmented regression with its 95 % interval; loading stiffness;
the source's modulus ``sqrt(pi)/(2 sqrt(A)) S`` at the elastic limit with
``A = pi (2 R h - h^2)``; Tabor's yield ``p_m/1.07``; the Mesarovic–Fleck
depth (a/R = 0.16); Oliver–Pharr on the unloading curve; the contact
half-width from the particles touching the indenter in each frame, the
line-contact hardness ``F/(2 a w)`` and the plane-strain Hertz modulus
``E* = 4 P' R/(pi a^2)`` fitted over the elastic frames.
"""

from __future__ import annotations

import math

import numpy as np

from demwf import engines, plotting
from demwf.analysis import indentation as ind
from demwf.errors import InputError
from demwf.experiments import Bench, Chart, Experiment, Knob, Param, Preset
from demwf.physics import analytic
from demwf.scene.model import Material, Scene
from demwf.scene.plan import stage_plan, wall_position
from demwf.specimens.beds import E2
from demwf.specimens.sources import check_compatible, open_run
from demwf.specimens.statistics import bed_statistics

#: per scene: indenter radius [m], the source's forming time [s] (preset=source), plate speed [m/s] and time [s];
#: per preset: spheres, width [m]
SCENES = {"E2": {"radius": 2e-3, "t_form": 0.27, "plate_speed": 0.01, "plate_time": 16e-3,
                 "full": (10000, 15e-3), "small": (4000, 6e-3)},
          "E3": {"radius": 3e-3, "t_form": 0.35, "plate_speed": 0.07, "plate_time": 6e-3, "plate_end_depth": 5e-5,
                 "full": (40000, 30e-3), "small": (12000, 9e-3)}}
#: the plate's time step [s]: under the plate's load the source's 1e-6 s is unstable (spheres reach 4 m/s and one
#: leaves through the floor); the plate's final force at 5e-7 / 2.5e-7 / 1.25e-7 s is 0.21 / 0.44 / 0.50 N
#: (docs/reports/specimens.md, 2026-12-22)
PLATE_DT = 1.25e-7
INDENTER = "indenter"

#: the runs a specimen of indent-bed may be: a flattened bed, or a poured one
SPECIMEN_KINDS = ("flatten-bed", "pour")

PARAMS = (
    Param("scene", "E2", "-", "the source's scene", kind=str, choices=("E2", "E3")),
    Param("preset", "small", "-", "small (a few minutes on 2 cores), full (the source's size) or source (the "
          "source's size and settings: 8 mm/s, no hold, back up at 40 mm/s; see preset_substitutions)", kind=str,
          choices=("small", "full", "source")),
    Param("specimen", None, "-", "a flattened bed (RUN_DIR of flatten-bed); default: made by pour + flatten-bed",
          kind=str),
    Param("specimen_engine", "reference", "-", "engine that makes the specimen when none is given", kind=str,
          choices=engines.names()),
    Param("seed", 1, "-", "random seed of the pour", kind=int, lo=0, lo_open=False),
    Param("restitution", 0.01, "-", "coefficient of restitution (source 0.01; LIGGGHTS needs > 0.05)", lo=0.0,
          hi=1.0, hi_open=False),
    Param("radius", None, "m", "indenter radius (default: the scene's, E2 2 mm, E3 3 mm)", lo=0.0),
    Param("depth", 3e-4, "m", "indentation depth below first contact", lo=0.0),
    Param("speed", 2e-3, "m/s", "loading speed (the source's 8e-3; the moduli depend on it: docs/reports/indentation.md)",
          lo=0.0),
    Param("unload_speed", 1e-4, "m/s", "speed of the first part of the unloading (its recovery is below a micrometre)",
          lo=0.0),
    Param("hold", 2e-2, "s", "hold at the largest depth (the bed creeps)", lo=0.0, lo_open=False),
    Param("source_unloading", False, "-", "the source's unloading: no hold, back up at once at 40 mm/s", kind=bool),
    Param("gap", 2e-5, "m", "start gap between the indenter and the highest sphere under it", lo=0.0),
    Param("facet_angle", 1.0, "deg", "indenter mesh facet angle on LIGGGHTS (docs/reports/tools.md)", lo=0.0, hi=30.0,
          hi_open=False),
    Param("frames", 40, "-", "particle frames during loading (contact width)", kind=int, lo=2, lo_open=False),
    Param("sample_travel", 1e-6, "m", "indenter travel between two samples of the force", lo=0.0),
    Param("fine_unload", 1e-6, "m", "the first part of the unloading, sampled at every step", lo=0.0),
    Param("lift_speed", 2e-2, "m/s", "speed of the indenter's lift-off after that part", lo=0.0),
    Param("contact_threshold", 0.01, "-", "first contact: force above this fraction of the peak", lo=0.0, hi=1.0),
    Param("dt", 5e-7, "s", "time step (the source's 1e-6 s is above the bed's damped stability limit, 6.8e-7 s at "
          "e = 0.01, and gives a stiffness about 20 % low; at 5e-7 s the stiffness is within 0.2 % of 6.25e-8 s, with "
          "a trajectory scatter of about 4 % per run: docs/reports/sweeps.md)", lo=0.0),
)
SOURCE_UNLOAD_SPEED = 40e-3
#: the bed size of each preset
SIZE = {"small": "small", "full": "full", "source": "full"}
#: E2 and E3 as the source ran them (its step of 1e-6 s; its restitution 0.01, frictions and cdt rolling are the
#: defaults)
SOURCE = Preset(
    values={"speed": "8e-3", "source_unloading": "true", "dt": "1e-6"},
    substitutions=(
        "the bed is a loose column (solid fraction 0.25) left to fall for the source's forming time at 1 g, not "
        "spheres inserted at 5e4 /s (2e5 /s for E3): the same spheres, frictions and times (docs/reports/specimens.md)",
        f"the flattening plate runs at {PLATE_DT:g} s, not the source's 1e-6 s: at 1e-6 s under the plate the "
        "spheres reach 4.4 m/s and one leaves through the floor (docs/reports/specimens.md)",
        "the indenter starts 20 um above the bed (gap) and goes 0.3 mm below first contact (depth); the source moved "
        "it down for 0.1 s at 8 mm/s from a height it does not give",
        "the cylinder is exact on the reference engine and a mesh of facet_angle facets on LIGGGHTS; LIGGGHTS needs "
        "a restitution above 0.05 (--substitute-restitution, recorded in the result)",
    ))


def _radius(p) -> float:
    return p["radius"] or SCENES[p["scene"]]["radius"]


def prepare(p, run):
    """Make (or reuse) the flattened bed: pour, then flatten-bed, on ``specimen_engine``."""
    if p["specimen"]:
        return p
    sc = SCENES[p["scene"]]
    n, width = sc[SIZE[p["preset"]]]
    bed = {"n": n, "width": width, "seed": p["seed"], "restitution": p["restitution"], "dt": p["dt"]}
    if p["preset"] == "source":  # the source's forming time at 1 g
        bed.update(form_gravity=1.0, t_form=sc["t_form"], t_relax=0.0, t_settle=0.04)
    pour = run("pour", bed, p["specimen_engine"])
    plate = {"specimen": str(pour.path), "speed": sc["plate_speed"], "time": sc["plate_time"],
             "dt": min(p["dt"], PLATE_DT)}
    if "plate_end_depth" in sc:
        plate["end_depth"] = sc["plate_end_depth"]
    flat = run("flatten-bed", plate, p["specimen_engine"])
    p["specimen"] = str(flat.path)
    return p


def build_scene(p):
    if not p["specimen"]:
        raise InputError("specimen: a flattened bed is needed (run through demwf, which makes one, or --set "
                         "specimen=runs/flatten-bed/<hash>)")
    spec = open_run(p["specimen"], kinds=SPECIMEN_KINDS)
    src, table = spec.scene, spec.final_table()
    R = _radius(p)
    lo, hi = np.array(src.box.lo), np.array(src.box.hi)
    L = hi - lo
    if not (src.box.periodic[0] and src.box.periodic[1]):
        raise InputError(f"specimen = {p['specimen']!r}: the bed must be periodic in x and y")
    if 2 * R >= L[0]:
        raise InputError(f"radius = {R:g} m: the indenter ({2 * R:g} m wide) is wider than the periodic box "
                         f"({L[0]:g} m); allowed range (0, {0.5 * L[0]:g}) m")
    r = float(table.radius.max())
    xc, yc = lo[0] + 0.5 * L[0], lo[1] + 0.5 * L[1]
    x = table.position
    under = np.abs(x[:, 0] - xc) < math.sqrt(2 * R * p["depth"]) + r
    top = float((x[under, 2] + table.radius[under]).max())
    bed = float(np.percentile(x[:, 2] + table.radius, 99))
    if p["depth"] >= 0.9 * bed:
        raise InputError(f"depth = {p['depth']:g} m: the bed is {bed:.3g} m high; allowed range "
                         f"(0, {0.9 * bed:.3g}) m")
    a_max = math.sqrt(2 * R * p["depth"])
    if 2 * a_max >= L[0]:
        raise InputError(f"depth = {p['depth']:g} m: the contact would be {2 * a_max:.3g} m wide, the periodic box "
                         f"{L[0]:.3g} m; allowed range (0, {(0.5 * L[0]) ** 2 / (2 * R):.3g}) m")
    zc = top + p["gap"] + R
    dt = p["dt"]
    v, vu = p["speed"], (SOURCE_UNLOAD_SPEED if p["source_unloading"] else p["unload_speed"])
    travel = p["gap"] + p["depth"]
    load = int(math.ceil(travel / (v * dt)))
    back = travel + 2 * r
    unload = int(math.ceil(back / (vu * dt)))
    vl = max(vu, p["lift_speed"])
    hold = 0 if p["source_unloading"] else int(round(p["hold"] / dt))
    every_load = max(1, int(round(p["sample_travel"] / (v * dt))))
    stages = [{"name": "load", "steps": load, "output_every": every_load,
               "particles_every": max(1, load // p["frames"])}]
    if hold:
        stages.append({"name": "hold", "steps": hold, "output_every": every_load, "particles_every": "end",
                       "wall_motions": {INDENTER: {"kind": "fixed"}}})
    # the elastic recovery of the bed is a fraction of a micrometre: sample the first part of the unloading every step
    fine = min(unload, int(math.ceil(p["fine_unload"] / (vu * dt))))
    stages.append({"name": "unload", "steps": fine, "output_every": 1, "particles_every": "none",
                   "wall_motions": {INDENTER: {"kind": "velocity", "velocity": [0.0, 0.0, vu]}}})
    rest = back - fine * vu * dt
    if rest > 0:  # lift the indenter clear of the bed (not analysed) at lift_speed
        lift = int(math.ceil(rest / (vl * dt)))
        stages.append({"name": "lift", "steps": lift, "output_every": max(1, int(round(p["sample_travel"] / (vl * dt)))),
                       "particles_every": "end",
                       "wall_motions": {INDENTER: {"kind": "velocity", "velocity": [0.0, 0.0, vl]}}})
    tool = {"name": INDENTER, "kind": "cylinder", "type": 2, "point": [xc, yc, zc], "direction": [0.0, 1.0, 0.0],
            "radius": R, "length": L[1], "facet_angle": p["facet_angle"],
            "motion": {"kind": "velocity", "velocity": [0.0, 0.0, -v]}}
    h = src.header()
    n = len(h["materials"])
    h["interactions"]["restitution"] = [[p["restitution"]] * n for _ in range(n)]
    h["timestep"] = {"value": dt}
    h.update(name=f"indent-{p['scene']}-{p['preset']}", experiment="indent-bed", particles=table, stages=stages,
             walls=[w for w in h["walls"] if w["name"] == "floor"] + [tool],
             box=dict(h["box"], hi=[hi[0], hi[1], zc + R + 4 * r]),
             output={"every": every_load, "probes": [], "particles_every": "none"},
             meta={"bed_top": top, "indenter_radius": R, "width": float(L[1])})
    scene = Scene.from_dict(h)
    check_compatible(src, [Material(name="TiO2", shear_modulus=E2["shear_modulus"], poisson=E2["poisson"],
                                    density=E2["density"])], where=f"specimen = {p['specimen']!r}")
    return scene


def load_depth(result, threshold: float):
    """(depth h [m], force F [N], stage names per sample, depth origin [m]) of the indenter."""
    w = result.wall(INDENTER)
    sc = result.scene
    R = sc.meta["indenter_radius"]
    F = w["force"][:, 2]
    zb = w["position"][:, 2] - R
    names = np.array([s.name for s in sc.stages])[result.stage]
    loading = names == "load"
    peak = F.max()
    first = np.nonzero(loading & (F > threshold * peak))[0]
    if not len(first):
        raise ValueError("the indenter never touched the bed")
    z0 = zb[first[0]]
    return z0 - zb, F, names, z0


def analyse(result, p):
    sc = result.scene
    R = sc.meta["indenter_radius"]
    w = sc.meta["width"]
    h, F, names, z0 = load_depth(result, p["contact_threshold"])
    load = (names == "load") & (h >= 0)
    # the unloading curve starts where the hold ends: the last hold sample, then the unloading
    un = np.isin(names, ("unload", "lift"))
    first = np.nonzero(un)[0]
    if len(first):
        un[first[0] - 1] = True
    vu = SOURCE_UNLOAD_SPEED if p["source_unloading"] else p["unload_speed"]
    out = {"indenter_radius": R, "width": w, "first_contact_height": float(z0)}
    out.update(ind.curve(h, F, R, load, un, min_recovery=2 * vu * p["dt"]))
    hy = out["elastic_limit_depth"]
    out.update(_contact_width(result, p, R, w, z0, hy))
    spec = open_run(p["specimen"], kinds=SPECIMEN_KINDS) if p.get("specimen") else None
    if spec is not None:
        f = spec.final
        st = bed_statistics(f["position"], spec.particles["radius"], spec.particles["mass"], f["velocity"],
                            f["omega"], spec.scene.box.lo, spec.scene.box.hi, spec.scene.box.periodic, floor=0.0)
        out.update(packing_fraction=st["packing_fraction"], coordination=st["coordination"],
                   bed_height=st["bed_height"])
    out["n_particles"] = int(result.attrs["n_particles"])
    out.update(_step_check(sc))
    return out


def _step_check(scene) -> dict:
    """The bed's time-step limit from its contacts linearised with their damping (demwf.physics.stability.time_step_limit)
    and a warning when the run's step is above it: the E2 bed at the source's 1e-6 s is softened by 19-33 %
    against 2.5e-7 s (docs/reports/indentation.md)."""
    from demwf.physics.stability import time_step_limit

    lim = time_step_limit(scene)["contacts"]
    out = {"dt_limit_damped": lim, "dt_over_limit": scene.dt / lim}
    if scene.dt > lim:
        out["warning"] = (f"dt = {scene.dt:.3g} s is above the bed's damped time-step limit {lim:.3g} s: the "
                          f"moduli are not converged (E2: 19-33 % low at 1e-6 s); --set dt={0.3 * lim:.2g} or less "
                          "(docs/reports/indentation.md)")
    return out


def _contact_width(result, p, R, w, z0, hy) -> dict:
    sc = result.scene
    plan = stage_plan(sc)
    r = result.particles["radius"]
    rows = []
    samples = result.step
    Fz = result.wall(INDENTER)["force"][:, 2]
    for k in range(result.n_frames):
        fr = result.frame(k)
        if sc.stages[fr["stage"]].name != "load":
            continue
        pos = wall_position(sc, plan, INDENTER, fr["step"])
        a = ind.contact_half_width(fr["position"], r, pos[0], pos[2], R)
        rows.append((z0 - (pos[2] - R), a, float(np.interp(fr["step"], samples, Fz))))
    if not rows:
        return {"contact_half_width": math.nan, "line_contact_modulus": math.nan, "line_hardness": math.nan}
    hh, a, F = (np.array(c) for c in zip(*rows))
    el = (hh > 0) & (hh <= hy) & (a > 0)
    if el.sum() >= 2:
        slope = np.polyfit(a[el] ** 2, F[el] / w, 1)[0]  # P' = (pi E* / 4 R) a^2
        E_line = 4.0 * R * slope / math.pi
    else:
        E_line = math.nan
    last = int(np.argmax(hh))
    return {"contact_half_width": float(a[last]), "line_contact_modulus": float(E_line),
            "line_hardness": float(ind.line_contact(F[last], a[last], w, R)["line_hardness"]),
            "contact_width_frames": int(len(hh)), "contact_width_elastic_frames": int(el.sum()),
            "contact_width_table": np.column_stack([hh, a, F]).tolist()}


def plot(result, summary, p, out_dir):
    R = summary["indenter_radius"]
    h, F, names, _ = load_depth(result, p["contact_threshold"])
    files = []
    fig, ax = plotting.figure(f"indent-bed {p['scene']} {p['preset']} ({result.engine})", "depth [um]", "force [mN]")
    for stage, style in (("load", "C0-"), ("hold", "C1-"), ("unload", "C2-"), ("lift", "C2-")):
        sel = names == stage
        ax.plot(h[sel] * 1e6, F[sel] * 1e3, style, lw=1, label=stage)
    S, hy, Fy = summary["indentation_stiffness"], summary["elastic_limit_depth"], summary["elastic_limit_force"]
    hh = np.linspace(0, hy, 20)
    ax.plot(hh * 1e6, (Fy - S * (hy - hh)) * 1e3, "k--", lw=1, label=f"elastic fit, S = {S:.3g} N/m")
    ax.axvspan(summary["elastic_limit_depth_low"] * 1e6, summary["elastic_limit_depth_high"] * 1e6, color="C3",
               alpha=0.15, label="elastic limit (95 %)")
    ax.axvline(summary["mesarovic_fleck_depth"] * 1e6, color="C4", ls=":", label="a/R = 0.16")
    if summary.get("resolved"):
        hf, m = summary["final_depth"], summary["unloading_exponent"]
        hm = summary["max_depth"]
        Pm = summary["force_at_max_depth"]
        x = np.linspace(hf, hm, 50)
        ax.plot(x * 1e6, Pm * ((x - hf) / (hm - hf)) ** m * 1e3, "C2--", lw=1, label=f"Oliver-Pharr fit, m = {m:.2f}")
    ax.legend(fontsize=7)
    files.append(plotting.save(fig, out_dir / "load_depth.png"))
    table = np.array(summary.get("contact_width_table") or [])
    if len(table):
        fig, ax = plotting.figure("contact half-width", "depth [um]", "a [mm]")
        ax.plot(table[:, 0] * 1e6, table[:, 1] * 1e3, "o", ms=3, label="measured (particles touching)")
        x = np.linspace(0, table[:, 0].max(), 50)
        ax.plot(x * 1e6, np.sqrt(np.clip(2 * R * x - x * x, 0, None)) * 1e3, "k--", lw=1,
                label="sqrt(2 R h - h^2) (area function)")
        ax.legend(fontsize=8)
        files.append(plotting.save(fig, out_dir / "contact_width.png"))
    cs = _cross_section(result, summary, out_dir)
    return files + ([cs] if cs else [])


def contact_load(position, radius, Es: float) -> np.ndarray:
    """Per particle, the sum of the elastic (Hertz) normal contact forces [N] from the overlaps with the other
    particles (no periodic images; damping, tangential forces and cohesion left out)."""
    from demwf.physics.contacts import contacts

    x, r = np.asarray(position, float), np.asarray(radius, float)
    pairs = contacts(x, r)
    out = np.zeros(len(x))
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        d = r[i] + r[j] - np.linalg.norm(x[i] - x[j], axis=1)
        Fn = analytic.hertz_force(d, Es, r[i] * r[j] / (r[i] + r[j]))
        np.add.at(out, i, Fn)
        np.add.at(out, j, Fn)
    return out


def _cross_section(result, summary, out_dir):
    """The specimen under the indenter at the largest depth (and at the elastic limit), x-z, each sphere
    coloured by the sum of its normal contact forces."""
    sc = result.scene
    R = summary["indenter_radius"]
    plan = stage_plan(sc)
    m = sc.materials[0]
    Es = analytic.effective_youngs(m.E, m.poisson, m.E, m.poisson)
    frames = [(k, result.frame_steps[k]) for k in range(result.n_frames)
              if sc.stages[result.frame_stages[k]].name in ("load", "hold")]
    if not frames:
        return None
    deepest = max(frames, key=lambda kv: kv[1])[0]
    fig, axes = plotting.subplots(2, f"under the indenter ({result.engine}): sum of normal contact forces")
    picks = [(deepest, "largest depth")]
    hy = summary.get("elastic_limit_depth")
    table = np.array(summary.get("contact_width_table") or np.zeros((0, 3)))
    if len(table) and hy == hy:
        k_el = int(np.argmin(np.abs(table[:, 0] - hy)))
        loads = [k for k, _ in frames if sc.stages[result.frame_stages[k]].name == "load"]
        if k_el < len(loads):
            picks.insert(0, (loads[k_el], "elastic limit"))
    picks = picks[-2:] if len(picks) > 1 else picks * 2
    for ax, (k, label) in zip(axes, picks):
        fr = result.frame(k)
        pos = wall_position(sc, plan, INDENTER, fr["step"])
        x = fr["position"]
        near = np.abs(x[:, 0] - pos[0]) < 2.5 * R
        load = contact_load(x, result.particles["radius"], Es)
        s = ax.scatter(x[near, 0] * 1e3, x[near, 2] * 1e3, c=load[near] * 1e3, s=4, cmap="inferno",
                       vmax=np.percentile(load[near], 99.5) * 1e3)
        th = np.linspace(0, 2 * math.pi, 400)
        ax.plot((pos[0] + R * np.cos(th)) * 1e3, (pos[2] + R * np.sin(th)) * 1e3, "c-", lw=1)
        ax.set_aspect("equal")
        ax.set_xlim((pos[0] - 2.5 * R) * 1e3, (pos[0] + 2.5 * R) * 1e3)
        ax.set_ylim(0, (pos[2] + 0.2 * R) * 1e3)
        ax.set_title(f"{label}: depth {(summary['first_contact_height'] - (pos[2] - R)) * 1e6:.0f} um", fontsize=8)
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        fig.colorbar(s, ax=ax, label="sum of |F_n| [mN]", shrink=0.8)
    return plotting.save(fig, out_dir / "cross_section.png")


def auto_speed(p, scene):
    """The quasi-static loading speed by the inertial number (demwf.physics.economy.inertial_speed): strain rate v / a over
    the contact half-width at full depth a = sqrt(2 R h), the bed's weight at its floor as the pressure,
    P = phi rho g H (phi, H: the bed's packing fraction and height)."""
    from demwf.physics.economy import INERTIAL, Choice, inertial_speed

    P, m = scene.particles, scene.materials[0]
    bottom, top = float((P.position[:, 2] - P.radius).min()), float((P.position[:, 2] + P.radius).max())
    H = top - bottom
    lo, hi = np.asarray(scene.box.lo), np.asarray(scene.box.hi)
    phi = float(np.sum(4.0 / 3.0 * math.pi * P.radius**3)) / ((hi[0] - lo[0]) * (hi[1] - lo[1]) * H)
    g = float(np.linalg.norm(scene.gravity)) or 9.81
    pressure = phi * m.density * g * H
    a = math.sqrt(2.0 * scene.meta["indenter_radius"] * p["depth"])
    v = inertial_speed(a, 2.0 * float(P.radius.mean()), m.density, pressure)
    return Choice("speed", v, f"inertial number (v/a) d sqrt(rho/P) <= {INERTIAL:g} with a = sqrt(2 R h) = "
                  f"{a:.3g} m and P = phi rho g H = {pressure:.3g} Pa (the bed's weight at its floor); necessary, "
                  "not sufficient: this bed creeps at any speed (docs/reports/indentation.md)")


EXPERIMENT = Experiment(
    name="indent-bed",
    title="E2/E3: cylindrical indentation of a cohesive bed (Oliver-Pharr, Tabor, contact width)",
    order=70,
    shown=(
        ("max_force", "N"),
        ("indentation_stiffness", "N/m"),
        ("initial_stiffness", "N/m"),
        ("elastic_limit_depth", "m"),
        ("elastic_limit_force", "N"),
        ("indentation_modulus", "Pa"),
        ("tabor_yield", "Pa"),
        ("unloading_stiffness", "N/m"),
        ("contact_depth", "m"),
        ("indentation_modulus_unloading", "Pa"),
        ("hardness", "Pa"),
        ("contact_half_width", "m"),
        ("line_contact_modulus", "Pa"),
        ("line_hardness", "Pa"),
        ("max_depth", "m"),
        ("unloading_reason", ""),
        ("n_particles", ""),
        ("packing_fraction", ""),
        ("coordination", ""),
        ("bed_height", "m"),
    ),
    chart=Chart("dt", ("2.5e-7", "5e-7", "1e-6", "2e-6"),
                ("indentation_stiffness", "elastic_limit_depth", "indentation_modulus", "max_force")),
    bench=Bench("indent", {"scene": "E2", "restitution": "0.06"}, "indentation_stiffness"),
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    prepare=prepare,
    knobs=(Knob("dt"), Knob("speed")),
    presets={"source": SOURCE},
    doc=__doc__,
    analysis_params=("contact_threshold",),
    auto_speed=auto_speed,
    size_economy=("small (the default) kept: the 6 mm box keeps the loading stiffness within 2.1 % and the "
                  "Tabor yield of full; its elastic-limit depth is +32 % and the moduli taken there -14 to -26 % "
                  "(quote full for them; docs/reports/sweeps.md)"),
)
