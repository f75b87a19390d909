"""The stage plan: what holds during each stage, worked out once for both engines.

Every stage is one LIGGGHTS ``run`` (and one setup of the reference engine):
at its start the parameters that change are applied, then ``steps`` steps
follow.  :func:`stage_plan` returns, per stage, the *absolute* settings in
force (friction, rolling friction and cohesion matrices, gravity, the
viscous drag coefficient, the motion
of every particle group and the constant force on it, the velocity of every wall) and the set of names
that *changed* at its start, so an engine can either take the values
(reference) or emit commands for the changes only (LIGGGHTS).

Output schedule (the same on both engines):

* probe and wall samples at step 0, at every multiple of the stage's
  ``output_every`` inside the stage, and at the stage's last step; a step that
  ends one stage and starts the next is sampled once, with the state at the
  end of the earlier stage;
* particle frames at every multiple of ``particles_every`` inside the stage
  (and at its first step if that is a multiple and no frame was written
  there), or only at the stage's last step (``"end"``), or never (``"none"``);
* the final state after the last stage, always.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from demwf.scene.model import Motion, Scene


@dataclass(frozen=True)
class StagePlan:
    """Settings in force during one stage (absolute values) and what changed at its start."""

    index: int
    name: str
    start: int
    steps: int
    friction: np.ndarray
    rolling_friction: np.ndarray
    cohesion_energy_density: np.ndarray
    gravity: tuple[float, float, float]
    viscous_damping: float
    motions: dict[str, Motion]
    forces: dict[str, tuple[float, float, float]]
    wall_velocity: dict[str, tuple[float, float, float]]
    changed: frozenset
    output_every: int
    particles_every: int | str

    @property
    def end(self) -> int:
        """Step at the end of the stage."""
        return self.start + self.steps

    def samples_after(self, step: int) -> int:
        """The next probe/wall sample step after ``step`` inside this stage (the stage end at most)."""
        nxt = (step // self.output_every + 1) * self.output_every
        return min(nxt, self.end)

    def frame_after(self, step: int) -> int | None:
        """The next particle-frame step after ``step`` inside this stage, or None."""
        if self.particles_every == "none":
            return None
        if self.particles_every == "end":
            return self.end if step < self.end else None
        nxt = (step // self.particles_every + 1) * self.particles_every
        return nxt if nxt <= self.end else None

    def frame_at_start(self) -> bool:
        """True when a frame is due at the first step (a multiple of an integer interval)."""
        return isinstance(self.particles_every, int) and self.start % self.particles_every == 0


def _matrix(values, n):
    return np.zeros((n, n)) if values is None else np.array(values, float)


def stage_plan(scene: Scene) -> tuple[StagePlan, ...]:
    """The plan of every stage of ``scene`` (see the module docstring), worked out once per Scene.

    The plan is kept in the Scene's ``__dict__`` (as :func:`functools.cached_property` would keep it), tagged
    with the Scene's ``id``: a copy made by pydantic's ``model_copy`` carries the tag of its original and works
    its own plan out.
    """
    cached = scene.__dict__.get("_stage_plan")
    if cached is not None and cached[0] == id(scene):
        return cached[1]
    plan = _work_out(scene)
    scene.__dict__["_stage_plan"] = (id(scene), plan)
    return plan


def _work_out(scene: Scene) -> tuple[StagePlan, ...]:
    n = len(scene.materials)
    it = scene.interactions
    friction = _matrix(it.friction, n)
    rolling = _matrix(it.rolling_friction, n)
    gamma = _matrix(it.cohesion_energy_density, n)
    gravity = tuple(scene.gravity)
    viscous = 0.0
    walls = {w.name: (w.motion.velocity if w.motion.kind == "velocity" else (0.0, 0.0, 0.0)) for w in scene.walls}
    groups = scene.particles.group_names
    motions = {g: scene.motions.get(g, Motion()) for g in groups}
    forces = {g: (0.0, 0.0, 0.0) for g in groups}
    out = []
    start = 0
    for k, st in enumerate(scene.stages):
        changed = set()
        if k == 0:
            changed |= {f"motion:{g}" for g in groups} | {f"wall:{w}" for w in walls}
        if st.friction is not None:
            friction = np.full((n, n), st.friction)
            changed.add("friction")
        if st.rolling_friction is not None:
            rolling = np.full((n, n), st.rolling_friction)
            changed.add("rolling_friction")
        if st.cohesion_energy_density is not None:
            g = st.cohesion_energy_density
            gamma = np.full((n, n), float(g)) if isinstance(g, (int, float)) else np.array(g, float)
            changed.add("cohesion_energy_density")
        if st.gravity is not None and tuple(st.gravity) != gravity:
            gravity = tuple(st.gravity)
            changed.add("gravity")
        if st.viscous_damping is not None and st.viscous_damping != viscous:
            viscous = float(st.viscous_damping)
            changed.add("viscous_damping")
        motions = dict(motions)
        for g, mo in st.motions.items():
            if mo != motions[g]:
                motions[g] = mo
                changed.add(f"motion:{g}")
        forces = dict(forces)
        for g, f in st.forces.items():
            if tuple(f) != forces[g]:
                forces[g] = tuple(float(c) for c in f)
                changed.add(f"force:{g}")
        walls = dict(walls)
        for w, mo in st.wall_motions.items():
            v = mo.velocity if mo.kind == "velocity" else (0.0, 0.0, 0.0)
            if tuple(v) != tuple(walls[w]):
                walls[w] = tuple(v)
                changed.add(f"wall:{w}")
        for a in (friction, rolling, gamma):
            a.flags.writeable = False
        out.append(StagePlan(
            index=k, name=st.name, start=start, steps=st.steps, friction=friction, rolling_friction=rolling,
            cohesion_energy_density=gamma, gravity=gravity, viscous_damping=viscous, motions=motions, forces=forces,
            wall_velocity=walls,
            changed=frozenset(changed), output_every=st.output_every or scene.output.every,
            particles_every=st.particles_every if st.particles_every is not None else scene.output.particles_every,
        ))
        start += st.steps
    return tuple(out)


def wall_position(scene: Scene, plan, name: str, step: int) -> np.ndarray:
    """Reference point [m] of wall ``name`` at ``step`` (constant velocity per stage)."""
    wall = next(w for w in scene.walls if w.name == name)
    p = np.array(wall.point, float)
    for sp in plan:
        n = min(max(step - sp.start, 0), sp.steps)
        p = p + np.array(sp.wall_velocity[name]) * n * scene.dt
    return p


def wall_path(scene: Scene, plan, name: str) -> np.ndarray:
    """Reference point [m] of wall ``name`` at step 0 and at the end of every stage, (stages + 1, 3)."""
    return np.array([wall_position(scene, plan, name, s) for s in [0] + [sp.end for sp in plan]])


def moving_walls(scene: Scene) -> set[str]:
    """Names of the walls that move during some stage."""
    return {w for sp in stage_plan(scene) for w, v in sp.wall_velocity.items() if any(v)}


def stage_of(plan, steps) -> np.ndarray:
    """Stage index of each step; a boundary step belongs to the stage it ends."""
    ends = np.array([sp.end for sp in plan])
    return np.searchsorted(ends, np.asarray(steps), side="left").clip(0, len(ends) - 1).astype(np.int32)
