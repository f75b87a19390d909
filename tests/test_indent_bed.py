"""The indentation experiment end to end on a tiny bed (both engines), its bad input, and `demwf analyse`."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from demwf import InputError, experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

OPTS = RunOptions(progress=False)


@pytest.fixture(scope="module")
def specimen(tmp_path_factory):
    """A 400-sphere flattened bed (pour, then the source's plate), restitution 0.06 so both engines take it."""
    root = tmp_path_factory.mktemp("runs")
    pour = experiments.get("pour")
    po = runs.run_experiment(pour, pour.resolve({"n": "400", "width": "1.6e-3", "depth": "1e-3", "restitution": "0.06",
                                                 "t_form": "0.02", "t_settle": "0.01",
                                                 "form_gravity": "1", "t_relax": "0"}), engine="reference",
                             root=root, options=OPTS)
    fl = experiments.get("flatten-bed")
    fo = runs.run_experiment(fl, fl.resolve({"specimen": str(po.path), "time": "4e-3", "retract_time": "4e-3",
                                             "relax_time": "2e-3"}), engine="reference", root=root, options=OPTS)
    return root, fo


def _indent(root, specimen, engine, **over):
    exp = experiments.get("indent-bed")
    sets = {"specimen": str(specimen.path), "restitution": "0.06", "radius": "3e-4", "depth": "1.5e-4",
            "speed": "4e-3", "unload_speed": "8e-3", "hold": "1e-3", "frames": "8", "fine_unload": "2e-6"}
    sets.update({k: str(v) for k, v in over.items()})
    return runs.run_experiment(exp, exp.resolve(sets), engine=engine, root=root, options=OPTS)


KEYS = ("indentation_stiffness", "elastic_limit_depth", "elastic_limit_force", "indentation_modulus", "tabor_yield",
        "unloading_stiffness", "contact_depth", "indentation_modulus_unloading", "hardness", "contact_half_width",
        "line_contact_modulus", "packing_fraction", "coordination", "n_particles")


@pytest.mark.parametrize("engine", ["reference", "liggghts"])
def test_indentation_runs_on_both_engines(specimen, engine):
    root, spec = specimen
    out = _indent(root, spec, engine)
    s = out.summary
    for k in KEYS:
        assert k in s, k
    # plumbing on a bed of a few layers: the physics is checked on the small preset (docs/reports/indentation.md)
    assert s["n_particles"] == 400 and s["max_force"] > 0 and math.isfinite(s["indentation_stiffness"])
    assert s["elastic_limit_depth_low"] <= s["elastic_limit_depth"] <= s["elastic_limit_depth_high"]
    assert 0 < s["contact_half_width"] < 0.8e-3
    assert s["resolved"] or s["unloading_reason"]  # a number, or the reason why there is none
    for f in ("load_depth.png", "contact_width.png", "cross_section.png"):
        assert (out.path / f).stat().st_size > 0
    if engine == "reference":  # the same specimen, reused: a second run with another speed does not pour again
        before = len(list((root / "pour").iterdir()))
        _indent(root, spec, engine, speed="8e-3")
        assert len(list((root / "pour").iterdir())) == before


def test_source_unloading_is_reported_unresolved(specimen):
    root, spec = specimen
    s = _indent(root, spec, "reference", source_unloading="true").summary
    assert not s["resolved"] and math.isnan(s["unloading_stiffness"])
    assert "too fast" in s["unloading_reason"]


def test_bad_input_one_line(specimen, tmp_path):
    root, spec = specimen
    with pytest.raises(InputError, match=r"radius = 0.001 m: the indenter \(0.002 m wide\) is wider than the periodic "
                                         r"box \(0.0016 m\); allowed range \(0, 0.0008\) m"):
        _indent(root, spec, "reference", radius=1e-3)
    with pytest.raises(InputError, match=r"depth = 0.01 m: the bed is .* m high; allowed range"):
        _indent(root, spec, "reference", depth=1e-2)
    # a specimen of another material: a pour of spheres with another density
    pour = experiments.get("pour")
    other = runs.run_experiment(pour, pour.resolve({"n": "50", "width": "1.6e-3", "depth": "1e-3", "t_form": "1e-3",
                                                    "t_settle": "1e-3", "t_relax": "0", "restitution": "0.06"}), engine="reference",
                                root=tmp_path, options=OPTS)
    import h5py

    with h5py.File(other.path / "result.h5", "a") as h5:  # edit the specimen's recorded scene: density 6000
        h5.attrs["scene"] = h5.attrs["scene"].replace('"density": 4240.0', '"density": 6000.0')
    with pytest.raises(InputError, match=r"specimen = .*: material 1 differs \(E 2.304e\+08 Pa, nu 0.28, rho 6000\)"):
        _indent(root, other, "reference", radius="2e-4", depth="2e-5")


def test_analyse_indentation_cli(tmp_path):
    R, w = 2e-3, 1e-3
    h = np.concatenate([np.linspace(0, 3e-4, 300), np.full(20, 3e-4), np.linspace(3e-4, 2.5e-4, 100)])
    F = np.where(h < 1e-4, 2e4 * h, 2.0 + 5e3 * (h - 1e-4))
    F[:300] = np.where(h[:300] < 1e-4, 2e4 * h[:300], 2.0 + 5e3 * (h[:300] - 1e-4))
    Pmax = F[299]
    F[300:320] = Pmax
    F[320:] = Pmax * ((h[320:] - 2.5e-4) / 5e-5) ** 1.5
    (tmp_path / "curve.csv").write_text("depth,force\n" + "\n".join(f"{float(a)!r},{float(b)!r}" for a, b in zip(h, F)))
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "indentation", str(tmp_path / "curve.csv"),
                        "--radius", str(R), "--width", str(w), "--json"], capture_output=True, text=True,
                       env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["indentation_stiffness"] == pytest.approx(2e4, rel=0.01)
    assert s["elastic_limit_depth"] == pytest.approx(1e-4, rel=0.01)
    assert s["initial_stiffness"] == pytest.approx(2e4, rel=1e-9)  # the first 100 um are the first segment
    assert s["resolved"] and s["unloading_exponent"] == pytest.approx(1.5, rel=0.01)
    assert (tmp_path / "curve-indentation" / "load_depth.png").exists()
    # a LIGGGHTS fix print file: '#' comments, columns by index (step, depth in um, force in mN)
    lines = ["# Fix print output for fix out"] + [f"{k} {float(a) * 1e6!r} {float(b) * 1e3!r}" for k, (a, b) in enumerate(zip(h, F))]
    (tmp_path / "print.txt").write_text("\n".join(lines) + "\n")
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "indentation", str(tmp_path / "print.txt"),
                        "--radius", str(R), "--width", str(w), "--depth-column", "1", "--force-column", "2",
                        "--depth-scale", "1e-6", "--force-scale", "1e-3", "--json"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["indentation_stiffness"] == pytest.approx(2e4, rel=0.01)
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "indentation", str(tmp_path / "print.txt"),
                        "--width", str(w)], capture_output=True, text=True)
    assert p.returncode == 2 and "--radius = None: allowed range (0, inf) m" in p.stderr
    (tmp_path / "bad.csv").write_text("depth,force\n0,0\n1e-6,x\n")
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "analyse", "indentation", str(tmp_path / "bad.csv"),
                        "--radius", str(R), "--width", str(w)], capture_output=True, text=True)
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "not a number" in p.stderr


def test_flatten_end_depth_places_the_plate(specimen):
    """With end_depth the plate's travel ends that far below the bed's 99th-percentile sphere top (E3's plate)."""
    from demwf.specimens.sources import from_run

    _, fo = specimen
    pour_dir = fo.summary["parameters"]["specimen"]
    fl = experiments.get("flatten-bed")
    t = from_run(pour_dir)
    tops = t.position[:, 2] + t.radius
    sc = runs.build(fl, fl.resolve({"specimen": pour_dir, "speed": "0.07", "time": "6e-3", "end_depth": "5e-5"}))
    plate = next(w for w in sc.walls if w.name == "plate")
    travel = 0.07 * sc.stages[0].steps * sc.dt
    assert plate.point[2] - travel == pytest.approx(np.percentile(tops, 99) - 5e-5, rel=1e-12)
    default = runs.build(fl, fl.resolve({"specimen": pour_dir}))
    assert next(w for w in default.walls if w.name == "plate").point[2] == pytest.approx(tops.max(), rel=1e-12)


def test_flatten_step_is_its_own_and_indent_bed_flattens_below_the_unstable_step(specimen):
    """flatten-bed's ``dt`` sets the step and keeps the plate's path; indent-bed asks for PLATE_DT (or its smaller
    dt), because at the source's 1e-6 s the loaded E2 bed goes unstable (docs/reports/specimens.md)."""
    from demwf.experiments import indent_bed

    _, fo = specimen
    pour_dir = fo.summary["parameters"]["specimen"]
    fl = experiments.get("flatten-bed")
    base = runs.build(fl, fl.resolve({"specimen": pour_dir}))
    fine = runs.build(fl, fl.resolve({"specimen": pour_dir, "dt": "1.25e-7"}))
    assert fine.dt == 1.25e-7 and base.dt == 1e-6
    assert [st.steps * fine.dt for st in fine.stages] == pytest.approx([st.steps * base.dt for st in base.stages])
    assert [w.point for w in fine.walls] == [w.point for w in base.walls]
    asked = {}

    def run(name, params, engine):
        asked[name] = params
        return type("Run", (), {"path": f"/runs/{name}"})()

    for dt, plate_dt in ((1e-6, indent_bed.PLATE_DT), (5e-8, 5e-8)):
        p = experiments.get("indent-bed").resolve({"dt": str(dt)})
        indent_bed.prepare(p, run)
        assert asked["pour"]["dt"] == dt and asked["flatten-bed"]["dt"] == plate_dt
    assert indent_bed.PLATE_DT <= 1.25e-7


def test_step_above_the_damped_limit_is_warned(specimen):
    """The bed's contacts with their damping limit the step (E2 small: below the source's 1e-6 s,
    docs/reports/indentation.md); the summary warns above the limit, not under it."""
    from demwf.experiments.indent_bed import _step_check
    from demwf.physics.stability import critical_step

    root, spec = specimen
    exp = experiments.get("indent-bed")
    base = {"specimen": str(spec.path), "restitution": "0.06", "radius": "3e-4", "depth": "1.5e-4"}
    sc = runs.build(exp, exp.resolve(base))
    P, m = sc.particles, sc.materials[0]
    lim = critical_step(P.position, P.radius, m.density, m.E, m.poisson, sc.interactions.cohesion_energy_density[0][0],
                        sc.contact.cohesion, 0.06)["dt_damped"]
    assert _step_check(sc)["dt_limit_damped"] == pytest.approx(lim, rel=1e-9)
    coarse = _step_check(runs.build(exp, exp.resolve({**base, "dt": str(2.0 * lim)})))
    assert "warning" in coarse and coarse["dt_over_limit"] == pytest.approx(2.0)
    fine = _step_check(runs.build(exp, exp.resolve({**base, "dt": str(0.5 * lim)})))
    assert "warning" not in fine and fine["dt_over_limit"] == pytest.approx(0.5)


def test_liggghts_refuses_the_default_restitution_before_making_the_bed(tmp_path):
    """indent-bed on LIGGGHTS at the source's restitution 0.01: one line, and no pour or flattening made first
    (the slow defaults test measured 253 s of specimen before this refusal)."""
    p = subprocess.run([sys.executable, "-m", "demwf.cli", "run", "indent-bed", "--engine", "liggghts", "--runs",
                        str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and "LIGGGHTS 3.8.0 requires 0.05 < e <= 1" in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not [d for d in tmp_path.glob("*/*") if d.is_dir()]
