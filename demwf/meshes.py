"""Triangle meshes of tools (planes, cylinders): geometry, STL files, swept extents.

A mesh is built in *local* coordinates around the wall's ``point`` and placed
by LIGGGHTS' ``fix mesh/surface ... move`` with the exact (double) offset:
STL stores float32, and a plane through the local origin keeps its normal
coordinate exactly 0, so a flat plate sits exactly where the scene puts it.

* plane: the convex polygon where the plane cuts the box, shrunk towards its
  centre by ``INSET`` of the box size so it lies strictly inside the box,
  split into a fan of triangles;
* cylinder: the lateral surface of a finite cylinder (no end caps) made of
  ``ceil(360 / facet_angle)`` flat facets, each two triangles spanning the
  length; the vertices lie on the true surface, so a facet's middle lies
  ``R (1 - cos(dtheta / 2))`` (the sagitta) inside it.  What faceting does to
  contact forces is measured in docs/tools.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: how far a plane's polygon is pulled inside the box, relative to the box size
INSET = 1e-7


def _basis(d):
    """Two unit vectors completing the unit vector ``d`` to a right-handed frame."""
    d = np.asarray(d, float)
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(d, a)
    u /= np.linalg.norm(u)
    return u, np.cross(d, u)


def plane_polygon(point, normal, lo, hi) -> np.ndarray:
    """Vertices (k, 3), in order, of the polygon where the plane (point, normal) cuts the box lo-hi."""
    p, n = np.asarray(point, float), np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
    s = (corners - p) @ n
    pts = []
    for a in range(8):
        for b in range(a + 1, 8):
            if bin(a ^ b).count("1") != 1:
                continue  # not a box edge
            if s[a] == 0:
                pts.append(corners[a])
            if (s[a] < 0 < s[b]) or (s[b] < 0 < s[a]):
                t = s[a] / (s[a] - s[b])
                pts.append(corners[a] + t * (corners[b] - corners[a]))
    if len(pts) < 3:
        raise ValueError("the plane does not cut the box")
    pts = np.unique(np.round(np.array(pts), 15), axis=0)
    c = pts.mean(axis=0)
    u, v = _basis(n)
    ang = np.arctan2((pts - c) @ v, (pts - c) @ u)
    pts = pts[np.argsort(ang)]
    return c + (pts - c) * (1.0 - INSET * np.max(hi - lo) / max(np.max(np.linalg.norm(pts - c, axis=1)), 1e-300))


def wall_triangles(wall, lo, hi) -> np.ndarray:
    """Triangles (m, 3, 3) of ``wall`` in local coordinates (relative to ``wall.point``) [m]."""
    d = np.array(wall.unit_direction)
    p = np.array(wall.point, float)
    if wall.kind == "plane":
        poly = plane_polygon(p, d, lo, hi) - p
        # project onto the plane through the local origin: the normal coordinate is exactly 0
        u, v = _basis(d)
        poly2 = np.column_stack([poly @ u, poly @ v])
        c = poly2.mean(axis=0)
        tris = [(c, poly2[i], poly2[(i + 1) % len(poly2)]) for i in range(len(poly2))]
        t = np.array(tris)  # (m, 3, 2) in the (u, v) frame
        out = t[..., :1] * u + t[..., 1:2] * v
        if abs(d[2]) == 1.0 or abs(d[1]) == 1.0 or abs(d[0]) == 1.0:  # axis-aligned: exact zero normal coordinate
            k = int(np.argmax(np.abs(d)))
            out[..., k] = 0.0
        return out
    R, L = wall.radius, wall.length
    nf = int(math.ceil(360.0 / wall.facet_angle - 1e-9))
    th = np.linspace(0.0, 2.0 * math.pi, nf + 1)
    u, v = _basis(d)
    ring = R * (np.cos(th)[:, None] * u + np.sin(th)[:, None] * v)
    a, b = -0.5 * L * d, 0.5 * L * d
    tris = []
    for i in range(nf):
        p0, p1 = ring[i], ring[i + 1]
        tris.append((p0 + a, p1 + a, p1 + b))
        tris.append((p0 + a, p1 + b, p0 + b))
    return np.array(tris)


def write_stl(triangles, path) -> Path:
    """Write ``triangles`` (m, 3, 3) [m] as an ASCII STL file (numpy-stl; float32 vertices)."""
    from stl import Mode, mesh

    m = mesh.Mesh(np.zeros(len(triangles), dtype=mesh.Mesh.dtype))
    m.vectors[:] = triangles
    m.update_normals()
    m.save(str(path), mode=Mode.ASCII)
    return Path(path)


def swept_extent(wall, lo, hi, positions) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box [m] of the wall's mesh over the given reference-point ``positions`` (k, 3)."""
    t = wall_triangles(wall, lo, hi).reshape(-1, 3)
    pos = np.asarray(positions, float)
    return (t.min(axis=0) + pos.min(axis=0), t.max(axis=0) + pos.max(axis=0))
