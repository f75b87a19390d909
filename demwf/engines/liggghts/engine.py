"""LIGGGHTS-PUBLIC 3.8.0 engine: write deck, data file and meshes; run the binary; stream its output.

Inputs (all written by demwf into the run directory, none growing with N but
the data file):

``deck.in``
    rendered from ``templates/*.j2`` with numbers computed here;
``data.txt``
    the particles for ``read_data`` (Atoms: id type diameter density x y z;
    Velocities: id vx vy vz wx wy wz).  LIGGGHTS ids are the scene's
    particles re-numbered by (group, id), so every group is one id range
    (``group NAME id A:B``) and the deck holds no per-particle command;
``meshes/<wall>.stl``
    moving tools (and walls with ``as_mesh``), see :mod:`demwf.scene.meshes`,
    read by ``fix mesh/surface/stress``, moved per stage by
    ``fix move/mesh ... linear``, their force read from the fix's vector
    (f[1..3] force of the particles on the mesh, f[7..9] reference point).

Outputs are read while the run goes: probe and tool samples from thermo
lines (``%.17g``), particle frames from binary dumps (exact doubles, one file
per frame, deleted once copied into ``result.h5``), the final state from a
``write_dump`` after the last stage.

The binary is ``$DEMWF_LIGGGHTS`` if set, else ``liggghts`` on ``PATH``
(Debian package ``liggghts``); with ``np > 1`` it runs under ``mpirun
--allow-run-as-root -np N``.  It runs in its own process group and is
stopped with it (SIGTERM, then SIGKILL) when demwf is interrupted.  Failure
is detected from a non-zero exit, ``ERROR`` lines, lost atoms, a time-out,
or non-finite numbers; the deck and the log stay in the run directory.

LIGGGHTS 3.8.0 rejects a coefficient of restitution e <= 0.05 (and e > 1).
Scenes with such values are refused unless ``substitute_restitution=E``
(0.05 < E <= 1) is given: then every offending value is replaced by E, and
the replacement is written into the deck, the result file and the summary.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np

from demwf.errors import EngineError, InputError
from demwf.scene import meshes

#: LIGGGHTS 3.8.0 refuses a mesh whose node coordinates (all components together) span less than this [m]
#: (MultiNodeMeshParallel::initalSetup, "Mesh error: dimensions too small - use different unit system")
MIN_MESH_SPAN = 1e-4


def offset_of(scene) -> np.ndarray:
    """The shift [m] along x that LIGGGHTS gets the scene with, so that every mesh's node coordinates span at
    least MIN_MESH_SPAN (zero when they already do).  The check takes the largest minus the smallest node
    coordinate over all components, so a shift of the x coordinates alone makes a micrometre tool pass; in
    double precision it costs nothing at the overlaps of interest (1e-4 m carries 1e-20 m of round-off)."""
    walls = mesh_walls(scene)
    if not walls:
        return np.zeros(3)
    plan = stage_plan(scene)
    tri = [meshes.for_wall(scene, w, plan) + np.array(w.point, float) for w in walls]
    if min(float(np.ptp(t)) for t in tri) >= MIN_MESH_SPAN:
        return np.zeros(3)
    lo, hi = np.array(scene.box.lo), np.array(scene.box.hi)
    reach = float(np.abs(np.concatenate([lo, hi])).max())
    return np.array([2.0 * MIN_MESH_SPAN + 2.0 * reach, 0.0, 0.0])


def shifted(scene, offset):
    """``scene`` moved by ``offset`` [m] (particles, walls, box); the same scene when the offset is zero."""
    if not np.any(offset):
        return scene
    from demwf.scene.model import Scene
    from demwf.scene.particles import ParticleTable

    P = scene.particles
    h = scene.header()
    h["particles"] = ParticleTable(id=P.id, type=P.type, radius=P.radius, position=P.position + offset,
                                   velocity=P.velocity, omega=P.omega, group=P.group, group_names=P.group_names)
    for w in h["walls"]:
        w["point"] = (np.array(w["point"], float) + offset).tolist()
    h["box"]["lo"] = (np.array(h["box"]["lo"], float) + offset).tolist()
    h["box"]["hi"] = (np.array(h["box"]["hi"], float) + offset).tolist()
    return Scene.from_dict(h)
from demwf.engines import Capabilities, RunOptions
from demwf.engines.liggghts import processes
from demwf.engines.liggghts.deck import (
    DATA_FILE,
    FINAL_FILE,
    FRAME_DIR,
    MESH_DIR,
    PROBE_QUANTITIES,
    RESTITUTION_FLOOR,
    Layout,
    axis_of,
    deck_context,
    mesh_walls,
    refused_restitution,
    render,
    restitution_plan,
    write_data,
)
from demwf.engines.liggghts.output import ThermoReader, loop_time, read_binary_dump
from demwf.scene.model import MAX_STEPS
from demwf.scene.plan import stage_of, stage_plan, wall_path

DECK_FILE = "deck.in"
LOG_FILE = "log.liggghts"
SCREEN_FILE = "screen.txt"


def find_binary() -> str:
    """Path of the LIGGGHTS executable, or an :class:`EngineError` saying how to get one."""
    env = os.environ.get("DEMWF_LIGGGHTS")
    if env:
        if shutil.which(env) is None:
            raise EngineError(
                f"DEMWF_LIGGGHTS = {env!r}: not an executable file; allowed: the path of a LIGGGHTS binary "
                "(or unset it to use 'liggghts' on PATH)"
            )
        return shutil.which(env)
    found = shutil.which("liggghts")
    if found is None:
        raise EngineError(
            "LIGGGHTS binary not found: 'liggghts' is not on PATH and DEMWF_LIGGGHTS is unset; "
            "install it (apt-get install liggghts) or set DEMWF_LIGGGHTS to the binary's path"
        )
    return found


#: how mpirun names a rank that died (Open MPI 4: "mpirun noticed that process rank 1 with PID 123 on node vm
#: exited on signal 9 (Killed).")
_RANK_DIED = re.compile(r"process rank (\d+) .*exited on signal (\d+)(?: \(([^)]*)\))?")


def failure_reason(rc: int, log_text: str) -> str | None:
    """The one line that says why a LIGGGHTS run failed (None: it did not), from its exit code and output.

    In order: LIGGGHTS' own ``ERROR`` line (lost atoms get their usual causes added), lost atoms without one,
    a rank that mpirun saw die of a signal, LIGGGHTS itself killed by a signal, then a non-zero exit with the
    last line of output that is not a rule or blank.
    """
    lines = [ln.strip() for ln in log_text.splitlines()]
    error = next((ln for ln in lines if "ERROR" in ln), None)
    if error is not None:
        if "Lost atoms" in error:
            return (f"LIGGGHTS failed: {error}: particles left the box or their positions became NaN "
                    "(an unstable time step, or a box too small)")
        return f"LIGGGHTS failed: {error}"
    if any("Lost atoms" in ln for ln in lines):
        return "LIGGGHTS lost atoms (particles left the box)"
    died = next((m for ln in lines if (m := _RANK_DIED.search(ln))), None)
    if died is not None:
        rank, sig, what = died.groups()
        return (f"LIGGGHTS MPI rank {rank} died of signal {sig} ({what or _signal_name(int(sig))}) and mpirun "
                "stopped the run (killed from outside, or out of memory?)")
    if rc < 0:
        return f"LIGGGHTS was killed by signal {-rc} ({_signal_name(-rc)}; killed from outside, or out of memory?)"
    if rc != 0:
        tail = next((ln for ln in reversed(lines) if ln and set(ln) - set("-=*")), "no output")
        return f"LIGGGHTS exited with code {rc}: {tail}"
    return None


def _signal_name(sig: int) -> str:
    try:
        return signal.Signals(sig).name
    except ValueError:
        return "unknown signal"


class LiggghtsEngine:
    """LIGGGHTS-PUBLIC 3.8.0 through deck, data file and meshes (see the module docstring)."""

    name = "liggghts"
    #: the input file that runs it (``demwf generate`` refuses a directory that holds one)
    main_input = DECK_FILE
    capabilities = Capabilities(
        cohesion=("sjkr", "sjkr2"),
        restitution=f"({RESTITUTION_FLOOR}, 1] (others with substitute_restitution)",
        moving_walls=True,
        bond_laws=("harmonic",),
        bond_contact=("keep",),
        parallelism="ranks",
        notes=("moving walls as STL meshes; fixed walls as infinite axis-aligned primitives",
               "bonds: bond_style harmonic only; bonded pairs keep their granular contact (special_bonds does not "
               "remove it from the granular neighbour list: docs/reports/bonds.md)"),
    )

    def check_parameters(self, params: dict, options: RunOptions) -> None:
        """Refuse, before a specimen is made, an experiment's ``restitution`` parameter out of LIGGGHTS' range
        (the scene's check would say the same, after the specimen)."""
        e = params.get("restitution")
        if isinstance(e, float):
            refused_restitution([e], options.substitute_restitution)

    def check(self, scene, options: RunOptions) -> dict:
        it = scene.interactions
        for name, why in (("cohesion_radius_ratio", "its cohesion models take the contact's own overlap and radii"),
                          ("tangential_scale", "its tangential stiffness follows from the material constants")):
            if it.extended(name):
                raise InputError(f"interactions.{name} = {getattr(it, name)}: LIGGGHTS 3.8.0 has no such setting ({why}); "
                                 "allowed on LIGGGHTS: 1 (use the reference engine)")
        _, subs = restitution_plan(scene, options.substitute_restitution)
        scene = shifted(scene, offset_of(scene))
        meshed = {w.name for w in mesh_walls(scene)}
        lo, hi = np.array(scene.box.lo), np.array(scene.box.hi)
        for w in scene.walls:
            if w.name not in meshed and axis_of(w) is None:
                raise InputError(f"walls[{w.name}].direction = {w.direction}: a fixed LIGGGHTS wall is an axis-aligned "
                                 "primitive; set as_mesh = true for other directions")
            if w.name in meshed:
                plan = stage_plan(scene)
                tri = meshes.for_wall(scene, w, plan)  # the scene is shifted: every mesh spans MIN_MESH_SPAN
                try:
                    a, b = meshes.swept_extent(tri, wall_path(scene, plan, w.name))
                except ValueError:
                    raise InputError(f"walls[{w.name}]: the plane does not cut the part of the box it moves "
                                     "through") from None
                out = np.nonzero((a < lo - 1e-12 * (hi - lo)) | (b > hi + 1e-12 * (hi - lo)))[0]
                if len(out):
                    k = int(out[0])
                    raise InputError(
                        f"walls[{w.name}]: its mesh reaches {'xyz'[k]} = [{a[k]:.6g}, {b[k]:.6g}] m over the run; "
                        f"allowed range [{lo[k]:.6g}, {hi[k]:.6g}] (a LIGGGHTS mesh must stay inside the box: "
                        "enlarge the box, shorten the motion or the cylinder)")
        for sp in stage_plan(scene):
            if isinstance(sp.particles_every, int) and sp.particles_every > MAX_STEPS:
                raise InputError(f"stages[{sp.name}].particles_every: allowed range [1, {MAX_STEPS}]")
        return subs

    def hash_options(self, options: RunOptions) -> dict:
        s = options.substitute_restitution
        return {} if s is None else {"substitute_restitution": s}

    def write_inputs(self, scene, run_dir, options: RunOptions) -> list[Path]:
        """Deck, data file and meshes into ``run_dir``; return their paths."""
        run_dir = Path(run_dir)
        scene = shifted(scene, offset_of(scene))
        layout = Layout(scene)
        ctx, _ = deck_context(scene, options, layout)
        files = [write_data(scene, layout, run_dir / DATA_FILE)]
        if ctx["meshes"]:
            (run_dir / MESH_DIR).mkdir(exist_ok=True)
            for w in mesh_walls(scene):
                tri = meshes.for_wall(scene, w) + np.array(w.point, float)
                files.append(meshes.write_stl(tri, run_dir / MESH_DIR / f"{w.name}.stl"))
        deck = run_dir / DECK_FILE
        deck.write_text(render(options.template, ctx))
        (run_dir / FRAME_DIR).mkdir(exist_ok=True)
        return [deck] + files

    def run(self, scene, run_dir, writer, options: RunOptions) -> dict:
        """Run the deck in ``run_dir`` (written by :meth:`write_inputs`), streaming into ``writer``."""
        from tqdm import tqdm

        run_dir = Path(run_dir)
        binary = find_binary()
        offset = offset_of(scene)
        scene = shifted(scene, offset)
        layout = Layout(scene)
        ctx, subs = deck_context(scene, options, layout)
        cmd = [binary, "-in", DECK_FILE, "-log", LOG_FILE]
        if shutil.which("stdbuf"):
            # line-buffered stdout: LIGGGHTS' last ERROR line survives an MPI_Abort (it is lost in a pipe buffer)
            cmd = [shutil.which("stdbuf"), "-oL"] + cmd
        if options.np_ranks > 1:
            mpirun = shutil.which("mpirun")
            if mpirun is None:
                raise EngineError("np > 1 needs mpirun on PATH (apt-get install openmpi-bin)")
            cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(options.np_ranks)] + cmd
        stream = _Stream(scene, layout, ctx, writer, run_dir, offset)
        t0 = time.perf_counter()
        with open(run_dir / SCREEN_FILE, "w") as screen, tqdm(
            total=scene.total_steps, unit="step", desc=f"liggghts {scene.experiment}",
            disable=not options.progress or None, leave=False
        ) as bar:
            proc = processes.start(cmd, run_dir, processes.subprocess.PIPE)
            reader = threading.Thread(target=stream.follow, args=(proc.stdout, screen, bar, t0), daemon=True)
            reader.start()
            try:
                while proc.poll() is None:
                    stream.ingest()
                    if options.timeout is not None and time.perf_counter() - t0 > options.timeout:
                        raise EngineError(f"LIGGGHTS exceeded the time limit of {options.timeout:g} s; "
                                          f"deck and log kept in {run_dir}")
                    time.sleep(0.05)
            finally:
                if proc.poll() is None:
                    processes.stop(proc)
                reader.join(timeout=10)
                proc.stdout.close()
        rc = proc.returncode
        wall = time.perf_counter() - t0
        log_text = "\n".join((run_dir / f).read_text(errors="replace") for f in (SCREEN_FILE, LOG_FILE)
                             if (run_dir / f).exists())
        version = next((ln.strip() for ln in log_text.splitlines() if ln.startswith("LIGGGHTS (Version")), "")
        reason = failure_reason(rc, log_text)
        if reason:
            raise EngineError(f"{reason} (deck and log kept in {run_dir})")
        stream.ingest(done=True)
        stream.finish()
        return {
            "engine": self.name,
            "engine_version": version.removeprefix("LIGGGHTS (Version ").split(",")[0] or "unknown",
            "wall_time": wall,
            "setup_time": stream.setup_time if stream.setup_time is not None else wall,
            "loop_time": loop_time((run_dir / LOG_FILE).read_text(errors="replace")),
            "engine_options": {"np": options.np_ranks, "binary": binary, "offset": offset.tolist()},
            "substitutions": subs,
        }


class _Stream:
    """Copies LIGGGHTS' output into the result writer while the run goes."""

    def __init__(self, scene, layout: Layout, ctx, writer, run_dir: Path, offset):
        self.scene, self.layout, self.writer, self.run_dir = scene, layout, writer, run_dir
        self.offset = np.asarray(offset, float)  # LIGGGHTS ran the scene moved by this: positions come back less it
        self.plan = stage_plan(scene)
        self.thermo = ThermoReader(len(ctx["thermo_columns"]))
        self.meshes = [m["name"] for m in ctx["meshes"]]
        self.setup_time = None
        self.frames = run_dir / FRAME_DIR

    def follow(self, stream, screen, bar, t0) -> None:
        """Reader thread: copy the screen output to a file, collect thermo rows, move the progress bar."""
        for line in stream:
            screen.write(line)
            step = self.thermo.feed(line)
            if step is not None:
                if self.setup_time is None:
                    self.setup_time = time.perf_counter() - t0
                bar.n = min(bar.total, step)
                bar.refresh()
        screen.flush()

    def _samples(self) -> None:
        a = self.thermo.drain()
        if not len(a):
            return
        if not np.isfinite(a).all():
            raise EngineError(f"LIGGGHTS produced NaN or inf in its probe or tool output (unstable run?); "
                              f"deck and log kept in {self.run_dir}")
        steps = a[:, 0].astype(np.int64)
        stages = stage_of(self.plan, steps)
        col = 2
        probes = {}
        for name, _lid in self.layout.probes:
            probes[name] = {}
            for q, _ in PROBE_QUANTITIES:
                probes[name][q] = a[:, col:col + 3] - (self.offset if q == "position" else 0.0)
                col += 3
        walls = {}
        for name in self.meshes:
            walls[name] = (a[:, col:col + 3], a[:, col + 3:col + 6] - self.offset)
            col += 6
        bonds = {}
        for row, _li, _lj in self.layout.bond_probes:
            bonds[row] = self._harmonic_load(row, a[:, col:col + 3], a[:, col + 3:col + 6])
            col += 6
        for k in range(len(a)):
            self.writer.sample_probes(int(steps[k]), int(stages[k]),
                                      {n: {q: v[k] for q, v in d.items()} for n, d in probes.items()},
                                      {n: (f[k], p[k]) for n, (f, p) in walls.items()},
                                      {r: (b[0][k], b[1][k], b[2][k]) for r, b in bonds.items()})

    def _harmonic_load(self, row, xi, xj):
        """The harmonic bond's load on its particle j, from both positions (n, 3): F = -k (L - L0) n, no
        moment, no stresses (a central spring has no section)."""
        sc = self.scene
        d = xj - xi
        per = np.array(sc.box.periodic)
        span = np.array(sc.box.hi) - np.array(sc.box.lo)
        d = d - np.where(per, span * np.round(d / span), 0.0)
        L = np.linalg.norm(d, axis=1)
        k = sc.bond_model.harmonic_stiffness if sc.bonds.broken[row] == 0 else 0.0  # a broken bond carries nothing
        F = -(k * (L - sc.bonds.length[row]) / L)[:, None] * d
        return F, np.zeros_like(F), np.full((len(F), 2), np.nan)

    def _read(self, path: Path):
        got = read_binary_dump(path)
        if got is None:
            return None
        step, data = got
        n = len(self.scene.particles)
        if len(data) != n:
            raise EngineError(f"LIGGGHTS dump at step {step} holds {len(data)} particles, the scene {n} "
                              f"(lost particles?); deck and log kept in {self.run_dir}")
        data = self.layout.to_scene_order(data[:, 0].astype(np.int64), data)
        state = {"position": data[:, 1:4] - self.offset, "velocity": data[:, 4:7], "force": data[:, 7:10], "omega": data[:, 10:13]}
        for q, v in state.items():
            if not np.isfinite(v).all():
                raise EngineError(f"LIGGGHTS produced NaN or inf in {q} at step {step} (unstable run?); "
                                  f"deck and log kept in {self.run_dir}")
        return step, state

    def _frame_files(self):
        files = []
        for p in self.frames.glob("*.bin"):
            parts = p.name.split(".")  # s<k>.<step>.bin or e<k>.bin
            try:
                if parts[0].startswith("s") and len(parts) == 3:
                    files.append(((int(parts[0][1:]), int(parts[1]), 0), p))
                elif parts[0].startswith("e") and len(parts) == 2:
                    files.append(((int(parts[0][1:]), MAX_STEPS + 1, 1), p))
            except ValueError:
                continue
        return sorted(files)

    def ingest(self, done: bool = False) -> None:
        """Copy the finished samples and frame files into the result (frame files are deleted after)."""
        self._samples()
        ids = self.scene.particles.id
        for (k, _step, _end), path in self._frame_files():
            got = self._read(path)
            if got is None:
                if done:
                    raise EngineError(f"LIGGGHTS left an incomplete frame file {path.name}; deck and log kept in "
                                      f"{self.run_dir}")
                return  # still being written; later files wait for it
            step, state = got
            self.writer.frame(step, k, ids, state)
            path.unlink()

    def finish(self) -> None:
        got = self._read(self.run_dir / FINAL_FILE) if (self.run_dir / FINAL_FILE).exists() else None
        if got is None:
            raise EngineError(f"LIGGGHTS wrote no final state ({FINAL_FILE}); see the log in {self.run_dir}")
        step, state = got
        self.writer.final(step, self.scene.particles.id, state)
        if self.scene.bonds is not None:
            self.writer.final_bonds(self.scene.bonds)  # harmonic bonds never break and keep no state
        (self.run_dir / FINAL_FILE).unlink()
        if not any(self.frames.iterdir()):
            self.frames.rmdir()


ENGINE = LiggghtsEngine()
