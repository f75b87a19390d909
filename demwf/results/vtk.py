"""VTK files of a finished run for ParaView (pyevtk): particles per frame, tool meshes, one .pvd series each.

``demwf export vtk RUN_DIR`` (or ``demwf run ... --vtk``) writes into
``RUN_DIR/vtk/``:

* ``particles_<k>.vtu``: the centres of frame k as points with ``radius``
  [m], ``id``, ``type``, ``velocity`` [m/s], ``omega`` [rad/s], ``force`` [N]
  (in ParaView: Glyph, sphere, scale by radius, factor 2);
* ``<wall>_<k>.vtu``: each wall's triangles at the step of frame k (the same
  meshes the LIGGGHTS engine uses; planes clipped to the box);
* ``particles.pvd`` and ``<wall>.pvd``: the time series.

One frame is read at a time, so memory does not grow with the run.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from demwf.errors import InputError


def export(run_dir, out_dir=None, every: int = 1) -> Path:
    """Write the VTK files of a finished run (see the module docstring); return the output directory."""
    from pyevtk.hl import pointsToVTK, unstructuredGridToVTK
    from pyevtk.vtk import VtkGroup, VtkTriangle

    from demwf.results.result import open_run
    from demwf.scene.meshes import for_wall
    from demwf.scene.plan import stage_plan, wall_position

    run_dir = Path(run_dir)
    res = open_run(run_dir, "RUN_DIR")
    if res.n_frames == 0:
        raise InputError(f"RUN_DIR = {str(run_dir)!r}: the run kept no particle frames (particles_every = 'none'); "
                         "run it with particles_every set")
    out = Path(out_dir) if out_dir else run_dir / "vtk"
    out.mkdir(parents=True, exist_ok=True)
    scene = res.scene
    plan = stage_plan(scene)
    static = res.particles
    groups = {"particles": VtkGroup(str(out / "particles"))}
    local = {}
    for w in scene.walls:
        groups[w.name] = VtkGroup(str(out / w.name))
        local[w.name] = for_wall(scene, w, plan)
    for k in range(0, res.n_frames, every):
        fr = res.frame(k)
        idx = np.searchsorted(static["id"], fr["id"])
        x = np.ascontiguousarray(fr["position"])
        data = {"radius": np.ascontiguousarray(static["radius"][idx]), "id": fr["id"].astype(np.float64),
                "type": static["type"][idx].astype(np.float64)}
        for q in ("velocity", "omega", "force"):
            v = fr[q]
            data[q] = tuple(np.ascontiguousarray(v[:, c]) for c in range(3))
        path = pointsToVTK(str(out / f"particles_{k:06d}"), x[:, 0].copy(), x[:, 1].copy(), x[:, 2].copy(),
                           data=data)
        groups["particles"].addFile(filepath=path, sim_time=fr["time"])
        for w in scene.walls:
            tri = local[w.name] + wall_position(scene, plan, w.name, fr["step"])
            pts = tri.reshape(-1, 3)
            conn = np.arange(len(pts), dtype=np.int64)
            offs = np.arange(3, len(pts) + 1, 3, dtype=np.int64)
            types = np.full(len(tri), VtkTriangle.tid, dtype=np.uint8)
            path = unstructuredGridToVTK(str(out / f"{w.name}_{k:06d}"), np.ascontiguousarray(pts[:, 0]),
                                         np.ascontiguousarray(pts[:, 1]), np.ascontiguousarray(pts[:, 2]),
                                         connectivity=conn, offsets=offs, cell_types=types)
            groups[w.name].addFile(filepath=path, sim_time=fr["time"])
    for g in groups.values():
        g.save()
    return out
