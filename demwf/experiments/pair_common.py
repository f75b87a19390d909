"""Parameters and scene pieces shared by the two-particle experiments (E5, E6)."""

from __future__ import annotations

import math

from demwf.errors import InputError
from demwf.experiments import Param
from demwf.physics import analytic, pair_targets
from demwf.scene.model import (
    MAX_STEPS,
    Box,
    ContactModel,
    Interactions,
    Material,
    Motion,
    Output,
    Probe,
    Scene,
    Stage,
    TimeStep,
)
from demwf.scene.particles import ParticleTable

POS = dict(lo=0.0)

MATERIAL_PARAMS = (
    Param("radius", 1e-6, "m", "particle radius (both particles)", **POS),
    Param("shear_modulus", 2.83e11, "Pa", "particle shear modulus G", **POS),
    Param("poisson", 0.28, "-", "Poisson ratio", lo=-1.0, hi=0.5),
    Param("density", 4240.0, "kg/m^3", "particle density", **POS),
    Param("gamma", 5e9, "J/m^3", "cohesion energy density", **POS),
    Param("r_cohesion", None, "m", "cohesion radius r_c (at most the radius): cohesion acts between spheres of "
          "radius r_c at the same centres, Hertz keeps the radius (sjkr2, reference engine; default: the radius)",
          **POS),
    Param("tangential_scale", 1.0, "-", "factor on the Mindlin tangential stiffness, the Coulomb cap unchanged "
          "(reference engine)", **POS),
    Param("cohesion", "sjkr2", "-", "cohesion area variant (sjkr = lens area, sjkr2 = 4 pi R* d, "
          "doubled = lens area at twice the overlap: reference engine only)", kind=str,
          choices=("sjkr", "sjkr2", "doubled")),
    Param("restitution", 1e-4, "-", "coefficient of restitution (source value; LIGGGHTS needs > 0.05)",
          lo=0.0, hi=1.0, hi_open=False),
    Param("velocity", 1e-4, "m/s", "driving speed of the upper particle", **POS),
    Param("dt_fraction", 0.3, "-", "time step as a fraction of the Rayleigh step", lo=0.0, hi=1.0, hi_open=False),
    Param("output_points", 2000, "-", "about this many output samples per stage", kind=int, lo=10, lo_open=False),
)

CLAMP_PARAMS = (
    Param("clamps", "none", "-", "none: the two particles are driven directly; four: each is held by four clamp "
          "spheres (a tetrahedral cage, as the source held them) and the upper clamps are driven instead",
          kind=str, choices=("none", "four")),
    Param("clamp_radius_ratio", 0.5, "-", "clamp sphere radius / particle radius (above 0.5 the cages touch the "
          "other particle)", lo=0.1, hi=0.5, hi_open=False),
    Param("clamp_preload", 1.0, "-", "each clamp's start force / the analytic pull-off force (below about 0.45 the "
          "clamps opposite the pull lose contact before pull-off)", lo=0.0),
)

BRIDGE_PARAMS = (
    Param("l_bridge", None, "m", "bridge length for the bridge modulus, and of bend-3pt's bonds (default radius/10, "
          "or from the composition)", **POS),
    Param("A_bridge", None, "m^2", "bridge cross-section (default pi (radius/2)^2, or from the composition)", **POS),
    Param("ceramic_fraction", None, "-", "the composite's ceramic volume fraction: with polymer_fraction and "
          "coordination it sets l_bridge and A_bridge (demwf.physics.composition)", **POS),
    Param("polymer_fraction", None, "-", "the composite's polymer volume fraction", **POS),
    Param("coordination", None, "-", "bridged contacts per particle, measured on the specimen (demwf run pour shows "
          "it)", **POS),
)


PRESET_PARAM = Param("preset", "demwf", "-", "demwf (the defaults: the pair driven directly) or source (the source's "
                     "settings: the pair held by four clamps each, the source's step of 1.25e-10 s; see "
                     "preset_substitutions)", kind=str, choices=("demwf", "source"))

#: the source's step for E5 and E6 [s]; with the clamps (0.5 r) the step is a fraction of their Rayleigh step
SOURCE_DT = 1.25e-10


def source_preset(substitutions: tuple[str, ...] = ()):
    """E5 and E6 as the source ran them: four clamps per particle and its step; the other settings (speed,
    restitution, friction, gamma, radius, material) are the defaults already."""
    from demwf.experiments import Preset

    d = {p.name: p.default for p in MATERIAL_PARAMS}  # E5's material, at which the source's step is set
    fraction = SOURCE_DT / analytic.rayleigh_timestep(0.5 * d["radius"], d["density"], d["shear_modulus"],
                                                      d["poisson"])
    return Preset(
        values={"clamps": "four", "clamp_radius_ratio": "0.5", "dt_fraction": f"{fraction:.6g}"},
        substitutions=(
            "the funnels and the gravity (-50 m/s^2) that lined the pair up are left out: the pair is placed on the "
            "z axis near its equilibrium overlap (m g is 1e-12 N against 1e-5 N of bridge force)",
            "the clamps are four spheres of 0.5 r per particle in a tetrahedral cage, preloaded to the pull-off "
            "force (the source gives neither their size nor their preload)",
            "dt_fraction 0.5996 of the clamps' Rayleigh step is the source's 1.25e-10 s at r = 1 um (with "
            "another radius the fraction stays, the step scales with it)",
            "rolling friction 1e-4 (cdt) is left out: the particles do not roll (the pull is axial; E6 suppresses "
            "rotation), so its torque would be zero",
        ) + substitutions)


def material(p) -> Material:
    return Material(name="TiO2", shear_modulus=p["shear_modulus"], poisson=p["poisson"], density=p["density"])


#: the pair law of the parameters, and lambda = r_cohesion / radius (one-line errors): demwf.physics.pair_targets
pair_law = pair_targets.law_of
cohesion_ratio = pair_targets.cohesion_ratio
bridge_geometry = pair_targets.geometry


def resolve_geometry(p, run=None) -> dict:
    """The pair experiments' prepare step: a composition given becomes ``l_bridge`` and ``A_bridge`` (so the
    analysis settings, and the run's hash, hold the geometry it implies); unchanged without one."""
    if all(p.get(k) is None for k in pair_targets.COMPOSITION):
        return p
    l_b, a_b = pair_targets.geometry(p)
    return {**p, "l_bridge": l_b, "A_bridge": a_b}


#: the pair experiments refuse equilibrium overlaps beyond this fraction of the radius
MAX_OVERLAP_RATIO = pair_targets.MAX_OVERLAP_RATIO


def equilibrium_overlap(p) -> float:
    """The analytic equilibrium overlap [m]; a one-line error when there is none or it is not physical."""
    law = pair_law(p)
    deq = law.equilibrium_overlap()
    if not deq > 0 or deq > MAX_OVERLAP_RATIO * p["radius"]:
        m = material(p)
        gmax = analytic.gamma_for_overlap(p["radius"], m.E, m.poisson, p["cohesion"], MAX_OVERLAP_RATIO)
        raise InputError(f"gamma = {p['gamma']:g} J/m^3: the equilibrium overlap would be {deq:.3g} m, more than "
                         f"{MAX_OVERLAP_RATIO:g} r; allowed range (0, {gmax:.4g}] J/m^3 for this material and "
                         f"cohesion = {p['cohesion']}")
    return deq


def steps_for(p, distance: float, what: str) -> int:
    """Steps to cover ``distance`` [m] at ``velocity``; a one-line error beyond LIGGGHTS' 2^31 - 1 per stage."""
    steps = int(math.ceil(distance / (p["velocity"] * dt_of(p))))
    if steps > MAX_STEPS:
        vmin = distance / (MAX_STEPS * dt_of(p))
        raise InputError(f"velocity = {p['velocity']:g} m/s: the {what} would take {steps} steps, above the "
                         f"{MAX_STEPS} a stage may have; allowed range [{vmin:.3g}, inf) m/s at this dt_fraction")
    return steps


def dt_of(p) -> float:
    """The scene's step [s]: ``dt_fraction`` of the Rayleigh step of the smallest sphere (a clamp's, if any)."""
    m = material(p)
    r = p["radius"] * (p["clamp_radius_ratio"] if p.get("clamps", "none") == "four" else 1.0)
    return p["dt_fraction"] * analytic.rayleigh_timestep(r, m.density, m.G, m.poisson)


#: unit vectors from a particle's centre to its four clamps: a regular tetrahedron, two clamps below the
#: equator in the x-z plane and two above it in the y-z plane, the same for both particles (so the lower
#: particle's upper clamps and the upper particle's lower clamps lie in different planes and never touch)
CAGE = ((math.sqrt(2.0 / 3.0), 0.0, -1.0 / math.sqrt(3.0)), (-math.sqrt(2.0 / 3.0), 0.0, -1.0 / math.sqrt(3.0)),
        (0.0, math.sqrt(2.0 / 3.0), 1.0 / math.sqrt(3.0)), (0.0, -math.sqrt(2.0 / 3.0), 1.0 / math.sqrt(3.0)))


def clamp_geometry(p) -> dict:
    """The cage of ``clamps = four``: clamp radius r_c [m], each clamp's preload F_0 [N] and overlap
    delta_0 [m] (Hertz, clamp and particle of the particle's material), the distance centre to clamp [m],
    and the cage's tangent stiffness [N/m] at the preload along any axis e (a regular tetrahedron is
    isotropic: sum_i (n_i . e)^2 = 4/3): ``cage_stiffness_slip`` = 4/3 k_n = 2 F_0 / delta_0 with the
    clamps sliding (their friction is the test's: at mu = 1e-4 they slide at once), ``cage_stiffness_stick``
    = 4/3 k_n + 8/3 k_t with their Mindlin springs sticking, k_n = 3/2 F_0/delta_0 and k_t =
    8 G* sqrt(R* delta_0) per clamp."""
    r = p["radius"]
    rc = p["clamp_radius_ratio"] * r
    m = material(p)
    Es = analytic.effective_youngs(m.E, m.poisson, m.E, m.poisson)
    Rs = analytic.effective_radius(r, rc)
    Gs = analytic.effective_shear(m.E, m.poisson, m.E, m.poisson)
    f0 = p["clamp_preload"] * pair_law(p).pull_off()[1]
    d0 = (f0 / (4.0 / 3.0 * Es * math.sqrt(Rs))) ** (2.0 / 3.0)
    kn = 1.5 * f0 / d0 if d0 > 0 else 0.0
    kt = float(analytic.mindlin_stiffness(d0, Gs, Rs))
    return {"clamp_radius": rc, "clamp_preload_force": f0, "clamp_preload_overlap": d0,
            "clamp_distance": r + rc - d0, "cage_stiffness_slip": 4.0 / 3.0 * kn,
            "cage_stiffness_stick": 4.0 / 3.0 * kn + 8.0 / 3.0 * kt}


def _to_clamps(motions: dict) -> dict:
    """The motions meant for the particles ``lower``/``upper``, given to their clamps instead."""
    return {f"clamps_{g}": m for g, m in motions.items()}


def pair_scene(p, experiment: str, overlap: float, stages: list[Stage], motions: dict, upper_velocity,
               extent: float, meta: dict, spin: bool = True) -> Scene:
    """Two equal spheres on the z axis, the upper one at ``overlap`` [m] into the lower.

    ``extent`` [m] is how far the upper particle may travel (sizes the box).
    Groups: ``lower`` (particle 1) and ``upper`` (particle 2); probes of the
    same names.  ``motions`` (and each stage's) name ``lower`` and
    ``upper``; with ``clamps = four`` they drive the groups ``clamps_lower``
    (particles 3-6) and ``clamps_upper`` (7-10) instead, the particles are
    free (``spin = False``: without rotation, E6's suppressed rotation), the
    clamps are a second material type (the same elastic constants, no
    cohesion with anything), every clamp is a probe ``clamp_lower_k`` /
    ``clamp_upper_k`` (k = 1..4) and the meta holds ``clamps = four`` and
    the cage's figures (:func:`clamp_geometry`).
    """
    r = p["radius"]
    z2 = 2.0 * r - overlap
    L = 4.0 * r + extent
    clamps = p.get("clamps", "none") == "four"
    ids, types, radii, pos = [1, 2], [1, 1], [r, r], [(0.0, 0.0, 0.0), (0.0, 0.0, z2)]
    vel, groups = [(0.0, 0.0, 0.0), upper_velocity], ["lower", "upper"]
    probes = [Probe(name="lower", particle=1), Probe(name="upper", particle=2)]
    mats, e, mu, gamma = [material(p)], p["restitution"], p["mu"], p["gamma"]
    inter = dict(restitution=[[e]], friction=[[mu]], cohesion_energy_density=[[gamma]])
    lam, st = cohesion_ratio(p), p.get("tangential_scale", 1.0)
    extensions = {k: v for k, v in (("cohesion_radius_ratio", lam), ("tangential_scale", st)) if v != 1.0}
    inter.update({k: [[v]] for k, v in extensions.items()})  # absent when neutral: the scene (and its hash) as before
    if clamps:
        cg = clamp_geometry(p)
        meta = {**meta, **cg, "clamps": "four"}
        for which, centre, v in (("lower", 0.0, (0.0, 0.0, 0.0)), ("upper", z2, upper_velocity)):
            for k, n in enumerate(CAGE):
                ids.append(len(ids) + 1)
                types.append(2)
                radii.append(cg["clamp_radius"])
                pos.append(tuple(cg["clamp_distance"] * c for c in n[:2]) + (centre + cg["clamp_distance"] * n[2],))
                vel.append(v)
                groups.append(f"clamps_{which}")
                probes.append(Probe(name=f"clamp_{which}_{k + 1}", particle=ids[-1]))
        mats.append(material(p).model_copy(update={"name": "clamp"}))
        inter = dict(restitution=[[e, e], [e, e]], friction=[[mu, mu], [mu, mu]],
                     cohesion_energy_density=[[gamma, 0.0], [0.0, 0.0]])
        inter.update({k: [[v, 1.0], [1.0, 1.0]] for k, v in extensions.items()})  # the clamps' contacts: plain
        stages = [st.model_copy(update={"motions": _to_clamps(st.motions)}) for st in stages]
        motions = _to_clamps(motions) | {g: Motion(kind="free", spin=spin) for g in ("lower", "upper")}
    return Scene(
        name=f"{experiment}-{p['cohesion']}-gamma{p['gamma']:g}" + ("-clamped" if clamps else ""),
        experiment=experiment,
        materials=mats,
        particles=ParticleTable(ids, types, radii, pos, velocity=vel, group=groups),
        motions=motions,
        contact=ContactModel(tangential="history", cohesion=p["cohesion"], rolling="none"),
        interactions=Interactions(**inter),
        box=Box(lo=(-L, -L, -2.0 * r), hi=(L, L, L + 2.0 * r)),
        timestep=TimeStep(rayleigh_fraction=p["dt_fraction"]),
        stages=stages,
        output=Output(every=stages[0].output_every or 1, particles_every="none", probes=probes),
        meta=meta,
    )


FIXED = Motion(kind="fixed")
