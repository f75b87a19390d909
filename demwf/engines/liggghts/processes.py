"""External processes that die with demwf: own process group, parent-death signal, group kill.

An engine binary (``liggghts``, or ``mpirun`` and its ranks) starts in a new
session, so a signal to demwf does not reach it half-way and demwf can stop
the whole group; on Linux it also gets ``PR_SET_PDEATHSIG`` = SIGTERM, so it
stops even if demwf itself is killed with SIGKILL.  :func:`stop` sends
SIGTERM to the group, waits, then SIGKILL.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess

_PR_SET_PDEATHSIG = 1


def _die_with_parent():  # runs in the child between fork and exec
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def start(cmd, cwd, stdout) -> subprocess.Popen:
    """Start ``cmd`` in its own session, its output (stdout and stderr) to ``stdout``."""
    return subprocess.Popen(cmd, cwd=cwd, stdout=stdout, stderr=subprocess.STDOUT, text=True, encoding="utf-8",
                            errors="replace", start_new_session=True, preexec_fn=_die_with_parent)


def stop(proc: subprocess.Popen, grace: float = 5.0) -> None:
    """Stop ``proc`` and every process of its group: SIGTERM, then SIGKILL after ``grace`` seconds."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, grace)):
        try:
            os.killpg(proc.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
        # the leader is gone; make sure nothing of its group lingers
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        return
