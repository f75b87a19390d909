"""E6 — two particles sheared (shear test of one cohesive bridge).

Scene (docs/reports/physics.md, E6): as E5 with gamma = 5e9 J/m^3;
the pair is held under minimum tension, then the upper particle is moved
along +x at 1e-4 m/s with rotation suppressed, for mu in {1e-4, 0.2, 0.4, 0.6}
(run them with ``--set mu=1e-4,0.2,0.4,0.6``).

Simplified from the source, and why: "pull until the resisting force first
changes" means the pair sits where the net normal force is zero; here the
particles are placed directly at ``hold_factor`` times the analytic
equilibrium overlap (the default 1 is that point), held for ``hold_steps``
steps, then sheared.  Neither particle is integrated, so rotation is
suppressed exactly.  The shear runs ``shear_factor`` times the analytic slip
distance mu F_n / k_t, so the Coulomb plateau is reached and recorded.
``--set clamps=four`` models the source's clamps (the particles free but
without rotation; ``rotation=free`` lets them roll): docs/reports/validation.md.
"""

from __future__ import annotations

from demwf import plotting
from demwf.analysis import pair as pair_analysis
from demwf.errors import InputError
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
    Param("mu", 0.2, "-", "sliding friction coefficient", lo=0.0),
    Param("hold_factor", 1.0, "-", "held overlap / analytic equilibrium overlap", lo=0.1, hi=3.0, lo_open=False),
    Param("hold_steps", 100, "-", "steps held before shearing", kind=int, lo=0, lo_open=False),
    Param("shear_factor", 3.0, "-", "shear distance / analytic slip distance", lo=1.0, hi=100.0),
    Param("rotation", "suppressed", "-", "with clamps: the particles' rotation suppressed (E6) or free (the lower "
          "particle then rolls in its cage and the clamps' friction sets the plateau: docs/reports/validation.md)",
          kind=str, choices=("suppressed", "free")),
) + CLAMP_PARAMS + BRIDGE_PARAMS + (PRESET_PARAM,)


def build_scene(p):
    if p["rotation"] == "free" and p["clamps"] == "none":
        raise InputError("rotation = free: allowed only with clamps = four (without clamps both particles are "
                         "driven, so neither rotates)")
    law = pair_law(p)
    d = p["hold_factor"] * equilibrium_overlap(p)
    slip = p["mu"] * float(analytic.hertz_force(d, law.Es, law.Rs)) / float(law.tangential_stiffness(d))
    v = p["velocity"]
    steps = steps_for(p, p["shear_factor"] * slip, "shear")
    stages = [
        Stage(name="hold", steps=p["hold_steps"], output_every=max(1, p["hold_steps"] // 10)),
        Stage(name="shear", steps=steps, output_every=max(1, steps // p["output_points"]),
              motions={"upper": Motion(kind="velocity", velocity=(v, 0.0, 0.0))}),
    ]
    return pair_scene(p, "pair-shear", d, stages, motions={"lower": FIXED, "upper": FIXED},
                      upper_velocity=(0.0, 0.0, 0.0), extent=p["shear_factor"] * slip,
                      meta={"held_overlap": d, "analytic_slip_distance": slip}, spin=p["rotation"] == "free")


def analyse(result, p):
    l_b, a_b = bridge_geometry(p)
    return pair_analysis.shear(result, l_b, a_b)


def plot(result, summary, p, out_dir):
    g = pair_analysis.geometry(result)
    sel = result.stage == 1
    x = pair_analysis.shear_displacement(result, sel)
    fig, ax = plotting.figure(f"pair-shear (mu = {summary['friction']:g}, {result.engine})",
                              "tangential displacement [nm]", "shear force [nN]")
    ax.plot(x * 1e9, -g["Ft"][sel, 0] * 1e9, ".-", ms=2, lw=0.5, label=f"{result.engine}")
    xs = x[x * summary["analytic_tangential_stiffness"] < summary["coulomb_limit"]]
    ax.plot(xs * 1e9, summary["analytic_tangential_stiffness"] * xs * 1e9, "k--", lw=1, label="8 G* sqrt(R* d) x")
    ax.axhline(summary["coulomb_limit"] * 1e9, color="C3", ls=":", label="mu F_n (Coulomb limit)")
    ax.legend(fontsize=8)
    return [plotting.save(fig, out_dir / "shear_force.png")]


EXPERIMENT = Experiment(
    name="pair-shear",
    title="E6: two cohesive particles sheared",
    order=30,
    shown=(
        ("tangential_stiffness", "N/m"),
        ("analytic_tangential_stiffness", "N/m"),
        ("shear_plateau_force", "N"),
        ("coulomb_limit", "N"),
        ("bridge_shear_modulus", "Pa"),
        ("shear_strength", "Pa"),
    ),
    chart=Chart("dt_fraction", ("0.02", "0.05", "0.1", "0.2", "0.5", "1"),
                ("tangential_stiffness", "shear_plateau_force")),
    params=PARAMS,
    template="pair_shear.in.j2",
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    bench=Bench("small", {"restitution": "0.06"}, "tangential_stiffness"),
    knobs=(Knob("dt_fraction"), Knob("velocity")),
    doc=__doc__,
    prepare=resolve_geometry,
    analysis_params=("l_bridge", "A_bridge"),
    presets={"source": source_preset((
        "the pair is placed at its equilibrium overlap and held (hold_factor 1) instead of pulled until the force "
        "first changes: the same state, the net normal force zero",))},
)
