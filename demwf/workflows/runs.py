"""Run directories: hashed, written atomically, reused, never overwritten.

``runs/<experiment>/<hash>/`` holds ``scene.json`` and ``particles.h5`` (the
Scene), the engine's inputs and log (LIGGGHTS: ``deck.in``, ``data.txt``,
``meshes/``, ``log.liggghts``), ``result.h5``, ``summary.json`` and PNG
plots.  The hash covers the scene (header and particle table), the engine,
the options that change its numbers and the analysis settings, so the same
command finds the same directory and reuses it.

A run is built in a hidden ``.<hash>.tmp-*`` directory, under the hash's lock
(:mod:`demwf.workflows.rundirs`: one writer per hash; a second identical
request waits and reuses), and renamed into place only when the result,
summary and plots exist.  A failed run is renamed to ``<hash>.failed-<time>``
(inputs, log and ``error.txt`` kept), an interrupted one (Ctrl-C, SIGTERM, or
found orphaned after ``kill -9``) to ``<hash>.interrupted-<time>``; with
``force`` an existing run is moved to ``<hash>.old-<time>`` before the new one
takes its name.
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from demwf import engines
from demwf.engines import RunOptions
from demwf.errors import DemwfError, EngineError, InputError
from demwf.results.result import Result, ResultWriter
from demwf.version import __version__
from demwf.workflows import rundirs


@dataclass(frozen=True)
class Outcome:
    path: Path
    summary: dict
    reused: bool


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o)}")


def write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n")
    os.replace(tmp, path)


def is_complete(path: Path) -> bool:
    """True when ``path`` holds a finished run (summary and, if any, a complete result)."""
    if not (path / "summary.json").exists():
        return False
    if (path / "scene.json").exists():
        try:
            Result(path)
        except (OSError, ValueError):
            return False
    return True


def _reuse(final: Path, waited: bool) -> Outcome | None:
    """The finished run ``final`` to reuse, or None."""
    if not is_complete(final):
        return None
    if waited:
        print(f"demwf: reusing {final}, just made by another process", file=sys.stderr)
    return Outcome(final, json.loads((final / "summary.json").read_text()), True)


def scene_digest(scene, engine, options: RunOptions, analysis: dict | None = None) -> str:
    """The run's hash: scene, engine, the engine options that change numbers, analysis settings."""
    extra = {"engine": engine.name, "analysis": analysis or {}}
    extra.update(engine.hash_options(options))
    if options.time_cores:
        extra["cores"] = {"threads": options.threads, "np_ranks": options.np_ranks}
    return scene.digest(extra)


def run_scene(scene, label: str, engine: str = engines.DEFAULT, options: RunOptions = RunOptions(), root="runs",
              force: bool = False, analyse: Callable | None = None, plot: Callable | None = None,
              analysis: dict | None = None, summary: dict | None = None, t_start: float | None = None,
              vtk: bool = False) -> Outcome:
    """Run ``scene`` into ``root/label/<hash>`` and return where it lives and its summary.

    ``analyse(result) -> dict`` and ``plot(result, values, out_dir)`` make the
    summary values and figures (default: :func:`generic_summary`, no plots);
    ``analysis`` (settings of the analysis) enters the hash; ``summary``
    holds fixed entries (experiment, parameters).  Nothing is written before
    the engine has accepted the scene.
    """
    t_start = time.perf_counter() if t_start is None else t_start
    eng = engines.get(engine)
    engines.check(eng, scene, options)  # refuse what the engine cannot run before anything is written
    digest = scene_digest(scene, eng, options, analysis)
    base = Path(root) / label
    final = base / digest
    if not force and (done := _reuse(final, False)):
        return done
    with rundirs.held(base, digest, options.wait) as waited:
        if not force and (done := _reuse(final, waited)):
            return done
        tmp = rundirs.new_temporary(base, digest)
        try:
            out = dict(summary or {}, hash=digest, demwf_version=__version__)
            scene.save(tmp)
            result = _execute(scene, eng, tmp, options, t_start)
            prepare_time = result.prepare_time
            values = (analyse or generic_summary)(result)
            out.update(values)
            out.update(result.metadata())
            out["prepare_time"] = prepare_time
            out["cohesion"] = scene.contact.cohesion
            if plot is not None:
                plot(result, values, tmp)
            if vtk:
                from demwf.results.vtk import export

                export(tmp)
            write_json(tmp / "summary.json", out)
        except KeyboardInterrupt:
            rundirs.keep_aside(tmp, final, "interrupted")
            raise
        except DemwfError as exc:
            kept = rundirs.keep_aside(tmp, final, "failed")
            _note(kept, str(exc).replace(str(tmp), str(kept)))
            raise type(exc)(str(exc).replace(str(tmp), str(kept))) from None
        except OSError as exc:  # the disk full, a quota, a file system gone read-only, while writing the run
            kept = rundirs.keep_aside(tmp, final, "failed")
            reason = (f"{label}: writing the run failed: {os_reason(exc)} (files kept in {kept}, not complete)"
                      .replace(str(tmp), str(kept)))
            _note(kept, reason)
            raise EngineError(reason) from None
        except Exception as exc:
            kept = rundirs.keep_aside(tmp, final, "failed")
            _note(kept, f"{type(exc).__name__}: {exc}")
            raise EngineError(f"{label} failed after the engine run: {type(exc).__name__}: {exc} "
                              f"(files kept in {kept})") from exc
        out["run_dir"] = str(final)
        write_json(tmp / "summary.json", out)
        rundirs.finish(tmp, final)
        return Outcome(final, out, False)


def os_reason(exc: OSError) -> str:
    """One line for an OSError: the system's words for its errno (h5py's messages run over several lines)."""
    if exc.errno:
        words = exc.strerror if exc.strerror and "\n" not in exc.strerror else os.strerror(exc.errno)
        where = f" ({exc.filename})" if exc.filename else ""
        return f"{words} [errno {exc.errno}]{where}"
    return " ".join(str(exc).split())


def _note(kept: Path, reason: str) -> None:
    """``error.txt`` in the kept run; on a full disk the reason is still raised, only this note is lost."""
    try:
        (kept / "error.txt").write_text(reason + "\n")
    except OSError:
        pass


def execute(scene, engine, out_dir, options: RunOptions = RunOptions(progress=False),
            t_start: float | None = None) -> Result:
    """Run ``scene`` on ``engine`` (a name or an engine) in the existing directory ``out_dir``: check, write the
    engine's inputs, run, write ``result.h5``; no hashing, no summary.  Returns the Result, with
    ``prepare_time`` [s] (from ``t_start``, or now, to the engine start) set on it."""
    t_start = time.perf_counter() if t_start is None else t_start
    eng = engines.get(engine) if isinstance(engine, str) else engine
    engines.check(eng, scene, options)
    return _execute(scene, eng, Path(out_dir), options, t_start)


def _execute(scene, eng, out_dir: Path, options: RunOptions, t_start: float) -> Result:
    """:func:`execute` for a scene the engine has already accepted."""
    eng.write_inputs(scene, out_dir, options)
    prepare_time = time.perf_counter() - t_start
    with ResultWriter(out_dir / "result.h5", scene, scene.masses) as writer:
        meta = eng.run(scene, out_dir, writer, options)
        writer.close(meta)
    result = Result(out_dir)
    result.prepare_time = prepare_time
    return result


def generic_summary(result) -> dict:
    """Summary of any run: final kinetic energy and speed, peak force on each recorded wall."""
    import numpy as np

    f = result.final
    m = result.particles["mass"]
    r = result.particles["radius"]
    v, w = f["velocity"], f["omega"]
    out = {
        "n_particles": int(len(m)),
        "kinetic_energy": 0.5 * float((m * (v * v).sum(1)).sum()) + 0.5 * float((0.4 * m * r * r * (w * w).sum(1)).sum()),
        "max_speed": float(np.sqrt((v * v).sum(1)).max()),
    }
    for name in result.wall_names:
        F = result.wall(name)["force"]
        out[f"{name}_max_force"] = float(np.linalg.norm(F, axis=1).max())
        out[f"{name}_final_force_z"] = float(F[-1, 2])
    return out


def run_experiment(exp, params: dict, engine: str = engines.DEFAULT, root="runs", force: bool = False,
                   options: RunOptions = RunOptions(), vtk: bool = False, least_physics: bool = False) -> Outcome:
    """Generate, run and analyse one registered experiment; return where it lives and its summary.

    ``least_physics``: drop the contact sub-models that cannot act in the scene (demwf.physics.economy.least_physics;
    the summary's ``least_physics`` lists them)."""
    base = {"experiment": exp.name, "parameters": params}
    if exp.compute is not None:
        return _run_compute(exp, params, root, force, base, options.wait)
    from demwf.workflows.accuracy import error_bars

    bars = error_bars(exp, params, engine, root)  # at a recorded setting: the records' error bars
    if exp.prepare is not None:
        engines.get(engine).check_parameters(params, options)  # refused before the specimen is made
        params = prepared(exp, params, root, options)
        base = {"experiment": exp.name, "parameters": params}
    base.update(bars)
    analysis = {k: params[k] for k in exp.analysis_params}  # after prepare: what it resolves is analysed
    t0 = time.perf_counter()
    scene = build(exp, params)
    caveat = exp.caveat(params) if exp.caveat is not None else None
    if caveat:
        print(f"demwf: note: {exp.name}: {caveat}", file=sys.stderr)
        base["caveat"] = caveat
    subs = exp.preset_substitutions(params)
    if subs:
        print(f"demwf: note: {exp.name} preset {params['preset']}: " + "; ".join(subs), file=sys.stderr)
        base["preset_substitutions"] = "; ".join(subs)
    if least_physics:
        from demwf.physics.economy import least_physics as economise

        scene, dropped = economise(scene)
        base["least_physics"] = "; ".join(c.reason for c in dropped) or "nothing to drop"
    options = _with_template(exp, options)
    return run_scene(scene, exp.name, engine, options, root, force,
                     analyse=(lambda r: exp.analyse(r, params)) if exp.analyse else None,
                     plot=(lambda r, v, d: exp.plot(r, v, params, d)) if exp.plot else None,
                     analysis=analysis, summary=base, t_start=t0, vtk=vtk)


def prepared(exp, params: dict, root="runs", options: RunOptions = RunOptions()) -> dict:
    """``params`` after the experiment's prepare step (its specimen made or reused); unchanged without one."""
    if exp.prepare is None:
        return params
    from demwf import experiments

    # prerequisites are reused when finished, never forced; one specimen serves every core count
    shared = RunOptions(**{**options.__dict__, "time_cores": False})

    def run(name, p, eng):
        sub = experiments.get(name)
        return run_experiment(sub, sub.resolve(p), engine=eng, root=root, options=shared)

    return exp.prepare(dict(params), run)


def _with_template(exp, options: RunOptions) -> RunOptions:
    return RunOptions(**{**options.__dict__, "template": exp.template or "base.in.j2"})


def experiment_digest(exp, params: dict, engine: str, options: RunOptions = RunOptions()) -> str | None:
    """The hash :func:`run_experiment` will give this run, or None when it cannot be known before running
    (an engine-free experiment, prerequisite runs, a scene that cannot be built)."""
    if exp.compute is not None:
        return None
    try:
        if exp.prepare is not None:
            params = exp.prepare(dict(params), _no_run)  # a prepare step that needs a run: no digest yet
        scene = build(exp, params)
    except DemwfError:
        return None
    return scene_digest(scene, engines.get(engine), _with_template(exp, options),
                        {k: params[k] for k in exp.analysis_params})


class _NeedsRun(DemwfError):
    """A prepare step asked for a run where none may be made."""


def _no_run(*args, **kwargs):
    raise _NeedsRun("the prepare step needs a run")


def build(exp, params: dict):
    """The experiment's Scene for ``params`` (a one-line InputError when it cannot be built)."""
    from pydantic import ValidationError

    from demwf.scene.model import format_validation_error

    try:
        return exp.build_scene(params)
    except DemwfError:
        raise
    except ValidationError as exc:
        raise InputError(f"{exp.name}: the parameters give an invalid scene: {format_validation_error(exc)}") from None
    except ValueError as exc:
        raise InputError(f"{exp.name}: cannot build the scene: {exc}") from None
    except ArithmeticError as exc:  # overflow, division by zero: values far outside what the recipe was made for
        defaults = {p.name: p.default for p in exp.params}
        changed = ", ".join(f"{k} = {v}" for k, v in params.items() if k in defaults and v != defaults[k])
        raise InputError(f"{exp.name}: the parameters ({changed or 'the defaults'}) give numbers out of range "
                         f"({type(exc).__name__}: {exc}); choose values nearer the defaults") from None


def _run_compute(exp, params, root, force, base, wait: bool) -> Outcome:
    from hashlib import sha256

    text = json.dumps({"experiment": exp.name, "params": params, "version": 1}, sort_keys=True)
    digest = sha256(text.encode()).hexdigest()[:16]
    top = Path(root) / exp.name
    final = top / digest
    if not force and (done := _reuse(final, False)):
        return done
    with rundirs.held(top, digest, wait) as waited:
        if not force and (done := _reuse(final, waited)):
            return done
        tmp = rundirs.new_temporary(top, digest)
        try:
            values, _files = exp.compute(params, tmp)
            out = dict(base, hash=digest, demwf_version=__version__, **values)
        except BaseException:
            rundirs.keep_aside(tmp, final, "failed")
            raise
        out["run_dir"] = str(final)
        write_json(tmp / "summary.json", out)
        rundirs.finish(tmp, final)
        return Outcome(final, out, False)


#: the engine tag of a generated deck's directory name (``runs/<experiment>/deck-<digest>``)
DECK_ENGINE = engines.GENERATES


def generate(scene, out_dir, options: RunOptions = RunOptions()) -> Path:
    """Write the LIGGGHTS inputs (deck, data file, meshes) and the scene into ``out_dir`` (must hold no deck)."""
    eng = engines.get(engines.GENERATES)
    engines.check(eng, scene, options)  # input errors before anything is written
    out = Path(out_dir)
    if (out / eng.main_input).exists():
        raise InputError(f"-o {out}: already holds {eng.main_input}; choose a new directory")
    out.mkdir(parents=True, exist_ok=True)
    eng.write_inputs(scene, out, options)
    scene.save(out)
    return out
