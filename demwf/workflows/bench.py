"""``demwf bench``: reference engine vs LIGGGHTS on the same settled cohesive bed.

``demwf bench`` (speed) — scene: :func:`demwf.specimens.beds.lattice` — E2's material (r = 1e-4 m, G = 9e7 Pa,
gamma = 1e4 J/m^3, sjkr2, cdt, friction 0.2, restitution 0.06), a
simple-cubic stack of touching spheres on a floor, periodic in x and y, at
rest under gravity; ``steps`` steps at dt = 1e-6 s.  Each configuration runs
in its own process (so peak memory is its own): the reference engine on 1 and
2 threads, LIGGGHTS on 1 and 2 MPI ranks.  Rates are particle-steps per
second of the time-stepping loop only (LIGGGHTS: its "Loop time"; reference:
the stepping after setup), so deck parsing and compilation are excluded;
compile time is reported separately.  With ``repeats`` the four
configurations run in turn, ``repeats`` rounds, and the fastest of each
counts.

``demwf bench setup`` — the time before the first step and the peak memory
of ``demwf run`` on :func:`demwf.specimens.beds.press` (a lattice bed with a cylinder
moving down into it) at several sizes, each engine in a fresh process, one
LIGGGHTS rank and one reference thread: scene build, validation and hashing,
writing the scene and the engine inputs (deck, data file, mesh), the engine's
own setup (LIGGGHTS: reading the data file until the first thermo line;
reference: compile cache, arrays, first neighbour list and forces), and the
peak resident memory of demwf's process and of LIGGGHTS'.

``demwf bench indent`` — the E2 indentation end to end (``demwf run
indent-bed``, the given preset, on a saved flattened bed) on both engines,
each in a fresh process, back to back: the reference engine on ``parallel``
threads against LIGGGHTS on as many MPI ranks.  Wall times are those of the
whole command (start of Python to the written summary and plots), and the
stepping loops alone (LIGGGHTS: the sum of its "Loop time" lines; reference:
its ``loop_time``).  ``demwf bench bend`` — the same for the E4 three-point
bending test (``demwf run bend-3pt`` on a saved formed beam).

``demwf bench small`` — the small scenes end to end: every experiment whose
recipe has the ``small`` bench role (pair-tensile, pair-shear, impact,
pair-bonded), each whole ``demwf run`` in a fresh process on one reference
thread and on one LIGGGHTS rank, with the role's fixed settings on both (a
restitution both engines take, harmonic bonds); the repeats interleaved,
the fastest of each counting.  Printed per run: the whole command, the
engine's part of it, the stepping loop and its cost per step, and the rest
of the command (Python, the imports, the reference engine's Numba among
them, the analysis and the plots: the command less the engine).

``demwf bench parts`` — where the time of one step goes in the block sweep
(:func:`demwf_engine.sweep.profile`: the sweep stopped after each part, from the
same state, fastest of 5 x 20 steps) on the bench bed and, with
``--specimen``, on a saved bed (e.g. the flattened E2 bed), 1 thread.

``demwf bench threads`` — what limits the scaling on two threads: the step on 1 and 2 threads and each
thread's share of the 2-thread sweep (:func:`demwf_engine.sweep.thread_shares`: its particle range, then its second
region) run alone on one thread, on the bench bed and, with ``--specimen``, a saved bed.

``demwf bench compile`` — the reference engine's warm start: a fresh process
per contact-model combination (tangential x cohesion x rolling, plus
limitForce and tangential_reduce) runs a two-sphere scene; its
``compile_time`` is the time to load (or, the first time, compile) every
kernel from the cache.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from numba import njit, prange

from demwf.errors import EngineError


def _last_line(text: str) -> str:
    """The last line a failed worker wrote (its one-line error)."""
    lines = text.strip().splitlines()
    return lines[-1] if lines else "(no message)"


def _worker(engine: str, n: int, steps: int, par: int) -> dict:
    from demwf import engines
    from demwf.results.result import ResultWriter
    from demwf.specimens import beds

    scene = beds.lattice(n, steps=steps)
    opts = engines.RunOptions(**engines.parallel_options(engine, par), progress=False)
    eng = engines.get(engine)
    with tempfile.TemporaryDirectory() as tmp:
        eng.write_inputs(scene, tmp, opts)
        with ResultWriter(Path(tmp) / "result.h5", scene, scene.masses) as w:
            meta = eng.run(scene, tmp, w, opts)
            w.close(meta)
        loop = meta["loop_time"]
        if eng.capabilities.in_process:
            rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        else:  # the largest child, times the processes (MPI ranks) of the run
            rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 * par
        contacts = meta.get("contacts", 0)
    n_real = len(scene.particles)
    return {"engine": engine, "n": n_real, "steps": steps, "parallel": par, "loop_time": loop,
            "rate": n_real * steps / loop, "peak_rss": rss, "compile_time": meta.get("compile_time", 0.0),
            "contacts": contacts}


def measure(engine: str, n: int, steps: int, par: int) -> dict:
    """Run one configuration in a fresh process and return its figures."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.run([sys.executable, "-m", "demwf.workflows.bench", "--worker", engine, str(n), str(steps), str(par)],
                       capture_output=True, text=True, env=env)
    if p.returncode != 0:
        raise EngineError(f"bench worker {engine} n={n} failed: {_last_line(p.stderr)}")
    return json.loads(p.stdout.strip().splitlines()[-1])


#: the engines compared, in the order of the tables: the one of demwf (threads) against LIGGGHTS (MPI ranks)
COMPARED = ("reference", "liggghts")
#: (engine, threads or ranks) of the speed table
CONFIGS = tuple((e, par) for e in COMPARED for par in (1, 2))


def run(sizes=(1000, 10000, 50000), steps=None, repeats=1) -> dict:
    """All configurations for every size; rates, ratios, memory, compile time."""
    rows = []
    for n in sizes:
        nsteps = steps or max(200, int(2e7 / n))
        # the repeats are interleaved (all four configurations, then again): a slow minute of a shared host
        # falls on every configuration alike instead of on one
        runs = {cfg: [] for cfg in CONFIGS}
        for _ in range(repeats):
            for engine, par in CONFIGS:
                runs[(engine, par)].append(measure(engine, n, nsteps, par))
        figures = {f"{e}_{p}": max(rs, key=lambda r: r["rate"]) for (e, p), rs in runs.items()}
        (r1, r2), (l1, l2) = ((figures[f"{e}_1"], figures[f"{e}_2"]) for e in COMPARED)
        rows.append({
            "n": r1["n"], "steps": nsteps,
            "reference_1thread_rate": r1["rate"], "reference_2threads_rate": r2["rate"],
            "liggghts_1rank_rate": l1["rate"], "liggghts_2ranks_rate": l2["rate"],
            "ratio_1": r1["rate"] / l1["rate"], "ratio_2": r2["rate"] / l2["rate"],
            "reference_bytes_per_particle": r1["peak_rss"] / r1["n"],
            "liggghts_bytes_per_particle": l1["peak_rss"] / l1["n"],
            "compile_time": r1["compile_time"], "contacts_per_particle": r1["contacts"] / r1["n"],
        })
    return {"scene": "lattice bed of E2 material (demwf.specimens.beds.lattice)", "rows": rows}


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

    from demwf import engines
    from demwf.engines import RunOptions
    from demwf.specimens import beds
    from demwf.workflows import runs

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
            "rss_engine": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024,
            "in_process": engines.get(engine).capabilities.in_process}


def setup_table(sizes=(10000, 50000, 200000), steps=200) -> dict:
    """Time before the first step and peak memory of ``demwf run`` per size and engine (fresh processes)."""
    rows = []
    for n in sizes:
        for engine in COMPARED[::-1]:
            env = dict(os.environ, PYTHONUNBUFFERED="1")
            p = subprocess.run([sys.executable, "-m", "demwf.workflows.bench", "--setup-worker", engine, str(n), str(steps)],
                               capture_output=True, text=True, env=env)
            if p.returncode != 0:
                raise EngineError(f"setup worker {engine} n={n} failed: {_last_line(p.stderr)}")
            rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    return {"scene": "lattice bed of E2 material with a cylinder moving into it (demwf.specimens.beds.press)", "rows": rows}


def format_setup(res: dict) -> str:
    lines = [f"{'N':>7} {'engine':>9} {'build':>7} {'prepare':>8} {'engine':>7} {'before':>7} {'run':>7} "
             f"{'RSS demwf':>10} {'RSS LIG':>9}",
             f"{'':>7} {'':>9} {'[s]':>7} {'[s]':>8} {'setup':>7} {'1st step':>7} {'[s]':>7} {'[MB]':>10} {'[MB]':>9}"]
    for r in res["rows"]:
        lig = f"{'-':>9}" if r["in_process"] else f"{r['rss_engine'] / 1e6:9.0f}"
        lines.append(f"{r['n']:7d} {r['engine']:>9} {r['build']:7.2f} {r['prepare']:8.2f} {r['engine_setup']:7.2f} "
                     f"{r['before_first_step']:7.2f} {r['run_wall']:7.2f} {r['rss_demwf'] / 1e6:10.0f} {lig}")
    return "\n".join(lines)


#: the bench role shared by the small scenes (:func:`small_table`)
SMALL = "small"


def end_to_end() -> dict:
    """The end-to-end benches, by name: the experiments whose recipe gives a :class:`~demwf.experiments.Bench`
    (E2 indentation: ``indent``, E4 bending: ``bend``), less the small scenes' shared role."""
    from demwf import experiments

    return {e.bench.name: e for e in experiments.all_experiments() if e.bench is not None and e.bench.name != SMALL}


def small_benches() -> list:
    """The experiments with the small scenes' bench role, in their order."""
    from demwf import experiments

    return [e for e in experiments.all_experiments() if e.bench is not None and e.bench.name == SMALL]


def host() -> str:
    """The host's name and CPU model (speeds compare only on one host)."""
    import platform

    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{platform.node()}, {cpu}, {os.cpu_count()} cores"


def _timed_run(name: str, engine: str, cores: int, out: Path, sets: list) -> tuple[float, dict]:
    """One whole ``demwf run NAME`` in a fresh process on ``cores`` cores: the command's wall time [s] and the
    summary."""
    import time

    from demwf import engines

    cmd = [sys.executable, "-m", "demwf.cli", "run", name, "--engine", engine, *engines.parallel_flags(engine, cores),
           "--runs", str(out), *sets, "--json"]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise EngineError(f"{name} on {engine} failed: {_last_line(p.stderr)}")
    return wall, json.loads(p.stdout.strip().splitlines()[-1])


def _sets(params: dict) -> list:
    return [a for k, v in params.items() for a in ("--set", f"{k}={v}")]


def _run_once(name: str, engine: str, fixed: dict, cores: int, out: Path, key: str) -> dict:
    """A small bench's run: the command's wall time and the summary's times."""
    wall, s = _timed_run(name, engine, cores, out, _sets(fixed))
    return {"experiment": name, "engine": engine, "wall": wall, "engine_wall": s["wall_time"], "loop": s["loop_time"],
            "steps": s["steps"], "n": s["n_particles"], "step_cost": s["loop_time"] / max(1, s["steps"]),
            "other": wall - s["wall_time"], "property": key, key: s.get(key)}


def small_table(repeats: int = 3, root: str | None = None) -> dict:
    """:func:`small_benches` end to end on both engines, one core each (fresh processes; the fastest of
    ``repeats``, the rounds interleaved so a slow minute of a shared host hits both engines)."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(root or tmp)
        for exp in small_benches():
            best = {}
            for k in range(repeats):
                for engine in COMPARED:
                    r = _run_once(exp.name, engine, exp.bench.fixed, 1, base / f"{exp.name}-{engine}-{k}",
                                  exp.bench.property)
                    if engine not in best or r["wall"] < best[engine]["wall"]:
                        best[engine] = r
            ref, lig = best["reference"], best["liggghts"]
            rows.append({"experiment": exp.name, "fixed": exp.bench.fixed, "reference": ref, "liggghts": lig,
                         "ratio_wall": lig["wall"] / ref["wall"],
                         "ratio_engine": lig["engine_wall"] / ref["engine_wall"],
                         "ratio_step": lig["step_cost"] / ref["step_cost"]})
    return {"host": host(), "repeats": repeats, "rows": rows}


def format_small(res: dict) -> str:
    lines = [f"small scenes end to end, 1 reference thread vs 1 LIGGGHTS rank, best of {res['repeats']} "
             f"(host: {res['host']})",
             f"{'experiment':>13} {'engine':>10} {'steps':>7} {'wall [s]':>8} {'engine [s]':>10} {'loop [s]':>8} "
             f"{'us/step':>8} {'other [s]':>10}  property"]
    for row in res["rows"]:
        for eng in COMPARED:
            r = row[eng]
            v = r.get(r["property"])
            lines.append(f"{row['experiment']:>13} {eng:>10} {r['steps']:7d} {r['wall']:8.2f} {r['engine_wall']:10.3f} "
                         f"{r['loop']:8.3f} {r['step_cost'] * 1e6:8.3f} {r['other']:10.2f}  {r['property']} = "
                         f"{v if v is None else format(v, '.6g')}")
    lines.append("LIGGGHTS / reference (above 1: the reference engine is faster):")
    for row in res["rows"]:
        lines.append(f"{row['experiment']:>13}: whole run {row['ratio_wall']:.2f}x, engine {row['ratio_engine']:.2f}x, "
                     f"per step {row['ratio_step']:.2f}x")
    return "\n".join(lines)


def _role(what: str):
    exp = end_to_end()[what]
    return exp.name, exp.bench.fixed, exp.bench.property


def end_to_end_table(preset: str = "small", specimen: str | None = None, parallel: int = 2, repeats: int = 1,
                     root: str | None = None, what: str = "indent") -> dict:
    """An experiment of :func:`end_to_end` (E2 indentation, E4 bending, E1 lattice) end to end on both engines
    (fresh processes, back to back; the fastest of ``repeats``) on one specimen, made first if not given and the
    experiment takes one; then, where its bench role has ``variants``, :func:`variants_table`."""
    from demwf import experiments

    name, fixed, key = _role(what)
    takes_specimen = any(p.name == "specimen" for p in experiments.get(name).params)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(root or tmp)
        if specimen is None and takes_specimen:  # make (or reuse, by hash) the specimen as `demwf run` does
            specimen = _specimen(name, {**fixed, "preset": preset}, base / "specimens")
        rows = []
        for engine in COMPARED:
            best = None
            for k in range(repeats):
                r = _end_to_end_once(what, engine, preset, specimen, parallel, base / f"{engine}-{k}")
                best = r if best is None or r["wall"] < best["wall"] else best
            rows.append(best)
    ref, lig = rows
    scene = " ".join([name, *(f"{k}={v}" for k, v in fixed.items()), f"preset={preset}"])
    return {"scene": scene, "specimen": specimen, "parallel": parallel,
            "rows": rows, "ratio_wall": lig["wall"] / ref["wall"], "ratio_loop": lig["loop"] / ref["loop"],
            "property": key, "variants": variants_table(what, preset, parallel)}


def variants_table(what: str, preset: str, parallel: int) -> dict | None:
    """The reference engine's cost per step of each value of the bench role's ``variants`` parameter, on 1 and
    ``parallel`` threads, the scenes stepped in turn in one process (None without variants)."""
    from demwf import engines, experiments

    exp = experiments.get(_role(what)[0])
    if not exp.bench.variants:
        return None
    param, values = exp.bench.variants
    fixed = {k: v for k, v in exp.bench.fixed.items() if k != param}
    scenes = {f"{param}={v}": exp.build_scene(exp.resolve({**{k: exp.param(k).parse(x) for k, x in fixed.items()},
                                                           "preset": preset, param: v}))
              for v in values}
    eng = engines.with_capability("profiling")[0]
    rows = {t: eng.profile_steps(scenes, t, spin=exp.bench.spin) for t in sorted({1, parallel})}
    return {"param": param, "values": list(values), "spin": exp.bench.spin, "rows": rows, "host": host()}


def _specimen(name: str, params: dict, root: Path) -> str:
    from demwf import experiments
    from demwf.workflows import runs

    exp = experiments.get(name)
    return runs.prepared(exp, exp.resolve(params), root=str(root))["specimen"]


def _end_to_end_once(what: str, engine: str, preset: str, specimen: str, parallel: int, out: Path) -> dict:
    name, fixed, key = _role(what)
    sets = {**fixed, "preset": preset, **({"specimen": specimen} if specimen else {})}
    wall, s = _timed_run(name, engine, parallel, out, _sets(sets))
    loop = s["loop_time"]  # the engine's stepping loops alone (LIGGGHTS: its "Loop time" lines)
    return {"engine": engine, "parallel": parallel, "wall": wall, "engine_wall": s["wall_time"], "loop": loop,
            "steps": s["steps"], "n": s["n_particles"], key: s.get(key)}


def format_end_to_end(res: dict) -> str:
    key = res.get("property", "indentation_stiffness")
    lines = [f"{res['scene']}, {res['parallel']} threads vs {res['parallel']} ranks, specimen {res['specimen']}",
             f"{'engine':>10} {'N':>6} {'steps':>8} {'wall [s]':>9} {'engine [s]':>10} {'loop [s]':>9} {key}"]
    for r in res["rows"]:
        v = r.get(key)
        lines.append(f"{r['engine']:>10} {r['n']:6d} {r['steps']:8d} {r['wall']:9.1f} {r['engine_wall']:10.1f} "
                     f"{r['loop']:9.1f} {v if v is None else format(v, '.4g')}")
    lines.append(f"LIGGGHTS / reference: wall {res['ratio_wall']:.2f}x, stepping loop {res['ratio_loop']:.2f}x, "
                 f"per step {res['ratio_loop'] * res['rows'][0]['steps'] / max(1, res['rows'][1]['steps']):.2f}x")
    if res.get("variants"):
        lines.append(format_variants(res["variants"]))
    return "\n".join(lines)


def format_variants(v: dict) -> str:
    """The cost per step of each variant against the first, per thread count."""
    lines = [f"reference engine, cost per step of each {v['param']} (stepped in turn in one process, spin "
             f"{v['spin']:g} rad/s; host: {v['host']})"]
    for t, row in v["rows"].items():
        first = row[f"{v['param']}={v['values'][0]}"]["step"]
        lines.append(f"  {t} thread{'s' if int(t) > 1 else ''}: " + ", ".join(
            f"{name} {r['step'] * 1e6:.1f} us ({r['step'] / first:.2f}x)" for name, r in row.items()))
    return "\n".join(lines)


def _profiled_scenes(specimen: str | None, n: int) -> dict:
    """The bench bed and, with ``specimen``, a saved bed (10 steps each), by name."""
    from demwf.results.result import Result
    from demwf.scene.model import Scene
    from demwf.specimens import beds
    from demwf.specimens.sources import from_run

    scenes = {f"bench bed ({n})": beds.lattice(n, steps=10)}
    if specimen:
        h = Result(specimen).scene.header()
        h.update(particles=from_run(specimen), stages=[{"name": "run", "steps": 10}])
        scenes[f"specimen {specimen}"] = Scene.from_dict(h)
    return scenes


def _profiler():
    """The engine that can time its own step part by part and thread by thread."""
    from demwf import engines

    return engines.with_capability("profiling")[0]


def parts_table(specimen: str | None = None, n: int = 10000) -> dict:
    """Nanoseconds per contact of each part of the block sweep (1 thread), on the bench bed and a specimen."""
    eng = _profiler()
    return {"rows": [{"scene": name, **eng.profile_parts(scene)}
                     for name, scene in _profiled_scenes(specimen, n).items()]}


def threads_table(specimen: str | None = None, n: int = 10000, threads: int = 2) -> dict:
    """What limits the threads' scaling: the 1-thread step, the ``threads``-thread step, and each thread's share
    (its range, its second region) run alone on one thread, on the bench bed and a specimen."""
    eng = _profiler()
    rows = [{"scene": name, **eng.profile_threads(scene, threads)}
            for name, scene in _profiled_scenes(specimen, n).items()]
    return {"rows": rows, "host": host_probe() if threads == 2 else None}


def host_probe(sizes_mb=(0.25, 2.0, 8.0, 64.0), repeats=5) -> dict:
    """Whether the host's cores are independent: a compute-only loop (registers only) on 1 and 2 threads, and
    each of 2 threads streaming its own array of ``sizes_mb`` against one thread alone (fastest of ``repeats``,
    1 and 2 threads interleaved)."""
    import numba

    threads = numba.get_num_threads()
    try:
        _compute(2, 1000)
        t1, t2 = _fastest(repeats, _compute, (1, 20_000_000), (2, 20_000_000))  # the same work on 1 and 2 threads
        stream = {}
        for mb in sizes_mb:
            a = np.zeros((2, int(mb * 1e6 / 8)))
            passes = max(1, int(2e8 / a.shape[1]))
            _stream(np.zeros((2, 1000)), 1, 2)  # compiled for C-contiguous arrays, as timed
            s1, s2 = _fastest(repeats, _stream, (a, passes, 1), (a, passes, 2))
            stream[mb] = s2 / s1
    finally:
        numba.set_num_threads(threads)
    return {"compute_speedup": t1 / t2, "stream_slowdown": stream}


def _fastest(repeats, f, args1, args2):
    """Fastest of ``repeats`` of ``f(*args1)`` on 1 thread and ``f(*args2)`` on 2, interleaved."""
    import time

    import numba

    best = [np.inf, np.inf]
    for _ in range(repeats):
        for k, args in enumerate((args1, args2)):
            numba.set_num_threads(k + 1)
            t0 = time.perf_counter()
            f(*args)
            best[k] = min(best[k], time.perf_counter() - t0)
    return best


@njit(parallel=True, fastmath=True, cache=True)
def _compute(nt, reps):
    out = np.zeros(nt)
    for t in prange(nt):
        x = np.arange(8) * 1e-3 + t
        acc = np.zeros(8)
        for r in range(reps // nt):
            for k in range(8):
                x[k] = x[k] * 0.9999999 + 1e-7
                acc[k] += np.sqrt(x[k])
        out[t] = acc.sum()
    return out


@njit(parallel=True, cache=True)
def _stream(a, passes, nt):
    for t in prange(nt):
        x = a[t]
        for r in range(passes):
            for k in range(x.shape[0]):
                x[k] += 1e-9
    return a[0, 0]


def format_probe(p: dict) -> str:
    lines = [f"host: a compute-only loop on 2 threads runs {p['compute_speedup']:.2f}x as fast as on 1 (2.00: "
             "independent cores)"]
    for mb, f in p["stream_slowdown"].items():
        lines.append(f"host: 2 threads streaming {mb:g} MB each take {f:.2f}x as long as 1 thread alone (1.00: "
                     "nothing shared)")
    return "\n".join(lines)


def format_threads(res: dict) -> str:
    lines = []
    for r in res["rows"]:
        lines.append(f"{r['scene']}: {r['n']} spheres, {r['threads']} threads, list entries per range {r['entries']}, "
                     f"{100 * r['second_region_fraction']:.1f} % of the particles in the second region")
        lines.append(f"  step on 1 thread {r['step_1'] * 1e6:8.1f} us, on {r['threads']} {r['step'] * 1e6:8.1f} us: "
                     f"speed-up {r['speedup']:.2f}")
        for k, v in r["shares"].items():
            lines.append(f"  {k + ' alone':<26} {v * 1e6:8.1f} us")
        lines.append(f"  slowest range + slowest second region, alone: {r['ideal'] * 1e6:.1f} us (speed-up "
                     f"{r['ideal_speedup']:.2f}); together they take {r['together_over_alone']:.2f}x that")
    if res.get("host"):
        lines.append(format_probe(res["host"]))
    return "\n".join(lines)


def format_parts(res: dict) -> str:
    lines = []
    for r in res["rows"]:
        c = r["contacts"]
        lines.append(f"{r['scene']}: {r['n']} spheres, {c} contacts, {r['entries']} list entries, "
                     f"{r['wall_contacts']} wall-list entries; {r['step'] * 1e3:.3f} ms per step "
                     f"= {r['step'] / c * 1e9:.1f} ns per contact")
        for k, v in r["parts"].items():
            lines.append(f"  {k:<30} {v * 1e6:8.1f} us  {v / c * 1e9:6.1f} ns/contact  {100 * v / r['step']:5.1f} %")
    return "\n".join(lines)


MODELS = [(t, c, r, lf, tr) for t in ("no_history", "history") for c in ("none", "sjkr", "sjkr2", "doubled")
          for r in ("none", "cdt", "epsd2") for lf, tr in ((False, False), (True, True))]


def _compile_worker(index: int) -> dict:
    from demwf import engines
    from demwf.scene.model import Scene
    from demwf.specimens import beds

    t, c, r, lf, tr = MODELS[index]
    base = beds.lattice(27, steps=20)
    h = base.header()
    h["particles"] = base.particles
    h["contact"] = {"tangential": t, "cohesion": c, "rolling": r, "limit_force": lf, "tangential_reduce": tr}
    scene = Scene.from_dict(h)
    engine = engines.with_capability("compiled")[0]
    opts = engines.RunOptions(**engines.parallel_options(engine.name, 1), progress=False)
    with tempfile.TemporaryDirectory() as tmp:
        from demwf.results.result import ResultWriter

        with ResultWriter(Path(tmp) / "result.h5", scene, scene.masses) as w:
            meta = engine.run(scene, tmp, w, opts)
            w.close(meta)
    return {"model": f"{t}/{c}/{r}" + ("/limitForce/tangential_reduce" if lf else ""),
            "compile_time": meta["compile_time"]}


def compile_table() -> dict:
    """Warm compile time of the reference engine per model combination, each in a fresh process."""
    rows = []
    for k in range(len(MODELS)):
        p = subprocess.run([sys.executable, "-m", "demwf.workflows.bench", "--compile-worker", str(k)], capture_output=True,
                           text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        if p.returncode != 0:
            raise EngineError(f"compile worker {MODELS[k]} failed: {_last_line(p.stderr)}")
        rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
    times = [r["compile_time"] for r in rows]
    return {"rows": rows, "max": max(times), "median": sorted(times)[len(times) // 2]}


def format_compile(res: dict) -> str:
    lines = [f"{r['model']:<50} {r['compile_time']:6.2f} s" for r in res["rows"]]
    lines.append(f"{len(res['rows'])} combinations: median {res['median']:.2f} s, max {res['max']:.2f} s")
    return "\n".join(lines)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--compile-worker"]:
        print(json.dumps(_compile_worker(int(sys.argv[2]))))
        sys.exit(0)
    if sys.argv[1:2] == ["--worker"]:
        e, n, s, p = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
        print(json.dumps(_worker(e, n, s, p)))
    elif sys.argv[1:2] == ["--setup-worker"]:
        e, n, s = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
        print(json.dumps(_setup_worker(e, n, s)))
