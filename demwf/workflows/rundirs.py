"""The life of a run directory: one writer per hash, temporaries that are never mistaken for results.

A run ``<base>/<hash>`` is built in a hidden ``.<hash>.tmp-<time>-<pid>`` directory while its writer holds
the lock ``.<hash>.lock`` (a :class:`filelock.FileLock`: ``flock(2)`` on the lock file, released by the
kernel when its process dies, even by ``kill -9``).  So:

* a second process asking for the same hash waits for the first and reuses its finished run (or, with
  ``wait=False``, fails at once with one line);
* any ``.<hash>.tmp-*`` found by a process that holds the hash's lock has no living owner: it is kept
  aside as ``<hash>.interrupted-<time>`` (never reused, never deleted unasked) with a line saying so.

On a network file system the lock is as good as the file system's ``flock``: NFSv4 and Linux NFSv3 clients
(since 2.6.12) map it to the server's byte-range locks, which hold across hosts while the server's lock
manager runs; a file system without working locks (some FUSE mounts) makes two writers possible again.
Set ``DEMWF_LOCK_TIMEOUT`` [s] to bound the wait.
"""

from __future__ import annotations

import os
import shutil
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from demwf.errors import InputError

#: suffixes of the directories a run leaves beside its name when it does not finish
KEPT_ASIDE = ("failed", "interrupted", "old")


def stamp() -> str:
    return time.strftime("%Y%m%d-%H%M%S") + f"-{os.getpid()}"


def _lock_path(base: Path, digest: str) -> Path:
    return base / f".{digest}.lock"


@contextmanager
def held(base: Path, digest: str, wait: bool = True):
    """Hold the lock of run ``base/digest`` for the block (creating ``base``); yields whether it had to wait.

    ``wait=False``: an :class:`InputError` at once when another process holds it."""
    from filelock import FileLock, Timeout  # here, not at the top: every CLI start imports this module

    base.mkdir(parents=True, exist_ok=True)
    lock = FileLock(_lock_path(base, digest), timeout=_timeout(wait))
    waited = False
    try:
        lock.acquire(timeout=0)
    except Timeout:
        if not wait:
            raise InputError(f"run {base / digest} is being made by another process (--no-wait given); "
                             "run again later or without --no-wait to wait for it") from None
        print(f"demwf: waiting for another process making {base / digest}", file=sys.stderr)
        waited = True
        try:
            lock.acquire()
        except Timeout:
            raise InputError(f"run {base / digest}: another process still holds its lock after "
                             f"DEMWF_LOCK_TIMEOUT = {lock.timeout:g} s") from None
    try:
        recover(base, digest)
        yield waited
    finally:
        lock.release()


def _timeout(wait: bool) -> float:
    if not wait:
        return 0
    raw = os.environ.get("DEMWF_LOCK_TIMEOUT", "")
    try:
        return float(raw) if raw else -1  # filelock: -1 waits for ever
    except ValueError:
        raise InputError(f"DEMWF_LOCK_TIMEOUT = {raw!r}: a number of seconds") from None


def recover(base: Path, digest: str) -> list[Path]:
    """Keep aside the temporaries of ``base/digest`` (call with its lock held: they have no living owner)."""
    moved = []
    for tmp in sorted(base.glob(f".{digest}.tmp-*")):
        kept = base / f"{digest}.interrupted-{tmp.name.split('.tmp-', 1)[1]}"
        tmp.rename(kept)
        print(f"demwf: found {tmp.name}, left by a process that is gone; kept aside as {kept}", file=sys.stderr)
        moved.append(kept)
    return moved


def recover_all(root: Path) -> list[Path]:
    """Keep aside every orphaned temporary under ``root/<label>/``: those whose hash's lock is free."""
    from filelock import FileLock, Timeout

    moved = []
    for base in sorted(p for p in Path(root).glob("*") if p.is_dir()):
        for digest in sorted({t.name[1:].split(".tmp-", 1)[0] for t in base.glob(".*.tmp-*")}):
            lock = FileLock(_lock_path(base, digest), timeout=0)
            try:
                lock.acquire(timeout=0)
            except Timeout:
                continue  # its owner is alive
            try:
                moved += recover(base, digest)
            finally:
                lock.release()
    return moved


def new_temporary(base: Path, digest: str) -> Path:
    tmp = base / f".{digest}.tmp-{stamp()}"
    tmp.mkdir()
    return tmp


def finish(tmp: Path, final: Path) -> None:
    """Rename the built run into place (an older run of that name, made with ``force``, is kept as ``.old-*``)."""
    if final.exists():
        final.rename(final.with_name(f"{final.name}.old-{stamp()}"))
    tmp.rename(final)


def keep_aside(tmp: Path, final: Path, kind: str) -> Path:
    """Rename the unfinished ``tmp`` to ``<hash>.<kind>-<time>`` and return it."""
    kept = final.with_name(f"{final.name}.{kind}-{stamp()}")
    tmp.rename(kept)
    return kept


@dataclass(frozen=True)
class Leftover:
    """A run kept aside (failed, interrupted, replaced) and its age [s]."""

    path: Path
    kind: str
    age: float
    size: int


def leftovers(root: Path, kinds=KEPT_ASIDE) -> list[Leftover]:
    """Every ``<hash>.<kind>-*`` directory under ``root/<label>/``, oldest first."""
    out, now = [], time.time()
    for base in sorted(p for p in Path(root).glob("*") if p.is_dir()):
        for d in base.iterdir():
            kind = next((k for k in kinds if f".{k}-" in d.name and not d.name.startswith(".")), None)
            if kind and d.is_dir():
                size = sum(f.stat().st_size for f in d.rglob("*") if f.is_file())
                out.append(Leftover(d, kind, now - d.stat().st_mtime, size))
    return sorted(out, key=lambda x: -x.age)


def remove(items: list[Leftover]) -> None:
    for item in items:
        shutil.rmtree(item.path)
