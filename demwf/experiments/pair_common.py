"""Parameters and scene pieces shared by the two-particle experiments (E5, E6)."""

from __future__ import annotations

import math

from .. import analytic
from ..errors import InputError
from ..particles import ParticleTable
from ..scene import MAX_STEPS, Box, ContactModel, Interactions, Material, Motion, Output, Probe, Scene, Stage, TimeStep
from . import Param

POS = dict(lo=0.0)

MATERIAL_PARAMS = (
    Param("radius", 1e-6, "m", "particle radius (both particles)", **POS),
    Param("shear_modulus", 2.83e11, "Pa", "particle shear modulus G", **POS),
    Param("poisson", 0.28, "-", "Poisson ratio", lo=-1.0, hi=0.5),
    Param("density", 4240.0, "kg/m^3", "particle density", **POS),
    Param("gamma", 5e9, "J/m^3", "cohesion energy density", **POS),
    Param("cohesion", "sjkr2", "-", "cohesion area variant (sjkr = lens area, sjkr2 = 4 pi R* d, "
          "doubled = lens area at twice the overlap: reference engine only)", kind=str,
          choices=("sjkr", "sjkr2", "doubled")),
    Param("restitution", 1e-4, "-", "coefficient of restitution (source value; LIGGGHTS needs > 0.05)",
          lo=0.0, hi=1.0, hi_open=False),
    Param("velocity", 1e-4, "m/s", "driving speed of the upper particle", **POS),
    Param("dt_fraction", 0.3, "-", "time step as a fraction of the Rayleigh step", lo=0.0, hi=1.0, hi_open=False),
    Param("output_points", 2000, "-", "about this many output samples per stage", kind=int, lo=10, lo_open=False),
)

BRIDGE_PARAMS = (
    Param("l_bridge", None, "m", "bridge length for the bridge modulus (default radius/10)", **POS),
    Param("A_bridge", None, "m^2", "bridge cross-section (default pi (radius/2)^2)", **POS),
)


def material(p) -> Material:
    return Material(name="TiO2", shear_modulus=p["shear_modulus"], poisson=p["poisson"], density=p["density"])


def pair_law(p) -> analytic.PairLaw:
    m = material(p)
    r = p["radius"]
    return analytic.PairLaw(r, r, m.E, m.poisson, m.E, m.poisson, p["gamma"], p["cohesion"])


def bridge_geometry(p) -> tuple[float, float]:
    """(l [m], A [m^2]) of the bridge, defaults r/10 and pi (r/2)^2."""
    r = p["radius"]
    l_b = p["l_bridge"] if p.get("l_bridge") is not None else r / 10.0
    a_b = p["A_bridge"] if p.get("A_bridge") is not None else math.pi * (r / 2.0) ** 2
    return l_b, a_b


#: the pair experiments refuse equilibrium overlaps beyond this fraction of the radius (Hertz and the
#: cohesion areas are small-overlap laws; the force-law experiment charts the sensible range)
MAX_OVERLAP_RATIO = 0.5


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
    m = material(p)
    return p["dt_fraction"] * analytic.rayleigh_timestep(p["radius"], m.density, m.G, m.poisson)


def pair_scene(p, experiment: str, overlap: float, stages: list[Stage], motions: dict, upper_velocity,
               extent: float, meta: dict) -> Scene:
    """Two equal spheres on the z axis, the upper one at ``overlap`` [m] into the lower.

    ``extent`` [m] is how far the upper particle may travel (sizes the box).
    Groups: ``lower`` (particle 1) and ``upper`` (particle 2); probes of the
    same names.
    """
    r = p["radius"]
    z2 = 2.0 * r - overlap
    L = 4.0 * r + extent
    return Scene(
        name=f"{experiment}-{p['cohesion']}-gamma{p['gamma']:g}",
        experiment=experiment,
        materials=[material(p)],
        particles=ParticleTable([1, 2], [1, 1], [r, r], [(0.0, 0.0, 0.0), (0.0, 0.0, z2)],
                                velocity=[(0.0, 0.0, 0.0), upper_velocity], group=["lower", "upper"]),
        motions=motions,
        contact=ContactModel(tangential="history", cohesion=p["cohesion"], rolling="none"),
        interactions=Interactions(
            restitution=[[p["restitution"]]],
            friction=[[p["mu"]]],
            cohesion_energy_density=[[p["gamma"]]],
        ),
        box=Box(lo=(-L, -L, -2.0 * r), hi=(L, L, L + 2.0 * r)),
        timestep=TimeStep(rayleigh_fraction=p["dt_fraction"]),
        stages=stages,
        output=Output(every=stages[0].output_every or 1, particles_every="none",
                      probes=[Probe(name="lower", particle=1), Probe(name="upper", particle=2)]),
        meta=meta,
    )


FIXED = Motion(kind="fixed")
