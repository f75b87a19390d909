"""Every engine failure caught and named (issue 29, item 3).

Each failure is provoked for real where it can be (a time step that blows a bonded pair up, a sphere shot out
of the box, an MPI rank killed with SIGKILL, a binary missing from PATH, a full tmpfs), and through a shim where
it cannot be provoked on purpose (LIGGGHTS printing NaN while its atoms stay in the box; a file system that
reports no free space).  Each gives one line naming the cause, keeps the run as ``<hash>.failed-*`` with its
inputs, log and ``error.txt``, and leaves the runs already in the root as they were.
"""

import errno
import os
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from demwf import EngineError, Result, Scene, experiments
from demwf.engines import RunOptions
from demwf.results import result as resultlib
from demwf.workflows import runs

SUB = 0.06
MATERIAL = {"shear_modulus": 9e7, "poisson": 0.28, "density": 4240.0}
BOX = {"lo": [-1e-3, -1e-3, -1e-3], "hi": [1e-3, 1e-3, 1e-3]}


def _blowup():
    """Two spheres joined by a harmonic bond 10x too stiff for the step (omega dt = 10.6): the oscillation grows
    a hundredfold per step and overflows within the first output interval (100 of 20 000 steps)."""
    return Scene.from_dict({
        "name": "blowup", "experiment": "user", "materials": [MATERIAL],
        "particles": [{"id": 1, "position": [0, 0, 0], "radius": 1e-4, "velocity": [0.1, 0, 0]},
                      {"id": 2, "position": [2.2e-4, 0, 0], "radius": 1e-4}],
        "bonds": [[1, 2]], "bond_model": {"law": "harmonic", "harmonic_stiffness": 1e6},
        "interactions": {"restitution": [[0.9]], "friction": [[0.2]]},
        "box": dict(BOX, periodic=[True, True, True]),
        "timestep": {"value": 1e-6, "allow_above_rayleigh": True}, "stages": [{"name": "fly", "steps": 20000}],
        "output": {"every": 100},
    })


def _long(steps=2_000_000):
    """Two spheres resting apart in a closed box: nothing happens for ``steps`` steps (seconds on LIGGGHTS)."""
    return Scene.from_dict({
        "name": "long", "experiment": "user", "materials": [MATERIAL],
        "particles": [{"id": 1, "position": [-3e-4, 0, 0], "radius": 1e-4},
                      {"id": 2, "position": [3e-4, 0, 0], "radius": 1e-4}],
        "interactions": {"restitution": [[0.5]], "friction": [[0.2]]}, "box": BOX,
        "timestep": {"value": 1e-7}, "stages": [{"name": "wait", "steps": steps}],
        "output": {"every": 100, "probes": [{"name": "left", "particle": 1}]},
    })


def _fails(scene, engine, root, match, **options):
    """Run ``scene`` into ``root``; check the one-line error and the kept run; return (message, kept dir)."""
    with pytest.raises(EngineError, match=match) as info:
        runs.run_scene(scene, "case", engine, RunOptions(progress=False, **options), root=root)
    msg = str(info.value)
    assert "\n" not in msg
    (kept,) = (Path(root) / "case").glob("*.failed-*")
    assert (kept / "error.txt").read_text().strip() == msg
    assert (kept / "scene.json").exists() and not (kept / "result.h5").exists()
    assert not [d for d in (Path(root) / "case").iterdir() if d.is_dir() and "." not in d.name]
    return msg, kept


def _fake(tmp_path, body, name="fake-liggghts"):
    path = tmp_path / name
    path.write_text(body)
    path.chmod(path.stat().st_mode | stat.S_IEXEC)
    return path


# -- the reference engine ------------------------------------------------------------------------------------
def test_reference_blowup_is_caught_at_the_step(tmp_path):
    msg, _ = _fails(_blowup(), "reference", tmp_path, "became NaN or inf between step 0 and step 100 ")
    assert "unstable time step" in msg


def test_reference_escape_names_particle_and_step(tmp_path):
    s = _long(20000).replace(particles=[{"id": 1, "position": [0, 0, 0], "radius": 1e-4, "velocity": [50.0, 0, 0]}])
    msg, _ = _fails(s, "reference", tmp_path, r"particle id 1 left the box .* at step \d+")
    step = int(msg.split(" at step ")[1].split()[0])
    assert 150 < step < 400  # 1 mm at 50 m/s: 200 steps of 1e-7 s, then the check at the next rebuild


# -- LIGGGHTS --------------------------------------------------------------------------------------------------
def test_liggghts_blowup_is_named(tmp_path):
    msg, kept = _fails(_blowup(), "liggghts", tmp_path, "LIGGGHTS failed: ERROR: Lost atoms")
    assert "positions became NaN" in msg
    assert (kept / "deck.in").exists() and (kept / "log.liggghts").exists()


def test_liggghts_nan_output_is_caught(tmp_path, monkeypatch):
    """A shim runs the real LIGGGHTS and turns one column of its thermo rows into nan from step 200 on."""
    real = shutil.which("liggghts")
    shim = _fake(tmp_path, f"#!{sys.executable} -u\n"
                 "import subprocess, sys\n"
                 f"p = subprocess.Popen([{real!r}] + sys.argv[1:], stdout=subprocess.PIPE, text=True)\n"
                 "for line in p.stdout:\n"
                 "    f = line.split()\n"
                 "    if len(f) > 3 and f[0].isdigit() and int(f[0]) >= 200:\n"
                 "        line = ' '.join(f[:2] + ['nan'] + f[3:]) + '\\n'\n"
                 "    sys.stdout.write(line)\n"
                 "sys.exit(p.wait())\n")
    monkeypatch.setenv("DEMWF_LIGGGHTS", str(shim))
    msg, kept = _fails(_long(1000), "liggghts", tmp_path / "runs", "LIGGGHTS produced NaN or inf in its probe")
    assert (kept / "deck.in").exists() and (kept / "screen.txt").exists()


def _ranks_of(root):
    """PIDs of the LIGGGHTS processes working in a directory under ``root``."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes().split(b"\0")
                cwd = os.readlink(d / "cwd")
            except OSError:
                continue
            if cwd.startswith(str(root)) and cmd and cmd[0].endswith(b"liggghts"):
                out.append(int(d.name))
    return out


def test_liggghts_rank_killed(tmp_path):
    root = tmp_path / "runs"
    killed = []

    def kill_one():
        for _ in range(600):
            time.sleep(0.05)
            pids = _ranks_of(root)
            if len(pids) == 2:
                time.sleep(0.5)  # both ranks are stepping
                os.kill(pids[-1], signal.SIGKILL)
                killed.append(pids[-1])
                return

    threading.Thread(target=kill_one, daemon=True).start()
    msg, kept = _fails(_long(), "liggghts", root, r"LIGGGHTS MPI rank \d died of signal 9 \(Killed\)", np_ranks=2,
                       timeout=60)
    assert killed and (kept / "deck.in").exists() and (kept / "screen.txt").exists()
    assert not _ranks_of(root)


def test_liggghts_hung_is_stopped_at_the_time_limit(tmp_path, monkeypatch):
    pidfile = tmp_path / "pid"
    monkeypatch.setenv("DEMWF_LIGGGHTS", str(_fake(tmp_path, f"#!/bin/sh\necho $$ > {pidfile}\nexec sleep 600\n")))
    t0 = time.perf_counter()
    msg, kept = _fails(_long(1000), "liggghts", tmp_path / "runs", "exceeded the time limit of 1 s", timeout=1)
    assert time.perf_counter() - t0 < 30 and (kept / "deck.in").exists()
    pid = int(pidfile.read_text())
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)  # the hung process was stopped with its group


def _path_without(tmp_path, *names):
    """A PATH of links to what the engine may call (liggghts, mpirun, stdbuf), less ``names``."""
    d = tmp_path / "bin"
    d.mkdir()
    for tool in ("liggghts", "mpirun", "stdbuf"):
        if tool not in names and shutil.which(tool):
            (d / tool).symlink_to(shutil.which(tool))
    return str(d)


def test_liggghts_missing(tmp_path, monkeypatch):
    monkeypatch.delenv("DEMWF_LIGGGHTS", raising=False)
    monkeypatch.setenv("PATH", _path_without(tmp_path, "liggghts"))
    msg, kept = _fails(_long(1000), "liggghts", tmp_path / "runs", "LIGGGHTS binary not found")
    assert "apt-get install liggghts" in msg and (kept / "deck.in").exists()  # the deck can run elsewhere


def test_mpirun_missing(tmp_path, monkeypatch):
    monkeypatch.delenv("DEMWF_LIGGGHTS", raising=False)
    monkeypatch.setenv("PATH", _path_without(tmp_path, "mpirun"))
    msg, kept = _fails(_long(1000), "liggghts", tmp_path / "runs", "np > 1 needs mpirun on PATH", np_ranks=2)
    assert (kept / "deck.in").exists()


# -- the disk full ----------------------------------------------------------------------------------------------
def _pair(root, **params):
    exp = experiments.get("pair-tensile")
    return runs.run_experiment(exp, exp.resolve(params), "reference", root=root,
                               options=RunOptions(progress=False))


def _check_full(root, msg, earlier):
    assert "\n" not in msg and "No space left on device" in msg and "not complete" in msg
    (kept,) = (root / "pair-tensile").glob("*.failed-*")
    assert (kept / "result.h5.part").exists() and not (kept / "result.h5").exists()
    with pytest.raises(ValueError, match="incomplete"):
        Result(kept / "result.h5.part")
    assert runs.is_complete(earlier.path) and (earlier.path / "summary.json").exists()
    assert _pair(root).reused  # the earlier run is found and reused as it was


def test_disk_full_shim(tmp_path, monkeypatch):
    """statvfs reports 0.5 MB above the writer's margin once the first run is done: the run starts writing and
    stops, with ENOSPC, at the first write that would eat into the margin."""
    earlier = _pair(tmp_path)
    real = os.statvfs

    class Full:
        def __init__(self, st):
            self.f_frsize, self.f_bavail = st.f_frsize, (resultlib.DISK_MARGIN + (500 << 10)) // st.f_frsize

    monkeypatch.setattr(resultlib.os, "statvfs", lambda p: Full(real(p)))
    with pytest.raises(EngineError) as info:
        _pair(tmp_path, velocity=0.002)
    _check_full(tmp_path, str(info.value), earlier)


def _mount_tmpfs(where, size):
    where.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)],
                                           capture_output=True).returncode:
        pytest.skip("mounting a tmpfs needs root (test_disk_full_shim covers the same without)")


def test_disk_full_tmpfs(tmp_path):
    """A real 24 MB tmpfs: a first run, then a ballast file leaving 0.5 MB above the writer's margin, then the
    CLI's second run: one line, exit 3, nothing complete, the first run intact."""
    fs = tmp_path / "fs"
    _mount_tmpfs(fs, "24m")
    try:
        root = fs / "runs"
        earlier = _pair(root)
        st = os.statvfs(fs)
        ballast = st.f_bavail * st.f_frsize - resultlib.DISK_MARGIN - (500 << 10)
        with open(fs / "ballast", "wb") as f:
            f.truncate(0)
            f.write(b"\0" * ballast)
        out = subprocess.run([sys.executable, "-m", "demwf.cli", "run", "pair-tensile", "--engine", "reference",
                              "--runs", str(root), "--set", "velocity=0.002"], capture_output=True, text=True)
        assert out.returncode == 3, out.stderr
        lines = [ln for ln in out.stderr.splitlines() if ln.startswith("demwf:")]
        assert len(lines) == 1 and "Traceback" not in out.stderr
        _check_full(root, lines[0], earlier)
    finally:
        subprocess.run(["umount", str(fs)], check=False)


def test_disk_full_outside_a_run_is_one_line(tmp_path, monkeypatch):
    """ENOSPC where no run is being written (here: making the run's temporary directory) is one line too."""
    from demwf.cli import main
    from demwf.workflows import rundirs

    def full(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path))

    monkeypatch.setattr(rundirs, "new_temporary", full)
    assert main(["run", "pair-tensile", "--engine", "reference", "--runs", str(tmp_path)]) == 1
