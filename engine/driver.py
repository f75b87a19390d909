"""Reference engine driver: Scene -> arrays -> Numba kernels -> Frames.

It follows LIGGGHTS' run structure so that both engines sample the same
states: every stage is a LIGGGHTS ``run`` (neighbour rebuild and a force
evaluation without history update at its start, output when the step is a
multiple of the stage's output interval), particles with a prescribed motion
follow ``fix move linear`` (x = x0 + v (step - step0) dt from the stage where
the motion was set), the others ``fix nve/sphere``.  Reduced masses come from
the two particles' masses (no ``fix freeze``), walls use the particle's mass.
"""

from __future__ import annotations

import math
import os
import time

os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from demwf import __version__, analytic  # noqa: E402
from demwf.errors import EngineError, InputError  # noqa: E402
from demwf.result import Frames  # noqa: E402

from . import kernels as K  # noqa: E402

NAME = "reference"
TANG = {"no_history": 0, "history": 1}
COH = {"none": 0, "sjkr": 1, "sjkr2": 2, "doubled": 3}
ROLL = {"none": 0, "cdt": 1, "epsd2": 2}
_COMPILED = False


def _warm_up() -> float:
    """Compile (or load from cache) every kernel once; return the seconds spent."""
    global _COMPILED
    if _COMPILED:
        return 0.0
    t0 = time.perf_counter()
    P = np.zeros((8, 2, 3))
    P[0, 1, 2] = 1.9e-6
    I = np.zeros((6, 2))
    I[0], I[1], I[5] = 1e-6, 1e-14, (1, 2)
    mats = np.ones((7, 1, 1))
    W = np.zeros((5, 0, 3))
    lo, hi = np.full(3, -5e-6), np.full(3, 5e-6)
    per = np.zeros(3, np.bool_)
    model = np.array([1, 2, 1, 0, 0], np.int64)
    none = np.zeros(0, np.int64)
    # both force paths: one thread (direct) and several (per-thread buffers)
    for threads in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        numba.set_num_threads(threads)
        st = _State(P.copy(), I.copy(), np.zeros((2, 0, 6)), lo, hi, per, 1e-7, 2.1e-6, threads)
        st.setup(mats, model, False, np.zeros(3), W, none, none, 1e-10)
        st.advance(2, 1e-10, mats, model, False, np.zeros(3), W, none, none)
    _COMPILED = True
    return time.perf_counter() - t0


class _State:
    """Arrays of one run; only this driver mutates them."""

    def __init__(self, P, I, whist, lo, hi, per, skin, cell, threads):
        self.P, self.I, self.whist = P, I, whist
        self.lo, self.hi, self.per, self.skin, self.cell = lo, hi, per, skin, cell
        n = P.shape[1]
        self.first = np.zeros(n + 1, np.int64)
        self.nbr = np.zeros(0, np.int64)
        self.pk = np.zeros((0, 2))
        self.hist = np.zeros((0, 3))
        self.rollh = np.zeros((0, 3))
        self.touch = np.zeros(0, np.bool_)
        # per-thread force buffers; a single thread writes straight into f
        self.fbuf = np.zeros((threads, n if threads > 1 else 0, 3))
        self.tbuf = np.zeros((threads, n if threads > 1 else 0, 3))
        self.wforce = np.zeros((whist.shape[1], 3))
        self.wfirst = np.zeros(whist.shape[1] + 1, np.int64)
        self.wlist = np.zeros(0, np.int64)
        self.step = 0
        self.rebuilds = 0

    def _lost(self, lost):
        if lost >= 0:
            raise EngineError(f"particle id {int(lost)} left the box through a non-periodic side (lost atoms)")

    def setup(self, mats, model, reset, gravity, W, wkind, wtyp, dt):
        """Start of a stage, as LIGGGHTS' run setup: rebuild, then forces without history update."""
        (self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist,
         lost) = K.rebuild(
            self.P, self.I, self.whist, self.first, self.nbr, self.hist, self.rollh, self.touch,
            self.lo, self.hi, self.per, self.skin, self.cell, W, wkind)
        self.rebuilds += 1
        self._lost(lost)
        K.forces(self.P, self.I, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.lo, self.hi,
                 self.per, mats, model, reset, gravity, W, wkind, wtyp, self.whist, self.wforce, self.wfirst,
                 self.wlist, self.fbuf, self.tbuf, False, dt)

    def advance(self, n, dt, mats, model, reset, gravity, W, wkind, wtyp):
        (self.step, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch, self.wfirst, self.wlist, nreb,
         lost) = K.advance(
            n, self.step, dt, self.P, self.I, self.first, self.nbr, self.pk, self.hist, self.rollh, self.touch,
            self.lo, self.hi, self.per, self.skin, self.cell, mats, model, reset, gravity, W, wkind, wtyp,
            self.whist, self.wforce, self.wfirst, self.wlist, self.fbuf, self.tbuf)
        self.rebuilds += nreb
        self._lost(lost)


def _materials(scene, friction, gamma, rolling):
    mats = scene.materials
    T = len(mats)
    it = scene.interactions
    # per type pair: E*, G*, damping prefactors cn, ct (gamma = c sqrt(sqrt(R* d) m*), see
    # kernels._contact), friction, cohesion energy density, rolling friction
    M = np.zeros((7, T, T))
    for a in range(T):
        for b in range(T):
            ma, mb = mats[a], mats[b]
            M[0, a, b] = analytic.effective_youngs(ma.E, ma.poisson, mb.E, mb.poisson)
            M[1, a, b] = analytic.effective_shear(ma.E, ma.poisson, mb.E, mb.poisson)
            beta = analytic.damping_beta(it.restitution[a][b])
            M[2, a, b] = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(2.0 * M[0, a, b])
            M[3, a, b] = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(8.0 * M[1, a, b])
    M[4] = friction
    M[5] = gamma
    M[6] = rolling
    return M


def _walls(scene):
    nw = len(scene.walls)
    W = np.zeros((5, nw, 3))  # point, direction, (radius, length, -), velocity, point at last rebuild
    kind = np.zeros(nw, np.int64)
    wtyp = np.zeros(nw, np.int64)
    for k, w in enumerate(scene.walls):
        d = np.array(w.direction, float)
        W[0, k] = w.point
        W[1, k] = d / np.linalg.norm(d)
        kind[k] = 0 if w.kind == "plane" else 1
        W[2, k, 0] = w.radius or 0.0
        W[2, k, 1] = w.length or math.inf
        if w.motion.kind == "free":
            raise InputError(f"walls[{w.name}].motion.kind = 'free': walls are fixed or move at constant velocity")
        W[3, k] = w.motion.velocity if w.motion.kind == "velocity" else (0.0, 0.0, 0.0)
        wtyp[k] = w.type - 1
    return W, kind, wtyp


def run(scene, template=None, run_dir=None, np_ranks: int = 1, timeout: float | None = None,
        substitute_restitution: float | None = None, progress: bool = True, threads: int | None = None,
        reset_history_on_separation: bool = False):
    """Run ``scene``; return (Frames, metadata) for :func:`demwf.result.write_result`.

    Parameters
    ----------
    scene : Scene
    threads : int, optional
        Numba threads (default: 1 below 2000 particles, else all cores).
    reset_history_on_separation : bool
        Zero a pair's tangential and rolling history as soon as it separates
        (textbook behaviour).  Default False = LIGGGHTS 3.8.0: stale history
        survives until the next neighbour rebuild.
    ``template``, ``np_ranks`` and ``substitute_restitution`` are accepted for
    interface compatibility with the LIGGGHTS engine and ignored (this engine
    takes any restitution in (0, 1]).
    """
    from tqdm import tqdm

    compile_time = _warm_up()
    n = len(scene.particles)
    if threads is None:
        threads = 1 if n < 2000 else numba.config.NUMBA_NUM_THREADS
    if not 1 <= threads <= numba.config.NUMBA_NUM_THREADS:
        raise InputError(f"threads = {threads}: allowed range [1, {numba.config.NUMBA_NUM_THREADS}] on this machine")
    numba.set_num_threads(threads)
    parts = sorted(scene.particles, key=lambda p: p.id)
    P = np.zeros((8, n, 3))
    I = np.zeros((6, n))
    for k, p in enumerate(parts):
        m = scene.materials[p.type - 1]
        P[0, k], P[1, k], P[2, k] = p.position, p.velocity, p.omega
        I[0, k] = p.radius
        I[1, k] = analytic.sphere_mass(p.radius, m.density)
        I[2, k] = p.type - 1
        I[5, k] = p.id
    group_of = {p.id: p.group for p in parts}
    W, wkind, wtyp = _walls(scene)
    whist = np.zeros((n, len(scene.walls), 6))  # tangential spring, epsd2 torque
    lo, hi = np.array(scene.box.lo, float), np.array(scene.box.hi, float)
    per = np.array(scene.box.periodic, np.bool_)
    rmax = float(I[0].max())
    skin = 0.1 * rmax
    st = _State(P, I, whist, lo, hi, per, skin, 2 * rmax + skin, threads)
    c = scene.contact
    model = np.array([TANG[c.tangential], COH[c.cohesion], ROLL[c.rolling], int(c.limit_force),
                      int(c.tangential_reduce)], np.int64)
    it = scene.interactions
    T = len(scene.materials)
    friction = np.array(it.friction, float)
    gamma = np.array(it.cohesion_energy_density, float) if it.cohesion_energy_density else np.zeros((T, T))
    rolling = np.array(it.rolling_friction, float) if it.rolling_friction else np.zeros((T, T))
    gravity = np.array(scene.gravity, float)
    dt = scene.dt
    current = {}
    steps, stages, X, V, O, F = [], [], [], [], [], []
    wf, wp = [], []

    def record(k):
        if steps and steps[-1] == st.step:
            return
        order = np.argsort(st.I[5], kind="stable")
        steps.append(st.step)
        stages.append(k)
        X.append(st.P[0][order].copy())
        V.append(st.P[1][order].copy())
        O.append(st.P[2][order].copy())
        F.append(st.P[3][order].copy())
        wf.append(st.wforce.copy())
        wp.append(W[0].copy())

    t0 = time.perf_counter()
    loop_time = 0.0
    with tqdm(total=scene.total_steps, unit="step", desc=f"reference {scene.experiment}",
              disable=not progress or None, leave=False) as bar:
        for k, stage in enumerate(scene.stages):
            if stage.friction is not None:
                friction[:] = stage.friction
            if stage.rolling_friction is not None:
                rolling[:] = stage.rolling_friction
            if stage.cohesion_energy_density is not None:
                gamma[:] = stage.cohesion_energy_density
            if stage.gravity is not None:
                gravity = np.array(stage.gravity, float)
            mats = _materials(scene, friction, gamma, rolling)
            for wk, w in enumerate(scene.walls):
                if w.name in stage.wall_motions:
                    mo = stage.wall_motions[w.name]
                    W[3, wk] = mo.velocity if mo.kind == "velocity" else (0.0, 0.0, 0.0)
            # motions: a changed motion is a new fix move from the current position and step
            pos_of = {int(i): r for r, i in enumerate(st.I[5])}
            for g in set(group_of.values()):
                mo = scene.motion_of(g, k)
                if current.get(g) == mo:
                    continue
                current[g] = mo
                for pid, grp in group_of.items():
                    if grp != g:
                        continue
                    r = pos_of[pid]
                    st.I[3, r] = 0.0 if mo.kind == "free" else 1.0
                    st.P[5, r] = mo.velocity if mo.kind == "velocity" else (0.0, 0.0, 0.0)
                    st.P[6, r] = st.P[0, r]
                    st.I[4, r] = st.step
            every = stage.output_every or scene.output.every
            st.setup(mats, model, reset_history_on_separation, gravity, W, wkind, wtyp, dt)
            if st.step % every == 0:
                record(k)
            left = stage.steps
            while left > 0:
                nstep = min(left, every - st.step % every)
                t1 = time.perf_counter()
                st.advance(nstep, dt, mats, model, reset_history_on_separation, gravity, W, wkind, wtyp)
                loop_time += time.perf_counter() - t1
                left -= nstep
                bar.update(nstep)
                if st.step % every == 0:
                    record(k)
                if timeout is not None and time.perf_counter() - t0 > timeout:
                    raise EngineError(f"reference engine exceeded the time limit of {timeout:g} s")
    wall = time.perf_counter() - t0
    F_arr = np.array(F)
    if not all(np.isfinite(a).all() for a in (np.array(X), np.array(V), F_arr)):
        raise EngineError("reference engine produced NaN or inf (unstable time step?)")
    ids = np.sort(st.I[5]).astype(np.int64)
    order = np.argsort(st.I[5], kind="stable")
    frames = Frames(
        step=np.array(steps, np.int64), stage=np.array(stages), id=ids, type=(st.I[2][order] + 1).astype(np.int32),
        radius=st.I[0][order].copy(), mass=st.I[1][order].copy(), position=np.array(X), velocity=np.array(V),
        omega=np.array(O), force=F_arr,
        walls={w.name: {"force": np.array(wf)[:, k], "position": np.array(wp)[:, k]}
               for k, w in enumerate(scene.walls)},
    )
    meta = {
        "engine": NAME,
        "engine_version": f"demwf {__version__} (numba {numba.__version__})",
        "wall_time": wall,
        "compile_time": compile_time,
        "engine_options": {"threads": threads, "reset_history_on_separation": reset_history_on_separation,
                           "threading_layer": os.environ.get("NUMBA_THREADING_LAYER", "")},
        "substitutions": {},
        "rebuilds": st.rebuilds,
        "loop_time": loop_time,
        "contacts": int(st.touch.sum()),
    }
    return frames, meta
