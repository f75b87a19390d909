"""Bed statistics in O(N log N): N, packing fraction, coordination, fabric, contact forces, height and energy."""

from __future__ import annotations

import math

import numpy as np

from demwf.physics.contacts import box_contacts

#: the summary keys of :func:`bed_statistics` a bed experiment shows, with their units (pour, flatten-bed)
SHOWN = (
    ("n_particles", ""),
    ("packing_fraction", ""),
    ("coordination", ""),
    ("fabric_anisotropy", ""),
    ("force_cv", ""),
    ("force_p90", ""),
    ("bed_height", "m"),
    ("kinetic_energy", "J"),
    ("max_speed", "m/s"),
)


def bed_statistics(position, radius, mass, velocity, omega, box_lo, box_hi, periodic, floor: float | None = None,
                   bins_per_radius: int = 2) -> dict:
    """Summary of a bed resting on a floor (z up), in O(N log N).

    Parameters
    ----------
    position, velocity, omega : (N, 3) arrays
        State [m], [m/s], [rad/s].
    radius, mass : (N,) arrays
        [m], [kg].
    box_lo, box_hi, periodic :
        The scene's box; its x-y extent is the bed's cross-section.
    floor : float, optional
        Floor height [m]; default the lowest sphere bottom.

    Returns
    -------
    dict
        ``n_particles``; ``bed_height`` [m] above the floor: where the
        horizontally averaged solid fraction, in slabs of r/``bins_per_radius``,
        falls below half its bulk value; ``packing_fraction``: the solid
        fraction between 0.25 and 0.75 of that height (exact sphere-slab
        volumes); ``coordination``: particle-particle contacts
        (centre distance < r_i + r_j, periodic images included) per particle;
        ``fabric_anisotropy``, ``force_cv`` and ``force_p90`` over the same
        contacts (see :func:`contact_fabric`);
        ``kinetic_energy`` [J], translational plus rotational (solid spheres);
        ``max_speed`` [m/s].
    """
    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    lo, hi = np.asarray(box_lo, float), np.asarray(box_hi, float)
    per = np.asarray(periodic, bool)
    n = len(x)
    z0 = float((x[:, 2] - r).min()) if floor is None else float(floor)
    area = float(np.prod((hi - lo)[:2]))
    # solid-fraction profile from exact sphere-slab intersections, O(N * slabs per sphere)
    dz = float(r.min()) / bins_per_radius
    top = float((x[:, 2] + r).max())
    edges = z0 + dz * np.arange(int(math.ceil((top - z0) / dz)) + 2)
    vol = np.zeros(len(edges) - 1)
    span = int(math.ceil(2 * r.max() / dz)) + 2
    first = np.floor((x[:, 2] - r - z0) / dz).astype(int)
    for k in range(span):
        b = first + k
        ok = (b >= 0) & (b < len(vol))
        za, zb = edges[np.clip(b, 0, len(edges) - 1)], edges[np.clip(b + 1, 0, len(edges) - 1)]
        v = _cap_volume(x[:, 2], r, zb) - _cap_volume(x[:, 2], r, za)
        np.add.at(vol, b[ok], v[ok])
    phi_z = vol / (area * dz)
    centre = (edges[:-1] + edges[1:]) / 2 - z0
    # bulk: slabs more than 2 r above the floor up to 4 r below the top; height: phi falls below half of it
    core = (centre > 2 * r.max()) & (centre < (top - z0) - 4 * r.max())
    bulk0 = float(np.median(phi_z[core])) if core.any() else float(phi_z.max())
    above = np.nonzero(phi_z >= 0.5 * bulk0)[0]
    if len(above) and above[-1] + 1 < len(phi_z):
        k = above[-1]  # interpolate the half-bulk crossing between slab centres k and k + 1
        h = float(centre[k] + dz * (phi_z[k] - 0.5 * bulk0) / (phi_z[k] - phi_z[k + 1]))
    else:
        h = float(centre[above[-1]] + dz / 2) if len(above) else 0.0
    mid = (centre > 0.25 * h) & (centre < 0.75 * h)
    phi = float(vol[mid].sum() / (area * dz * mid.sum())) if mid.any() else math.nan
    pairs, d, overlap = box_contacts(x, r, lo, hi, per)
    m = np.asarray(mass, float)
    v = np.asarray(velocity, float)
    w = np.asarray(omega, float)
    ke = 0.5 * float((m * (v * v).sum(1)).sum()) + 0.5 * float((0.4 * m * r * r * (w * w).sum(1)).sum())
    out = {"n_particles": n, "packing_fraction": phi, "coordination": 2.0 * len(pairs) / n}
    zmid = x[pairs[:, 0], 2] + 0.5 * d[:, 2]
    out.update(contact_fabric(d, overlap, r[pairs[:, 0]], r[pairs[:, 1]], zmid, 4.0 * float(r.max())))
    out.update(bed_height=h, kinetic_energy=ke, max_speed=float(np.sqrt((v * v).sum(1)).max()))
    return out


def contact_fabric(d, overlap, ri, rj, z, slab: float) -> dict:
    """The contact network's fabric anisotropy about the vertical and the spread of its normal forces.

    Parameters
    ----------
    d : (M, 3) array
        Centre vectors of the touching pairs [m].
    overlap : (M,) array
        Their overlaps [m].
    ri, rj : (M,) arrays
        Their radii [m].
    z : (M,) array
        Heights of the contact points [m].
    slab : float
        Thickness [m] of the horizontal slabs over which forces are normalised.

    Returns
    -------
    dict
        ``fabric_anisotropy`` a_c = 5 (F_zz - (F_xx + F_yy) / 2), from the fabric tensor
        F = <n n> of the contact normals: the coefficient of the second-order density of normals
        E(n) = (1 + a_c (3 cos^2 theta - 1) / 2) / (4 pi) about z (Rothenburg and Bathurst, Geotechnique
        39 (1989) 601, in its 3D form), 0 for an isotropic network, positive when contacts point
        up more often than sideways.
        ``force_cv`` and ``force_p90``: the coefficient of variation and the 90th percentile of the
        contacts' Hertz normal forces, each divided by the mean force of its slab (the weight above makes
        forces grow with depth; this is the local distribution P(f / <f>)). For one material the Hertz
        force is proportional to sqrt(R*) overlap^(3/2) (Hertz 1882), so the spread needs no material
        constants.
        NaN without contacts.
    """
    if not len(overlap):
        return {"fabric_anisotropy": math.nan, "force_cv": math.nan, "force_p90": math.nan}
    n = d / np.linalg.norm(d, axis=1)[:, None]
    F = (n * n).mean(0)  # the fabric tensor's diagonal: F_xx, F_yy, F_zz
    f = np.sqrt(ri * rj / (ri + rj)) * overlap**1.5
    k = np.floor((z - z.min()) / slab).astype(np.int64)
    mean = np.bincount(k, f) / np.maximum(np.bincount(k), 1)
    g = f / mean[k]
    return {"fabric_anisotropy": float(5.0 * (F[2] - 0.5 * (F[0] + F[1]))),
            "force_cv": float(g.std()), "force_p90": float(np.percentile(g, 90))}


def _cap_volume(zc, r, zcut):
    """Volume of the part of each sphere (centre height zc, radius r) below the plane z = zcut."""
    h = np.clip(zcut - (zc - r), 0.0, 2.0 * r)
    return math.pi * h * h * (3.0 * r - h) / 3.0
