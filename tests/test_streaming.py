"""Results stream to disk: memory does not grow with the number of frames; one frame is read at a time.

Each run is a fresh process (peak memory is its own): a 10 000-sphere lattice
bed, every step saved as a particle frame, for 10 and for 1 000 steps.
Peak resident memory of the 1 000-frame run must stay below twice that of
the 10-frame one, for demwf's process and for LIGGGHTS'.  Measured
(docs/reports/specimens.md): reference engine 1.14x; LIGGGHTS engine 1.40x for
demwf's process (a one-time HDF5 cache: 116 MB at 1 000 frames, 119 MB at
3 000) and 1.00x for LIGGGHTS'.
"""

import json
import shutil
import subprocess
import sys

import numpy as np

from demwf import Result

WORKER = """
import json, resource, sys
from demwf.specimens import beds
from demwf.workflows import runs
from demwf.engines import RunOptions
engine, steps, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
scene = beds.lattice(10000, steps=steps)
scene = scene.replace(output={"every": steps, "particles_every": 1})
res = runs.execute(scene, engine, out, RunOptions(progress=False))
print(json.dumps({"frames": res.n_frames, "self": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
                  "children": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}))
"""


def _peak(engine, steps, out):
    out.mkdir()
    p = subprocess.run([sys.executable, "-c", WORKER, engine, str(steps), str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_memory_does_not_grow_with_frames(tmp_path):
    for engine in ("reference", "liggghts"):
        few = _peak(engine, 10, tmp_path / f"{engine}-10")
        many = _peak(engine, 1000, tmp_path / f"{engine}-1000")
        assert few["frames"] == 11 and many["frames"] == 1001
        assert many["self"] < 2 * few["self"], (engine, few, many)
        if engine == "liggghts":
            assert many["children"] < 2 * few["children"], (few, many)
        res = Result(tmp_path / f"{engine}-1000")
        fr = res.frame(500)  # one frame, read alone
        assert fr["step"] == 500 and fr["position"].shape == (res.attrs["n_particles"], 3)
        assert np.isfinite(fr["force"]).all()
        assert not list((tmp_path / f"{engine}-1000").glob("frames/*.bin"))  # dumps deleted once copied
        shutil.rmtree(tmp_path / f"{engine}-1000")  # 1.06 GB: do not leave it to pytest's kept temporary dirs
