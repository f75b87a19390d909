"""Particle recipes: tables built from a few numbers (``particles = {recipe = NAME, ...}`` in a scene file).

``lattice``
    A simple-cubic stack of ``nx x ny x nz`` spheres of radius ``radius`` [m]
    with centre spacing ``spacing`` [m] (default 2 r: touching), its lowest
    corner sphere centred at ``origin`` [m].
``loose_column``
    ``n`` spheres at random, non-overlapping positions filling the region
    ``lo``-``hi`` [m] at about ``fill`` solid fraction.  Each sphere sits in
    its own cell of a simple-cubic grid whose spacing gives that fraction and
    is displaced at random within it by at most what keeps a ``gap`` (relative
    to the diameter) to its neighbours, so no pair overlaps by construction,
    with no rejection loop (O(N)); a cKDTree check (O(N log N)) confirms it.
    The grid's order is shuffled before ids are given.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.errors import InputError
from demwf.physics.contacts import count_contacts
from demwf.scene.particles import ParticleTable


def _whole(v) -> bool:
    """A finite whole number (an int, or a float without a fraction)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and int(v) == v


def lattice(nx: int, ny: int, nz: int, radius: float, spacing: float | None = None, origin=(0.0, 0.0, 0.0),
            type: int = 1, group: str = "free") -> ParticleTable:
    """Simple-cubic stack of spheres (see the module docstring).

    Parameters
    ----------
    nx, ny, nz : int
        Spheres along x, y, z (>= 1).
    radius : float
        Sphere radius [m].
    spacing : float, optional
        Centre distance [m]; default ``2 radius`` (touching).  Less overlaps.
    origin : 3 floats
        Centre of the first sphere [m].
    """
    for name, v in (("nx", nx), ("ny", ny), ("nz", nz)):
        if not _whole(v) or v < 1:
            raise InputError(f"particles.{name} = {v}: allowed range [1, inf) (integers)")
    if nx * ny * nz > MAX_PARTICLES:
        raise InputError(f"particles.nx, ny, nz = {nx}, {ny}, {nz}: {nx * ny * nz:g} spheres; allowed up to "
                         f"{MAX_PARTICLES:g}")
    if not radius > 0:
        raise InputError(f"particles.radius = {radius}: allowed range (0, inf) m")
    a = 2.0 * radius if spacing is None else float(spacing)
    if not a > 0:
        raise InputError(f"particles.spacing = {spacing}: allowed range (0, inf) m")
    i, j, k = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    pos = np.stack([i, j, k], axis=-1).reshape(-1, 3) * a + np.asarray(origin, float)
    n = len(pos)
    return ParticleTable(np.arange(1, n + 1), np.full(n, type), np.full(n, float(radius)), pos,
                         group=np.full(n, group))


#: the most spheres a recipe makes (a larger table needs more memory than a workstation has: 1e7 spheres are
#: about 2 GB of state)
MAX_PARTICLES = 10**7

#: the sparsest loose column [-]: spheres about 160 radii apart; sparser grids are refused
FILL_MIN = 1e-6


def loose_column(n: int, radius: float, lo, hi, fill: float = 0.25, seed: int = 1, gap: float = 0.01,
                 radius_max: float | None = None, periodic=(False, False, False), type: int = 1,
                 group: str = "free") -> ParticleTable:
    """``n`` non-overlapping spheres at random in the box ``lo``-``hi`` [m] (see the module docstring).

    Parameters
    ----------
    n : int
        Number of spheres.
    radius : float
        Radius [m]; with ``radius_max`` the radii are uniform in [radius, radius_max].
    lo, hi : 3 floats
        Corners of the region that holds the centres and the spheres [m]; the
        column grows upward (z) from ``lo`` as far as ``n`` needs, up to ``hi``.
    fill : float
        Target solid fraction of the column, (0, 0.45].
    seed : int
        Random seed.
    gap : float
        Smallest surface gap as a fraction of the largest diameter.
    periodic : 3 bools
        Axes (x, y) along which the region is periodic: the grid then keeps
        its spacing across the boundary (z is never periodic here).
    """
    if not _whole(n) or not 1 <= n <= MAX_PARTICLES:
        raise InputError(f"particles.n = {n}: allowed range [1, {MAX_PARTICLES:g}] (integers)")
    if not FILL_MIN <= fill <= 0.45:  # below FILL_MIN the grid is so sparse that positions lose their digits
        raise InputError(f"particles.fill = {fill}: allowed range [{FILL_MIN:g}, 0.45] (solid fraction of the loose "
                         "column)")
    rmax = float(radius_max if radius_max is not None else radius)
    if not 0 < radius <= rmax:
        raise InputError(f"particles.radius = {radius}: allowed range (0, radius_max] m")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
        raise InputError("particles.lo/hi: expected two corners (x, y, z) [m] with hi > lo on every axis")
    rng = np.random.default_rng(seed)
    # grid spacing giving the target fill with the mean sphere volume
    rmean3 = (rmax**4 - radius**4) / (4 * (rmax - radius)) if rmax > radius else radius**3
    a = (4.0 / 3.0 * math.pi * rmean3 / fill) ** (1.0 / 3.0)
    a = max(a, 2.0 * rmax * (1.0 + gap) * 1.000001)
    per = np.asarray(periodic, bool)
    sites = np.prod([(hi[k] - lo[k]) / a + 1 for k in range(2)])
    if not sites <= 10 * n + 1e5:  # (also NaN) a region this wide is a sparse floor, not a column
        raise InputError(f"particles.lo/hi: the region is {hi[0] - lo[0]:g} x {hi[1] - lo[1]:g} m wide, "
                         f"{sites:.3g} grid sites per layer for {n} spheres at fill {fill:g}: not a column; "
                         "narrow the region or raise n")
    ax, step = [], []
    for k in range(2):
        L = hi[k] - lo[k]
        if per[k]:  # evenly spaced around the period: the images keep the same spacing
            c = max(1, int(L // a))
            step.append(L / c)
            ax.append(lo[k] + (np.arange(c) + 0.5) * step[-1])
        else:
            span = L - 2.0 * rmax
            if span < 0:
                raise InputError(f"particles.lo/hi: the region is narrower than one sphere (diameter {2 * rmax:g} m)")
            c = int(span // a) + 1
            step.append(span / (c - 1) if c > 1 else math.inf)
            ax.append(lo[k] + rmax + np.arange(c) * (step[-1] if c > 1 else 0.0))
    step.append(a)
    per_layer = len(ax[0]) * len(ax[1])
    layers = -(-int(n) // per_layer)
    height = 2 * rmax + (layers - 1) * a
    if lo[2] + height > hi[2] * (1 + 1e-12) + 1e-300:
        raise InputError(f"particles: {n} spheres at fill {fill:g} need a column {height:g} m high; "
                         f"the region is {hi[2] - lo[2]:g} m high (raise hi or fill)")
    gx, gy, gz = np.meshgrid(ax[0], ax[1], lo[2] + rmax + np.arange(layers) * a, indexing="ij")
    cellpos = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3)
    pos = cellpos[rng.permutation(len(cellpos))[: int(n)]]
    # room to move within a cell: neighbours stay 2 r_max (1 + gap) apart along at least one axis
    room = np.array([0.5 * (st - 2.0 * rmax * (1.0 + gap)) if math.isfinite(st) else 0.0 for st in step])
    pos = pos + rng.uniform(-1.0, 1.0, size=pos.shape) * np.maximum(room, 0.0)
    for k in range(3):
        if not (k < 2 and per[k]):
            pos[:, k] = np.clip(pos[:, k], lo[k] + rmax, hi[k] - rmax)
    radii = np.full(int(n), float(radius)) if rmax == radius else rng.uniform(radius, rmax, int(n))
    table = ParticleTable(np.arange(1, int(n) + 1), np.full(int(n), type), radii, pos, group=np.full(int(n), group))
    if count_contacts(pos, radii, lo, hi, (per[0], per[1], False)) != 0:
        raise AssertionError("loose_column produced overlapping spheres")  # a bug, not bad input
    return table


RECIPES = {"lattice": lattice, "loose_column": loose_column}
