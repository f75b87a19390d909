"""Reading what LIGGGHTS writes: binary ``dump custom`` files and thermo lines, vectorised.

Binary dumps (a file name ending in ``.bin``; LIGGGHTS 3.8.0 ``dump.cpp``,
``DumpCustom::header_binary``) hold per snapshot: int64 step, int64 number of
rows, int32 triclinic flag, int32[6] boundary, float64[6] box, int32 columns,
int32 chunks (one per writing rank), then per chunk int32 values and that
many float64.  Values are exact doubles (no text formatting), read with
``numpy.frombuffer``.

Thermo lines (``thermo_style custom step atoms ...`` with ``thermo_modify
format float %.17g``) are read as numbers column by column; a header line
starting with ``Step`` begins each run's block.
"""

from __future__ import annotations

import re
from collections import deque
from pathlib import Path

import numpy as np

_HEADER = np.dtype([("step", "<i8"), ("rows", "<i8"), ("triclinic", "<i4"), ("boundary", "<i4", 6),
                    ("box", "<f8", 6), ("columns", "<i4"), ("chunks", "<i4")])


def read_binary_dump(path: Path) -> tuple[int, np.ndarray] | None:
    """(step, rows x columns array) of a complete one-snapshot binary dump, or None if not complete yet."""
    data = Path(path).read_bytes()
    if len(data) < _HEADER.itemsize:
        return None
    h = np.frombuffer(data, _HEADER, count=1)[0]
    if h["triclinic"]:
        raise ValueError(f"{path}: triclinic dumps are not read by demwf")
    off = _HEADER.itemsize
    parts = []
    for _ in range(int(h["chunks"])):
        if off + 4 > len(data):
            return None
        m = int(np.frombuffer(data, "<i4", count=1, offset=off)[0])
        off += 4
        if off + 8 * m > len(data):
            return None
        parts.append(np.frombuffer(data, "<f8", count=m, offset=off))
        off += 8 * m
    values = np.concatenate(parts) if parts else np.zeros(0)
    cols = int(h["columns"])
    if values.size != int(h["rows"]) * cols:
        return None
    return int(h["step"]), values.reshape(-1, cols)


_NUMBER = re.compile(r"^\s*-?\d")
_LOOP = re.compile(r"^Loop time of (\S+) on", re.M)


def loop_time(log_text: str) -> float:
    """The time LIGGGHTS spent in its time-stepping loops [s]: the sum of the log's ``Loop time of T on ...``
    lines (one per ``run`` command); 0 when there is none."""
    return float(sum(float(t) for t in _LOOP.findall(log_text)))


class ThermoReader:
    """Collects thermo rows from LIGGGHTS' screen output, one line at a time.

    The reader thread calls :meth:`feed`; another thread takes the rows
    collected so far with :meth:`drain` (a deque: safe between the two).
    """

    def __init__(self, columns: int):
        self.columns = columns
        self.rows: deque = deque()
        self._in_block = False

    def feed(self, line: str) -> int | None:
        """Take one screen line; return its step if it was a thermo row."""
        s = line.strip()
        if s.startswith("Step"):
            self._in_block = True
            return None
        if s.startswith("Loop time"):
            self._in_block = False
            return None
        if not self._in_block or not _NUMBER.match(s):
            return None
        parts = s.split()
        if len(parts) != self.columns:
            return None
        try:
            row = [float(v) for v in parts]
        except ValueError:
            return None
        self.rows.append(row)
        return int(row[0])

    def drain(self) -> np.ndarray:
        """The rows collected since the last call, (n, columns)."""
        out = []
        while self.rows:
            out.append(self.rows.popleft())
        return np.array(out).reshape(-1, self.columns)
