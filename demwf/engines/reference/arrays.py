"""A Scene as the reference engine's arrays: particles, walls, materials per type pair and the model codes.

The layout of every array is engine.system's (``demwf_engine.system``); the kernels import nothing from demwf.
"""

from __future__ import annotations

import math
import time

import numpy as np

from demwf.engines.reference.bonds import kernel_arrays
from demwf.physics import analytic
from demwf.scene.plan import stage_plan
from demwf_engine.system import System

TANG = {"no_history": 0, "history": 1}
COH = {"none": 0, "sjkr": 1, "sjkr2": 2, "doubled": 3}
#: sjkr2 with a cohesion radius (block kernel only: engine.sweep)
COH_RADIUS = 4
ROLL = {"none": 0, "cdt": 1, "epsd2": 2}
#: particle-steps per kernel call at most (about 0.5 s): keeps signals and the progress bar responsive
CHUNK = 2_000_000
_COMPILED: set = set()


def _warm_up(kernel: str = "block", loop: str | None = None) -> float:
    """Compile (or load from cache) the kernels of ``kernel`` and its step ``loop`` ("small", "sweep"; default:
    both) once; return the seconds spent.  A small scene loads only its own loop's kernels.

    One tiny run per loop suffices: the compiled call graph holds the one-thread and the threaded paths alike.
    """
    loops = ("small", "sweep") if kernel == "block" and loop is None else (loop if kernel == "block" else None,)
    todo = [lp for lp in loops if (kernel, lp) not in _COMPILED]
    if not todo:
        return 0.0
    t0 = time.perf_counter()
    P = np.zeros((2, 8, 3))
    P[1, 0, 2] = 1.9e-6
    I = np.zeros((6, 2))
    I[0], I[1], I[5] = 1e-6, 1e-14, (1, 2)
    mats = np.ones((8, 1, 1))
    mats[7] = 0.0  # the cohesion radius ratio lambda = 1
    W = np.zeros((5, 0, 3))
    lo, hi = np.full(3, -5e-6), np.full(3, 5e-6)
    per = np.zeros(3, np.bool_)
    model = np.array([1, 2, 1, 0, 0], np.int64)
    none = np.zeros(0, np.int64)
    for lp in todo:
        s = System(P.copy(), I.copy(), W, none, none, lo, hi, per, 1e-7, 1, kernel,
                   small=None if lp is None else lp == "small")
        s.setup(mats, model, False, np.zeros(4), 1e-10)
        s.advance(2, 1e-10, mats, model, False, np.zeros(4))
        _COMPILED.add((kernel, lp))
    return time.perf_counter() - t0


def material_table(scene, sp) -> np.ndarray:
    """(8, T, T) per type pair: E*, G* (times the tangential scale s_t: it enters only the tangential
    stiffness, and with it epsd2's rolling spring kt R*^2), damping prefactors, friction, gamma (times the
    cohesion radius ratio lambda: the cohesion area's prefactor), rolling friction (stage ``sp``), and 1 - lambda (the cohesion spheres' overlap is the
    overlap less this times the radius sum).  Neutral extensions (lambda = s_t = 1) leave every number as it
    was, bit for bit."""
    mats = scene.materials
    T = len(mats)
    it = scene.interactions
    M = np.zeros((8, T, T))
    for a in range(T):
        for b in range(T):
            ma, mb = mats[a], mats[b]
            M[0, a, b] = analytic.effective_youngs(ma.E, ma.poisson, mb.E, mb.poisson)
            M[1, a, b] = analytic.effective_shear(ma.E, ma.poisson, mb.E, mb.poisson)
            beta = analytic.damping_beta(it.restitution[a][b])
            # gamma_n = -2 sqrt(5/6) beta sqrt(S_n m*), S_n = 2 E* sqrt(R* d): one root per contact in the kernel
            M[2, a, b] = -2.0 * analytic.SQRT_5_6 * beta * math.sqrt(2.0 * M[0, a, b])
            M[3, a, b] = -2.0 * analytic.SQRT_5_6 * beta * math.sqrt(8.0 * M[1, a, b])
    M[4] = sp.friction
    M[5] = sp.cohesion_energy_density
    M[6] = sp.rolling_friction
    if it.tangential_scale is not None:
        M[1] = M[1] * np.array(it.tangential_scale, float)
    if it.cohesion_radius_ratio is not None:
        lam = np.array(it.cohesion_radius_ratio, float)
        M[5] = M[5] * lam
        M[7] = 1.0 - lam
    return M


def system_of(scene, threads: int, kernel: str = "block") -> System:
    """The engine's arrays for ``scene`` at its initial state (see engine.system for the layout)."""
    P0 = scene.particles
    n = len(P0)
    bonded = scene.bonds is not None and len(scene.bonds) > 0
    forced = any(any(f) for sp in stage_plan(scene) for f in sp.forces.values())
    P = np.zeros((n, 11 if forced else 10 if bonded else 8, 3))
    P[:, 0], P[:, 1], P[:, 2] = P0.position, P0.velocity, P0.omega
    if bonded:
        P[:, 8, 0] = 1.0  # every run starts at the identity orientation (demwf.engines.reference.bonds.rebase_state)
    I = np.zeros((6, n))
    I[0] = P0.radius
    I[1] = scene.masses
    I[2] = P0.type - 1
    I[5] = P0.id
    W, wkind, wtyp = _walls(scene)
    skin = 0.1 * float(P0.radius.max())
    Bd = kernel_arrays(scene.bond_model, scene.bonds, P0.id, P0.position) if bonded else None
    return System(P, I, W, wkind, wtyp, np.array(scene.box.lo, float), np.array(scene.box.hi, float),
                  np.array(scene.box.periodic, np.bool_), skin, threads, kernel, Bd)


def model_codes(scene) -> np.ndarray:
    """The contact model as the kernels' integer codes (engine.system: ``model``)."""
    c = scene.contact
    coh = COH[c.cohesion]
    if scene.interactions.extended("cohesion_radius_ratio"):
        coh = COH_RADIUS  # sjkr2 between the cohesion spheres (the scene allows a ratio with sjkr2 only)
    return np.array([TANG[c.tangential], coh, ROLL[c.rolling], int(c.limit_force), int(c.tangential_reduce)],
                    np.int64)


def _walls(scene):
    nw = len(scene.walls)
    W = np.zeros((5, nw, 3))
    kind = np.zeros(nw, np.int64)
    wtyp = np.zeros(nw, np.int64)
    for k, w in enumerate(scene.walls):
        W[0, k] = w.point
        W[1, k] = w.unit_direction
        kind[k] = 0 if w.kind == "plane" else 1
        W[2, k, 0] = w.radius or 0.0
        W[2, k, 1] = w.length or math.inf
        wtyp[k] = w.type - 1
    return W, kind, wtyp
