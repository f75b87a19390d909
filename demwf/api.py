"""The Python face of demwf: the same functions as the command line, returning Python objects.

    >>> import demwf
    >>> run = demwf.run("pair-tensile", gamma=1e10, engine="reference")
    >>> run.summary["pull_off_force"]          # N
    >>> table = demwf.sweep("pair-tensile", grid={"gamma": [1e9, 1e10]}, engines=["reference"])

Parameters are given as keywords in the units ``demwf params EXPERIMENT`` lists (SI throughout), as numbers
or as the text the command line takes; each is checked against its range before anything runs.
"""

from __future__ import annotations

from pathlib import Path

from demwf import engines, experiments
from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.results.run import Run
from demwf.scene.model import Scene
from demwf.specimens.sources import load_scene
from demwf.workflows import rundirs, runs, sweeps

__all__ = ["run", "run_scene", "sweep", "replicates", "calibrate_pair", "load", "load_scene", "Run"]


def _options(threads, np, substitute_restitution, timeout, progress, **extra) -> RunOptions:
    return RunOptions(np_ranks=np, threads=threads, substitute_restitution=substitute_restitution,
                      timeout=timeout, progress=progress, **extra)


def _recover(runs_dir) -> None:
    """Keep aside the temporaries that processes killed earlier left under ``runs_dir`` (one line each)."""
    rundirs.recover_all(Path(runs_dir))


def run(experiment: str, engine: str = engines.DEFAULT, *, runs_dir="runs", force: bool = False,
        threads: int | None = None, np: int = 1, substitute_restitution: float | None = None,
        timeout: float | None = None, progress: bool = True, vtk: bool = False, wait: bool = True,
        **params) -> Run:
    """Run (or reuse) one experiment, as ``demwf run EXPERIMENT --set NAME=VALUE ...`` does.

    Parameters
    ----------
    experiment : str
        A registered experiment (``demwf list``), e.g. ``"pair-tensile"``.
    engine : str
        ``"liggghts"`` (default) or ``"reference"``.
    runs_dir : str or Path
        Root of the run directories (default ``runs``): the run goes to ``runs_dir/<experiment>/<hash>``.
    force : bool
        Run again even if a finished run of the same hash exists.
    threads : int, optional
        Reference engine: threads (default: 1 below 2000 particles, else all cores).
    np : int
        LIGGGHTS: MPI ranks (default 1).
    substitute_restitution : float, optional
        LIGGGHTS: restitution (0.05, 1] used where the scene's is below its limit (recorded in the result).
    timeout : float, optional
        Time limit of the run [s].
    progress : bool
        Show a progress bar while the engine runs.
    vtk : bool
        Also write VTK files of the frames and tools.
    wait : bool
        When another process is making the same run: wait for it and reuse its result (default), or raise
        :class:`~demwf.errors.InputError` at once (``False``).
    **params
        The experiment's parameters in their units (``demwf params EXPERIMENT``), e.g. ``gamma=1e10``
        [J/m^3].

    Returns
    -------
    Run
        ``.summary`` (SI units), ``.result`` (the lazy result file), ``.plots`` and ``.dir``.
    """
    exp = experiments.get(experiment)
    values = exp.resolve(params)
    opts = _options(threads, np, substitute_restitution, timeout, progress, wait=wait)
    _recover(runs_dir)
    out = runs.run_experiment(exp, values, engine=engine, root=str(runs_dir), force=force, options=opts, vtk=vtk)
    return Run(Path(out.path), out.summary, out.reused)


def run_scene(scene, engine: str = engines.DEFAULT, *, label: str | None = None, runs_dir="runs",
              force: bool = False, threads: int | None = None, np: int = 1,
              substitute_restitution: float | None = None, timeout: float | None = None, progress: bool = True,
              vtk: bool = False, overrides: dict | None = None, wait: bool = True) -> Run:
    """Run (or reuse) a scene of your own, as ``demwf run SCENE_FILE`` does.

    Parameters
    ----------
    scene : Scene, str or Path
        A :class:`~demwf.scene.Scene`, or a scene file (``.toml``, ``.json``, or a directory with
        ``scene.json``).
    engine : str
        ``"liggghts"`` (default) or ``"reference"``.
    label : str, optional
        The directory under ``runs_dir`` (default: the scene's ``experiment`` field).
    overrides : dict, optional
        A scene file only: dotted paths set before validation, e.g. ``{"stages.0.steps": 200}``.
    runs_dir, force, threads, np, substitute_restitution, timeout, progress, vtk, wait
        As for :func:`run`.

    Returns
    -------
    Run
        Its summary holds the engine's figures and the generic statistics of the final state
        (``kinetic_energy`` [J], ``max_speed`` [m/s], per-wall forces [N]).
    """
    if isinstance(scene, Scene):
        if overrides:
            raise InputError("overrides: only for a scene file; change a Scene with scene.replace(...)")
        summary = {"experiment": scene.experiment}
    elif isinstance(scene, (str, Path)):
        path = scene
        scene = load_scene(path, overrides)
        summary = {"scene_file": str(path), "experiment": scene.experiment}
    else:
        raise InputError(f"scene: a Scene or a scene file's path is needed, not {type(scene).__name__}")
    opts = _options(threads, np, substitute_restitution, timeout, progress, wait=wait)
    _recover(runs_dir)
    out = runs.run_scene(scene, label or scene.experiment, engine, opts, str(runs_dir), force, summary=summary,
                         vtk=vtk)
    return Run(Path(out.path), out.summary, out.reused)


def sweep(experiment: str, grid: dict, engines: list[str] | tuple[str, ...] = (engines.DEFAULT,), *,
          workers: int = 1, runs_dir="runs", retry_failed: bool = False, executor: str = "local",
          scheduler: str | None = None, threads: int | None = None, np: int = 1,
          substitute_restitution: float | None = None, timeout: float | None = None, progress: bool = True):
    """Every combination of ``grid``, one run each (resumable: finished points are reused), as ``demwf sweep``.

    Parameters
    ----------
    experiment : str
        A registered experiment or a scene file.
    grid : dict
        Parameter name (or a scene file's dotted path) -> list of values, in the parameter's units.
    engines : list of str
        The engines to run every point on.
    workers : int
        Points run at once (local processes, or dask workers with ``executor="dask"``).  The local processes
        are forked, unless this process has already run a threaded kernel (an earlier :func:`run` of a large
        scene): GNU OpenMP is not fork-safe, so they are then spawned, and a script must keep its top level
        under ``if __name__ == "__main__":``.

    Returns
    -------
    pandas.DataFrame
        One row per point and engine: the grid values, ``status`` (ok / failed / unstable), ``reason``,
        ``run_dir``, ``wall_time`` [s] and every scalar of the run's summary (SI units).  The table is also
        written as CSV and Parquet into the sweep's directory (``table.attrs["sweep_dir"]``).
    """
    if not isinstance(grid, dict) or not grid:
        raise InputError("grid: a dict of parameter -> list of values is needed, e.g. {'gamma': [1e9, 1e10]}")
    text = {k: [str(v) for v in (vals if isinstance(vals, (list, tuple)) else [vals])] for k, vals in grid.items()}
    opts = _options(threads, np, substitute_restitution, timeout, False)
    table, out_dir = sweeps.run(experiment, text, list(engines), root=str(runs_dir), workers=workers,
                                executor=executor, scheduler=scheduler, options=opts, retry_failed=retry_failed,
                                progress=progress)
    table.attrs["sweep_dir"] = str(out_dir)
    return table


def replicates(experiment: str, count: int, engine: str = engines.DEFAULT, *, params: dict | None = None,
               runs_dir="runs", workers: int = 1, executor: str = "local",
               progress: bool = True) -> tuple[dict, "object"]:
    """``demwf run EXPERIMENT --replicates N`` from Python: ``count`` random specimens (seeds ``seed`` ..
    ``seed + count - 1``), the other parameters in ``params`` (one value each).

    Returns
    -------
    (report, table): the statistics per property (n, mean, std, sem, ci95 [the 95 % interval of the mean],
    rel_std; demwf.workflows.replicates) and the DataFrame of the replicates.
    """
    from demwf.workflows import replicates as reps

    _recover(runs_dir)
    report, table, _ = reps.run(experiments.get(experiment), count, engine, params or {}, runs_dir, workers, executor,
                                options=_options(None, 1, None, None, progress), progress=progress)
    return report, table


def error_budget(experiment: str, engine: str = engines.DEFAULT, *, params: dict | None = None, knobs=None,
                 levels: int = 3, runs_dir="runs", workers: int = 1, noise: dict | None = None,
                 progress: bool = True) -> dict:
    """``demwf run EXPERIMENT --error-budget`` from Python: the numerical error of each headline property,
    from the run at ``params`` and the same run with each accuracy knob (``knobs``; default: the experiment's)
    divided by its ratio ``levels - 1`` times (demwf.workflows.budget).

    Returns
    -------
    dict
        ``budget`` (knob -> property -> error [the property's unit, signed: value - extrapolated], rel_error,
        order, observed_order, gci, method), ``combined`` (property -> root sum of squares over the knobs),
        ``summary`` (``<property>_error_<knob>``, ``<property>_error_numerical``) and ``dir``.
    """
    from demwf.workflows import budget

    _recover(runs_dir)
    return budget.run(experiments.get(experiment), engine, params or {}, knobs, levels, runs_dir, workers,
                      options=_options(None, 1, None, None, progress), noise=noise, progress=progress)


def choose_accuracy(experiment: str, tolerance: float, engine: str = engines.DEFAULT, *,
                    params: dict | None = None, runs_dir="runs"):
    """``demwf run EXPERIMENT --accuracy TOL`` from Python, without the run: the cheapest settings that the
    stored convergence records say keep every headline property within the relative error ``tolerance``
    (demwf.workflows.accuracy).

    Returns
    -------
    demwf.workflows.accuracy.Plan
        ``values`` (knob -> value, to pass to :func:`run`), ``errors`` (property -> predicted relative error),
        ``particle_steps`` and ``wall_time`` [s] (predicted, on the record's host), ``lines()`` (the report).

    Raises
    ------
    InputError
        One line, where no record reaches ``tolerance`` or none exists.
    """
    from demwf.workflows import accuracy

    return accuracy.choose(experiments.get(experiment), float(tolerance), engine, dict(params or {}), runs_dir)


def calibrate_pair(targets: dict, free, *, runs_dir="runs", fixed: dict | None = None, bounds: dict | None = None,
                   starts: int = 3, verify: bool = True, progress: bool = True) -> tuple[dict, Path]:
    """``demwf calibrate pair`` from Python: fit the pair's ``free`` parameters to ``targets``.

    Parameters
    ----------
    targets : dict
        name -> value [Pa] or (value [Pa], relative uncertainty); names: bridge_modulus, bridge_strength,
        bridge_shear_modulus, shear_strength.
    free : list of str
        Of gamma, r_cohesion, tangential_scale, mu, shear_modulus.
    fixed : dict, optional
        Other parameters of the pair tests (radius [m], A_bridge [m^2], ceramic_fraction, ...).
    bounds : dict, optional
        name -> (lo, hi) (r_cohesion: the offset delta / d0).

    Returns
    -------
    (report, directory): the report (demwf.workflows.calibration) and ``runs_dir/calibrations/pair/<hash>``.
    """
    from demwf.workflows import calibration

    ts = [calibration.Target(k, *(v if isinstance(v, tuple) else (v,))) for k, v in targets.items()]
    for t in ts:
        calibration.parse_target(f"{t.name}={t.value}")  # the same one-line checks as the command line
    return calibration.run_pair(ts, list(free), fixed, bounds, runs_dir, starts, verify, progress)


def calibrate_bulk(experiment: str, targets: dict, free: dict, *, runs_dir="runs", fixed: dict | None = None,
                   noise: dict | None = None, validate: str | None = None, engine: str = "reference",
                   budget: int = 60, workers: int = 1, seed: int = 0, progress: bool = True) -> tuple[dict, Path]:
    """``demwf calibrate bulk`` from Python: level 2, the ``free`` parameters fitted to summary keys of
    ``experiment`` through a Gaussian-process surrogate with asynchronous sequential design
    (demwf.workflows.bulk).

    Parameters
    ----------
    experiment : str
        e.g. ``"bend-3pt"``.
    targets : dict
        summary key -> value (in the key's unit) or (value, relative uncertainty).
    free : dict
        parameter -> (lo, hi) search range (searched in log; both positive).
    fixed : dict, optional
        Other parameters of the experiment (e.g. the level-1 result, ``preset``).
    noise : dict, optional
        target -> relative scatter over specimens, carried as the surrogate's noise.
    validate : str, optional
        A summary key left out of the fit, predicted at the best set and compared with its run.

    Returns
    -------
    (report, directory): the report and ``runs_dir/calibrations/bulk/<hash>`` (resumable: a second call with a
    larger ``budget`` adds evaluations only).
    """
    from demwf.workflows import bulk, calibration

    ts = [calibration.Target(k, *(v if isinstance(v, tuple) else (v,))) for k, v in targets.items()]
    problem = bulk.BulkProblem(experiment, ts, [bulk.Free(k, float(lo), float(hi)) for k, (lo, hi) in free.items()],
                               fixed, noise, validate)
    return bulk.calibrate(problem, engine, runs_dir, workers, budget, seed, progress)


def load(run_dir) -> Run:
    """The finished run in ``run_dir`` (a directory under ``runs/``), with its summary; its result is read
    when first asked for (``.result``)."""
    return Run.load(run_dir)
