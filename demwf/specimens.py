"""Specimens: particle sets built by recipes, or the final state of a finished run.

Recipes (``particles = {recipe = NAME, ...}`` in a scene file, or the functions
below) return a :class:`~demwf.particles.ParticleTable`:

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

A *specimen* is a finished run whose final state (positions, velocities,
angular velocities; ids, types, radii and groups from its scene) starts
another scene: ``particles = {specimen = "runs/pour/<hash>"}`` or
``--set specimen=RUN_DIR``.  Contact history does not travel: LIGGGHTS'
``read_data`` cannot take it, so a continued run starts with zero tangential
and rolling history on both engines (see docs/specimens.md).

:func:`bed_statistics` summarises a bed in O(N log N): N, packing fraction,
mean coordination, bed height and kinetic energy.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .errors import InputError
from .particles import ParticleTable


# ------------------------------------------------------------------ recipes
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
        if int(v) != v or v < 1:
            raise InputError(f"particles.{name} = {v}: allowed range [1, inf) (integers)")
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
    if int(n) != n or n < 1:
        raise InputError(f"particles.n = {n}: allowed range [1, inf) (integers)")
    if not 0 < fill <= 0.45:
        raise InputError(f"particles.fill = {fill}: allowed range (0, 0.45] (solid fraction of the loose column)")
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


def from_source(spec: dict, base: Path) -> ParticleTable:
    """A particle table from a scene file's ``particles`` table: ``file``, ``recipe`` or ``specimen``."""
    keys = [k for k in ("file", "recipe", "specimen") if k in spec]
    if len(keys) != 1:
        raise InputError("particles: give exactly one of file = PATH, recipe = NAME, specimen = RUN_DIR "
                         f"(got {', '.join(sorted(spec)) or 'nothing'})")
    key = keys[0]
    if key == "file":
        if len(spec) > 1:
            raise InputError(f"particles: unknown field {sorted(set(spec) - {'file'})[0]!r} beside file")
        return ParticleTable.load(_resolve(spec["file"], base))
    if key == "specimen":
        if len(spec) > 1:
            raise InputError(f"particles: unknown field {sorted(set(spec) - {'specimen'})[0]!r} beside specimen")
        return from_run(_resolve(spec["specimen"], base))
    name = spec["recipe"]
    if name not in RECIPES:
        raise InputError(f"particles.recipe = {name!r}: allowed values {', '.join(RECIPES)}")
    args = {k: v for k, v in spec.items() if k != "recipe"}
    import inspect

    allowed = list(inspect.signature(RECIPES[name]).parameters)
    unknown = [k for k in args if k not in allowed]
    if unknown:
        raise InputError(f"particles: unknown parameter {unknown[0]!r} of recipe {name}; allowed: {', '.join(allowed)}")
    try:
        return RECIPES[name](**args)
    except TypeError as exc:
        raise InputError(f"particles (recipe {name}): {exc}") from None


def _resolve(path, base: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else Path(base) / p


def from_run(run_dir) -> ParticleTable:
    """The final state of a finished run as a particle table (ids, types, radii, groups from its scene)."""
    from .result import Result

    run_dir = Path(run_dir)
    try:
        res = Result(run_dir)
    except (FileNotFoundError, ValueError, OSError) as exc:
        raise InputError(f"specimen = {str(run_dir)!r}: not a finished run with a complete result ({exc})") from None
    return res.final_table()


def bonds_from_run(run_dir):
    """The bond table after a finished run (broken bonds flagged, the state carried on), or an InputError."""
    from .result import Result

    run_dir = Path(run_dir)
    try:
        table = Result(run_dir).bond_table(final=True)
    except (FileNotFoundError, ValueError, OSError) as exc:
        raise InputError(f"bonds.specimen = {str(run_dir)!r}: not a finished run with a complete result "
                         f"({exc})") from None
    if table is None:
        raise InputError(f"bonds.specimen = {str(run_dir)!r}: the run had no bonds")
    return table


def check_compatible(specimen_scene, materials, where="specimen") -> None:
    """Refuse a specimen whose first materials differ from ``materials`` (by E, nu, density)."""
    for k, (a, b) in enumerate(zip(specimen_scene.materials, materials)):
        if (abs(a.E - b.E) > 1e-12 * b.E or a.poisson != b.poisson or a.density != b.density):
            raise InputError(f"{where}: material {k + 1} differs (E {a.E:g} Pa, nu {a.poisson:g}, rho {a.density:g}) "
                             f"from this scene's (E {b.E:g} Pa, nu {b.poisson:g}, rho {b.density:g})")


# --------------------------------------------------------------- statistics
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
    contacts = count_contacts(x, r, lo, hi, per)
    m = np.asarray(mass, float)
    v = np.asarray(velocity, float)
    w = np.asarray(omega, float)
    ke = 0.5 * float((m * (v * v).sum(1)).sum()) + 0.5 * float((0.4 * m * r * r * (w * w).sum(1)).sum())
    return {"n_particles": n, "packing_fraction": phi, "coordination": 2.0 * contacts / n, "bed_height": h,
            "kinetic_energy": ke, "max_speed": float(np.sqrt((v * v).sum(1)).max())}


def count_contacts(x, r, lo, hi, periodic) -> int:
    """Number of touching pairs (centre distance < r_i + r_j, periodic images included), O(N log N)."""
    from scipy.spatial import cKDTree

    x = np.asarray(x, float)
    r = np.asarray(r, float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    per = np.asarray(periodic, bool)
    L = hi - lo
    # non-periodic axes: a box far larger than the data, so nothing wraps
    ext = np.ptp(x, axis=0) + 4 * r.max() + L
    size = np.where(per, L, 10.0 * ext)
    y = np.where(per, np.mod(x - lo, L), x - x.min(axis=0) + ext)
    y = np.where(per & (y >= L), 0.0, y)  # mod may round up to L
    pairs = cKDTree(y, boxsize=size).query_pairs(2.0 * r.max(), output_type="ndarray")
    if not len(pairs):
        return 0
    d = y[pairs[:, 0]] - y[pairs[:, 1]]
    d = np.where(per, d - np.round(d / size) * size, d)
    return int((np.sqrt((d * d).sum(1)) < r[pairs[:, 0]] + r[pairs[:, 1]]).sum())


def _cap_volume(zc, r, zcut):
    """Volume of the part of each sphere (centre height zc, radius r) below the plane z = zcut."""
    h = np.clip(zcut - (zc - r), 0.0, 2.0 * r)
    return math.pi * h * h * (3.0 * r - h) / 3.0
