"""E1: a bonded simple-cubic lattice under a cylindrical indenter.

Scene E1 (docs/reports/bonds.md): spheres r = 1e-4 m of TiO2 (G = 9e10 Pa, nu = 0.28,
rho = 4240 kg/m^3), restitution 0.01, friction and rolling friction (cdt)
1e-4, gravity -100 m/s^2 along z, in a box of 3.83 x 3.83 x 3.88 mm with a
floor, four side walls and a lid (demwf's: a sphere thrown off the breaking
lattice stays in the box as debris instead of ending the run); bonds between every pair closer than twice the
contact radius 1.3e-4 m (the six neighbours of a simple cubic stack);
S_n = S_t = 1e5 (read as N/mm^3 by default, ``normal_stiffness_per_area``
1e14 N/m^3; 1e5 N/m^3 is the other reading), sigma_max = tau_max = 1e5 Pa,
r_b = 5e-5 m.  A cylinder r = 5e-4 m (axis along y, the tool material =
the particle material), ``gap`` above its first touch, moves down at
0.05 m/s to ``depth`` beyond that touch (the source: from t = 0.1015 s to
0.11 s, 0.425 mm), then up at 0.3 m/s to where it started.

Simplified from the source, and why: the source placed 2457 spheres on a
lattice with 20 % gaps and let gravity sag the layers into a simple cubic
stack for 0.1 s (1.35e7 steps at a stable step) before bonding.  Here the
stack is placed sagged: layers touching (vertical spacing 2 r; the weight of
ten layers overlaps the bottom contacts by 6e-10 m), ``spacing`` (2.3e-4 m,
the middle of the source's 2.2-2.4e-4) between the columns, bonded at once,
then ``t_settle`` (the source's 0.5 ms between bonding and indenting) under
gravity.  ``full`` is the simple cubic stack that fills the source's box:
16 x 16 x 10 = 2560 spheres (the source's 2457 is no box-filling stack);
``small`` is 8 x 8 x 6 in a box scaled to it.

Summary (SI): ``n_particles``, ``n_bonds``, ``bonds_broken`` (and
``bonds_broken_tensile``, ``bonds_broken_shear``), ``max_indenter_force``
[N], ``height_loss`` (relative: 1 - the final mean height of the top-layer
spheres at least R + 2 r away from the indenter's axis over its start),
``max_speed`` [m/s] over the frames, ``stable``: the run finished with
finite numbers and no particle left the box (the engines fail the run
otherwise) and no sphere ever moved faster than ``stable_speed`` (default
10 x the indenter's fastest speed: 3 m/s), ``bond_dt_critical`` (the bonds'
2 / omega_max, demwf.physics.stability) and ``dt_over_critical``.  The
physical outcome, apart from the numerical verdict: ``collapse`` (the
height loss above 5 %), the debris (:func:`debris`: ``n_pieces``,
``n_detached``, ``n_debris``, ``debris_ids``, ``debris_max_height``,
``debris_final_height``) and ``outcome`` (:func:`outcome`), one line saying
both.
"""

from __future__ import annotations

import math

import numpy as np

from demwf import plotting
from demwf.experiments import Bench, Chart, Experiment, Param
from demwf.scene.bonds import BondModel, create, model_of
from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable

PRESETS = {"small": (8, 8, 6), "full": (16, 16, 10)}
INDENTER = "indenter"
E1 = {"radius": 1e-4, "shear_modulus": 9e10, "poisson": 0.28, "density": 4240.0, "gravity": 100.0,
      "contact_radius": 1.3e-4, "box": (3.83e-3, 3.83e-3, 3.88e-3), "indenter_radius": 5e-4, "speed": 0.05,
      "lift_speed": 0.3, "dt_source": 1e-6}

PARAMS = (
    Param("preset", "small", "-", "small (8 x 8 x 6) or full (16 x 16 x 10, the source's box)", kind=str,
          choices=tuple(PRESETS)),
    Param("bond", "parallel", "-", "bond law: harmonic, parallel or objective (demwf.scene.bonds)", kind=str,
          choices=("harmonic", "parallel", "objective")),
    Param("bending", "source", "-", "bending stiffness and stress of the bond (source or potyondy)", kind=str,
          choices=("source", "potyondy")),
    Param("normal_stiffness_per_area", 1e14, "N/m^3", "S_n (the source's 1e5 read as N/mm^3)", lo=0.0),
    Param("shear_stiffness_per_area", 1e14, "N/m^3", "S_t", lo=0.0),
    Param("bond_radius", 5e-5, "m", "r_b", lo=0.0),
    Param("tensile_strength", 1e5, "Pa", "sigma_max", lo=0.0),
    Param("shear_strength", 1e5, "Pa", "tau_max", lo=0.0),
    Param("spacing", 2.3e-4, "m", "centre distance of the columns (the source: 2.2-2.4e-4)", lo=2e-4),
    Param("restitution", 0.01, "-", "coefficient of restitution (LIGGGHTS needs > 0.05)", lo=0.0, hi=1.0,
          hi_open=False),
    Param("dt", None, "s", "time step (default dt_fraction T_R; the source: 1e-6 s = 13.5 T_R)", lo=0.0),
    Param("dt_fraction", 0.3, "-", "time step / Rayleigh step when dt is not given", lo=0.0),
    Param("t_settle", 5e-4, "s", "bonded settling under gravity before the indenter moves", lo=0.0,
          lo_open=False),
    Param("depth", 4.25e-4, "m", "indenter travel beyond the first touch (the source: 0.05 m/s from 0.1015 s to "
          "0.11 s)", lo=0.0),
    Param("gap", 1e-5, "m", "start gap between the indenter and the first sphere it will touch", lo=0.0,
          lo_open=False),
    Param("stable_speed", 3.0, "m/s", "a sphere faster than this marks the run unstable", lo=0.0),
    Param("frames", 40, "-", "particle frames over the run", kind=int, lo=2, lo_open=False),
    Param("sample_travel", 1e-6, "m", "indenter travel between two force samples (the force under a stiff "
          "lattice is a train of impacts: sample finely to compare its peaks)", lo=0.0),
)


def bond_model(p) -> BondModel:
    return model_of(p["bond"], p["normal_stiffness_per_area"], p["shear_stiffness_per_area"], p["bond_radius"],
                    p["bending"], p["tensile_strength"], p["shear_strength"])


def build_scene(p):
    r = E1["radius"]
    nx, ny, nz = PRESETS[p["preset"]]
    a = p["spacing"]
    # columns a apart (the first a/2 from the walls), layers touching (2 r apart, the lowest on the floor)
    i, j, k = (g.ravel() for g in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    pos = np.column_stack([(i + 0.5) * a, (j + 0.5) * a, r + 2.0 * r * k])
    P = ParticleTable(np.arange(1, len(pos) + 1), np.ones(len(pos)), np.full(len(pos), r), pos)
    W, D = nx * a, ny * a
    if p["preset"] == "full":
        W, D = max(W, E1["box"][0]), max(D, E1["box"][1])
    R = E1["indenter_radius"]
    # the indenter's axis ``gap`` above where it would first touch a sphere (columns need not lie under the axis)
    dx = pos[:, 0] - 0.5 * W
    under = np.abs(dx) < R + r
    zc = float(np.max(pos[under, 2] + np.sqrt((R + r) ** 2 - dx[under] ** 2))) + p["gap"]
    H = max(E1["box"][2], zc + R + 4 * r) if p["preset"] == "full" else zc + R + 4 * r
    bonds = create(P, E1["contact_radius"])
    mat = dict(name="TiO2", shear_modulus=E1["shear_modulus"], poisson=E1["poisson"], density=E1["density"])
    e, mu = p["restitution"], 1e-4
    walls = [dict(name="floor", kind="plane", type=1, point=[0, 0, 0], direction=[0, 0, 1]),
             dict(name="left", kind="plane", type=1, point=[0, 0, 0], direction=[1, 0, 0]),
             dict(name="right", kind="plane", type=1, point=[W, 0, 0], direction=[-1, 0, 0]),
             dict(name="front", kind="plane", type=1, point=[0, 0, 0], direction=[0, 1, 0]),
             dict(name="back", kind="plane", type=1, point=[0, D, 0], direction=[0, -1, 0]),
             # a lid at the top of the box: a sphere thrown off the breaking lattice is debris that stays in the
             # box (it bounces off the lid) instead of ending the run as a lost atom
             dict(name="lid", kind="plane", type=1, point=[0, 0, H], direction=[0, 0, -1]),
             dict(name=INDENTER, kind="cylinder", type=1, point=[0.5 * W, 0.5 * D, zc], direction=[0, 1, 0],
                  radius=R, length=D, motion=dict(kind="fixed"))]
    ts = dict(value=p["dt"], allow_above_rayleigh=True) if p["dt"] else dict(rayleigh_fraction=p["dt_fraction"],
                                                                              allow_above_rayleigh=True)
    base = dict(name=f"lattice-bonded-{p['preset']}-{p['bond']}", experiment="lattice-bonded", materials=[mat],
                particles=P, contact=dict(rolling="cdt"),
                interactions=dict(restitution=[[e]], friction=[[mu]], rolling_friction=[[mu]]),
                gravity=(0.0, 0.0, -E1["gravity"]), walls=walls,
                box=dict(lo=[0.0, 0.0, 0.0], hi=[W, D, H]), timestep=ts, stages=[dict(name="probe", steps=1)],
                bond_model=bond_model(p).model_dump(), bonds=bonds)
    sc = Scene.from_dict(base)
    dt = sc.dt
    v, vu = E1["speed"], E1["lift_speed"]
    travel = p["gap"] + p["depth"]
    n_settle = int(round(p["t_settle"] / dt))
    n_load = int(math.ceil(travel / (v * dt)))
    n_lift = int(math.ceil(travel / (vu * dt)))
    total = n_settle + n_load + n_lift
    fr = max(1, total // p["frames"])
    every = max(1, int(round(p["sample_travel"] / (v * dt))))  # a force sample per sample_travel
    stages = []
    if n_settle:
        stages.append(dict(name="settle", steps=n_settle, output_every=max(1, min(every, n_settle)),
                           particles_every=fr))
    stages += [dict(name="load", steps=n_load, output_every=every, particles_every=fr,
                    wall_motions={INDENTER: dict(kind="velocity", velocity=[0.0, 0.0, -v])}),
               dict(name="lift", steps=n_lift, output_every=max(1, every // 6), particles_every=fr,
                    wall_motions={INDENTER: dict(kind="velocity", velocity=[0.0, 0.0, vu])})]
    top_ids = P.id[pos[:, 2] > pos[:, 2].max() - 0.5 * r]
    return sc.replace(stages=stages, output=dict(every=every, particles_every=fr, bond_probes=[]),
                      meta={"indenter_radius": R, "top_layer_min_id": int(top_ids.min()),
                            "top_z": float(pos[:, 2].max()), "x_axis": 0.5 * W, "spacing": a,
                            "dt_source": E1["dt_source"]})


def height_series(result) -> tuple[np.ndarray, np.ndarray]:
    """(time [s], mean height [m] of the top-layer spheres at least R + 2 r from the indenter's axis) per
    frame."""
    sc = result.scene
    R, r = sc.meta["indenter_radius"], float(sc.particles.radius.max())
    P0 = sc.particles
    top = P0.position[:, 2] > sc.meta["top_z"] - 0.5 * r
    far = np.abs(P0.position[:, 0] - sc.meta["x_axis"]) >= R + 2 * r
    ids = P0.id[top & far]
    t, h = [], []
    for k in range(result.n_frames):
        f = result.frame(k)
        sel = np.isin(result.particles["id"], ids)
        t.append(result.frame_steps[k] * sc.dt)
        h.append(float(f["position"][sel, 2].mean()) if sel.any() else math.nan)
    return np.array(t), np.array(h)


def analyse(result, p):
    from demwf.physics.stability import bond_critical_step

    sc = result.scene
    w = result.wall(INDENTER)
    F = w["force"][:, 2]  # the force of the spheres on the indenter: positive when they push it up
    z = w["position"][:, 2]
    names = np.array([s.name for s in sc.stages])[result.stage]
    br = result.broken
    t, h = height_series(result)
    frames = [result.frame(k) for k in range(result.n_frames)]
    speeds = [float(np.linalg.norm(f["velocity"], axis=1).max()) for f in frames]
    out = {"n_particles": int(result.attrs["n_particles"]), "n_bonds": len(sc.bonds),
           "bonds_broken": int(len(br["bond"])), "bonds_broken_tensile": int((br["mode"] == 1).sum()),
           "bonds_broken_shear": int((br["mode"] == 2).sum()),
           "max_indenter_force": float(F.max()), "indenter_depth_at_max_force": float(z[0] - z[int(np.argmax(F))]),
           "height_start": float(h[0]), "height_end": float(h[-1]),
           "height_loss": float(1.0 - h[-1] / h[0]), "max_speed": max(speeds), "dt": sc.dt,
           "dt_over_rayleigh": sc.dt / sc.rayleigh_step}
    out["stable"] = bool(np.isfinite(h).all() and out["max_speed"] < p["stable_speed"])
    out["stable_criterion"] = f"finite, no particle lost, max speed < {p['stable_speed']:g} m/s"
    bc = bond_critical_step(sc)
    out["bond_dt_critical"] = bc["dt_critical"]
    out["dt_over_critical"] = sc.dt / bc["dt_critical"]
    load = names == "load"
    out["max_load_force"] = float(F[load].max()) if load.any() else math.nan
    out.update(debris(result, frames))
    out["collapse"] = bool(out["height_loss"] > COLLAPSE)
    out["outcome"] = outcome(out)
    return out


#: the top layer's height loss away from the indenter above which the lattice counts as collapsed
COLLAPSE = 0.05


def debris(result, frames) -> dict:
    """The spheres thrown off the lattice: cut off from its largest piece (the spheres joined by unbroken
    bonds), and risen above the top layer by more than one diameter in some frame.  ``n_pieces`` (pieces
    of the lattice at the end, single spheres included), ``n_detached`` (spheres outside the largest piece),
    ``n_debris``, ``debris_ids`` (up to 20, the highest first, comma-separated), ``debris_max_height`` [m]
    (the highest any rose; the lid at the box top stops them) and ``debris_final_height`` [m] (where that
    one ended); nan without debris."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    sc = result.scene
    ids = result.particles["id"]
    n = len(ids)
    r = float(sc.particles.radius.max())
    bonds = sc.bonds
    whole = np.ones(len(bonds), bool)
    whole[np.asarray(result.broken["bond"], int)] = False
    row = np.searchsorted(ids, bonds.i[whole]), np.searchsorted(ids, bonds.j[whole])
    pieces, label = connected_components(coo_matrix((np.ones(len(row[0])), row), shape=(n, n)), directed=False)
    detached = label != np.argmax(np.bincount(label))
    zmax = np.max([f["position"][:, 2] for f in frames], axis=0) if frames else np.full(n, -np.inf)
    thrown = detached & (zmax > sc.meta["top_z"] + 2 * r)
    top = np.nonzero(thrown)[0][np.argsort(-zmax[thrown])]
    return {"n_pieces": int(pieces), "n_detached": int(detached.sum()), "n_debris": int(thrown.sum()),
            "debris_ids": ",".join(str(int(ids[k])) for k in top[:20]),
            "debris_max_height": float(zmax[top[0]]) if len(top) else math.nan,
            "debris_final_height": float(result.final["position"][top[0], 2]) if len(top) else math.nan}


def outcome(out: dict) -> str:
    """One line: what happened to the lattice (physics), then whether the run was numerically sound."""
    loss = out["height_loss"]
    if loss > COLLAPSE:
        shape = f"collapse: the top layer away from the indenter sank {100 * loss:.3g} %"
    elif loss < -COLLAPSE:
        shape = f"the top layer away from the indenter rose {-100 * loss:.3g} % (the lattice was lifted)"
    else:
        shape = f"no collapse: the top layer away from the indenter moved {-100 * loss:+.3g} %"
    return (f"{shape}; {out['bonds_broken']} of {out['n_bonds']} bonds broken, {out['n_pieces']} piece(s), "
            f"{out['n_debris']} sphere(s) thrown off; numerically "
            f"{'stable' if out['stable'] else 'UNSTABLE (' + out['stable_criterion'] + ': not met)'}")


def plot(result, summary, p, out_dir):
    sc = result.scene
    t, h = height_series(result)
    fig, ax = plotting.figure(f"lattice-bonded ({p['bond']}, dt = {sc.dt:.3g} s, {result.engine})", "time [ms]",
                              "top-layer height away from the indenter [mm]")
    ax.plot(t * 1e3, h * 1e3, "o-", ms=3)
    paths = [plotting.save(fig, out_dir / "height_time.png")]
    w = result.wall(INDENTER)
    z = w["position"][:, 2]
    fig, ax = plotting.figure(f"lattice-bonded: indenter force ({p['bond']}, {result.engine})",
                              "indenter travel [um]", "force on the indenter [mN]")
    ax.plot((z[0] - z) * 1e6, w["force"][:, 2] * 1e3, lw=1)
    paths.append(plotting.save(fig, out_dir / "force_depth.png"))
    return paths


def caveat(p) -> str | None:
    """Why harmonic bonds cannot give a stable run of this scene (said before it starts)."""
    if p["bond"] != "harmonic":
        return None
    return ("harmonic bonds are central springs: a simple cubic lattice of them has no shear stiffness (a "
            "mechanism), so under the indenter its columns fold and spheres outrun stable_speed; the small preset "
            "ended with stable = false on both engines (2026-12-22: peak indenter force 952 N reference, 2 224 N "
            "LIGGGHTS). Use bond=parallel (the default) or objective for the source's E1")


EXPERIMENT = Experiment(
    name="lattice-bonded",
    title="E1: bonded simple-cubic lattice under a cylindrical indenter",
    order=120,
    # E1 on both engines with the law both have (harmonic, at a restitution LIGGGHTS takes); then the three laws'
    # cost per step on the intact lattice, its spheres spinning at 1e-2 rad/s so the objective law's rotations
    # are not the trivial identity
    bench=Bench("lattice", {"bond": "harmonic", "restitution": "0.1"}, "max_indenter_force",
                variants=("bond", ("harmonic", "parallel", "objective")), spin=1e-2),
    shown=(
        ("max_indenter_force", "N"),
        ("height_loss", "-"),
        ("bonds_broken", ""),
        ("n_particles", ""),
        ("max_speed", "m/s"),
        ("n_debris", ""),
        ("collapse", ""),
        ("stable", ""),
        ("outcome", ""),
    ),
    chart=Chart("dt_fraction", ("0.05", "0.1", "0.2", "0.3", "0.5"),
                ("max_indenter_force", "height_loss", "bonds_broken")),
    params=PARAMS,
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    caveat=caveat,
    doc=__doc__,
)
