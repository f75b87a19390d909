"""Bonded chains and clusters: the cantilever and the axial wave against their analytic solutions, the critical
step of the bonds against the measured stability boundary, energy conservation."""

import numpy as np
import pytest
from helpers import run_on

from demwf import experiments
from demwf.physics.stability import bond_critical_step
from demwf.scene.bonds import BondModel, create
from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable
from demwf.workflows import runs

EXP = experiments.get("beam-bonded")


def _summary(tmp_path, **params):
    return runs.run_experiment(EXP, EXP.resolve(params), engine="reference", root=tmp_path, force=True).summary


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_cantilever_tip_deflection(tmp_path, law):
    """N = 10, tip load 1 % of the root bond's breaking load: the tip deflection equals the discrete solution
    with the bending springs at the contact points within 1 % (measured 2e-10); the lumped-spring formula
    with the springs at the sphere centres is 13.6 % higher (N (N + 1)(2 N + 1) / 6 against N (4 N^2 - 1) / 12)
    and Euler–Bernoulli 0.16 % higher."""
    s = _summary(tmp_path, law=law)
    assert abs(s["error_contact_hinge"]) < 1e-2
    ratio = (10 * 399 / 12) / (10 * 11 * 21 / 6)
    assert s["error_node_hinge"] == pytest.approx(ratio - 1.0, abs=1e-3)
    assert abs(s["error_euler_bernoulli"]) < 5e-3
    assert s["tip_deflection_spread"] < 1e-3 * s["tip_deflection"]  # settled


def test_cantilever_approaches_euler_bernoulli(tmp_path):
    """The error against Euler–Bernoulli falls with N (the discrete sum is the midpoint rule: 1 / (4 N^2))."""
    e = [abs(_summary(tmp_path / str(n), n_bonds=n)["error_euler_bernoulli"]) for n in (3, 6, 12)]
    assert e[0] > e[1] > e[2] and e[2] < 2e-3


@pytest.mark.parametrize("law", ["parallel", "objective", "harmonic"])
def test_axial_wave_speed(tmp_path, law):
    """N = 100, the first sphere driven at 1 mm/s: the front (half the driving speed) between spheres 25 and 75
    travels at L sqrt(k_n / m) within 2 % (measured -0.54 %; -0.21 % at N = 400)."""
    s = _summary(tmp_path, test="wave", law=law)
    assert abs(s["wave_speed_error"]) < 2e-2


def _cluster(law, frac, steps, every):
    """Four spheres in a tetrahedron, six bonds, random small velocities and spins, no damping, at ``frac`` of
    the bonds' critical step."""
    r, L = 1e-4, 2.1e-4
    x = np.array([[0, 0, 0], [L, 0, 0], [L / 2, L * np.sqrt(3) / 2, 0], [L / 2, L * np.sqrt(3) / 6, L * np.sqrt(2 / 3)]])
    rng = np.random.default_rng(1)
    v = rng.normal(size=(4, 3)) * 1e-4
    v -= v.mean(0)
    P = ParticleTable([1, 2, 3, 4], [1] * 4, [r] * 4, x, velocity=v, omega=rng.normal(size=(4, 3)))
    bm = dict(law=law, normal_stiffness_per_area=1e14, shear_stiffness_per_area=1e14, radius=5e-5)
    sc = Scene.from_dict(dict(
        name="cluster", experiment="bond-cluster", materials=[dict(shear_modulus=9e10, poisson=0.28, density=4240.0)],
        particles=P, interactions=dict(restitution=[[0.5]], friction=[[0.0]]), box=dict(lo=[-1e-3] * 3, hi=[1e-3] * 3),
        timestep=dict(value=1e-9), stages=[dict(name="run", steps=1)], bond_model=bm, bonds=create(P, 1.1e-4)))
    dc = bond_critical_step(sc)["dt_critical"]
    return sc.replace(timestep=dict(value=frac * dc, allow_above_rayleigh=True),
                      stages=[dict(name="run", steps=steps, particles_every=every)],
                      output=dict(every=every, particles_every=every)), bm


def _energy(res, sc, bm):
    """Kinetic (translation + rotation) plus the bonds' elastic energy F_n^2/2k_n + |F_t|^2/2k_t + M_n^2/2k_tw
    + |M_t|^2/2k_b at every frame [J]."""
    m = res.particles["mass"]
    inertia = 0.4 * m * res.particles["radius"] ** 2
    k = BondModel(**bm).stiffnesses()
    loads = [res.bond_probe(b) for b in range(len(sc.bonds))]
    out = []
    for q, step in enumerate(res.frame_steps):
        f = res.frame(q)
        e = 0.5 * (m[:, None] * f["velocity"] ** 2).sum() + 0.5 * (inertia[:, None] * f["omega"] ** 2).sum()
        row = int(np.nonzero(res.step == step)[0][0])
        for b, ld in enumerate(loads):
            i, j = sc.bonds.i[b] - 1, sc.bonds.j[b] - 1
            d = f["position"][j] - f["position"][i]
            n = d / np.linalg.norm(d)
            F, M = ld["force"][row], ld["moment"][row]
            Fn, Mn = F @ n, M @ n
            Ft, Mt = F - Fn * n, M - Mn * n
            e += Fn ** 2 / (2 * k["axial"]) + Ft @ Ft / (2 * k["shear"]) + Mn ** 2 / (2 * k["twisting"]) \
                + Mt @ Mt / (2 * k["bending"])
        out.append(e)
    return np.array(out)


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_undamped_cluster_conserves_energy(tmp_path, law):
    """1e5 steps at 0.1 of the critical step: the total energy stays within 0.5 % of the start (measured 0.23 %
    at most, 0.11 % at the end: velocity Verlet's bounded error, about (omega dt)^2 / 8 at omega dt = 0.2)."""
    sc, bm = _cluster(law, 0.1, 100_000, 500)
    res = run_on("reference", sc, tmp_path)
    E = _energy(res, sc, bm)
    assert np.abs(E - E[0]).max() < 5e-3 * E[0]


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_stability_boundary_is_the_bonds_critical_step(tmp_path, law):
    """The cluster stays bounded at 0.97 of 2 / omega_max and flies apart at 1.03 (velocity Verlet's limit for
    the stiffest linear mode; 2 / omega_max = 1.0 T_R here, 7.4e-8 s)."""
    sc, bm = _cluster(law, 0.97, 20_000, 1000)
    E = _energy(run_on("reference", sc, tmp_path / "below"), sc, bm)
    assert np.isfinite(E).all() and E.max() < 10 * E[0]
    sc, _ = _cluster(law, 1.03, 20_000, 1000)
    with pytest.raises(Exception, match="left the box|NaN"):
        run_on("reference", sc, tmp_path / "above")


def test_bonds_follow_the_particles_through_rebuilds(tmp_path):
    """The cantilever with a far wall moving fast (hundreds of neighbour rebuilds that reorder the rows) ends
    where the one without rebuilds does (to the last bit)."""
    sc = EXP.build_scene(EXP.resolve({"settle_periods": 2}))
    h = sc.header()
    h.update(particles=sc.particles, bonds=sc.bonds)
    h["box"] = dict(h["box"], lo=[h["box"]["lo"][0], h["box"]["lo"][1], h["box"]["lo"][2] - 0.1])
    wall = dict(name="far", kind="plane", type=1, point=[0, 0, h["box"]["lo"][2] + 0.01], direction=[0, 0, 1])
    ends = []
    for k, motion in enumerate((dict(kind="fixed"), dict(kind="velocity", velocity=[0, 0, 5.0]))):
        res = run_on("reference", Scene.from_dict({**h, "walls": [dict(wall, motion=motion)]}), tmp_path / str(k))
        ends.append((res.engine_info["rebuilds"], res.final["position"]))
    assert ends[1][0] > 100 * ends[0][0]
    assert np.array_equal(ends[0][1], ends[1][1])


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_chain_stability_boundary(tmp_path, law):
    """The clamped chain (N = 10), every sphere kicked at random, undamped: bounded at 0.97 of the bonds'
    2 / omega_max (9.1e-8 s = 1.23 T_R), flies apart at 1.03."""
    base = EXP.build_scene(EXP.resolve({"law": law}))
    dc = bond_critical_step(base)["dt_critical"]
    rng = np.random.default_rng(2)
    P = base.particles
    v = rng.normal(size=(len(P), 3)) * 1e-4
    v[0] = 0.0
    P = ParticleTable(P.id, P.type, P.radius, P.position, v, rng.normal(size=(len(P), 3)) * v[:, :1] / 1e-4,
                      P.group, group_names=P.group_names)
    for frac, ok in ((0.97, True), (1.03, False)):
        sc = base.replace(particles=P, timestep=dict(value=frac * dc, allow_above_rayleigh=True),
                          stages=[dict(name="free", steps=20_000, particles_every=2000)],
                          output=dict(every=2000, particles_every=2000, bond_probes=[]))
        if ok:
            res = run_on("reference", sc, tmp_path / str(frac))
            vmax = max(np.abs(res.frame(k)["velocity"]).max() for k in range(res.n_frames))
            assert vmax < 1e-2
        else:
            with pytest.raises(Exception, match="left the box|NaN"):
                run_on("reference", sc, tmp_path / str(frac))
