"""The E4 beam specimen on the reference engine (a small beam), and what is refused before anything runs."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from demwf import InputError, experiments
from demwf.engines import RunOptions
from demwf.physics import analytic, stability
from demwf.results.result import Result
from demwf.specimens.beams import E4, STABLE_RMS_SPEED, rigid_split
from demwf.workflows import runs

OPTS = RunOptions(progress=False)


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    root = tmp_path_factory.mktemp("runs")
    exp = experiments.get("form-beam")
    out = runs.run_experiment(exp, exp.resolve({"n": "100", "width": "6e-6", "height": "6e-6"}), engine="reference",
                              root=root, options=OPTS)
    return root, out


def test_beam_is_formed_at_the_cohesive_equilibrium(beam):
    """Every contact of the quenched beam sits near the analytic equilibrium overlap of Hertz + sjkr2 at 1e10 J/m^3
    (0.284 um for r = 1 um), the beam is at rest, and its size follows from the box."""
    _, out = beam
    s = out.summary
    assert s["n_particles"] == 100
    assert s["mean_overlap"] == pytest.approx(s["equilibrium_overlap"], rel=0.03)  # measured -1.0 %
    assert s["equilibrium_overlap"] == pytest.approx(2.842e-7, rel=1e-3)
    assert s["kinetic_energy"] < 1e-14 and s["coordination"] > 6.0
    assert s["stable"] and s["rms_speed"] < 1e-6  # the drag's terminal speed under gravity: g m/c = 9.8e-8 m/s
    assert 5e-6 < s["beam_width"] < 7e-6 and 5e-6 < s["beam_height"] < 7e-6
    assert s["beam_height_second_moment"] < s["beam_height"]


def test_liggghts_forms_the_same_beam_shifted(beam, tmp_path):
    """LIGGGHTS 3.8.0 refuses meshes spanning less than 1e-4 m; demwf runs micrometre scenes there moved by an
    offset along x and moves the results back.  The LIGGGHTS beam sits at the same cohesive equilibrium and has
    the reference beam's size.  The forming is chaotic: round-off alone changes the beam (widths of 6.26 um with the
    scalar contact loop, 6.32 and 6.83 um with the block sweep as loaded from the compile cache and as compiled
    afresh, LIGGGHTS 6.20 um; lengths 21.3-22.7 um; at the stable step coordination 6.68 on LIGGGHTS against
    6.68 and 7.16 on the reference engine, loaded from the cache and compiled afresh), so the sizes agree to
    the spread of a three-sphere-wide beam, not to round-off."""
    root, ref = beam
    exp = experiments.get("form-beam")
    lig = runs.run_experiment(exp, exp.resolve({"n": "100", "width": "6e-6", "height": "6e-6"}), engine="liggghts",
                              root=tmp_path, options=OPTS)
    a, b = ref.summary, lig.summary
    assert b["mean_overlap"] == pytest.approx(b["equilibrium_overlap"], rel=0.03)
    for k, tol in (("beam_length", 0.1), ("beam_width", 0.12), ("beam_height", 0.12), ("coordination", 0.1)):
        assert b[k] == pytest.approx(a[k], rel=tol), k
    res = Result(lig.path)
    assert res.final["position"][:, 0].min() > 0 and res.final["position"][:, 0].max() < 3e-5  # moved back
    assert res.wall("end")["position"][0, 0] == 0.0


def test_bend_refuses_a_span_longer_than_the_beam(beam):
    root, out = beam
    before = sorted(os.listdir(root))
    bend = experiments.get("bend-3pt")
    with pytest.raises(InputError, match=r"span = 4e-05 m: the beam is 2\.\d+e-05 m long; allowed range"):
        runs.run_experiment(bend, bend.resolve({"specimen": str(out.path), "span": "4e-5"}), engine="reference",
                            root=root, options=OPTS)
    assert sorted(os.listdir(root)) == before


def test_beam_is_seated_on_both_supports(beam):
    """bend-3pt lowers and turns the beam until it touches both supports (zero gap to 1e-15 m) and starts the
    indenter `gap` above it."""
    _, out = beam
    bend = experiments.get("bend-3pt")
    scene = runs.build(bend, bend.resolve({"specimen": str(out.path), "span": "1.4e-5"}))
    x, r = scene.particles.position, scene.particles.radius
    gaps = {w.name: float((np.hypot(x[:, 0] - w.point[0], x[:, 2] - w.point[2]) - w.radius - r).min())
            for w in scene.walls}
    assert abs(gaps["support_left"]) < 1e-15 and abs(gaps["support_right"]) < 1e-15
    assert 0.0 < gaps["indenter"] <= 5e-9 * (1 + 1e-9)
    # a vertical clearance of 5 nm: the indenter would touch the beam after moving down exactly `gap`
    ind = next(w for w in scene.walls if w.name == "indenter")
    u = np.abs(x[:, 0] - ind.point[0])
    under = u < ind.radius + r
    touch = x[under, 2] + np.sqrt((ind.radius + r[under]) ** 2 - u[under] ** 2)
    assert abs((ind.point[2] - touch.max()) - 5e-9) < 1e-15
    assert Result(out.path).final["position"].shape == (100, 3)
    assert scene.contact.rolling == "epsd2"  # not the source's cdt, whose strength depends on the step
    other = runs.build(bend, bend.resolve({"specimen": str(out.path), "span": "1.4e-5", "rolling": "cdt"}))
    assert other.contact.rolling == "cdt" and other.interactions.rolling_friction == scene.interactions.rolling_friction


def _settle_rms(spec, dt, tmp_path, engine="reference"):
    """rms speed [m/s] of the beam's deformation (its rigid motion split off) on the supports after 1 us at the
    time step dt [s], under the settling drag."""
    bend = experiments.get("bend-3pt")
    sc = runs.build(bend, bend.resolve({"specimen": str(spec), "span": "1.4e-5", "dt": str(dt), "depth": "1e-9"}))
    st = sc.stages[0].model_dump(mode="json")
    n = int(round(1e-6 / dt))
    st.update(steps=n, output_every=n, particles_every="end")
    d = tmp_path / f"{engine}-{dt:g}"
    d.mkdir()
    res = runs.execute(sc.replace(stages=[st]), engine, d, OPTS)
    return rigid_split(res.final["position"], res.final["velocity"], res.particles["mass"])["deformation_rms_speed"]


def test_unstable_step_is_found_by_the_linearised_beam(beam, tmp_path):
    """The time-step limit of the formed beam from its linearised contacts (demwf.physics.stability: Hertz and Mindlin
    at the actual overlap of 0.28 r, rotations, the contact damping of the stiffest modes) is 0.11 T_R, far
    below the Rayleigh rule's 0.3 T_R (the source's step).  The engine agrees: started at rest under the
    settling drag, the beam's deformation stays below the stable bound at 0.8 times the limit and heats up at
    1.35 times it (measured on this beam as loaded from the compile cache: at rest at 1.1 times, 6e-3 m/s at
    1.3 times: the estimate errs on the safe side by up to 30 %; as compiled afresh the beam differs by
    round-off and keeps a steady 5-8e-5 m/s rms at 0.6-0.8 times, not growing, and heats at 1.35 times)."""
    _, out = beam
    f = Result(out.path).final
    E = analytic.youngs_from_shear(E4["shear_modulus"], E4["poisson"])
    s = stability.critical_step(f["position"], Result(out.path).particles["radius"], E4["density"], E,
                                E4["poisson"], E4["gamma_ramp"][-1], "sjkr2", E4["restitution"])
    assert 0.09 < s["dt_damped_over_rayleigh"] < 0.14 and s["dt_damped"] < 0.5 * E4["dt_source"]
    assert E4["dt"] < 0.8 * s["dt_damped"]
    cold = _settle_rms(out.path, 0.8 * s["dt_damped"], tmp_path)
    hot = _settle_rms(out.path, 1.35 * s["dt_damped"], tmp_path)
    assert cold < STABLE_RMS_SPEED < hot and hot > 10 * cold


STRIP = Path(__file__).resolve().parent / "data" / "strip"


@pytest.fixture(scope="module")
def strip(tmp_path_factory):
    """A 100-sphere beam periodic along y (6 um period, 6.5 um high, 17.7 um long), formed on the reference engine
    and stored (tests/data/README.md): its forming is chaotic under round-off (chord moduli of 0.97 and 5.15 GPa
    from two compilations of the same code), so the bend comparison reads one stored beam."""
    return tmp_path_factory.mktemp("strip"), STRIP


def test_strip_bends_alike_on_both_engines(strip):
    """The same periodic strip, bent on both engines (span 12 um, the default 20 mm/s, 60 nm of indenter travel,
    epsd2 rolling resistance): the chord modulus (ISO 178) from the beam's own deflection agrees within 5 %
    (measured: LIGGGHTS -0.34 % against the reference engine; -0.33 % at 5 mm/s), the one from the indenter's
    travel within 10 % (+7.5 %; +7.6 % at 5 mm/s: it holds the
    contact under the indenter, a 1 deg mesh on LIGGGHTS whose edges double-count, docs/reports/tools.md, and the
    exact cylinder on the reference engine; with cdt it was +4.3 %); both runs are stable and the strip stays on
    its supports."""
    root, spec = strip
    formed = json.loads((spec / "summary.json").read_text())
    assert formed["stable"] and formed["beam_width"] == pytest.approx(6e-6)
    bend = experiments.get("bend-3pt")
    p = bend.resolve({"specimen": str(spec), "span": "1.2e-5", "depth": "6e-8", "unload_speed": "1e-2",
                      "dt": "6e-11"})  # the step of the measured figures above (the default is 3e-11 s)
    ref = runs.run_experiment(bend, p, engine="reference", root=root, options=OPTS).summary
    lig = runs.run_experiment(bend, p, engine="liggghts", root=root, options=OPTS).summary
    for s in (ref, lig):
        assert s["stable"] and s["beam_stayed"] and s["beam_shift"] < 1e-6
        assert s["settle_rms_speed"] < 1e-6 and s["beam_width"] == pytest.approx(6e-6)
        for k in ("flexural_modulus", "flexural_modulus_timoshenko", "flexural_modulus_chord",
                  "flexural_modulus_chord_indenter", "flexural_yield", "first_drop_deflection",
                  "load_drops", "failure_side", "residual_deflection", "beam_height", "span", "n_particles",
                  "drop_mechanisms", "first_drop_mechanism", "flexural_strength", "flexural_stress_conventional",
                  "strength_in_test", "conventional_deflection", "failure_travel", "failure_deflection",
                  "failure_stress"):
            assert k in s, k
        assert math.isnan(s["failure_time"]) == math.isnan(s["failure_travel"])  # where failure starts, on the records
        assert 1e9 < s["flexural_modulus_chord"] < 5e9
        shares = [s[f"travel_share_{m}"] for m in ("bending", "supports", "indenter")]
        assert sum(shares) == pytest.approx(1.0, rel=1e-9) and shares[0] > 0.3  # the span carries a third at least
    assert lig["flexural_modulus_chord"] == pytest.approx(ref["flexural_modulus_chord"], rel=0.05)
    assert lig["flexural_modulus_chord_indenter"] == pytest.approx(ref["flexural_modulus_chord_indenter"], rel=0.10)


def test_the_source_time_step_is_reported_unstable(tmp_path):
    """Formed at the source's 2.22e-10 s, the beam is hot after the quench and the summary says so."""
    exp = experiments.get("form-beam")
    s = runs.run_experiment(exp, exp.resolve({"n": "100", "width": "6e-6", "height": "6e-6",
                                              "dt": str(E4["dt_source"])}), engine="reference", root=tmp_path,
                            options=OPTS).summary
    assert not s["stable"] and s["deformation_rms_speed"] > 10 * STABLE_RMS_SPEED
    assert "unstable" in s["warning"] and "6e-11" in s["warning"]


def test_a_finer_beam_is_the_same_beam_scaled(beam, tmp_path):
    """The resolution knob (docs/reports/sweeps.md): spheres of half the radius in half the box (100 spheres again)
    sit at half the overlap, at the same fraction of the Rayleigh step, and pack alike: Hertz and sjkr2 forces
    both scale as r^2 at a fixed overlap ratio, so the beam's stresses and moduli do not depend on the radius."""
    _, coarse = beam
    exp = experiments.get("form-beam")
    p = exp.resolve({"n": "100", "width": "3e-6", "height": "3e-6", "radius": "5e-7"})
    fine = runs.run_experiment(exp, p, engine="reference", root=tmp_path, options=OPTS)
    a, b = coarse.summary, fine.summary
    assert Result(fine.path).scene.dt == pytest.approx(0.5 * E4["dt"], rel=1e-12)
    assert b["equilibrium_overlap"] == pytest.approx(0.5 * a["equilibrium_overlap"], rel=1e-9)
    assert b["mean_overlap"] == pytest.approx(b["equilibrium_overlap"], rel=0.03)
    assert b["stable"] and abs(b["packing_fraction"] - a["packing_fraction"]) < 0.03
    assert abs(b["coordination"] - a["coordination"]) < 0.5
    n = experiments.get("form-beam").resolve({"radius": "5e-7"})
    assert len(runs.build(exp, n).particles.id) == 8 * 730  # the default count fills the same box


def test_bend_forms_a_finer_beam_of_the_same_section():
    """bend-3pt's radius asks form-beam for the preset's section at (1 um / r)^3 the spheres, formed at a step in
    proportion to r (a resolution knob: docs/reports/sweeps.md); at 1 um the request is the one of the stored beams."""
    exp = experiments.get("bend-3pt")
    asked = []

    def run(name, p, engine):
        asked.append((name, p, engine))
        return type("Out", (), {"path": "beam"})()

    for r in ("1e-6", "5e-7"):
        exp.prepare(exp.resolve({"radius": r}), run)
    (_, a, _), (_, b, _) = asked
    assert (a["n"], a["radius"], a.get("dt")) == (365, 1e-6, None)  # formed at form-beam's own step
    assert (b["n"], b["width"], b["radius"]) == (8 * 365, a["width"], 5e-7)
    fb = experiments.get("form-beam")
    assert fb.build_scene(fb.resolve(b)).dt == pytest.approx(0.5 * E4["dt"], rel=1e-12)


def test_locked_rotation_stiffens_the_strip_alike_on_both_engines(strip):
    """``rotation = locked`` (issue 27's limited rotation at its limit): the spheres only translate, on both
    engines (LIGGGHTS: fix nve).  On the stored strip, as above: the chord modulus rises from 3.77 to 4.86 GPa
    (+29 %) on the reference engine; LIGGGHTS gives 4.74 GPa (-2.5 %).  No sphere ever turns."""
    from demwf.results.result import open_run

    root, spec = strip
    bend = experiments.get("bend-3pt")
    sets = {"specimen": str(spec), "span": "1.2e-5", "depth": "6e-8", "unload_speed": "1e-2", "dt": "6e-11"}
    free = runs.run_experiment(bend, bend.resolve(sets), engine="reference", root=root, options=OPTS).summary
    p = bend.resolve(dict(sets, rotation="locked"))
    ref = runs.run_experiment(bend, p, engine="reference", root=root, options=OPTS)
    lig = runs.run_experiment(bend, p, engine="liggghts", root=root, options=OPTS)
    deck = next(lig.path.glob("*.in")).read_text()
    assert "nve/sphere" not in deck and " nve" in deck
    res = open_run(ref.path)
    assert (res.final["omega"] == 0).all()
    for s in (ref.summary, lig.summary):
        assert s["stable"] and s["beam_stayed"]
        assert s["flexural_modulus_chord"] > 1.15 * free["flexural_modulus_chord"]
    assert lig.summary["flexural_modulus_chord"] == pytest.approx(ref.summary["flexural_modulus_chord"], rel=0.05)
