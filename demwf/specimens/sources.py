"""Particles and bonds from sources: files, recipes and finished runs (specimens), and scene files read with them.

A *specimen* is a finished run whose final state (positions, velocities,
angular velocities; ids, types, radii and groups from its scene) starts
another scene: ``particles = {specimen = "runs/pour/<hash>"}`` or
``--set specimen=RUN_DIR``.  Contact history does not travel: LIGGGHTS'
``read_data`` cannot take it, so a continued run starts with zero tangential
and rolling history on both engines (see docs/reports/specimens.md).

A scene file names its particles (and bonds) by source; :func:`load_scene` and
:func:`scene_from_dict` read the sources into tables *before* the Scene is
validated, so validation itself never touches a file.
"""

from __future__ import annotations

from pathlib import Path

from demwf.errors import InputError
from demwf.results.result import open_run
from demwf.scene import files
from demwf.scene.bonds import BondTable
from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable
from demwf.specimens.recipes import RECIPES


def from_source(spec: dict, base: Path) -> ParticleTable:
    """A particle table from a scene file's ``particles`` table: ``file``, ``recipe`` or ``specimen``."""
    keys = [k for k in ("file", "recipe", "specimen") if k in spec]
    if len(keys) != 1:
        raise InputError("particles: give exactly one of file = PATH, recipe = NAME, specimen = RUN_DIR "
                         f"(got {', '.join(sorted(spec)) or 'nothing'})")
    key = keys[0]
    if key == "file":
        if len(spec) > 1:
            raise InputError(f"particles: unknown field {sorted(set(spec) - {'file'})[0]!r} beside file")
        return ParticleTable.load(_resolve(spec["file"], base))
    if key == "specimen":
        if len(spec) > 1:
            raise InputError(f"particles: unknown field {sorted(set(spec) - {'specimen'})[0]!r} beside specimen")
        return from_run(_resolve(spec["specimen"], base), "particles.specimen")
    name = spec["recipe"]
    if not isinstance(name, str) or name not in RECIPES:
        raise InputError(f"particles.recipe = {name!r}: allowed values {', '.join(RECIPES)}")
    args = {k: v for k, v in spec.items() if k != "recipe"}
    import inspect

    allowed = list(inspect.signature(RECIPES[name]).parameters)
    unknown = [k for k in args if k not in allowed]
    if unknown:
        raise InputError(f"particles: unknown parameter {unknown[0]!r} of recipe {name}; allowed: {', '.join(allowed)}")
    try:
        return RECIPES[name](**args)
    except (TypeError, ValueError, ArithmeticError) as exc:  # a text or list where a number goes, an overflow
        given = ", ".join(f"{k} = {v!r}" for k, v in args.items())
        raise InputError(f"particles (recipe {name}: {given}): {type(exc).__name__}: {exc}") from None


def _resolve(path, base: Path) -> Path:
    p = Path(path)
    return p if p.is_absolute() else Path(base) / p


def from_run(run_dir, where: str = "specimen", kinds: tuple[str, ...] = ()) -> ParticleTable:
    """The final state of a finished run as a particle table (ids, types, radii, groups from its scene);
    bad runs are refused by :func:`open_run`."""
    return open_run(run_dir, where, kinds).final_table()


def bonds_from_run(run_dir):
    """The bond table after a finished run (broken bonds flagged, the state carried on), or an InputError."""
    table = open_run(run_dir, "bonds.specimen").bond_table(final=True)
    if table is None:
        raise InputError(f"bonds.specimen = {str(run_dir)!r}: the run had no bonds")
    return table


def check_compatible(specimen_scene, materials, where="specimen") -> None:
    """Refuse a specimen whose first materials differ from ``materials`` (by E, nu, density)."""
    for k, (a, b) in enumerate(zip(specimen_scene.materials, materials)):
        if (abs(a.E - b.E) > 1e-12 * b.E or a.poisson != b.poisson or a.density != b.density):
            raise InputError(f"{where}: material {k + 1} differs (E {a.E:g} Pa, nu {a.poisson:g}, rho {a.density:g}) "
                             f"from this scene's (E {b.E:g} Pa, nu {b.poisson:g}, rho {b.density:g})")


def bonds_from_source(spec: dict, base: Path):
    """A bond table from a scene file's ``bonds`` table: ``{file = "bonds.h5"}`` (a /bonds group) or
    ``{specimen = "RUN_DIR"}`` (the bond table after a finished run)."""
    if set(spec) == {"specimen"}:
        return bonds_from_run(_resolve(spec["specimen"], base))
    import h5py

    path = _resolve(spec["file"], base)
    if not path.is_file():
        raise InputError(f"bonds.file = {str(path)!r}: no such file")
    try:
        with h5py.File(path, "r") as h5:
            if "bonds" not in h5:
                raise InputError(f"bonds.file = {str(path)!r}: holds no /bonds group")
            return BondTable.read_h5(h5["bonds"], where="bonds.file")
    except OSError as exc:
        raise InputError(f"bonds.file = {str(path)!r}: not an HDF5 file ({exc})") from None


def resolve(data: dict, base=".") -> dict:
    """``data`` (a scene's fields) with its particle and bond sources read into tables, relative paths taken from
    ``base``; the rest as it was."""
    out = dict(data)
    if isinstance(out.get("particles"), dict):
        out["particles"] = from_source(out["particles"], Path(base))
    bonds = out.get("bonds")
    if isinstance(bonds, dict) and set(bonds) in ({"file"}, {"specimen"}):
        out["bonds"] = bonds_from_source(bonds, Path(base))
    return out


def scene_from_dict(data: dict, base=".") -> Scene:
    """The Scene of ``data`` (a scene's fields), its sources read first (:func:`resolve`)."""
    if not isinstance(data, dict):
        raise InputError("scene: expected a table of fields (name, materials, particles, ...)")
    return Scene.from_dict(resolve(data, base))


def load_scene(path, overrides: dict | None = None) -> Scene:
    """Read a scene file: ``.toml`` or ``.json``, or a directory holding ``scene.json`` and ``particles.h5``.

    ``overrides`` maps dotted paths (``stages.0.steps``, ``particles.n``) to values set before the sources are
    read and the scene is validated; relative paths in the file are taken from its directory.
    """
    data, base = files.read(path)
    for key, value in (overrides or {}).items():
        files.set_path(data, key, value)
    return scene_from_dict(data, base)
