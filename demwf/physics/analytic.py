"""Closed-form contact mechanics used to set up scenes and to check engines.

Every function is vectorised over numpy arrays and takes SI units.  The
formulas follow the LIGGGHTS-PUBLIC 3.8.0 source (``normal_model_hertz.h``,
``tangential_model_history.h``, ``cohesion_model_sjkr.h``,
``cohesion_model_sjkr2.h``) as summarised in docs/reports/physics.md;
the Rayleigh step is the one the source thesis uses (see
docs/reports/physics.md).

Sign convention: a positive normal force pushes the particles apart
(repulsion); cohesion makes it negative (attraction).  The overlap ``d`` is the
total overlap ``r_i + r_j - |x_i - x_j|`` in m.
"""

from __future__ import annotations

import math

import numpy as np

#: Cohesion contact-area variants.  ``sjkr`` = exact lens area of two spheres
#: (LIGGGHTS ``cohesion sjkr``), ``doubled`` = the lens area with the overlap
#: doubled (no LIGGGHTS equivalent), ``sjkr2`` = its linear Taylor term
#: ``4 pi R* d`` (LIGGGHTS ``cohesion sjkr2``; ``2 pi r d`` for equal spheres).
AREA_VARIANTS = ("sjkr", "doubled", "sjkr2")


# --------------------------------------------------------------------- moduli
def youngs_from_shear(G, nu):
    """Young's modulus E = 2 G (1 + nu) [Pa] from the shear modulus G [Pa]."""
    return 2.0 * G * (1.0 + nu)


#: sqrt(5/6): the factor of LIGGGHTS' Hertz damping, gamma = -2 sqrt(5/6) beta sqrt(S m*) (Tsuji et al. 1992)
SQRT_5_6 = math.sqrt(5.0 / 6.0)


def effective_youngs(E1, nu1, E2, nu2):
    """E* = [(1-nu1^2)/E1 + (1-nu2^2)/E2]^-1 [Pa] (Hertz; LIGGGHTS 3.8.0)."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


def effective_shear(E1, nu1, E2, nu2):
    """G* = [2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2]^-1 [Pa] (Mindlin; LIGGGHTS)."""
    return 1.0 / (2.0 * (2.0 - nu1) * (1.0 + nu1) / E1 + 2.0 * (2.0 - nu2) * (1.0 + nu2) / E2)


def effective_radius(r1, r2=math.inf):
    """R* = r1 r2 / (r1 + r2) [m]; against a wall (r2 = inf) R* = r1."""
    if np.isinf(r2):
        return r1
    return r1 * r2 / (r1 + r2)


def effective_mass(m1, m2=math.inf):
    """m* = m1 m2 / (m1 + m2) [kg]; against a wall or a frozen partner m* = m1."""
    if np.isinf(m2):
        return m1
    return m1 * m2 / (m1 + m2)


def sphere_mass(r, rho):
    """Mass [kg] of a sphere of radius r [m] and density rho [kg/m^3]."""
    return 4.0 / 3.0 * math.pi * r**3 * rho


# ------------------------------------------------------------------ time step
def rayleigh_timestep(r, rho, G, nu):
    """Rayleigh time step T_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766) [s].

    Parameters
    ----------
    r : float
        Particle radius [m].
    rho : float
        Density [kg/m^3].
    G : float
        Shear modulus [Pa].
    nu : float
        Poisson ratio [-].
    """
    return math.pi * r * math.sqrt(rho / G) / (0.1631 * nu + 0.8766)


def critical_timestep(k, m):
    """Critical explicit step 2/omega = 2 sqrt(m/k) [s] of a linear oscillator.

    ``k`` is the linearised contact stiffness [N/m] (e.g. :func:`force_law_slope`)
    and ``m`` the reduced mass [kg].  Non-positive stiffness gives ``inf``
    (no oscillation, no explicit limit from this contact).
    """
    k = np.asarray(k, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(k > 0, 2.0 * np.sqrt(m / np.where(k > 0, k, 1.0)), np.inf)


# --------------------------------------------------------------------- Hertz
def hertz_force(d, Es, Rs):
    """Hertz normal force 4/3 E* sqrt(R*) d^1.5 [N] (zero for d <= 0)."""
    d = np.maximum(np.asarray(d, dtype=float), 0.0)
    return 4.0 / 3.0 * Es * np.sqrt(Rs) * d**1.5


def hertz_stiffness(d, Es, Rs):
    """Tangent Hertz stiffness S_n = dF/dd = 2 E* sqrt(R* d) [N/m]."""
    d = np.maximum(np.asarray(d, dtype=float), 0.0)
    return 2.0 * Es * np.sqrt(Rs * d)


def mindlin_stiffness(d, Gs, Rs):
    """No-slip tangential stiffness k_t = S_t = 8 G* sqrt(R* d) [N/m]."""
    d = np.maximum(np.asarray(d, dtype=float), 0.0)
    return 8.0 * Gs * np.sqrt(Rs * d)


def damping_beta(e):
    """beta = ln e / sqrt(ln^2 e + pi^2) [-] for restitution 0 < e <= 1."""
    le = np.log(e)
    return le / np.sqrt(le**2 + math.pi**2)


def normal_damping_coefficient(d, Es, Rs, ms, e):
    """gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*) [N s/m] (LIGGGHTS hertz)."""
    return -2.0 * SQRT_5_6 * damping_beta(e) * np.sqrt(hertz_stiffness(d, Es, Rs) * ms)


def tangential_damping_coefficient(d, Gs, Rs, ms, e):
    """gamma_t = -2 sqrt(5/6) beta sqrt(S_t m*) [N s/m] (LIGGGHTS hertz)."""
    return -2.0 * SQRT_5_6 * damping_beta(e) * np.sqrt(mindlin_stiffness(d, Gs, Rs) * ms)


# ------------------------------------------------------------------ cohesion
def _lens_a2(x, r1, r2):
    """Squared radius [m^2] of the circle where two spheres overlapping by x intersect.

    a^2 = x (2S - x) (D^2 - Dl^2) / (4 D^2) with S = r1 + r2, D = S - x,
    Dl = r1 - r2: the factored form avoids the cancellation in S^2 - D^2.
    """
    S, Dl = r1 + r2, r1 - r2
    D = S - x
    return x * (2.0 * S - x) * (D - Dl) * (D + Dl) / (4.0 * D**2)


def _lens_a2_dx(x, r1, r2):
    S, Dl = r1 + r2, r1 - r2
    D = S - x
    return 2.0 * D * (1.0 - Dl**2 / D**2) / 4.0 - x * (2.0 * S - x) * Dl**2 / (2.0 * D**3)


def cohesion_area(d, r1, r2, variant):
    """Contact area [m^2] used by linear cohesion at overlap d [m].

    Parameters
    ----------
    d : array_like
        Overlap [m]; the area is zero where d <= 0 (no range beyond touching,
        as in LIGGGHTS).
    r1, r2 : float
        Radii [m].
    variant : {'sjkr', 'doubled', 'sjkr2'}
        ``sjkr``: exact lens area pi a^2 (pi (r d - d^2/4) for equal spheres);
        ``doubled``: the lens area at overlap 2d (pi (2 r d - d^2) for equal
        spheres); ``sjkr2``: 4 pi R* d.
    """
    d = np.asarray(d, dtype=float)
    if variant == "sjkr2":
        A = 4.0 * math.pi * effective_radius(r1, r2) * d
    elif variant in ("sjkr", "doubled"):
        dd = np.clip(d if variant == "sjkr" else 2.0 * d, 0.0, 2.0 * min(r1, r2))
        A = math.pi * _lens_a2(dd, r1, r2)
    else:
        raise ValueError(f"cohesion area variant must be one of {AREA_VARIANTS}, got {variant!r}")
    return np.where(d > 0, A, 0.0)


def cohesion_area_slope(d, r1, r2, variant):
    """dA/dd [m] of :func:`cohesion_area`."""
    d = np.asarray(d, dtype=float)
    if variant == "sjkr2":
        s = np.full_like(d, 4.0 * math.pi * effective_radius(r1, r2))
    elif variant in ("sjkr", "doubled"):
        f = 1.0 if variant == "sjkr" else 2.0
        dd = np.clip(f * d, 0.0, 2.0 * min(r1, r2))
        s = math.pi * f * _lens_a2_dx(dd, r1, r2)
    else:
        raise ValueError(f"cohesion area variant must be one of {AREA_VARIANTS}, got {variant!r}")
    return np.where(d > 0, s, 0.0)


# -------------------------------------------------------------- pair force law
class PairLaw:
    """Normal force law of one pair: Hertz + linear cohesion (+ damping).

    Parameters
    ----------
    r1, r2 : float
        Radii [m].
    E1, nu1, E2, nu2 : float
        Young's moduli [Pa] and Poisson ratios [-].
    gamma : float
        Cohesion energy density [J/m^3].
    variant : str
        Cohesion area variant, one of :data:`AREA_VARIANTS`.
    cohesion_radius_ratio : float
        lambda in (0, 1]: cohesion acts between two smaller spheres of radii lambda r1, lambda r2 at the
        same centres (demwf's reading of the source's chapter 7 "cohesion radius"): their overlap
        ``d - (1 - lambda)(r1 + r2)`` and radii give the cohesive area; the Hertz and tangential laws keep
        the physical radii.  1 (the default) is the plain law.
    tangential_scale : float
        s_t > 0 multiplying the Mindlin stiffness 8 G* sqrt(R* d); the Coulomb cap is unchanged.
    """

    def __init__(self, r1, r2, E1, nu1, E2, nu2, gamma, variant="sjkr2", cohesion_radius_ratio=1.0,
                 tangential_scale=1.0):
        if variant not in AREA_VARIANTS:
            raise ValueError(f"variant must be one of {AREA_VARIANTS}, got {variant!r}")
        self.r1, self.r2, self.gamma, self.variant = r1, r2, gamma, variant
        self.Es = effective_youngs(E1, nu1, E2, nu2)
        self.Gs = effective_shear(E1, nu1, E2, nu2)
        self.Rs = effective_radius(r1, r2)
        self.ratio = float(cohesion_radius_ratio)
        self.tangential_scale = float(tangential_scale)
        #: overlap [m] at which the cohesion spheres start to overlap
        self.offset = (1.0 - self.ratio) * (r1 + r2)

    def _cohesion(self, d, slope=False):
        x = np.asarray(d, float) - self.offset
        f = cohesion_area_slope if slope else cohesion_area
        return self.gamma * f(x, self.ratio * self.r1, self.ratio * self.r2, self.variant)

    def tangential_stiffness(self, d):
        """The no-slip tangential stiffness s_t 8 G* sqrt(R* d) [N/m] at overlap d [m]."""
        return self.tangential_scale * mindlin_stiffness(d, self.Gs, self.Rs)

    def force(self, d, vn=0.0, ms=None, e=None):
        """Net normal force [N] at overlap d [m]; positive = repulsive.

        With ``vn`` [m/s] (approach speed, positive when the particles move
        towards each other), ``ms`` [kg] and ``e`` [-] the LIGGGHTS viscous
        term ``+gamma_n vn`` is included.
        """
        F = hertz_force(d, self.Es, self.Rs) - self._cohesion(d)
        if ms is not None and e is not None:
            F = F + normal_damping_coefficient(d, self.Es, self.Rs, ms, e) * vn
        return np.where(np.asarray(d) > 0, F, 0.0)

    def slope(self, d):
        """dF/dd [N/m] of the elastic + cohesive law (tangent stiffness)."""
        return hertz_stiffness(d, self.Es, self.Rs) - self._cohesion(d, slope=True)

    # -- characteristic points -------------------------------------------
    def _bisect(self, f, lo, hi, iters=200):
        flo = f(lo)
        for _ in range(iters):
            mid = 0.5 * (lo + hi)
            fm = f(mid)
            if (fm > 0) == (flo > 0):
                lo, flo = mid, fm
            else:
                hi = mid
            if hi - lo <= 1e-15 * hi:
                break
        return 0.5 * (lo + hi)

    def _dmax(self):
        # largest overlap at which the lens formula means anything
        return 2.0 * min(self.r1, self.r2) / (2.0 if self.variant == "doubled" else 1.0)

    def equilibrium_overlap(self):
        """Overlap [m] where elastic and cohesive forces balance (nan if none).

        For ``sjkr2`` this is ``(3 pi gamma sqrt(R*) / E*)^2``; otherwise it is
        found by bisection on a bracket from a geometric scan.
        """
        if self.gamma <= 0:
            return 0.0
        if self.variant == "sjkr2" and self.offset == 0.0:
            return float((3.0 * math.pi * self.gamma * self.ratio * math.sqrt(self.Rs) / self.Es) ** 2)
        # the stable equilibrium: where the force turns from attraction to repulsion (with an offset the
        # force is repulsive below it as well, so the last such turn)
        f = lambda x: float(self.force(x))  # noqa: E731
        grid = np.geomspace(1e-12 * self._dmax(), self._dmax() * (1 - 1e-9), 2000)
        vals = self.force(grid)
        neg = np.nonzero(vals < 0)[0]
        if len(neg) == 0 or neg[-1] + 1 >= len(grid):
            return math.nan
        k = neg[-1]
        return self._bisect(f, grid[k], grid[k + 1])

    def pull_off(self):
        """(pull-off overlap [m], pull-off force [N]): the most attractive point.

        The force is returned as a positive magnitude of attraction.  For
        ``sjkr2`` the overlap is ``(2 pi gamma sqrt(R*) / E*)^2``.
        """
        deq = self.equilibrium_overlap()
        if not deq > 0:
            return math.nan, math.nan
        if self.variant == "sjkr2":
            dpo = float((2.0 * math.pi * self.gamma * self.ratio * math.sqrt(self.Rs) / self.Es) ** 2)
        else:
            dpo = self._bisect(lambda x: float(self.slope(x)), max(deq * 1e-9, self.offset * (1 + 1e-12)), deq)
        fpo = float(-self.force(dpo))
        return (dpo, fpo) if dpo > self.offset and fpo > 0 else (math.nan, math.nan)

    def tangent_stiffness(self):
        """dF/dd [N/m] at the equilibrium overlap."""
        return float(self.slope(self.equilibrium_overlap()))

    def secant_stiffness(self):
        """Secant stiffness [N/m] from equilibrium (F = 0) to pull-off."""
        deq = self.equilibrium_overlap()
        dpo, fpo = self.pull_off()
        return fpo / (deq - dpo)

    def summary(self):
        """Dict of the characteristic values (SI), e.g. for tables."""
        dpo, fpo = self.pull_off()
        return {
            "variant": self.variant,
            "gamma": self.gamma,
            "equilibrium_overlap": self.equilibrium_overlap(),
            "pull_off_overlap": dpo,
            "pull_off_force": fpo,
            "tangent_stiffness": self.tangent_stiffness(),
            "secant_stiffness": self.secant_stiffness(),
        }


def gamma_for_overlap(r, E, nu, variant, max_ratio) -> float:
    """Largest gamma [J/m^3] for which two equal spheres (radius r [m], E [Pa], nu) have an equilibrium overlap
    of at most ``max_ratio`` r (bisection over 1 .. 1e16 J/m^3)."""
    target = max_ratio * r
    lo, hi = 1.0, 1e16
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        deq = PairLaw(r, r, E, nu, E, nu, mid, variant).equilibrium_overlap()
        if deq > 0 and deq <= target:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1 + 1e-12:
            break
    return lo
