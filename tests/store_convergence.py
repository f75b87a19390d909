"""Make the convergence records that ship with demwf (demwf/workflows/convergence/, read by ``demwf run
--accuracy``): each is a ``demwf chart speed-accuracy NAME --knob K=... --record`` at the defaults, on the engine
named.  This script is their documented origin; run it with ``python tests/store_convergence.py [NAME ...]`` (a
few minutes on 2 cores) and commit the JSON files with the date and host they record.
"""

import shutil
import tempfile
from pathlib import Path

from demwf.engines import RunOptions
from demwf.workflows import charts

OUT = Path(__file__).resolve().parents[1] / "demwf" / "workflows" / "convergence"
DT = "0.02,0.05,0.1,0.2,0.3,0.5,1"
RECORDS = [  # (experiment, knob, values, engine, fixed)
    ("pair-tensile", "velocity", "1e-6,1e-5,1e-4,3e-4,1e-3,3e-3,1e-2,3e-2", "reference", {}),
    ("pair-tensile", "dt_fraction", DT, "reference", {}),
    ("pair-shear", "velocity", "1e-6,1e-5,1e-4,3e-4,1e-3,3e-3,1e-2,3e-2", "reference", {}),
    ("pair-shear", "dt_fraction", DT, "reference", {}),
    ("impact", "dt_fraction", DT, "reference", {}),
    ("impact", "dt_fraction", DT, "liggghts", {}),
]


def main(only=()):
    OUT.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "runs"
        for name, knob, values, engine, fixed in RECORDS:
            if only and name not in only:
                continue
            out = charts.speed_accuracy(name, knob, values.split(","), [engine], fixed=fixed, root=root,
                                        out_dir=Path(tmp) / "charts", options=RunOptions(progress=False, threads=1),
                                        record=True)
            for f in out["records"]:
                shutil.copy(f, OUT / f.name)
                print(OUT / f.name, {k: round(v, 3) for k, v in out["orders"].items()})


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])  # names of experiments: only their records
