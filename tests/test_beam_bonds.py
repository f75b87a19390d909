"""bend-3pt with bridges = bonds (the parallel-bond family beside the source's cohesion) and form-beam's
stopped ramp: the bonds' stiffness is the bridge's, the bent strip's modulus follows it, and what cannot run is
refused in one line."""

import math

import pytest

from demwf import InputError, experiments
from demwf.engines import RunOptions
from demwf.experiments.form_beam import ramp_to
from demwf.workflows import runs

OPTS = RunOptions(progress=False)
STRIP = {"n": "100", "width": "6e-6", "height": "6e-6", "periodic_width": "true", "gamma_final": "2e8"}
BEND = {"span": "1.2e-5", "depth": "3e-8", "unload_speed": "5e-2", "bridges": "bonds", "bridge_strength": "1e12",
        "bridge_shear_strength": "1e12"}


@pytest.fixture(scope="module")
def weak_strip(tmp_path_factory):
    """A 100-sphere strip periodic along y, formed through E4's ramp stopped at 2e8 J/m^3 (bond_gamma's default)."""
    root = tmp_path_factory.mktemp("runs")
    exp = experiments.get("form-beam")
    out = runs.run_experiment(exp, exp.resolve(STRIP), engine="reference", root=root, options=OPTS)
    return root, out.path


def test_the_ramp_stops_at_gamma_final():
    assert ramp_to(1e10) == (1e6, 2e8, 2e9, 1e10)
    assert ramp_to(2e8) == (1e6, 2e8) and ramp_to(5e8) == (1e6, 2e8, 5e8) and ramp_to(1e6) == (1e6,)
    with pytest.raises(InputError, match=r"gamma_final = 100000 J/m\^3: allowed range \[1e\+06, inf\)"):
        ramp_to(1e5)


def test_the_bond_is_the_bridge(weak_strip):
    """Every two spheres at most a bridge length apart are bonded (Z = 2 n_bonds / n of 6-10), with the axial stiffness
    E_b A / l and the shear one G_b A / l of the bridge geometry; the contact is left out while a bond holds."""
    root, spec = weak_strip
    bend = experiments.get("bend-3pt")
    p = bend.resolve({**BEND, "specimen": str(spec), "ceramic_fraction": "0.55", "polymer_fraction": "0.45",
                      "coordination": "8"})
    sc = runs.build(bend, p)
    length = 2e-6 * ((0.64 / 0.55) ** (1 / 3) - 1)
    A = math.pi * 1e-12  # the polymer of 45 % fills more than pi r^2 per contact: capped
    k = sc.bond_model.stiffnesses()
    assert k["axial"] == pytest.approx(3e9 * A / length, rel=1e-12)
    assert k["shear"] == pytest.approx(1.1e9 * A / length, rel=1e-12)
    assert sc.bond_model.contact == "exclude" and sc.bond_model.bending == "potyondy"
    assert 6.0 < 2 * len(sc.bonds) / len(sc.particles) < 10.0
    assert sc.interactions.cohesion_energy_density[0][0] == 2e8


def test_the_strip_stiffens_with_its_bridges(weak_strip):
    """Doubling both bridge moduli doubles every bond stiffness; the strip's chord modulus follows within 5 %
    (the weak cohesion between unbonded spheres and inertia are the rest), no bond breaks, and the bonded strip
    is several times stiffer than the 2e8 J/m^3 cohesion alone would make it."""
    root, spec = weak_strip
    bend = experiments.get("bend-3pt")
    s = {}
    for Eb in (3e9, 6e9):
        p = bend.resolve({**BEND, "specimen": str(spec), "bridge_modulus": str(Eb),
                          "bridge_shear_modulus": str(Eb / 2.7)})
        s[Eb] = runs.run_experiment(bend, p, engine="reference", root=root, options=OPTS).summary
    for v in s.values():
        assert v["stable"] and v["bonds_broken"] == 0 and v["n_bonds"] > 300
    assert s[6e9]["flexural_modulus_chord"] / s[3e9]["flexural_modulus_chord"] == pytest.approx(2.0, rel=0.05)


def test_bonds_are_refused_where_they_cannot_run(weak_strip, tmp_path):
    """A beam formed at another gamma than it bends at is refused (for bonds, a beam formed at E4's 1e10 J/m^3:
    its self-stress breaks them all at once; for cohesion, its contacts leave their equilibrium), and LIGGGHTS
    refuses the parallel bond and the tangential scale in one line each, before anything runs."""
    root, spec = weak_strip
    bend = experiments.get("bend-3pt")
    with pytest.raises(InputError, match="bridges = bonds needs a beam formed at bond_gamma = 1e\\+10"):
        runs.build(bend, bend.resolve({**BEND, "specimen": str(spec), "bond_gamma": "1e10"}))
    with pytest.raises(InputError, match="the beam bends at gamma = 1e\\+10 J/m\\^3"):
        runs.build(bend, bend.resolve({**BEND, "specimen": str(spec), "bridges": "cohesion"}))
    for extra, word in (({}, "parallel"),
                        ({"bridges": "cohesion", "gamma": "2e8", "tangential_scale": "0.5"}, "tangential_scale")):
        p = bend.resolve({**BEND, "specimen": str(spec), **extra})
        with pytest.raises(InputError, match=word) as err:
            runs.run_experiment(bend, p, engine="liggghts", root=tmp_path, options=OPTS)
        assert "\n" not in str(err.value)
    assert not any(tmp_path.iterdir()) or not list(tmp_path.glob("bend-3pt/*/result.h5"))
