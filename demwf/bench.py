"""``demwf bench``: reference engine vs LIGGGHTS on the same settled cohesive bed.

``demwf bench`` (speed) — scene: :func:`demwf.beds.lattice` — E2's material (r = 1e-4 m, G = 9e7 Pa,
gamma = 1e4 J/m^3, sjkr2, cdt, friction 0.2, restitution 0.06), a
simple-cubic stack of touching spheres on a floor, periodic in x and y, at
rest under gravity; ``steps`` steps at dt = 1e-6 s.  Each configuration runs
in its own process (so peak memory is its own): the reference engine on 1 and
2 threads, LIGGGHTS on 1 and 2 MPI ranks.  Rates are particle-steps per
second of the time-stepping loop only (LIGGGHTS: its "Loop time"; reference:
the stepping after setup), so deck parsing and compilation are excluded;
compile time is reported separately.

``demwf bench setup`` — the time before the first step and the peak memory
of ``demwf run`` on :func:`demwf.beds.press` (a lattice bed with a cylinder
moving down into it) at several sizes, each engine in a fresh process, one
LIGGGHTS rank and one reference thread: scene build, validation and hashing,
writing the scene and the engine inputs (deck, data file, mesh), the engine's
own setup (LIGGGHTS: reading the data file until the first thermo line;
reference: compile cache, arrays, first neighbour list and forces), and the
peak resident memory of demwf's process and of LIGGGHTS'.
"""

from __future__ import annotations

import json
import os
import re
import resource
import subprocess
import sys
import tempfile
from pathlib import Path


def _worker(engine: str, n: int, steps: int, par: int) -> dict:
    from . import beds, engines
    from .result import ResultWriter

    scene = beds.lattice(n, steps=steps)
    opts = engines.RunOptions(np_ranks=par if engine == "liggghts" else 1,
                              threads=par if engine == "reference" else None, progress=False)
    eng = engines.get(engine)
    with tempfile.TemporaryDirectory() as tmp:
        eng.write_inputs(scene, tmp, opts)
        with ResultWriter(Path(tmp) / "result.h5", scene, scene.masses) as w:
            meta = eng.run(scene, tmp, w, opts)
            w.close(meta)
        if engine == "reference":
            loop = meta["loop_time"]
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
            contacts = meta.get("contacts", 0)
        else:
            log = (Path(tmp) / "log.liggghts").read_text()
            loop = float(re.findall(r"Loop time of (\S+) on", log)[-1])
            rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 * par
            contacts = 0
    n_real = len(scene.particles)
    return {"engine": engine, "n": n_real, "steps": steps, "parallel": par, "loop_time": loop,
            "rate": n_real * steps / loop, "peak_rss": rss, "compile_time": meta.get("compile_time", 0.0),
            "contacts": contacts}


def measure(engine: str, n: int, steps: int, par: int) -> dict:
    """Run one configuration in a fresh process and return its figures."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.run([sys.executable, "-m", "demwf.bench", "--worker", engine, str(n), str(steps), str(par)],
                       capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise RuntimeError(f"bench worker {engine} n={n} failed: {p.stderr.strip().splitlines()[-1:]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def run(sizes=(1000, 10000, 50000), steps=None, repeats=1) -> dict:
    """All configurations for every size; rates, ratios, memory, compile time."""
    rows = []
    for n in sizes:
        nsteps = steps or max(200, int(2e7 / n))
        figures = {}
        for engine, par in (("reference", 1), ("reference", 2), ("liggghts", 1), ("liggghts", 2)):
            best = max((measure(engine, n, nsteps, par) for _ in range(repeats)), key=lambda r: r["rate"])
            figures[f"{engine}_{par}"] = best
        r1, r2 = figures["reference_1"], figures["reference_2"]
        l1, l2 = figures["liggghts_1"], figures["liggghts_2"]
        rows.append({
            "n": r1["n"], "steps": nsteps,
            "reference_1thread_rate": r1["rate"], "reference_2threads_rate": r2["rate"],
            "liggghts_1rank_rate": l1["rate"], "liggghts_2ranks_rate": l2["rate"],
            "ratio_1": r1["rate"] / l1["rate"], "ratio_2": r2["rate"] / l2["rate"],
            "reference_bytes_per_particle": r1["peak_rss"] / r1["n"],
            "liggghts_bytes_per_particle": l1["peak_rss"] / l1["n"],
            "compile_time": r1["compile_time"], "contacts_per_particle": r1["contacts"] / r1["n"],
        })
    return {"scene": "lattice bed of E2 material (demwf.beds.lattice)", "rows": rows}


def format_table(res: dict) -> str:
    lines = [f"{'N':>7} {'steps':>6} {'ref 1t':>9} {'ref 2t':>9} {'LIG 1r':>9} {'LIG 2r':>9} "
             f"{'ref/LIG 1':>9} {'ref/LIG 2':>9} {'ref B/p':>8} {'LIG B/p':>8} {'compile':>8}",
             "        (particle-steps per second)"]
    for r in res["rows"]:
        lines.append(f"{r['n']:7d} {r['steps']:6d} {r['reference_1thread_rate']:9.3g} {r['reference_2threads_rate']:9.3g} "
                     f"{r['liggghts_1rank_rate']:9.3g} {r['liggghts_2ranks_rate']:9.3g} {r['ratio_1']:9.2f} "
                     f"{r['ratio_2']:9.2f} {r['reference_bytes_per_particle']:8.0f} "
                     f"{r['liggghts_bytes_per_particle']:8.0f} {r['compile_time']:7.2f}s")
    return "\n".join(lines)


def _setup_worker(engine: str, n: int, steps: int) -> dict:
    import time

    from . import beds, runs
    from .engines import RunOptions

    t0 = time.perf_counter()
    scene = beds.press(n, steps=steps)
    t_build = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        out = runs.run_scene(scene, "bench", engine, RunOptions(progress=False), root=tmp, t_start=t0)
    s = out.summary
    return {"engine": engine, "n": s["n_particles"], "steps": s["steps"], "build": t_build,
            "prepare": s["prepare_time"], "engine_setup": s["setup_time"],
            "before_first_step": s["prepare_time"] + s["setup_time"], "run_wall": s["wall_time"],
            "rss_demwf": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "rss_engine": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024}


def setup_table(sizes=(10000, 50000, 200000), steps=200) -> dict:
    """Time before the first step and peak memory of ``demwf run`` per size and engine (fresh processes)."""
    rows = []
    for n in sizes:
        for engine in ("liggghts", "reference"):
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            p = subprocess.run([sys.executable, "-m", "demwf.bench", "--setup-worker", engine, str(n), str(steps)],
                               capture_output=True, text=True, env=env)
            if p.returncode != 0:
                raise RuntimeError(f"setup worker {engine} n={n} failed: {p.stderr.strip().splitlines()[-1:]}")
            rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    return {"scene": "lattice bed of E2 material with a cylinder moving into it (demwf.beds.press)", "rows": rows}


def format_setup(res: dict) -> str:
    lines = [f"{'N':>7} {'engine':>9} {'build':>7} {'prepare':>8} {'engine':>7} {'before':>7} {'run':>7} "
             f"{'RSS demwf':>10} {'RSS LIG':>9}",
             f"{'':>7} {'':>9} {'[s]':>7} {'[s]':>8} {'setup':>7} {'1st step':>7} {'[s]':>7} {'[MB]':>10} {'[MB]':>9}"]
    for r in res["rows"]:
        lig = f"{r['rss_engine'] / 1e6:9.0f}" if r["engine"] == "liggghts" else f"{'-':>9}"
        lines.append(f"{r['n']:7d} {r['engine']:>9} {r['build']:7.2f} {r['prepare']:8.2f} {r['engine_setup']:7.2f} "
                     f"{r['before_first_step']:7.2f} {r['run_wall']:7.2f} {r['rss_demwf'] / 1e6:10.0f} {lig}")
    return "\n".join(lines)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        e, n, s, p = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
        print(json.dumps(_worker(e, n, s, p)))
    elif sys.argv[1:2] == ["--setup-worker"]:
        e, n, s = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
        print(json.dumps(_setup_worker(e, n, s)))
