"""The result file every engine writes, and the one class that reads it.

Schema (HDF5, ``schema_version`` 1; all SI)::

    /                      attrs: schema="demwf-result", schema_version, complete,
                                  engine, engine_version, scene (JSON), dt [s],
                                  steps, particle_steps, wall_time [s],
                                  compile_time [s], engine_options (JSON),
                                  substitutions (JSON), created (ISO 8601)
    /series/step           (n,)        int64, step of each output sample
    /series/time           (n,)        time [s]
    /series/stage          (n,)        int32, stage index of each sample
    /probes/<name>/position  (n, 3)    [m]
    /probes/<name>/velocity  (n, 3)    [m/s]
    /probes/<name>/omega     (n, 3)    [rad/s]
    /probes/<name>/force     (n, 3)    [N] total force on the particle
    /probes/<name>/displacement (n, 3) [m] position minus its first sample
    /particles/id, type, radius [m], mass [kg]        (N,)
    /particles/position, velocity, omega, force       (n, N, 3), only if the
                                                       scene keeps trajectories
    /final/position, velocity, omega, force           (N, 3), the last sample
    /walls/<name>/force     (n, 3)     [N] force of the particles on the wall
    /walls/<name>/position  (n, 3)     [m] its reference point (engines that
                                       record wall loads; may be empty)

The file is written as ``result.h5.part`` and renamed to ``result.h5`` only
after every dataset and the ``complete`` attribute are on disk, so an
interrupted run never leaves a complete-looking result.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import h5py
import numpy as np

SCHEMA_VERSION = 1
_STATE = ("position", "velocity", "omega", "force")


@dataclass
class Frames:
    """What an engine hands over: particle states at the output steps.

    Arrays are sorted by particle id; state arrays have shape (n, N, 3).
    """

    step: np.ndarray
    stage: np.ndarray
    id: np.ndarray
    type: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    force: np.ndarray
    walls: dict = field(default_factory=dict)  # name -> {"force": (n, 3), "position": (n, 3)}


def write_result(path: str | Path, frames: Frames, scene, meta: dict) -> Path:
    """Write ``frames`` of ``scene`` to ``path`` atomically; return the path.

    ``meta`` must hold engine, engine_version, wall_time; may hold
    compile_time, engine_options, substitutions.
    """
    path = Path(path)
    part = path.with_name(path.name + ".part")
    n = len(frames.step)
    if n == 0:
        raise ValueError("no output samples to write")
    idx = {int(i): k for k, i in enumerate(frames.id)}
    with h5py.File(part, "w") as h5:
        a = h5.attrs
        a["schema"] = "demwf-result"
        a["schema_version"] = SCHEMA_VERSION
        a["complete"] = False
        a["scene"] = scene.to_json(indent=None)
        a["dt"] = scene.dt
        a["steps"] = int(frames.step[-1])
        a["particle_steps"] = int(frames.step[-1]) * len(frames.id)
        a["engine"] = meta["engine"]
        a["engine_version"] = meta.get("engine_version", "")
        a["wall_time"] = float(meta["wall_time"])
        a["compile_time"] = float(meta.get("compile_time", 0.0))
        a["engine_options"] = json.dumps(meta.get("engine_options", {}), sort_keys=True)
        a["substitutions"] = json.dumps(meta.get("substitutions", {}), sort_keys=True)
        a["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
        s = h5.create_group("series")
        s["step"] = frames.step.astype(np.int64)
        s["time"] = frames.step * scene.dt
        s["stage"] = frames.stage.astype(np.int32)
        pr = h5.create_group("probes")
        for probe in scene.output.probes:
            g = pr.create_group(probe.name)
            k = idx[probe.particle]
            for name in _STATE:
                g[name] = getattr(frames, name)[:, k, :]
            g["displacement"] = frames.position[:, k, :] - frames.position[0, k, :]
        p = h5.create_group("particles")
        for name in ("id", "type", "radius", "mass"):
            p[name] = getattr(frames, name)
        if scene.output.particles:
            for name in _STATE:
                p.create_dataset(name, data=getattr(frames, name), compression="gzip", shuffle=True)
        wg = h5.create_group("walls")
        for name, series in frames.walls.items():
            g = wg.create_group(name)
            g["force"] = series["force"]
            g["position"] = series["position"]
        f = h5.create_group("final")
        for name in _STATE:
            f[name] = getattr(frames, name)[-1]
        h5.flush()
        a["complete"] = True
    os.replace(part, path)
    return path


class Result:
    """Read-only view of a result file (see the module docstring for the schema).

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
        with h5py.File(path, "r") as h5:
            if h5.attrs.get("schema") != "demwf-result":
                raise ValueError(f"{path} is not a demwf result file")
            if not bool(h5.attrs.get("complete", False)):
                raise ValueError(f"{path} is incomplete (the run was interrupted)")
            self.attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in h5.attrs.items()}
            self._series = {k: v[()] for k, v in h5["series"].items()}
            self._probes = {n: {k: v[()] for k, v in g.items()} for n, g in h5["probes"].items()}
            self._particles = {k: h5["particles"][k][()] for k in ("id", "type", "radius", "mass")}
            self._final = {k: v[()] for k, v in h5["final"].items()}
            self._walls = {n: {k: v[()] for k, v in g.items()} for n, g in h5.get("walls", {}).items()}
            self.has_trajectory = "position" in h5["particles"]

    @cached_property
    def scene(self):
        """The :class:`~demwf.scene.Scene` that produced this result."""
        from .scene import Scene

        return Scene.from_json(self.attrs["scene"])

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

    @property
    def probe_names(self) -> list[str]:
        return list(self._probes)

    def probe(self, name: str) -> dict[str, np.ndarray]:
        """Time series of probe ``name``: position, velocity, omega, force, displacement."""
        try:
            return self._probes[name]
        except KeyError:
            raise KeyError(f"no probe {name!r}; probes: {self.probe_names}") from None

    def wall(self, name: str) -> dict[str, np.ndarray]:
        """Time series of wall ``name``: force [N] of the particles on it, position [m]."""
        try:
            return self._walls[name]
        except KeyError:
            raise KeyError(f"no wall series {name!r}; recorded: {list(self._walls)}") from None

    @property
    def particles(self) -> dict[str, np.ndarray]:
        """Static particle data: id, type, radius [m], mass [kg]."""
        return self._particles

    @property
    def final(self) -> dict[str, np.ndarray]:
        """Final particle state (position, velocity, omega, force), sorted by id."""
        return self._final

    def trajectory(self, name: str) -> np.ndarray:
        """Full (n, N, 3) array of ``name`` in position/velocity/omega/force."""
        if name not in _STATE:
            raise KeyError(f"trajectory name must be one of {_STATE}")
        with h5py.File(self.path, "r") as h5:
            if name not in h5["particles"]:
                raise KeyError("this result keeps no trajectories (output.particles was false)")
            return h5["particles"][name][()]

    @property
    def substitutions(self) -> dict:
        return json.loads(self.attrs.get("substitutions", "{}"))

    @property
    def engine_options(self) -> dict:
        return json.loads(self.attrs.get("engine_options", "{}"))

    def metadata(self) -> dict:
        """Engine, version, steps, particle-steps, wall time, dt, substitutions."""
        a = self.attrs
        return {
            "engine": a["engine"],
            "engine_version": a["engine_version"],
            "steps": int(a["steps"]),
            "particle_steps": int(a["particle_steps"]),
            "wall_time": float(a["wall_time"]),
            "compile_time": float(a["compile_time"]),
            "dt": float(a["dt"]),
            "substitutions": self.substitutions,
        }
