"""A straight chain of bonded spheres: a cantilever under a tip load, or an axial wave.

Scene: ``n_bonds + 1`` spheres of E1's material (r = 1e-4 m, G = 9e10 Pa)
on the x axis, ``L = 2 r + gap`` apart, each neighbour pair bonded with the
bond of ``pair-bonded`` (r_b = 5e-5 m, S_n = S_t = 1e14 N/m^3; unbreakable
here: the loads stay small).

``test = cantilever``: the first sphere clamped (held, no spin), a constant
force ``P`` along -z on the last one (``load_fraction`` of the force that
would break the root bond in bending), a viscous drag on every sphere at
``damping_ratio`` of the fundamental bending mode, ``settle_periods`` of its
period.  The tip deflection (mean over the last tenth of the samples) is
compared with

* the discrete solution with the bending springs at the **contact points**,
  where the bond sits (bond k from the tip carries ``M = P (k - 1/2) L``):
  ``delta = P L^2 N (4 N^2 - 1) / (12 k_b) + N P / k_t`` (shear of the
  bonds);
* the lumped-spring solution with the springs at the sphere **centres**,
  ``P L^2 N (N + 1)(2 N + 1) / (6 k_b)`` (a chain hinged at its nodes: 14 %
  above the first at N = 10, ``1 + 3 / (2 N)`` times Euler–Bernoulli);
* Euler–Bernoulli, ``P l^3 / (3 E I)`` with ``l = N L`` and ``E I = k_b L``.

``test = wave``: the first sphere driven along +x at ``speed``, the rest
free and undamped; the time at which the velocity of spheres N/4 and 3N/4
crosses half the driving speed gives the front's speed, against
``L sqrt(k_n / m)`` (the long-wave speed of a chain of masses m and springs
k_n).

Both tests report the chain's critical step ``2 / omega_max`` of its bonds
(demwf.physics.stability.bond_critical_step) and ``dt / dt_critical``.
"""

from __future__ import annotations

import math

import numpy as np

from demwf import plotting
from demwf.experiments import Chart, Experiment, Param
from demwf.experiments.pair_bonded import PARAMS as PAIR_PARAMS
from demwf.experiments.pair_bonded import bond_model  # no strengths among this experiment's parameters: unbreakable
from demwf.physics.stability import bond_critical_step
from demwf.scene.bonds import BondTable
from demwf.scene.model import Box, Material, Motion, Output, Probe, Scene, Stage, TimeStep
from demwf.scene.particles import ParticleTable

_SHARED = ("law", "bending", "radius", "gap", "shear_modulus", "poisson", "density", "normal_stiffness_per_area",
           "shear_stiffness_per_area", "bond_radius", "harmonic_stiffness")

PARAMS = (
    Param("test", "cantilever", "-", "cantilever (tip load) or wave (axial pulse)", kind=str,
          choices=("cantilever", "wave")),
    Param("n_bonds", None, "-", "number of bonds N (N + 1 spheres; default 10 for the cantilever, 100 for the "
          "wave)", kind=int, lo=1, lo_open=False, hi=1e6, hi_open=False),
    Param("load_fraction", 0.01, "-", "tip force / the force that breaks the root bond in bending (sigma_max = "
          "1e5 Pa)", lo=0.0),
    Param("damping_ratio", 0.7, "-", "viscous drag as a fraction of the fundamental mode's critical damping",
          lo=0.0),
    Param("settle_periods", 8.0, "-", "cantilever run time in periods of the fundamental mode", lo=0.0),
    Param("speed", 1e-3, "m/s", "driving speed of the wave test", lo=0.0),
    Param("dt_fraction", 0.1, "-", "time step / Rayleigh step (above 1 allowed: the chain's own limit is "
          "2 / omega_max of its bonds, reported)", lo=0.0, hi=100.0),
) + tuple(p for p in PAIR_PARAMS if p.name in _SHARED)


def n_bonds(p) -> int:
    return p["n_bonds"] or (10 if p["test"] == "cantilever" else 100)


def analytic(p) -> dict:
    """The chain's analytic figures (see the module docstring): deflections per unit tip force [m/N], the tip
    force [N], the fundamental bending frequency estimate [rad/s], the wave speed [m/s]."""
    bm = bond_model(p)
    k = bm.stiffnesses()
    N, r = n_bonds(p), p["radius"]
    L = 2.0 * r + p["gap"]
    m = 4.0 / 3.0 * math.pi * r ** 3 * p["density"]
    out = {"spacing": L, "mass": m, "wave_speed": L * math.sqrt(k["axial"] / m)}
    if bm.law != "harmonic":
        kb, kt = k["bending"], k["shear"]
        out["compliance_contact_hinge"] = L * L * N * (4 * N * N - 1) / (12.0 * kb) + N / kt
        out["compliance_node_hinge"] = L * L * N * (N + 1) * (2 * N + 1) / (6.0 * kb)
        out["compliance_euler_bernoulli"] = (N * L) ** 3 / (3.0 * kb * L)
        s = bm.section()
        out["tip_force"] = p["load_fraction"] * 1e5 * s["B"] / (bm.radius * (N - 0.5) * L)
        # cantilever fundamental: 1.875^2 sqrt(EI / (mu l^4)), EI = k_b L, mu = m / L
        out["omega_1"] = 1.875 ** 2 * math.sqrt(kb * L / ((m / L) * (N * L) ** 4))
    return out


def build_scene(p):
    N, r = n_bonds(p), p["radius"]
    a = analytic(p)
    L = a["spacing"]
    x = np.zeros((N + 1, 3))
    x[:, 0] = np.arange(N + 1) * L
    first = "clamp" if p["test"] == "cantilever" else "driver"
    P = ParticleTable(np.arange(1, N + 2), np.ones(N + 1), np.full(N + 1, r), x,
                      group=[first] + ["chain"] * N)
    mat = Material(name="TiO2", shear_modulus=p["shear_modulus"], poisson=p["poisson"], density=p["density"])
    span = N * L
    box = Box(lo=(-4 * r, -span - 4 * r, -span - 4 * r), hi=(span + 4 * r + (span if p["test"] == "wave" else 0.0),
                                                          span + 4 * r, span + 4 * r))
    bonds = BondTable(np.arange(1, N + 1), np.arange(2, N + 2), np.full(N, L))
    base = dict(name=f"beam-bonded-{p['test']}-{p['law']}", experiment="beam-bonded", materials=[mat],
                particles=P, interactions=dict(restitution=[[0.5]], friction=[[0.0]]), box=box,
                timestep=TimeStep(rayleigh_fraction=p["dt_fraction"], allow_above_rayleigh=True),
                bond_model=bond_model(p).model_dump(),
                bonds=bonds, stages=[Stage(name="probe", steps=1)])
    probe = Scene.from_dict(base)
    dt = probe.dt
    if p["test"] == "cantilever":
        if p["law"] == "harmonic":
            from demwf.errors import InputError

            raise InputError("law = 'harmonic': a central spring has no bending stiffness; allowed for the "
                             "cantilever: parallel, objective")
        T1 = 2 * math.pi / a["omega_1"]
        steps = int(math.ceil(p["settle_periods"] * T1 / dt))
        drag = 2.0 * p["damping_ratio"] * a["mass"] * a["omega_1"]
        stage = Stage(name="load", steps=steps, output_every=max(1, steps // 2000), viscous_damping=drag,
                      forces={"tip": (0.0, 0.0, -a["tip_force"])}, particles_every="end")
        groups = [first] + ["chain"] * (N - 1) + ["tip"]
        P = ParticleTable(P.id, P.type, P.radius, P.position, group=groups)
        motions = {"clamp": Motion(kind="fixed", angular_velocity=(0.0, 0.0, 0.0))}
        probes = [Probe(name="tip", particle=N + 1)]
        meta = {"test": "cantilever", "tip_force": a["tip_force"], "drag": drag}
    else:
        t_end = 0.9 * N * L / a["wave_speed"]
        steps = int(math.ceil(t_end / dt))
        stage = Stage(name="pulse", steps=steps, output_every=1, particles_every="end")
        # the driver's spin is held where it matters (a central spring exerts no torque: harmonic runs on LIGGGHTS)
        spin = None if p["law"] == "harmonic" else (0.0, 0.0, 0.0)
        motions = {"driver": Motion(kind="velocity", velocity=(p["speed"], 0.0, 0.0), angular_velocity=spin)}
        k1, k2 = N // 4, (3 * N) // 4
        probes = [Probe(name="near", particle=k1 + 1), Probe(name="far", particle=k2 + 1)]
        meta = {"test": "wave", "near": k1, "far": k2, "speed": p["speed"]}
    meta.update(n_bonds=N, spacing=L)
    return probe.replace(particles=P, motions=motions, stages=[stage], output=Output(every=stage.output_every,
                         probes=probes, particles_every="end", bond_probes=[]), meta=meta)


def _crossing(t, v, level) -> float:
    """First time [s] at which ``v`` reaches ``level`` (linear between samples)."""
    k = int(np.argmax(v >= level))
    if v[k] < level or k == 0:
        return math.nan
    return float(t[k - 1] + (level - v[k - 1]) / (v[k] - v[k - 1]) * (t[k] - t[k - 1]))


def analyse(result, p):
    sc = result.scene
    a = analytic(p)
    out = {"n_bonds": int(sc.meta["n_bonds"]), "spacing": a["spacing"]}
    out.update({f"bond_{k}": v for k, v in bond_critical_step(sc).items()})
    out["dt"] = sc.dt
    out["dt_over_critical"] = sc.dt / out["bond_dt_critical"]
    if sc.meta["test"] == "cantilever":
        z = result.probe("tip")["displacement"][:, 2]
        tail = max(3, len(z) // 10)
        F = a["tip_force"]
        d = -float(np.mean(z[-tail:]))
        out.update(tip_force=F, tip_deflection=d, tip_deflection_spread=float(np.ptp(z[-tail:])))
        for name in ("contact_hinge", "node_hinge", "euler_bernoulli"):
            out[f"analytic_{name}"] = a[f"compliance_{name}"] * F
            out[f"error_{name}"] = d / out[f"analytic_{name}"] - 1.0
    else:
        t = result.time
        v0 = sc.meta["speed"]
        t1 = _crossing(t, result.probe("near")["velocity"][:, 0], 0.5 * v0)
        t2 = _crossing(t, result.probe("far")["velocity"][:, 0], 0.5 * v0)
        c = (sc.meta["far"] - sc.meta["near"]) * a["spacing"] / (t2 - t1)
        out.update(wave_speed=c, analytic_wave_speed=a["wave_speed"], wave_speed_error=c / a["wave_speed"] - 1.0)
    return out


def plot(result, summary, p, out_dir):
    sc = result.scene
    if sc.meta["test"] == "cantilever":
        fig, ax = plotting.figure(f"beam-bonded cantilever, N = {summary['n_bonds']}, {p['law']} bond",
                                  "time [us]", "tip deflection [nm]")
        ax.plot(result.time * 1e6, -result.probe("tip")["displacement"][:, 2] * 1e9, label=result.engine)
        for name, ls in (("contact_hinge", "-"), ("node_hinge", "--"), ("euler_bernoulli", ":")):
            ax.axhline(summary[f"analytic_{name}"] * 1e9, color="k", ls=ls, lw=0.8, label=name.replace("_", " "))
        ax.legend(fontsize=8)
        return [plotting.save(fig, out_dir / "tip_deflection.png")]
    fig, ax = plotting.figure(f"beam-bonded wave, N = {summary['n_bonds']}, {p['law']} bond", "time [us]",
                              "velocity / driving speed")
    for name in ("near", "far"):
        ax.plot(result.time * 1e6, result.probe(name)["velocity"][:, 0] / sc.meta["speed"], label=f"sphere {name}")
    ax.axhline(0.5, color="k", lw=0.5)
    ax.legend(fontsize=8)
    return [plotting.save(fig, out_dir / "wave.png")]


EXPERIMENT = Experiment(
    name="beam-bonded",
    title="A bonded chain: cantilever under a tip load, axial wave",
    order=110,
    shown=(
        ("tip_deflection", "m"),
    ),
    chart=Chart("dt_fraction", ("0.02", "0.05", "0.1", "0.3", "0.6"),
                ("tip_deflection",)),
    params=PARAMS,
    build_scene=build_scene,
    analyse=analyse,
    plot=plot,
    doc=__doc__,
)
