"""Two bonded spheres loaded in tension, shear, bending, twisting or tension + bending until the bond breaks.

Scene: two spheres of E1's material (r = 1e-4 m, G = 9e10 Pa, nu = 0.28,
rho = 4240 kg/m^3) on the z axis with centres ``2 r + gap`` apart, joined by
one bond (demwf.scene.bonds) with E1's parameters read with the stiffness in
N/mm^3 (S_n = S_t = 1e5 N/mm^3 = 1e14 N/m^3; the source's label is
ambiguous, and at 1e5 N/m^3 the axial stiffness would be 8e-4 N/m, stretched
2 mm by the particle's weight at E1's gravity), r_b = 5e-5 m, sigma_max =
tau_max = 1e5 Pa.  The lower sphere is held (no spin), the upper one is
driven kinematically so that one load grows at a constant rate:

``tension``   velocity along +z;
``shear``     velocity along +x, no spin;
``bending``   spin about x, and the velocity ``w x (x_j - c)`` that turns it
              about the bond's contact point c (no shear at c);
``twisting``  spin about z (the bond axis);
``combined``  tension and bending at once, each at the rate that alone would
              break the bond after ``steps_to_break`` steps.

Both spheres prescribed, the loads follow from the kinematics alone: no
dynamics, no damping, the time step only sets the resolution.  The rates
are set from the analytic breaking displacement or angle so that the bond
breaks after about ``steps_to_break`` steps, sampled every step.  The
harmonic law (a central spring) takes only ``tension``.

Summary (SI): ``axial_stiffness``, ``shear_stiffness`` [N/m],
``bending_stiffness``, ``torsional_stiffness`` [N m/rad] (the slope of the
load on the upper sphere against the imposed displacement or angle, NaN for
the loads the mode does not apply), ``max_force`` [N] and ``max_moment``
[N m] (the largest load while the bond held), ``break_force`` and
``break_moment`` (the same, NaN when it never broke), ``break_mode``
(tensile, shear or intact), ``break_step``, and the analytic values
(``analytic_*``, demwf.scene.bonds.BondModel) with relative errors.
"""

from __future__ import annotations

import math

import numpy as np

from demwf import plotting
from demwf.analysis import bonded
from demwf.errors import InputError
from demwf.experiments import Bench, Chart, Experiment, Param
from demwf.scene.bonds import BondModel, BondTable, model_of
from demwf.scene.model import Box, Material, Motion, Output, Probe, Scene, Stage, TimeStep
from demwf.scene.particles import ParticleTable

MODES = ("tension", "shear", "bending", "twisting", "combined")

PARAMS = (
    Param("mode", "tension", "-", "the load: " + ", ".join(MODES), kind=str, choices=MODES),
    Param("law", "parallel", "-", "bond law (demwf.scene.bonds)", kind=str, choices=("harmonic", "parallel", "objective")),
    Param("bending", "source", "-", "bending stiffness and stress: source (S_n J_b, M r_b / J_b) or potyondy "
          "(S_n I_b, M r_b / I_b with I_b = J_b / 2)", kind=str, choices=("source", "potyondy")),
    Param("radius", 1e-4, "m", "sphere radius (E1)", lo=0.0),
    Param("gap", 1e-5, "m", "gap between the spheres' surfaces at bonding", lo=0.0, lo_open=False),
    Param("shear_modulus", 9e10, "Pa", "particle shear modulus (E1)", lo=0.0),
    Param("poisson", 0.28, "-", "Poisson ratio", lo=-1.0, hi=0.5),
    Param("density", 4240.0, "kg/m^3", "particle density", lo=0.0),
    Param("normal_stiffness_per_area", 1e14, "N/m^3", "S_n (E1's 1e5 read as N/mm^3)", lo=0.0),
    Param("shear_stiffness_per_area", 1e14, "N/m^3", "S_t", lo=0.0),
    Param("bond_radius", 5e-5, "m", "r_b (E1)", lo=0.0),
    Param("tensile_strength", 1e5, "Pa", "sigma_max (E1)", lo=0.0),
    Param("shear_strength", 1e5, "Pa", "tau_max (E1)", lo=0.0),
    Param("harmonic_stiffness", None, "N/m", "k of the harmonic law (default S_n A_b)", lo=0.0),
    Param("steps_to_break", 1000, "steps", "the analytic break comes after this many steps", kind=int, lo=10,
          lo_open=False),
    Param("overrun", 0.5, "-", "run this fraction of steps_to_break beyond the analytic break", lo=0.0),
    Param("dt_fraction", 0.1, "-", "time step / Rayleigh step", lo=0.0, hi=1.0, hi_open=False),
)


def bond_model(p) -> BondModel:
    return model_of(p["law"], p["normal_stiffness_per_area"], p["shear_stiffness_per_area"], p["bond_radius"],
                    p["bending"], p.get("tensile_strength"), p.get("shear_strength"), p["harmonic_stiffness"])


def kinematics(p, dt: float) -> dict:
    """The upper sphere's velocity [m/s] and spin [rad/s], and the analytic break (``bonded.analytic_break``)."""
    bm = bond_model(p)
    L0 = 2.0 * p["radius"] + p["gap"]
    brk = bonded.analytic_break(bm, p["mode"])
    t_break = p["steps_to_break"] * dt
    rate = {k: v / t_break for k, v in brk["motion"].items()}  # per second: displacement or angle
    v = np.zeros(3)
    w = np.zeros(3)
    v[2] += rate.get("axial", 0.0)
    v[0] += rate.get("shear", 0.0)
    w[2] += rate.get("twist", 0.0)
    if "bend" in rate:  # turn about the contact point c, L0/2 below the upper centre: v = w x (x_j - c)
        w[0] += rate["bend"]
        v += np.cross(w * (np.arange(3) == 0), [0.0, 0.0, 0.5 * L0])
    return {"velocity": v, "omega": w, "rate": rate, **brk}


def build_scene(p):
    if p["law"] == "harmonic" and p["mode"] != "tension":
        raise InputError(f"mode = {p['mode']!r}: the harmonic law is a central spring; allowed mode: tension")
    r = p["radius"]
    L0 = 2.0 * r + p["gap"]
    mat = Material(name="TiO2", shear_modulus=p["shear_modulus"], poisson=p["poisson"], density=p["density"])
    P = ParticleTable([1, 2], [1, 1], [r, r], [[0.0, 0.0, 0.0], [0.0, 0.0, L0]], group=["lower", "upper"])
    ts = TimeStep(rayleigh_fraction=p["dt_fraction"])
    probe = Scene.from_dict(dict(name="probe", experiment="pair-bonded", materials=[mat], particles=P,
                                 interactions=dict(restitution=[[0.5]], friction=[[0.0]]),
                                 box=Box(lo=(-4 * r, -4 * r, -4 * r), hi=(4 * r, 4 * r, L0 + 4 * r)), timestep=ts,
                                 stages=[Stage(name="load", steps=1)]))
    dt = probe.dt
    kin = kinematics(p, dt)
    steps = int(math.ceil(p["steps_to_break"] * (1.0 + p["overrun"])))
    # a harmonic bond is a central spring between spheres that do not touch: no torque acts, so no spin needs
    # holding (and LIGGGHTS, which cannot prescribe one, runs it)
    central = p["law"] == "harmonic"
    upper = Motion(kind="velocity", velocity=tuple(kin["velocity"]),
                   angular_velocity=None if central else tuple(kin["omega"]))
    bonds = BondTable([1], [2], [L0])
    return probe.replace(
        name=f"pair-bonded-{p['mode']}-{p['law']}",
        motions={"lower": Motion(kind="fixed", angular_velocity=None if central else (0.0, 0.0, 0.0)),
                 "upper": upper},
        bond_model=bond_model(p).model_dump(), bonds=bonds,
        stages=[Stage(name="load", steps=steps, output_every=1, particles_every="none")],
        output=Output(every=1, probes=[Probe(name="upper", particle=2), Probe(name="lower", particle=1)],
                      particles_every="end"),
        meta={"mode": p["mode"], "bond_length": L0, "analytic_break_step": p["steps_to_break"]})


def analyse(result, p):
    return bonded.pair_summary(result, p["mode"])


def plot(result, summary, p, out_dir):
    s = bonded.pair_series(result)
    fig, ax = plotting.figure(f"pair-bonded: {p['mode']}, {p['law']} bond ({result.engine})", "step",
                              "load / analytic breaking load")
    ref = summary["analytic_break_force"] if summary["analytic_break_force"] > 0 else 1.0
    refm = summary["analytic_break_moment"] if summary["analytic_break_moment"] > 0 else 1.0
    ax.plot(s["step"], s["force"] / ref, label="|F| on the upper sphere / analytic")
    if p["mode"] in ("bending", "twisting", "combined"):
        ax.plot(s["step"], s["moment"] / refm, label="|M| / analytic")
    ax.axvline(p["steps_to_break"], color="k", ls=":", label="analytic break")
    ax.legend(fontsize=8)
    return [plotting.save(fig, out_dir / "load_step.png")]


EXPERIMENT = Experiment(
    name="pair-bonded",
    title="Two bonded spheres loaded until the bond breaks",
    order=100,
    shown=(
        ("axial_stiffness", "N/m"),
        ("break_force", "N"),
        ("max_force", "N"),
    ),
    chart=Chart("dt_fraction", ("0.02", "0.1", "0.5", "1"),
                ("axial_stiffness", "break_force")),
    params=PARAMS,
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    bench=Bench("small", {"law": "harmonic"}, "max_force"),
    doc=__doc__,
)
