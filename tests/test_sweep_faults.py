"""Sweeps that survive lost workers (issue 29, item 5).

A 24-point pair-tensile sweep: quick points (velocity 1e-3 m/s) and one slow point (1e-5 m/s, a few seconds),
index 5 (the kill-twice and scheduler tests use 8 such points).  A thread waits until the slow point is running
(its mark in ``sweeps/<id>/.running/5`` names the worker's PID), then kills that worker with SIGKILL.  On both
executors the point is run again on a new worker and the sweep ends with 24 rows; a point that kills its
worker twice is a failed row with the reason; no finished point is lost or made twice; the killed attempt is
kept aside as ``*.interrupted-*``.
"""

import functools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from demwf.engines import RunOptions
from demwf.errors import EngineError
from demwf.workflows import sweeps

SLOW = 5


def grid(points: int) -> dict:
    """``points`` points: quick ones (velocity 1e-3 m/s and a little more) and the slow one at index SLOW."""
    velocities = [f"{1e-3 * (1 + k / 100):.6g}" for k in range(points - 1)]
    velocities.insert(SLOW, "1e-05")
    return {"velocity": velocities, "output_points": ["50"]}


GRID = grid(24)
SHORT = grid(8)  # the tests beside the 24-point sweep: the same faults on fewer points


def _killer(root: Path, times: int, killed: list):
    """Kill the worker running point SLOW, ``times`` times (each time 0.3 s after its own run directory appeared:
    the first attempt's temporary, still there when the second starts, does not count)."""
    def loop():
        seen = set()
        for _ in range(3000):
            time.sleep(0.02)
            for mark in root.glob(f"sweeps/*/.running/{SLOW}"):
                try:
                    pid = int(mark.read_text())
                except (OSError, ValueError):
                    continue
                if pid in seen or not list(root.glob(f"pair-tensile/.{slow_hash()}.tmp-*-{pid}")):
                    continue  # killed once it is running: its own run directory (named by its PID) exists
                time.sleep(0.3)
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    continue
                seen.add(pid)
                killed.append(pid)
                if len(killed) == times:
                    return
    t = threading.Thread(target=loop, daemon=True)
    t.start()
    return t


def _sweep(root, executor, points=GRID):
    return sweeps.run("pair-tensile", points, ["reference"], root=root, workers=2, executor=executor,
                      options=RunOptions(progress=False), progress=False)


def _killed_sweep(root, executor, times, points=GRID):
    killed = []
    t = _killer(root, times, killed)
    table, out = _sweep(root, executor, points)
    t.join(timeout=1)
    return table, out, killed


@functools.cache
def slow_hash():
    """The hash of point SLOW's run."""
    from demwf import experiments
    from demwf.workflows import runs

    exp = experiments.get("pair-tensile")
    return runs.experiment_digest(exp, exp.resolve({"velocity": "1e-05", "output_points": "50"}), "reference")


def _dirs(root):
    base = root / "pair-tensile"
    names = [d.name for d in base.iterdir() if d.is_dir()]
    return ([n for n in names if "." not in n], [n for n in names if ".interrupted-" in n],
            [n for n in names if n.startswith(".") or ".old-" in n or ".failed-" in n])


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_worker_killed_mid_point_is_rerun_once(tmp_path, executor):
    table, out, killed = _killed_sweep(tmp_path, executor, 1)
    assert len(killed) == 1
    assert len(table) == 24 and sorted(table["point"]) == list(range(24))
    assert (table["status"] == "ok").all(), table[["point", "status", "reason"]]
    final, interrupted, other = _dirs(tmp_path)
    assert len(final) == 24 and not other  # every point made once, nothing replaced, no temporary left
    slow = table.set_index("point").loc[SLOW]
    # the killed attempt is kept aside; on the local pool the point running beside it was stopped with the pool
    # (concurrent.futures stops every worker when one dies) and kept aside as interrupted too, without a strike
    assert any(n.startswith(Path(slow["run_dir"]).name) for n in interrupted)
    assert len(interrupted) == (1 if executor == "dask" else 2), interrupted
    # a point whose run was finished on disk when its worker's pool broke is reused, not made again
    assert set(table[table["reused"]]["point"]) <= set(range(24)) - {SLOW}
    assert not list(out.glob(".running/*"))
    # a restart finds every point on disk
    again, _ = _sweep(tmp_path, "local")
    assert again["reused"].all() and (again["status"] == "ok").all()


@pytest.mark.parametrize("executor", ["local", "dask"])
def test_point_that_kills_two_workers_is_a_failed_row(tmp_path, executor):
    table, _, killed = _killed_sweep(tmp_path, executor, 2, SHORT)
    assert len(killed) == 2 and len(table) == 8
    rows = table.set_index("point")
    assert rows.loc[SLOW, "status"] == "failed" and "died 2 times" in rows.loc[SLOW, "reason"]
    assert (rows.drop(SLOW)["status"] == "ok").all()
    final, interrupted, other = _dirs(tmp_path)
    assert len(final) == 7 and not other
    assert len([n for n in interrupted if n.startswith(slow_hash())]) == 2


def test_scheduler_gone_is_one_line_and_a_restart_resumes(tmp_path, monkeypatch):
    """An external scheduler and one worker; the scheduler is killed after the first points finish."""
    monkeypatch.setattr(sweeps, "DASK_CONNECT", 3)  # the client gives up reconnecting after this
    port = 8700 + os.getpid() % 200
    env = dict(os.environ, PYTHONPATH=os.getcwd())
    bindir = Path(sys.executable).parent
    sched = subprocess.Popen([bindir / "dask", "scheduler", "--port", str(port), "--no-dashboard"], env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    worker = subprocess.Popen([bindir / "dask", "worker", f"tcp://127.0.0.1:{port}", "--nworkers", "1",
                               "--nthreads", "1", "--no-dashboard"], env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        def kill_scheduler():
            for _ in range(3000):
                time.sleep(0.05)
                if len([d for d in (tmp_path / "pair-tensile").glob("*") if "." not in d.name]) >= 3:
                    os.killpg(sched.pid, signal.SIGKILL)
                    return
        threading.Thread(target=kill_scheduler, daemon=True).start()
        with pytest.raises(EngineError, match=r"the dask scheduler went away after \d+ of 8 points .* run the "
                                              "same sweep again to resume") as info:
            sweeps.run("pair-tensile", SHORT, ["reference"], root=tmp_path, executor="dask",
                       scheduler=f"tcp://127.0.0.1:{port}", options=RunOptions(progress=False), progress=False)
        assert "\n" not in str(info.value)
    finally:
        for p in (worker, sched):
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
    before = {d.name for d in (tmp_path / "pair-tensile").iterdir() if "." not in d.name}
    table, out = _sweep(tmp_path, "local", SHORT)
    assert len(table) == 8 and (table["status"] == "ok").all()
    reused = {Path(r).name for r in table[table["reused"]]["run_dir"]}
    assert before <= reused  # every point finished before the scheduler died is taken from disk
    assert json.loads((out / "sweep.json").read_text())["points"] == 8


def test_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setattr(sweeps, "DASK_CONNECT", 2)
    with pytest.raises(Exception, match="no dask scheduler answers there") as info:
        sweeps.run("pair-tensile", {"gamma": ["1e9"]}, ["reference"], root=tmp_path, executor="dask",
                   scheduler="tcp://127.0.0.1:9", options=RunOptions(progress=False), progress=False)
    assert "\n" not in str(info.value)
