"""``demwf bench``: reference engine vs LIGGGHTS on the same settled cohesive bed.

Scene: :func:`demwf.beds.lattice` — E2's material (r = 1e-4 m, G = 9e7 Pa,
gamma = 1e4 J/m^3, sjkr2, cdt, friction 0.2, restitution 0.06), a
simple-cubic stack of touching spheres on a floor, periodic in x and y, at
rest under gravity; ``steps`` steps at dt = 1e-6 s.  Each configuration runs
in its own process (so peak memory is its own): the reference engine on 1 and
2 threads, LIGGGHTS on 1 and 2 MPI ranks.  Rates are particle-steps per
second of the time-stepping loop only (LIGGGHTS: its "Loop time"; reference:
the stepping after setup), so deck parsing and compilation are excluded;
compile time is reported separately.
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
    from . import beds

    scene = beds.lattice(n, steps=steps)
    with tempfile.TemporaryDirectory() as tmp:
        if engine == "reference":
            from engine import driver

            frames, meta = driver.run(scene, progress=False, threads=par)
            loop = meta["loop_time"]
            compile_time = meta["compile_time"]
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
            contacts = meta.get("contacts", 0)
        else:
            from .engines import liggghts

            frames, meta = liggghts.run(scene, "base.in.j2", tmp, np_ranks=par, progress=False)
            log = (Path(tmp) / liggghts.LOG_FILE).read_text()
            loop = float(re.findall(r"Loop time of (\S+) on", log)[-1])
            compile_time = 0.0
            rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 * par
            contacts = 0
    n_real = len(scene.particles)
    return {"engine": engine, "n": n_real, "steps": steps, "parallel": par, "loop_time": loop,
            "rate": n_real * steps / loop, "peak_rss": rss, "compile_time": compile_time, "contacts": contacts}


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


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        e, n, s, p = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
        print(json.dumps(_worker(e, n, s, p)))
