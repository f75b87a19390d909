"""E1's bonded lattice: harmonic bonds on both engines, the source's time step, the summary's criteria."""

import pytest

from demwf import experiments
from demwf.errors import EngineError
from demwf.workflows import runs

EXP = experiments.get("lattice-bonded")
#: a short test: 0.1 ms of settling, 2 um into the lattice, restitution LIGGGHTS accepts
SHORT = {"t_settle": 1e-4, "depth": 2e-6, "restitution": 0.1, "frames": 10}


def _run(tmp_path, engine="reference", **params):
    return runs.run_experiment(EXP, EXP.resolve({**SHORT, **params}), engine=engine, root=tmp_path,
                               force=True).summary


def test_harmonic_lattice_agrees_on_both_engines(tmp_path):
    """The small lattice (384 spheres, 992 harmonic bonds) indented 2 um: the largest indenter force within 2 %
    (LIGGGHTS' indenter is a faceted mesh) and the top layer's height within 1e-6 relative."""
    a = _run(tmp_path / "l", "liggghts", bond="harmonic")
    b = _run(tmp_path / "r", "reference", bond="harmonic")
    assert a["n_bonds"] == b["n_bonds"] == 992 and a["stable"] and b["stable"]
    assert b["max_indenter_force"] > 0
    assert abs(a["max_indenter_force"] / b["max_indenter_force"] - 1) < 2e-2
    assert abs(a["height_end"] / b["height_end"] - 1) < 1e-6


def test_source_step_is_numerically_unstable(tmp_path):
    """At the source's 1e-6 s (13.5 T_R, 17 times the bonds' 2 / omega_max) the lattice flies apart in the
    settling, before the indenter moves: a numerical collapse, on every bond law."""
    with pytest.raises(EngineError, match="left the box|NaN"):
        _run(tmp_path, dt=1e-6)


def test_parallel_bonds_break_under_the_indenter(tmp_path):
    """At 0.3 T_R the lattice is stable; the brittle bonds (they break at sigma_max / S_n = 1 nm of stretch)
    break under the indenter only, none in the settling."""
    s = _run(tmp_path)
    assert s["stable"] and s["dt_over_critical"] < 1
    assert s["bonds_broken"] > 0 and s["bonds_broken"] == s["bonds_broken_tensile"] + s["bonds_broken_shear"]
    assert abs(s["height_loss"]) < 1e-2


@pytest.mark.parametrize("frac,broken", [(0.7, False), (0.9, True)])
def test_bond_instability_shows_as_breakage(tmp_path, frac, broken):
    """The small lattice without gravity, every sphere kicked at 1e-6 m/s, 5000 steps: at 0.89 of the bonds'
    2 / omega_max no bond breaks; at 1.15 of it the unstable bond modes grow until the brittle bonds break
    (915 of 992 measured) while no sphere moves faster than 5 mm/s: a numerical collapse that a speed
    criterion does not see."""
    import numpy as np
    from helpers import run_on

    from demwf.physics.stability import bond_critical_step
    from demwf.scene.particles import ParticleTable

    sc = EXP.build_scene(EXP.resolve({**SHORT, "dt_fraction": frac}))
    P = sc.particles
    rng = np.random.default_rng(3)
    v = rng.normal(size=(len(P), 3)) * 1e-6
    P = ParticleTable(P.id, P.type, P.radius, P.position, v, v / 1e-4, P.group, group_names=P.group_names)
    sc = sc.replace(particles=P, gravity=(0.0, 0.0, 0.0), stages=[dict(name="s", steps=5000, particles_every=1000)],
                    output=dict(every=1000, particles_every=1000, bond_probes=[]))
    ratio = sc.dt / bond_critical_step(sc)["dt_critical"]
    assert (ratio > 1) == broken
    res = run_on("reference", sc, tmp_path)
    n = len(res.broken["bond"])
    assert (n > 0.5 * len(sc.bonds)) if broken else n == 0
    assert max(np.abs(res.frame(k)["velocity"]).max() for k in range(res.n_frames)) < 1e-2


def test_debris_and_outcome_from_a_broken_chain():
    """Three spheres in a row, bonded 1-2 and 2-3; bond 2-3 broke and sphere 3 rose 0.5 mm above the top layer:
    two pieces, one sphere detached, and it is debris (it rose more than a diameter above the top layer)."""
    from types import SimpleNamespace

    import numpy as np

    from demwf.experiments import lattice_bonded as lb
    from demwf.scene.bonds import BondTable

    r = 1e-4
    ids = np.array([1, 2, 3])
    z0 = np.full(3, r)
    bonds = BondTable(np.array([1, 2]), np.array([2, 3]), np.array([2 * r, 2 * r]))
    sc = SimpleNamespace(particles=SimpleNamespace(radius=np.full(3, r)), bonds=bonds, meta={"top_z": r})
    frames = [{"position": np.column_stack([[0, 2 * r, 4 * r], [0, 0, 0], z0 + dz])} for dz in ([0, 0, 0],
                                                                                                [0, 0, 5e-4])]
    res = SimpleNamespace(scene=sc, particles={"id": ids}, broken={"bond": np.array([1])},
                          final={"position": frames[-1]["position"]})
    d = lb.debris(res, frames)
    assert (d["n_pieces"], d["n_detached"], d["n_debris"], d["debris_ids"]) == (2, 1, 1, "3")
    assert d["debris_max_height"] == pytest.approx(r + 5e-4)
    line = lb.outcome(dict(d, height_loss=0.2, bonds_broken=1, n_bonds=2, stable=True, stable_criterion=""))
    assert line.startswith("collapse: the top layer away from the indenter sank 20 %") and line.endswith("stable")
    res.broken = {"bond": np.array([], int)}
    assert lb.debris(res, frames)["n_debris"] == 0  # risen but still bonded: not debris


def test_harmonic_bonds_come_with_a_caveat():
    exp = experiments.get("lattice-bonded")
    assert exp.caveat(exp.resolve()) is None
    assert "no shear stiffness" in exp.caveat(exp.resolve({"bond": "harmonic"}))
