"""The Scene: one validated, serialisable description of a DEM simulation.

A Scene is plain data (pydantic models, JSON/TOML round trip) and the single
source of truth that every engine takes.  Physics numbers derived from it
(effective moduli, the time step) are computed by functions in this module or
in :mod:`demwf.analytic`, never by templates.

Units are SI throughout.  Material types are numbered from 1 in the order of
``materials``; wall material types are ordinary entries of that list.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import analytic
from .errors import InputError

Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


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
    """Prescribed motion of a particle group: free (integrated), fixed, or constant velocity [m/s]."""

    kind: Literal["free", "fixed", "velocity"] = "free"
    velocity: Vec3 = (0.0, 0.0, 0.0)


class Particle(_Model):
    """One sphere: id (>= 1), material type (>= 1), position [m], radius [m]."""

    id: int = Field(..., ge=1)
    type: int = Field(1, ge=1)
    position: Vec3
    radius: float = Field(..., gt=0, description="radius [m], > 0")
    velocity: Vec3 = (0.0, 0.0, 0.0)
    omega: Vec3 = (0.0, 0.0, 0.0)
    group: str = Field("free", pattern=r"^[A-Za-z][A-Za-z0-9_]*$")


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

    @model_validator(mode="after")
    def _ranges(self):
        checks = {
            "restitution": (self.restitution, lambda v: 0 < v <= 1, "(0, 1]"),
            "friction": (self.friction, lambda v: v >= 0, "[0, inf)"),
            "cohesion_energy_density": (self.cohesion_energy_density, lambda v: v >= 0, "[0, inf) J/m^3"),
            "rolling_friction": (self.rolling_friction, lambda v: v >= 0, "[0, inf)"),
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


class Wall(_Model):
    """A plane (point, normal) or finite cylinder (point on axis, axis, radius, length) [m]."""

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    kind: Literal["plane", "cylinder"]
    type: int = Field(..., ge=1, description="material type of the wall")
    point: Vec3
    direction: Vec3 = Field(..., description="plane normal or cylinder axis")
    radius: float | None = Field(None, gt=0)
    length: float | None = Field(None, gt=0)
    motion: Motion = Motion(kind="fixed")

    @model_validator(mode="after")
    def _cyl(self):
        if self.kind == "cylinder" and (self.radius is None or self.length is None):
            raise ValueError("a cylinder wall needs radius and length (m, > 0)")
        if sum(c * c for c in self.direction) == 0:
            raise ValueError("direction must be a non-zero vector")
        return self


class Box(_Model):
    """Simulation box corners [m] and periodicity per axis."""

    lo: Vec3
    hi: Vec3
    periodic: tuple[bool, bool, bool] = (False, False, False)

    @model_validator(mode="after")
    def _order(self):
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


class Stage(_Model):
    """One phase of a run: a number of steps and the parameter changes at its start."""

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    steps: int = Field(..., ge=0)
    output_every: int | None = Field(None, ge=1, description="output interval in steps (default: output.every)")
    friction: float | None = Field(None, ge=0, description="new friction for every type pair")
    rolling_friction: float | None = Field(None, ge=0)
    cohesion_energy_density: float | None = Field(None, ge=0, description="new gamma [J/m^3] for every pair")
    gravity: Vec3 | None = None
    motions: dict[str, Motion] = {}
    wall_motions: dict[str, Motion] = Field({}, description="new motion of walls (by name) from this stage on")


class Probe(_Model):
    """A recorded body: a particle (by id) whose position, velocity and force become time series."""

    name: str = Field(..., pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    particle: int = Field(..., ge=1)


class Output(_Model):
    """What is recorded and how often [steps]."""

    every: int = Field(1000, ge=1)
    probes: list[Probe] = []
    particles: bool = Field(True, description="keep the full particle state at each output")


class Scene(_Model):
    """A complete simulation description (see module docstring)."""

    name: str
    experiment: str
    materials: list[Material] = Field(..., min_length=1)
    particles: list[Particle] = Field(..., min_length=1)
    motions: dict[str, Motion] = {}
    contact: ContactModel = ContactModel()
    interactions: Interactions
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
        if len(self.interactions.restitution) != ntypes:
            raise ValueError(f"interactions: matrices must be {ntypes}x{ntypes} (one row per material)")
        ids = [p.id for p in self.particles]
        if len(set(ids)) != len(ids):
            raise ValueError("particles: ids must be unique")
        for p in self.particles:
            if p.type > ntypes:
                raise ValueError(f"particles[id={p.id}].type = {p.type}: allowed range [1, {ntypes}]")
        for w in self.walls:
            if w.type > ntypes:
                raise ValueError(f"walls[{w.name}].type = {w.type}: allowed range [1, {ntypes}]")
        groups = {p.group for p in self.particles}
        for where, motions in [("motions", self.motions)] + [(f"stages[{s.name}].motions", s.motions) for s in self.stages]:
            for g in motions:
                if g not in groups:
                    raise ValueError(f"{where}: unknown particle group {g!r} (groups: {sorted(groups)})")
        wall_names = {w.name for w in self.walls}
        for st in self.stages:
            for name, mo in st.wall_motions.items():
                if name not in wall_names:
                    raise ValueError(f"stages[{st.name}].wall_motions: unknown wall {name!r} (walls: {sorted(wall_names)})")
                if mo.kind == "free":
                    raise ValueError(f"stages[{st.name}].wall_motions[{name}]: walls are fixed or move at constant velocity")
        for pr in self.output.probes:
            if pr.particle not in ids:
                raise ValueError(f"output.probes[{pr.name}].particle = {pr.particle}: no such particle id")
        if self.contact.cohesion != "none" and self.interactions.cohesion_energy_density is None:
            raise ValueError("interactions.cohesion_energy_density is required when contact.cohesion is set")
        if self.contact.rolling != "none" and self.interactions.rolling_friction is None:
            raise ValueError("interactions.rolling_friction is required when contact.rolling is set")
        dt, tr = self.dt, self.rayleigh_step
        if dt > tr and not self.timestep.allow_above_rayleigh:
            raise ValueError(
                f"timestep: dt = {dt:.4g} s is {dt / tr:.3g} T_R, above the Rayleigh step; "
                f"allowed range (0, {tr:.4g}] s, i.e. rayleigh_fraction in (0, 1] "
                "(set allow_above_rayleigh to study instability)"
            )
        return self

    # -- derived numbers ----------------------------------------------------
    @property
    def rayleigh_step(self) -> float:
        """Smallest Rayleigh step [s] over all particles."""
        return min(
            analytic.rayleigh_timestep(p.radius, m.density, m.G, m.poisson)
            for p in self.particles
            for m in [self.materials[p.type - 1]]
        )

    @property
    def dt(self) -> float:
        """The time step [s] the engines use."""
        if self.timestep.value is not None:
            return self.timestep.value
        return self.timestep.rayleigh_fraction * self.rayleigh_step

    @property
    def total_steps(self) -> int:
        return sum(s.steps for s in self.stages)

    def motion_of(self, group: str, stage: int) -> Motion:
        """Motion of ``group`` during stage index ``stage`` (the last one set wins)."""
        m = self.motions.get(group, Motion())
        for s in self.stages[: stage + 1]:
            m = s.motions.get(group, m)
        return m

    # -- serialisation ------------------------------------------------------
    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.model_dump(mode="json"), indent=indent, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> "Scene":
        try:
            return cls.model_validate(data)
        except ValidationError as exc:
            raise InputError(format_validation_error(exc)) from None

    @classmethod
    def from_json(cls, text: str) -> "Scene":
        return cls.from_dict(json.loads(text))

    @classmethod
    def load(cls, path: str | Path) -> "Scene":
        """Read a scene from a ``.json`` or ``.toml`` file."""
        path = Path(path)
        if path.suffix == ".toml":
            return cls.from_dict(tomllib.loads(path.read_text()))
        return cls.from_json(path.read_text())

    def digest(self, extra: dict | None = None) -> str:
        """Stable 16-hex-digit hash of the scene (and of ``extra``, e.g. engine settings)."""
        payload = {"scene": self.model_dump(mode="json"), "extra": extra or {}}
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def format_validation_error(exc: ValidationError) -> str:
    """One line per problem: ``field.path: message (got value)``."""
    lines = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "scene"
        msg = err["msg"].removeprefix("Value error, ")
        got = err.get("input")
        got_s = "" if isinstance(got, (dict, list)) or got is None else f" (got {got!r})"
        lines.append(f"{loc}: {msg}{got_s}")
    return "; ".join(lines)
