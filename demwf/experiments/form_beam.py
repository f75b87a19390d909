"""Form a cohesive beam of scene E4's material (a specimen for ``bend-3pt``).

Scene E4 (docs/reports/physics.md, demwf/specimens/beams.py): spheres r = 1e-6 m, G = 9e10 Pa,
restitution 0.5, friction and rolling friction 1e-4, sjkr2 cohesion between
particles.  The source inserted spheres into a 50 x 10 x 10 um box under
gravity along -x with gamma = 1e6 J/m^3 until the box was full (627), then
raised gamma to 2e8, 2e9 and 1e10 while insertion went on (729 in all: the
cohesion pulls the spheres together and frees room), then turned gravity to
-z and removed the box.

Simplified from the source, and why: at 9.81 m/s^2 a sphere falls 50 um in
3 ms, 1.4e7 steps of 2.22e-10 s, and a cohesive beam carries loads of mN, so
the forming gravity only has to pack the spheres.  Here all ``n`` spheres
start as a loose random column along x in the 10 x 10 um cross-section
(box walls of the tool material, no cohesion with the walls), fall onto the
x = 0 wall at ``gravity_form`` (default 1e6 m/s^2: the weight of the column
is 2e-4 of the final cohesive contact force, impacts below 10 m/s) with
gamma = 1e6 for ``t_compact``, then gamma steps to 2e8, 2e9 and 1e10 J/m^3,
``t_ramp`` each; then the box walls move away at ``open_speed`` and the
beam relaxes for ``t_release`` at E4's gravity (-9.81 m/s^2 along z).  (The
walls hold the densifying beam in compression, mN on each side; released
at once it springs out at 10 m/s and rings for microseconds: the walls
leave slowly and a viscous drag ``F = -(m/damping_time) v`` (LIGGGHTS' fix
viscous, the same on both engines) quenches the vibration; at 0.05 m/s the
drag is 1e-5 of a cohesive contact force.)  Instead of refilling the
room the cohesion frees, the column holds the final number from the start
(default 730, the source's 729 rounded); the beam it makes is measured, not
assumed (docs/reports/bending.md compares it with the source's).

``radius`` resolves the same box finer or coarser (docs/reports/sweeps.md,
resolution): the default count keeps the volume (730 (1 um / r)^3), and the
forming is the one above made dynamically similar (times, the drag's m/c and
the step in proportion to r, the forming gravity to 1 / r: the weight
against the cohesion, both contact laws' forces scaling as r^2 at a fixed
overlap ratio); an explicit value of any of them is used as given.

Summary: ``n_particles``, ``beam_length`` (x extent), ``beam_width`` and
``beam_height`` (envelope, and the second-moment rectangle:
demwf.analysis.bending.beam_geometry), ``packing_fraction`` (sphere volumes
less the lens overlaps, over length x width x height, envelope), ``coordination`` (contacts per particle),
``mean_overlap`` [m] and the analytic equilibrium overlap at the last gamma,
``kinetic_energy`` [J], ``max_speed`` and ``rms_speed`` [m/s] at the end, ``deformation_rms_speed`` (less
the rigid motion, demwf.specimens.beams.rigid_split), ``rattlers`` (spheres with fewer than 4 contacts),
``held_rms_speed`` (the deformation rms speed of the other spheres) and ``stable``: that speed after the
quench below ``demwf.specimens.beams.STABLE_RMS_SPEED`` (1e-4 m/s; at the source's time step the beam keeps 0.027 m/s
under the drag: demwf/specimens/beams.py), with a ``warning`` when not, and a ``note`` when only rattlers move (spheres
inserted onto the beam at the last gamma keep spinning at up to 1e5 rad/s: the drag acts on translation).
"""

from __future__ import annotations

import math

import numpy as np

from demwf import plotting
from demwf.analysis import bending as bd
from demwf.errors import InputError
from demwf.experiments import Experiment, Param
from demwf.physics import analytic
from demwf.specimens.beams import (
    E4,
    PARTICLE,
    RATTLER_CONTACTS,
    STABLE_RMS_SPEED,
    TOOL,
    beam_scene,
    gamma_matrix,
    rigid_split,
    rms_speed,
    spheres_for,
    step_for,
)
from demwf.specimens.beams import held as beam_held
from demwf.specimens.recipes import loose_column

PARAMS = (
    Param("n", None, "-", "number of spheres (derived: the source's 729, rounded to 730, at radius 1 um, and "
          "730 (1 um / radius)^3 for other radii, the same volume)", kind=int, lo=2, lo_open=False, hi=1e7,
          hi_open=False),
    Param("radius", E4["radius"], "m", "sphere radius (E4's 1 um; smaller spheres resolve the same box finer: "
          "docs/reports/sweeps.md, resolution)", lo=0.0),
    Param("width", E4["box"][1], "m", "box width along y (the source's 10 um)", lo=0.0),
    Param("height", E4["box"][2], "m", "box height along z (the source's 10 um)", lo=0.0),
    Param("fill", 0.4, "-", "solid fraction of the loose column", lo=1e-6, hi=0.45, lo_open=False,
          hi_open=False),
    Param("seed", 1, "-", "random seed of the column", kind=int, lo=0, lo_open=False),
    Param("periodic_width", False, "-", "periodic along y (a strip of the box's width, no side walls) instead of "
          "a free beam (docs/reports/bending.md: a free beam of frictionless spheres rolls off the supports)", kind=bool),
    Param("gravity_form", None, "m/s^2", "gravity along -x while the column packs (derived: 1e6 m/s^2 x 1 um / "
          "radius)", lo=0.0),
    Param("t_compact", None, "s", "packing time at gamma = 1e6 J/m^3 (derived: 2e-5 s x radius / 1 um)", lo=0.0),
    Param("t_ramp", None, "s", "time at each of gamma = 2e8, 2e9, 1e10 J/m^3 (derived: 2e-6 s x radius / 1 um)",
          lo=0.0),
    Param("t_release", None, "s", "the box walls move away and the beam relaxes at E4's gravity (-9.81 m/s^2 "
          "along z; derived: 3e-5 s x radius / 1 um)", lo=0.0),
    Param("open_speed", 0.05, "m/s", "speed at which the box walls move away", lo=0.0),
    Param("damping_time", None, "s", "m/c of the viscous drag while the box opens (0: none; derived: 1e-8 s x "
          "radius / 1 um)", lo=0.0, lo_open=False),
    Param("gamma_final", E4["gamma_ramp"][-1], "J/m^3", "the last gamma of the ramp (E4's 1e10; a smaller one "
          "stops E4's ramp there: the weakly cohesive beam that bend-3pt's bridges = bonds bonds)", lo=0.0),
    Param("restitution", E4["restitution"], "-", "coefficient of restitution", lo=0.0, hi=1.0, hi_open=False),
    Param("dt", None, "s", "time step (derived: 6e-11 s x radius / 1 um, 0.081 T_R; the source's 2.22e-10 s is "
          "unstable for the formed beam: docs/reports/bending.md)", lo=0.0),
    Param("output_every", 2000, "steps", "interval of the output samples", kind=int, lo=1, lo_open=False),
)


#: E4's forming at 1 um (the source's radius); other radii scale them (:func:`resolved`)
AT_1UM = {"gravity_form": 1e6, "t_compact": 2e-5, "t_ramp": 2e-6, "t_release": 3e-5, "damping_time": 1e-8}


def resolved(p) -> dict:
    """``p`` with the derived defaults filled in for the sphere radius ``r``.

    The forming is the one at 1 um scaled to be dynamically similar: Hertz and sjkr2 forces both scale as
    r^2 at a fixed overlap ratio, masses as r^3, so times scale as r at the same speeds, gravity as 1 / r
    (the weight against the cohesion), the drag's m/c as r; the count keeps the volume, the step the
    fraction of the Rayleigh step.  (With gravity not scaled, a 0.5 um column bounces off the end wall when
    gamma reaches 1e10 J/m^3 and once lost a sphere out of the box: measured.)"""
    s = p["radius"] / E4["radius"]
    out = {**p, "n": p["n"] or spheres_for(730, p["radius"]), "dt": p["dt"] or step_for(p["radius"])}
    for k, v in AT_1UM.items():
        if out[k] is None:
            out[k] = v / s if k == "gravity_form" else v * s
    return out


def build_scene(p):
    p = resolved(p)
    r = p["radius"]
    W, H = p["width"], p["height"]
    if W < 2.2 * r or H < 2.2 * r:
        raise InputError(f"width, height = {W:g}, {H:g} m: allowed range [{2.2 * r:g}, inf) m (wider than a sphere)")
    dt = p["dt"]
    steps = lambda t: int(round(t / dt))  # noqa: E731
    if steps(p["t_compact"]) < 1 or steps(p["t_ramp"]) < 1:
        raise InputError("t_compact, t_ramp: allowed range: at least one step each")
    # the loose column grows along z from the wall at z = 0 in its own frame; x and z are swapped below
    length = p["n"] * 4.0 / 3.0 * math.pi * r**3 / (W * H * p["fill"])
    per = bool(p["periodic_width"])
    col = loose_column(p["n"], r, (0.0, 0.0, 0.02 * r), (H, W, 10.0 * length + 20 * r), fill=p["fill"],
                       seed=p["seed"], type=PARTICLE, periodic=(False, per, False))
    pos = col.position[:, [2, 1, 0]]
    from demwf.scene.particles import ParticleTable

    table = ParticleTable(id=col.id, type=col.type, radius=col.radius, position=pos)
    top = float(pos[:, 0].max()) + 2 * r
    walls = box_walls(top, W, H, per)
    g_form = [-p["gravity_form"], 0.0, 0.0]
    ramp = ramp_to(p["gamma_final"])
    stages = ramp_stages("compact", steps(p["t_compact"]), steps(p["t_ramp"]), ramp) + [release_stage(p, walls)]
    m = 3 * r + p["open_speed"] * steps(p["t_release"]) * dt  # room for the walls' way out
    lo, hi = box_bounds(top, W, H, per, m)
    return beam_scene(f"beam-{p['n']}-seed{p['seed']}", table, lo, hi, stages,
                      experiment="form-beam", walls=walls, gravity=g_form, restitution=p["restitution"],
                      every=p["output_every"], gamma=ramp[0], dt=dt, periodic_y=per)


def box_walls(length: float, width: float, height: float, periodic_y: bool, lid: bool = False) -> list[dict]:
    """The forming box's plane walls (tool material) around x in [0, ``length``], y in [0, ``width``], z in
    [0, ``height``] [m]: the end wall at x = 0, the sides (none when periodic along y), bottom and top, and a
    lid at x = ``length`` when ``lid``."""
    plane = lambda name, point, normal: {"name": name, "kind": "plane", "type": TOOL,  # noqa: E731
                                         "point": point, "direction": normal}
    L, W, H = length, width, height
    walls = [plane("end", [0.0, 0.5 * W, 0.5 * H], [1.0, 0.0, 0.0])]
    if lid:
        walls.append(plane("lid", [L, 0.5 * W, 0.5 * H], [-1.0, 0.0, 0.0]))
    if not periodic_y:
        walls += [plane("side_lo", [0.5 * L, 0.0, 0.5 * H], [0.0, 1.0, 0.0]),
                  plane("side_hi", [0.5 * L, W, 0.5 * H], [0.0, -1.0, 0.0])]
    return walls + [plane("bottom", [0.5 * L, 0.5 * W, 0.0], [0.0, 0.0, 1.0]),
                    plane("top", [0.5 * L, 0.5 * W, H], [0.0, 0.0, -1.0])]


def box_bounds(length: float, width: float, height: float, periodic_y: bool, margin: float):
    """The simulation box (lo, hi) [m] around the forming box of :func:`box_walls`, ``margin`` [m] beyond its
    walls (none across the period of a strip)."""
    m = margin
    return (-m, 0.0 if periodic_y else -m, -m), (length + m, width if periodic_y else width + m, height + m)


def ramp_to(gamma_final: float) -> tuple[float, ...]:
    """E4's cohesion ramp [J/m^3] stopped at ``gamma_final``: its values below it, then ``gamma_final`` (E4's
    own at 1e10; the compaction's 1e6 always first)."""
    first = E4["gamma_ramp"][0]
    if gamma_final < first:
        raise InputError(f"gamma_final = {gamma_final:g} J/m^3: allowed range [{first:g}, inf) J/m^3 (the column "
                         "packs at 1e6)")
    return tuple(g for g in E4["gamma_ramp"] if g < gamma_final) + (gamma_final,)


def ramp_stages(first: str, first_steps: int, ramp_steps: int, ramp=E4["gamma_ramp"]) -> list[dict]:
    """A cohesion ramp as stages (default E4's): ``first`` at ``ramp[0]`` (1e6 J/m^3) for ``first_steps``,
    then ``gamma1`` ... at the following values (2e8, 2e9, 1e10 J/m^3) for ``ramp_steps`` each."""
    return [{"name": first, "steps": first_steps, "cohesion_energy_density": gamma_matrix(ramp[0])}] + [
        {"name": f"gamma{k}", "steps": ramp_steps, "cohesion_energy_density": gamma_matrix(g)}
        for k, g in enumerate(ramp[1:], start=1)]


def release_stage(p, walls) -> dict:
    """The stage that opens the box: every wall of ``walls`` moves away at ``open_speed`` for ``t_release``
    under the viscous drag m/``damping_time`` and E4's gravity (-9.81 m/s^2 along z); ``p`` resolved."""
    n = int(round(p["t_release"] / p["dt"]))
    if n < 1:
        raise InputError("t_release: allowed range: at least one step")
    away = {w["name"]: {"kind": "velocity", "velocity": [-p["open_speed"] * c for c in w["direction"]]} for w in walls}
    m_p = 4.0 / 3.0 * math.pi * p["radius"] ** 3 * E4["density"]
    drag = m_p / p["damping_time"] if p["damping_time"] > 0 else 0.0
    return {"name": "release", "steps": n, "gravity": [0.0, 0.0, -9.81], "wall_motions": away,
            "viscous_damping": drag}


def beam_statistics(position, radius, mass, velocity, gamma: float, period_y: float | None = None) -> dict:
    """Size, packing, coordination and motion of a beam lying along x (see the module docstring); a beam
    periodic along y (period ``period_y`` [m]) is as wide as its period."""
    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    length = float((x[:, 0] + r).max() - (x[:, 0] - r).min())
    xm = 0.5 * float((x[:, 0] + r).max() + (x[:, 0] - r).min())
    g = bd.beam_geometry(x, r, xm, length, central=0.8)
    if period_y:
        g["beam_width"] = g["beam_width_second_moment"] = float(period_y)
    i, j = bd.contacts(x, r, period_y=period_y).T  # empty arrays when nothing touches
    D = np.linalg.norm(bd.separation(x[i], x[j], period_y), axis=1)
    d = r[i] + r[j] - D
    # the lens two touching spheres share (radii r_i, r_j, centre distance D > 0)
    lens = math.pi * d**2 * (D * D + 2 * D * (r[i] + r[j]) - 3 * (r[i] - r[j]) ** 2) / (12 * D)
    solid = float((4.0 / 3.0 * math.pi * r**3).sum() - lens.sum())
    v = np.asarray(velocity, float)
    r0 = float(r.mean())
    E = analytic.youngs_from_shear(E4["shear_modulus"], E4["poisson"])
    law = analytic.PairLaw(r0, r0, E, E4["poisson"], E, E4["poisson"], gamma, "sjkr2")
    return {"n_particles": int(len(x)), "beam_length": length, "beam_width": g["beam_width"],
            "beam_height": g["beam_height"], "beam_width_second_moment": g["beam_width_second_moment"],
            "beam_height_second_moment": g["beam_height_second_moment"],
            "packing_fraction": solid / (length * g["beam_width"] * g["beam_height"]),
            "coordination": 2.0 * len(d) / len(x), "mean_overlap": float(d.mean()) if len(d) else 0.0,
            "equilibrium_overlap": float(law.equilibrium_overlap()),
            "kinetic_energy": float(0.5 * (np.asarray(mass) * (v * v).sum(1)).sum()),
            "max_speed": float(np.sqrt((v * v).sum(1)).max()), "rms_speed": rms_speed(v)}


def analyse(result, p):
    f = result.final
    box = result.scene.box
    period = box.hi[1] - box.lo[1] if box.periodic[1] else None
    out = beam_statistics(f["position"], result.particles["radius"], result.particles["mass"], f["velocity"],
                          p["gamma_final"], period)
    x, m, r = f["position"], result.particles["mass"], result.particles["radius"]
    split = rigid_split(x, f["velocity"], m, periodic_y=period is not None)
    out["deformation_rms_speed"] = split["deformation_rms_speed"]
    # rattlers may roll about a neighbour long after the quench; the verdict is on the spheres that carry the beam
    held = beam_held(x, r, period)
    out["rattlers"] = int((~held).sum())
    out["held_rms_speed"] = (rigid_split(x[held], f["velocity"][held], m[held], periodic_y=period is not None)
                             ["deformation_rms_speed"] if held.sum() > 1 else float("nan"))
    out["stable"] = bool(out["held_rms_speed"] < STABLE_RMS_SPEED)
    if not out["stable"]:
        out["warning"] = (f"unstable: the quenched beam still deforms at an rms speed of "
                          f"{out['deformation_rms_speed']:.2g} m/s (stable runs: < {STABLE_RMS_SPEED:g} m/s); reduce "
                          f"dt = {result.scene.dt:g} s (E4's stable default {E4['dt']:g} s at 1 um)")
    elif out["deformation_rms_speed"] >= STABLE_RMS_SPEED:
        out["note"] = (f"{out['rattlers']} rattlers (fewer than {RATTLER_CONTACTS} contacts) still move: rms speed "
                       f"{out['deformation_rms_speed']:.2g} m/s over all spheres, {out['held_rms_speed']:.2g} m/s over "
                       f"the {int(held.sum())} that carry the beam")
    return out


def plot(result, summary, p, out_dir):
    f = result.final
    x = f["position"]
    files = []
    fig, ax = plotting.figure(f"form-beam ({result.engine}): {summary['n_particles']} spheres, "
                              f"{summary['beam_length'] * 1e6:.1f} x {summary['beam_width'] * 1e6:.1f} x "
                              f"{summary['beam_height'] * 1e6:.1f} um", "x [um]", "z [um]")
    for xi, zi, ri in zip(x[:, 0], x[:, 2], result.particles["radius"]):
        ax.add_patch(plotting.circle((xi * 1e6, zi * 1e6), ri * 1e6, alpha=0.35))
    ax.set_xlim(x[:, 0].min() * 1e6 - 2, x[:, 0].max() * 1e6 + 2)
    ax.set_ylim(x[:, 2].min() * 1e6 - 2, x[:, 2].max() * 1e6 + 2)
    ax.set_aspect("equal")
    files.append(plotting.save(fig, out_dir / "beam.png"))
    return files


EXPERIMENT = Experiment(
    name="form-beam",
    title="E4: a cohesive beam formed under gravity with the cohesion ramp (a specimen for bend-3pt)",
    order=80,
    shown=(
        ("equilibrium_overlap", "m"),
        ("beam_width", "m"),
        ("beam_height", "m"),
        ("n_particles", ""),
        ("packing_fraction", ""),
        ("coordination", ""),
        ("kinetic_energy", "J"),
        ("max_speed", "m/s"),
        ("rms_speed", "m/s"),
        ("stable", ""),
    ),
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    doc=__doc__,
)
