"""Parameter sweeps: every combination of a grid is one run directory, resumable, on local processes or dask.

A sweep is the product of its grid (``NAME=V1,V2,...`` per parameter of an
experiment, or dotted paths of a scene file) and its engines.  Each point is
an ordinary run (:func:`demwf.workflows.runs.run_experiment` / :func:`~demwf.workflows.runs.run_scene`)
in ``ROOT/<experiment>/<hash>``, so a finished point is never computed again:
a killed sweep started again takes the finished points from disk and runs
the rest.  A point that fails (bad parameters, an engine failure, a NaN) is
a row with ``status = "failed"`` and its ``reason``; the failure is kept on
disk (``<hash>.failed-*/error.txt``) and is not run again unless
``retry_failed``.  A point whose summary says ``stable = False`` is a row
with ``status = "unstable"``.

The table (pandas) has one row per point: ``point`` (index in the grid),
``engine``, every parameter of the experiment under its name (typed; for a
scene file the grid's dotted paths), every scalar summary value, ``wall_time`` [s], ``particle_steps``, ``status``, ``reason``,
``reused`` and ``run_dir``; :func:`run` writes it as ``results.csv`` and
``results.parquet`` into ``ROOT/sweeps/<sweep hash>/`` with the sweep's
definition (``sweep.json``), rewritten as points finish.

Executors: ``local`` (default) runs ``workers`` points at a time in
separate processes (``concurrent.futures``; one process per point, so a
point's Numba compile cache and memory go with it); ``dask`` sends the
points to a ``dask.distributed`` scheduler (``scheduler`` = its address;
none: a local cluster of ``workers`` processes is started and closed).  A
point may itself use several cores (``--threads`` of the reference engine,
``--np`` ranks of LIGGGHTS): give each worker that many cores, so workers x
threads (or ranks) should not exceed the cores of a machine.

The cores are a knob too: the grid names ``threads`` (reference engine) and
``np`` (LIGGGHTS ranks) are run options, not parameters; a point that sets
one runs with ``RunOptions.time_cores``, so it is a run of its own with its
own wall time (otherwise a run that differs only in its cores is reused).
An experiment's own parameter of the same name would take precedence.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import math
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from demwf.engines import ENGINES, RunOptions
from demwf.errors import DemwfError, EngineError, InputError
from demwf.scene.files import is_scene_file
from demwf.specimens.sources import load_scene
from demwf.workflows import rundirs

#: grid names that are run options of a point (each a positive integer): name -> RunOptions field
OPTION_KNOBS = {"threads": "threads", "np": "np_ranks"}


def option_knobs(target: str, names) -> list[str]:
    """The names of ``names`` that are run options (OPTION_KNOBS) rather than parameters of ``target``."""
    from demwf import experiments

    own = set() if is_scene_file(target) else {p.name for p in experiments.get(target).params}
    return [n for n in names if n in OPTION_KNOBS and n not in own]


def cores_value(name: str, value: str) -> int:
    """The core count ``value`` of grid name ``name`` (a whole number >= 1; a one-line error otherwise)."""
    try:
        v = int(value)
    except ValueError:
        v = 0
    if v < 1 or str(v) != value.strip():
        raise InputError(f"--grid {name}={value}: allowed values whole numbers in [1, inf)")
    return v


@dataclass(frozen=True)
class Point:
    """One sweep point: the experiment (or scene file), its overrides and the engine."""

    index: int
    target: str
    overrides: dict
    engine: str


def parse_grid(items) -> dict[str, list[str]]:
    """``["NAME=V1,V2", ...]`` -> {NAME: [V1, V2]} (one-line errors naming the item)."""
    grid: dict[str, list[str]] = {}
    for item in items or []:
        if "=" not in item or not item.split("=", 1)[0].strip():
            raise InputError(f"--grid {item!r}: expected NAME=V1,V2,...")
        name, values = item.split("=", 1)
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not vals:
            raise InputError(f"--grid {item!r}: give at least one value")
        if name.strip() in grid:
            raise InputError(f"--grid {name.strip()}: given twice")
        grid[name.strip()] = vals
    return grid


def points(target: str, grid: dict[str, list[str]], engines: list[str]) -> list[Point]:
    """Every combination of ``grid`` on every engine, checked at the door (unknown names, bad values)."""
    from demwf import experiments

    for e in engines:
        if e not in ENGINES:
            raise InputError(f"--engine {e!r}: allowed values {', '.join(ENGINES)}")
    opt = option_knobs(target, grid)
    for name in opt:
        for v in grid[name]:
            cores_value(name, v)
    if not is_scene_file(target):
        exp = experiments.get(target)
        for name, vals in grid.items():
            if name in opt:
                continue
            par = exp.param(name)
            for v in vals:
                par.parse(v)
    names = list(grid)
    out = []
    for combo in itertools.product(*(grid[n] for n in names)):
        for e in engines:
            out.append(Point(len(out), target, dict(zip(names, combo)), e))
    return out


def sweep_id(target: str, grid: dict, engines: list[str], options: RunOptions) -> str:
    numbers = {k: v for k, v in asdict(options).items() if k not in ("progress", "timeout", "wait")}
    text = json.dumps({"target": target, "grid": grid, "engines": engines, "options": numbers}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_point(point: Point, root: str, options: dict, retry_failed: bool = False, marks: str | None = None) -> dict:
    """Run (or reuse) one point; return its row.  Never raises for a failing point.

    ``marks``: a directory where the point leaves ``<index>`` (holding its process id) while it runs, so that
    a sweep whose worker died can tell which points were running in it."""
    global _RUNNING
    mark = Path(marks) / str(point.index) if marks else None
    if mark is not None:
        mark.write_text(f"{os.getpid()}\n")
    _RUNNING = True
    try:
        return _run_point(point, root, options, retry_failed)
    finally:
        _RUNNING = False
        if mark is not None:
            mark.unlink(missing_ok=True)


_RUNNING = False


def _pool_worker() -> None:
    """Initializer of a local pool's processes.  When one worker dies, concurrent.futures stops the others with
    SIGTERM: a point running there unwinds as interrupted (its run kept aside, its mark removed: it was not
    the cause), an idle worker just exits."""
    import signal

    from demwf import interrupts

    def on_term(signum, frame):
        if not _RUNNING:
            os._exit(128 + signum)
        interrupts.handler(signum, frame)

    signal.signal(signal.SIGTERM, on_term)


def _run_point(point: Point, root: str, options: dict, retry_failed: bool) -> dict:
    from demwf import experiments
    from demwf.workflows import runs

    row = {"point": point.index, "engine": point.engine, **point.overrides}
    t0 = time.perf_counter()
    try:
        opt = option_knobs(point.target, point.overrides)
        cores = {OPTION_KNOBS[n]: cores_value(n, point.overrides[n]) for n in opt}
        row.update({n: cores[OPTION_KNOBS[n]] for n in opt})
        opts = RunOptions(**{**options, **cores, "progress": False, "time_cores": bool(cores) or options.get(
            "time_cores", False)})
        overrides = {k: v for k, v in point.overrides.items() if k not in opt}
        if is_scene_file(point.target):

            scene = load_scene(point.target, overrides)
            label, build = scene.experiment, (lambda: runs.run_scene(
                scene, scene.experiment, point.engine, opts, root, summary={"scene_file": point.target,
                                                                            "experiment": scene.experiment}))
            digest = _digest_of(scene, point.engine, opts, None)
        else:
            exp = experiments.get(point.target)
            params = exp.resolve(overrides)
            row.update({k: v for k, v in params.items() if _scalar(v)})  # every parameter, typed
            label = exp.name
            build = lambda: runs.run_experiment(exp, params, engine=point.engine, root=root,  # noqa: E731
                                                options=opts)
            digest = runs.experiment_digest(exp, params, point.engine, opts)
        if digest and not retry_failed:
            failed = _recorded_failure(Path(root) / label, digest)
            if failed is not None:
                row.update(status="failed", reason=failed[1], reused=True, run_dir=str(failed[0]))
                return row
        out = build()
        s = out.summary
        row.update({k: v for k, v in s.items() if _scalar(v) and k not in row})
        unstable = s.get("stable") is False
        row.update(reused=out.reused, run_dir=str(out.path), status="unstable" if unstable else "ok",
                   reason=f"fails its stability criterion ({s.get('stable_criterion', 'stable')})" if unstable else "")
    except (DemwfError, Exception) as exc:  # a failing point is a result, not the end of the sweep
        row.update(status="failed", reason=f"{type(exc).__name__}: {exc}", reused=False)
    row.setdefault("wall_time", time.perf_counter() - t0)
    return row


def _scalar(v) -> bool:
    return isinstance(v, (bool, int, float, str)) or v is None


def _digest_of(scene, engine, opts, analysis) -> str:
    from demwf import engines
    from demwf.workflows import runs

    return runs.scene_digest(scene, engines.get(engine), opts, analysis)


def _recorded_failure(base: Path, digest: str):
    """(directory, reason) of the latest kept failure of run ``digest``, or None."""
    kept = sorted(base.glob(f"{digest}.failed-*"))
    if not kept:
        return None
    err = kept[-1] / "error.txt"
    return kept[-1], (err.read_text().strip() if err.exists() else "failed (no error.txt)")


def run(target: str, grid: dict[str, list[str]], engines: list[str], root="runs", workers: int = 1,
        executor: str = "local", scheduler: str | None = None, options: RunOptions = RunOptions(),
        retry_failed: bool = False, progress: bool = True):
    """Run every point of the sweep (see the module docstring); return (table, sweep directory)."""
    from tqdm import tqdm

    if workers < 1:
        raise InputError(f"--workers = {workers}: allowed range [1, inf)")
    if executor not in ("local", "dask"):
        raise InputError(f"--executor = {executor!r}: allowed values local, dask")
    pts = points(target, grid, engines)
    rundirs.recover_all(Path(root))
    sid = sweep_id(target, grid, engines, options)
    out_dir = Path(root) / "sweeps" / sid
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "sweep.json").write_text(json.dumps(
        {"target": target, "grid": grid, "engines": engines, "points": len(pts), "root": str(root),
         "options": {k: v for k, v in asdict(options).items() if k != "progress"}}, indent=1, default=str) + "\n")
    opts = {k: v for k, v in asdict(options).items()}
    rows: list[dict] = []
    bar = tqdm(total=len(pts), unit="point", desc=f"sweep {Path(target).name}", disable=not progress or None)

    def done(row):
        rows.append(row)
        bar.update(1)
        bar.set_postfix_str(f"failed {sum(r['status'] == 'failed' for r in rows)}", refresh=False)
        _write(rows, out_dir)

    marks = out_dir / ".running"
    marks.mkdir(exist_ok=True)
    args = (str(root), opts, retry_failed, str(marks))
    try:
        if executor == "local" and workers == 1:
            for p in pts:
                done(run_point(p, *args))
        elif executor == "local":
            _local_pool(pts, workers, args, marks, done)
        else:
            _dask(pts, workers, scheduler, args, done, len(pts))
    finally:
        bar.close()
        rundirs.recover_all(Path(root))  # what a dead worker left is kept aside now, not at the next start
    table = _table(rows)
    return table, out_dir


#: a point whose worker dies while running it is run once more; a second death records it as failed
ATTEMPTS = 2
DIED = (f"the worker process running it died {ATTEMPTS} times (killed from outside, out of memory, or a crash "
        "in the engine); the rest of the sweep went on")


def _failed_row(p: Point, reason: str) -> dict:
    return {"point": p.index, "engine": p.engine, **p.overrides, "status": "failed", "reason": reason,
            "reused": False, "wall_time": float("nan")}


def pool_context():
    """The multiprocessing context of local worker pools: ``fork`` (fast, nothing re-imported), unless this
    process has already run a threaded Numba kernel.  Numba's OpenMP layer (GNU libgomp) is not fork-safe, and
    a forked worker aborts with 'fork() called from a process already using GNU OpenMP'; such a process gets
    ``spawn`` instead.  A script that runs demwf.run then demwf.sweep must then keep its top level under
    ``if __name__ == "__main__":``, as spawn re-imports it."""
    import multiprocessing

    try:
        import numba

        numba.threading_layer()  # raises ValueError while no parallel kernel has run here
    except (ImportError, ValueError):
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _local_pool(pts, workers, args, marks: Path, done) -> None:
    """The points on a process pool.  A worker that dies breaks the whole pool (concurrent.futures stops the
    other workers): the points still marked as running in ``marks`` were in the worker that died and get a
    strike (the others unwound and removed their marks: :func:`_pool_worker`); every unfinished point goes to
    a new pool; a point with ATTEMPTS strikes is a failed row."""
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    strikes: dict[int, int] = {}
    pending = list(pts)
    while pending:
        with ProcessPoolExecutor(max_workers=workers, initializer=_pool_worker, mp_context=pool_context()) as pool:
            futs = {pool.submit(run_point, p, *args): p for p in pending}
            pending = []
            for f in as_completed(futs):
                try:
                    done(f.result())
                except BrokenProcessPool:
                    pending.append(futs[f])
        for p in list(pending):
            mark = marks / str(p.index)
            if mark.exists():
                mark.unlink()
                strikes[p.index] = strikes.get(p.index, 0) + 1
                if strikes[p.index] >= ATTEMPTS:
                    pending.remove(p)
                    done(_failed_row(p, DIED))
        if pending:
            print(f"demwf: a sweep worker died; {len(pending)} unfinished point(s) go to new workers",
                  file=sys.stderr)


def _dask(pts, workers, scheduler, args, done, total) -> None:
    """The points on dask.distributed.  A worker that dies takes its point to another worker once (the
    scheduler's ``allowed-failures``, set to ATTEMPTS - 1 on the local cluster demwf starts); a point that
    kills ATTEMPTS workers is a failed row (an external scheduler keeps its own settings: start it with
    ``DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES=1`` and ``..._WORKER_SATURATION=1.0`` for the same).
    A scheduler that cannot be reached, or that goes away, is one line: the finished points are on disk, and
    the same sweep started again resumes from them."""
    from concurrent.futures import CancelledError

    import dask
    from distributed import Client, LocalCluster, as_completed
    from distributed.scheduler import KilledWorker

    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL)  # the one line below says what went wrong, not dask's log of it
    cluster = None
    finished = 0
    try:
        # worker-saturation 1: a worker holds only the point it runs, so a worker's death counts against that
        # point alone (at dask's default, 1.1, the next point waits queued on the worker and is blamed too)
        with dask.config.set({"distributed.scheduler.allowed-failures": ATTEMPTS - 1,
                              "distributed.scheduler.worker-saturation": 1.0}):
            if scheduler is None:
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
            try:
                client = Client(scheduler or cluster, timeout=DASK_CONNECT)
            except (OSError, TimeoutError) as exc:
                raise InputError(f"--scheduler {scheduler}: no dask scheduler answers there "
                                 f"({type(exc).__name__}: {' '.join(str(exc).split())[:200]}); start it "
                                 "(dask scheduler) or leave --scheduler out for a local cluster") from None
        try:
            futs = {client.submit(run_point, p, *args, pure=False): p for p in pts}
            for f in as_completed(futs):
                try:
                    done(f.result())
                except KilledWorker:
                    done(_failed_row(futs[f], DIED))
                finished += 1
        finally:
            client.close()
    except (OSError, TimeoutError, CancelledError) as exc:
        raise EngineError(f"the dask scheduler went away after {finished} of {total} points "
                          f"({type(exc).__name__}); the finished points are kept: run the same sweep again to "
                          "resume") from None
    finally:
        if cluster is not None:
            cluster.close()
        quiet.setLevel(level)


#: seconds to wait for a dask scheduler to answer
DASK_CONNECT = 20


def _table(rows):
    import pandas as pd

    t = pd.DataFrame(rows)
    if len(t):
        t = t.sort_values("point").reset_index(drop=True)
    return t


def _write(rows, out_dir: Path) -> None:
    """results.csv and results.parquet, written atomically (a killed sweep leaves a complete table)."""
    t = _table(rows)
    for name, write in (("results.csv", lambda p: t.to_csv(p, index=False)),
                        ("results.parquet", lambda p: _parquet(t, p))):
        tmp = out_dir / f".{name}.part"
        write(tmp)
        os.replace(tmp, out_dir / name)


def _parquet(t, path) -> None:
    # mixed-type columns (a value in one experiment, text in another) go to Parquet as text
    t = t.copy()
    for c in t.columns:
        if t[c].dtype == object:
            t[c] = t[c].map(lambda v: v if v is None or isinstance(v, str) or (isinstance(v, float) and math.isnan(v))
                            else str(v))
    t.to_parquet(path, index=False)
