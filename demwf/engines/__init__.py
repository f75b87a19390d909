"""Engines: one small interface, two implementations.

An engine is an object with

``name``
    as typed after ``--engine``;
``capabilities``
    a :class:`Capabilities` record of what it can run;
``check(scene, options) -> dict``
    raise :class:`~demwf.errors.InputError` for a scene it cannot run (called
    before anything is written); return the substitutions it will make;
``hash_options(options) -> dict``
    the options that change its numbers (they enter the run's hash);
``write_inputs(scene, run_dir, options) -> list[Path]``
    the input files it needs (a LIGGGHTS deck, data file and meshes; none for
    the reference engine);
``run(scene, run_dir, writer, options) -> dict``
    run the scene, streaming samples and frames into the
    :class:`~demwf.result.ResultWriter`, and return the metadata.

:func:`check` applies the capability checks common to both, then the
engine's own.  ``liggghts`` writes a deck and runs the external binary;
``reference`` is demwf's Numba engine (package ``engine``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..errors import InputError
from ..plan import moving_walls

ENGINES = ("liggghts", "reference")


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

    def __post_init__(self):
        if self.np_ranks < 1:
            raise InputError(f"--np = {self.np_ranks}: allowed range [1, inf)")
        if self.threads is not None and self.threads < 1:
            raise InputError(f"--threads = {self.threads}: allowed range [1, inf)")
        if self.kernel not in ("block", "scalar"):
            raise InputError(f"kernel = {self.kernel!r}: allowed values 'block', 'scalar'")
        if self.timeout is not None and not self.timeout > 0:
            raise InputError(f"--timeout = {self.timeout}: allowed range (0, inf) s")


def get(name: str):
    """The engine called ``name``."""
    if name == "liggghts":
        from .liggghts import ENGINE

        return ENGINE
    if name == "reference":
        from .reference import ENGINE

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
