"""SIGTERM (batch schedulers, dask cancellations) and SIGINT stop demwf *and* the engine's processes.

demwf starts LIGGGHTS (and mpirun with its ranks) in a process group of its
own and stops the whole group when it is interrupted; the unfinished run is
kept as ``<hash>.interrupted-*``.  The tests find engine processes by their
working directory (the run's directory under the test's runs root) in /proc.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

LONG_POUR = ["run", "pour", "--set", "n=500", "--set", "width=2e-3", "--set", "depth=2e-3", "--set", "t_form=5",
             "--set", "t_settle=0", "--set", "restitution=0.5"]


def engine_processes(root: Path) -> list[int]:
    """Pids of the processes whose working directory lies under ``root``."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cwd = os.readlink(d / "cwd")
        except OSError:
            continue
        if cwd.startswith(str(root)):
            pids.append(int(d.name))
    return pids


def start(args, cwd):
    return subprocess.Popen([sys.executable, "-m", "demwf.cli", *args], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def wait_for(cond, timeout=60.0):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if cond():
            return True
        time.sleep(0.1)
    return False


@pytest.mark.parametrize("sig, ranks", [(signal.SIGTERM, 1), (signal.SIGTERM, 2), (signal.SIGINT, 2)])
def test_liggghts_stops_with_demwf(tmp_path, sig, ranks):
    root = tmp_path / "runs"
    p = start(LONG_POUR + ["--np", str(ranks), "--runs", str(root), "--json"], tmp_path)
    # LIGGGHTS is running once it has written its first frame files or thermo lines; wait for its processes
    assert wait_for(lambda: len(engine_processes(root)) >= ranks), "the engine never started"
    time.sleep(1.0)
    before = engine_processes(root)
    p.send_signal(sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == (143 if sig == signal.SIGTERM else 130), err
    assert "the engine was stopped" in err and "Traceback" not in err
    assert wait_for(lambda: not engine_processes(root), timeout=10), f"left running: {engine_processes(root)}"
    for pid in before:
        assert not Path(f"/proc/{pid}").exists() or Path(f"/proc/{pid}/status").read_text().find("zombie") >= 0
    (kept,) = (root / "pour").glob("*.interrupted-*")
    assert (kept / "deck.in").exists() and not (kept / "result.h5").exists()
    assert not [d for d in (root / "pour").iterdir() if d.name.startswith(".") and d.is_dir()]  # (the lock stays)


def test_reference_engine_interrupted_by_sigterm(tmp_path):
    root = tmp_path / "runs"
    p = start(LONG_POUR + ["--engine", "reference", "--runs", str(root), "--json"], tmp_path)
    assert wait_for(lambda: any((root / "pour").glob(".*.tmp-*/result.h5.part")) if (root / "pour").exists()
                    else False, timeout=120)
    time.sleep(1.0)
    t0 = time.time()
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert time.time() - t0 < 10  # the kernel returns to Python at least every 2e6 particle-steps
    (kept,) = (root / "pour").glob("*.interrupted-*")
    assert (kept / "result.h5.part").exists() and not (kept / "result.h5").exists()
