"""Bridge geometry from a composite's composition: the length and cross-section of one polymer bridge.

Model (stated, with its assumptions):

- **Length** ``l``: the mean surface-to-surface gap of the ceramic particles, as a packing at its maximum
  fraction ``phi_max`` dilated uniformly to the ceramic fraction ``phi_c``:
  ``l = 2 r ((phi_max / phi_c)^(1/3) - 1)``.  This is the interparticle distance of particle-filled polymers
  (S. Wu, Polymer 26 (1985) 1855, with phi_max in place of the cubic lattice's pi/6).  Default
  ``phi_max = 0.64``, random close packing.
- **Cross-section** ``A``: the polymer volume shared equally over the contacts, as cylindrical necks of that
  length.  Per unit volume there are ``n = phi_c / (4/3 pi r^3)`` particles and ``n Z / 2`` contacts (Z the
  coordination, measured on the specimen), so one bridge holds ``V_b = 8 pi r^3 phi_p / (3 phi_c Z)`` and
  ``A = V_b / l``.
- A neck cannot be wider than the particle: A is capped at ``pi r^2``, and the share of the polymer that does
  not fit (matrix between the bridges, not carried by any bridge) is reported as ``excess_polymer``.

Assumptions: monodisperse spheres of radius r (give the mean radius of a distribution; the spread is not
modelled), every contact bridged, the polymer wholly in necks of equal size, porosity ``1 - phi_c - phi_p``.
The sensitivities are d log(l) / d log(input) and d log(A) / d log(input), analytic.
"""

from __future__ import annotations

import math

from demwf.errors import InputError

#: random close packing of monodisperse spheres
PHI_MAX = 0.64


def polymer_fraction_from_mass(mass_fraction: float, ceramic_fraction: float, ceramic_density: float,
                               polymer_density: float) -> float:
    """The polymer volume fraction of the composite from its polymer mass fraction (of the solids), the
    ceramic volume fraction and both densities [kg/m^3]."""
    if not 0 < mass_fraction < 1:
        raise InputError(f"polymer_mass_fraction = {mass_fraction:g}: allowed range (0, 1)")
    if ceramic_density <= 0 or polymer_density <= 0:
        raise InputError("ceramic_density and polymer_density: allowed range (0, inf) kg/m^3")
    # m_p / (m_p + m_c) = w, m = rho phi  ->  phi_p = w rho_c phi_c / ((1 - w) rho_p)
    return mass_fraction * ceramic_density * ceramic_fraction / ((1.0 - mass_fraction) * polymer_density)


def bridge_geometry(radius: float, ceramic_fraction: float, polymer_fraction: float, coordination: float,
                    phi_max: float = PHI_MAX) -> dict:
    """Bridge length l [m] and cross-section A [m^2] (see the module docstring) with the figures behind them.

    Parameters
    ----------
    radius : float
        Particle radius r [m].
    ceramic_fraction, polymer_fraction : float
        Volume fractions of the composite [-]; their sum at most 1 (the rest is porosity).
    coordination : float
        Bridged contacts per particle Z [-] (measure it on the specimen: demwf.specimens.statistics).
    phi_max : float
        Maximum packing fraction of the ceramic [-].
    """
    for name, v, lo, hi in (("ceramic_fraction", ceramic_fraction, 0.0, phi_max),
                            ("polymer_fraction", polymer_fraction, 0.0, 1.0), ("coordination", coordination, 0.0, 12.0),
                            ("phi_max", phi_max, 0.0, 0.75)):
        if not (math.isfinite(v) and lo < v <= hi) or (name == "ceramic_fraction" and v >= phi_max):
            if name == "ceramic_fraction":
                raise InputError(f"ceramic_fraction = {v:g}: allowed range (0, {phi_max:g}) (below phi_max: at "
                                 "phi_max the particles touch and no bridge length is left; give l_bridge)")
            raise InputError(f"{name} = {v:g}: allowed range ({lo:g}, {hi:g}]")
    if ceramic_fraction + polymer_fraction > 1.0 + 1e-12:
        raise InputError(f"ceramic_fraction + polymer_fraction = {ceramic_fraction + polymer_fraction:g}: allowed "
                         "at most 1")
    r = radius
    q = (phi_max / ceramic_fraction) ** (1.0 / 3.0)
    length = 2.0 * r * (q - 1.0)
    volume = 8.0 * math.pi * r**3 * polymer_fraction / (3.0 * ceramic_fraction * coordination)
    area = volume / length
    cap = math.pi * r**2
    excess = max(0.0, 1.0 - cap / area)
    dl_dphi = -q / (3.0 * (q - 1.0))  # d log l / d log phi_c
    capped = area > cap
    return {"l_bridge": length, "A_bridge": min(area, cap), "bridge_volume": volume, "excess_polymer": excess,
            "capped": capped, "porosity": 1.0 - ceramic_fraction - polymer_fraction,
            "sensitivity": {"l_bridge": {"ceramic_fraction": dl_dphi, "phi_max": -dl_dphi, "polymer_fraction": 0.0,
                                         "coordination": 0.0},
                            "A_bridge": ({k: 0.0 for k in ("ceramic_fraction", "phi_max", "polymer_fraction",
                                                            "coordination")} if capped else
                                         {"ceramic_fraction": -1.0 - dl_dphi, "phi_max": dl_dphi,
                                          "polymer_fraction": 1.0, "coordination": -1.0})}}
