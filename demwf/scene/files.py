"""Scene files on disk: TOML or JSON, or a saved scene directory (``scene.json`` and ``particles.h5``).

:func:`read` returns a file's fields as a dict, particle and bond sources (``{file = ...}``, ``{recipe =
...}``, ``{specimen = ...}``) as written; demwf.specimens.sources reads the sources and validates the scene.
:func:`set_path` applies ``--set`` overrides (dotted paths) to such a dict.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from demwf.errors import InputError
from demwf.scene.bonds import BondTable
from demwf.scene.particles import ParticleTable

SCENE_FILE = "scene.json"
PARTICLES_FILE = "particles.h5"
#: suffixes of scene files (beside directories holding a saved scene)
SUFFIXES = (".toml", ".json")


def is_scene_file(target) -> bool:
    """True when ``target`` names a scene file or a directory (rather than an experiment, whose names hold no
    path separator): a bad one is then refused by :func:`read` as a scene, not as an unknown experiment.  A bare
    name (no separator, no suffix) is a scene only as a directory holding ``scene.json``: run from inside a
    run root, ``bend-3pt`` is the experiment, not the root's ``bend-3pt/`` folder of runs."""
    p = Path(target)
    return p.suffix in SUFFIXES or "/" in str(target) or (p / SCENE_FILE).is_file()


def read(path) -> tuple[dict, Path]:
    """The fields of the scene file ``path`` and the directory its relative paths start from.

    ``path`` is a ``.toml`` or ``.json`` file, or a directory holding ``scene.json`` (and ``particles.h5``,
    whose particle and bond tables are read into the dict).
    """
    path = Path(path)
    if path.is_dir():
        if not (path / SCENE_FILE).exists():
            raise InputError(f"scene = {str(path)!r}: directory holds no {SCENE_FILE}")
        path = path / SCENE_FILE
    elif not path.exists():
        raise InputError(f"scene = {str(path)!r}: no such file")
    elif path.suffix not in SUFFIXES:
        raise InputError(f"scene = {str(path)!r}: allowed: a .toml or .json file, or a directory with {SCENE_FILE}")
    if path.stat().st_size == 0:
        raise InputError(f"scene = {str(path)!r}: empty file")
    try:
        text = path.read_text()
        data = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        reason = str(exc).splitlines()[0] if isinstance(exc, (tomllib.TOMLDecodeError, json.JSONDecodeError)) \
            else "not text"
        raise InputError(f"scene = {str(path)!r}: not valid {'TOML' if path.suffix == '.toml' else 'JSON'} "
                         f"({reason})") from None
    if not isinstance(data, dict):
        raise InputError(f"scene = {str(path)!r}: expected a table of fields (name, materials, particles, ...)")
    if "particles" not in data and (path.parent / PARTICLES_FILE).exists() and path.name == SCENE_FILE:
        data["particles"] = ParticleTable.load(path.parent / PARTICLES_FILE)
        _load_bonds(data, path.parent / PARTICLES_FILE)
    return data, path.parent


def _load_bonds(data: dict, path: Path) -> None:
    """Put the bond table of a saved scene's ``particles.h5`` into ``data`` (when it holds one)."""
    import h5py

    if "bonds" in data:
        return
    with h5py.File(path, "r") as h5:
        if "bonds" in h5:
            data["bonds"] = BondTable.read_h5(h5["bonds"])


def set_path(data: dict, dotted: str, value) -> None:
    """Set ``data[a][b][0]...`` from ``"a.b.0"``; numbers in ``value`` strings are parsed (JSON)."""
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError:
            pass
    keys = dotted.split(".")
    obj = data
    for i, k in enumerate(keys[:-1]):
        nxt = keys[i + 1]
        if isinstance(obj, list):
            try:
                obj = obj[int(k)]
            except (ValueError, IndexError):
                raise InputError(f"--set {dotted}: {k!r} is not an index of the list at {'.'.join(keys[:i]) or 'scene'}") from None
            continue
        if not isinstance(obj, dict):
            raise InputError(f"--set {dotted}: {'.'.join(keys[:i]) or 'scene'} holds no fields")
        if k not in obj:
            obj[k] = [] if nxt.isdigit() else {}
        obj = obj[k]
    last = keys[-1]
    if isinstance(obj, list):
        try:
            obj[int(last)] = value
        except (ValueError, IndexError):
            raise InputError(f"--set {dotted}: {last!r} is not an index of that list") from None
    elif isinstance(obj, dict):
        obj[last] = value
    else:
        raise InputError(f"--set {dotted}: {'.'.join(keys[:-1])} holds no fields")
