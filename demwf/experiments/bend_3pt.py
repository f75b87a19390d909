"""E4 — three-point bending of a cohesive beam: flexural modulus, flexural yield and where failure starts.

Scene E4 (docs/reports/physics.md, demwf/specimens/beams.py): the beam of ``form-beam`` (E4's
material, sjkr2 cohesion 1e10 J/m^3 between particles) lies on two
cylinders (r = 5 um, axes along y, ``span`` apart, the very stiff tool
material, no cohesion with the tools); a third cylinder above mid-span moves
down at ``speed`` (the source's 1 mm/s) by ``gap + depth`` and back up at
``unload_speed`` until it is clear.  Gravity is -9.81 m/s^2 along z.

The beam is a specimen, formed once and reused by every test on it
(``specimen = RUN_DIR`` of form-beam; by default made by form-beam with
``seed`` on ``specimen_engine``).  It is moved so that its centre is at
mid-span, turned about y and lowered until it touches both supports; then
``settle`` lets it come to rest under a viscous drag ``m/damping_time``;
the indenter, started ``gap`` above the highest sphere under it, comes
down by ``gap + preload`` and holds for ``settle`` with the drag still on
(the first touch kicks nothing and the beam rests against all three tools
before anything is measured); the drag is off from the loading on.

Departures from the source, each measured (docs/reports/bending.md):

- the time step is 3e-11 s, not the source's 2.22e-10 s, which is unstable
  for the formed beam on both engines (demwf/specimens/beams.py, demwf/physics/stability.py),
  nor form-beam's 6e-11 s, at which the full beam is stable but gives way
  early and numerically (its chord modulus 42 % low); at 3e-11 s the moduli
  are converged (within 0.5 % of 1.5e-11 s on the full beam, and within
  0.06 % on halving the speed there);
- by default the beam is periodic along y (``periodic_width``, a strip of
  the forming box's width): a free beam of frictionless cohesive spheres on
  cylinders is a mechanism: all tool forces lie in x-z planes, the beam
  sits on one sphere per support, and the indenter's push rolls it about
  its axis (measured: 2e3 rad/s under the settling drag, then off the
  supports; friction 0.5 at the tools does not stop it);
- the tools have friction and rolling friction 0.5 (``tool_friction``,
  ``tool_rolling_friction``; the source's 1e-4 for every pair lets the
  strip slide along x off the supports at 0.2 m/s: the bumpy contacts push
  it sideways, and spheres on the supports roll like bearings);
- the indenter moves at 20 mm/s (``speed``; the source's 1 mm/s costs
  twenty times the steps): with epsd2 the full beams' force curves at 20
  and 5 mm/s lie within 0.15-0.42 % of the peak of each other over 0.3 um
  and their chord moduli within 0.09 % (three beams), and 2.5 mm/s moves
  the chord by 0.2 % (measured,
  docs/reports/bending.md; with cdt the strength depends on the speed);
- the indenter goes down 1.2 um (``depth``), past ISO 178's conventional
  deflection (3.5 % outer-fibre strain, 0.69 um of the span's deflection on
  the full beam), since with epsd2 the beams show no load drop within it:
  the summary's ``flexural_stress_conventional`` is the strength then;
- the rolling resistance is epsd2 (``rolling``, an elastic-plastic spring
  with the same coefficients), not the source's cdt (a constant torque
  against the relative rotation): with cdt the full beam gives way early,
  crushing at the tools, at a load that depends on the step (within 0.15 um
  0.079, 0.114 and 0.157 mN at 3e-11, 1.5e-11 and 7.5e-12 s, seed 2); with
  epsd2 the same beam carries 0.271 mN with no drop within 0.15 um at
  3e-11 and 1.5e-11 s alike (measured: docs/reports/bending.md).

Further simplifications: the depth is set (``depth``) instead of a time at
constant speed; the supports are fixed exact cylinders on both engines
(LIGGGHTS: infinite ``ycylinder`` primitives); the moving indenter is a
faceted mesh on LIGGGHTS (``facet_angle``, docs/reports/tools.md) and the exact
cylinder on the reference engine.  Because the indenter's contact compliance
is in series with the beam, the deflection is measured two ways: the
indenter's travel from first contact (the source's) and the beam's own
mid-span deflection (probes on the lowest spheres at mid-span, less the mean
motion of the lowest spheres over the supports), with a modulus from each.

Presets: ``small`` (the default) is half the source's width, 365 spheres in a
5 x 10 um section; ``full`` the source's 730 spheres in 10 x 10 um.  The
summary says whether the run stayed ``stable`` (no numerical heat) and
whether the beam stayed on its supports (``beam_stayed``), with a
``warning`` otherwise.

Analyses (demwf.analysis.bending): beam width and height from the
particles within a quarter span of mid-span (envelope, and the
second-moment rectangle), the span from the contacts on the supports, the
elastic limit by segmented regression, ``E_flex = l^3/(4 w h^3) dF/dd`` and
the Timoshenko estimate, every load drop and the flexural yield stress
``3 l F_1/(2 w h^2)`` at the first, the contacts that open (time, place,
tensile or compressive side), the residual deflection after unloading.
"""

from __future__ import annotations

import math

import numpy as np

from demwf import engines, plotting
from demwf.analysis import bending as bd
from demwf.analysis.figures import force_deflection
from demwf.errors import InputError
from demwf.experiments import Bench, Chart, Experiment, Knob, Param, Preset
from demwf.experiments.pair_common import BRIDGE_PARAMS
from demwf.physics import pair_targets
from demwf.scene.bonds import BondModel, create
from demwf.scene.model import Material
from demwf.scene.particles import ParticleTable
from demwf.scene.plan import stage_plan, wall_position
from demwf.specimens.beams import (
    E4,
    PARTICLE,
    STABLE_RMS_SPEED,
    TOOL,
    beam_scene,
    held,
    rigid_split,
    spheres_for,
    step_for,
)
from demwf.specimens.sources import check_compatible, open_run

INDENTER = "indenter"
SUPPORTS = ("support_left", "support_right")
PRESETS = {"full": {"n": 730, "width": 10e-6}, "small": {"n": 365, "width": 5e-6}}
PRESETS["source"] = PRESETS["full"]
#: E4 as the source ran it, where the source's setting gives a test (its restitution, frictions between the
#: spheres, radius, span and tools are the defaults)
SOURCE = Preset(
    values={"speed": "1e-3", "unload_speed": "1e-3", "rolling": "cdt"},
    substitutions=(
        "the beam is formed from a loose column packed under gravity along -x through the source's gamma ramp "
        "(1e6, 2e8, 2e9, 1e10 J/m^3), not by insertion continuing while gamma rises",
        "the beam is a strip periodic along y (periodic_width): the source's free beam rolls off the supports "
        "(docs/reports/bending.md, Finding 2)",
        "the tools have friction and rolling friction 0.5 (tool_friction, tool_rolling_friction), not 1e-4: with "
        "1e-4 the strip slides along x and the spheres on the supports roll like bearings",
        "the step is 3e-11 s (dt), not the source's 2.22e-10 s: at that step the formed beam heats to 2.7e-2 m/s "
        "and cannot rest on the supports (docs/reports/bending.md, Finding 1); --set dt=2.22e-10 runs it anyway",
        "the beam settles under a viscous drag (damping_time) and the indenter preloads it by 10 nm before the "
        "loading, so the first touch kicks nothing",
    ))
MID_PROBES, SUPPORT_PROBES = 3, 2
#: the default unloading speed / the loading speed: the unloading took half the steps at 1; at 5 the residual
#: deflection moves by -0.23 % (-0.41 % at 10) and the loading is untouched, bit for bit (small beam, seed 1,
#: 2026-12-23: docs/reports/bending.md)
UNLOAD = 5.0
#: the bending step as a fraction of form-beam's (demwf.specimens.beams.step_for): 3e-11 s at 1 um (docs/reports/bending.md)
STEP = 0.5
#: a beam whose centre moves more than this fraction of the span across the supports has left the test
STAY = 0.03

PARAMS = (
    Param("preset", "small", "-", "small (half the width: 365 spheres in 5 x 10 um), full (the source's 730 in "
          "10 x 10 um) or source (the full beam at the source's settings: 1 mm/s, cdt rolling; see "
          "preset_substitutions)", kind=str, choices=("small", "full", "source")),
    Param("periodic_width", True, "-", "the beam periodic along y (a strip of the box's width) instead of free "
          "sides, when demwf forms it (a free beam of frictionless spheres rolls off the supports: docs/reports/bending.md)",
          kind=bool),
    Param("specimen", None, "-", "a formed beam (RUN_DIR of form-beam); default: made by form-beam", kind=str),
    Param("specimen_engine", "reference", "-", "engine that makes the beam when none is given", kind=str,
          choices=engines.names()),
    Param("seed", 1, "-", "random seed of the beam", kind=int, lo=0, lo_open=False),
    Param("radius", E4["radius"], "m", "sphere radius of the beam demwf forms (E4's 1 um): the preset's section "
          "holds (1 um / radius)^3 times its spheres, a finer or coarser beam of the same size (docs/reports/sweeps.md, "
          "resolution)", lo=0.0),
    Param("span", E4["span"], "m", "distance between the support axes (the source's 34 um)", lo=0.0),
    Param("tool_radius", E4["tool_radius"], "m", "radius of the supports and the indenter", lo=0.0),
    Param("speed", 2e-2, "m/s", "indenter speed down (the source's 1 mm/s; with epsd2 20 mm/s is quasi-static: "
          "chord within 0.09 % of 5 mm/s on three full beams; with cdt the strength depends on it: docs/reports/bending.md)",
          lo=0.0),
    Param("unload_speed", None, "m/s", "indenter speed back up (default: UNLOAD x speed; only residual_deflection "
          "reads the unloading: docs/reports/bending.md)", lo=0.0),
    Param("depth", 1.2e-6, "m", "indenter travel below first contact (the default takes E4's beam past ISO "
          "178's conventional deflection, 3.5 % outer-fibre strain: flexural_stress_conventional)", lo=0.0),
    Param("gap", 5e-9, "m", "start gap between the indenter and the highest sphere under it", lo=0.0),
    Param("settle", 1e-6, "s", "rest on the supports before the indenter moves", lo=0.0, lo_open=False),
    Param("preload", 10e-9, "m", "indenter travel past first contact while the settling drag is still on (the "
          "first touch then kicks nothing: docs/reports/bending.md)", lo=0.0, lo_open=False),
    Param("gravity", 9.81, "m/s^2", "gravity along -z (E4's 9.81)", lo=0.0, lo_open=False),
    Param("damping_time", 1e-8, "s", "m/c of the viscous drag while the beam settles (0: none; off when loading)",
          lo=0.0, lo_open=False),
    Param("facet_angle", 1.0, "deg", "indenter mesh facet angle on LIGGGHTS (docs/reports/tools.md)", lo=0.0, hi=30.0,
          hi_open=False),
    Param("frames", 40, "-", "particle frames during loading (opened contacts)", kind=int, lo=2, lo_open=False),
    Param("sample_travel", 1e-9, "m", "indenter travel between two force samples", lo=0.0),
    Param("tool_friction", 0.5, "-", "friction between the beam and the tools (E4's 1e-4 lets the beam slide off "
          "the supports: docs/reports/bending.md)", lo=0.0, lo_open=False),
    Param("tool_rolling_friction", 0.5, "-", "rolling friction between the beam and the tools (E4's 1e-4 lets the "
          "spheres on the supports roll like bearings)", lo=0.0, lo_open=False),
    Param("rolling", "epsd2", "-", "rolling resistance: epsd2 (an elastic-plastic spring; the beam's strength "
          "converges in the step) or cdt (the source's constant torque; the strength then depends on the step: "
          "docs/reports/bending.md)", kind=str, choices=("cdt", "epsd2")),
    Param("rolling_friction", E4["rolling_friction"], "-", "rolling friction between the beam's spheres (E4's 1e-4; "
          "the coefficient of the rolling model): a level-2 calibration knob", lo=0.0, lo_open=False),
    Param("gamma", E4["gamma_ramp"][-1], "J/m^3", "cohesion energy density between the beam's spheres (E4's final "
          "1e10): the beam is formed through E4's ramp stopped or continued there (form-beam's gamma_final), since a "
          "beam formed at 1e10 and bent at another gamma leaves its equilibrium at once", lo=0.0),
    Param("friction", E4["friction"], "-", "friction between the beam's spheres (E4's 1e-4; the pair calibration's "
          "mu, which sets the shear strength)", lo=0.0, lo_open=False),
    Param("tangential_scale", 1.0, "-", "factor on the Mindlin stiffness between the beam's spheres, the Coulomb "
          "cap unchanged (the pair calibration's s_t; reference engine)", lo=0.0),
    Param("bridges", "cohesion", "-", "what holds the beam: cohesion (E4's sjkr2, the source's model) or bonds "
          "(a Potyondy-Cundall parallel bond between every two spheres of the seated beam at most a bridge length "
          "apart, with the bridge_* properties and geometry; reference engine)", kind=str, choices=("cohesion", "bonds")),
    Param("bond_gamma", 2e8, "J/m^3", "bridges = bonds: the cohesion the beam is formed with (E4's ramp stopped "
          "there) and that acts between unbonded spheres; small, so that the bonds carry the load and a breaking bond "
          "releases no self-stress (a beam formed at 1e10 loses every bond at once: docs/reports/bending.md)", lo=0.0),
    Param("bridge_modulus", 3e9, "Pa", "bridges = bonds: the bridge's Young's modulus E_b (S_n = E_b / l; "
          "PMMA's 3 GPa)", lo=0.0),
    Param("bridge_shear_modulus", 1.1e9, "Pa", "bridges = bonds: the bridge's shear modulus G_b (S_t = G_b / l)",
          lo=0.0),
    Param("bridge_strength", 70e6, "Pa", "bridges = bonds: the bridge's tensile strength sigma_max (PMMA's 70 MPa)",
          lo=0.0),
    Param("bridge_shear_strength", 55e6, "Pa", "bridges = bonds: the bridge's shear strength tau_max", lo=0.0),
    Param("rotation", "free", "-", "the beam's spheres turn (free) or only translate (locked: no rotation is "
          "integrated, the source's limited rotation at its limit; both engines)", kind=str,
          choices=("free", "locked")),
    Param("restitution", E4["restitution"], "-", "coefficient of restitution", lo=0.0, hi=1.0, hi_open=False),
    Param("dt", None, "s", "time step (derived: 3e-11 s x the sphere radius / 1 um, 0.041 T_R, where the full "
          "beam's moduli converge: docs/reports/bending.md; the beam is formed at form-beam's own step, 6e-11 s x r / 1 um)",
          lo=0.0),
    Param("beam_poisson", 0.25, "-", "the beam's Poisson ratio in the Timoshenko correction", lo=-1.0, hi=0.5),
    Param("contact_threshold", 0.01, "-", "first contact: force above this fraction of the peak", lo=0.0, hi=1.0),
) + BRIDGE_PARAMS  # l and A of the bridges = bonds bonds (demwf.physics.pair_targets.geometry)


def prepare(p, run):
    """Make (or reuse) the beam with form-beam on ``specimen_engine``."""
    if p["specimen"]:
        return p
    pre = PRESETS[p["preset"]]
    form = {"n": spheres_for(pre["n"], p["radius"]), "width": pre["width"], "radius": p["radius"],
            "seed": p["seed"], "periodic_width": p["periodic_width"], "restitution": p["restitution"],
            "gamma_final": formed_gamma(p)}
    beam = run("form-beam", form, p["specimen_engine"])  # formed at form-beam's own step
    p["specimen"] = str(beam.path)
    return p


def _lift(x, r, support):
    """The vertical shift [m] that brings the beam's nearest sphere into touch with one support."""
    sx, sz, R = support
    u = x[:, 0] - sx
    near = np.abs(u) < R + r
    if not near.any():
        raise InputError("specimen: no sphere of the beam lies over a support; the beam is shorter than the span")
    return float(np.max(sz + np.sqrt((R + r[near]) ** 2 - u[near] ** 2) - x[near, 2]))


def _seat(x, r, supports):
    """The beam turned about y (through x = z = 0) and lowered until it touches both supports."""
    (xl, _, _), (xr, _, _) = supports
    for _ in range(100):
        dl, dr = _lift(x, r, supports[0]), _lift(x, r, supports[1])
        if abs(dr - dl) < 1e-16:
            break
        th = math.atan2(dr - dl, xr - xl)  # raise the side that needs more lift
        c, s = math.cos(th), math.sin(th)
        x = np.column_stack([c * x[:, 0] - s * x[:, 2], x[:, 1], s * x[:, 0] + c * x[:, 2]])
    x[:, 2] += max(_lift(x, r, supports[0]), _lift(x, r, supports[1]))
    return x


def settle_on(p, dt: float) -> bool:
    """Whether the beam settles (and the indenter approaches) under the viscous drag at the step ``dt`` [s]."""
    return int(round(p["settle"] / dt)) > 0 and p["damping_time"] > 0


def build_scene(p):
    if not p["specimen"]:
        raise InputError("specimen: a formed beam is needed (run through demwf, which makes one, or --set "
                         "specimen=runs/form-beam/<hash>)")
    spec = open_run(p["specimen"], kinds=("form-beam",))
    src = spec.scene
    check_compatible(src, [Material(name="TiO2", shear_modulus=E4["shear_modulus"], poisson=E4["poisson"],
                                    density=E4["density"])], where=f"specimen = {p['specimen']!r}")
    formed, want = _specimen_gamma(src), formed_gamma(p)
    if not math.isclose(formed, want, rel_tol=1e-9):
        what = ("bridges = bonds needs a beam formed at bond_gamma" if p["bridges"] == "bonds" else
                "the beam bends at gamma")
        raise InputError(f"specimen: formed at gamma = {formed:g} J/m^3; {what} = {want:g} J/m^3 (leave specimen "
                         "out, and demwf forms one there, or form-beam --set gamma_final=...): its contacts would "
                         "leave their equilibrium at once (docs/reports/bending.md)")
    table = spec.final_table()
    x = table.position.copy()
    r = table.radius
    R, l = p["tool_radius"], p["span"]
    length = float((x[:, 0] + r).max() - (x[:, 0] - r).min())
    if l + 2 * float(r.max()) >= length:
        raise InputError(f"span = {l:g} m: the beam is {length:.3g} m long; allowed range (0, "
                         f"{length - 2 * float(r.max()):.3g}) m (the beam must overhang both supports)")
    x[:, 0] -= 0.5 * float((x[:, 0] + r).max() + (x[:, 0] - r).min())  # mid-span at x = 0
    per = bool(src.box.periodic[1])
    if per:  # a strip periodic along y: the tools span the period exactly
        ylo, yhi = src.box.lo[1], src.box.hi[1]
        x[:, 1] = ylo + np.mod(x[:, 1] - ylo, yhi - ylo)
        yc = 0.5 * (ylo + yhi)
    else:
        yc = 0.5 * float((x[:, 1] + r).max() + (x[:, 1] - r).min())
    supports = [(-0.5 * l, -R, R), (0.5 * l, -R, R)]
    x = _seat(x, r, supports)
    height = float((x[:, 2] + r).max() - (x[:, 2] - r).min())
    if p["depth"] >= 0.5 * height:
        raise InputError(f"depth = {p['depth']:g} m: the beam is {height:.3g} m high; allowed range "
                         f"(0, {0.5 * height:.3g}) m")
    u = np.abs(x[:, 0])
    under = u < R + r
    axis = float(np.max(x[under, 2] + np.sqrt((R + r[under]) ** 2 - u[under] ** 2)))  # indenter axis touching
    zc = axis + p["gap"]
    top = axis - R
    width = float((x[:, 1] + r).max() - (x[:, 1] - r).min())
    cyl_len = yhi - ylo if per else width + 4 * float(r.max())
    dt = p["dt"] or STEP * step_for(float(r.min()))  # the specimen's spheres set the derived step
    v = p["speed"]
    vu = p["unload_speed"] or UNLOAD * v
    approach = int(math.ceil((p["gap"] + p["preload"]) / (v * dt))) if settle_on(p, dt) else 0
    travel = p["gap"] + p["depth"]
    load = max(1, int(math.ceil(travel / (v * dt))) - approach)
    unload = int(math.ceil((travel + p["gap"]) / (vu * dt)))
    every = max(1, int(round(p["sample_travel"] / (v * dt))))
    every_u = max(1, int(round(p["sample_travel"] / (vu * dt))))
    settle = int(round(p["settle"] / dt))
    stages = []
    if settle:
        m_p = 4.0 / 3.0 * math.pi * float(r.mean()) ** 3 * E4["density"]
        stages.append({"name": "settle", "steps": settle, "output_every": max(1, settle // 20),
                       "particles_every": "end", "wall_motions": {INDENTER: {"kind": "fixed"}},
                       "viscous_damping": m_p / p["damping_time"] if p["damping_time"] > 0 else 0.0})
    if approach:  # the first touch and a preload under the drag, then a hold until the beam rests on the tools
        stages.append({"name": "approach", "steps": approach, "output_every": every, "particles_every": "end",
                       "wall_motions": {INDENTER: {"kind": "velocity", "velocity": [0.0, 0.0, -v]}}})
        stages.append({"name": "hold", "steps": settle, "output_every": max(1, settle // 20), "particles_every": "end",
                       "wall_motions": {INDENTER: {"kind": "fixed"}}})
    stages += [{"name": "load", "steps": load, "output_every": every, "particles_every": max(1, load // p["frames"]),
                "viscous_damping": 0.0,
                "wall_motions": {INDENTER: {"kind": "velocity", "velocity": [0.0, 0.0, -v]}}},
               {"name": "unload", "steps": unload, "output_every": every_u,
                "particles_every": max(1, unload // max(2, p["frames"] // 4)),
                "wall_motions": {INDENTER: {"kind": "velocity", "velocity": [0.0, 0.0, vu]}}}]
    walls = [{"name": name, "kind": "cylinder", "type": TOOL, "point": [sx, yc, sz], "direction": [0.0, 1.0, 0.0],
              "radius": R, "length": cyl_len} for name, (sx, sz, _) in zip(SUPPORTS, supports)]
    walls.append({"name": INDENTER, "kind": "cylinder", "type": TOOL, "point": [0.0, yc, zc],
                  "direction": [0.0, 1.0, 0.0], "radius": R, "length": cyl_len, "facet_angle": p["facet_angle"],
                  "motion": {"kind": "fixed" if settle else "velocity", "velocity": [0.0, 0.0, 0.0 if settle else -v]}})
    ids = table.id
    bottom = x[:, 2] - r
    mid = np.nonzero(u < 1.5 * float(r.max()))[0]
    probes = [{"name": f"mid{k}", "particle": int(ids[i])} for k, i in enumerate(mid[np.argsort(bottom[mid])][:MID_PROBES])]
    for side, (sx, _, _) in zip(("left", "right"), supports):
        near = np.nonzero(np.abs(x[:, 0] - sx) < 1.5 * float(r.max()))[0]
        probes += [{"name": f"{side}{k}", "particle": int(ids[i])}
                   for k, i in enumerate(near[np.argsort(bottom[near])][:SUPPORT_PROBES])]
    locked = p["rotation"] == "locked"  # (the table starts at rest: no spin is carried into the lock)
    moved = ParticleTable(id=ids, type=np.full(len(ids), PARTICLE), radius=r, position=x,
                          group=["beam"] * len(ids) if locked else None)
    m = 4 * float(r.max())
    lo = (float(x[:, 0].min()) - m - R, float(x[:, 1].min()) - m - cyl_len, -2 * R - m)
    hi = (float(x[:, 0].max()) + m + R, float(x[:, 1].max()) + m + cyl_len, zc + R + m + vu * unload * dt)
    if per:
        lo, hi = (lo[0], ylo, lo[2]), (hi[0], yhi, hi[2])
    sc = beam_scene(f"bend-3pt-{len(ids)}", moved, lo, hi, stages, experiment="bend-3pt", walls=walls,
                    gravity=(0.0, 0.0, -p["gravity"]),
                    restitution=p["restitution"], every=every, particles_every="none", probes=probes, dt=dt,
                    meta={"span": l, "tool_radius": R, "beam_top": top, "mid_x": 0.0,
                          "period_y": (yhi - ylo) if per else None},
                    tool_friction=p["tool_friction"], tool_rolling_friction=p["tool_rolling_friction"],
                    periodic_y=per, rolling=p["rolling"], rolling_friction=p["rolling_friction"],
                    gamma=p["bond_gamma"] if p["bridges"] == "bonds" else p["gamma"],
                    friction=p["friction"], tangential_scale=p["tangential_scale"])
    if p["bridges"] == "bonds":
        sc = _bonded(sc, p)
    return sc.replace(motions={"beam": {"kind": "free", "spin": False}}) if locked else sc


def formed_gamma(p) -> float:
    """The cohesion [J/m^3] the beam must be formed with: the one it bends at (``gamma``, or ``bond_gamma`` beside
    bonds), so that its contacts start in their equilibrium."""
    return p["bond_gamma"] if p["bridges"] == "bonds" else p["gamma"]


def _specimen_gamma(src) -> float:
    """The cohesion [J/m^3] between the beam's spheres at the end of forming (its last stage that sets one)."""
    for st in reversed(src.stages):
        g = st.cohesion_energy_density
        if g is not None:
            return float(g if isinstance(g, (int, float)) else g[0][0])
    return float(src.interactions.cohesion_energy_density[0][0])


def bridge_bond(p) -> BondModel:
    """The parallel bond of ``bridges = bonds``: a bridge of length l and cross-section A (pair_targets.geometry:
    given, from the composition, or the source's r/10 and pi (r/2)^2) with the bridge's moduli and strengths.

    Its axial stiffness ``S_n A = E_b A / l`` is the bridge's, so ``bridge_modulus`` is the pair-tensile
    bridge modulus of the bond by construction; ``S_t = G_b / l`` likewise.  Bending and twisting follow from
    the section as Potyondy & Cundall (2004) wrote them (``bending = "potyondy"``: I = pi r_b^4 / 4).  The
    bond replaces the contact while it holds (``contact = "exclude"``); a broken bond leaves the cohesive
    contact of ``bond_gamma``, at which the beam was formed."""
    length, A = pair_targets.geometry(p)
    return BondModel(law="parallel", normal_stiffness_per_area=p["bridge_modulus"] / length,
                     shear_stiffness_per_area=p["bridge_shear_modulus"] / length, radius=math.sqrt(A / math.pi),
                     bending="potyondy", tensile_strength=p["bridge_strength"],
                     shear_strength=p["bridge_shear_strength"], contact="exclude")


def _debris_walls(sc) -> list[dict]:
    """Planes of the tools' material one sphere radius inside the box's non-periodic x and z sides: a breaking
    bond releases its elastic energy into its spheres (m/s for PMMA bridges), and the fragments it throws
    bounce off these instead of ending the run as lost atoms."""
    lo, hi = sc.box.lo, sc.box.hi
    r = float(sc.particles.radius.max())
    mid = [0.5 * (a + b) for a, b in zip(lo, hi)]
    plane = lambda name, axis, at, sign: {  # noqa: E731
        "name": name, "kind": "plane", "type": TOOL, "direction": [float(sign * (k == axis)) for k in range(3)],
        "point": [at if k == axis else mid[k] for k in range(3)]}
    return [plane("debris_left", 0, lo[0] + r, 1), plane("debris_right", 0, hi[0] - r, -1),
            plane("debris_floor", 2, lo[2] + r, 1), plane("debris_lid", 2, hi[2] - r, -1)]


def _bonded(sc, p):
    """``sc`` with a bridge bond between every two spheres of the seated beam whose surfaces are at most a bridge
    length l apart (the composition's l is the mean surface gap; at 2e8 J/m^3 the beam's spheres touch 4.3
    neighbours each, and 7.0 lie within r/10), refused in one line where the step is above the bonds' critical
    step."""
    from demwf.physics.stability import bond_critical_step

    length, _ = pair_targets.geometry(p)
    bonds = create(sc.particles, sc.particles.radius + 0.5 * length, sc.box)
    bonded = sc.replace(bond_model=bridge_bond(p).model_dump(), bonds=bonds,
                        walls=sc.header()["walls"] + _debris_walls(sc))
    crit = bond_critical_step(bonded)["dt_critical"]
    if not sc.dt < crit:
        raise InputError(f"dt = {sc.dt:g} s: the bridge bonds' critical step is {crit:.3g} s; allowed range (0, "
                         f"{crit:.3g}) s (stiffer bridges need a smaller step)")
    return bonded


def curves(result, threshold: float):
    """Indenter travel from first contact [m], beam mid-span deflection [m], force [N], stage names per sample,
    and the sink [m] of the beam's lowest spheres into the left and right supports from first contact (2, n)."""
    sc = result.scene
    R = sc.meta["tool_radius"]
    w = result.wall(INDENTER)
    F = w["force"][:, 2]
    zb = w["position"][:, 2] - R
    names = np.array([s.name for s in sc.stages])[result.stage]
    loading = names == "load"
    peak = F.max()
    first = np.nonzero(loading & (F > threshold * peak))[0]
    if not len(first):
        raise ValueError("the indenter never touched the beam")
    d = zb[first[0]] - zb
    dz = {k: result.probe(k)["position"][:, 2] for k in result.probe_names}
    mid = np.mean([dz[k] for k in dz if k.startswith("mid")], axis=0)
    sides = np.array([np.mean([dz[k] for k in dz if k.startswith(side)], axis=0) for side in ("left", "right")])
    sup = sides.mean(axis=0)
    beam = (sup - mid) - (sup - mid)[first[0]]
    return d, beam, F, names, sides[:, first[0]:first[0] + 1] - sides


def analyse(result, p):
    sc = result.scene
    l = sc.meta["span"]
    d, beam, F, names, sink = curves(result, p["contact_threshold"])
    load = (names == "load") & (d >= 0)
    cut = bd.rupture(F, load)
    if cut is not None:  # the test ends at rupture (ISO 178): the fits do not span the pieces that follow
        load &= np.arange(len(F)) <= cut
    un = names == "unload"
    # geometry from the beam as placed on the supports (the same on every engine), span from the peak frame
    r = result.particles["radius"]
    steps = result.frame_steps
    geo = bd.beam_geometry(sc.particles.position, sc.particles.radius, 0.0, l)
    period = sc.meta.get("period_y")
    if period:  # a strip periodic along y is as wide as its period
        geo["beam_width"] = geo["beam_width_second_moment"] = float(period)
    w, h = geo["beam_width"], geo["beam_height"]
    sup = [(wl.point[0], wl.point[2], wl.radius) for wl in sc.walls if wl.name in SUPPORTS]
    big = int(np.argmax(np.where(load, F, -np.inf)))
    fr_peak = result.frame(int(np.argmin(np.abs(steps - result.step[big]))))
    out = {"span": l, "span_measured": bd.support_span(fr_peak["position"], r, sup, margin=1e-12),
           "n_particles": int(result.attrs["n_particles"]), **geo}
    # the beam's own mid-span deflection: the primary record (the indenter's travel adds the local flow of the
    # spheres under it, the toe; its modulus is reported beside as the source's)
    out.update(bd.curve(beam, F, l, w, h, load, un, poisson=p["beam_poisson"]))
    out.update(ruptured=cut is not None, rupture_deflection=float(beam[cut]) if cut is not None else math.nan)
    if cut is not None:  # the record ends at the rupture, right after its peak: the strength is the test's
        out["strength_in_test"] = True
    ind = bd.curve(d, F, l, w, h, load, un, poisson=p["beam_poisson"])
    out.update(flexural_stiffness_indenter=ind["flexural_stiffness"], flexural_modulus_indenter=ind["flexural_modulus"],
               flexural_modulus_chord_indenter=ind["flexural_modulus_chord"],
               toe_deflection_indenter=ind["toe_deflection"], first_drop_deflection_indenter=ind["first_drop_deflection"])
    out["flexural_modulus_second_moment"] = bd.flexural_modulus(
        out["flexural_stiffness"], l, geo["beam_width_second_moment"], geo["beam_height_second_moment"])
    out.update(_opened(result, geo))
    out.update(_mechanisms(result, d, beam, sink, F, load, l, out))
    out.update(_stability(result, p))
    if sc.bonds is not None:
        out.update(_bond_counts(result, p))
    return out


def _bond_counts(result, p) -> dict:
    """``bridges = bonds``: the bonds made and broken (by mode) and the bridge geometry they were made with."""
    br = result.broken
    length, A = pair_targets.geometry(p)
    return {"n_bonds": len(result.scene.bonds), "bonds_broken": int(len(br["bond"])),
            "bonds_broken_tensile": int((br["mode"] == 1).sum()), "bonds_broken_shear": int((br["mode"] == 2).sum()),
            "l_bridge": length, "A_bridge": A}


def _stability(result, p) -> dict:
    """Whether the run stayed stable and the beam on its supports, from the particle frames split into the
    beam's rigid motion and its deformation (demwf.specimens.beams.rigid_split).

    ``stable``: the deformation's rms speed at the end of the quenched settling is below ``STABLE_RMS_SPEED``
    over the spheres that carry the beam (``rattlers``, those with fewer than 4 contacts in the first frame,
    are left out: demwf.specimens.beams.held); a stable step leaves 5e-10 m/s there, an unstable one heats the beam to
    0.01-0.03 m/s that the drag cannot remove (demwf/specimens/beams.py).  While loading, the medians (and maxima) of the deformation and rigid rms
    speeds over the frames up to the peak force are reported, not judged: a beam bent at the indenter's speed
    deforms at about that speed, and slip events are brief and local.  ``beam_stayed`` is false when the
    beam's centre of mass moved more than ``STAY`` of the span (1 um at E4's 34 um, about a sphere radius
    there; a length of the test, not of the spheres, so that a finer beam is judged alike) across the
    supports (x, and y for a free beam) by the peak force: a beam that rolls or slides off is no three-point bending test.  (A creeping beam moves
    its body over the spheres that touch the tools: its rigid-body speed alone says little.)"""
    names = [s.name for s in result.scene.stages]
    st = result.frame_stages
    m = result.particles["mass"]

    per = bool(result.scene.meta.get("period_y"))

    # the verdict is on the spheres that carry the beam, not on rattlers that may still spin (demwf.specimens.beams.held)
    f0 = result.frame(0)
    keep = held(f0["position"], result.particles["radius"], result.scene.meta.get("period_y"))

    def split(k):
        f = result.frame(k)
        return rigid_split(f["position"][keep], f["velocity"][keep], m[keep], periodic_y=per)

    settle = [k for k in range(len(st)) if names[st[k]] == "settle"]
    F = result.wall(INDENTER)["force"][:, 2]
    on = np.array([s.name for s in result.scene.stages])[result.stage] == "load"
    t_peak = result.time[int(np.argmax(np.where(on, F, -np.inf)))] if on.any() else np.inf
    ks = [k for k in range(len(st)) if names[st[k]] == "load" and result.frame(k)["time"] <= t_peak]
    load = [split(k) for k in ks]
    if ks:  # how far the beam's centre moved across the supports (x) and along them (y) by the peak
        c0, c1 = (np.average(result.frame(k)["position"], axis=0, weights=m) for k in (ks[0], ks[-1]))
        shift = float(np.hypot(c1[0] - c0[0], 0.0 if per else c1[1] - c0[1]))
    else:
        shift = float("nan")
    limit = STAY * result.scene.meta["span"]
    v_settle = split(settle[-1])["deformation_rms_speed"] if settle else float("nan")
    dv = np.array([s["deformation_rms_speed"] for s in load])
    rv = np.array([s["rigid_rms_speed"] for s in load])
    med = lambda a: float(np.median(a)) if len(a) else float("nan")  # noqa: E731
    v_load, v_rigid = med(dv), med(rv)
    ok = not (v_settle >= STABLE_RMS_SPEED)
    out = {"rattlers": int((~keep).sum()), "settle_rms_speed": v_settle, "load_rms_speed": v_load,
           "load_max_rms_speed": float(dv.max()) if len(dv) else float("nan"), "load_rigid_speed": v_rigid,
           "load_max_rigid_speed": float(rv.max()) if len(rv) else float("nan"),
           "beam_shift": shift, "stable": bool(ok), "beam_stayed": not (shift >= limit)}
    warn = []
    if not ok:
        warn.append(f"unstable: the beam still deforms at an rms speed of {v_settle:.2g} m/s after settling under "
                    f"the drag (stable: < {STABLE_RMS_SPEED:g} m/s); reduce dt = {result.scene.dt:g} s (E4's stable "
                    f"default {E4['dt']:g} s at 1 um)")
    if not out["beam_stayed"]:
        warn.append(f"the beam's centre moved {shift:.2g} m across its supports by the peak force (more than "
                    f"{STAY:.0%} of the span, {limit:.2g} m): it rolled or slid off the test")
    if warn:
        out["warning"] = "; ".join(warn)
    return out


#: the span's deflection at the end of loading below this fraction of its largest: the bending limit was reached
BENDING_LIMIT = 0.98


def _mechanisms(result, d, beam, sink, F, load, span, found) -> dict:
    """The load drops of the indenter's record with the part of its travel each took up
    (demwf.analysis.bending.drop_mechanisms); when neither contacts opened nor spheres rearranged in the span
    (``found``), failure starts where the first drop crushes the beam locally: on the compressive side, under
    the indenter (x = 0) or over the support that sank more.

    Also the shares of the travel at the peak force and the bending limit: the span's largest deflection
    while loading (from the first contact: no fitted zero), the force, the outer-fibre stress and
    the indenter's travel there; ``bending_limit_reached`` when the span has sprung back by more than 2 % of
    it by the end of loading (the travel then goes into local crushing: docs/reports/bending.md).

    Where failure starts (``failure_time``: opened contacts, rearrangements or local crushing), the records at
    that time: ``failure_travel`` and ``failure_deflection`` (the span's) [m] from the first contact and the
    outer-fibre stress ``failure_stress`` [Pa]; NaN when nothing fails."""
    t = result.time[load]
    drops = bd.drop_mechanisms(d[load], beam[load], sink.mean(axis=0)[load], F[load])
    for x in drops:
        x["time"] = float(t[x["index"]])
    out = {"drop_mechanisms": [{k: v for k, v in x.items() if not k.startswith("index")} for x in drops],
           "first_drop_mechanism": drops[0]["mechanism"] if drops else "none"}
    # where the travel has gone at the peak force: the span's share is what a modulus from the travel sees
    k = int(np.argmax(np.where(load, F, -np.inf)))
    for name, part in bd.travel_parts(d[k], beam[k], sink[:, k].mean()).items():
        out[f"travel_share_{name}"] = float(part / d[k]) if d[k] > 0 else math.nan
    # the bending limit: the span's largest deflection while loading, reached when it springs back after it
    bl = beam[load]
    j = int(np.argmax(bl))
    f = float(F[load][j])
    w, h = found["beam_width"], found["beam_height"]
    out.update(bending_limit_reached=bool(bl[-1] <= BENDING_LIMIT * bl[j]),
               bending_limit_deflection=float(bl[j]), bending_limit_force=f,
               bending_limit_stress=float(bd.flexural_stress(f, span, w, h)),
               bending_limit_travel=float(d[load][j]))
    if drops and found["failure_detector"] == "none" and drops[0]["mechanism"] in ("supports", "indenter"):
        first = drops[0]
        if first["mechanism"] == "indenter":
            x_fail = 0.0
        else:
            grew = sink[:, load][:, first["index_after"]] - sink[:, load][:, first["index"]]
            x_fail = (-0.5 if grew[0] >= grew[1] else 0.5) * span
        out.update(failure_side="compressive", failure_detector="local crushing", failure_time=first["time"],
                   failure_x=x_fail)
    # where failure starts, on the records: the indenter's travel, the span's deflection and the stress there
    ft = out.get("failure_time", found.get("failure_time", math.nan))
    out.update(failure_travel=math.nan, failure_deflection=math.nan, failure_stress=math.nan)
    if math.isfinite(ft):
        k = int(np.argmin(np.abs(result.time - ft)))
        out.update(failure_travel=float(d[k]), failure_deflection=float(beam[k]),
                   failure_stress=float(bd.flexural_stress(F[k], span, w, h)))
    return out


def _opened(result, geo) -> dict:
    sc = result.scene
    names = [s.name for s in sc.stages]
    ks = [k for k, st in enumerate(result.frame_stages) if names[st] in ("load", "unload")]
    if not ks:
        return {"failure_side": "none", "opened_contacts": 0, "failure_detector": "none"}
    r = result.particles["radius"]
    ref = result.frame(ks[0])["position"]
    z_mid = 0.5 * (geo["beam_bottom"] + geo["beam_top"])
    later = [(result.frame(k)["time"], result.frame(k)["position"]) for k in ks[1:]]
    op = bd.opened_contacts(ref, later, r, z_mid, sc.meta.get("period_y"))
    re = bd.rearrangements(ref, later, r, z_mid, period_y=sc.meta.get("period_y"),
                           among=held(ref, r, sc.meta.get("period_y")))
    fs = bd.failure_start(op, 0.0)
    fr = bd.failure_start(re, 0.0)
    # failure starts where contacts open or, when none does (cohesive spheres slide in contact), where the
    # spheres first rearrange
    detector = "opened contacts" if len(op["time"]) else "non-affine rearrangement" if len(re["time"]) else "none"
    out = fs if len(op["time"]) else fr
    return {**out, "failure_detector": detector, "opened_contacts": int(len(op["time"])),
            "reference_contacts": op["reference_contacts"], "opened_tensile": int(np.sum(op["side"] == "tensile")),
            "opened_table": np.column_stack([op["time"], op["position"][:, 0], op["position"][:, 2]]).tolist(),
            "rearranged_particles": int(len(re["time"])), "rearrangement_side": fr["failure_side"],
            "rearrangement_time": fr["failure_time"], "rearrangement_x": fr["failure_x"],
            "nonaffine_largest": float(np.nanmax(re["largest"])) if len(re["largest"]) else math.nan}


def plot(result, summary, p, out_dir):
    d, beam, F, names, sink = curves(result, p["contact_threshold"])
    files = []
    fig, ax = plotting.figure(f"bend-3pt {p['preset']} ({result.engine})", "mid-span deflection [um]", "force [mN]")
    force_deflection(ax, beam - summary["toe_deflection"], F, summary)
    ax.plot(d * 1e6, F * 1e3, "-", color="C7", lw=0.8, alpha=0.7,
            label=f"vs the indenter's travel: E = {summary['flexural_modulus_indenter'] / 1e9:.3g} GPa")
    ax.legend(fontsize=7)
    files.append(plotting.save(fig, out_dir / "force_deflection.png"))
    files.append(_side_view(result, summary, p["contact_threshold"], out_dir))
    files.append(_travel_split(result, summary, p["preset"], d, beam, sink, names, out_dir))
    return files


def _travel_split(result, summary, preset, d, beam, sink, names, out_dir):
    """Where the indenter's travel goes while loading: the span's deflection, the sink into the supports and
    the local indentation under the indenter, with the load drops and their mechanisms marked."""
    load = (names == "load") & (d >= 0)
    parts = bd.travel_parts(d[load], beam[load], sink[:, load].mean(axis=0))
    dl = d[load] * 1e9
    fig, ax = plotting.figure(f"bend-3pt {preset} ({result.engine}): where the indenter's travel goes",
                              "indenter travel [nm]", "part of the travel [nm]")
    for name, label in zip(bd.MECHANISMS, ("span's deflection (bending)", "sink into the supports",
                                           "local indentation under the indenter")):
        ax.plot(dl, parts[name] * 1e9, label=label)
    for k, x in enumerate(summary.get("drop_mechanisms", [])):
        ax.axvline(x["deflection"] * 1e9, color="k", lw=0.6, ls=":", label="load drops" if k == 0 else None)
        ax.annotate(x["mechanism"], (x["deflection"] * 1e9, 0.0), rotation=90, fontsize=6, va="bottom")
    ax.legend(fontsize=7)
    return plotting.save(fig, out_dir / "travel_split.png")


def _side_view(result, summary, threshold, out_dir):
    """The beam in side view (x-z) at the first drop (or the peak) and at the largest deflection, with the
    contacts opened by then."""
    sc = result.scene
    plan = stage_plan(sc)
    R = sc.meta["tool_radius"]
    steps = result.frame_steps
    _, beam, F, names, _ = curves(result, threshold)
    d = beam - summary["toe_deflection"]
    load = names == "load"
    at = summary.get("first_drop_deflection")
    k_at = int(np.argmin(np.abs(np.where(load, d, np.inf) - at))) if at == at else int(np.argmax(np.where(load, F, -np.inf)))
    k_max = int(np.argmax(np.where(load, d, -np.inf)))
    table = np.array(summary.get("opened_table") or np.zeros((0, 3)))
    fig, axes = plotting.subplots(2, f"bend-3pt ({result.engine}): opened contacts (red)")
    for ax, k, label in zip(axes, (k_at, k_max), ("first drop" if at == at else "peak force", "largest deflection")):
        fr = result.frame(int(np.argmin(np.abs(steps - result.step[k]))))
        x = fr["position"]
        for xi, zi, ri in zip(x[:, 0], x[:, 2], result.particles["radius"]):
            ax.add_patch(plotting.circle((xi * 1e6, zi * 1e6), ri * 1e6, alpha=0.25, lw=0))
        for wl in sc.walls:
            if wl.kind != "cylinder":
                continue
            c = wall_position(sc, plan, wl.name, fr["step"])
            ax.add_patch(plotting.circle((c[0] * 1e6, c[2] * 1e6), R * 1e6, fill=False, color="k"))
        sel = table[:, 0] <= fr["time"] if len(table) else np.zeros(0, bool)
        ax.plot(table[sel, 1] * 1e6, table[sel, 2] * 1e6, "o", color="C3", ms=3)
        ax.set_title(f"{label}: deflection {d[k] * 1e6:.3f} um, {int(sel.sum())} opened", fontsize=8)
        ax.set_aspect("equal")
        ax.set_xlim(x[:, 0].min() * 1e6 - 2, x[:, 0].max() * 1e6 + 2)
        ax.set_ylim(-2 * R * 1e6, (x[:, 2].max() + 2 * R) * 1e6)
        ax.set_xlabel("x [um]")
        ax.set_ylabel("z [um]")
    return plotting.save(fig, out_dir / "side_view.png")


EXPERIMENT = Experiment(
    name="bend-3pt",
    title="E4: three-point bending of a cohesive beam (flexural modulus, yield, where failure starts)",
    order=90,
    shown=(
        ("max_force", "N"),
        ("elastic_limit_force", "N"),
        ("flexural_stiffness", "N/m"),
        ("flexural_modulus", "Pa"),
        ("flexural_modulus_timoshenko", "Pa"),
        ("elastic_limit_deflection", "m"),
        ("elastic_limit_stress", "Pa"),
        ("n_load_drops", ""),
        ("first_drop_deflection", "m"),
        ("first_drop_force", "N"),
        ("flexural_yield", "Pa"),
        ("first_drop_reason", ""),
        ("flexural_strength", "Pa"),
        ("flexural_stress_conventional", "Pa"),
        ("failure_side", ""),
        ("residual_deflection", "m"),
        ("beam_width", "m"),
        ("beam_height", "m"),
        ("span", "m"),
        ("n_particles", ""),
        ("settle_rms_speed", "m/s"),
        ("stable", ""),
    ),
    chart=Chart("dt", ("1.5e-11", "3e-11", "6e-11"),
                ("flexural_modulus", "flexural_modulus_chord", "max_force", "first_drop_deflection")),
    bench=Bench("bend", {}, "flexural_modulus_chord_indenter"),
    params=PARAMS,
    template="base.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    prepare=prepare,
    knobs=(Knob("dt", summary_key="dt"), Knob("speed")),
    presets={"source": SOURCE},
    doc=__doc__,
    analysis_params=("contact_threshold", "beam_poisson"),
    size_economy=("small (the default) kept: half the source's periodic width keeps the automatic flexural "
                  "modulus within 3.5 % and the peak force per width within 2 % of full; its chord modulus is +79 % "
                  "(quote full for it; measured at 6e-11 s; docs/reports/sweeps.md)"),
)
