"""SIGINT and SIGTERM as exceptions, deferred while compiled code runs.

``demwf`` (the CLI) installs :func:`handler` for both signals.  Outside a
:func:`deferred` block a signal raises at once (``KeyboardInterrupt`` for
SIGINT, :class:`Terminated` for SIGTERM); inside one (the reference engine's
Numba kernels, which cannot take a Python exception half-way) it is noted and
raised when the block ends, at most one kernel call (about a second) later.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager


class Terminated(KeyboardInterrupt):
    """SIGTERM (a batch scheduler or a dask cancellation) turned into an interrupt."""


_state = {"depth": 0, "pending": None}


def _exception(signum) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def handler(signum, frame) -> None:
    if _state["depth"]:
        _state["pending"] = signum
        return
    raise _exception(signum)


def install() -> None:
    """Route SIGINT and SIGTERM through :func:`handler` (main thread only)."""
    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


@contextmanager
def deferred():
    """Hold signals while the block runs; raise the held one when it ends."""
    _state["depth"] += 1
    try:
        yield
    finally:
        _state["depth"] -= 1
        if _state["depth"] == 0 and _state["pending"] is not None:
            signum, _state["pending"] = _state["pending"], None
            raise _exception(signum)
