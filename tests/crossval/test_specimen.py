"""A bed settled on one engine continues on both from the same specimen, sample by sample.

The specimen is a 1 000-sphere pour of E2's material (reference engine,
restitution 0.06 so LIGGGHTS takes it).  Its final positions, velocities and
angular velocities start a continuation of 100 steps, every step saved, on
LIGGGHTS (1 rank) and on the reference engine (1 and 2 threads).  Contact
history does not travel with a specimen (LIGGGHTS' read_data cannot take
it): both engines start the continuation with zero tangential and rolling
history.  Measured (docs/reports/specimens.md): LIGGGHTS vs reference at step 100:
force 6.6e-9, velocity 4.2e-9, position 1.3e-14 of their largest values;
reference 2 vs 1 threads: 2e-12, 9e-12, 6e-17.
"""

import numpy as np
import pytest
from helpers import run_on

from demwf import Result, experiments
from demwf.engines import RunOptions
from demwf.workflows import runs


@pytest.fixture(scope="module")
def specimen(tmp_path_factory):
    exp = experiments.get("pour")
    p = exp.resolve({"n": "1000", "width": "2e-3", "depth": "1e-3", "restitution": "0.06", "t_form": "0.05",
                     "t_settle": "0.05", "form_gravity": "1", "t_relax": "0"})
    out = runs.run_experiment(exp, p, engine="reference", root=tmp_path_factory.mktemp("runs"),
                              options=RunOptions(progress=False))
    return out


def test_continuation_on_both_engines(specimen, tmp_path):
    assert specimen.summary["kinetic_energy"] < 1e-12  # settled
    exp = experiments.get("pour")
    q = exp.resolve({"specimen": str(specimen.path), "restitution": "0.06", "t_form": "0", "t_relax": "0", "t_settle": "1e-4",
                     "output_every": "1", "particles_every": "1"})
    scene = runs.build(exp, q)
    final = Result(specimen.path).final
    assert np.array_equal(scene.particles.position, final["position"])
    assert np.array_equal(scene.particles.velocity, final["velocity"])
    lig = run_on("liggghts", scene, tmp_path / "lig")
    ref1 = run_on("reference", scene, tmp_path / "ref1", threads=1)
    ref2 = run_on("reference", scene, tmp_path / "ref2", threads=2)
    assert lig.n_frames == ref1.n_frames == 101
    for q in ("position", "velocity", "omega", "force"):
        a, b, c = lig.trajectory(q), ref1.trajectory(q), ref2.trajectory(q)
        scale = np.abs(b).max()
        across = np.abs(a - b).max() / scale
        threads = np.abs(c - b).max() / scale
        assert across < 1e-6, (q, across)
        assert threads < 1e-6, (q, threads)
