"""The source's routes to specimens on LIGGGHTS: insertion at a rate (scenes E2 and E4), for comparison only.

demwf forms beds and beams from a loose random column that falls as a whole
(the ``pour`` and ``form-beam`` experiments).  The source inserted spheres
at a constant rate into the empty box (LIGGGHTS ``fix insert/rate/region``),
so a bed grew layer by layer and a beam grew from the end wall of its box.
:func:`insert` runs a scene's stages while spheres are inserted into a
region; :func:`pour` is E2's route (from above, with the material, box
cross-section, stages and time step of a ``pour`` scene), demwf.workflows.beam_route
E4's.  The particle count grows during the run, which the result file does
not hold, so only the final state is read (from a binary ``write_dump``) and
returned as a particle table, so the specimens can be compared (packing
fraction, coordination, size: docs/reports/specimens.md, docs/reports/bending.md).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np

from demwf.engines import RunOptions
from demwf.engines.liggghts import processes
from demwf.engines.liggghts.deck import FINAL_FILE, Layout, _num, deck_context, render
from demwf.engines.liggghts.engine import LOG_FILE, SCREEN_FILE, find_binary
from demwf.engines.liggghts.output import read_binary_dump
from demwf.scene.particles import ParticleTable

TEMPLATE = "pour_insert.in.j2"
_PRIMES = (15485863, 32452843, 49979687, 67867967, 86028121, 104395301, 122949823, 141650939)


def pour(scene, n: int, rate: float, region_lo: float, run_dir, seed: int = 1, vz: float = 0.0,
         every: int | None = None, options: RunOptions = RunOptions(progress=False)) -> tuple[ParticleTable, dict]:
    """Insert ``n`` spheres at ``rate`` [1/s] into the box of ``scene`` above ``region_lo`` [m], then run its stages.

    ``scene`` supplies material, contact model, box, floor, time step and
    stages (a ``pour`` scene; its own particles only set the radius).
    Returns the final state as a table and {wall_time, n_inserted}.
    """
    r = float(scene.particles.radius.max())
    lo, hi = scene.box.lo, scene.box.hi
    region = (lo[0], hi[0], lo[1], hi[1], region_lo, hi[2] - 1.01 * r)
    every = every or max(1, int(round(2e-3 / scene.dt)))  # a batch every 2 ms of simulated time
    return insert(scene, run_dir, n=n, rate=rate, region=region, every=every, velocity=(0.0, 0.0, vz), seed=seed,
                  options=options)


def insert(scene, run_dir, *, n: int, rate: float, region, every: int, velocity=(0.0, 0.0, 0.0), seed: int = 1,
           options: RunOptions = RunOptions(progress=False)) -> tuple[ParticleTable, dict]:
    """Run the stages of ``scene`` on LIGGGHTS while spheres are inserted into an axis-aligned ``region``.

    Parameters
    ----------
    scene : Scene
        Material, contact model, box, walls, gravity, time step and stages; its own particles only set the
        sphere radius [m] (type 1, the first material).
    run_dir : Path
        Where the deck, log, screen output and the final dump go (made if missing).
    n : int
        Spheres to insert in all; fewer are inserted where the region has no room (``n_inserted``).
    rate : float
        Insertion rate [1/s].
    region : (6,) floats
        xlo, xhi, ylo, yhi, zlo, zhi [m] of the insertion region (each sphere wholly inside).
    every : int
        Steps between two insertion batches.
    velocity : (3,) floats
        Velocity of each inserted sphere [m/s].
    seed : int
        Seed of the insertion's random numbers.

    Returns
    -------
    The final state as a :class:`ParticleTable` and {wall_time [s], n_inserted, steps, stage_counts (the count
    at the end of each stage, by name)}.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ctx, _ = deck_context(scene, options, Layout(scene))
    r = float(scene.particles.radius.max())
    lo, hi = scene.box.lo, scene.box.hi
    ctx["box"] = [_num(v) for pair in zip(lo, hi) for v in pair]
    ctx["insertion"] = {
        "n": int(n), "rate": _num(rate), "every": int(every), "density": _num(scene.materials[0].density),
        "radius": _num(r), "volume_limit": _num(0.1 * 4.0 / 3.0 * np.pi * r**3),  # LIGGGHTS' default 1e-12 m^3
        "velocity": " ".join(_num(v) for v in velocity), "distribution": "1 pts 1",
        "seeds": [_PRIMES[(seed + k) % len(_PRIMES)] for k in range(3)],
        "region": [_num(v) for v in region],
    }
    (run_dir / "deck.in").write_text(render(TEMPLATE, ctx))
    (run_dir / "frames").mkdir(exist_ok=True)
    cmd = [find_binary(), "-in", "deck.in", "-log", LOG_FILE]
    t0 = time.perf_counter()
    with open(run_dir / SCREEN_FILE, "w") as screen:
        proc = processes.start(cmd, run_dir, screen)
        try:
            rc = proc.wait()
        finally:
            if proc.poll() is None:
                processes.stop(proc)
    if rc != 0:
        from demwf.errors import EngineError

        raise EngineError(f"LIGGGHTS insertion run failed (exit {rc}); see {run_dir / SCREEN_FILE}")
    step, data = read_binary_dump(run_dir / FINAL_FILE)
    m = len(data)
    ids = data[:, 0].astype(np.int64)
    table = ParticleTable(ids, np.ones(m, int), np.full(m, r), data[:, 1:4], data[:, 4:7], data[:, 10:13])
    # the count at the end of each stage, from LIGGGHTS' "Loop time of ... with N atoms"
    counts = [int(c) for c in re.findall(r"^Loop time of .* steps with (\d+) atoms", (run_dir / LOG_FILE).read_text(),
                                         re.M)]
    stages = dict(zip((st.name for st in scene.stages), counts))
    return table, {"wall_time": time.perf_counter() - t0, "n_inserted": m, "steps": step, "stage_counts": stages}
