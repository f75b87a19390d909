"""Level 0 of the calibration: the bridge properties of E5 and E6 in closed form, and what moves them.

The pair law is Hertz + linear cohesion (sjkr2), with demwf's two extensions (demwf.physics.analytic.PairLaw):
a cohesion radius r_c (cohesion between spheres of radius r_c at the same centres: its overlap is
``d - delta``, ``delta = 2 (r - r_c)``) and a tangential scale s_t on the Mindlin stiffness.  For two equal
spheres of radius r, with ``Kh = 4/3 E* sqrt(R*)`` and ``c = 4 pi (r_c / 2) gamma``:

- equilibrium overlap d0: ``Kh d0^1.5 = c (d0 - delta)`` (the stable root); ``d0 = (c / Kh)^2`` at delta = 0;
- ``bridge_modulus = k l / A`` with the tangent stiffness ``k = 1.5 Kh sqrt(d0) - c`` (``c / 2`` at delta = 0);
- ``bridge_strength = F_po / A`` with the pull-off force ``F_po = 4 c^3 / (27 Kh^2) - c delta``;
- ``bridge_shear_modulus = s_t 8 G* sqrt(R* d0) l / A``;
- ``shear_strength = mu Kh d0^1.5 / A``: the Coulomb plateau at the held overlap (LIGGGHTS' cap sees Hertz
  without cohesion).

These are the quantities pair-tensile and pair-shear measure (tangent stiffness at equilibrium, pull-off
force, no-slip tangential stiffness and Coulomb plateau at the equilibrium overlap, the default
``hold_factor`` = 1), so they are exact for the law; the runs agree with them to about 1e-4
(docs/experiments/pair-tensile.md).  At delta = 0 every target is a power law of the parameters:

=====================  =======  ====  ====  ===  =========================================================
target                 gamma    G     s_t   mu   so
=====================  =======  ====  ====  ===  =========================================================
bridge_modulus         1        0     0     0    gamma alone sets it
bridge_strength        3        -2    0     0    locked to bridge_modulus^3 at a fixed particle modulus G
bridge_shear_modulus   1        0     1     0    s_t sets the ratio to bridge_modulus: 12 s_t G*/E*
shear_strength         3        -2    0     1    mu sets the ratio to bridge_strength: 27 mu / 4
=====================  =======  ====  ====  ===  =========================================================

(exponents of d log target / d log parameter).  With the particle modulus fixed (the ceramic's), the
strength follows from the modulus: ``bridge_strength = 32 E_b^3 A^2 / (27 Kh^2 l^3)``; the cohesion radius
(through delta) is what moves it apart.  A cohesion radius read as a prefactor of the area only would enter
as the product gamma r_c and could not.
"""

from __future__ import annotations

import math

from demwf.errors import InputError
from demwf.physics import analytic, composition

TARGETS = ("bridge_modulus", "bridge_strength", "bridge_shear_modulus", "shear_strength")
#: the experiment whose summary key each target is
SOURCE = {"bridge_modulus": "pair-tensile", "bridge_strength": "pair-tensile",
          "bridge_shear_modulus": "pair-shear", "shear_strength": "pair-shear"}
#: exponents at delta = 0 (the module docstring's table): target -> parameter -> d log target / d log parameter
EXPONENTS = {
    "bridge_modulus": {"gamma": 1, "shear_modulus": 0, "tangential_scale": 0, "mu": 0},
    "bridge_strength": {"gamma": 3, "shear_modulus": -2, "tangential_scale": 0, "mu": 0},
    "bridge_shear_modulus": {"gamma": 1, "shear_modulus": 0, "tangential_scale": 1, "mu": 0},
    "shear_strength": {"gamma": 3, "shear_modulus": -2, "tangential_scale": 0, "mu": 1},
}


COMPOSITION = ("ceramic_fraction", "polymer_fraction", "coordination")
#: the pair law is used up to this equilibrium overlap / radius (Hertz and the cohesion areas are small-overlap
#: laws; the pair experiments refuse beyond it, and the force-law experiment charts the sensible range)
MAX_OVERLAP_RATIO = 0.5


def geometry(p) -> tuple[float, float]:
    """(l [m], A [m^2]) of the bridge: ``l_bridge`` / ``A_bridge`` of ``p`` where given, else from the
    composition (``ceramic_fraction``, ``polymer_fraction``, ``coordination``: demwf.physics.composition) where
    given, else the source's r/10 and pi (r/2)^2."""
    r = p["radius"]
    given = [k for k in COMPOSITION if p.get(k) is not None]
    if given:
        missing = [k for k in COMPOSITION if p.get(k) is None]
        if missing:
            raise InputError(f"{', '.join(missing)}: needed with {', '.join(given)} (the bridge geometry from the "
                             "composition takes all three)")
        g = composition.bridge_geometry(r, p["ceramic_fraction"], p["polymer_fraction"], p["coordination"])
        return (p.get("l_bridge") or g["l_bridge"]), (p.get("A_bridge") or g["A_bridge"])
    return (p.get("l_bridge") or r / 10.0), (p.get("A_bridge") or math.pi * (r / 2.0) ** 2)


def cohesion_ratio(p) -> float:
    """lambda = r_cohesion / radius (1 without r_cohesion); a one-line error above 1."""
    rc = p.get("r_cohesion")
    if rc is None:
        return 1.0
    if rc > p["radius"]:
        raise InputError(f"r_cohesion = {rc:g} m: allowed range (0, {p['radius']:g}] m (at most the radius)")
    return rc / p["radius"]


def law_of(p) -> analytic.PairLaw:
    """The pair law of parameters ``p`` (the pair experiments' names: radius [m], shear_modulus [Pa],
    poisson, gamma [J/m^3], r_cohesion [m] or None, tangential_scale, cohesion, default sjkr2)."""
    E = analytic.youngs_from_shear(p["shear_modulus"], p["poisson"])
    r = p["radius"]
    return analytic.PairLaw(r, r, E, p["poisson"], E, p["poisson"], p["gamma"], p.get("cohesion", "sjkr2"),
                            cohesion_ratio(p), p.get("tangential_scale", 1.0))


def predict(p) -> dict:
    """The four targets [Pa] of parameters ``p`` (see the module docstring); nan where the law has no
    equilibrium or no attraction (a cohesion radius too small for the gamma)."""
    law = law_of(p)
    length, A = geometry(p)
    d0 = law.equilibrium_overlap()
    _, f_po = law.pull_off()
    if not (d0 > 0 and f_po > 0):
        return dict.fromkeys(TARGETS, math.nan)
    return {"bridge_modulus": law.tangent_stiffness() * length / A,
            "bridge_strength": f_po / A,
            "bridge_shear_modulus": float(law.tangential_stiffness(d0)) * length / A,
            "shear_strength": p["mu"] * float(analytic.hertz_force(d0, law.Es, law.Rs)) / A}


def locked_strength(p, bridge_modulus: float) -> float:
    """The bridge strength [Pa] that ``bridge_modulus`` [Pa] implies at delta = 0 and the particle modulus
    of ``p``: ``32 E_b^3 A^2 / (27 Kh^2 l^3)``."""
    law = law_of({**p, "r_cohesion": None})
    length, A = geometry(p)
    kh = 4.0 / 3.0 * law.Es * math.sqrt(law.Rs)
    return 32.0 * bridge_modulus**3 * A**2 / (27.0 * kh**2 * length**3)


def modulus_ceiling(p) -> dict:
    """The largest bridge modulus [Pa] the pair law gives at r_c = r: at the gamma [J/m^3] whose equilibrium
    overlap is ``MAX_OVERLAP_RATIO`` r.  The tangent stiffness is ``Kh sqrt(d0) / 2`` at delta = 0, so the
    particle's modulus and radius cap it whatever gamma is: ``E_b <= Kh sqrt(0.5 r) l / (2 A)``."""
    q = {**p, "r_cohesion": None}
    E = analytic.youngs_from_shear(p["shear_modulus"], p["poisson"])
    gmax = analytic.gamma_for_overlap(p["radius"], E, p["poisson"], p.get("cohesion", "sjkr2"), MAX_OVERLAP_RATIO)
    return {"gamma": gmax, "bridge_modulus": predict({**q, "gamma": gmax})["bridge_modulus"]}


def overlap_for_modulus(p, bridge_modulus: float) -> float:
    """The equilibrium overlap / radius [-] at which the pair law gives ``bridge_modulus`` [Pa] at r_c = r
    (the modulus grows as gamma and the overlap as gamma^2 there)."""
    q = {**p, "r_cohesion": None}
    g = q["gamma"] * bridge_modulus / predict(q)["bridge_modulus"]
    return law_of({**q, "gamma": g}).equilibrium_overlap() / p["radius"]


def shear_ratio(p) -> float:
    """bridge_shear_modulus / bridge_modulus at delta = 0: ``12 s_t G* / E*``."""
    law = law_of(p)
    return 12.0 * p.get("tangential_scale", 1.0) * law.Gs / law.Es
