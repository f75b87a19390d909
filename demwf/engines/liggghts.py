"""LIGGGHTS-PUBLIC 3.8.0 engine: render a deck, run the binary, parse outputs.

The binary is ``$DEMWF_LIGGGHTS`` if set, else ``liggghts`` on ``PATH``
(Debian package ``liggghts``).  With ``np > 1`` it runs under
``mpirun --allow-run-as-root -np N``.  Failure is detected from a non-zero
exit, ``ERROR`` lines, lost atoms, a time-out, or non-finite numbers in the
dump; the deck and the log stay in the run directory either way.

LIGGGHTS 3.8.0 rejects a coefficient of restitution e <= 0.05 (and e > 1).
Scenes with such values fail here with an error that says so, unless the
caller passes ``substitute_restitution=E`` (0.05 < E <= 1): then every
offending value is replaced by E, and the replacement is written into the
deck, the result file and the summary.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import threading
import time
from pathlib import Path

import jinja2
import numpy as np

from .. import __version__
from ..errors import EngineError, InputError
from ..result import Frames

NAME = "liggghts"
TEMPLATES = Path(__file__).resolve().parents[2] / "templates"
DUMP_FILE = "dump.state"
LOG_FILE = "log.liggghts"
SCREEN_FILE = "screen.txt"
DECK_FILE = "deck.in"
#: smallest restitution LIGGGHTS 3.8.0 accepts is strictly above this
RESTITUTION_FLOOR = 0.05
_COLS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "fx", "fy", "fz", "omegax", "omegay", "omegaz", "radius", "mass")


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


# ------------------------------------------------------------------ the deck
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
    bad = sorted({v for row in mat for v in row if not (RESTITUTION_FLOOR < v <= 1.0)})
    if not bad:
        return mat, {}
    if substitute is None:
        raise InputError(
            f"restitution = {', '.join(f'{v:g}' for v in bad)}: LIGGGHTS 3.8.0 requires {RESTITUTION_FLOOR} < e <= 1; "
            "pass --substitute-restitution E (0.05 < E <= 1) to run with E instead (recorded in the result), "
            "or use an engine without this limit"
        )
    mat = [[substitute if v in bad else v for v in row] for row in mat]
    return mat, {"restitution": {"requested": bad, "used": substitute}}


def _num(x) -> str:
    return repr(float(x))


def _pair_model(c) -> str:
    parts = [f"model {c.normal}", f"tangential {c.tangential}"]
    if c.cohesion != "none":
        if c.cohesion not in ("sjkr", "sjkr2"):
            raise InputError(
                f"contact.cohesion = {c.cohesion!r}: LIGGGHTS 3.8.0 offers sjkr and sjkr2 only "
                "(the doubled-overlap area exists in the reference engine)"
            )
        parts.append(f"cohesion {c.cohesion}")
    if c.rolling != "none":
        parts.append(f"rolling_friction {c.rolling}")
    if c.limit_force:
        parts.append("limitForce on")
    if c.tangential_reduce:
        parts.append("tangential_reduce on")
    return " ".join(parts)


def _flat(mat) -> list[str]:
    return [_num(v) for row in mat for v in row]


def _motion_command(group: str, motion) -> list[str]:
    if motion.kind == "free":
        return [f"fix mv_{group} {group} nve/sphere"]
    v = (0.0, 0.0, 0.0) if motion.kind == "fixed" else motion.velocity
    return [f"fix mv_{group} {group} move linear {' '.join(_num(c) for c in v)}"]


def _wall(w) -> dict:
    """A fixed, axis-aligned primitive wall: plane ``{x,y,z}plane c`` or cylinder ``{x,y,z}cylinder R c1 c2``.

    LIGGGHTS primitives are infinite: a cylinder's ``length`` only matters in
    the reference engine (keep contacts away from its ends when comparing).
    """
    norm = math.sqrt(sum(d * d for d in w.direction))
    axis = [abs(d) / norm for d in w.direction]
    k = max(range(3), key=lambda i: axis[i])
    if axis[k] != 1.0 or w.motion.kind != "fixed":
        raise InputError(
            f"walls[{w.name}]: the LIGGGHTS engine supports fixed axis-aligned planes and cylinders only so far "
            "(moving walls need meshes, planned)"
        )
    a = "xyz"[k]
    if w.kind == "plane":
        return {"name": w.name, "type": w.type, "style": f"{a}plane", "coord": _num(w.point[k])}
    # LIGGGHTS' centre coordinates: x-axis (y, z); y-axis (z, x); z-axis (x, y)
    c1, c2 = {0: (1, 2), 1: (2, 0), 2: (0, 1)}[k]
    return {"name": w.name, "type": w.type, "style": f"{a}cylinder",
            "coord": f"{_num(w.radius)} {_num(w.point[c1])} {_num(w.point[c2])}"}


def deck_context(scene, substitute_restitution: float | None = None) -> tuple[dict, dict]:
    """Everything the templates need, as strings; and the substitutions made."""
    rest, subs = restitution_plan(scene, substitute_restitution)
    mats = scene.materials
    ntypes = len(mats)
    radii = [p.radius for p in scene.particles]
    it = scene.interactions
    groups: dict[str, list[int]] = {}
    for p in scene.particles:
        groups.setdefault(p.group, []).append(p.id)
    particles = []
    for p in scene.particles:
        particles.append(
            {
                "id": p.id,
                "type": p.type,
                "position": [_num(c) for c in p.position],
                "diameter": _num(2 * p.radius),
                "density": _num(mats[p.type - 1].density),
                "velocity": [_num(c) for c in p.velocity] if any(p.velocity) else None,
                "omega": [_num(c) for c in p.omega] if any(p.omega) else None,
            }
        )
    stages = []
    current: dict = {}
    has_gravity = any(scene.gravity)
    for k, st in enumerate(scene.stages):
        if st.wall_motions:
            raise InputError(f"stages[{st.name}].wall_motions: moving walls need meshes on the LIGGGHTS engine "
                             "(planned); the reference engine runs them")
        cmds = []
        if st.friction is not None:
            cmds.append(f"fix mat_mu all property/global coefficientFriction peratomtypepair {ntypes} "
                        + " ".join([_num(st.friction)] * ntypes**2))
        if st.rolling_friction is not None:
            cmds.append(f"fix mat_mur all property/global coefficientRollingFriction peratomtypepair {ntypes} "
                        + " ".join([_num(st.rolling_friction)] * ntypes**2))
        if st.cohesion_energy_density is not None:
            cmds.append(f"fix mat_coh all property/global cohesionEnergyDensity peratomtypepair {ntypes} "
                        + " ".join([_num(st.cohesion_energy_density)] * ntypes**2))
        if st.gravity is not None:
            if has_gravity:
                cmds.append("unfix gravity")
            cmds.extend(_gravity_commands(st.gravity))
            has_gravity = any(st.gravity)
        for g in groups:
            m = scene.motion_of(g, k)
            if g not in current or m != current[g]:
                if k > 0:
                    cmds.append(f"unfix mv_{g}")
                cmds.extend(_motion_command(g, m))
            current[g] = m
        stages.append({"name": st.name, "steps": st.steps, "commands": cmds,
                       "output_every": st.output_every or scene.output.every})
    ctx = {
        "scene_name": scene.name,
        "experiment": scene.experiment,
        "version": __version__,
        "substitution_notes": [
            f"{k} {v['requested']} -> {v['used']} (LIGGGHTS 3.8.0 accepts only 0.05 < e <= 1)" for k, v in subs.items()
        ],
        "boundary": " ".join("p" if per else "f" for per in scene.box.periodic),
        "box": [_num(v) for pair in zip(scene.box.lo, scene.box.hi) for v in pair],
        "ntypes": ntypes,
        "skin": _num(0.1 * max(radii)),
        "hard_particles": max(m.E for m in mats) > 1e9,
        "material_names": [m.name for m in mats],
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
        "particles": particles,
        "groups": groups,
        "walls": [_wall(w) for w in scene.walls],
        "gravity_commands": _gravity_commands(scene.gravity),
        "stages": stages,
        "dump_file": DUMP_FILE,
        "dump_format": "%d %d" + " %.17g" * (len(_COLS) - 2),
        "thermo_every": max(1, scene.total_steps // 200),
    }
    return ctx, subs


def _gravity_commands(g) -> list[str]:
    mag = math.sqrt(sum(c * c for c in g))
    if mag == 0:
        return []
    return [f"fix gravity all gravity {_num(mag)} vector {' '.join(_num(c / mag) for c in g)}"]


_ENV = None


def render(template: str, ctx: dict) -> str:
    """Render ``templates/<template>`` with StrictUndefined (a missing number is an error)."""
    global _ENV
    if _ENV is None:
        _ENV = jinja2.Environment(
            loader=jinja2.FileSystemLoader(str(TEMPLATES)),
            undefined=jinja2.StrictUndefined,
            trim_blocks=True,
            lstrip_blocks=True,
            keep_trailing_newline=True,
        )
    return _ENV.get_template(template).render(**ctx)


def write_deck(scene, template: str, run_dir: Path, substitute_restitution=None) -> tuple[Path, dict]:
    """Render the deck for ``scene`` into ``run_dir/deck.in``; return its path and the substitutions."""
    ctx, subs = deck_context(scene, substitute_restitution)
    path = Path(run_dir) / DECK_FILE
    path.write_text(render(template, ctx))
    return path, subs


# ------------------------------------------------------------------- running
def run(scene, template: str, run_dir, np_ranks: int = 1, timeout: float | None = None,
        substitute_restitution: float | None = None, progress: bool = True) -> tuple[Frames, dict]:
    """Run ``scene`` in ``run_dir``; return the frames and metadata for the result file.

    Raises
    ------
    EngineError
        If the binary is missing or the run fails; the message says why and
        names the log file, which is kept.
    """
    from tqdm import tqdm

    run_dir = Path(run_dir)
    binary = find_binary()
    deck, subs = write_deck(scene, template, run_dir, substitute_restitution)
    cmd = [binary, "-in", DECK_FILE, "-log", LOG_FILE]
    if np_ranks > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            raise EngineError("np > 1 needs mpirun on PATH (apt-get install openmpi-bin)")
        cmd = [mpirun, "--allow-run-as-root", "--oversubscribe", "-np", str(np_ranks)] + cmd
    total = scene.total_steps
    t0 = time.perf_counter()
    with open(run_dir / SCREEN_FILE, "w") as screen, tqdm(
        total=total, unit="step", desc=f"liggghts {scene.experiment}", disable=not progress or None, leave=False
    ) as bar:
        proc = subprocess.Popen(cmd, cwd=run_dir, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, encoding="utf-8", errors="replace")
        reader = threading.Thread(target=_follow, args=(proc.stdout, screen, bar, total), daemon=True)
        reader.start()
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise EngineError(f"LIGGGHTS exceeded the time limit of {timeout:g} s; deck and log kept in {run_dir}")
        finally:
            if proc.poll() is None:
                proc.kill()
            reader.join()
            proc.stdout.close()
    wall = time.perf_counter() - t0
    # LIGGGHTS may abort before its screen output is flushed: read the log file too
    log_text = "\n".join((run_dir / f).read_text(errors="replace") for f in (SCREEN_FILE, LOG_FILE)
                         if (run_dir / f).exists())
    version = next((ln.strip() for ln in log_text.splitlines() if ln.startswith("LIGGGHTS (Version")), "")
    errors = [ln.strip() for ln in log_text.splitlines() if "ERROR" in ln]
    if errors:
        raise EngineError(f"LIGGGHTS failed: {errors[0]} (deck and log kept in {run_dir})")
    if "Lost atoms" in log_text:
        raise EngineError(f"LIGGGHTS lost atoms (particles left the box); deck and log kept in {run_dir}")
    if rc != 0:
        tail = log_text.strip().splitlines()[-1:] or [""]
        raise EngineError(f"LIGGGHTS exited with code {rc}: {tail[0]} (deck and log kept in {run_dir})")
    frames = parse_dump(run_dir / DUMP_FILE, scene)
    if not all(np.isfinite(getattr(frames, k)).all() for k in ("position", "velocity", "omega", "force")):
        raise EngineError(f"LIGGGHTS produced NaN or inf in its output (unstable run?); deck and log kept in {run_dir}")
    meta = {
        "engine": NAME,
        "engine_version": version.removeprefix("LIGGGHTS (Version ").split(",")[0] or "unknown",
        "wall_time": wall,
        "engine_options": {"np": np_ranks, "binary": binary},
        "substitutions": subs,
    }
    return frames, meta


_STEP = re.compile(r"^\s*(\d+)\s+\d+\s+\S+\s+\S+\s*$")


def _follow(stream, screen, bar, total) -> None:
    """Copy LIGGGHTS' screen output to a file; move the progress bar on each thermo line."""
    for line in stream:
        screen.write(line)
        m = _STEP.match(line)
        if m:
            bar.n = min(total, int(m.group(1)))
            bar.refresh()
    screen.flush()


def parse_dump(path: Path, scene) -> Frames:
    """Read the ``dump custom`` file; drop the repeated sample at each stage boundary."""
    if not path.exists():
        raise EngineError(f"LIGGGHTS wrote no dump file ({path.name}); see the log in {path.parent}")
    n = len(scene.particles)
    steps, blocks = [], []
    with open(path) as fh:
        lines = fh.read().split("\n")
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1])
            natoms = int(lines[i + 3])
            if natoms != n:
                raise EngineError(f"dump at step {step} holds {natoms} particles, scene has {n} (lost particles?)")
            rows = lines[i + 9 : i + 9 + natoms]
            if not steps or step != steps[-1]:
                steps.append(step)
                blocks.append(rows)
            i += 9 + natoms
        else:
            i += 1
    if not steps:
        raise EngineError(f"the dump file {path} holds no samples")
    data = np.array([[row.split() for row in b] for b in blocks], dtype=float)  # (n, N, 16)
    c = {name: k for k, name in enumerate(_COLS)}
    ends = np.cumsum([s.steps for s in scene.stages])
    step_arr = np.array(steps, dtype=np.int64)
    stage = np.searchsorted(ends, step_arr, side="left").clip(0, len(ends) - 1)
    first = data[0]
    return Frames(
        step=step_arr,
        stage=stage,
        id=first[:, c["id"]].astype(np.int64),
        type=first[:, c["type"]].astype(np.int32),
        radius=first[:, c["radius"]],
        mass=first[:, c["mass"]],
        position=data[:, :, c["x"] : c["z"] + 1],
        velocity=data[:, :, c["vx"] : c["vz"] + 1],
        omega=data[:, :, c["omegax"] : c["omegaz"] + 1],
        force=data[:, :, c["fx"] : c["fz"] + 1],
    )
