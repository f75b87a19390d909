"""One writer per run hash, and recovery after kill -9 (demwf.workflows.rundirs).

Four identical ``demwf run`` started at once run the engine once; the others
wait on the hash's lock and reuse the result.  ``--no-wait`` fails at once.
A run killed with SIGKILL at random moments (setup, stepping, writing)
leaves at most a hidden temporary, which the next command reports and keeps
aside as ``*.interrupted-*``; nothing that looks finished is ever
unfinished.  Two dask sweeps over overlapping grids run each point once.
"""

import json
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

from filelock import FileLock

from demwf.workflows.runs import is_complete

PAIR = ["run", "pair-tensile", "--engine", "reference", "--json"]
HASH = "04b403277c8b23fd"  # pair-tensile's default run on the reference engine (tests/test_run_hashes.py)


def start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "demwf.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def dirs(base: Path) -> dict[str, list[Path]]:
    """The run directories under ``base``: finished (named by their hash), kept aside, hidden temporaries."""
    out = {"final": [], "interrupted": [], "failed": [], "old": [], "tmp": []}
    for d in base.iterdir():
        if not d.is_dir():
            continue
        if d.name.startswith("."):
            out["tmp"].append(d)
        elif "." not in d.name:
            out["final"].append(d)
        else:
            out[d.name.split(".", 1)[1].split("-", 1)[0]].append(d)
    return out


def test_four_identical_runs_at_once_run_the_engine_once(tmp_path):
    root = tmp_path / "runs"
    procs = [start(PAIR + ["--runs", str(root)], tmp_path) for _ in range(4)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [o[1] for o in outs]
    reused = sorted(json.loads(o[0])["reused"] for o in outs)
    assert reused == [False, True, True, True]
    waited = [o[1] for o in outs if "waiting for another process" in o[1]]
    assert all("reusing" in e for e in waited)
    d = dirs(root / "pair-tensile")
    assert [p.name for p in d["final"]] == [HASH] and not d["old"] and not d["tmp"] and not d["interrupted"]
    assert len({json.loads(o[0])["wall_time"] for o in outs}) == 1  # one engine run, its summary read by all


def test_no_wait_fails_at_once_with_one_line(tmp_path):
    root = tmp_path / "runs"
    (root / "pair-tensile").mkdir(parents=True)
    with FileLock(root / "pair-tensile" / f".{HASH}.lock"):  # another process is making this run
        t0 = time.time()
        p = subprocess.run([sys.executable, "-m", "demwf.cli", *PAIR, "--runs", str(root), "--no-wait"],
                           cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and time.time() - t0 < 60
    assert p.stderr.count("\n") == 1 and "being made by another process (--no-wait given)" in p.stderr
    assert not [d for d in (root / "pair-tensile").iterdir() if d.is_dir()]


def test_sigkill_at_random_moments_leaves_nothing_that_looks_finished(tmp_path):
    root = tmp_path / "runs"
    base = root / "pair-tensile"
    for force in ([], ["--force"]):  # the first compiles the kernels if their cache is cold; the second is timed
        t0 = time.time()
        done = subprocess.run([sys.executable, "-m", "demwf.cli", *PAIR, "--runs", str(root), *force],
                              cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, done.stderr
    whole = time.time() - t0
    rng = random.Random(29)
    left = 0
    # 10 kills at random moments of a whole command (start-up, setup, stepping, writing), then 3 once its
    # temporary exists (a few ms later), so that the recovery is tested however loaded the machine is
    moments = sorted(rng.uniform(0.05, 1.05) * whole for _ in range(10)) + [None] * 3
    for moment in moments:
        p = start(PAIR + ["--runs", str(root), "--force"], tmp_path)  # --force: a new run over the finished one
        if moment is None:
            t_end = time.time() + 120
            while not dirs(base)["tmp"] and p.poll() is None and time.time() < t_end:
                time.sleep(0.002)
            time.sleep(rng.uniform(0.0, 0.02))
        else:
            time.sleep(moment)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=60)
        d = dirs(base)
        left += len(d["tmp"])
        for f in d["final"]:
            assert is_complete(f)  # a finished-looking run is finished, whenever the kill came
        nxt = subprocess.run([sys.executable, "-m", "demwf.cli", *PAIR, "--runs", str(root)], cwd=tmp_path,
                             capture_output=True, text=True, timeout=300)
        assert nxt.returncode == 0, nxt.stderr
        assert nxt.stderr.count("left by a process that is gone") == len(d["tmp"]), (moment, nxt.stderr)
        after = dirs(base)
        assert not after["tmp"] and [f.name for f in after["final"]] == [HASH] and is_complete(after["final"][0])
        assert len(after["interrupted"]) == left
    assert left >= 3  # the kills that came once the temporary existed left it behind


def test_overlapping_dask_sweeps_run_each_point_once(tmp_path):
    root = tmp_path / "runs"
    args = ["sweep", "pair-tensile", "--engine", "reference", "--executor", "dask", "--workers", "1",
            "--runs", str(root), "--json"]
    a = start(args + ["--grid", "gamma=1e9,2e9,5e9"], tmp_path)
    b = start(args + ["--grid", "gamma=2e9,5e9,1e10"], tmp_path)
    rows = []
    for p in (a, b):
        out, err = p.communicate(timeout=600)
        assert p.returncode == 0, err
        rows += json.loads(out)
    assert len(rows) == 6 and all(r["status"] == "ok" for r in rows)
    d = dirs(root / "pair-tensile")
    assert len(d["final"]) == 4 and not d["old"] and not d["tmp"] and not d["interrupted"]
    by_gamma = {}
    for r in rows:
        by_gamma.setdefault(float(r["gamma"]), []).append(bool(r["reused"]))
    assert sorted(by_gamma) == [1e9, 2e9, 5e9, 1e10]
    for g in (2e9, 5e9):  # asked by both sweeps: made by one, reused by the other
        assert sorted(by_gamma[g]) == [False, True], (g, by_gamma)
