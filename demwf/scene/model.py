"""The Scene: one validated, serialisable description of a DEM simulation.

A Scene is plain data (pydantic models, JSON/TOML round trip) and the single
source of truth that every engine takes.  Physics numbers derived from it
(effective moduli, the time step) are computed by functions in this module or
in :mod:`demwf.physics.analytic`, never by templates.

Units are SI throughout.  Material types are numbered from 1 in the order of
``materials``; wall material types are ordinary entries of that list.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator

from demwf.errors import InputError
from demwf.physics import analytic
from demwf.scene.bonds import BondModel, BondTable
from demwf.scene.files import PARTICLES_FILE, SCENE_FILE
from demwf.scene.particles import ParticleTable

Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)  # every number finite


class Material(_Model):
    """Particle or wall material.  Give exactly one of E and G."""

    name: str = "material"
    youngs_modulus: float | None = Field(None, gt=0, description="Young's modulus E [Pa]")
    shear_modulus: float | None = Field(None, gt=0, description="shear modulus G [Pa]")
    poisson: float = Field(..., gt=-1.0, lt=0.5, description="Poisson ratio nu [-], in (-1, 0.5)")
    density: float = Field(..., gt=0, description="density [kg/m^3]")

    @model_validator(mode="after")
    def _one_modulus(self):
        if (self.youngs_modulus is None) == (self.shear_modulus is None):
            raise ValueError("give exactly one of youngs_modulus and shear_modulus (Pa, > 0)")
        return self

    @property
    def E(self) -> float:
        """Young's modulus [Pa]."""
        if self.youngs_modulus is not None:
            return self.youngs_modulus
        return analytic.youngs_from_shear(self.shear_modulus, self.poisson)

    @property
    def G(self) -> float:
        """Shear modulus [Pa]."""
        if self.shear_modulus is not None:
            return self.shear_modulus
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson))


class Motion(_Model):
    """Prescribed motion of a particle group: free (integrated), fixed, or constant velocity [m/s].

    ``angular_velocity`` [rad/s] prescribes the spin of a fixed or moving group as well (the reference engine
    only; LIGGGHTS' ``fix move linear`` has none); without it the spin stays as it was.  ``spin = False``
    integrates a free group's translation only: its spin stays as it was (rotation suppressed; LIGGGHTS
    ``fix nve`` instead of ``nve/sphere``).
    """

    kind: Literal["free", "fixed", "velocity"] = "free"
    velocity: Vec3 = (0.0, 0.0, 0.0)
    angular_velocity: Vec3 | None = None
    spin: bool = True

    @model_validator(mode="after")
    def _spin(self):
        if self.kind == "free" and self.angular_velocity is not None:
            raise ValueError("angular_velocity: allowed only with kind 'fixed' or 'velocity' (a free group spins "
                             "as its torques say)")
        if self.kind != "free" and not self.spin:
            raise ValueError("spin: false is allowed only with kind 'free' (a prescribed group is not integrated)")
        return self


class ContactModel(_Model):
    """Contact law: LIGGGHTS ``pair_style gran`` sub-models and options."""

    normal: Literal["hertz"] = "hertz"
    tangential: Literal["history", "no_history"] = "history"
    cohesion: Literal["none", "sjkr", "sjkr2", "doubled"] = "none"
    rolling: Literal["none", "cdt", "epsd2"] = "none"
    limit_force: bool = False
    tangential_reduce: bool = False


class Interactions(_Model):
    """Per type-pair coefficients as symmetric n_types x n_types matrices."""

    restitution: list[list[float]]
    friction: list[list[float]]
    cohesion_energy_density: list[list[float]] | None = None
    rolling_friction: list[list[float]] | None = None
    #: lambda = r_c / r: cohesion acts between spheres of lambda times the radii (demwf.physics.analytic.PairLaw;
    #: reference engine, sjkr2); none: 1 everywhere
    cohesion_radius_ratio: list[list[float]] | None = None
    #: s_t multiplying the Mindlin tangential stiffness, the Coulomb cap unchanged (reference engine); none: 1
    tangential_scale: list[list[float]] | None = None

    def extended(self, name: str) -> bool:
        """Whether the extension matrix ``name`` (cohesion_radius_ratio, tangential_scale) is set anywhere to a
        value other than the neutral 1."""
        mat = getattr(self, name)
        return mat is not None and any(v != 1 for row in mat for v in row)

    @model_validator(mode="after")
    def _ranges(self):
        checks = {
            "restitution": (self.restitution, lambda v: 0 < v <= 1, "(0, 1]"),
            "friction": (self.friction, lambda v: v >= 0, "[0, inf)"),
            "cohesion_energy_density": (self.cohesion_energy_density, lambda v: v >= 0, "[0, inf) J/m^3"),
            "rolling_friction": (self.rolling_friction, lambda v: v >= 0, "[0, inf)"),
            "cohesion_radius_ratio": (self.cohesion_radius_ratio, lambda v: 0 < v <= 1, "(0, 1]"),
            "tangential_scale": (self.tangential_scale, lambda v: v > 0, "(0, inf)"),
        }
        n = len(self.restitution)
        for name, (mat, ok, rng) in checks.items():
            if mat is None:
                continue
            if len(mat) != n or any(len(row) != n for row in mat):
                raise ValueError(f"{name}: must be a {n}x{n} matrix like restitution")
            for i, row in enumerate(mat):
                for j, v in enumerate(row):
                    if not (isinstance(v, (int, float)) and math.isfinite(v) and ok(v)):
                        raise ValueError(f"{name}[{i}][{j}] = {v}: allowed range {rng}")
                    if mat[j][i] != v:
                        raise ValueError(f"{name}: matrix must be symmetric ([{i}][{j}] != [{j}][{i}])")
        return self


#: LIGGGHTS 3.8.0 keeps step counts and output intervals in C ints
MAX_STEPS = 2**31 - 1
#: default facet angle of cylinder meshes on LIGGGHTS [deg] (see docs/reports/tools.md for the measurement)
DEFAULT_FACET_ANGLE = 1.0

Frames = int | Literal["end", "none"]


class Wall(_Model):
    """A tool or boundary: a plane (point, normal) or a finite cylinder (point on axis, axis, radius, length) [m].

    ``motion`` is its motion from the start; stages may change it
    (``Stage.wall_motions``).  The reference engine uses the exact shape.
    LIGGGHTS renders a wall that never moves as a primitive (infinite plane
    or cylinder, axis-aligned only) and a moving one (or one with
    ``as_mesh``) as a triangle mesh written by demwf: planes as the polygon
    where the plane cuts the box, cylinders as ``360 / facet_angle`` flat
    facets around the axis.
    """

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    kind: Literal["plane", "cylinder"]
    type: int = Field(..., ge=1, description="material type of the wall")
    point: Vec3
    direction: Vec3 = Field(..., description="plane normal or cylinder axis")
    radius: float | None = Field(None, gt=0, description="cylinder radius [m]")
    length: float | None = Field(None, gt=0, description="cylinder length [m]")
    motion: Motion = Motion(kind="fixed")
    facet_angle: float = Field(DEFAULT_FACET_ANGLE, gt=0, le=30, description="cylinder mesh facet angle [deg], (0, 30]")
    as_mesh: bool = Field(False, description="render as a mesh on LIGGGHTS even when it never moves")

    @model_validator(mode="after")
    def _cyl(self):
        if self.kind == "cylinder" and (self.radius is None or self.length is None):
            raise ValueError("a cylinder wall needs radius and length (m, > 0)")
        if not all(math.isfinite(c) for c in self.point + self.direction):
            raise ValueError("point and direction must be finite numbers")
        if sum(c * c for c in self.direction) == 0:
            raise ValueError("direction must be a non-zero vector")
        if self.motion.kind == "free":
            raise ValueError("motion.kind = 'free': walls are fixed or move at constant velocity")
        return self

    @property
    def unit_direction(self) -> Vec3:
        n = math.sqrt(sum(c * c for c in self.direction))
        return tuple(c / n for c in self.direction)


class Box(_Model):
    """Simulation box corners [m] and periodicity per axis."""

    lo: Vec3
    hi: Vec3
    periodic: tuple[bool, bool, bool] = (False, False, False)

    @model_validator(mode="after")
    def _order(self):
        if not all(math.isfinite(c) for c in self.lo + self.hi):
            raise ValueError("box corners must be finite numbers")
        if any(h <= l for l, h in zip(self.lo, self.hi)):
            raise ValueError("box.hi must exceed box.lo on every axis")
        return self


class TimeStep(_Model):
    """Absolute step [s], or a fraction of the Rayleigh step of the smallest, stiffest particle."""

    value: float | None = Field(None, gt=0, description="time step [s]")
    rayleigh_fraction: float | None = Field(None, gt=0, description="dt / T_R [-]")
    allow_above_rayleigh: bool = False

    @model_validator(mode="after")
    def _one(self):
        if (self.value is None) == (self.rayleigh_fraction is None):
            raise ValueError("give exactly one of value (s) and rayleigh_fraction")
        return self


def _check_frames(v, where):
    if isinstance(v, int) and not isinstance(v, bool) and not 1 <= v <= MAX_STEPS:
        raise ValueError(f"{where} = {v}: allowed: an interval in [1, {MAX_STEPS}] steps, 'end' or 'none'")
    return v


class Stage(_Model):
    """One phase of a run: a number of steps and the parameter changes at its start.

    ``output_every`` [steps] samples the probes and wall forces;
    ``particles_every`` the full particle state: every M steps, ``"end"`` (at
    the stage's last step only) or ``"none"``.  Both default to the scene's
    ``output``.
    """

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    steps: int = Field(..., ge=0, le=MAX_STEPS)
    output_every: int | None = Field(None, ge=1, le=MAX_STEPS, description="probe/wall output interval [steps]")
    particles_every: Frames | None = Field(None, description="particle frames: interval [steps], 'end' or 'none'")
    friction: float | None = Field(None, ge=0, description="new friction for every type pair")
    rolling_friction: float | None = Field(None, ge=0)
    cohesion_energy_density: float | list[list[float]] | None = Field(
        None, description="new gamma [J/m^3]: one value for every type pair, or an n_types x n_types matrix")
    gravity: Vec3 | None = None
    viscous_damping: float | None = Field(
        None, ge=0, description="drag coefficient [kg/s] on every particle from this stage on, F = -c v "
        "(LIGGGHTS fix viscous); 0 = off")
    motions: dict[str, Motion] = {}
    wall_motions: dict[str, Motion] = Field({}, description="new motion of walls (by name) from this stage on")
    forces: dict[str, Vec3] = Field({}, description="constant force [N] on every particle of a group (by name) "
                                    "from this stage on (LIGGGHTS fix addforce); (0, 0, 0) removes it")

    @model_validator(mode="after")
    def _frames(self):
        _check_frames(self.particles_every, "particles_every")
        return self


class Probe(_Model):
    """A recorded body: a particle (by id) whose position, velocity and force become time series."""

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    particle: int = Field(..., ge=1)


class Output(_Model):
    """What is recorded and how often (defaults for every stage)."""

    every: int = Field(1000, ge=1, le=MAX_STEPS, description="probe and wall-force interval [steps]")
    probes: list[Probe] = []
    bond_probes: list[int] | None = Field(
        None, description="rows of the bond table whose loads are sampled with the probes (default: every bond "
        "when there are at most 64)")
    particles_every: Frames = Field("end", description="particle frames: interval [steps], 'end' or 'none'")

    @model_validator(mode="after")
    def _frames(self):
        _check_frames(self.particles_every, "particles_every")
        return self


def _particles_before(value):
    """Accept a ParticleTable or inline records; a source (file, recipe, specimen) is read before validation."""
    if isinstance(value, ParticleTable):
        return value
    if isinstance(value, list):
        return ParticleTable.from_records(value)
    if isinstance(value, dict):
        raise InputError(f"particles: a source ({', '.join(sorted(value)) or 'empty table'}) is read when a scene "
                         "file is loaded (demwf.load_scene); here give a ParticleTable or a list of particles")
    raise InputError("particles: expected a list of particles, or a table with one of file, recipe, specimen")


ParticleField = Annotated[ParticleTable, BeforeValidator(_particles_before)]


class _Pairs:
    """Bond pairs given as ids (or a contact radius to find them); resolved once the particles are validated."""

    def __init__(self, pairs=None, contact_radius=None):
        self.pairs, self.contact_radius = pairs, contact_radius


def _bonds_before(value):
    """Accept a BondTable, a list of [i, j] id pairs or ``{contact_radius = R}`` (a bond between every pair of
    the scene's particles closer than 2 R [m], demwf.scene.bonds.create); a source (``{file = ...}``,
    ``{specimen = ...}``) is read before validation."""
    if value is None or isinstance(value, (BondTable, _Pairs)):
        return value
    if isinstance(value, list):
        return _Pairs(value)
    if isinstance(value, dict) and set(value) == {"contact_radius"}:
        r = value["contact_radius"]
        if not (isinstance(r, (int, float)) and math.isfinite(r) and r > 0):
            raise InputError(f"bonds.contact_radius = {r!r}: allowed range (0, inf) m")
        return _Pairs(contact_radius=float(r))
    if isinstance(value, dict) and set(value) in ({"file"}, {"specimen"}):
        raise InputError(f"bonds: a source ({next(iter(value))}) is read when a scene file is loaded "
                         "(demwf.load_scene); here give a BondTable, a list of [i, j] id pairs or a contact_radius")
    raise InputError("bonds: expected a list of [i, j] particle id pairs or a table with one of file, specimen, "
                     "contact_radius")


BondField = Annotated[BondTable | _Pairs | None, BeforeValidator(_bonds_before)]


class Scene(_Model):
    """A complete simulation description (see module docstring).

    ``particles`` is a :class:`~demwf.scene.particles.ParticleTable`; in files it is
    given inline (a list of tables), as ``{file = "bed.csv"}`` (CSV or HDF5),
    ``{recipe = "lattice", ...}`` (see :mod:`demwf.specimens`) or
    ``{specimen = "RUN_DIR"}`` (the final state of a finished run).
    ``bonds`` is a :class:`~demwf.scene.bonds.BondTable` (ids of bonded pairs, the
    length at bonding, the law's state) under ``bond_model``; in files a list
    of ``[i, j]`` id pairs, ``{file = "bonds.h5"}``, ``{specimen = "RUN_DIR"}``
    or ``{contact_radius = R}`` (bonds made at the start of the run).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True)

    name: str
    experiment: str
    materials: list[Material] = Field(..., min_length=1)
    particles: ParticleField
    motions: dict[str, Motion] = {}
    contact: ContactModel = ContactModel()
    interactions: Interactions
    bond_model: BondModel | None = None
    bonds: BondField = None
    gravity: Vec3 = (0.0, 0.0, 0.0)
    walls: list[Wall] = []
    box: Box
    timestep: TimeStep
    stages: list[Stage] = Field(..., min_length=1)
    output: Output = Output()
    meta: dict[str, float | str | int | bool | None] = Field(
        {}, description="experiment settings kept with the scene (e.g. the analytic start overlap)"
    )

    @model_validator(mode="after")
    def _consistent(self):
        ntypes = len(self.materials)
        P = self.particles
        if isinstance(self.bonds, _Pairs):
            from demwf.scene.bonds import create

            b = self.bonds
            object.__setattr__(self, "bonds", create(P, b.contact_radius, self.box) if b.contact_radius else
                               BondTable.from_pairs(b.pairs, P))
        if (self.bonds is not None and len(self.bonds)) and self.bond_model is None:
            raise ValueError("bonds: given without bond_model (the law and its parameters)")
        if self.bonds is not None and len(self.bonds):
            known = np.isin(np.concatenate([self.bonds.i, self.bonds.j]), P.id)
            if not known.all():
                k = int(np.nonzero(~known)[0][0]) % len(self.bonds)
                raise ValueError(f"bonds row {k}: i = {self.bonds.i[k]}, j = {self.bonds.j[k]}: allowed: ids of the "
                                 "particle table")
        if len(self.interactions.restitution) != ntypes:
            raise ValueError(f"interactions: matrices must be {ntypes}x{ntypes} (one row per material)")
        if self.interactions.extended("cohesion_radius_ratio") and self.contact.cohesion != "sjkr2":
            raise ValueError(f"interactions.cohesion_radius_ratio: needs contact.cohesion = 'sjkr2' (the area linear "
                             f"in the overlap), not {self.contact.cohesion!r}")
        bad = P.type > ntypes
        if bad.any():
            k = int(np.nonzero(bad)[0][0])
            raise ValueError(f"particles row {k} (id {P.id[k]}): type = {P.type[k]}: allowed range [1, {ntypes}] "
                             f"(one type per material)")
        lo, hi = np.array(self.box.lo), np.array(self.box.hi)
        for ax in range(3):
            if self.box.periodic[ax]:
                continue
            x = P.position[:, ax]
            bad = (x < lo[ax]) | (x > hi[ax])
            if bad.any():
                k = int(np.nonzero(bad)[0][0])
                raise ValueError(f"particles row {k} (id {P.id[k]}): position.{'xyz'[ax]} = {x[k]:g} m: allowed range "
                                 f"[{lo[ax]:g}, {hi[ax]:g}] (inside the non-periodic box side)")
        names = set()
        for w in self.walls:
            if w.type > ntypes:
                raise ValueError(f"walls[{w.name}].type = {w.type}: allowed range [1, {ntypes}]")
            if w.name in names:
                raise ValueError(f"walls: the name {w.name!r} is used twice")
            names.add(w.name)
        groups = set(P.group_names)
        for where, motions in [("motions", self.motions)] + [(f"stages[{s.name}].motions", s.motions) for s in self.stages]:
            for g in motions:
                if g not in groups:
                    raise ValueError(f"{where}: unknown particle group {g!r} (groups: {sorted(groups)})")
        for st in self.stages:
            for g, f in st.forces.items():
                if g not in groups:
                    raise ValueError(f"stages[{st.name}].forces: unknown particle group {g!r} (groups: {sorted(groups)})")
                if not all(math.isfinite(c) for c in f):
                    raise ValueError(f"stages[{st.name}].forces[{g}] = {f}: allowed: finite numbers (N)")
            for name, mo in st.wall_motions.items():
                if name not in names:
                    raise ValueError(f"stages[{st.name}].wall_motions: unknown wall {name!r} (walls: {sorted(names)})")
                if mo.kind == "free":
                    raise ValueError(f"stages[{st.name}].wall_motions[{name}]: walls are fixed or move at constant velocity")
        ids = set(P.id.tolist()) if len(self.output.probes) else set()
        for pr in self.output.probes:
            if pr.particle not in ids:
                raise ValueError(f"output.probes[{pr.name}].particle = {pr.particle}: no such particle id")
        nb = len(self.bonds) if self.bonds is not None else 0
        for k in self.output.bond_probes or ():
            if not 0 <= k < nb:
                raise ValueError(f"output.bond_probes: {k}: allowed range [0, {nb - 1}] (rows of the bond table)")
        if len({pr.name for pr in self.output.probes}) != len(self.output.probes):
            raise ValueError("output.probes: probe names must be unique")
        nt = len(self.materials)
        for st in self.stages:
            g = st.cohesion_energy_density
            if g is None:
                continue
            mat = [[g] * nt for _ in range(nt)] if isinstance(g, (int, float)) else g
            if len(mat) != nt or any(len(row) != nt for row in mat):
                raise ValueError(f"stages[{st.name}].cohesion_energy_density: one value or a {nt}x{nt} matrix")
            for i, row in enumerate(mat):
                for j, v in enumerate(row):
                    if not (math.isfinite(v) and v >= 0):
                        raise ValueError(f"stages[{st.name}].cohesion_energy_density[{i}][{j}] = {v}: allowed "
                                         "range [0, inf) J/m^3")
                    if mat[j][i] != v:
                        raise ValueError(f"stages[{st.name}].cohesion_energy_density: matrix must be symmetric")
        if self.contact.cohesion != "none" and self.interactions.cohesion_energy_density is None:
            raise ValueError("interactions.cohesion_energy_density is required when contact.cohesion is set")
        if self.contact.rolling != "none" and self.interactions.rolling_friction is None:
            raise ValueError("interactions.rolling_friction is required when contact.rolling is set")
        if sum(s.steps for s in self.stages) > MAX_STEPS:
            raise ValueError(f"stages: {sum(s.steps for s in self.stages)} steps in all; allowed range [0, {MAX_STEPS}]")
        dt, tr = self.dt, self.rayleigh_step
        if not (math.isfinite(dt) and dt > 0):  # a fraction of a Rayleigh step that over- or underflows
            raise ValueError(f"timestep: dt = {dt:.4g} s (T_R = {tr:.4g} s); allowed range (0, inf) s: the "
                             "materials' moduli or the fraction are too extreme")
        if dt > tr and not self.timestep.allow_above_rayleigh:
            raise ValueError(
                f"timestep: dt = {dt:.4g} s is {dt / tr:.3g} T_R, above the Rayleigh step; "
                f"allowed range (0, {tr:.4g}] s, i.e. rayleigh_fraction in (0, 1] "
                "(set allow_above_rayleigh to study instability)"
            )
        return self

    # -- derived numbers ----------------------------------------------------
    @property
    def n_particles(self) -> int:
        return len(self.particles)

    @property
    def rayleigh_step(self) -> float:
        """Smallest Rayleigh step [s] over all particles (the smallest radius of each type)."""
        P = self.particles
        steps = []
        for t in np.unique(P.type):
            m = self.materials[int(t) - 1]
            steps.append(analytic.rayleigh_timestep(float(P.radius[P.type == t].min()), m.density, m.G, m.poisson))
        return min(steps)

    @property
    def dt(self) -> float:
        """The time step [s] the engines use."""
        if self.timestep.value is not None:
            return self.timestep.value
        return self.timestep.rayleigh_fraction * self.rayleigh_step

    @property
    def bond_probe_rows(self) -> list[int]:
        """Rows of the bond table sampled with the probes (``output.bond_probes``, default every bond up to 64)."""
        nb = len(self.bonds) if self.bonds is not None else 0
        if self.output.bond_probes is not None:
            return list(self.output.bond_probes)
        return list(range(nb)) if nb <= 64 else []

    @property
    def total_steps(self) -> int:
        return sum(s.steps for s in self.stages)

    @property
    def masses(self) -> np.ndarray:
        """Particle masses [kg], in table order."""
        return self.particles.mass([m.density for m in self.materials])

    def motion_of(self, group: str, stage: int) -> Motion:
        """Motion of ``group`` during stage index ``stage`` (the last one set wins)."""
        m = self.motions.get(group, Motion())
        for s in self.stages[: stage + 1]:
            m = s.motions.get(group, m)
        return m

    def replace(self, **fields) -> "Scene":
        """A new Scene with some header fields (or ``particles``) replaced, validated again."""
        data = self.header()
        data.update(fields)
        data.setdefault("particles", self.particles)
        data.setdefault("bonds", self.bonds)
        return Scene.from_dict(data)

    # -- serialisation ------------------------------------------------------
    def header(self) -> dict:
        """Everything but the particle and bond tables, as JSON-ready data.

        Fields added to the schema later are left out while they hold their defaults (no bonds, no stage
        forces, no prescribed spin, default bond probes), so a scene that uses none of them keeps the hash
        (and the finished runs and specimens) it had before they existed.
        """
        data = self.model_dump(mode="json", exclude={"particles", "bonds"})
        if data.get("bond_model") is None:
            data.pop("bond_model", None)
        for key in ("cohesion_radius_ratio", "tangential_scale"):
            if data["interactions"].get(key) is None:
                data["interactions"].pop(key, None)
        if data["output"].get("bond_probes") is None:
            data["output"].pop("bond_probes", None)
        motions = list(data["motions"].values()) + [w["motion"] for w in data["walls"]]
        for st in data["stages"]:
            motions += list(st["motions"].values()) + list(st["wall_motions"].values())
        for mo in motions:
            if mo.get("angular_velocity") is None:
                mo.pop("angular_velocity", None)
            if mo.get("spin", True):
                mo.pop("spin", None)
        for st in data["stages"]:
            if not st.get("forces"):
                st.pop("forces", None)
        return data

    def to_json(self, indent: int | None = 2) -> str:
        """The header as JSON (the particle table is stored apart: :meth:`save`)."""
        return json.dumps(self.header(), indent=indent, sort_keys=True)

    def save(self, directory) -> Path:
        """Write ``scene.json`` (header) and ``particles.h5`` (particle table, and the bond table under /bonds)
        into ``directory``; return the JSON path."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        self.particles.save(directory / PARTICLES_FILE)
        if self.bonds is not None:
            import h5py

            with h5py.File(directory / PARTICLES_FILE, "a") as h5:
                self.bonds.write_h5(h5.create_group("bonds"))
        path = directory / SCENE_FILE
        path.write_text(self.to_json() + "\n")
        return path

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        """Validate ``data`` (particles and bonds as tables or inline; sources are read by
        :func:`demwf.specimens.sources.scene_from_dict` and :func:`~demwf.specimens.sources.load_scene`)."""
        if not isinstance(data, dict):
            raise InputError("scene: expected a table of fields (name, materials, particles, ...)")
        if "particles" not in data:
            raise InputError("particles: missing (inline list, or a table with file, recipe or specimen)")
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc)) from None

    @classmethod
    def from_json(cls, text: str, particles=None) -> "Scene":
        data = json.loads(text)
        if particles is not None:
            data["particles"] = particles
        return cls.from_dict(data)

    def digest(self, extra: dict | None = None) -> str:
        """Stable 16-hex-digit hash of the header, the particle table's content and ``extra``."""
        payload = {"scene": self.header(), "particles": self.particles.digest(), "extra": extra or {}}
        if self.bonds is not None:
            payload["bonds"] = self.bonds.digest()
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def format_validation_error(exc: ValidationError) -> str:
    """One line per problem: ``field.path: message (got value)``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "scene"
        msg = err["msg"].removeprefix("Value error, ")
        if err.get("type") == "value_error" and isinstance(err.get("ctx", {}).get("error"), InputError):
            msg = str(err["ctx"]["error"])
            lines.append(msg)
            continue
        got = err.get("input")
        got_s = "" if isinstance(got, (dict, list)) or got is None or hasattr(got, "shape") else f" (got {got!r})"
        if loc == "scene" or msg.startswith(("particles row", "particles:")):
            lines.append(msg)
        else:
            lines.append(f"{loc}: {msg}{got_s}")
    return "; ".join(lines)
