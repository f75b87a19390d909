"""The result file every engine writes as it runs, and the one class that reads it.

Schema (HDF5, ``schema_version`` 2; all SI)::

    /                      attrs: schema="demwf-result", schema_version, complete,
                                  engine, engine_version, scene (header JSON),
                                  dt [s], steps, n_particles, particle_steps,
                                  wall_time [s] (run to finish), setup_time [s]
                                  (engine start to first step), compile_time [s],
                                  engine_options (JSON), substitutions (JSON),
                                  engine_info (JSON: loop_time [s] (the
                                  time-stepping loops alone), rebuilds, contacts, ...),
                                  created (ISO 8601)
    /scene_particles/...   the scene's particle table (initial state; see
                           demwf.scene.particles), so the scene can be rebuilt
    /particles/id, type, radius [m], mass [kg], group   (N,) sorted by id
    /series/step, time [s], stage                        (n,) probe/wall samples
    /probes/<name>/position [m], velocity [m/s], omega [rad/s],
                  force [N] (total force on it), displacement [m]  (n, 3)
    /walls/<name>/force [N] (force of the particles on the wall),
                  position [m] (its reference point)            (n, 3)
    /frames/step, time, stage                           (m,)  particle frames
    /frames/offset                                      (m+1,) rows of frame k
                                                        are offset[k]:offset[k+1]
    /frames/id                                          (rows,)
    /frames/position, velocity, omega, force            (rows, 3)
    /final/id, position, velocity, omega, force         the state after the
                                                        last step (attrs: step)

With bonds (demwf.scene.bonds)::

    /scene_bonds/i, j, length, state, broken            the bond table at the start
    /bond_probes/<row>/force [N], moment [N m]          (n, 3) the bond's loads on
                                                        its particle j (moment without
                                                        the lever torque), sampled
                                                        with the probes
    /bond_probes/<row>/stress [Pa]                      (n, 2) tensile, shear stress
    /broken/bond, step, mode (1 tensile, 2 shear)       (k,) bonds broken, in order
    /broken/time [s], position [m] (k, 3)               when and where (midpoint)
    /final_bonds/i, j, length, state, broken            the table after the last
                                                        step (orientations rebased
                                                        to identity: demwf.scene.bonds)

Samples and frames are appended to chunked datasets while the engine runs
(:class:`ResultWriter`), so memory does not grow with the number of frames.
The file is written as ``result.h5.part`` and renamed to ``result.h5`` only
after the ``complete`` attribute is set, so an interrupted run never leaves a
complete-looking result.  :class:`Result` reads one frame at a time.
"""

from __future__ import annotations

import datetime as _dt
import errno
import json
import os
from functools import cached_property
from pathlib import Path

import h5py
import numpy as np

from demwf.errors import InputError

SCHEMA_VERSION = 2
STATE = ("position", "velocity", "omega", "force")
#: samples buffered in memory before they are appended to the file
_SAMPLE_BUFFER = 4096
#: free space [bytes] the writer leaves on the result's file system: a write that would eat into it stops the run
#: with ENOSPC before HDF5 starts it (HDF5 1.14 meeting a full disk half-way leaves its file objects broken, and
#: freeing them can crash the process)
DISK_MARGIN = 8 << 20


class ResultWriter:
    """Streams one run's output into ``path`` (written as ``path.part``).

    Parameters
    ----------
    path : Path
        The final file name (``result.h5``).
    scene : Scene
    masses : (N,) array
        Particle masses [kg] as the engine computes them, in id order.
    """

    def __init__(self, path, scene, masses):
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.scene = scene
        self.n = len(scene.particles)
        self._room(self.n * 64 + 65536)
        self.h5 = h5py.File(self.part, "w")
        a = self.h5.attrs
        a["schema"] = "demwf-result"
        a["schema_version"] = SCHEMA_VERSION
        a["complete"] = False
        a["scene"] = scene.to_json(indent=None)
        a["dt"] = scene.dt
        a["n_particles"] = self.n
        scene.particles.write_h5(self.h5.create_group("scene_particles"))
        P = scene.particles
        g = self.h5.create_group("particles")
        g["id"], g["type"], g["radius"] = P.id, P.type, P.radius
        g["mass"] = np.asarray(masses, float)
        g["group"] = P.group
        g.attrs["group_names"] = "|".join(P.group_names)
        self._probe_names = [pr.name for pr in scene.output.probes]
        self._bond_rows = scene.bond_probe_rows
        if scene.bonds is not None:
            scene.bonds.write_h5(self.h5.create_group("scene_bonds"))
        self._buf: list = []
        self._last_step = None
        self._first_probe_pos = {}
        self._series = self._make_series()
        self._frames = None
        self._nframes = 0
        self._rows = 0

    def _room(self, nbytes: int) -> None:
        """Refuse, as OSError ENOSPC, to write ``nbytes`` more when they would leave less than DISK_MARGIN free."""
        st = os.statvfs(self.part.parent)
        free = st.f_bavail * st.f_frsize
        if free < nbytes + DISK_MARGIN:
            raise OSError(errno.ENOSPC, f"No space left on device: {free / 1e6:.3g} MB free, {nbytes / 1e6:.3g} MB to "
                          f"write and {DISK_MARGIN / 1e6:.3g} MB kept free", str(self.part))

    # -- samples ---------------------------------------------------------------
    def _make_series(self):
        h5 = self.h5
        ds = {}

        def make(path, shape, dtype=float):
            ds[path] = h5.create_dataset(path, shape=(0,) + shape, maxshape=(None,) + shape, dtype=dtype,
                                         chunks=(_SAMPLE_BUFFER,) + shape)

        make("series/step", (), np.int64)
        make("series/time", ())
        make("series/stage", (), np.int32)
        for name in self._probe_names:
            for q in STATE + ("displacement",):
                make(f"probes/{name}/{q}", (3,))
        h5.require_group("probes")
        for w in self.scene.walls:
            for q in ("force", "position"):
                make(f"walls/{w.name}/{q}", (3,))
        h5.require_group("walls")
        for row in self._bond_rows:
            make(f"bond_probes/{row}/force", (3,))
            make(f"bond_probes/{row}/moment", (3,))
            make(f"bond_probes/{row}/stress", (2,))
        return ds

    def sample_probes(self, step: int, stage: int, probes: dict, walls: dict, bonds: dict | None = None) -> None:
        """One sample given per probe: name -> {position, velocity, omega, force}: (3,) each; per wall (force,
        position); per sampled bond row (force (3), moment (3), stress (2))."""
        if self._last_step is not None and step <= self._last_step:
            return  # a stage boundary: the earlier stage's sample stands
        self._last_step = step
        self._buf.append((step, stage, probes, walls, bonds or {}))
        if len(self._buf) >= _SAMPLE_BUFFER:
            self._flush()

    def _flush(self) -> None:
        if not self._buf:
            return
        ds = self._series
        n0 = ds["series/step"].shape[0]
        m = len(self._buf)
        self._room(m * 8 * sum(int(np.prod(d.shape[1:])) for d in ds.values()))

        def put(path, values):
            d = ds[path]
            d.resize(n0 + m, axis=0)
            d[n0:] = values

        steps = np.array([b[0] for b in self._buf], np.int64)
        put("series/step", steps)
        put("series/time", steps * self.scene.dt)
        put("series/stage", np.array([b[1] for b in self._buf], np.int32))
        for name in self._probe_names:
            for q in STATE:
                put(f"probes/{name}/{q}", np.array([b[2][name][q] for b in self._buf]))
            pos = np.array([b[2][name]["position"] for b in self._buf])
            first = self._first_probe_pos.setdefault(name, pos[0].copy())
            put(f"probes/{name}/displacement", pos - first)
        for w in self.scene.walls:
            f = np.array([b[3][w.name][0] if w.name in b[3] else (np.nan,) * 3 for b in self._buf], float)
            p = np.array([b[3][w.name][1] if w.name in b[3] else (np.nan,) * 3 for b in self._buf], float)
            put(f"walls/{w.name}/force", f)
            put(f"walls/{w.name}/position", p)
        for row in self._bond_rows:
            for k, q in enumerate(("force", "moment", "stress")):
                put(f"bond_probes/{row}/{q}", np.array([b[4][row][k] for b in self._buf], float))
        self._buf = []

    def broken(self, rows, steps, modes, positions) -> None:
        """Append broken bonds: rows of the bond table, the steps, modes (1 tensile, 2 shear), midpoints [m]."""
        if not len(rows):
            return
        g = self.h5.require_group("broken")
        new = {"bond": np.asarray(rows, np.int64), "step": np.asarray(steps, np.int64),
               "mode": np.asarray(modes, np.int8), "time": np.asarray(steps, float) * self.scene.dt,
               "position": np.asarray(positions, float).reshape(-1, 3)}
        for k, v in new.items():
            if k not in g:
                g.create_dataset(k, data=v, maxshape=(None,) + v.shape[1:], chunks=True)
            else:
                d = g[k]
                d.resize(d.shape[0] + len(v), axis=0)
                d[-len(v):] = v

    def final_bonds(self, table) -> None:
        """The bond table after the last step (a :class:`~demwf.scene.bonds.BondTable`)."""
        table.write_h5(self.h5.create_group("final_bonds"))

    # -- frames ----------------------------------------------------------------
    def _make_frames(self, n):
        g = self.h5.create_group("frames")
        rows = max(1, min(n, 1 << 15))
        self._frames = {
            "step": g.create_dataset("step", (0,), maxshape=(None,), dtype=np.int64, chunks=(1024,)),
            "time": g.create_dataset("time", (0,), maxshape=(None,), dtype=float, chunks=(1024,)),
            "stage": g.create_dataset("stage", (0,), maxshape=(None,), dtype=np.int32, chunks=(1024,)),
            "offset": g.create_dataset("offset", (1,), maxshape=(None,), dtype=np.int64, chunks=(1024,)),
            "id": g.create_dataset("id", (0,), maxshape=(None,), dtype=np.int64, chunks=(rows,)),
        }
        for q in STATE:
            self._frames[q] = g.create_dataset(q, (0, 3), maxshape=(None, 3), dtype=float, chunks=(rows, 3))

    def frame(self, step: int, stage: int, ids, state: dict) -> None:
        """Append one particle frame (``state``: position/velocity/omega/force (N, 3), rows in ``ids`` order)."""
        ids = np.asarray(ids)
        if self._frames is None:
            self._make_frames(len(ids))
        fr = self._frames
        if self._nframes and step <= int(fr["step"][self._nframes - 1]):
            return  # already written at this step (a stage boundary)
        k, r0, r1 = self._nframes, self._rows, self._rows + len(ids)
        self._room(len(ids) * 8 * (1 + 3 * len(STATE)))
        for name, v in (("step", step), ("time", step * self.scene.dt), ("stage", stage), ("offset", r1)):
            d = fr[name]
            d.resize(d.shape[0] + 1, axis=0)
            d[-1] = v
        fr["id"].resize(r1, axis=0)
        fr["id"][r0:r1] = ids
        for q in STATE:
            fr[q].resize(r1, axis=0)
            fr[q][r0:r1] = state[q]
        self._nframes, self._rows = k + 1, r1

    def final(self, step: int, ids, state: dict) -> None:
        """The state after the last step (rows in ``ids`` order)."""
        self._room(len(ids) * 8 * (1 + 3 * len(STATE)))
        g = self.h5.require_group("final")
        g.attrs["step"] = int(step)
        g["id"] = np.asarray(ids)
        for q in STATE:
            g[q] = np.asarray(state[q])

    # -- closing ---------------------------------------------------------------
    def close(self, meta: dict) -> Path:
        """Write the metadata, set ``complete`` and move the file into place.

        ``meta`` holds engine, engine_version, wall_time and may hold
        setup_time, compile_time, engine_options, substitutions and any
        further engine figures (kept as JSON under ``engine_info``).
        """
        self._flush()
        if "final" not in self.h5:
            raise RuntimeError("the engine wrote no final state")
        if self.h5["series/step"].shape[0] == 0:
            raise RuntimeError("the engine wrote no output samples")
        a = self.h5.attrs
        steps = int(self.h5["final"].attrs["step"])
        a["steps"] = steps
        a["particle_steps"] = steps * self.n
        known = ("engine", "engine_version", "wall_time", "setup_time", "compile_time", "engine_options",
                 "substitutions")
        a["engine"] = meta["engine"]
        a["engine_version"] = meta.get("engine_version", "")
        a["wall_time"] = float(meta["wall_time"])
        a["setup_time"] = float(meta.get("setup_time", 0.0))
        a["compile_time"] = float(meta.get("compile_time", 0.0))
        a["engine_options"] = json.dumps(meta.get("engine_options", {}), sort_keys=True)
        a["substitutions"] = json.dumps(meta.get("substitutions", {}), sort_keys=True)
        a["engine_info"] = json.dumps({k: v for k, v in meta.items() if k not in known}, sort_keys=True,
                                      default=float)
        a["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        self.h5.flush()
        a["complete"] = True
        self.h5.close()
        os.replace(self.part, self.path)
        return self.path

    def abort(self) -> None:
        """Close without marking complete (the ``.part`` file stays, incomplete).  What cannot be written any
        more (a full disk) is dropped: the error that stopped the run is the one to report."""
        if self.h5.id.valid:
            try:
                self._flush()
            except OSError:
                self._buf.clear()
            finally:
                try:
                    self.h5.close()
                except OSError:
                    pass

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None:
            self.abort()
        return False


def version_mismatch(path, version: int) -> str:
    """The line for a result file of another schema version.  A reader reads its own version only: a field
    added in a way old readers can ignore keeps the version, any other change raises it.  No migration exists
    from version 1 (demwf before streamed results: one whole-run layout) to 2; a run directory keeps its
    ``scene.json``, so ``demwf run DIR/scene.json`` makes the result again."""
    from demwf.version import __version__

    if version > SCHEMA_VERSION:
        return (f"{path}: result schema_version {version}, written by a newer demwf; this demwf ({__version__}) "
                f"reads schema_version {SCHEMA_VERSION}: upgrade demwf (pip install -U demwf) to read it")
    return (f"{path}: result schema_version {version}, written by an older demwf; this demwf reads schema_version "
            f"{SCHEMA_VERSION} and has no migration from {version}: run it again "
            f"(demwf run {Path(path).parent / 'scene.json'})")


class Result:
    """Read-only, lazy view of a result file (see the module docstring for the schema).

    Parameters
    ----------
    path : str or Path
        A ``result.h5`` file or a run directory holding one.
    """

    def __init__(self, path):
        path = Path(path)
        if path.is_dir():
            path = path / "result.h5"
        if not path.exists():
            raise FileNotFoundError(f"no result file at {path}")
        self.path = path
        #: seconds from the scene's build to the engine start (set by demwf.workflows.runs.execute)
        self.prepare_time = None
        with h5py.File(path, "r") as h5:
            if h5.attrs.get("schema") != "demwf-result":
                raise ValueError(f"{path} is not a demwf result file")
            version = int(h5.attrs.get("schema_version", 0))
            if version != SCHEMA_VERSION:
                raise ValueError(version_mismatch(path, version))
            if not bool(h5.attrs.get("complete", False)):
                raise ValueError(f"{path} is incomplete (the run was interrupted)")
            self.attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in h5.attrs.items()}
            self.n_frames = int(h5["frames/step"].shape[0]) if "frames" in h5 else 0

    def _read(self, *keys):
        with h5py.File(self.path, "r") as h5:
            out = h5
            for k in keys:
                out = out[k]
            return out[()]

    @cached_property
    def _series(self) -> dict:
        with h5py.File(self.path, "r") as h5:
            return {k: v[()] for k, v in h5["series"].items()}

    @cached_property
    def scene(self):
        """The :class:`~demwf.scene.Scene` that produced this result."""
        from demwf.scene.bonds import BondTable
        from demwf.scene.model import Scene
        from demwf.scene.particles import ParticleTable

        with h5py.File(self.path, "r") as h5:
            table = ParticleTable.read_h5(h5["scene_particles"])
            bonds = BondTable.read_h5(h5["scene_bonds"]) if "scene_bonds" in h5 else None
        data = json.loads(self.attrs["scene"])
        data["particles"] = table
        if bonds is not None:
            data["bonds"] = bonds
        return Scene.from_dict(data)

    @property
    def engine(self) -> str:
        return self.attrs["engine"]

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        return self._series["time"]

    @property
    def step(self) -> np.ndarray:
        return self._series["step"]

    @property
    def stage(self) -> np.ndarray:
        return self._series["stage"]

    @cached_property
    def probe_names(self) -> list[str]:
        with h5py.File(self.path, "r") as h5:
            return list(h5["probes"])

    def probe(self, name: str) -> dict[str, np.ndarray]:
        """Time series of probe ``name``: position, velocity, omega, force, displacement."""
        with h5py.File(self.path, "r") as h5:
            if name not in h5["probes"]:
                raise KeyError(f"no probe {name!r}; probes: {list(h5['probes'])}")
            return {k: v[()] for k, v in h5["probes"][name].items()}

    @cached_property
    def wall_names(self) -> list[str]:
        with h5py.File(self.path, "r") as h5:
            return [n for n in h5["walls"] if not np.isnan(h5["walls"][n]["force"][()]).all()]

    def wall(self, name: str) -> dict[str, np.ndarray]:
        """Time series of wall ``name``: force [N] of the particles on it, position [m] of its reference point."""
        if name not in self.wall_names:
            raise KeyError(f"no wall series {name!r}; recorded by this engine: {self.wall_names}")
        with h5py.File(self.path, "r") as h5:
            return {k: v[()] for k, v in h5["walls"][name].items()}

    @cached_property
    def particles(self) -> dict[str, np.ndarray]:
        """Static particle data: id, type, radius [m], mass [kg], group (codes), sorted by id."""
        with h5py.File(self.path, "r") as h5:
            return {k: v[()] for k, v in h5["particles"].items()}

    @cached_property
    def final(self) -> dict[str, np.ndarray]:
        """State after the last step: id, position, velocity, omega, force, sorted by id."""
        with h5py.File(self.path, "r") as h5:
            out = {k: v[()] for k, v in h5["final"].items()}
            out["step"] = int(h5["final"].attrs["step"])
            return out

    @cached_property
    def frame_steps(self) -> np.ndarray:
        """Steps of the saved particle frames."""
        return self._read("frames", "step") if self.n_frames else np.zeros(0, np.int64)

    @cached_property
    def frame_stages(self) -> np.ndarray:
        """Stage index of each saved particle frame."""
        return self._read("frames", "stage") if self.n_frames else np.zeros(0, np.int64)

    def frame(self, k: int) -> dict[str, np.ndarray]:
        """Particle frame ``k`` (negative counts from the end): step, time, stage, id, position, velocity, omega,
        force; only that frame is read from disk."""
        if not self.n_frames:
            raise KeyError("this result holds no particle frames (particles_every was 'none')")
        if not -self.n_frames <= k < self.n_frames:
            raise IndexError(f"frame {k}: this result holds {self.n_frames} frames")
        k %= self.n_frames
        with h5py.File(self.path, "r") as h5:
            g = h5["frames"]
            a, b = (int(v) for v in g["offset"][k:k + 2])
            out = {q: g[q][a:b] for q in ("id",) + STATE}
            out.update(step=int(g["step"][k]), time=float(g["time"][k]), stage=int(g["stage"][k]))
        return out

    def trajectory(self, name: str) -> np.ndarray:
        """All frames of ``name`` (position/velocity/omega/force) as one (m, N, 3) array (loads them all)."""
        if name not in STATE:
            raise KeyError(f"trajectory name must be one of {STATE}")
        if not self.n_frames:
            raise KeyError("this result holds no particle frames (particles_every was 'none')")
        with h5py.File(self.path, "r") as h5:
            off = h5["frames/offset"][()]
            sizes = np.diff(off)
            if not (sizes == sizes[0]).all():
                raise ValueError("the particle count changes between frames; read them one by one with frame(k)")
            return h5["frames"][name][()].reshape(self.n_frames, int(sizes[0]), 3)

    def final_table(self):
        """The final state as a :class:`~demwf.scene.particles.ParticleTable` (ids, types, radii and groups of the scene)."""
        from demwf.scene.particles import ParticleTable

        f, p = self.final, self.particles
        if not np.array_equal(f["id"], p["id"]):
            raise ValueError("final state and particle table hold different ids")
        names = str(self._read_attr("particles", "group_names")).split("|")
        return ParticleTable(p["id"], p["type"], p["radius"], f["position"], f["velocity"], f["omega"], p["group"],
                             group_names=names)

    @property
    def bond_probe_rows(self) -> list[int]:
        """Rows of the bond table whose loads were sampled."""
        return self.scene.bond_probe_rows

    def bond_probe(self, row: int) -> dict[str, np.ndarray]:
        """force [N], moment [N m] (n, 3) and stress [Pa] (n, 2: tensile, shear) of bond ``row`` on its j."""
        with h5py.File(self.path, "r") as h5:
            key = f"bond_probes/{row}"
            if key not in h5:
                raise KeyError(f"bond row {row} was not sampled (sampled: {self.bond_probe_rows})")
            return {q: h5[key][q][()] for q in ("force", "moment", "stress")}

    @property
    def broken(self) -> dict[str, np.ndarray]:
        """The broken bonds in order: bond (row), step, time [s], mode (1 tensile, 2 shear), position [m]."""
        with h5py.File(self.path, "r") as h5:
            if "broken" not in h5:
                return {"bond": np.zeros(0, np.int64), "step": np.zeros(0, np.int64), "time": np.zeros(0),
                        "mode": np.zeros(0, np.int8), "position": np.zeros((0, 3))}
            return {k: h5["broken"][k][()] for k in ("bond", "step", "time", "mode", "position")}

    def bond_table(self, final: bool = True):
        """The bond table after the last step (or at the start): a :class:`~demwf.scene.bonds.BondTable`, or None."""
        from demwf.scene.bonds import BondTable

        with h5py.File(self.path, "r") as h5:
            key = "final_bonds" if final else "scene_bonds"
            return BondTable.read_h5(h5[key]) if key in h5 else None

    def _read_attr(self, group, name):
        with h5py.File(self.path, "r") as h5:
            return h5[group].attrs[name]

    @property
    def substitutions(self) -> dict:
        return json.loads(self.attrs.get("substitutions", "{}"))

    @property
    def engine_options(self) -> dict:
        return json.loads(self.attrs.get("engine_options", "{}"))

    @property
    def engine_info(self) -> dict:
        return json.loads(self.attrs.get("engine_info", "{}"))

    def metadata(self) -> dict:
        """Engine, version, steps, particle-steps, wall, setup, compile and loop time [s], dt [s], substitutions."""
        a = self.attrs
        return {
            "engine": a["engine"],
            "engine_version": a["engine_version"],
            "steps": int(a["steps"]),
            "n_particles": int(a["n_particles"]),
            "particle_steps": int(a["particle_steps"]),
            "wall_time": float(a["wall_time"]),
            "setup_time": float(a["setup_time"]),
            "compile_time": float(a["compile_time"]),
            "loop_time": float(self.engine_info.get("loop_time", a["wall_time"])),
            "dt": float(a["dt"]),
            "substitutions": self.substitutions,
        }


def open_run(path, where: str = "specimen", kinds: tuple[str, ...] = ()) -> Result:
    """The result of the finished run at ``path`` (its directory or its ``result.h5``), or an InputError naming
    ``where`` (the parameter that gave the path) and what is wrong with it.

    ``kinds``, where given, are the experiments whose runs may serve here: a run of another registered
    experiment (its summary names experiment parameters) is refused; a run of a scene of one's own (``demwf run
    SCENE_FILE``, a recipe bed) is taken as it is.
    """
    text = str(path)
    if not text:
        raise InputError(f"{where}: empty; give a run directory (runs/<experiment>/<hash>)")
    p = Path(path)
    if not p.exists():
        raise InputError(f"{where} = {text!r}: no such file or directory")
    run_dir = p if p.is_dir() else p.parent
    if ".failed-" in run_dir.name or ".interrupted-" in run_dir.name or run_dir.name.endswith(".part"):
        raise InputError(f"{where} = {text!r}: an unfinished run (failed or interrupted); use a finished one")
    file = p / "result.h5" if p.is_dir() else p
    if not file.is_file():
        raise InputError(f"{where} = {text!r}: not a run directory (it holds no result.h5)")
    try:
        res = Result(file)
    except OSError:
        raise InputError(f"{where} = {text!r}: {file.name} is not a readable HDF5 file (truncated, or not a "
                         "result file)") from None
    except (FileNotFoundError, ValueError) as exc:
        raise InputError(f"{where} = {text!r}: {exc}") from None
    summary = run_dir / "summary.json"
    if kinds and summary.is_file():
        try:
            s = json.loads(summary.read_text())
        except ValueError:
            s = {}
        made_by = s.get("experiment")
        if "parameters" in s and made_by not in kinds:
            raise InputError(f"{where} = {text!r}: a run of {made_by}; expected a run of {' or '.join(kinds)} "
                             "(or of a scene of your own)")
    return res
