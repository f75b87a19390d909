"""demwf sweep: grids, failures as rows, the results table, a dask cluster and resuming after a kill."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from demwf.engines import RunOptions
from demwf.errors import InputError
from demwf.workflows import sweeps

GRID = ["gamma=1e9,2e9,5e9", "velocity=1e-4,2e-4", "start_factor=1.1,1.2,1.3,1.4"]  # 24 points


def test_a_bad_point_is_a_row_and_the_table_has_every_parameter(tmp_path):
    grid = sweeps.parse_grid(["gamma=5e9,1e12", "mu=0.1"])
    table, out = sweeps.run("pair-tensile", grid, ["reference"], root=tmp_path, options=RunOptions(progress=False),
                            progress=False)
    assert list(table["status"]) == ["ok", "failed"]
    assert "allowed range" in table["reason"][1] and table["pull_off_force"][0] > 0
    assert {"gamma", "mu", "engine", "wall_time", "particle_steps", "run_dir"} <= set(table.columns)
    back = pd.read_parquet(out / "results.parquet")
    assert len(back) == 2 and back["gamma"].tolist() == [5e9, 1e12] and back["velocity"].tolist() == [1e-4] * 2
    assert pd.read_csv(out / "results.csv")["status"].tolist() == ["ok", "failed"]


def test_grid_errors_name_the_item():
    with pytest.raises(InputError, match="--grid 'gamma': expected NAME=V1,V2"):
        sweeps.parse_grid(["gamma"])
    with pytest.raises(InputError, match="unknown parameter 'gama'"):
        sweeps.points("pair-tensile", {"gama": ["1"]}, ["reference"])
    with pytest.raises(InputError, match="mu = -1: allowed range"):
        sweeps.points("pair-tensile", {"mu": ["-1"]}, ["reference"])


def test_an_engine_failure_is_kept_and_not_run_again(tmp_path):
    """A point that fails in the engine (here: a time limit) is recorded with its reason, kept on disk, and
    taken from disk on the next sweep unless retry_failed."""
    grid = {"gamma": ["5e9"], "output_points": ["100000"]}
    opts = RunOptions(progress=False, timeout=1e-3)
    t1, _ = sweeps.run("pair-tensile", grid, ["reference"], root=tmp_path, options=opts, progress=False)
    assert t1["status"][0] == "failed" and "time limit" in t1["reason"][0]
    t2, _ = sweeps.run("pair-tensile", grid, ["reference"], root=tmp_path, options=opts, progress=False)
    assert t2["status"][0] == "failed" and bool(t2["reused"][0])
    t3, _ = sweeps.run("pair-tensile", grid, ["reference"], root=tmp_path, options=RunOptions(progress=False),
                       progress=False, retry_failed=True)
    assert t3["status"][0] == "ok"


def _sweep_cmd(root, address):
    args = ["sweep", "pair-tensile", *sum((["--grid", g] for g in GRID), []), "--engine", "reference",
            "--executor", "dask", "--scheduler", address, "--runs", str(root)]
    return [sys.executable, "-m", "demwf.cli", *args]


def test_dask_sweep_resumes_after_a_kill(tmp_path):
    """24 points on a local dask cluster (2 worker processes) started here; the sweep is killed (SIGKILL) once
    a third of the points are done, started again, and finishes: every point once, the finished ones taken
    from disk."""
    from distributed import LocalCluster

    root = tmp_path / "runs"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        proc = subprocess.Popen(_sweep_cmd(root, cluster.scheduler_address), stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, start_new_session=True)
        table = None
        t0 = time.time()
        while time.time() - t0 < 600:
            files = list((root / "sweeps").glob("*/results.csv")) if (root / "sweeps").exists() else []
            if files:
                try:
                    table = pd.read_csv(files[0])
                except (pd.errors.EmptyDataError, FileNotFoundError):
                    table = None
                if table is not None and len(table) >= 8:
                    break
            if proc.poll() is not None:
                break
            time.sleep(0.2)
        assert proc.poll() is None, "the sweep finished before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        done_before = set(table["point"])
        assert 8 <= len(done_before) < 24
        p = subprocess.run(_sweep_cmd(root, cluster.scheduler_address) + ["--json"], capture_output=True, text=True,
                           timeout=900)
        assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)
    assert len(rows) == 24 and all(r["status"] == "ok" for r in rows)
    assert sorted(r["point"] for r in rows) == list(range(24))
    reused = {r["point"] for r in rows if r["reused"]}
    assert done_before <= reused
    finished = [d for d in (root / "pair-tensile").iterdir() if not d.name.startswith(".") and "." not in d.name]
    assert len(finished) == 24  # one run directory per point: none ran twice
