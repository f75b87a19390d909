"""Model economy: the choices ``demwf run --auto`` makes instead of the defaults.

* **The time step** from the stiffest interaction present, not from the
  Rayleigh rule: ``SAFETY`` times ``2 / omega_max`` of
  :func:`demwf.physics.stability.time_step_limit` (bonds, the contacts at their actual
  overlaps with their damping, or the stiffest contact still to come where
  the experiment states it: ``Experiment.critical_step``).  ``SAFETY = 0.1``:
  the stability maps (docs/reports/sweeps.md) show impacts gaining energy from
  0.25-0.5 of their limit, and a tenth resolves the stiffest mode's period
  by about 30 steps.  When no particle is integrated (every one driven:
  the two-particle tests) the step sets no accuracy at all (order 0,
  docs/reports/sweeps.md), so the largest step the experiment allows is taken.
* **The loading speed** from a quasi-static bound the experiment states
  (``Experiment.auto_speed``): the damping force against the force measured
  (pair-tensile), or the inertial number ``I = gamma_dot d sqrt(rho / P)``
  below ``INERTIAL`` (GDR MiDi 2004: quasi-static below 1e-3; indent-bed).
  The bound is necessary, not sufficient: a creeping packing (E2, E4) has
  rate-dependent properties far below it (docs/reports/indentation.md,
  docs/reports/bending.md).

* **The specimen**: the ``preset`` is kept (the defaults are the smallest)
  and the experiment's measured verdict on it (``Experiment.size_economy``:
  which properties the small specimen keeps within 5 % of the source's
  size, which need ``full``) is printed with the choices.
* **The least physics** (:func:`least_physics`, on the built scene): a
  contact sub-model that cannot act in the scene is dropped, so its cost
  goes and nothing else changes (exactly: the dropped part's forces are
  zero at every step) - rolling resistance when no particle ever spins
  (every group driven, fixed or integrated without spin, no prescribed or
  initial spin: the relative angular velocity it resists is zero) or when
  every rolling friction is 0; cohesion when every cohesion energy density
  is 0.

A parameter given explicitly is never changed.
"""

from __future__ import annotations

import math

import numpy as np

from demwf.physics.economy import SAFETY, Choice
from demwf.physics.stability import time_step_limit


def choose(exp, params: dict, given, scene) -> list[Choice]:
    """The automatic choices for ``params`` (resolved, after the experiment's prepare step) whose names are
    not in ``given``; ``scene`` is the experiment's scene for ``params``."""
    out = []
    names = {p.name for p in exp.params}
    knob = "dt_fraction" if "dt_fraction" in names else "dt" if "dt" in names else None
    if knob and not ({"dt", "dt_fraction"} & set(given)):
        P = scene.particles
        used = {P.group_names[k] for k in np.unique(P.group)}
        free = any(scene.motion_of(g, k).kind == "free" for g in used for k in range(len(scene.stages)))
        tr = scene.rayleigh_step
        if not free:
            hi = exp.param(knob).hi
            if hi is not None:
                out.append(Choice(knob, hi, "every particle is driven: the step sets no accuracy; the largest "
                                  "the experiment allows"))
        else:
            lim = time_step_limit(scene, exp.critical_step(params) if exp.critical_step else math.inf)
            if math.isfinite(lim["dt_critical"]):
                dt = SAFETY * lim["dt_critical"]
                why = (f"{SAFETY:g} x 2/omega_max = {lim['dt_critical']:.3g} s of the stiffest interaction "
                       f"({lim['set_by']}), {lim['dt_critical'] / tr:.3g} T_R")
                out.append(Choice(knob, dt / tr if knob == "dt_fraction" else dt, why))
    if exp.auto_speed is not None:
        c = exp.auto_speed(params, scene)
        if c is not None and c.name not in given:
            out.append(c)
    if exp.size_economy and "preset" in names and "preset" not in given:
        out.append(Choice("preset", params["preset"], exp.size_economy))
    return out


def prepared_choices(exp, params: dict, given, root="runs", options=None) -> tuple[dict, list[Choice]]:
    """``params`` after the experiment's prepare step (its specimen made or reused) and the choices for it."""
    from demwf.engines import RunOptions
    from demwf.workflows import runs

    p = runs.prepared(exp, params, root, options or RunOptions(progress=False))
    return p, choose(exp, p, set(given), runs.build(exp, p))
