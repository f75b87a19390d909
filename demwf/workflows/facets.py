"""How faceting a cylinder changes contact forces: LIGGGHTS' mesh against the reference engine's exact cylinder.

``python -m demwf.workflows.facets`` (:func:`study`) places held spheres against a
fixed cylinder tool (axis along y) at a set of angular positions, from a
facet edge (0) to a facet's middle (0.5, in facet widths), and radial
overlaps with the *true* cylinder, then takes one step on both engines: the
reference engine's force is Hertz (+ damping) against the exact cylinder,
LIGGGHTS' the force of its triangle mesh.  Each sphere sits at its own
place along the axis, far from the others, so every contact is alone.

The facet's sagitta ``R (1 - cos(dtheta / 2))`` is how far a facet's middle
lies inside the true surface (the mesh's vertices are on it): at overlaps
comparable to it the mesh force is far below the exact one at a facet's
middle; near an edge two facets may both push.  The resulting table (ratio
of the mesh force to the exact force, per facet angle, overlap and position)
is in docs/reports/tools.md, with the default facet angle chosen from it.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.scene.model import Scene

MATERIAL = {"name": "TiO2", "shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0}


def scene(facet_angle: float, overlaps, positions, radius=1e-4, cyl_radius=2e-3) -> Scene:
    """Held spheres (r = ``radius``) around a fixed cylinder (R = ``cyl_radius``) at the given overlaps [m]
    and angular positions [facet widths from an edge], one step."""
    dth = math.radians(facet_angle)
    parts = []
    y = 0.0
    k = 0
    for d in overlaps:
        for f in positions:
            # below the axis, on a facet near the bottom: the facet edges lie at angles n dtheta from the +u axis
            n0 = int(round((1.5 * math.pi) / dth))
            th = (n0 + f) * dth
            rho = cyl_radius + radius - d
            k += 1
            parts.append({"id": k, "position": [rho * math.cos(th), y, rho * math.sin(th)], "radius": radius,
                          "group": "held"})
            y += 3 * radius
    length = y + 3 * radius
    for p in parts:
        p["position"][1] -= 0.5 * (y - 3 * radius)
    L = cyl_radius + 4 * radius
    m2 = [[0.5, 0.5], [0.5, 0.5]]
    return Scene.from_dict({
        "name": f"facets-{facet_angle:g}deg", "experiment": "facets",
        "materials": [MATERIAL, dict(MATERIAL, name="tool")],
        "particles": parts, "motions": {"held": {"kind": "fixed"}},
        "interactions": {"restitution": m2, "friction": m2},
        "walls": [{"name": "tool", "kind": "cylinder", "type": 2, "point": [0.0, 0.0, 0.0],
                   "direction": [0.0, 1.0, 0.0], "radius": cyl_radius, "length": length, "facet_angle": facet_angle,
                   "as_mesh": True}],
        "box": {"lo": [-L, -0.5 * length - radius, -L], "hi": [L, 0.5 * length + radius, L]},
        "timestep": {"value": 1e-7},
        "stages": [{"name": "touch", "steps": 1}],
        "output": {"every": 1, "particles_every": "end"},
    })


def study(angles=(0.25, 0.5, 1.0, 2.0), overlaps=(3e-8, 1e-7, 3e-7, 1e-6, 3e-6),
          positions=(0.0, 0.1, 0.2, 0.3, 0.4, 0.5), workdir=None):
    """Table of mesh force / exact force per facet angle [deg], overlap [m] and position [facet widths]."""
    import tempfile
    from pathlib import Path

    import pandas as pd

    from demwf import engines
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    # the exact cylinder of an engine with exact walls against the meshed one of an engine without
    walls = {"exact": engines.with_capability("exact_walls")[0].name,
             "mesh": next(e for e in map(engines.get, engines.names()) if not e.capabilities.exact_walls).name}
    rows = []
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        for a in angles:
            sc = scene(a, overlaps, positions)
            res = {}
            for kind, eng in walls.items():
                d = Path(tmp) / f"{a:g}-{eng}"
                d.mkdir()
                res[kind] = runs.execute(sc, eng, d, RunOptions(progress=False)).final["force"]
            k = 0
            for d in overlaps:
                for f in positions:
                    exact = float(np.linalg.norm(res["exact"][k]))
                    mesh = float(np.linalg.norm(res["mesh"][k]))
                    rows.append({"facet_angle": a, "sagitta": 2e-3 * (1 - math.cos(math.radians(a) / 2)),
                                 "overlap": d, "position": f, "exact_force": exact, "mesh_force": mesh,
                                 "ratio": mesh / exact})
                    k += 1
    return pd.DataFrame(rows)


def summary(table):
    """Mean, min and max ratio per facet angle and overlap (over the positions)."""
    g = table.groupby(["facet_angle", "overlap"])["ratio"]
    return g.agg(["mean", "min", "max"]).reset_index()


if __name__ == "__main__":  # python -m demwf.workflows.facets: the table of docs/reports/tools.md
    import pandas as pd

    pd.set_option("display.width", 200)
    t = study(angles=(0.2, 0.5, 1.0, 2.0), overlaps=(1e-7, 3e-7, 1e-6, 3e-6),
              positions=tuple(np.round(np.arange(0, 0.501, 0.025), 4)))
    t["abs_error"] = (t.ratio - 1).abs()
    g = t.groupby(["facet_angle", "overlap"])
    out = g.ratio.agg(["mean", "min", "max"]).join(g.abs_error.mean().rename("mean_abs_error"))
    out = out.join(g.ratio.apply(lambda r: float((r < 0.01).mean())).rename("dropped_fraction"))
    print(out.round(3).to_string())
