"""Cohesive beams of scene E4's material: the scene pieces shared by beam forming and three-point bending.

Material (scene E4, docs/reports/physics.md): r = 1e-6 m, G = 9e10 Pa, nu = 0.28,
rho = 4240 kg/m^3 (TiO2), sjkr2 cohesion with gamma rising 1e6 -> 2e8 ->
2e9 -> 1e10 J/m^3 while the beam forms, cdt rolling friction, friction and
rolling friction 1e-4, restitution 0.5.  Tools
(the forming box, the supports, the indenter): a very stiff material,
G = 1e14 Pa, nu = 0.25, rho = 1e4 kg/m^3.

Cohesion acts between particles only: the tools get gamma = 0 (the source
does not say; a cohesive indenter would pull the beam up when it unloads,
and a cohesive box would hold the beam's faces).  Gravity is E4's 9.81
m/s^2 in the test; while the beam forms it is ``gravity_form`` along -x
(the source formed under gravity along -x at 9.81 m/s^2, which at this
scale takes milliseconds; see demwf/experiments/form_beam.py).

Time step: the source's 2.22e-10 s (0.30 of the Rayleigh step T_R =
7.39e-10 s) is unstable for the formed beam, on both engines: at the
cohesive equilibrium every contact overlaps by 0.28 r, where the Hertz
contact is far stiffer than near first touch (the Rayleigh rule's premise),
and a beam at rest under a strong viscous drag heats up to an rms speed of
0.027 m/s (half that step: 0.009 m/s; measured 0.0005 m/s at 0.125 T_R, and
decay to 6e-7 m/s at 0.112 T_R and below; docs/reports/bending.md).  The default
``dt`` is therefore 6e-11 s (0.081 T_R); ``E4["dt_source"]`` keeps the
source's value, and both beam experiments report whether a run stayed
stable (:data:`STABLE_RMS_SPEED`).
"""

from __future__ import annotations

import numpy as np

from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable

E4 = {"radius": 1e-6, "shear_modulus": 9e10, "poisson": 0.28, "density": 4240.0, "restitution": 0.5,
      "friction": 1e-4, "rolling_friction": 1e-4, "gamma_ramp": (1e6, 2e8, 2e9, 1e10), "dt": 6e-11, "dt_source": 2.22e-10,
      "tool": {"shear_modulus": 1e14, "poisson": 0.25, "density": 1e4},
      "box": (50e-6, 10e-6, 10e-6), "span": 34e-6, "tool_radius": 5e-6, "speed": 1e-3}
PARTICLE, TOOL = 1, 2

#: rms speed [m/s] of a beam quenched by the viscous drag above which the run is called unstable: stable steps
#: leave 6e-7 m/s after 1 us at m/c = 10 ns, unstable ones saturate at 5e-4 to 3e-2 m/s (docs/reports/bending.md)
STABLE_RMS_SPEED = 1e-4


def step_for(radius: float) -> float:
    """E4's time step [s] for spheres of ``radius`` [m]: 6e-11 s at 1 um, in proportion to the radius (the
    Rayleigh step and the contact time both scale with it at a fixed material and overlap ratio)."""
    return E4["dt"] * (radius / E4["radius"])


def spheres_for(n: int, radius: float) -> int:
    """The number of spheres of ``radius`` [m] that fill the volume ``n`` spheres of E4's 1 um fill."""
    return max(2, int(round(n * (E4["radius"] / radius) ** 3)))


#: a sphere with fewer contacts than this is a rattler: it carries no load and may still spin after a quench
#: (the viscous drag acts on translation only)
RATTLER_CONTACTS = 4


def held(position, radius, period_y: float | None = None, min_contacts: int = RATTLER_CONTACTS) -> np.ndarray:
    """Which spheres carry the beam: those touching at least ``min_contacts`` others (the rest are rattlers).

    ``position`` (N, 3) [m], ``radius`` (N,) [m]; ``period_y`` [m] for a strip periodic along y."""
    from demwf.physics.contacts import contacts

    x = np.asarray(position, float)
    z = np.bincount(contacts(x, np.asarray(radius, float), period_y=period_y).ravel(), minlength=len(x))
    return z >= min_contacts


def rms_speed(velocity) -> float:
    """Root-mean-square particle speed [m/s] of a (N, 3) velocity array [m/s]."""
    v = np.asarray(velocity, float)
    return float(np.sqrt(np.mean(np.sum(v * v, axis=1)))) if len(v) else 0.0


def rigid_split(position, velocity, mass, periodic_y: bool = False) -> dict:
    """A body's motion split into its rigid part and the rest.

    Parameters
    ----------
    position, velocity : (N, 3) arrays
        Particle centres [m] and velocities [m/s].
    mass : (N,) array
        Particle masses [kg] (treated as point masses about the centre of mass).
    periodic_y : bool
        A strip periodic along y can only turn about y (its y coordinates, wrapped, are not used).

    Returns
    -------
    dict
        ``com_velocity`` [m/s] (3,), ``angular_velocity`` [rad/s] (3,) from the angular momentum about the
        centre of mass, ``rigid_rms_speed`` [m/s] of that rigid motion and ``deformation_rms_speed`` [m/s] of
        what is left: a beam rolling on frictionless supports moves rigidly; numerical heat does not.
    """
    x, v, m = np.asarray(position, float), np.asarray(velocity, float), np.asarray(mass, float)
    c = (m[:, None] * x).sum(0) / m.sum()
    vc = (m[:, None] * v).sum(0) / m.sum()
    y = x - c
    if periodic_y:
        y[:, 1] = 0.0
    L = (m[:, None] * np.cross(y, v - vc)).sum(0)
    inertia = np.einsum("i,ij->", m, y * y) * np.eye(3) - np.einsum("i,ij,ik->jk", m, y, y)
    if periodic_y:
        w = np.array([0.0, L[1] / inertia[1, 1], 0.0])
    else:
        w = np.linalg.lstsq(inertia, L, rcond=None)[0]
    rigid = vc + np.cross(w, y)
    return {"com_velocity": vc, "angular_velocity": w, "rigid_rms_speed": rms_speed(rigid),
            "deformation_rms_speed": rms_speed(v - rigid)}


def gamma_matrix(gamma: float) -> list[list[float]]:
    """Cohesion energy density [J/m^3] between particles only (the tools get 0)."""
    return [[gamma, 0.0], [0.0, 0.0]]


def beam_scene(name: str, particles: ParticleTable, box_lo, box_hi, stages, *, experiment: str, walls=(),
               gravity=(0.0, 0.0, -9.81), restitution=None, every=1000, particles_every="end", probes=(),
               gamma=None, dt=None, meta=None, tool_friction=None, tool_rolling_friction=None,
               periodic_y: bool = False, rolling: str = "cdt", rolling_friction=None, friction=None,
               tangential_scale: float = 1.0) -> Scene:
    """A scene of E4's material: ``particles`` in a closed box ``box_lo``-``box_hi`` [m] with the given
    stages (dicts), walls (dicts, type 2 = the tool material) and the particle cohesion ``gamma`` [J/m^3]
    (default: E4's last value); ``tool_friction`` and ``tool_rolling_friction`` [-] between particles and
    tools (default: E4's 1e-4, as between particles); ``periodic_y`` makes the box periodic along y (a strip of
    the box's width: demwf/experiments/bend_3pt.py says why); ``rolling`` the rolling-resistance model (E4's
    ``cdt``, or ``epsd2``: docs/reports/bending.md compares them) and ``rolling_friction`` [-] its coefficient
    between particles (default: E4's 1e-4); ``friction`` [-] between particles (default: E4's 1e-4) and
    ``tangential_scale`` [-] on their Mindlin stiffness (demwf.scene.model.Interactions; 1: none)."""
    tool = dict(E4["tool"], name="tool")
    mat = {"name": "TiO2", "shear_modulus": E4["shear_modulus"], "poisson": E4["poisson"], "density": E4["density"]}
    e = E4["restitution"] if restitution is None else restitution
    m2 = lambda v, t=None: [[v, v if t is None else t], [v if t is None else t, v]]  # noqa: E731
    inter = {"restitution": m2(e), "friction": m2(E4["friction"] if friction is None else friction, tool_friction),
             "cohesion_energy_density": gamma_matrix(E4["gamma_ramp"][-1] if gamma is None else gamma),
             "rolling_friction": m2(E4["rolling_friction"] if rolling_friction is None else rolling_friction,
                                    tool_rolling_friction)}
    if tangential_scale != 1.0:  # left out at 1, so the scenes before the extension keep their hashes
        inter["tangential_scale"] = m2(tangential_scale, 1.0)
    return Scene.from_dict({
        "name": name, "experiment": experiment,
        "materials": [mat, tool],
        "particles": particles,
        "contact": {"cohesion": "sjkr2", "rolling": rolling},
        "interactions": inter,
        "gravity": list(gravity),
        "walls": list(walls),
        "box": {"lo": list(box_lo), "hi": list(box_hi), "periodic": [False, bool(periodic_y), False]},
        "timestep": {"value": dt or E4["dt"]},
        "stages": list(stages),
        "output": {"every": every, "probes": list(probes), "particles_every": particles_every},
        "meta": dict(meta or {}),
    })
