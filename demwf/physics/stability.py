"""The explicit time-step limit of a packing from its linearised contacts (not from the Rayleigh rule).

The Rayleigh step ``T_R`` (demwf.physics.analytic.rayleigh_timestep) is a wave-speed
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
normal (demwf.physics.analytic), is assembled like the stiffness; each of the
stiffest ``modes`` gets its damping ratio ``zeta = phi' C phi / (2 omega)``
(mass-normalised mode ``phi``), and ``dt_damped`` is the smallest of their
limits.  The estimate is linear: sliding, rolling resistance and contacts
that open are left out.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.physics import analytic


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
        Cohesion area variant (demwf.physics.analytic.AREA_VARIANTS).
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

    from demwf.physics.contacts import contacts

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
    K = _assemble(n, i, j, nrm, r[i], r[j], kn, kt)
    # the contact damping of LIGGGHTS' hertz model, along and across the normal
    C = _assemble(n, i, j, nrm, r[i], r[j], analytic.normal_damping_coefficient(d, Es, Rs, ms, restitution),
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


def bond_critical_step(scene, modes: int = 12) -> dict:
    """``2 / omega_max`` of a scene's intact bonds (demwf.scene.bonds), linearised at the bonded state.

    Each bond contributes its axial and shear springs ``k_n, k_t`` on the displacement of the two material
    points at the contact point (at ``r_i / (r_i + r_j)`` of the bond length from i) and its twisting and
    bending springs ``k_tw, k_b`` on the relative rotation: the tangent stiffness of both the incremental
    and the objective law at the bonded state (the harmonic law: ``k_n`` alone).  Particles held by a
    prescribed motion at the start lose their degrees of freedom (a clamp).  Contacts are left out
    (:func:`critical_step` has them).  Returns ``omega_max`` [rad/s], ``dt_critical`` [s], ``rayleigh_step``
    [s] and ``dt_critical_over_rayleigh`` [-].
    """
    from scipy import sparse
    from scipy.sparse.linalg import eigsh

    P, B, bm = scene.particles, scene.bonds, scene.bond_model
    tr = scene.rayleigh_step
    intact = B.broken == 0 if B is not None else np.zeros(0, bool)
    if B is None or not intact.any():
        return {"omega_max": 0.0, "dt_critical": math.inf, "rayleigh_step": tr, "dt_critical_over_rayleigh": math.inf}
    row = {int(v): k for k, v in enumerate(P.id)}
    i = np.array([row[int(v)] for v in B.i[intact]])
    j = np.array([row[int(v)] for v in B.j[intact]])
    n = len(P)
    dx = P.position[j] - P.position[i]
    L = np.linalg.norm(dx, axis=1)
    nrm = dx / L[:, None]
    r = P.radius
    li = L * r[i] / (r[i] + r[j])
    k = bm.stiffnesses()
    one = np.ones(len(i))
    K = (_assemble(n, i, j, nrm, li, L - li, k["axial"] * one, k["shear"] * one)
         + _assemble_rotation(n, i, j, nrm, k["twisting"] * one, k["bending"] * one))
    m = scene.masses
    inertia = 0.4 * m * r * r
    free = np.ones(n, bool)
    for g in P.group_names:
        if scene.motion_of(g, 0).kind != "free":
            free &= ~P.group_of(g)
    keep = np.repeat(free, 6)
    s = 1.0 / np.sqrt(np.column_stack([m, m, m, inertia, inertia, inertia]).ravel())
    S = sparse.diags(s[keep])
    A = S @ K[keep][:, keep] @ S
    nd = int(keep.sum())
    if nd <= 2 * modes + 2:
        lam = np.linalg.eigvalsh(A.toarray())
    else:
        lam = eigsh(A, k=min(modes, nd - 2), which="LA", tol=1e-10, return_eigenvectors=False)
    w = float(np.sqrt(max(lam.max(), 0.0)))
    dt = 2.0 / w if w > 0 else math.inf
    return {"omega_max": w, "dt_critical": dt, "rayleigh_step": tr, "dt_critical_over_rayleigh": dt / tr}


def _assemble_rotation(n, i, j, nrm, ctw, cb):
    """The 6N x 6N matrix of rotational springs ``ctw`` about the normal and ``cb`` across it [N m/rad] acting
    on the relative rotation ``th_j - th_i``."""
    from scipy import sparse

    nn = nrm[:, :, None] * nrm[:, None, :]
    Kr = ctw[:, None, None] * nn + cb[:, None, None] * (np.eye(3) - nn)
    blocks = ((6 * i + 3, -1.0), (6 * j + 3, 1.0))
    rows, cols, vals = [], [], []
    a3 = np.arange(3)
    for da, sa in blocks:
        for db, sb in blocks:
            rows.append((da[:, None, None] + a3[None, :, None]).repeat(3, 2).ravel())
            cols.append((db[:, None, None] + a3[None, None, :]).repeat(3, 1).ravel())
            vals.append((sa * sb * Kr).ravel())
    return sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(6 * n, 6 * n)).tocsr()


def _assemble(n, i, j, nrm, ai, aj, cn, ct):
    """The 6N x 6N matrix of springs (or dashpots) with coefficient ``cn`` along the normal and ``ct`` across
    it (stiffness [N/m] or damping [N s/m]) acting on the displacement of the two material points at the
    contact point, ``ai`` from i and ``aj`` from j along the normal [m]:
    ``u_c = u_j - u_i + [a_i n]x th_i + [a_j n]x th_j``."""
    from scipy import sparse

    nn = nrm[:, :, None] * nrm[:, None, :]
    Kc = cn[:, None, None] * nn + ct[:, None, None] * (np.eye(3) - nn)
    eye = np.broadcast_to(np.eye(3), (len(i), 3, 3))
    blocks = (-eye, _skew(ai[:, None] * nrm), eye, _skew(aj[:, None] * nrm))  # u_c = B q, B = [-I, S_i, I, S_j]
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


def time_step_limit(scene, expected: float = math.inf) -> dict:
    """``2 / omega_max`` [s] of the stiffest linearised interaction present at the scene's start: its bonds
    (demwf.physics.stability.bond_critical_step) and its touching contacts (critical_step, when the particles are of
    one material, with the contact damping: ``dt_damped``), or ``expected`` [s], the limit of an interaction
    still to come (Experiment.critical_step), and which one sets it."""
    out = {"rayleigh_step": scene.rayleigh_step, "bonds": math.inf, "contacts": math.inf, "expected": expected}
    if scene.bonds is not None and len(scene.bonds):
        out["bonds"] = bond_critical_step(scene)["dt_critical"]
    P = scene.particles
    types = np.unique(P.type)
    if len(types) == 1 and len(P) > 1:  # the particles of one material (tools may have others)
        t = int(types[0]) - 1
        m = scene.materials[t]
        it = scene.interactions
        g = it.cohesion_energy_density[t][t] if it.cohesion_energy_density else 0.0
        c = critical_step(P.position, P.radius, m.density, m.E, m.poisson, g if scene.contact.cohesion != "none"
                          else 0.0, scene.contact.cohesion if scene.contact.cohesion != "none" else "sjkr2",
                          it.restitution[t][t])
        out["contacts"] = c["dt_damped"]
    kinds = ("bonds", "contacts", "expected")
    out["set_by"] = min(kinds, key=lambda k: out[k])
    out["dt_critical"] = out[out["set_by"]]
    return out
