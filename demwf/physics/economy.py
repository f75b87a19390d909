"""Model economy in closed form: the safety factor of the automatic step, the quasi-static bounds and the least
physics a scene needs.

* ``SAFETY = 0.1``: the automatic step is this fraction of ``2 / omega_max`` of the stiffest interaction (the
  stability maps show impacts gaining energy from 0.25-0.5 of their limit; a tenth resolves the stiffest
  mode's period by about 30 steps).
* ``INERTIAL = 1e-3``: quasi-static loading below this inertial number ``I = gamma_dot d sqrt(rho / P)``
  (GDR MiDi 2004, *On dense granular flows*, Eur. Phys. J. E 14, 341); :func:`inertial_speed` inverts it.
* ``TOLERANCE = 1e-3``: a property's error from a rate effect an automatic speed allows.
* :func:`least_physics`: a contact sub-model that cannot act in the scene is dropped, so its cost goes and
  nothing else changes (exactly: the dropped part's forces are zero at every step) - rolling resistance when no
  particle ever spins or every rolling friction is 0; cohesion when every cohesion energy density is 0.

A :class:`Choice` records one automatic choice and why (demwf.workflows.auto makes them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: the automatic step is this fraction of 2 / omega_max of the stiffest interaction
SAFETY = 0.1
#: quasi-static loading: inertial number below this (GDR MiDi 2004)
INERTIAL = 1e-3
#: a property's error from a rate effect the automatic speed allows (pair-tensile's damping)
TOLERANCE = 1e-3


@dataclass(frozen=True)
class Choice:
    """One automatic choice: the parameter, its value (in the parameter's unit) and why."""

    name: str
    value: float | str
    reason: str


def inertial_speed(strain_length: float, diameter: float, density: float, pressure: float) -> float:
    """The largest speed [m/s] with ``I = (v / strain_length) d sqrt(rho / P) <= INERTIAL``."""
    return INERTIAL * strain_length / (diameter * math.sqrt(density / pressure))


def _never_spins(scene) -> bool:
    """No particle's angular velocity can differ from zero at any stage (see :func:`least_physics`)."""
    P = scene.particles
    if np.any(P.omega != 0.0):
        return False
    used = {P.group_names[k] for k in np.unique(P.group)}
    for g in used:
        for k in range(len(scene.stages)):
            m = scene.motion_of(g, k)
            if (m.kind == "free" and m.spin) or (m.angular_velocity is not None and any(m.angular_velocity)):
                return False
    return True


def _all_zero(matrix, stage_values) -> bool:
    vals = [v for row in (matrix or []) for v in row]
    for v in stage_values:
        vals.extend([v] if np.isscalar(v) else [x for row in v for x in row])
    return all(v == 0.0 for v in vals)


def least_physics(scene) -> tuple:
    """(the scene without the contact sub-models that cannot act in it, the :class:`Choice` per part dropped).

    Exact economies only (module docstring): the results are those of the full model to round-off.
    """
    it, c = scene.interactions, scene.contact
    out, contact = [], {}
    if c.rolling != "none":
        why = None
        if _never_spins(scene):
            why = "no particle ever spins (relative angular velocity zero): the rolling torque is zero"
        elif _all_zero(it.rolling_friction, [s.rolling_friction for s in scene.stages
                                             if s.rolling_friction is not None]):
            why = "every rolling friction is 0: the rolling torque is zero"
        if why:
            out.append(Choice("contact.rolling", "none", f"{c.rolling} dropped: {why}"))
            contact["rolling"] = "none"
    if c.cohesion != "none" and _all_zero(it.cohesion_energy_density, [
            s.cohesion_energy_density for s in scene.stages if s.cohesion_energy_density is not None]):
        out.append(Choice("contact.cohesion", "none", f"{c.cohesion} dropped: every cohesion energy density is 0"))
        contact["cohesion"] = "none"
    if not out:
        return scene, out
    return scene.replace(contact=c.model_copy(update=contact).model_dump()), out
