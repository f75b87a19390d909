"""Bonds: the laws against their analytic stiffnesses and breaking loads, harmonic bonds on both engines,
frame indifference, symmetry, bond creation and the errors at the door."""

import math

import numpy as np
import pytest
from bond_driver import rigid_rotation
from helpers import run_on

from demwf import experiments
from demwf.engines import RunOptions, check, get
from demwf.errors import InputError
from demwf.scene import bonds as bondlib
from demwf.scene.model import Scene
from demwf.scene.particles import ParticleTable
from demwf.specimens.sources import load_scene, scene_from_dict
from demwf.workflows import runs

EXP = experiments.get("pair-bonded")


def _pair_bonded(tmp_path, **params):
    p = EXP.resolve(params)
    out = runs.run_experiment(EXP, p, engine="reference", root=tmp_path, force=True)
    return out.summary


@pytest.mark.parametrize("law", ["parallel", "objective"])
@pytest.mark.parametrize("mode,bending", [("tension", "source"), ("shear", "source"), ("bending", "source"),
                                          ("bending", "potyondy"), ("twisting", "source"),
                                          ("twisting", "potyondy"), ("combined", "source")])
def test_pair_bonded_stiffness_and_break_match_the_analytic_values(tmp_path, law, mode, bending):
    """Stiffness within 0.5 % of S_n A_b, S_t A_b, S_n J_b (or S_n I_b), S_t J_b; the bond breaks in the analytic
    mode at the analytic load within 1 % (the load is sampled every step: 1000 steps to the break)."""
    s = _pair_bonded(tmp_path, law=law, mode=mode, bending=bending)
    errs = [s[k] for k in s if k.endswith("stiffness_error")]
    assert errs and all(abs(e) < 5e-3 for e in errs), s
    assert s["break_mode"] == s["analytic_break_mode"]
    for q in ("force", "moment"):
        if s[f"analytic_break_{q}"] > 0:
            assert abs(s[f"break_{q}_error"]) < 1e-2, (q, s)
    frac = 0.5 if mode == "combined" else 1.0
    assert abs(s["break_step"] - frac * EXP.param("steps_to_break").default) <= 2


def test_bending_variants_differ_by_the_factor_two(tmp_path):
    """Potyondy & Cundall's I_b = J_b / 2: half the bending stiffness and, with the stress M r_b / I_b, the
    bond breaks at a quarter of the source's moment (B = J_b vs I_b, and M = k_b theta)."""
    src = _pair_bonded(tmp_path / "s", mode="bending", bending="source")
    pc = _pair_bonded(tmp_path / "p", mode="bending", bending="potyondy")
    assert pc["bending_stiffness"] / src["bending_stiffness"] == pytest.approx(0.5, rel=1e-9)
    assert pc["break_moment"] / src["break_moment"] == pytest.approx(0.5, rel=2e-3)


def _chain(bonds, law="harmonic", velocity=None, gravity=(0.0, 0.0, 0.0), steps=3000, contact="keep"):
    r = 1e-5
    x = [[0.0, 0.0, 0.0], [1.9e-5, 0.0, 0.0], [1.9e-5 + 2.2e-5, 0.3e-5, 0.0]]
    v = velocity if velocity is not None else [[0.0, 0.0, 0.0], [0.02, 0.01, 0.0], [-0.01, 0.03, 0.005]]
    P = ParticleTable([1, 2, 3], [1, 1, 1], [r] * 3, x, velocity=v)
    bm = (dict(law="harmonic", harmonic_stiffness=2e3, contact=contact) if law == "harmonic" else
          dict(law=law, normal_stiffness_per_area=1e13, shear_stiffness_per_area=5e12, radius=5e-6, contact=contact))
    return Scene.from_dict(dict(
        name="chain", experiment="bond-chain", materials=[dict(youngs_modulus=1e9, poisson=0.3, density=2500)],
        particles=P, interactions=dict(restitution=[[0.5]], friction=[[0.5]]), gravity=gravity,
        box=dict(lo=[-1e-4] * 3, hi=[1.5e-4, 1e-4, 1e-4]), timestep=dict(value=1e-9),
        stages=[dict(name="run", steps=steps)],
        output=dict(every=50, probes=[dict(name=f"p{k}", particle=k) for k in (1, 2, 3)]),
        bond_model=bm, bonds=bonds))


def test_harmonic_bonds_agree_on_both_engines(tmp_path):
    """A free three-sphere chain: bond 1-2 starts overlapping (its Hertz contact acts beside the spring on both
    engines), bond 2-3 across a gap.  Sample by sample within 1e-6."""
    sc = _chain([[1, 2], [2, 3]], gravity=(0.0, -2e5, 0.0))
    a = run_on("liggghts", sc, tmp_path / "l")
    b = run_on("reference", sc, tmp_path / "r")
    for name in ("p1", "p2", "p3"):
        for q in ("position", "velocity", "force"):
            x, y = a.probe(name)[q], b.probe(name)[q]
            assert np.abs(x - y).max() <= 1e-6 * np.abs(x).max(), (name, q)
    for row in (0, 1):
        Fa, Fb = a.bond_probe(row)["force"], b.bond_probe(row)["force"]
        assert np.abs(Fa).max() > 0
        assert np.abs(Fa - Fb).max() <= 1e-6 * np.abs(Fa).max()
    # the contact is there: sphere 1 is pushed away at the start (Hertz at 1 um overlap: mN, the spring: 0)
    assert a.probe("p1")["force"][1, 0] < -1e-5


def test_excluded_contact_leaves_the_spring_alone(tmp_path):
    """contact = 'exclude' (reference engine): the overlapping bonded pair feels only the spring and gravity."""
    sc = _chain([[1, 2], [2, 3]], gravity=(0.0, -2e5, 0.0), contact="exclude")
    b = run_on("reference", sc, tmp_path / "r")
    F1 = b.probe("p1")["force"]
    weight = b.particles["mass"][0] * np.array(sc.gravity)
    assert np.abs(F1 - weight + b.bond_probe(0)["force"]).max() <= 1e-9 * np.abs(F1).max()


def test_liggghts_refuses_what_it_lacks():
    sc = _chain([[1, 2]], law="parallel")
    with pytest.raises(InputError, match=r"bond_model.law = 'parallel'.*liggghts.*harmonic"):
        check(get("liggghts"), sc, RunOptions())
    sc = _chain([[1, 2]], contact="exclude")
    with pytest.raises(InputError, match="bond_model.contact = 'exclude'"):
        check(get("liggghts"), sc, RunOptions())


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_swapping_the_bond_order_changes_nothing(tmp_path, law):
    """The loaded, tumbling chain run with every bond's i and j exchanged: the same trajectories (round-off)."""
    a = run_on("reference", _chain([[1, 2], [2, 3]], law=law), tmp_path / "a")
    b = run_on("reference", _chain([[2, 1], [3, 2]], law=law), tmp_path / "b")
    for name in ("p1", "p2", "p3"):
        for q in ("position", "velocity", "omega"):
            x, y = a.probe(name)[q], b.probe(name)[q]
            scale = max(np.abs(x).max(), 1e-30)
            assert np.abs(x - y).max() <= 1e-9 * scale, (name, q)
    Fa, Fb = a.bond_probe(1)["force"], b.bond_probe(1)["force"]
    assert np.abs(Fa).max() > 0
    assert np.abs(Fa + Fb).max() <= 1e-9 * np.abs(Fa).max()  # the load on j of one is the load on i of the other


def test_objective_bond_is_frame_indifferent_and_the_incremental_one_is_not():
    """A loaded bond turned rigidly by 2.75 turns: the objective bond's loads turn with the pair (to round-off);
    the incremental parallel bond keeps its stored shear in the lab frame (rotation about the bond axis:
    |dF| / |F| = 1.265 at any step) and, turned about a normal axis, gains the spurious tension
    k_n L0 (1 - cos dtheta) per step (dtheta the step's angle; the leading term), first order in the step."""
    for axis in ((0, 1, 0), (0, 0, 1), (1, 1, 1)):
        for spt in (60, 6000):
            r = rigid_rotation("objective", axis, spt, 2.75)
            assert r["force_departure"] < 1e-7 and r["moment_departure"] < 1e-12, (axis, spt, r)
            u = rigid_rotation("objective", axis, spt, 2.75, preload=False)
            assert u["unloaded_force"] < 1e-10  # N (the bond breaks at 8e-4 N)
    r = rigid_rotation("parallel", (0, 0, 1), 600, 2.75)
    assert r["force_departure"] == pytest.approx(math.sqrt(2) * 2e-4 / math.hypot(1e-4, 2e-4), rel=1e-6)
    kn = 1e14 * math.pi * 5e-5 ** 2
    for spt in (60, 6000):
        u = rigid_rotation("parallel", (0, 1, 0), spt, 2.75, preload=False)
        dth = 2 * math.pi / spt
        assert u["unloaded_force"] == pytest.approx(kn * 2.1e-4 * (1 - math.cos(dth)) * round(2.75 * spt), rel=1e-3)


def test_create_bonds_between_lattice_neighbours():
    """Simple-cubic lattice, spacing 2.2e-4 m, contact radius 1.3e-4 m: the 6 nearest neighbours (2.2e-4 <
    2.6e-4) are bonded, the diagonals (3.1e-4) are not: 3 n^2 (n - 1) bonds; periodic along x adds n^2."""
    n, a = 4, 2.2e-4
    g = np.arange(n) * a
    x = np.array(np.meshgrid(g, g, g, indexing="ij")).reshape(3, -1).T
    P = ParticleTable(np.arange(1, n ** 3 + 1), np.ones(n ** 3), np.full(n ** 3, 1e-4), x)
    t = bondlib.create(P, 1.3e-4)
    assert len(t) == 3 * n * n * (n - 1)
    assert np.allclose(t.length, a) and (t.i < t.j).all()
    from demwf.scene.model import Box

    box = Box(lo=(-0.5 * a, -0.5 * a, -0.5 * a), hi=((n - 0.5) * a, (n - 0.5) * a, (n - 0.5) * a),
              periodic=(True, False, False))
    tp = bondlib.create(P, 1.3e-4, box)
    assert len(tp) == 3 * n * n * (n - 1) + n * n
    assert np.allclose(tp.length, a)


def test_bad_bond_input_is_refused_at_the_door():
    with pytest.raises(InputError, match="needs normal_stiffness_per_area"):
        _chain([[1, 2]]).replace(bond_model=dict(law="parallel", radius=1e-6))
    with pytest.raises(InputError, match="bonds: given without bond_model"):
        _chain([[1, 2]]).replace(bond_model=None)
    with pytest.raises(InputError, match="particle id 9 is not in the particle table"):
        _chain([[1, 9]])
    with pytest.raises(InputError, match=r"bonds row 0: i = 2, j = 2"):
        _chain([[2, 2]])
    with pytest.raises(InputError, match="angular_velocity"):
        _chain([[1, 2]]).replace(motions={"free": dict(kind="free", angular_velocity=[0, 0, 1])})
    with pytest.raises(InputError, match="mode = 'shear'.*harmonic"):
        EXP.build_scene(EXP.resolve({"law": "harmonic", "mode": "shear"}))


def test_bond_table_travels_with_the_scene_and_the_result(tmp_path):
    """Saved and loaded with the scene; the result holds the start and final tables (a broken bond flagged) and
    the break record."""
    sc = _chain([[1, 2], [2, 3]])
    d = tmp_path / "scene"
    sc.save(d)
    back = load_scene(d)
    assert back.digest() == sc.digest() and np.array_equal(back.bonds.j, sc.bonds.j)
    out = runs.run_experiment(EXP, EXP.resolve({"mode": "tension"}), engine="reference", root=tmp_path, force=True)
    from demwf.results.result import Result

    res = Result(out.path)
    assert res.bond_table(final=False).broken.tolist() == [0]
    assert res.bond_table().broken.tolist() == [1]
    br = res.broken
    assert br["mode"].tolist() == [1] and br["step"][0] == out.summary["break_step"]
    assert br["position"][0] == pytest.approx([0.0, 0.0, 0.5 * res.scene.meta["bond_length"]], abs=1e-8)


def test_external_forces_agree_on_both_engines(tmp_path):
    """A constant force on one group from the second stage, changed in the third (LIGGGHTS fix addforce): the
    same trajectories on both engines (1e-6)."""
    sc = _chain([[1, 2], [2, 3]])
    P = sc.particles
    P = ParticleTable(P.id, P.type, P.radius, P.position, P.velocity, group=["base", "free", "tip"])
    sc = sc.replace(particles=P, motions={"base": dict(kind="fixed")}, stages=[
        dict(name="rest", steps=500), dict(name="pull", steps=1500, forces={"tip": [0.0, 0.0, 2e-4]}),
        dict(name="push", steps=1000, forces={"tip": [-1e-4, 0.0, 0.0]})])
    a = run_on("liggghts", sc, tmp_path / "l")
    b = run_on("reference", sc, tmp_path / "r")
    for name in ("p2", "p3"):
        for q in ("position", "velocity", "force"):
            x, y = a.probe(name)[q], b.probe(name)[q]
            assert np.abs(x - y).max() <= 1e-6 * np.abs(x).max(), (name, q)
    pulled = b.stage == 1
    assert b.probe("p3")["displacement"][pulled, 2].max() > 1e-8  # the force moved the tip along +z


def test_a_bonded_specimen_starts_the_next_run_with_its_bonds(tmp_path):
    """The final state and the bond table of a run (a broken bond flagged) start a new scene: particles and
    bonds = {specimen = RUN_DIR}; the broken bond stays broken and carries nothing."""
    out = runs.run_experiment(EXP, EXP.resolve({"mode": "tension"}), engine="reference", root=tmp_path, force=True)
    from demwf.results.result import Result

    first = Result(out.path).scene
    data = first.header()
    data.update(particles={"specimen": str(out.path)}, bonds={"specimen": str(out.path)},
                stages=[dict(name="again", steps=100)], motions={})
    sc = scene_from_dict(data)
    assert sc.bonds.broken.tolist() == [1]
    res = run_on("reference", sc, tmp_path / "again")
    assert not np.abs(res.bond_probe(0)["force"]).any()
    with pytest.raises(InputError, match="bonds.specimen"):
        scene_from_dict({**data, "bonds": {"specimen": str(tmp_path / "nowhere")}})


def test_bonds_from_a_contact_radius_in_a_scene_file(tmp_path):
    """bonds = {contact_radius = R} in a TOML scene: every pair closer than 2 R gets a bond at the start."""
    toml = '''
name = "grid"
experiment = "custom"
materials = [{shear_modulus = 9e10, poisson = 0.28, density = 4240.0}]
particles = {recipe = "lattice", nx = 3, ny = 3, nz = 2, radius = 1e-4, spacing = 2.2e-4}
interactions = {restitution = [[0.5]], friction = [[0.1]]}
box = {lo = [-1e-3, -1e-3, -1e-3], hi = [2e-3, 2e-3, 2e-3]}
timestep = {rayleigh_fraction = 0.1}
stages = [{name = "run", steps = 10}]
bond_model = {law = "parallel", normal_stiffness_per_area = 1e14, shear_stiffness_per_area = 1e14, radius = 5e-5}
bonds = {contact_radius = 1.3e-4}
'''
    f = tmp_path / "grid.toml"
    f.write_text(toml)
    sc = load_scene(f)
    assert len(sc.bonds) == 2 * (2 * 3 + 3 * 2) + 3 * 3  # 12 per layer along x and y, 9 between the layers
    with pytest.raises(InputError, match="bonds.contact_radius = -1"):
        load_scene(f, {"bonds.contact_radius": -1})


@pytest.mark.parametrize("law", ["parallel", "objective"])
def test_a_run_continued_from_its_specimen_carries_the_bond_loads(tmp_path, law):
    """The tumbling, loaded chain run for 3000 steps; a second run starts from its final state and bond table
    (the objective state rebased to identity orientations): the bond loads at its start equal those at the
    end of the first run."""
    a = run_on("reference", _chain([[1, 2], [2, 3]], law=law), tmp_path / "a")
    data = a.scene.header()
    data.update(particles=a.final_table(), bonds=a.bond_table(), stages=[dict(name="more", steps=10)])
    b = run_on("reference", Scene.from_dict(data), tmp_path / "b")
    for row in (0, 1):
        end, start = a.bond_probe(row), b.bond_probe(row)
        for q in ("force", "moment"):
            x, y = end[q][-1], start[q][0]
            assert np.abs(x).max() > 0
            assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max(), (row, q)


def test_a_broken_bond_is_not_written_for_liggghts(tmp_path):
    """A bond flagged broken (by an earlier run) is left out of LIGGGHTS' data file and carries nothing on
    either engine: the same trajectories as the chain without it."""
    from demwf.scene.bonds import BondTable

    sc = _chain([[1, 2], [2, 3]])
    t = sc.bonds
    broken = sc.replace(bonds=BondTable(t.i, t.j, t.length, broken=[0, 1]))
    a = run_on("liggghts", broken, tmp_path / "l")
    b = run_on("reference", broken, tmp_path / "r")
    assert "1 bonds" in (tmp_path / "l" / "data.txt").read_text()
    for name in ("p2", "p3"):
        x, y = a.probe(name)["position"], b.probe(name)["position"]
        assert np.abs(x - y).max() <= 1e-6 * np.abs(x).max()
    assert not np.abs(a.bond_probe(1)["force"]).any() and not np.abs(b.bond_probe(1)["force"]).any()
