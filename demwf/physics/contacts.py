"""Which spheres touch: contact pairs and counts from positions and radii, periodic sides included, O(N log N).

Pure geometry (scipy's cKDTree): the contact laws' stiffness (demwf.physics.stability), the bed statistics
(demwf.specimens.statistics) and the bending analyses (demwf.analysis.bending) all take their pairs from here.
"""

from __future__ import annotations

import numpy as np


def separation(xi, xj, period_y):
    """Centre vectors xj - xi [m], with the minimum image along y when the beam is periodic in y."""
    d = xj - xi
    if period_y:
        d[:, 1] -= period_y * np.round(d[:, 1] / period_y)
    return d


def contacts(position, radius, margin: float = 0.0, period_y: float | None = None) -> np.ndarray:
    """(M, 2) index pairs i < j of spheres whose centre distance is below ``r_i + r_j + margin`` [m]
    (across the boundary too when the beam is periodic along y with period ``period_y`` [m])."""
    from scipy.spatial import cKDTree

    x = np.asarray(position, float)
    r = np.asarray(radius, float)
    if period_y:
        big = 4.0 * float(np.ptp(x) + 10 * r.max()) + 1.0
        xt = np.column_stack([x[:, 0] - x[:, 0].min(), np.mod(x[:, 1], period_y), x[:, 2] - x[:, 2].min()])
        tree = cKDTree(xt, boxsize=[big, period_y, big])
    else:
        tree = cKDTree(x)
    pairs = tree.query_pairs(2.0 * float(r.max()) + margin, output_type="ndarray")
    if not len(pairs):
        return np.zeros((0, 2), np.int64)
    dist = np.linalg.norm(separation(x[pairs[:, 0]], x[pairs[:, 1]], period_y), axis=1)
    return pairs[dist < r[pairs[:, 0]] + r[pairs[:, 1]] + margin]


def box_contacts(x, r, lo, hi, periodic):
    """Touching pairs in a box (centre distance < r_i + r_j, periodic images included), O(N log N).

    Returns
    -------
    pairs : (M, 2) int array
        Index pairs i < j.
    d : (M, 3) array
        Minimum-image centre vectors x_j - x_i [m].
    overlap : (M,) array
        r_i + r_j - |d| [m], positive.
    """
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
        return np.zeros((0, 2), np.int64), np.zeros((0, 3)), np.zeros(0)
    d = y[pairs[:, 1]] - y[pairs[:, 0]]
    d = np.where(per, d - np.round(d / size) * size, d)
    overlap = r[pairs[:, 0]] + r[pairs[:, 1]] - np.sqrt((d * d).sum(1))
    keep = overlap > 0
    return pairs[keep], d[keep], overlap[keep]


def count_contacts(x, r, lo, hi, periodic) -> int:
    """Number of touching pairs (centre distance < r_i + r_j, periodic images included), O(N log N)."""
    return len(box_contacts(x, r, lo, hi, periodic)[0])
