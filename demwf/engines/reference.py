"""The reference engine's adapter: Scene and stage plan -> arrays -> ``engine`` kernels -> result file.

It follows LIGGGHTS' run structure so that both engines sample the same
states (:mod:`demwf.plan`): every stage is a setup (neighbour rebuild and a
force evaluation without history update) followed by its steps; particles
with a prescribed motion follow ``fix move linear`` (x = x0 + v (step -
step0) dt from the stage where the motion was set), the others ``fix
nve/sphere``.  Reduced masses come from the two particles' masses (no ``fix
freeze``), walls use the particle's mass.  A wall whose velocity changes at
a stage start is at rest during that stage's setup force evaluation, as
LIGGGHTS' ``fix move/mesh`` leaves a mesh there (the first half-kick of the
stage uses those forces).  The engine stops for output at the
planned sample and frame steps and at least every ``2e6`` particle-steps, so
a signal (SIGINT, SIGTERM) interrupts it within about a second.
"""

from __future__ import annotations

import math
import os
import time

_LAYER = os.environ.setdefault("NUMBA_THREADING_LAYER", "omp")

import numba  # noqa: E402

# numba reads its configuration when it is first imported: if that happened before this module, the
# environment above came too late, so set the layer (TBB costs about 35 us per parallel region, OpenMP 2-3 us)
numba.config.THREADING_LAYER = _LAYER
import numpy as np  # noqa: E402

from engine.system import LostParticle, System  # noqa: E402

from .. import __version__, analytic  # noqa: E402
from .. import bonds as bondlib  # noqa: E402
from ..errors import EngineError, InputError  # noqa: E402
from ..interrupts import deferred  # noqa: E402
from ..plan import stage_plan  # noqa: E402
from . import Capabilities, RunOptions  # noqa: E402

TANG = {"no_history": 0, "history": 1}
COH = {"none": 0, "sjkr": 1, "sjkr2": 2, "doubled": 3}
ROLL = {"none": 0, "cdt": 1, "epsd2": 2}
#: particle-steps per kernel call at most (about 0.5 s): keeps signals and the progress bar responsive
CHUNK = 2_000_000
_COMPILED: set = set()


def _warm_up(kernel: str = "block") -> float:
    """Compile (or load from cache) every kernel of ``kernel`` once; return the seconds spent.

    One tiny run suffices: the compiled call graph holds the one-thread and the threaded paths alike.
    """
    if kernel in _COMPILED:
        return 0.0
    t0 = time.perf_counter()
    P = np.zeros((2, 8, 3))
    P[1, 0, 2] = 1.9e-6
    I = np.zeros((6, 2))
    I[0], I[1], I[5] = 1e-6, 1e-14, (1, 2)
    mats = np.ones((7, 1, 1))
    W = np.zeros((5, 0, 3))
    lo, hi = np.full(3, -5e-6), np.full(3, 5e-6)
    per = np.zeros(3, np.bool_)
    model = np.array([1, 2, 1, 0, 0], np.int64)
    none = np.zeros(0, np.int64)
    s = System(P, I, W, none, none, lo, hi, per, 1e-7, 1, kernel)
    s.setup(mats, model, False, np.zeros(4), 1e-10)
    s.advance(2, 1e-10, mats, model, False, np.zeros(4))
    _COMPILED.add(kernel)
    return time.perf_counter() - t0


def material_table(scene, sp) -> np.ndarray:
    """(7, T, T) per type pair: E*, G*, damping prefactors, friction, gamma, rolling friction (stage ``sp``)."""
    mats = scene.materials
    T = len(mats)
    it = scene.interactions
    M = np.zeros((7, T, T))
    for a in range(T):
        for b in range(T):
            ma, mb = mats[a], mats[b]
            M[0, a, b] = analytic.effective_youngs(ma.E, ma.poisson, mb.E, mb.poisson)
            M[1, a, b] = analytic.effective_shear(ma.E, ma.poisson, mb.E, mb.poisson)
            beta = analytic.damping_beta(it.restitution[a][b])
            # gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* d): one root per contact in the kernel
            M[2, a, b] = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(2.0 * M[0, a, b])
            M[3, a, b] = -2.0 * math.sqrt(5.0 / 6.0) * beta * math.sqrt(8.0 * M[1, a, b])
    M[4] = sp.friction
    M[5] = sp.cohesion_energy_density
    M[6] = sp.rolling_friction
    return M


def system_of(scene, threads: int, kernel: str = "block") -> System:
    """The engine's arrays for ``scene`` at its initial state (see engine.system for the layout)."""
    P0 = scene.particles
    n = len(P0)
    bonded = scene.bonds is not None and len(scene.bonds) > 0
    forced = any(any(f) for sp in stage_plan(scene) for f in sp.forces.values())
    P = np.zeros((n, 11 if forced else 10 if bonded else 8, 3))
    P[:, 0], P[:, 1], P[:, 2] = P0.position, P0.velocity, P0.omega
    if bonded:
        P[:, 8, 0] = 1.0  # every run starts at the identity orientation (demwf.bonds.rebase_state)
    I = np.zeros((6, n))
    I[0] = P0.radius
    I[1] = scene.masses
    I[2] = P0.type - 1
    I[5] = P0.id
    W, wkind, wtyp = _walls(scene)
    skin = 0.1 * float(P0.radius.max())
    Bd = bondlib.kernel_arrays(scene.bond_model, scene.bonds, P0.id, P0.position) if bonded else None
    return System(P, I, W, wkind, wtyp, np.array(scene.box.lo, float), np.array(scene.box.hi, float),
                  np.array(scene.box.periodic, np.bool_), skin, threads, kernel, Bd)


def model_codes(scene) -> np.ndarray:
    """The contact model as the kernels' integer codes (engine.system: ``model``)."""
    c = scene.contact
    return np.array([TANG[c.tangential], COH[c.cohesion], ROLL[c.rolling], int(c.limit_force),
                     int(c.tangential_reduce)], np.int64)


def _walls(scene):
    nw = len(scene.walls)
    W = np.zeros((5, nw, 3))
    kind = np.zeros(nw, np.int64)
    wtyp = np.zeros(nw, np.int64)
    for k, w in enumerate(scene.walls):
        W[0, k] = w.point
        W[1, k] = w.unit_direction
        kind[k] = 0 if w.kind == "plane" else 1
        W[2, k, 0] = w.radius or 0.0
        W[2, k, 1] = w.length or math.inf
        wtyp[k] = w.type - 1
    return W, kind, wtyp


class ReferenceEngine:
    """demwf's own engine (see the module docstring)."""

    name = "reference"
    capabilities = Capabilities(
        cohesion=("sjkr", "sjkr2", "doubled"),
        restitution="(0, 1]",
        moving_walls=True,
        bond_laws=bondlib.LAWS,
        bond_contact=("exclude", "keep"),
        prescribed_spin=True,
        notes=("exact planes and finite cylinders (no end caps)",),
    )

    def check(self, scene, options: RunOptions) -> dict:
        cores = numba.config.NUMBA_NUM_THREADS
        if options.threads is not None and not 1 <= options.threads <= cores:
            raise InputError(f"threads = {options.threads}: allowed range [1, {cores}] on this machine")
        if scene.bonds is not None and len(scene.bonds) and options.kernel != "block":
            raise InputError(f"kernel = {options.kernel!r}: bonds run on the 'block' kernel only")
        return {}

    def hash_options(self, options: RunOptions) -> dict:
        return {"reset_history_on_separation": True} if options.reset_history_on_separation else {}

    def write_inputs(self, scene, run_dir, options) -> list:
        return []

    def run(self, scene, run_dir, writer, options: RunOptions) -> dict:
        """Run ``scene``, streaming into ``writer``; return the metadata (see demwf.engines)."""
        from tqdm import tqdm

        t_start = time.perf_counter()
        compile_time = _warm_up(options.kernel)
        P0 = scene.particles
        n = len(P0)
        threads = options.threads or (1 if n < 2000 else numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(threads)
        sysm = system_of(scene, threads, options.kernel)
        W = sysm.W
        model = model_codes(scene)
        reset = options.reset_history_on_separation
        dt = scene.dt
        ids_by_group = {g: P0.id[P0.group_of(g)] for g in P0.group_names}
        probe_ids = np.array([pr.particle for pr in scene.output.probes], np.int64)
        wall_names = [w.name for w in scene.walls]
        plan = stage_plan(scene)
        bond_rows = scene.bond_probe_rows
        seen_broken = sysm.bonds[5] != 0
        chunk = max(1, CHUNK // max(n, 1))
        setup_time = None
        loop_time = 0.0

        def sample(stage):
            st = sysm.rows_state(sysm.rows_of(probe_ids)) if len(probe_ids) else None
            probes = {pr.name: {q: st[q][k] for q in st} for k, pr in enumerate(scene.output.probes)}
            walls = {name: (sysm.wforce[k].copy(), W[0, k].copy()) for k, name in enumerate(wall_names)}
            out, flag = sysm.bonds[4], sysm.bonds[5]
            bonds = {r: (out[r, 0:3].copy(), out[r, 3:6].copy(), out[r, 6:8].copy()) if flag[r] == 0
                     else (np.zeros(3), np.zeros(3), np.zeros(2)) for r in bond_rows}
            writer.sample_probes(sysm.step, stage, probes, walls, bonds)

        def record_breaks():
            flag = sysm.bonds[5]
            new = np.nonzero((flag != 0) & ~seen_broken)[0]
            if len(new):
                new = new[np.argsort(sysm.bonds[6][new], kind="stable")]
                writer.broken(new, sysm.bonds[6][new], flag[new], sysm.bond_positions(new))
                seen_broken[new] = True

        def frame(stage):
            ids, st = sysm.state()
            _finite(st, sysm.step)
            writer.frame(sysm.step, stage, ids, st)

        try:
            with tqdm(total=scene.total_steps, unit="step", desc=f"reference {scene.experiment}",
                      disable=not options.progress or None, leave=False) as bar:
                for sp in plan:
                    mats = material_table(scene, sp)
                    # body forces per particle: m g + (-c v), c the viscous drag [kg/s]
                    gravity = np.array(tuple(sp.gravity) + (sp.viscous_damping,), float)
                    # LIGGGHTS 3.8.0: a tool whose velocity changes at a stage start is at rest in the setup force
                    # evaluation (the old fix move/mesh zeroes the mesh velocity when it is removed)
                    for k, name in enumerate(wall_names):
                        W[3, k] = 0.0 if f"wall:{name}" in sp.changed else sp.wall_velocity[name]
                    for g, mo in sp.motions.items():
                        if f"motion:{g}" in sp.changed and len(ids_by_group[g]):
                            sysm.set_motion(sysm.rows_of(ids_by_group[g]), mo.kind != "free",
                                            mo.velocity if mo.kind == "velocity" else (0.0, 0.0, 0.0),
                                            mo.angular_velocity, mo.spin)
                    for g, f in sp.forces.items():
                        if f"force:{g}" in sp.changed and len(ids_by_group[g]):
                            sysm.set_force(sysm.rows_of(ids_by_group[g]), f)
                    with deferred():
                        sysm.setup(mats, model, reset, gravity, dt)
                    for k, name in enumerate(wall_names):
                        W[3, k] = sp.wall_velocity[name]
                    if setup_time is None:
                        setup_time = time.perf_counter() - t_start
                    if sp.index == 0:
                        sample(0)
                    if sp.frame_at_start():
                        frame(sp.index)
                    every_frame = isinstance(sp.particles_every, int)
                    while sysm.step < sp.end:
                        nxt = min(sp.samples_after(sysm.step), sysm.step + chunk)
                        fr = sp.frame_after(sysm.step) if every_frame else None
                        if fr is not None:
                            nxt = min(nxt, fr)
                        t1 = time.perf_counter()
                        with deferred():
                            sysm.advance(nxt - sysm.step, dt, mats, model, reset, gravity)
                        loop_time += time.perf_counter() - t1
                        record_breaks()
                        bar.update(sysm.step - bar.n)
                        if sysm.step % sp.output_every == 0 or sysm.step == sp.end:
                            sample(sp.index)
                        if fr == sysm.step:
                            frame(sp.index)
                        if options.timeout is not None and time.perf_counter() - t_start > options.timeout:
                            raise EngineError(f"reference engine exceeded the time limit of {options.timeout:g} s")
                    if sp.particles_every == "end":
                        frame(sp.index)
        except LostParticle as exc:
            raise EngineError(f"{exc} at step {sysm.step} (t = {sysm.step * dt:.6g} s; an unstable time step, or a "
                              "box too small)") from None
        ids, st = sysm.state()
        _finite(st, sysm.step)
        writer.final(sysm.step, ids, st)
        if scene.bonds is not None:
            writer.final_bonds(_final_bonds(scene, sysm))
        return {
            "engine": self.name,
            "engine_version": f"demwf {__version__} (numba {numba.__version__})",
            "wall_time": time.perf_counter() - t_start,
            "setup_time": setup_time or 0.0,
            "compile_time": compile_time,
            "engine_options": {"threads": threads, "kernel": options.kernel, "reset_history_on_separation": reset,
                               "threading_layer": os.environ.get("NUMBA_THREADING_LAYER", "")},
            "substitutions": {},
            "rebuilds": sysm.rebuilds,
            "loop_time": loop_time,
            "contacts": sysm.contacts,
            "bonds_broken": int((sysm.bonds[5] != 0).sum()),
        }


def _final_bonds(scene, sysm):
    """The bond table after the run: the state (rebased to identity orientations), the broken flags."""
    if not len(scene.bonds):
        return scene.bonds
    ids_q, q = sysm.orientations()
    q_of_id = dict(zip(ids_q.tolist(), q))
    Bd = sysm.bonds
    state = bondlib.rebase_state(scene.bond_model, Bd[0], Bd[3], q_of_id)
    t = scene.bonds
    return bondlib.BondTable(t.i, t.j, t.length, state, Bd[5])


def _finite(state, step):
    for q, a in state.items():
        if not np.isfinite(a).all():
            raise EngineError(f"reference engine produced NaN or inf in {q} at step {step} (unstable time step?)")


ENGINE = ReferenceEngine()
