"""The reference engine: a Scene's stages run on demwf's Numba kernels, streamed into the result writer."""

from __future__ import annotations

import os
import time

import numba
import numpy as np
from demwf_engine.system import LostParticle

from demwf.engines import Capabilities, RunOptions
from demwf.engines.reference.arrays import CHUNK, _warm_up, material_table, model_codes, system_of
from demwf.engines.reference.bonds import rebase_state
from demwf.errors import EngineError, InputError
from demwf.interrupts import deferred
from demwf.scene import bonds as bondlib
from demwf.scene.plan import stage_plan
from demwf.version import __version__

#: the state is checked for NaN and inf at least every this many steps (and at every sample), so a blow-up is
#: reported near the step it happens (its cost: one pass over the particle arrays per check)
CHECK_EVERY = 10_000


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
        exact_walls=True,
        in_process=True,
        profiling=True,
        compiled=True,
        notes=("exact planes and finite cylinders (no end caps)",),
    )

    def check_parameters(self, params: dict, options: RunOptions) -> None:
        """Nothing to refuse early: the parameters' own ranges are this engine's."""

    def check(self, scene, options: RunOptions) -> dict:
        cores = numba.config.NUMBA_NUM_THREADS
        if options.threads is not None and not 1 <= options.threads <= cores:
            raise InputError(f"threads = {options.threads}: allowed range [1, {cores}] on this machine")
        if scene.bonds is not None and len(scene.bonds) and options.kernel != "block":
            raise InputError(f"kernel = {options.kernel!r}: bonds run on the 'block' kernel only")
        if scene.interactions.extended("cohesion_radius_ratio") and options.kernel != "block":
            raise InputError(f"kernel = {options.kernel!r}: cohesion_radius_ratio runs on the 'block' kernel only")
        return {}

    def hash_options(self, options: RunOptions) -> dict:
        return {"reset_history_on_separation": True} if options.reset_history_on_separation else {}

    def profile_parts(self, scene) -> dict:
        """Where one step goes, part by part (1 thread): :func:`demwf.engines.reference.profiling.parts`."""
        from demwf.engines.reference import profiling

        return profiling.parts(scene)

    def profile_threads(self, scene, threads: int) -> dict:
        """The step on 1 and ``threads`` threads and each thread's share alone:
        :func:`demwf.engines.reference.profiling.threads`."""
        from demwf.engines.reference import profiling

        return profiling.threads(scene, threads)

    def profile_steps(self, scenes: dict, threads: int, spin: float = 0.0) -> dict:
        """Seconds per step of several scenes stepped in turn in one process:
        :func:`demwf.engines.reference.profiling.step_costs`."""
        from demwf.engines.reference import profiling

        return profiling.step_costs(scenes, threads, spin=spin)

    def write_inputs(self, scene, run_dir, options) -> list:
        return []

    def run(self, scene, run_dir, writer, options: RunOptions) -> dict:
        """Run ``scene``, streaming into ``writer``; return the metadata (see demwf.engines)."""
        from tqdm import tqdm

        t_start = time.perf_counter()
        P0 = scene.particles
        n = len(P0)
        threads = options.threads or (1 if n < 2000 else numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(threads)
        sysm = system_of(scene, threads, options.kernel)
        W = sysm.W
        model = model_codes(scene)
        compile_time = _warm_up(options.kernel, sysm.loop(model) if options.kernel == "block" else None)
        reset = options.reset_history_on_separation
        dt = scene.dt
        ids_by_group = {g: P0.id[P0.group_of(g)] for g in P0.group_names}
        probe_ids = np.array([pr.particle for pr in scene.output.probes], np.int64)
        wall_names = [w.name for w in scene.walls]
        plan = stage_plan(scene)
        bond_rows = scene.bond_probe_rows
        seen_broken = sysm.bonds[5] != 0
        chunk = min(max(1, CHUNK // max(n, 1)), CHECK_EVERY)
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
                        checked = sysm.step
                        with deferred():
                            sysm.advance(nxt - sysm.step, dt, mats, model, reset, gravity)
                        loop_time += time.perf_counter() - t1
                        _blown_up(sysm, checked, dt)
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
            x = sysm.P[sysm.rows_of(np.array([exc.id]))[0], 0]
            lo, hi = np.array(scene.box.lo), np.array(scene.box.hi)
            side = next((f"{'xyz'[k]} {'<' if x[k] < lo[k] else '>'} {lo[k] if x[k] < lo[k] else hi[k]:.6g} m"
                         for k in range(3) if not scene.box.periodic[k] and not lo[k] <= x[k] <= hi[k]), "?")
            raise EngineError(f"{exc} at step {sysm.step} (t = {sysm.step * dt:.6g} s), at ({x[0]:.6g}, {x[1]:.6g}, "
                              f"{x[2]:.6g}) m: {side} (an unstable time step, a sphere pushed through a wall, or a "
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
            "engine_options": {"threads": threads, "kernel": options.kernel, "loop": sysm.loop(model),
                               "reset_history_on_separation": reset,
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
    state = rebase_state(scene.bond_model, Bd[0], Bd[3].T, q_of_id)  # the kernels hold it field by field
    t = scene.bonds
    return bondlib.BondTable(t.i, t.j, t.length, state, Bd[5])


def _blown_up(sysm, checked: int, dt: float) -> None:
    """Raise an EngineError naming the first particle whose position, velocity or spin is NaN or inf, with the
    steps between which it happened (``checked``: the step of the last check that passed)."""
    P = sysm.P
    bad = ~np.isfinite(P[:, :3]).all(axis=(1, 2))
    if not bad.any():
        return
    row = int(np.argmax(bad))
    q = ("position", "velocity", "omega")[int(np.argmax(~np.isfinite(P[row, :3]).all(axis=1)))]
    raise EngineError(f"reference engine: the {q} of particle id {int(sysm.I[5][row])} became NaN or inf between "
                      f"step {checked} and step {sysm.step} (t = {checked * dt:.6g} to {sysm.step * dt:.6g} s), "
                      f"{int(bad.sum())} particle(s) in all (an unstable time step?)")


def _finite(state, step):
    for q, a in state.items():
        if not np.isfinite(a).all():
            raise EngineError(f"reference engine produced NaN or inf in {q} at step {step} (unstable time step?)")


ENGINE = ReferenceEngine()
