"""Engines: one small interface, two implementations.

An engine is an object with

``name``
    as typed after ``--engine``;
``capabilities``
    a :class:`Capabilities` record of what it can run;
``check(scene, options) -> dict``
    raise :class:`~demwf.errors.InputError` for a scene it cannot run (called
    before anything is written); return the substitutions it will make;
``check_parameters(params, options) -> None``
    refuse an experiment's physical parameters it cannot take (e.g. a restitution out of its range) before
    the experiment's specimen is made, so a refusal costs seconds, not the specimen;
``hash_options(options) -> dict``
    the options that change its numbers (they enter the run's hash);
``write_inputs(scene, run_dir, options) -> list[Path]``
    the input files it needs (a LIGGGHTS deck, data file and meshes; none for
    the reference engine);
``run(scene, run_dir, writer, options) -> dict``
    run the scene, streaming samples and frames into the
    :class:`~demwf.results.result.ResultWriter`, and return the metadata; it holds at least
    ``engine``, ``engine_version``, ``wall_time`` [s] (the engine's whole run), ``setup_time`` [s] (before
    its first step) and ``loop_time`` [s] (its time-stepping loops alone).

:func:`check` applies the capability checks common to both, then the
engine's own.  ``liggghts`` writes a deck and runs the external binary;
``reference`` is demwf's Numba engine (package ``demwf_engine``, the repository's ``engine/``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from demwf.errors import InputError
from demwf.scene.plan import moving_walls

ENGINES = ("liggghts", "reference")

#: the engine ``demwf run``, ``demwf sweep`` and :func:`demwf.run` use when none is named: LIGGGHTS, the
#: production code whose decks demwf exists to write
DEFAULT = "liggghts"
#: the engine whose input files ``demwf generate`` writes (a LIGGGHTS deck, data file and meshes)
GENERATES = "liggghts"
#: the engine the many-run charts (``demwf chart``) use when none is named: the reference engine, exact walls
#: and no process start per run
CHART_DEFAULT = "reference"


@dataclass(frozen=True)
class Capabilities:
    """What an engine can run."""

    cohesion: tuple[str, ...]
    restitution: str  # allowed range, as text
    moving_walls: bool
    wall_kinds: tuple[str, ...] = ("plane", "cylinder")
    insertion: bool = False
    bond_laws: tuple[str, ...] = ()
    bond_contact: tuple[str, ...] = ()
    prescribed_spin: bool = False
    notes: tuple[str, ...] = field(default_factory=tuple)
    #: what a core count means to it: "threads" (RunOptions.threads, ``--threads``) or "ranks" (MPI:
    #: RunOptions.np_ranks, ``--np``)
    parallelism: str = "threads"
    #: walls as exact planes and cylinders (False: moving walls as triangle meshes)
    exact_walls: bool = False
    #: runs inside demwf's own process (its peak memory is that process'); False: an external program
    in_process: bool = False
    #: offers ``profile_parts(scene)`` and ``profile_threads(scene, threads)`` (``demwf bench parts|threads``)
    profiling: bool = False
    #: compiles its kernels (a warm start is worth measuring: ``demwf bench compile``)
    compiled: bool = False


@dataclass(frozen=True)
class RunOptions:
    """Options of one run; each engine uses those it knows.

    ``np_ranks`` (LIGGGHTS MPI ranks), ``threads`` and ``kernel`` (reference
    engine: ``block`` sweep or the ``scalar`` contact loop it is tested against)
    change only round-off; ``substitute_restitution`` (LIGGGHTS) and
    ``reset_history_on_separation`` (reference) change the physics and enter
    the hash.  ``template`` is the experiment's deck template (LIGGGHTS).
    ``time_cores`` puts the cores (``threads``, ``np_ranks``) into the hash
    too, so runs that differ only in their cores are separate runs, each
    with its own wall time (a sweep over ``threads`` or ``np`` sets it).
    ``wait`` (not an engine option; it never enters the hash): when another
    process is making the same run, wait for it and reuse its result
    (True), or fail at once with one line (False, ``--no-wait``).
    """

    np_ranks: int = 1
    threads: int | None = None
    kernel: str = "block"
    substitute_restitution: float | None = None
    reset_history_on_separation: bool = False
    timeout: float | None = None
    progress: bool = True
    template: str = "base.in.j2"
    time_cores: bool = False
    wait: bool = True

    def __post_init__(self):
        if self.np_ranks < 1:
            raise InputError(f"--np = {self.np_ranks}: allowed range [1, inf)")
        if self.threads is not None and self.threads < 1:
            raise InputError(f"--threads = {self.threads}: allowed range [1, inf)")
        if self.kernel not in ("block", "scalar"):
            raise InputError(f"kernel = {self.kernel!r}: allowed values 'block', 'scalar'")
        if self.timeout is not None and not self.timeout > 0:
            raise InputError(f"--timeout = {self.timeout}: allowed range (0, inf) s")


def names() -> tuple[str, ...]:
    """The engines' names, as typed after ``--engine``."""
    return ENGINES


def with_capability(flag: str) -> list:
    """The engines whose :class:`Capabilities` have ``flag`` set, in :data:`ENGINES` order."""
    return [e for e in map(get, ENGINES) if getattr(e.capabilities, flag)]


def parallel_options(name: str, cores: int) -> dict:
    """The :class:`RunOptions` fields that run engine ``name`` on ``cores`` cores (threads or MPI ranks)."""
    if get(name).capabilities.parallelism == "ranks":
        return {"np_ranks": cores}
    return {"threads": cores}


def parallel_flags(name: str, cores: int) -> list[str]:
    """The ``demwf run`` flags that run engine ``name`` on ``cores`` cores."""
    return ["--np" if get(name).capabilities.parallelism == "ranks" else "--threads", str(cores)]


def get(name: str):
    """The engine called ``name``."""
    if name == "liggghts":
        from demwf.engines.liggghts.engine import ENGINE

        return ENGINE
    if name == "reference":
        from demwf.engines.reference.engine import ENGINE

        return ENGINE
    raise InputError(f"--engine = {name!r}: allowed values {', '.join(ENGINES)}")


def check(engine, scene, options: RunOptions) -> dict:
    """Refuse what ``engine`` cannot run (one-line InputError); return its substitutions."""
    cap = engine.capabilities
    if scene.contact.cohesion not in cap.cohesion + ("none",):
        raise InputError(f"contact.cohesion = {scene.contact.cohesion!r}: the {engine.name} engine offers "
                         f"{', '.join(cap.cohesion)} (use another engine for this variant)")
    for w in scene.walls:
        if w.kind not in cap.wall_kinds:
            raise InputError(f"walls[{w.name}].kind = {w.kind!r}: the {engine.name} engine offers "
                             f"{', '.join(cap.wall_kinds)}")
    if not cap.moving_walls and moving_walls(scene):
        raise InputError(f"walls {sorted(moving_walls(scene))}: the {engine.name} engine cannot move walls")
    bm = scene.bond_model
    if bm is not None and scene.bonds is not None and len(scene.bonds):
        if bm.law not in cap.bond_laws:
            raise InputError(f"bond_model.law = {bm.law!r}: the {engine.name} engine offers "
                             f"{', '.join(cap.bond_laws) or 'no bonds'} (use the reference engine)")
        if bm.contact not in cap.bond_contact:
            raise InputError(f"bond_model.contact = {bm.contact!r}: the {engine.name} engine offers "
                             f"{', '.join(cap.bond_contact)}")
    if not cap.prescribed_spin:
        spun = [g for m in [scene.motions] + [s.motions for s in scene.stages] for g, mo in m.items()
                if mo.angular_velocity is not None]
        if spun:
            raise InputError(f"motions[{spun[0]}].angular_velocity: the {engine.name} engine cannot prescribe a "
                             "spin (use the reference engine)")
    return engine.check(scene, options)
