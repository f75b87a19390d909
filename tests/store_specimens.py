"""Form the specimens kept as test data in tests/data/ (see tests/data/README.md) and store them compactly.

A formed beam depends on round-off (its forming is chaotic), so tests that bend one read a stored beam rather than
forming it afresh; this script is their documented origin.  Run: ``python tests/store_specimens.py``.
"""

import json
import sys
import tempfile
from pathlib import Path

import h5py

from demwf import experiments
from demwf.engines import RunOptions
from demwf.workflows import runs

HERE = Path(__file__).resolve().parent
SPECIMENS = {  # name in tests/data -> (experiment, parameters, engine)
    "strip": ("form-beam", {"n": "100", "width": "6e-6", "height": "6e-6", "periodic_width": "true"}, "reference"),
}


def compact_copy(src: Path, dst: Path) -> None:
    """Copy the result file ``src`` to ``dst`` with every dataset gzip-compressed (the streamed file keeps
    over-allocated chunks; the copy is a quarter of its size) and every attribute kept."""
    with h5py.File(src, "r") as a, h5py.File(dst, "w") as b:
        b.attrs.update(dict(a.attrs))

        def copy(name, obj):
            if isinstance(obj, h5py.Group):
                b.require_group(name).attrs.update(dict(obj.attrs))
            else:
                b.create_dataset(name, data=obj[()], compression="gzip", shuffle=True).attrs.update(dict(obj.attrs))

        a.visititems(copy)


def main(names) -> None:
    for name in names or SPECIMENS:
        exp_name, params, engine = SPECIMENS[name]
        exp = experiments.get(exp_name)
        with tempfile.TemporaryDirectory() as root:
            out = runs.run_experiment(exp, exp.resolve(params), engine=engine, root=Path(root),
                                      options=RunOptions(progress=False))
            dst = HERE / "data" / name
            dst.mkdir(exist_ok=True)
            compact_copy(Path(out.path) / "result.h5", dst / "result.h5")
            summary = json.loads((Path(out.path) / "summary.json").read_text())
            summary.pop("run_dir")  # a temporary directory, gone
            (dst / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
        print("wrote", dst)


if __name__ == "__main__":
    main(sys.argv[1:])
