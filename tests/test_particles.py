"""Particle tables: vectorised validation with one-line errors, content hashing, sources, user scene files."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from demwf import InputError, Scene
from demwf.physics.contacts import count_contacts
from demwf.scene.particles import ParticleTable
from demwf.specimens.recipes import lattice, loose_column
from demwf.specimens.sources import load_scene, scene_from_dict

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "cylinder_press.toml"


def table(n=5, **over):
    cols = {"id": np.arange(1, n + 1), "type": np.ones(n, int), "radius": np.full(n, 1e-4),
            "position": np.column_stack([np.arange(n) * 3e-4, np.zeros(n), np.full(n, 1e-4)])}
    cols.update(over)
    return cols


def bad(col, k, value):
    c = table()
    a = np.array(c[col], dtype=float if col != "id" else np.int64)
    a[k] = value
    c[col] = a
    return c


@pytest.mark.parametrize("cols, words", [
    (bad("radius", 2, -1e-6), ["particles row 2 (id 3)", "radius = -1e-06", "(0, inf) m"]),
    (bad("radius", 0, 0.0), ["particles row 0 (id 1)", "radius = 0", "(0, inf) m"]),
    (bad("radius", 4, np.nan), ["particles row 4 (id 5)", "radius = nan", "no NaN or inf"]),
    (table(position=np.array([[0, 0, 1e-4], [1, np.inf, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]], float)),
     ["particles row 1 (id 2)", "position = (1, inf, 0)", "no NaN or inf"]),
    (bad("id", 3, 2), ["particles row 3 (id 2)", "duplicate of row 1", "unique"]),
    (bad("id", 1, 0), ["particles row 1 (id 0)", "id = 0", "[1, inf)"]),
    (bad("type", 1, 0), ["particles row 1 (id 2)", "type = 0", "[1, number of materials]"]),
    (table(velocity=np.zeros((4, 3))), ["particles.velocity", "shape (4, 3), expected (5, 3)"]),
    (table(group=["free", "free", "9bad", "free", "free"]), ["particles.group: row 2", "'9bad'"]),
])
def test_bad_table_one_line_error(cols, words):
    with pytest.raises(InputError) as exc:
        ParticleTable(**cols)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg


def _scene(particles, periodic=(False, False, False), ntypes=1):
    mats = [{"shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0}] * ntypes
    m = [[0.5] * ntypes] * ntypes
    return Scene.from_dict({"name": "t", "experiment": "user", "materials": mats, "particles": particles,
                            "interactions": {"restitution": m, "friction": m},
                            "box": {"lo": [-1e-3, -1e-3, 0.0], "hi": [2e-3, 1e-3, 1e-3], "periodic": list(periodic)},
                            "timestep": {"value": 1e-7}, "stages": [{"name": "s", "steps": 10}]})


def test_scene_checks_box_and_types():
    c = table()
    c["position"] = c["position"].copy()
    c["position"][3, 0] = 5e-3
    with pytest.raises(InputError, match=r"^particles row 3 \(id 4\): position.x = 0.005 m: allowed range "
                                         r"\[-0.001, 0.002\] \(inside the non-periodic box side\)$"):
        _scene(ParticleTable(**c))
    assert _scene(ParticleTable(**c), periodic=(True, False, False)).n_particles == 5  # periodic: wrapped later
    c = table()
    c["type"] = np.array([1, 1, 2, 1, 1])
    with pytest.raises(InputError, match=r"^particles row 2 \(id 3\): type = 2: allowed range \[1, 1\]"):
        _scene(ParticleTable(**c))


def test_hash_by_content_and_canonical_order():
    a = ParticleTable(**table())
    c = table()
    order = np.array([3, 0, 4, 1, 2])
    b = ParticleTable(**{k: np.asarray(v)[order] for k, v in c.items()})
    assert a == b and a.digest() == b.digest()  # rows are kept sorted by id
    c["position"] = c["position"].copy()
    c["position"][2, 1] += 1e-15
    assert ParticleTable(**c).digest() != a.digest()
    assert _scene(a).digest() != _scene(ParticleTable(**c)).digest()
    with pytest.raises(AttributeError):
        a.radius = np.zeros(5)
    with pytest.raises(ValueError):
        a.radius[0] = 1.0  # read-only arrays


def test_validation_is_vectorised():
    n = 200_000
    cols = table(n)
    t0 = time.perf_counter()
    t = ParticleTable(**cols)
    t.digest()
    assert time.perf_counter() - t0 < 2.0  # measured 0.05 s


def test_csv_and_hdf5_sources(tmp_path):
    t = lattice(3, 2, 2, 1e-4, origin=(0.0, 0.0, 1e-4))
    t.to_csv(tmp_path / "bed.csv")
    t.save(tmp_path / "bed.h5")
    for name in ("bed.csv", "bed.h5"):
        s = scene_from_dict(dict(_scene(t).header(), particles={"file": name}), base=tmp_path)
        assert s.particles == t
    (tmp_path / "broken.csv").write_text("id,radius,x,y,z\n1,1e-4,0,0,1e-4\n2,-1e-4,3e-4,0,1e-4\n")
    with pytest.raises(InputError, match=r"particles row 1 \(id 2\): radius = -0.0001"):
        scene_from_dict(dict(_scene(t).header(), particles={"file": "broken.csv"}), base=tmp_path)
    (tmp_path / "nan.csv").write_text("id,radius,x,y,z\n1,1e-4,0,zero,1e-4\n")
    with pytest.raises(InputError, match=r"row 1 column y: not a finite number \('zero'\)"):
        ParticleTable.load(tmp_path / "nan.csv")
    with pytest.raises(InputError, match="no such file"):
        scene_from_dict(dict(_scene(t).header(), particles={"file": "missing.csv"}), base=tmp_path)


def test_recipes():
    t = lattice(4, 3, 2, 1e-4, spacing=2.1e-4, origin=(1e-4, 1e-4, 1e-4))
    assert len(t) == 24 and count_contacts(t.position, t.radius, (0, 0, 0), (1, 1, 1), (False,) * 3) == 0
    touching = lattice(4, 3, 2, 1e-4, spacing=1.99e-4)
    assert count_contacts(touching.position, touching.radius, (0, 0, 0), (1, 1, 1), (False,) * 3) == 3 * 3 * 2 + 4 * 2 * 2 + 4 * 3
    t0 = time.perf_counter()
    col = loose_column(20000, 1e-4, (0, 0, 0), (3e-3, 1e-3, 0.5), fill=0.25, seed=3, periodic=(True, True, False))
    assert time.perf_counter() - t0 < 5.0  # O(N log N): measured 0.1 s
    assert count_contacts(col.position, col.radius, (0, 0, 0), (3e-3, 1e-3, 0.5), (True, True, False)) == 0
    height = col.position[:, 2].max() + 1e-4
    fill = len(col) * 4 / 3 * np.pi * 1e-12 / (3e-3 * 1e-3 * height)
    assert 0.15 < fill < 0.26  # the grid spacing is rounded to fit the periodic width (measured 0.18)
    other = loose_column(20000, 1e-4, (0, 0, 0), (3e-3, 1e-3, 0.5), fill=0.25, seed=4, periodic=(True, True, False))
    assert other.digest() != col.digest()
    with pytest.raises(InputError, match=r"particles.fill = 0.6: allowed range \[1e-06, 0.45\]"):
        loose_column(10, 1e-4, (0, 0, 0), (1e-3, 1e-3, 1e-3), fill=0.6)


def demwf(args, cwd):
    return subprocess.run([sys.executable, "-m", "demwf.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env=dict(os.environ))


def snapshot(root):
    return sorted((str(p.relative_to(root)), p.stat().st_mtime_ns) for p in root.rglob("*") if p.is_file()) \
        if root.exists() else []


def test_user_scene_file_runs_and_bad_tables_touch_nothing(tmp_path):
    sets = {"stages.0.steps": "2500", "stages.1.steps": "10", "stages.2.steps": "200"}
    p = demwf(["run", str(EXAMPLE), "--engine", "reference", *[a for k, v in sets.items() for a in ("--set", f"{k}={v}")],
               "--runs", str(tmp_path / "runs"), "--json"], tmp_path)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    run = Path(s["run_dir"])
    assert s["n_particles"] == 240 and s["steps"] == 2710 and s["tool_max_force"] > 1e-3
    for f in ("scene.json", "particles.h5", "result.h5", "summary.json"):
        assert (run / f).exists()
    assert load_scene(run) == load_scene(EXAMPLE, sets)
    before = snapshot(tmp_path / "runs")
    text = EXAMPLE.read_text()
    cases = {
        "radius = -1": ("radius = 1e-4", "radius = -1e-4", "particles.radius = -0.0001: allowed range (0, inf) m"),
        "unknown recipe": ('recipe = "lattice"', 'recipe = "hexagonal"', "particles.recipe = 'hexagonal': allowed "
                                                                         "values lattice, loose_column"),
        "outside box": ("origin = [1e-4, 1e-4, 1e-4]", "origin = [1e-4, 1e-4, -1e-3]",
                        "particles row 0 (id 1): position.z = -0.001 m: allowed range [0, 0.0026]"),
        "unknown field": ("nz = 4", "nz = 4\nnw = 1", "particles: unknown parameter 'nw' of recipe lattice"),
        "mesh leaves box": ("radius = 8e-4", "radius = 1.1e-3", "walls[tool]: its mesh reaches"),
    }
    for name, (a, b, words) in cases.items():
        f = tmp_path / f"{name.replace(' ', '_')}.toml"
        assert a in text, name
        f.write_text(text.replace(a, b))
        p = demwf(["run", str(f), "--runs", str(tmp_path / "runs")], tmp_path)
        assert p.returncode == 2, (name, p.stderr)
        lines = p.stderr.strip().splitlines()
        assert len(lines) == 1 and words in lines[0], (name, lines)
        assert snapshot(tmp_path / "runs") == before, name


def test_generate_deck_does_not_grow_with_n(tmp_path):
    """The deck holds no per-particle line: 1 000 and 50 000 particles give decks of the same length."""
    from demwf.specimens import beds
    from demwf.workflows import runs

    decks = {}
    for n in (1000, 50000):
        out = tmp_path / f"deck{n}"
        runs.generate(beds.press(n), out)
        decks[n] = (out / "deck.in").read_text().splitlines()
        assert (out / "meshes" / "tool.stl").exists() and (out / "particles.h5").exists()
        assert len((out / "data.txt").read_text().splitlines()) > 2 * n
    assert len(decks[1000]) == len(decks[50000])
    assert abs(sum(map(len, decks[1000])) - sum(map(len, decks[50000]))) < 200  # a few digits of box and tool
    p = demwf(["generate", str(EXAMPLE), "-o", str(tmp_path / "example")], tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "example" / "deck.in").exists()
