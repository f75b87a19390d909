"""Triangle meshes of tools (planes, cylinders): geometry, STL files, swept extents.

A mesh is built in *local* coordinates around the wall's ``point`` and
written in absolute coordinates as ASCII STL at full double precision
(trimesh; numpy-stl stores float32, which tilts a plate by about 6e-8 rad
and moved the force of a tilted plate by 4e-5 relative): an axis-aligned
plate's vertices then lie exactly in the scene's plane.

* plane: the convex polygon where the plane cuts the box, shrunk towards its
  centre by ``INSET`` of the box size so it lies strictly inside the box,
  split into a fan of triangles; a plate that moves is cut by the part of the
  box it never leaves (the box shrunk by its displacements), so the moving
  mesh stays inside the box;
* cylinder: the lateral surface of a finite cylinder (no end caps) made of
  ``ceil(360 / facet_angle)`` flat facets around the axis, split along it
  into segments short enough that no triangle has an angle below
  ``MIN_ANGLE`` (LIGGGHTS 3.8.0 aborts on triangles whose smallest angle is
  below its ``curvature`` of 0.256 deg); the vertices lie on the true
  surface, so a facet's middle lies ``R (1 - cos(dtheta / 2))`` (the
  sagitta) inside it.  What faceting does to contact forces is measured in
  docs/reports/tools.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: how far a plane's polygon is pulled inside the box, relative to the box size
INSET = 1e-7
#: smallest angle of a cylinder's triangles [deg]: above LIGGGHTS' hard limit (its curvature, 0.256 deg) and
#: its soft limit (0.5 deg, 'will not parallelize well')
MIN_ANGLE = 0.6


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


def clip_region(lo, hi, path) -> tuple[np.ndarray, np.ndarray]:
    """The part of the box lo-hi that a body moved along ``path`` (reference points (k, 3)) never leaves."""
    path = np.asarray(path, float)
    d = path - path[0]
    return np.asarray(lo, float) - np.minimum(0.0, d.min(axis=0)), np.asarray(hi, float) - np.maximum(0.0, d.max(axis=0))


def wall_triangles(wall, lo, hi, path=None) -> np.ndarray:
    """Triangles (m, 3, 3) of ``wall`` in local coordinates (relative to ``wall.point``) [m].

    ``path`` (reference points (k, 3) over the run) shrinks a plane's polygon
    to the region the moving plate never leaves (see :func:`clip_region`).
    """
    d = np.array(wall.unit_direction)
    p = np.array(wall.point, float)
    if wall.kind == "plane":
        if path is not None:
            lo, hi = clip_region(lo, hi, path)
            along = np.abs(d) == 1.0  # an axis-aligned plate moving along its normal keeps its full extent
            lo = np.where(along, np.minimum(lo, p), lo)
            hi = np.where(along, np.maximum(hi, p), hi)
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
    width = 2.0 * R * math.sin(math.pi / nf)
    nseg = max(1, int(math.ceil(L / (width / math.tan(math.radians(MIN_ANGLE))))))
    zs = np.linspace(-0.5 * L, 0.5 * L, nseg + 1)
    p0, p1 = ring[:-1], ring[1:]  # (nf, 3) facet edges
    tris = []
    for k in range(nseg):
        a, b = zs[k] * d, zs[k + 1] * d
        tris.append(np.stack([p0 + a, p1 + a, p1 + b], axis=1))
        tris.append(np.stack([p0 + a, p1 + b, p0 + b], axis=1))
    return np.concatenate(tris)


def write_stl(triangles, path) -> Path:
    """Write ``triangles`` (m, 3, 3) [m] as an ASCII STL file (trimesh: every vertex at full double precision)."""
    import trimesh

    t = np.asarray(triangles, float)
    m = trimesh.Trimesh(vertices=t.reshape(-1, 3), faces=np.arange(3 * len(t)).reshape(-1, 3), process=False)
    Path(path).write_text(m.export(file_type="stl_ascii"))
    return Path(path)


def swept_extent(triangles, path) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box [m] of a mesh (local ``triangles``) over its reference points ``path`` (k, 3)."""
    t = np.asarray(triangles).reshape(-1, 3)
    pos = np.asarray(path, float)
    return (t.min(axis=0) + pos.min(axis=0), t.max(axis=0) + pos.max(axis=0))


def for_wall(scene, wall, plan=None) -> np.ndarray:
    """The mesh (local triangles) of ``wall`` in ``scene``, as the LIGGGHTS engine and the VTK export use it."""
    from demwf.scene.plan import stage_plan, wall_path

    plan = plan or stage_plan(scene)
    return wall_triangles(wall, scene.box.lo, scene.box.hi, wall_path(scene, plan, wall.name))
