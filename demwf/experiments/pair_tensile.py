"""E5 — two particles pulled apart (tensile test of one cohesive bridge).

Scene (docs/reports/physics.md, E5): two equal TiO2 spheres,
r = 1e-6 m, G = 2.83e11 Pa, nu = 0.28, rho = 4240 kg/m^3, Hertz normal
contact, tangential history, linear cohesion (sjkr or sjkr2) with gamma in
{1e9, 5e9, 1e10} J/m^3, restitution 1e-4, friction 1e-4.

Simplified from the source, and why: the source lined the pair up with
funnels under gravity and held each particle with four clamps.  Here the
particles are placed directly on the z axis at ``start_factor`` times the
analytic equilibrium overlap (so the recorded force crosses zero and the
engine finds the equilibrium itself), the lower one is held in place and the
upper one driven at ``velocity`` along +z until the gap reaches
``end_gap_factor`` times the equilibrium overlap.  Gravity is left out: on
these particles m g is about 1e-12 N against forces of 1e-5 N, and both
particles are prescribed anyway.  Rolling friction is left out: nothing
rotates, so a cdt torque (which needs a relative rotation) is zero.
``--set clamps=four`` models the source's clamps instead (a cage of four
clamp spheres around each particle, the upper clamps driven): the same
bridge, recorded through the clamps' compliance (docs/reports/validation.md).
"""

from __future__ import annotations

import numpy as np

from demwf import plotting
from demwf.analysis import pair as pair_analysis
from demwf.experiments import Bench, Chart, Experiment, Knob, Param
from demwf.experiments.pair_common import (
    BRIDGE_PARAMS,
    CLAMP_PARAMS,
    FIXED,
    MATERIAL_PARAMS,
    PRESET_PARAM,
    bridge_geometry,
    resolve_geometry,
    equilibrium_overlap,
    pair_law,
    pair_scene,
    source_preset,
    steps_for,
)
from demwf.physics import analytic
from demwf.scene.model import Motion, Stage

PARAMS = MATERIAL_PARAMS + (
    Param("mu", 1e-4, "-", "sliding friction coefficient", lo=0.0, lo_open=False),
    Param("start_factor", 1.2, "-", "start overlap / analytic equilibrium overlap", lo=1.0, hi=3.0, lo_open=False),
    Param("end_gap_factor", 0.2, "-", "stop when the gap is this many equilibrium overlaps", lo=0.0, hi=10.0),
) + CLAMP_PARAMS + BRIDGE_PARAMS + (PRESET_PARAM,)


def build_scene(p):
    deq = equilibrium_overlap(p)
    d0 = p["start_factor"] * deq
    travel = d0 + p["end_gap_factor"] * deq
    v = p["velocity"]
    steps = steps_for(p, travel, "pull")
    every = max(1, steps // p["output_points"])
    stage = Stage(name="pull", steps=steps, output_every=every)
    return pair_scene(p, "pair-tensile", d0, [stage],
                      motions={"lower": FIXED, "upper": Motion(kind="velocity", velocity=(0.0, 0.0, v))},
                      upper_velocity=(0.0, 0.0, v), extent=travel,
                      meta={"analytic_equilibrium_overlap": deq, "start_overlap": d0})


def analyse(result, p):
    l_b, a_b = bridge_geometry(p)
    return pair_analysis.tensile(result, l_b, a_b)


def plot(result, summary, p, out_dir):
    g = pair_analysis.geometry(result)
    law, ms, e = pair_analysis.pair_law_of(result)
    att = g["d"] > 0
    d = g["d"][att]
    fig, ax = plotting.figure(
        f"pair-tensile ({result.scene.contact.cohesion}, gamma = {law.gamma:g} J/m^3, {result.engine})",
        "overlap d [nm]", "tensile force -F_n [uN]")
    dd = np.linspace(d.min(), d.max(), 400)
    ax.plot(dd * 1e9, -law.force(dd) * 1e6, "k-", lw=1, label="analytic Hertz + cohesion")
    ax.plot(d * 1e9, -g["Fn"][att] * 1e6, ".", ms=2, label=f"{result.engine} samples")
    ax.axvline(summary["equilibrium_overlap"] * 1e9, color="C2", ls=":", label="equilibrium")
    ax.plot([summary["pull_off_overlap"] * 1e9], [summary["pull_off_force"] * 1e6], "rv", label="pull-off")
    ax.invert_xaxis()
    ax.legend(fontsize=8)
    return [plotting.save(fig, out_dir / "force_overlap.png")]


def auto_speed(p, scene):
    """The fastest pull whose normal damping force at the equilibrium overlap, gamma_n(d_eq) v, stays below
    demwf.workflows.auto.TOLERANCE of the pull-off force (both spheres are driven: the damping is the only rate effect)."""
    from demwf.physics.economy import TOLERANCE, Choice

    law = pair_law(p)
    deq, (_, fpo) = law.equilibrium_overlap(), law.pull_off()
    m = scene.masses[:2]
    gn = float(analytic.normal_damping_coefficient(deq, law.Es, law.Rs, analytic.effective_mass(*m),
                                                   scene.interactions.restitution[0][0]))
    v = TOLERANCE * fpo / gn
    return Choice("velocity", v, f"damping force gamma_n v at equilibrium <= {TOLERANCE:g} of the pull-off force "
                  f"{fpo:.4g} N (gamma_n = {gn:.3g} N s/m at e = {scene.interactions.restitution[0][0]:g})")


EXPERIMENT = Experiment(
    name="pair-tensile",
    title="E5: two cohesive particles pulled apart",
    order=20,
    shown=(
        ("pull_off_force", "N"),
        ("equilibrium_overlap", "m"),
        ("tangent_stiffness", "N/m"),
        ("secant_stiffness", "N/m"),
        ("bridge_modulus", "Pa"),
        ("bridge_strength", "Pa"),
        ("force_law_max_rel_error", ""),
    ),
    chart=Chart("dt_fraction", ("0.02", "0.05", "0.1", "0.2", "0.5", "1"),
                ("pull_off_force", "equilibrium_overlap", "tangent_stiffness", "secant_stiffness")),
    params=PARAMS,
    template="pair_tensile.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    bench=Bench("small", {"restitution": "0.06"}, "pull_off_force"),
    knobs=(Knob("dt_fraction"), Knob("velocity")),
    doc=__doc__,
    prepare=resolve_geometry,
    analysis_params=("l_bridge", "A_bridge"),
    auto_speed=auto_speed,
    presets={"source": source_preset()},
)
