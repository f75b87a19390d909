"""Where the reference engine's step goes: its block sweep timed part by part and thread by thread.

Used by ``demwf bench parts`` and ``demwf bench threads`` through :meth:`ReferenceEngine.profile_parts` and
:meth:`ReferenceEngine.profile_threads`; the timings themselves are :func:`demwf_engine.sweep.profile` and
:func:`demwf_engine.sweep.thread_shares`.
"""

from __future__ import annotations

import numpy as np

from demwf.engines.reference.arrays import material_table, model_codes, system_of
from demwf.scene.plan import stage_plan


def started(scene, threads: int):
    """A system of ``scene`` on ``threads`` threads after its setup and one step, with its law's arguments."""
    import numba

    numba.set_num_threads(threads)
    sp = stage_plan(scene)[0]
    mats, model = material_table(scene, sp), model_codes(scene)
    grav = np.array(tuple(sp.gravity) + (sp.viscous_damping,))
    s = system_of(scene, threads, "block")
    s.setup(mats, model, False, grav, scene.dt)
    s.advance(1, scene.dt, mats, model, False, grav)
    return s, (mats, model, grav, scene.dt)


def parts(scene) -> dict:
    """Seconds per step of each part of the block sweep on 1 thread (fastest of 5 x 20 steps), with the
    counts of contacts and list entries they are spread over."""
    from demwf_engine import sweep

    s, law = started(scene, 1)
    cum = sweep.profile(s, *law)
    prev, out = 0.0, {}
    for k, v in cum.items():
        out[k] = v - prev  # a difference of two timings: noise can make a small part negative
        prev = v
    return {"n": len(scene.particles), "contacts": s.contacts, "entries": len(s.nbr),
            "wall_contacts": int(s.S[2][-1]), "step": prev, "parts": out}


def threads(scene, threads: int) -> dict:
    """The step [s] on 1 and on ``threads`` threads, and each thread's share of the sweep (its particle range,
    then its second region) run alone on one thread."""
    from demwf_engine import sweep

    s1, law = started(scene, 1)
    one = sweep.thread_shares(s1, *law)["step"]
    s, law = started(scene, threads)
    sh = sweep.thread_shares(s, *law)
    r = s.S[0]
    nt = len(r) - 1
    alone = max(sh[f"range {t}"] for t in range(nt)) + max(sh[f"second region {t}"] for t in range(nt))
    return {"n": len(scene.particles), "threads": nt,
            "entries": [int(s.first[r[t + 1]] - s.first[r[t]]) for t in range(nt)],
            "second_region_fraction": float(s.S[1].mean()), "step_1": one, "step": sh["step"],
            "shares": {k: v for k, v in sh.items() if k != "step"}, "ideal": alone,
            "speedup": one / sh["step"], "ideal_speedup": one / alone, "together_over_alone": sh["step"] / alone}


def step_costs(scenes: dict, threads: int, spin: float = 0.0, steps: int = 200, rounds: int = 15) -> dict:
    """Seconds per step of each scene's first stage on ``threads`` threads, the scenes' systems stepped in turn in
    one process (``rounds`` rounds of ``steps`` steps; the fastest round counts), so a slow minute of a shared
    host hits every scene.  ``spin`` [rad/s]: the standard deviation of a random spin given to every particle
    first (seed 0), so that rotation-dependent work (a bond law's orientations) is not the trivial case of a
    lattice at rest; ``steps`` steps are run before timing."""
    import time

    systems = {}
    for name, scene in scenes.items():
        s, law = started(scene, threads)
        if spin:
            s.P[:, 2] += np.random.default_rng(0).normal(0.0, spin, s.P[:, 2].shape)
        mats, model, grav, dt = law
        s.advance(steps, dt, mats, model, False, grav)
        systems[name] = (s, law)
    best = dict.fromkeys(systems, np.inf)
    for _ in range(rounds):
        for name, (s, (mats, model, grav, dt)) in systems.items():
            t0 = time.perf_counter()
            s.advance(steps, dt, mats, model, False, grav)
            best[name] = min(best[name], (time.perf_counter() - t0) / steps)
    return {name: {"step": best[name], "n": len(scenes[name].particles), "broken": int(s.broken)}
            for name, (s, _) in systems.items()}
