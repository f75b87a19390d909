"""The LIGGGHTS deck, data file and layout of a Scene (all numbers computed here; templates only lay them out).

``deck.in`` is rendered from ``templates/*.j2`` (Jinja, StrictUndefined) with
the context of :func:`deck_context`; ``data.txt`` (:func:`write_data`) holds
the particles for ``read_data``.  LIGGGHTS ids are the scene's particles
re-numbered by (group, id) (:class:`Layout`), so every motion group is one
id range and the deck grows with the number of stages, walls and probes,
never with N.  Per-stage commands come from the stage plan
(:mod:`demwf.scene.plan`): only what changes at a stage's start is redefined.
"""

from __future__ import annotations

import math
from importlib.resources import files
from pathlib import Path

import jinja2
import numpy as np

from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.scene.plan import moving_walls, stage_plan
from demwf.version import __version__

#: the package holding the deck templates (the repository's templates/, installed as package data)
TEMPLATES = "demwf_templates"
DATA_FILE = "data.txt"
MESH_DIR = "meshes"
FRAME_DIR = "frames"
FINAL_FILE = "final.bin"
#: smallest restitution LIGGGHTS 3.8.0 accepts is strictly above this
RESTITUTION_FLOOR = 0.05
DUMP_COLUMNS = "id x y z vx vy vz fx fy fz omegax omegay omegaz"
PROBE_QUANTITIES = (("position", ("x", "y", "z")), ("velocity", ("vx", "vy", "vz")),
                    ("force", ("fx", "fy", "fz")), ("omega", None))
#: neighbour-list entries per particle when meshes are present (neigh_modify one)
MESH_NEIGH_ONE = 10000


def refused_restitution(values, substitute: float | None) -> list[float]:
    """The values of ``values`` out of LIGGGHTS' range (sorted), or an InputError when there are some and no
    substitute was asked for."""
    bad = sorted({v for v in values if not (RESTITUTION_FLOOR < v <= 1.0)})
    if bad and substitute is None:
        raise InputError(
            f"restitution = {', '.join(f'{v:g}' for v in bad)}: LIGGGHTS 3.8.0 requires {RESTITUTION_FLOOR} < e <= 1; "
            "pass --substitute-restitution E (0.05 < E <= 1) to run with E instead (recorded in the result), "
            "or use an engine without this limit"
        )
    return bad


def restitution_plan(scene, substitute: float | None) -> tuple[list[list[float]], dict]:
    """Restitution matrix LIGGGHTS will get, and the substitutions made.

    Raises :class:`InputError` when a value is out of LIGGGHTS' range and no
    substitute was asked for.
    """
    if substitute is not None and not (RESTITUTION_FLOOR < substitute <= 1.0):
        raise InputError(
            f"substitute_restitution = {substitute}: allowed range ({RESTITUTION_FLOOR}, 1] (LIGGGHTS 3.8.0 rule)"
        )
    mat = [list(row) for row in scene.interactions.restitution]
    bad = refused_restitution([v for row in mat for v in row], substitute)
    if not bad:
        return mat, {}
    mat = [[substitute if v in bad else v for v in row] for row in mat]
    return mat, {"restitution": {"requested": bad, "used": substitute}}


def axis_of(w) -> int | None:
    """Index of the axis ``w.direction`` lies along, or None."""
    d = [abs(c) for c in w.unit_direction]
    k = max(range(3), key=lambda i: d[i])
    return k if d[k] == 1.0 else None


def mesh_walls(scene) -> list:
    """The walls LIGGGHTS gets as meshes: every wall that moves, or has ``as_mesh``."""
    moving = moving_walls(scene)
    return [w for w in scene.walls if w.name in moving or w.as_mesh]


# ------------------------------------------------------------------- deck
def _num(x) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(_num(c) for c in v)


def _pair_model(c) -> str:
    parts = [f"model {c.normal}", f"tangential {c.tangential}"]
    if c.cohesion != "none":
        parts.append(f"cohesion {c.cohesion}")
    if c.rolling != "none":
        parts.append(f"rolling_friction {c.rolling}")
    if c.limit_force:
        parts.append("limitForce on")
    if c.tangential_reduce:
        parts.append("tangential_reduce on")
    return " ".join(parts)


def _flat(mat) -> list[str]:
    return [_num(v) for row in np.asarray(mat) for v in row]


def _primitive(w) -> dict:
    """A fixed axis-aligned primitive: plane ``{x,y,z}plane c`` or cylinder ``{x,y,z}cylinder R c1 c2``.

    LIGGGHTS primitives are infinite: a cylinder's ``length`` only matters in
    the reference engine (keep contacts away from its ends when comparing).
    """
    k = axis_of(w)
    a = "xyz"[k]
    if w.kind == "plane":
        return {"name": w.name, "type": w.type, "style": f"{a}plane", "coord": _num(w.point[k])}
    # LIGGGHTS' centre coordinates: x-axis (y, z); y-axis (z, x); z-axis (x, y)
    c1, c2 = {0: (1, 2), 1: (2, 0), 2: (0, 1)}[k]
    return {"name": w.name, "type": w.type, "style": f"{a}cylinder",
            "coord": f"{_num(w.radius)} {_num(w.point[c1])} {_num(w.point[c2])}"}


class Layout:
    """How the scene maps onto LIGGGHTS: ids re-numbered by group, group id ranges, probe ids."""

    def __init__(self, scene):
        P = scene.particles
        order = np.lexsort((P.id, P.group))
        #: scene row of LIGGGHTS id L is scene_row[L - 1] (the scene table in LIGGGHTS id order)
        self.scene_row = order
        lid = np.empty(len(P), np.int64)
        lid[order] = np.arange(1, len(P) + 1)
        self.lid = lid  # LIGGGHTS id of each scene row
        self.groups = []
        codes = P.group[order]
        for k, name in enumerate(P.group_names):
            idx = np.nonzero(codes == k)[0]
            if len(idx):
                self.groups.append((name, f"{idx[0] + 1}:{idx[-1] + 1}"))
        row_of_id = {int(i): r for r, i in enumerate(P.id)}
        self.probes = [(pr.name, int(lid[row_of_id[pr.particle]])) for pr in scene.output.probes]
        B = scene.bonds
        #: LIGGGHTS ids of every bond's two particles (bond table order)
        self.bond_lids = (np.column_stack([lid[[row_of_id[int(v)] for v in B.i]], lid[[row_of_id[int(v)] for v in B.j]]])
                          if B is not None and len(B) else np.zeros((0, 2), np.int64))
        #: the intact bonds (a bond broken in an earlier run is not written) and their types: one per distinct
        #: length at bonding (harmonic r0 is a per-type coefficient)
        self.bond_intact = B.broken == 0 if len(self.bond_lids) else np.zeros(0, bool)
        if self.bond_intact.any():
            self.bond_lengths, self.bond_type = np.unique(B.length[self.bond_intact], return_inverse=True)
            self.bond_type = self.bond_type + 1
        else:
            self.bond_lengths, self.bond_type = np.zeros(0), np.zeros(0, np.int64)
        self.bond_probes = [(row, *map(int, self.bond_lids[row])) for row in scene.bond_probe_rows]

    def to_scene_order(self, lids, values) -> np.ndarray:
        """Rows of ``values`` (one per LIGGGHTS id in ``lids``) in scene (id) order."""
        out = np.empty_like(values)
        out[self.scene_row[np.asarray(lids, np.int64) - 1]] = values
        return out


def deck_context(scene, options: RunOptions, layout: Layout | None = None) -> tuple[dict, dict]:
    """Everything the templates need, as strings; and the substitutions made."""
    rest, subs = restitution_plan(scene, options.substitute_restitution)
    layout = layout or Layout(scene)
    mats = scene.materials
    ntypes = len(mats)
    it = scene.interactions
    plan = stage_plan(scene)
    meshed = {w.name for w in mesh_walls(scene)}
    mesh_list = [{"name": w.name, "file": f"{MESH_DIR}/{w.name}.stl", "type": w.type, "ref": _vec(w.point)}
                 for w in scene.walls if w.name in meshed]
    probe_vars, columns = [], ["step", "atoms"]
    for name, lid in layout.probes:
        for q, comps in PROBE_QUANTITIES:
            for c in range(3):
                v = f"p_{name}_{q}{c}"
                expr = f"{comps[c]}[{lid}]" if comps else f"c_omega[{lid}][{c + 1}]"
                probe_vars.append(f"variable {v} equal {expr}")
                columns.append(f"v_{v}")
    for m in mesh_list:
        columns += [f"f_{m['name']}[{k}]" for k in (1, 2, 3, 7, 8, 9)]
    # sampled bonds: both particles' positions (the harmonic law gives the load: liggghts.py)
    for row, li, lj in layout.bond_probes:
        for end, l_ in (("i", li), ("j", lj)):
            for c in "xyz":
                v = f"b{row}_{end}{c}"
                probe_vars.append(f"variable {v} equal {c}[{l_}]")
                columns.append(f"v_{v}")
    stages = []
    has_gravity = any(scene.gravity)
    has_viscous = False
    for sp in plan:
        cmds = []
        if "friction" in sp.changed:
            cmds.append(f"fix mat_mu all property/global coefficientFriction peratomtypepair {ntypes} "
                        + " ".join(_flat(sp.friction)))
        if "rolling_friction" in sp.changed:
            cmds.append(f"fix mat_mur all property/global coefficientRollingFriction peratomtypepair {ntypes} "
                        + " ".join(_flat(sp.rolling_friction)))
        if "cohesion_energy_density" in sp.changed:
            cmds.append(f"fix mat_coh all property/global cohesionEnergyDensity peratomtypepair {ntypes} "
                        + " ".join(_flat(sp.cohesion_energy_density)))
        if "gravity" in sp.changed:
            if has_gravity:
                cmds.append("unfix gravity")
            cmds.extend(_gravity_commands(sp.gravity))
            has_gravity = any(sp.gravity)
        if "viscous_damping" in sp.changed:
            if has_viscous:
                cmds.append("unfix viscous")
            if sp.viscous_damping > 0:
                cmds.append(f"fix viscous all viscous {_num(sp.viscous_damping)}")
            has_viscous = sp.viscous_damping > 0
        for g, _range in layout.groups:
            if f"force:{g}" in sp.changed:
                if sp.index > 0 and any(plan[sp.index - 1].forces[g]):
                    cmds.append(f"unfix addforce_{g}")
                if any(sp.forces[g]):
                    cmds.append(f"fix addforce_{g} {g} addforce {_vec(sp.forces[g])}")
            if f"motion:{g}" in sp.changed:
                if sp.index > 0:
                    cmds.append(f"unfix mv_{g}")
                cmds.append(_motion_command(g, sp.motions[g]))
        for m in mesh_list:
            if f"wall:{m['name']}" in sp.changed:
                if sp.index > 0 and any(plan[sp.index - 1].wall_velocity[m["name"]]):
                    cmds.append(f"unfix mv_{m['name']}")
                v = sp.wall_velocity[m["name"]]
                if any(v):
                    cmds.append(f"fix mv_{m['name']} all move/mesh mesh {m['name']} linear {_vec(v)}")
        frames = sp.particles_every
        stages.append({"name": sp.name, "index": sp.index, "steps": sp.steps, "commands": cmds,
                       "thermo_every": sp.output_every, "frames_every": frames if isinstance(frames, int) else None,
                       "frames_end": frames == "end"})
    ctx = {
        "scene_name": scene.name,
        "experiment": scene.experiment,
        "version": __version__,
        "substitution_notes": [
            f"{k} {v['requested']} -> {v['used']} (LIGGGHTS 3.8.0 accepts only 0.05 < e <= 1)" for k, v in subs.items()
        ],
        "boundary": " ".join("p" if per else "f" for per in scene.box.periodic),
        # bonds: LIGGGHTS' E = K (L - r0)^2 is demwf's F = k (L - L0) with K = k / 2, one type per r0
        "atom_style": "hybrid granular molecular" if layout.bond_intact.any() else "granular",
        "bond_coeffs": [f"{t + 1} {_num(0.5 * scene.bond_model.harmonic_stiffness)} {_num(L0)}"
                        for t, L0 in enumerate(layout.bond_lengths)],
        "data_file": DATA_FILE,
        "skin": _num(0.1 * float(scene.particles.radius.max())),
        "hard_particles": max(m.E for m in mats) > 1e9,
        "material_names": [m.name for m in mats],
        "ntypes": ntypes,
        "youngs": [_num(m.E) for m in mats],
        "poisson": [_num(m.poisson) for m in mats],
        "restitution": _flat(rest),
        "friction": _flat(it.friction),
        "cohesion": scene.contact.cohesion != "none",
        "cohesion_energy_density": _flat(it.cohesion_energy_density) if it.cohesion_energy_density else [],
        "rolling": scene.contact.rolling != "none",
        "rolling_friction": _flat(it.rolling_friction) if it.rolling_friction else [],
        "pair_model": _pair_model(scene.contact),
        "dt": _num(scene.dt),
        "groups": layout.groups,
        "walls": [_primitive(w) for w in scene.walls if w.name not in meshed],
        "meshes": mesh_list,
        # a sphere near a finely faceted cylinder has thousands of mesh neighbours (LIGGGHTS' default one = 2000
        # overflows: 'mesh neighbor list overflow'); page must be at least 10 x one
        "mesh_neigh_one": MESH_NEIGH_ONE,
        "mesh_neigh_page": 20 * MESH_NEIGH_ONE,
        "gravity_commands": _gravity_commands(scene.gravity),
        "probe_vars": probe_vars,
        "thermo_columns": columns,
        "stages": stages,
        "frame_dir": FRAME_DIR,
        "final_file": FINAL_FILE,
        "dump_columns": DUMP_COLUMNS,
    }
    return ctx, subs


def _motion_command(group: str, motion) -> str:
    if motion.kind == "free":
        return f"fix mv_{group} {group} {'nve/sphere' if motion.spin else 'nve'}"
    v = (0.0, 0.0, 0.0) if motion.kind == "fixed" else motion.velocity
    return f"fix mv_{group} {group} move linear {_vec(v)}"


def _gravity_commands(g) -> list[str]:
    mag = math.sqrt(sum(c * c for c in g))
    if mag == 0:
        return []
    return [f"fix gravity all gravity {_num(mag)} vector {' '.join(_num(c / mag) for c in g)}"]


_ENV = None


def _template_source(name: str) -> str | None:
    path = files(TEMPLATES) / name
    return path.read_text() if path.is_file() else None  # None: jinja2's TemplateNotFound


def render(template: str, ctx: dict) -> str:
    """Render the deck template ``template`` (package data, :data:`TEMPLATES`) with StrictUndefined (a missing
    number is an error)."""
    global _ENV
    if _ENV is None:
        _ENV = jinja2.Environment(
            loader=jinja2.FunctionLoader(_template_source),
            undefined=jinja2.StrictUndefined,
            trim_blocks=True,
            lstrip_blocks=True,
            keep_trailing_newline=True,
        )
    return _ENV.get_template(template).render(**ctx)


def write_data(scene, layout: Layout, path: Path) -> Path:
    """The ``read_data`` file: header, Atoms (id type diameter density x y z; with bonds, atom style hybrid
    granular molecular: id type x y z diameter density molecule), Velocities (id v omega), Bonds (id type i j)."""
    P = scene.particles
    r = layout.scene_row
    dens = np.array([m.density for m in scene.materials])[P.type[r] - 1]
    lids = np.arange(1, len(P) + 1)
    lo, hi = scene.box.lo, scene.box.hi
    nb = int(layout.bond_intact.sum())
    bonds_head = f"{nb} bonds\n{len(layout.bond_lengths)} bond types\n" if nb else ""
    head = (f"LIGGGHTS data file written by demwf {__version__} for scene '{scene.name}'\n\n"
            f"{len(P)} atoms\n{len(scene.materials)} atom types\n{bonds_head}\n"
            f"{_num(lo[0])} {_num(hi[0])} xlo xhi\n{_num(lo[1])} {_num(hi[1])} ylo yhi\n"
            f"{_num(lo[2])} {_num(hi[2])} zlo zhi\n\nAtoms\n\n")
    if nb:
        atoms = np.column_stack([lids, P.type[r], P.position[r], 2.0 * P.radius[r], dens, np.ones(len(P))])
        fmt = ["%d", "%d"] + ["%.17g"] * 5 + ["%d"]
    else:
        atoms = np.column_stack([lids, P.type[r], 2.0 * P.radius[r], dens, P.position[r]])
        fmt = ["%d", "%d"] + ["%.17g"] * 5
    vel = np.column_stack([lids, P.velocity[r], P.omega[r]])
    with open(path, "w") as fh:
        fh.write(head)
        np.savetxt(fh, atoms, fmt=fmt)
        fh.write("\nVelocities\n\n")
        np.savetxt(fh, vel, fmt=["%d"] + ["%.17g"] * 6)
        if nb:
            fh.write("\nBonds\n\n")
            np.savetxt(fh, np.column_stack([np.arange(1, nb + 1), layout.bond_type,
                                            layout.bond_lids[layout.bond_intact]]), fmt="%d")
    return Path(path)
