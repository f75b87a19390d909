"""The explicit time-step limit of a packing from its linearised contacts (not from the Rayleigh rule).

The Rayleigh step ``T_R`` (demwf.analytic.rayleigh_timestep) is a wave-speed
estimate for spheres that barely touch.  A cohesive packing sits at a deep
overlap, where a Hertz contact is much stiffer: the limit that matters is
``2 / omega_max`` of the packing's stiffest vibration mode.  This module
builds the packing's stiffness matrix from its contacts, each linearised at
its actual overlap ``d`` (the normal tangent stiffness of Hertz less the
cohesion's, ``2 E* sqrt(R* d) - gamma dA/dd``, and the no-slip Mindlin
stiffness ``8 G* sqrt(R* d)`` across the normal), with translations and
rotations of every sphere (6 degrees of freedom; a tangential spring turns
the spheres, and those modes are the stiffest), and finds ``omega_max`` by
a sparse eigen-solver.

Velocity Verlet is stable for an undamped linear mode when ``omega dt < 2``;
with a viscous damping ratio ``zeta`` acting on the half-step velocity (as
both engines apply the contact damping) the limit falls to
``(2 / omega)(sqrt(1 + zeta^2) - zeta)``.  The contact damping of LIGGGHTS'
Hertz model, ``gamma = 2 sqrt(5/6) |beta(e)| sqrt(S m*)`` along and across the
normal (demwf.analytic), is assembled like the stiffness; each of the
stiffest ``modes`` gets its damping ratio ``zeta = phi' C phi / (2 omega)``
(mass-normalised mode ``phi``), and ``dt_damped`` is the smallest of their
limits.  The estimate is linear: sliding, rolling resistance and contacts
that open are left out.
"""

from __future__ import annotations

import math

import numpy as np

from . import analytic


def _skew(a):
    """(M, 3, 3) cross-product matrices [a]_x of (M, 3) vectors a."""
    z = np.zeros(len(a))
    return np.stack([np.stack([z, -a[:, 2], a[:, 1]], -1), np.stack([a[:, 2], z, -a[:, 0]], -1),
                     np.stack([-a[:, 1], a[:, 0], z], -1)], 1)


def critical_step(position, radius, density: float, youngs: float, poisson: float, gamma: float = 0.0,
                  variant: str = "sjkr2", restitution: float = 1.0, pairs=None, modes: int = 24) -> dict:
    """``2 / omega_max`` of a packing of spheres of one material, linearised at its current overlaps.

    Parameters
    ----------
    position : (N, 3) array
        Sphere centres [m].
    radius : (N,) array
        Radii [m].
    density : float
        Density [kg/m^3].
    youngs, poisson : float
        Young's modulus [Pa] and Poisson ratio [-] of every sphere.
    gamma : float
        Cohesion energy density [J/m^3] (0: none).
    variant : str
        Cohesion area variant (demwf.analytic.AREA_VARIANTS).
    restitution : float
        Coefficient of restitution [-] (for the damped estimate).
    pairs : (M, 2) int array, optional
        The touching pairs (default: every pair closer than the sum of radii).
    modes : int
        The number of the stiffest modes whose damping ratios are checked for ``dt_damped``.

    Returns
    -------
    dict
        ``omega_max`` [rad/s], ``dt_critical`` = 2/omega_max [s], ``dt_damped`` [s] (see the module
        docstring), ``damping_ratio`` [-], ``contacts``, ``mean_overlap`` [m], ``max_normal_stiffness`` and
        ``max_tangential_stiffness`` [N/m], ``rayleigh_step`` [s] of the smallest sphere, and
        ``dt_critical_over_rayleigh`` [-].
    """
    from scipy import sparse
    from scipy.sparse.linalg import eigsh

    from .analysis.bending import contacts

    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    n = len(x)
    ij = contacts(x, r) if pairs is None else np.asarray(pairs, int).reshape(-1, 2)
    if not len(ij):
        return {"omega_max": 0.0, "dt_critical": math.inf, "dt_damped": math.inf, "damping_ratio": 0.0,
                "contacts": 0}
    i, j = ij[:, 0], ij[:, 1]
    dx = x[j] - x[i]
    D = np.linalg.norm(dx, axis=1)
    nrm = dx / D[:, None]
    d = r[i] + r[j] - D
    Rs = r[i] * r[j] / (r[i] + r[j])
    Es = analytic.effective_youngs(youngs, poisson, youngs, poisson)
    Gs = analytic.effective_shear(youngs, poisson, youngs, poisson)
    kn = analytic.hertz_stiffness(d, Es, Rs)
    if gamma:  # the area laws take scalar radii: one call per pair of radii present
        key = np.stack([np.minimum(r[i], r[j]), np.maximum(r[i], r[j])], 1)
        for ra, rb in np.unique(key, axis=0):
            sel = (key[:, 0] == ra) & (key[:, 1] == rb)
            kn[sel] -= gamma * analytic.cohesion_area_slope(d[sel], float(ra), float(rb), variant)
    kt = analytic.mindlin_stiffness(d, Gs, Rs)
    m = analytic.sphere_mass(r, density)
    ms = m[i] * m[j] / (m[i] + m[j])
    K = _assemble(n, i, j, nrm, r, kn, kt)
    # the contact damping of LIGGGHTS' hertz model, along and across the normal
    C = _assemble(n, i, j, nrm, r, analytic.normal_damping_coefficient(d, Es, Rs, ms, restitution),
                  analytic.tangential_damping_coefficient(d, Gs, Rs, ms, restitution))
    inertia = 0.4 * m * r * r
    s = 1.0 / np.sqrt(np.column_stack([m, m, m, inertia, inertia, inertia]).ravel())
    S = sparse.diags(s)
    A = S @ K @ S
    k = min(modes, 6 * n - 2)
    lam, phi = eigsh(A, k=k, which="LA", tol=1e-10)
    omega = np.sqrt(np.maximum(lam, 0.0))
    zeta = np.einsum("ik,ik->k", phi, (S @ C @ S) @ phi) / (2.0 * np.maximum(omega, 1e-300))
    limit = 2.0 / omega * (np.sqrt(1.0 + zeta**2) - zeta)  # velocity Verlet, damping on the half-step velocity
    top = int(np.argmax(omega))
    dt = 2.0 / omega[top]
    worst = int(np.argmin(limit))
    tr = analytic.rayleigh_timestep(float(r.min()), density, youngs / (2 * (1 + poisson)), poisson)
    return {"omega_max": float(omega[top]), "dt_critical": dt, "dt_damped": float(limit[worst]),
            "damping_ratio": float(zeta[worst]), "contacts": int(len(d)), "mean_overlap": float(d.mean()),
            "max_normal_stiffness": float(kn.max()), "max_tangential_stiffness": float(kt.max()),
            "rayleigh_step": tr, "dt_critical_over_rayleigh": dt / tr, "dt_damped_over_rayleigh": float(limit[worst]) / tr}


def _assemble(n, i, j, nrm, r, cn, ct):
    """The 6N x 6N matrix of contacts with coefficient ``cn`` along the normal and ``ct`` across it (stiffness
    [N/m] or damping [N s/m]) acting on the contact-point displacement
    ``u_c = u_j - u_i + [r_i n]x th_i + [r_j n]x th_j``."""
    from scipy import sparse

    nn = nrm[:, :, None] * nrm[:, None, :]
    Kc = cn[:, None, None] * nn + ct[:, None, None] * (np.eye(3) - nn)
    eye = np.broadcast_to(np.eye(3), (len(i), 3, 3))
    blocks = (-eye, _skew(r[i, None] * nrm), eye, _skew(r[j, None] * nrm))  # u_c = B q, B = [-I, S_i, I, S_j]
    dof0 = (6 * i, 6 * i + 3, 6 * j, 6 * j + 3)
    rows, cols, vals = [], [], []
    a3 = np.arange(3)
    for Ba, da in zip(blocks, dof0):
        BaT_K = np.einsum("mki,mkl->mil", Ba, Kc)
        for Bb, db in zip(blocks, dof0):
            rows.append((da[:, None, None] + a3[None, :, None]).repeat(3, 2).ravel())
            cols.append((db[:, None, None] + a3[None, None, :]).repeat(3, 1).ravel())
            vals.append(np.einsum("mil,mlj->mij", BaT_K, Bb).ravel())
    return sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(6 * n, 6 * n)).tocsr()
