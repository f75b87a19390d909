"""Bonds between particles: the model (scene header), the bond table (arrays) and the numbers the engines use.

A scene with bonds holds a :class:`BondModel` (``Scene.bond_model``: the law,
its stiffnesses and strengths) and a :class:`BondTable` (``Scene.bonds``:
which particle ids are bonded, the length at bonding, the law's state, which
bonds are broken).  Bonds are made between every pair closer than the sum of
their *contact radii* (:func:`create`), usually from the final state of an
unbonded run (a specimen), so the same table starts the bonded run on every
engine; the table travels with the specimen (``/final_bonds`` of a result).

Laws (engine.bonds states the formulas and the sign convention: tension
positive, loads on the first particle):

``harmonic``
    central spring ``F = k (L - L0)`` [N/m] (LIGGGHTS ``bond_style harmonic``
    with ``K = k / 2``, per bond type: demwf writes one type per distinct
    ``L0``).  It carries no shear, bending or twisting and never breaks.
``parallel``
    Potyondy & Cundall (2004) parallel bond, incremental: normal and shear
    stiffness *per area* ``S_n, S_t`` [N/m^3] over the bond cross-section
    ``A_b = pi r_b^2``: axial stiffness ``S_n A_b`` [N/m], shear ``S_t A_b``
    [N/m], twisting ``S_t J_b`` [N m/rad] with ``J_b = pi r_b^4 / 2``, and
    bending ``S_n J_b`` as the source wrote it (``bending = "source"``, the
    default) or ``S_n I_b`` with ``I_b = J_b / 2`` as Potyondy & Cundall
    did (``bending = "potyondy"``).  Breaks when the tensile stress
    ``F_n / A_b + |M_t| r_b / B`` reaches ``tensile_strength`` or the shear
    stress ``|F_t| / A_b + c |M_n| r_b / J_b`` reaches ``shear_strength``, with
    ``B = J_b, c = 2`` (source) or ``B = I_b, c = 1`` (Potyondy & Cundall).
``objective``
    the same stiffnesses and strengths, loads from the current positions
    and orientations against those at bonding (a total formulation: no
    load from a rigid motion of the pair, whatever its angle).

Granular contact between bonded particles: ``contact = "keep"`` (the
default: Hertz–Mindlin of the physical spheres acts beside the bond, as in
Potyondy & Cundall's parallel bond, and as LIGGGHTS 3.8.0 does whatever
``special_bonds`` says: docs/reports/bonds.md) or ``"exclude"`` (no contact while the
bond holds; reference engine only).
"""

from __future__ import annotations

import hashlib
import math
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from demwf.errors import InputError

LAWS = ("harmonic", "parallel", "objective")
#: columns of the law's state (engine.bonds: parallel F_n, F_t, M_n, M_t; objective n0_i, n0_j, q_rel0)
NSTATE = 10
BREAK_MODES = {0: "intact", 1: "tensile", 2: "shear"}


class BondModel(BaseModel):
    """The bond law of a scene and its parameters (SI; see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    law: Literal["harmonic", "parallel", "objective"]
    harmonic_stiffness: float | None = Field(None, gt=0, description="k of F = k (L - L0) [N/m] (harmonic)")
    normal_stiffness_per_area: float | None = Field(None, gt=0, description="S_n [N/m^3] (parallel, objective)")
    shear_stiffness_per_area: float | None = Field(None, gt=0, description="S_t [N/m^3] (parallel, objective)")
    radius: float | None = Field(None, gt=0, description="bond radius r_b [m] (parallel, objective)")
    tensile_strength: float | None = Field(None, gt=0, description="sigma_max [Pa]; none: never breaks in tension")
    shear_strength: float | None = Field(None, gt=0, description="tau_max [Pa]; none: never breaks in shear")
    bending: Literal["source", "potyondy"] = "source"
    contact: Literal["exclude", "keep"] = "keep"

    @model_validator(mode="after")
    def _fields(self):
        if self.law == "harmonic":
            if self.harmonic_stiffness is None:
                raise ValueError("law = 'harmonic' needs harmonic_stiffness (N/m, > 0)")
            extra = [k for k in ("normal_stiffness_per_area", "shear_stiffness_per_area", "radius",
                                 "tensile_strength", "shear_strength") if getattr(self, k) is not None]
            if extra:
                raise ValueError(f"law = 'harmonic' takes no {', '.join(extra)} (a central spring that never "
                                 "breaks)")
        else:
            missing = [k for k in ("normal_stiffness_per_area", "shear_stiffness_per_area", "radius")
                       if getattr(self, k) is None]
            if missing:
                raise ValueError(f"law = {self.law!r} needs {', '.join(missing)} (> 0; N/m^3, N/m^3, m)")
            if self.harmonic_stiffness is not None:
                raise ValueError(f"law = {self.law!r} takes no harmonic_stiffness (use the stiffnesses per area)")
        return self

    # -- the section and the stiffnesses of one bond ---------------------------
    def section(self) -> dict:
        """``A_b`` [m^2], ``J_b`` [m^4], ``I_b`` [m^4] and the bending inertia ``B`` and twist factor ``c`` of the
        stress formulas (see the module docstring)."""
        rb = self.radius
        A = math.pi * rb * rb
        J = math.pi * rb ** 4 / 2.0
        Ib = J / 2.0
        source = self.bending == "source"
        return {"A": A, "J": J, "I": Ib, "B": J if source else Ib, "c_twist": 2.0 if source else 1.0}

    def stiffnesses(self) -> dict:
        """Axial, shear [N/m], twisting and bending [N m/rad] stiffness of one bond."""
        if self.law == "harmonic":
            return {"axial": self.harmonic_stiffness, "shear": 0.0, "twisting": 0.0, "bending": 0.0}
        s = self.section()
        Sn, St = self.normal_stiffness_per_area, self.shear_stiffness_per_area
        return {"axial": Sn * s["A"], "shear": St * s["A"], "twisting": St * s["J"],
                "bending": Sn * (s["J"] if self.bending == "source" else s["I"])}


def model_of(law: str, normal_stiffness_per_area: float, shear_stiffness_per_area: float, radius: float,
             bending: str = "source", tensile_strength: float | None = None, shear_strength: float | None = None,
             harmonic_stiffness: float | None = None) -> BondModel:
    """The bond model of an experiment's parameters: the harmonic law takes ``harmonic_stiffness`` [N/m], by
    default the axial stiffness ``S_n A_b`` of the other laws (so the laws compare at one axial stiffness)."""
    if law == "harmonic":
        k = harmonic_stiffness or normal_stiffness_per_area * math.pi * radius ** 2
        return BondModel(law="harmonic", harmonic_stiffness=k)
    return BondModel(law=law, normal_stiffness_per_area=normal_stiffness_per_area,
                     shear_stiffness_per_area=shear_stiffness_per_area, radius=radius, bending=bending,
                     tensile_strength=tensile_strength, shear_strength=shear_strength)


class BondTable:
    """Immutable arrays of nb bonds: particle ids ``i``, ``j`` (int64), length at bonding ``length`` [m],
    the law's ``state`` (nb, 10; zeros: fresh) and ``broken`` (0 intact, 1 tensile, 2 shear)."""

    __slots__ = ("i", "j", "length", "state", "broken")

    def __init__(self, i, j, length, state=None, broken=None, where="bonds"):
        i = np.asarray(i, np.int64).reshape(-1)
        j = np.asarray(j, np.int64).reshape(-1)
        n = len(i)
        length = np.asarray(length, float).reshape(-1)
        state = np.zeros((n, NSTATE)) if state is None else np.asarray(state, float).reshape(n, NSTATE)
        broken = np.zeros(n, np.int8) if broken is None else np.asarray(broken, np.int8).reshape(-1)
        if len(j) != n or len(length) != n or len(broken) != n:
            raise InputError(f"{where}: i, j, length and broken must have one entry per bond ({n})")
        bad = np.nonzero((i < 1) | (j < 1) | (i == j))[0]
        if len(bad):
            k = int(bad[0])
            raise InputError(f"{where} row {k}: i = {i[k]}, j = {j[k]}: allowed: two different particle ids >= 1")
        bad = np.nonzero(~np.isfinite(length) | (length <= 0))[0]
        if len(bad):
            k = int(bad[0])
            raise InputError(f"{where} row {k}: length = {length[k]}: allowed range (0, inf) m")
        for name, v in (("i", i), ("j", j), ("length", length), ("state", state), ("broken", broken)):
            v = np.ascontiguousarray(v)
            v.flags.writeable = False
            object.__setattr__(self, name, v)

    def __setattr__(self, name, value):
        raise AttributeError("a BondTable is immutable; build a new one")

    def __len__(self) -> int:
        return len(self.i)

    def __repr__(self) -> str:
        return f"BondTable(nb={len(self)}, intact={int((self.broken == 0).sum())})"

    def digest(self) -> str:
        h = hashlib.sha256()
        for k in self.__slots__:
            h.update(getattr(self, k).tobytes())
        return h.hexdigest()

    # -- HDF5 ---------------------------------------------------------------------
    def write_h5(self, group) -> None:
        for k in self.__slots__:
            group.create_dataset(k, data=getattr(self, k))

    @classmethod
    def read_h5(cls, group, where="bonds") -> "BondTable":
        return cls(group["i"][()], group["j"][()], group["length"][()], group["state"][()], group["broken"][()],
                   where=where)

    @classmethod
    def from_pairs(cls, pairs, particles, where="bonds") -> "BondTable":
        """Bonds between the id pairs ``[[i, j], ...]`` with the lengths of ``particles``' positions."""
        a = np.asarray(pairs, np.int64)
        if a.ndim != 2 or a.shape[1] != 2:
            raise InputError(f"{where}: expected a list of [i, j] particle id pairs")
        return cls(a[:, 0], a[:, 1], _lengths(particles, a[:, 0], a[:, 1], where), where=where)


def _lengths(particles, i, j, where):
    row = {int(v): k for k, v in enumerate(particles.id)}
    for k, (a, b) in enumerate(zip(i, j)):
        for v in (a, b):
            if int(v) not in row:
                raise InputError(f"{where} row {k}: particle id {int(v)} is not in the particle table")
    ri = np.array([row[int(v)] for v in i], np.int64)
    rj = np.array([row[int(v)] for v in j], np.int64)
    return np.linalg.norm(particles.position[rj] - particles.position[ri], axis=1)


def create(particles, contact_radius: float | np.ndarray, box=None) -> BondTable:
    """A bond between every pair of ``particles`` closer than the sum of their contact radii [m].

    ``contact_radius``: one radius for all, or one per particle (table order).
    ``box``: a :class:`~demwf.scene.Box` for periodic sides (minimum image).
    Pairs are listed with i < j (ids), ordered by i then j.
    """
    from scipy.spatial import cKDTree

    x = np.asarray(particles.position, float)
    n = len(x)
    rc = np.broadcast_to(np.asarray(contact_radius, float), (n,))
    if not (np.isfinite(rc).all() and (rc > 0).all()):
        raise InputError("contact_radius: allowed range (0, inf) m")
    per = np.array(box.periodic if box is not None else (False,) * 3)
    if per.any():
        lo, span = np.array(box.lo), np.array(box.hi) - np.array(box.lo)
        xs = np.mod(x - lo, span)  # non-periodic sides: inside the box already, never wrapped (3x the span)
        tree = cKDTree(xs, boxsize=np.where(per, span, 3.0 * span))
    else:
        xs, span = x, np.ones(3)
        tree = cKDTree(xs)
    cand = tree.query_pairs(2.0 * float(rc.max()), output_type="ndarray")
    if len(cand) == 0:
        return BondTable(np.zeros(0), np.zeros(0), np.zeros(0))
    d = xs[cand[:, 1]] - xs[cand[:, 0]]
    d -= np.where(per, span * np.round(d / span), 0.0)
    dist = np.linalg.norm(d, axis=1)
    keep = dist < rc[cand[:, 0]] + rc[cand[:, 1]]
    c, dist = cand[keep], dist[keep]
    ids = particles.id
    a, b = ids[c[:, 0]], ids[c[:, 1]]
    lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
    order = np.lexsort((hi_, lo_))
    return BondTable(lo_[order], hi_[order], dist[order])
