"""The particle table of a Scene: column arrays, validated vectorised, hashed by content.

A :class:`ParticleTable` holds one row per sphere, always sorted by id:

========  =========  ======  ==========================================
column    shape      dtype   meaning
========  =========  ======  ==========================================
id        (N,)       int64   particle id, >= 1, unique
type      (N,)       int32   material type, 1-based index into Scene.materials
radius    (N,)       f8      radius [m], > 0
position  (N, 3)     f8      centre [m]
velocity  (N, 3)     f8      [m/s]
omega     (N, 3)     f8      angular velocity [rad/s]
group     (N,)       int32   index into ``group_names`` (motion groups)
========  =========  ======  ==========================================

The arrays are read-only views, so a table (and the Scene holding it) cannot
change after validation.  Tables travel as HDF5 datasets (``particles.h5``
beside ``scene.json``, or a group of ``result.h5``), CSV files or inline
records; :meth:`ParticleTable.digest` hashes the bytes of every column.

The bond table (a later addition) follows the same pattern: column arrays,
one vectorised validator, a content hash, the same HDF5 layout.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np

from demwf.errors import InputError

COLUMNS = ("id", "type", "radius", "position", "velocity", "omega", "group")
VECTORS = ("position", "velocity", "omega")
GROUP_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
DEFAULT_GROUP = "free"
#: CSV columns: id, type, radius, x, y, z, then optional vx vy vz, wx wy wz, group
CSV_COLUMNS = ("id", "type", "radius", "x", "y", "z", "vx", "vy", "vz", "wx", "wy", "wz", "group")


class ParticleTable:
    """Immutable column arrays of N spheres (see the module docstring for the columns).

    Parameters
    ----------
    id, type, radius : array_like, shape (N,)
        Particle ids (>= 1, unique), material types (>= 1), radii [m] (> 0).
    position : array_like, shape (N, 3)
        Centres [m].
    velocity, omega : array_like, shape (N, 3), optional
        Velocities [m/s] and angular velocities [rad/s]; zero if omitted.
    group : array_like of str or int, shape (N,), optional
        Motion group of each particle: names, or indices into ``group_names``.
    group_names : sequence of str, optional
        Names the integer ``group`` codes refer to.
    where : str
        Field name used in error messages (``particles`` by default).

    Raises
    ------
    InputError
        One line naming the first bad row, its id, the field and the allowed
        range: wrong shape, NaN or inf, radius <= 0, id < 1, duplicate id,
        type < 1, a bad group name.
    """

    __slots__ = ("id", "type", "radius", "position", "velocity", "omega", "group", "group_names", "_digest")

    def __init__(self, id, type, radius, position, velocity=None, omega=None, group=None, group_names=None,
                 where="particles"):
        n = _length(id, where)
        ids = _array(id, np.int64, (n,), f"{where}.id")
        cols = {
            "id": ids,
            "type": _array(type, np.int32, (n,), f"{where}.type"),
            "radius": _array(radius, np.float64, (n,), f"{where}.radius"),
            "position": _array(position, np.float64, (n, 3), f"{where}.position"),
            "velocity": _array(np.zeros((n, 3)) if velocity is None else velocity, np.float64, (n, 3),
                               f"{where}.velocity"),
            "omega": _array(np.zeros((n, 3)) if omega is None else omega, np.float64, (n, 3), f"{where}.omega"),
        }
        codes, names = _groups(group, group_names, n, where)
        cols["group"] = codes
        _validate(cols, where)
        order = np.argsort(ids, kind="stable")
        if not np.all(order == np.arange(n)):
            cols = {k: v[order] for k, v in cols.items()}
        for k, v in cols.items():
            v = np.ascontiguousarray(v)
            v.flags.writeable = False
            object.__setattr__(self, k, v)
        object.__setattr__(self, "group_names", tuple(names))
        object.__setattr__(self, "_digest", None)

    def __setattr__(self, name, value):
        raise AttributeError("a ParticleTable is immutable; build a new one")

    # -- basic protocol ------------------------------------------------------
    def __len__(self) -> int:
        return len(self.id)

    def __eq__(self, other) -> bool:
        return isinstance(other, ParticleTable) and self.digest() == other.digest()

    def __hash__(self) -> int:
        return hash(self.digest())

    def __repr__(self) -> str:
        return f"ParticleTable(N={len(self)}, groups={list(self.group_names)}, digest={self.digest()[:12]})"

    def digest(self) -> str:
        """sha256 over every column's bytes and the group names (hex)."""
        if self._digest is None:
            h = hashlib.sha256()
            for k in COLUMNS:
                a = getattr(self, k)
                h.update(f"{k}:{a.dtype.str}:{a.shape}".encode())
                h.update(a.tobytes())
            h.update("|".join(self.group_names).encode())
            object.__setattr__(self, "_digest", h.hexdigest())
        return self._digest

    def group_of(self, name: str) -> np.ndarray:
        """Boolean mask of the particles in group ``name``."""
        if name not in self.group_names:
            return np.zeros(len(self), bool)
        return self.group == self.group_names.index(name)

    def mass(self, densities) -> np.ndarray:
        """Masses [kg] from the per-type ``densities`` [kg/m^3] (same formula order as LIGGGHTS)."""
        rho = np.asarray(densities, float)[self.type - 1]
        r = self.radius
        return 4.0 * np.pi / 3.0 * r * r * r * rho

    # -- constructors --------------------------------------------------------
    @classmethod
    def from_records(cls, records, where="particles") -> "ParticleTable":
        """From a list of dicts (inline JSON/TOML): id, position, radius; optional type, velocity, omega, group."""
        if not isinstance(records, (list, tuple)) or not records:
            raise InputError(f"{where}: expected a non-empty list of particles (id, position, radius, ...)")
        allowed = set(COLUMNS)
        for k, r in enumerate(records):
            if not isinstance(r, dict):
                raise InputError(f"{where}[{k}]: expected a table with id, position, radius")
            extra = set(r) - allowed
            if extra:
                raise InputError(f"{where}[{k}]: unknown field {sorted(extra)[0]!r}; allowed: {', '.join(COLUMNS)}")
            for need in ("id", "position", "radius"):
                if need not in r:
                    raise InputError(f"{where}[{k}]: missing field {need!r}")

        def col(name, default):
            return [r.get(name, default) for r in records]

        return cls(col("id", None), col("type", 1), col("radius", None), col("position", None),
                   col("velocity", (0.0, 0.0, 0.0)), col("omega", (0.0, 0.0, 0.0)), col("group", DEFAULT_GROUP),
                   where=where)

    @classmethod
    def from_csv(cls, path, where="particles") -> "ParticleTable":
        """From a CSV file with a header naming (a superset of) id, type, radius, x, y, z [, vx, vy, vz, wx, wy, wz, group]."""
        import pandas as pd

        path = Path(path)
        try:
            df = pd.read_csv(path, skipinitialspace=True, comment="#")
        except (OSError, ValueError, UnicodeDecodeError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise InputError(f"{where}.file = {str(path)!r}: cannot read CSV ({reason})") from None
        df.columns = [c.strip() for c in df.columns]
        missing = [c for c in ("id", "radius", "x", "y", "z") if c not in df.columns]
        if missing:
            raise InputError(f"{where}.file = {str(path)!r}: missing column(s) {', '.join(missing)}; "
                             f"columns: {', '.join(CSV_COLUMNS)}")
        unknown = [c for c in df.columns if c not in CSV_COLUMNS]
        if unknown:
            raise InputError(f"{where}.file = {str(path)!r}: unknown column {unknown[0]!r}; allowed: {', '.join(CSV_COLUMNS)}")

        def num(name, default=0.0):
            if name not in df.columns:
                return np.full(len(df), default)
            v = pd.to_numeric(df[name], errors="coerce").to_numpy(float)
            bad = np.nonzero(~np.isfinite(v))[0]
            if len(bad):
                raise InputError(f"{where}.file = {str(path)!r}: row {bad[0] + 1} column {name}: "
                                 f"not a finite number ({df[name].iloc[bad[0]]!r})")
            return v

        ids = num("id")
        if not np.all(ids == np.round(ids)):
            k = int(np.nonzero(ids != np.round(ids))[0][0])
            raise InputError(f"{where}.file = {str(path)!r}: row {k + 1} column id = {ids[k]}: ids are integers >= 1")
        group = df["group"].astype(str).str.strip().to_numpy() if "group" in df.columns else None
        return cls(ids.astype(np.int64), num("type", 1).astype(np.int64), num("radius"),
                   np.column_stack([num("x"), num("y"), num("z")]),
                   np.column_stack([num("vx"), num("vy"), num("vz")]),
                   np.column_stack([num("wx"), num("wy"), num("wz")]), group, where=where)

    def to_csv(self, path) -> Path:
        """Write the table as CSV (full precision) in the columns :meth:`from_csv` reads."""
        import pandas as pd

        data = {"id": self.id, "type": self.type, "radius": self.radius}
        for name, cols in (("position", "xyz"), ("velocity", ("vx", "vy", "vz")), ("omega", ("wx", "wy", "wz"))):
            for k, c in enumerate(cols):
                data[c] = getattr(self, name)[:, k]
        data["group"] = np.asarray(self.group_names, dtype=object)[self.group]
        pd.DataFrame(data).to_csv(path, index=False, float_format="%.17g")
        return Path(path)

    # -- HDF5 ------------------------------------------------------------------
    def write_h5(self, group) -> None:
        """Write the columns as datasets of an open h5py group."""
        for k in COLUMNS:
            group.create_dataset(k, data=getattr(self, k))
        group.attrs["group_names"] = "|".join(self.group_names)
        group.attrs["digest"] = self.digest()

    @classmethod
    def read_h5(cls, group, where="particles") -> "ParticleTable":
        """Read a table written by :meth:`write_h5` (an open h5py group)."""
        missing = [k for k in ("id", "radius", "position") if k not in group]
        if missing:
            raise InputError(f"{where}: HDF5 group {group.name!r} lacks dataset(s) {', '.join(missing)}")
        names = str(group.attrs.get("group_names", DEFAULT_GROUP)).split("|")
        get = lambda k: group[k][()] if k in group else None  # noqa: E731
        t = get("type")
        return cls(get("id"), np.ones(len(group["id"]), np.int32) if t is None else t, get("radius"),
                   get("position"), get("velocity"), get("omega"), get("group"),
                   group_names=names if "group" in group else None, where=where)

    def save(self, path) -> Path:
        """Write ``path`` (HDF5) holding this table under ``/particles``; atomically."""
        import os

        import h5py

        path = Path(path)
        part = path.with_name(path.name + ".part")
        with h5py.File(part, "w") as h5:
            self.write_h5(h5.create_group("particles"))
        os.replace(part, path)
        return path

    @classmethod
    def load(cls, path, where="particles") -> "ParticleTable":
        """Read a table from an HDF5 file (``/particles`` group, or the root) or a CSV file."""
        import h5py

        path = Path(path)
        if not path.exists():
            raise InputError(f"{where}.file = {str(path)!r}: no such file")
        if not path.is_file():
            raise InputError(f"{where}.file = {str(path)!r}: not a file (a directory?); give a CSV or HDF5 table")
        if path.stat().st_size == 0:
            raise InputError(f"{where}.file = {str(path)!r}: empty file")
        if path.suffix.lower() in (".csv", ".txt"):
            return cls.from_csv(path, where)
        try:
            with h5py.File(path, "r") as h5:
                return cls.read_h5(h5["particles"] if "particles" in h5 else h5, where)
        except OSError:
            raise InputError(f"{where}.file = {str(path)!r}: not a readable HDF5 file (truncated?) nor a CSV "
                             "table (.csv, .txt)") from None


# ------------------------------------------------------------------ helpers
def _length(ids, where) -> int:
    try:
        n = len(ids)
    except TypeError:
        raise InputError(f"{where}.id: expected an array of particle ids") from None
    if n == 0:
        raise InputError(f"{where}: the table is empty; at least one particle is needed")
    return n


def _array(value, dtype, shape, name) -> np.ndarray:
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers of shape {shape}") from None
    if a.shape != shape:
        if a.dtype == object and len(shape) == 2:  # ragged rows: find the first one of the wrong length
            for k, row in enumerate(value):
                if np.shape(row) != (3,):
                    raise InputError(f"{name}: row {k} = {row!r}: expected 3 components (x, y, z)")
        raise InputError(f"{name}: shape {a.shape}, expected {shape}")
    if a.dtype.kind not in "iufb":
        try:
            a = a.astype(np.float64)
        except (TypeError, ValueError):
            raise InputError(f"{name}: expected numbers") from None
    if np.dtype(dtype).kind in "iu":
        if a.dtype.kind == "f":
            bad = ~np.isfinite(a) | (a != np.round(a))
            if bad.any():
                k = int(np.nonzero(bad.reshape(len(a), -1).any(axis=1))[0][0])
                raise InputError(f"{name}: row {k}: {a[k]!r} is not an integer")
        return a.astype(dtype)
    return a.astype(dtype, copy=False)


def _groups(group, names, n, where):
    if group is None:
        return np.zeros(n, np.int32), [DEFAULT_GROUP]
    g = np.asarray(group)
    if g.shape != (n,):
        raise InputError(f"{where}.group: shape {g.shape}, expected ({n},)")
    if g.dtype.kind in "iu":
        if names is None:
            raise InputError(f"{where}.group: integer codes need group_names")
        names = list(names)
        if len(g) and (g.min() < 0 or g.max() >= len(names)):
            k = int(np.nonzero((g < 0) | (g >= len(names)))[0][0])
            raise InputError(f"{where}.group: row {k}: code {g[k]} outside [0, {len(names) - 1}]")
        codes = g.astype(np.int32)
    else:
        g = g.astype(str)
        uniq, codes = np.unique(g, return_inverse=True)
        names = [str(u) for u in uniq]
        codes = codes.astype(np.int32)
    for k, name in enumerate(names):
        if not GROUP_NAME.match(name):
            row = int(np.nonzero(codes == k)[0][0]) if (codes == k).any() else 0
            raise InputError(f"{where}.group: row {row}: {name!r} is not a valid group name "
                             "(a letter, then letters, digits or _)")
    return codes, names


def _first(mask) -> int:
    return int(np.nonzero(mask)[0][0])


def _validate(c, where) -> None:
    ids = c["id"]

    def fail(mask, field, value_of, rng):
        k = _first(mask)
        raise InputError(f"{where} row {k} (id {ids[k]}): {field} = {value_of(k)}: allowed range {rng}")

    for name in ("radius",) + VECTORS:
        a = c[name]
        bad = ~np.isfinite(a)
        if bad.ndim == 2:
            bad = bad.any(axis=1)
        if bad.any():
            fail(bad, name, lambda k: _fmt(a[k]), "finite numbers (no NaN or inf)")
    bad = c["radius"] <= 0
    if bad.any():
        fail(bad, "radius", lambda k: f"{c['radius'][k]:g}", "(0, inf) m")
    bad = ids < 1
    if bad.any():
        fail(bad, "id", lambda k: ids[k], "[1, inf) (integers)")
    bad = c["type"] < 1
    if bad.any():
        fail(bad, "type", lambda k: c["type"][k], "[1, number of materials]")
    order = np.argsort(ids, kind="stable")
    dup = np.nonzero(ids[order][1:] == ids[order][:-1])[0]
    if len(dup):
        i = order[dup[0] + 1]
        first = order[dup[0]]
        raise InputError(f"{where} row {i} (id {ids[i]}): id = {ids[i]}: duplicate of row {first}; ids must be unique")


def _fmt(v) -> str:
    v = np.atleast_1d(v)
    return "(" + ", ".join(f"{x:g}" for x in v) + ")" if len(v) > 1 else f"{v[0]:g}"
