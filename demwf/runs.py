"""Run directories: hashed, written atomically, reused, never overwritten.

``runs/<experiment>/<hash>/`` holds ``scene.json``, the deck and log (LIGGGHTS),
``result.h5``, ``summary.json`` and PNG plots.  The hash covers the scene, the
engine and everything else that changes the numbers (substitutions, analysis
settings), so the same command finds the same directory and reuses it.

A run is built in a hidden ``.<hash>.tmp-*`` directory and renamed into place
only when the result, summary and plots exist.  A failed run is renamed to
``<hash>.failed-<time>`` (deck and log kept), an interrupted one to
``<hash>.interrupted-<time>``; with ``force`` an existing run is moved to
``<hash>.old-<time>`` before the new one takes its name.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from . import __version__, engines
from .errors import DemwfError, EngineError, InputError
from .result import Result, write_result


@dataclass(frozen=True)
class Outcome:
    path: Path
    summary: dict
    reused: bool


def _stamp() -> str:
    return time.strftime("%Y%m%d-%H%M%S") + f"-{os.getpid()}"


def _json_default(o):
    if hasattr(o, "item"):
        return o.item()
    raise TypeError(f"not JSON-serialisable: {type(o)}")


def write_json(path: Path, data) -> None:
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True, default=_json_default) + "\n")
    os.replace(tmp, path)


def _finish(tmp: Path, final: Path) -> None:
    if final.exists():
        final.rename(final.with_name(f"{final.name}.old-{_stamp()}"))
    tmp.rename(final)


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


def state_point(exp, params: dict, engine: str | None, substitute_restitution=None):
    """(scene or None, hash) of one experiment run."""
    analysis = {k: params[k] for k in exp.analysis_params}
    if exp.compute is not None:
        from hashlib import sha256

        text = json.dumps({"experiment": exp.name, "params": params, "version": 1}, sort_keys=True)
        return None, sha256(text.encode()).hexdigest()[:16]
    try:
        scene = exp.build_scene(params)
    except DemwfError:  # already a one-line input error (InputError is a ValueError too)
        raise
    except ValueError as exc:
        raise InputError(f"{exp.name}: cannot build the scene: {exc}") from None
    extra = {"engine": engine, "analysis": analysis}
    if substitute_restitution is not None:
        extra["substitute_restitution"] = substitute_restitution
    return scene, scene.digest(extra)


def run_experiment(exp, params: dict, engine: str = "liggghts", root="runs", force: bool = False,
                   np_ranks: int = 1, timeout: float | None = None, substitute_restitution: float | None = None,
                   progress: bool = True, threads: int | None = None) -> Outcome:
    """Generate, run and analyse one experiment; return where it lives and its summary.

    ``np_ranks`` (LIGGGHTS MPI ranks) and ``threads`` (reference engine) change
    only round-off, so they are recorded in the result but not in the hash.
    """
    if exp.compute is None:
        eng = engines.get(engine)
    scene, digest = state_point(exp, params, engine if exp.compute is None else None, substitute_restitution)
    if scene is not None and engine == "liggghts":
        # fail on LIGGGHTS-specific input problems before anything is written
        eng.deck_context(scene, substitute_restitution)
    base = Path(root) / exp.name
    final = base / digest
    if not force and is_complete(final):
        return Outcome(final, json.loads((final / "summary.json").read_text()), True)
    base.mkdir(parents=True, exist_ok=True)
    tmp = base / f".{digest}.tmp-{_stamp()}"
    tmp.mkdir()
    try:
        summary = {"experiment": exp.name, "parameters": params, "hash": digest, "demwf_version": __version__}
        if exp.compute is not None:
            values, _files = exp.compute(params, tmp)
            summary.update(values)
        else:
            (tmp / "scene.json").write_text(scene.to_json() + "\n")
            extra = {"threads": threads} if engine == "reference" and threads else {}
            frames, meta = eng.run(scene, exp.template, tmp, np_ranks=np_ranks, timeout=timeout,
                                   substitute_restitution=substitute_restitution, progress=progress, **extra)
            write_result(tmp / "result.h5", frames, scene, meta)
            result = Result(tmp)
            values = exp.analyse(result, params)
            summary.update(values)
            summary.update(result.metadata())
            summary["cohesion"] = scene.contact.cohesion
            exp.plot(result, values, params, tmp)
        write_json(tmp / "summary.json", summary)
    except KeyboardInterrupt:
        tmp.rename(base / f"{digest}.interrupted-{_stamp()}")
        raise
    except DemwfError as exc:
        kept = base / f"{digest}.failed-{_stamp()}"
        tmp.rename(kept)
        (kept / "error.txt").write_text(str(exc).replace(str(tmp), str(kept)) + "\n")
        raise type(exc)(str(exc).replace(str(tmp), str(kept))) from None
    except Exception as exc:
        kept = base / f"{digest}.failed-{_stamp()}"
        tmp.rename(kept)
        (kept / "error.txt").write_text(f"{type(exc).__name__}: {exc}\n")
        raise EngineError(f"{exp.name} failed in analysis: {type(exc).__name__}: {exc} (files kept in {kept})") from exc
    summary["run_dir"] = str(final)
    write_json(tmp / "summary.json", summary)
    _finish(tmp, final)
    return Outcome(final, summary, False)


def generate(exp, params: dict, out_dir, substitute_restitution: float | None = None) -> Path:
    """Write the LIGGGHTS deck and scene.json of one experiment into ``out_dir`` (must not hold a deck)."""
    if exp.compute is not None:
        raise InputError(f"{exp.name} needs no engine: there is no deck to generate (use 'demwf run {exp.name}')")
    from .engines import liggghts

    scene, digest = state_point(exp, params, "liggghts", substitute_restitution)
    out = Path(out_dir) if out_dir is not None else Path("runs") / exp.name / f"deck-{digest}"
    liggghts.deck_context(scene, substitute_restitution)  # input errors before anything is written
    if (out / liggghts.DECK_FILE).exists():
        raise InputError(f"-o {out}: already holds {liggghts.DECK_FILE}; choose a new directory")
    out.mkdir(parents=True, exist_ok=True)
    liggghts.write_deck(scene, exp.template, out, substitute_restitution)
    (out / "scene.json").write_text(scene.to_json() + "\n")
    return out
