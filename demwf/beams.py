"""Cohesive beams of scene E4's material: the scene pieces shared by beam forming and three-point bending.

Material (scene E4, docs/physics.md): r = 1e-6 m, G = 9e10 Pa, nu = 0.28,
rho = 4240 kg/m^3 (TiO2), sjkr2 cohesion with gamma rising 1e6 -> 2e8 ->
2e9 -> 1e10 J/m^3 while the beam forms, cdt rolling friction, friction and
rolling friction 1e-4, restitution 0.5, dt = 2.22e-10 s (0.30 T_R).  Tools
(the forming box, the supports, the indenter): a very stiff material,
G = 1e14 Pa, nu = 0.25, rho = 1e4 kg/m^3.

Cohesion acts between particles only: the tools get gamma = 0 (the source
does not say; a cohesive indenter would pull the beam up when it unloads,
and a cohesive box would hold the beam's faces).  Gravity is E4's 9.81
m/s^2 in the test; while the beam forms it is ``gravity_form`` along -x
(the source formed under gravity along -x at 9.81 m/s^2, which at this
scale takes milliseconds; see demwf/experiments/form_beam.py).
"""

from __future__ import annotations

from .particles import ParticleTable
from .scene import Scene

E4 = {"radius": 1e-6, "shear_modulus": 9e10, "poisson": 0.28, "density": 4240.0, "restitution": 0.5,
      "friction": 1e-4, "rolling_friction": 1e-4, "gamma_ramp": (1e6, 2e8, 2e9, 1e10), "dt": 2.22e-10,
      "tool": {"shear_modulus": 1e14, "poisson": 0.25, "density": 1e4},
      "box": (50e-6, 10e-6, 10e-6), "span": 34e-6, "tool_radius": 5e-6, "speed": 1e-3}
PARTICLE, TOOL = 1, 2


def gamma_matrix(gamma: float) -> list[list[float]]:
    """Cohesion energy density [J/m^3] between particles only (the tools get 0)."""
    return [[gamma, 0.0], [0.0, 0.0]]


def beam_scene(name: str, particles: ParticleTable, box_lo, box_hi, stages, *, experiment: str, walls=(),
               gravity=(0.0, 0.0, -9.81), restitution=None, every=1000, particles_every="end", probes=(),
               gamma=None, dt=None, meta=None) -> Scene:
    """A scene of E4's material: ``particles`` in a closed box ``box_lo``-``box_hi`` [m] with the given
    stages (dicts), walls (dicts, type 2 = the tool material) and the particle cohesion ``gamma`` [J/m^3]
    (default: E4's last value)."""
    tool = dict(E4["tool"], name="tool")
    mat = {"name": "TiO2", "shear_modulus": E4["shear_modulus"], "poisson": E4["poisson"], "density": E4["density"]}
    e = E4["restitution"] if restitution is None else restitution
    m2 = lambda v: [[v, v], [v, v]]  # noqa: E731
    return Scene.from_dict({
        "name": name, "experiment": experiment,
        "materials": [mat, tool],
        "particles": particles,
        "contact": {"cohesion": "sjkr2", "rolling": "cdt"},
        "interactions": {"restitution": m2(e), "friction": m2(E4["friction"]),
                         "cohesion_energy_density": gamma_matrix(E4["gamma_ramp"][-1] if gamma is None else gamma),
                         "rolling_friction": m2(E4["rolling_friction"])},
        "gravity": list(gravity),
        "walls": list(walls),
        "box": {"lo": list(box_lo), "hi": list(box_hi), "periodic": [False, False, False]},
        "timestep": {"value": dt or E4["dt"]},
        "stages": list(stages),
        "output": {"every": every, "probes": list(probes), "particles_every": particles_every},
        "meta": dict(meta or {}),
    })
