"""demwf as users install it: a wheel built from the checkout, installed into a fresh virtual environment
outside it, runs from any directory (templates from package data, the Numba engine under demwf_engine).

The installed engine compiles one kernel and caches it in site-packages; the experiment then runs with
NUMBA_DISABLE_JIT=1 (the same engine code as plain Python, 30 s, against 70 s to compile the small-scene loop
cold in the new place: the rest of the suite compiles and runs it from the checkout)."""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _run(cmd, cwd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, **kw)
    assert p.returncode == 0, f"{cmd}: {p.stdout[-2000:]}\n{p.stderr[-3000:]}"
    return p


def test_wheel_installs_outside_the_checkout_and_runs(tmp_path):
    src = tmp_path / "src"  # built from a copy: the build leaves nothing in the checkout
    for name in ("demwf", "engine", "templates"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    dist = tmp_path / "dist"
    _run([sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(src)], tmp_path)
    (wheel,) = dist.glob("demwf-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    # every module of the checkout is in the wheel, and nothing generic sits at the top of site-packages
    for src, pkg in (("demwf", "demwf"), ("engine", "demwf_engine"), ("templates", "demwf_templates")):
        for f in (ROOT / src).rglob("*"):
            if f.suffix in (".py", ".j2") and "__pycache__" not in f.parts:
                assert f"{pkg}/{f.relative_to(ROOT / src)}" in names, f
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"demwf", "demwf_engine", "demwf_templates"}, tops

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], tmp_path)
    # the dependencies (numpy, numba, h5py, ...) come from the test environment's site-packages, appended
    # after the venv's own: its .pth files (the editable demwf of the checkout) are not read from there
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     tmp_path).stdout.strip())
    deps = [p for p in sys.path if p.endswith("site-packages")]  # the test venv's, and the system's beneath it
    (site / "zz_test_dependencies.pth").write_text("\n".join(deps) + "\n")
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = _run([str(py), "-c", "import demwf, demwf_engine, demwf_templates; print(demwf.__file__, "
                  "demwf_engine.__file__)"], work).stdout
    assert str(ROOT) not in where and str(site) in where, where
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    demwf = str(venv / "bin" / "demwf")
    out = _run([demwf, "generate", "pair-tensile", "--substitute-restitution", "0.06", "-o", "deck"], work,
               env=env).stdout
    assert (work / "deck" / "deck.in").is_file() and "deck.in" in out
    # the engine compiles and caches from its installed place (one kernel: the whole engine takes a minute
    # cold; the checkout's tests compile and run it), then runs the experiment as plain Python
    jit = _run([str(py), "-c", "import numpy as np; from demwf_engine import kernels as K; "
                "print(K.cell_order(np.zeros((2, 3)), np.zeros(3), np.ones(3), 0.5)[3].tolist())"], work,
               env=env).stdout
    assert jit.strip() == "[2, 2, 2]", jit
    assert list((site / "demwf_engine" / "__pycache__").glob("kernels.cell_order-*.nbi")), "no Numba cache written"
    s = _run([demwf, "run", "pair-tensile", "--engine", "reference", "--json"], work,
             env=dict(env, NUMBA_DISABLE_JIT="1")).stdout
    assert '"pull_off_force_rel_error"' in s
    import json

    summary = json.loads(s.strip().splitlines()[-1])
    assert abs(summary["pull_off_force_rel_error"]) < 1e-3
    assert Path(work / summary["run_dir"]).is_dir()
