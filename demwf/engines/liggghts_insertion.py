"""The source's route to a bed on LIGGGHTS: insertion at a rate from above (scene E2), for comparison only.

demwf forms beds from a loose random column that falls as a whole (the
``pour`` experiment).  The source inserted spheres at a constant rate into
the top of the empty box (LIGGGHTS ``fix insert/rate/region``), so a bed
grew layer by layer.  :func:`pour` runs that route with the same material,
box cross-section, stages and time step as a ``pour`` scene and returns the
final state as a particle table, so the two beds can be compared (packing
fraction, coordination, bed height: docs/specimens.md).  The particle count
grows during the run, which the result file does not hold, so only the final
state is read (from a binary ``write_dump``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..particles import ParticleTable
from . import RunOptions, processes
from .liggghts import LOG_FILE, SCREEN_FILE, find_binary
from .liggghts_deck import FINAL_FILE, Layout, _num, deck_context, render
from .liggghts_output import read_binary_dump

TEMPLATE = "pour_insert.in.j2"
_PRIMES = (15485863, 32452843, 49979687, 67867967, 86028121, 104395301, 122949823, 141650939)


def pour(scene, n: int, rate: float, region_lo: float, run_dir, seed: int = 1, vz: float = 0.0,
         every: int | None = None, options: RunOptions = RunOptions(progress=False)) -> tuple[ParticleTable, dict]:
    """Insert ``n`` spheres at ``rate`` [1/s] into the box of ``scene`` above ``region_lo`` [m], then run its stages.

    ``scene`` supplies material, contact model, box, floor, time step and
    stages (a ``pour`` scene; its own particles only set the radius).
    Returns the final state as a table and {wall_time, n_inserted}.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    ctx, _ = deck_context(scene, options, Layout(scene))
    r = float(scene.particles.radius.max())
    lo, hi = scene.box.lo, scene.box.hi
    every = every or max(1, int(round(2e-3 / scene.dt)))  # a batch every 2 ms of simulated time
    ctx["box"] = [_num(v) for pair in zip(lo, hi) for v in pair]
    ctx["insertion"] = {
        "n": int(n), "rate": _num(rate), "every": every, "density": _num(scene.materials[0].density),
        "radius": _num(r), "velocity": f"{_num(0.0)} {_num(0.0)} {_num(vz)}", "distribution": "1 pts 1",
        "seeds": [_PRIMES[(seed + k) % len(_PRIMES)] for k in range(3)],
        "region": [_num(lo[0]), _num(hi[0]), _num(lo[1]), _num(hi[1]), _num(region_lo), _num(hi[2] - 1.01 * r)],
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
        from ..errors import EngineError

        raise EngineError(f"LIGGGHTS insertion pour failed (exit {rc}); see {run_dir / SCREEN_FILE}")
    step, data = read_binary_dump(run_dir / FINAL_FILE)
    m = len(data)
    ids = data[:, 0].astype(np.int64)
    table = ParticleTable(ids, np.ones(m, int), np.full(m, r), data[:, 1:4], data[:, 4:7], data[:, 10:13])
    return table, {"wall_time": time.perf_counter() - t0, "n_inserted": m, "steps": step}
