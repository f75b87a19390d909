"""The run hashes of one run per experiment and engine, pinned.

A run's hash names its directory (``runs/<experiment>/<hash>``): it covers the scene (header and particle
table), the engine, the options that change its numbers and the analysis settings.  A change of code that
changes any of them would orphan every stored run and specimen, so these hashes are pinned here.  They were
computed before the redesign of issue 26 (layered packages) moved any code, and the moved code must give them
unchanged.  A scene changed on purpose gets a new pin, with the old one and the reason beside it.  The
specimens the bulk experiments need are deterministic: the stored strip of tests/data (bend-3pt) and a lattice bed
run for zero steps (its final state is its initial state, bit for bit, on any machine).
"""

from pathlib import Path

import pytest

from demwf import experiments
from demwf.engines import RunOptions
from demwf.engines import get as engine
from demwf.specimens.beds import lattice
from demwf.workflows import runs

ROOT = Path(__file__).resolve().parents[1]

STRIP = str(ROOT / "tests" / "data" / "strip")

#: (experiment, overrides, engine) -> hash; "BED" stands for the zero-step lattice bed
PINNED = {
    ("pair-tensile", (), "reference"): "04b403277c8b23fd",
    ("pair-tensile", (), "liggghts"): "ec64f084aba3c21f",
    ("pair-tensile", (("clamps", "four"),), "reference"): "3fc0a3b3b39c1be9",
    ("pair-shear", (), "reference"): "5bac97fc1def4649",
    ("pair-shear", (), "liggghts"): "5b78c5ae5604b5a2",
    ("impact", (), "reference"): "134e6a6df5bf2f62",
    ("impact", (), "liggghts"): "32fdde050b81b061",
    # were 1fa0ea2835a7f1a9 and 000c64d8f18179da (now the hashes of --set form_gravity=1 --set t_form=0.27
    # --set t_relax=0 --set t_settle=0.04): the pour forms under 4 g and steps down to 1 g (issue 30, item 3)
    ("pour", (), "reference"): "1740da19ad39b88f",
    ("pour", (), "liggghts"): "2bb5910d018ae08d",
    ("flatten-bed", (("specimen", "BED"),), "reference"): "4eccf9de65419434",
    # were a7d8470dfc768e92 and c4edc4d03fa61496: indent-bed's default step is 5e-7 s, not the source's 1e-6 s,
    # which is above the bed's damped limit and gave a stiffness 20 % low against 1.25e-7 s (issue 28, item 3)
    ("indent-bed", (("specimen", "BED"),), "reference"): "3acd658fe6a437aa",
    ("indent-bed", (("specimen", "BED"),), "liggghts"): "ba35e062368e8d42",
    ("form-beam", (), "reference"): "2d8889a97b16b67f",
    ("form-beam", (), "liggghts"): "67de04a4cf6eed8c",
    # were 5e43478944a269ad and 214c288f524a930c: bend-3pt unloads at 5 x its speed by default (the unloading took
    # half the steps; the loading is unchanged, the residual deflection moves by -0.23 %: issue 30, item 4)
    ("bend-3pt", (("specimen", STRIP), ("span", "1.4e-5")), "reference"): "4819c57c424830ba",
    ("bend-3pt", (("specimen", STRIP), ("span", "1.4e-5")), "liggghts"): "53472ceba785d167",
    ("pair-bonded", (), "reference"): "dcfa9ffcc60e27ba",
    # was 27cfd65399784288: a harmonic pair no longer holds a spin (no torque acts), so LIGGGHTS runs it (issue 30)
    ("pair-bonded", (("law", "harmonic"),), "liggghts"): "d4e4cf13941c41b6",
    ("beam-bonded", (), "reference"): "002970a84e1910f4",
    # changed on purpose (issue 29, item 7): the lattice's box got a lid, so a sphere thrown off is debris, not
    # a lost atom; before: 28c68c287f54780f and fec299db339cd0b9
    ("lattice-bonded", (), "reference"): "9df5283854fbcb81",
    ("lattice-bonded", (("bond", "harmonic"), ("restitution", "0.1")), "liggghts"): "ebc9713e0a9f869b",
}
#: force-law needs no engine: its hash is that of its parameters
PINNED_COMPUTE = {("force-law", ()): "ddbc5de7574f5aa9"}


@pytest.fixture(scope="module")
def bed(tmp_path_factory):
    """A lattice bed of E2's material after zero steps: a specimen whose final state is exact everywhere."""
    scene = lattice(2700, width=30, steps=0, every=1)
    out = runs.run_scene(scene, "bed", "reference", RunOptions(progress=False), tmp_path_factory.mktemp("bed"))
    return str(out.path)


def digest(name, overrides, eng, bed):
    exp = experiments.get(name)
    params = exp.resolve({k: (bed if v == "BED" else v) for k, v in overrides})
    scene = runs.build(exp, params)
    opts = RunOptions(progress=False, template=exp.template or "base.in.j2",
                      substitute_restitution=0.06 if eng == "liggghts" else None)
    return runs.scene_digest(scene, engine(eng), opts, {k: params[k] for k in exp.analysis_params})


@pytest.mark.parametrize("key", list(PINNED), ids=lambda k: f"{k[0]}-{k[2]}")
def test_run_hash_pinned(key, bed):
    assert digest(*key, bed) == PINNED[key]


def test_compute_hash_pinned():
    import json
    from hashlib import sha256

    for (name, overrides), expected in PINNED_COMPUTE.items():
        exp = experiments.get(name)
        text = json.dumps({"experiment": exp.name, "params": exp.resolve(dict(overrides)), "version": 1},
                          sort_keys=True)
        assert sha256(text.encode()).hexdigest()[:16] == expected
