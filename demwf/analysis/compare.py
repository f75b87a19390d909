"""Sample-by-sample comparison of two results of the same scene (e.g. two engines)."""

from __future__ import annotations

import numpy as np

QUANTITIES = ("displacement", "velocity", "omega", "force")


def compare(a, b) -> dict:
    """Largest deviation of every probe quantity, relative to its largest magnitude.

    Returns ``{"steps_equal": bool, "<probe>.<quantity>": rel, ..., "max": rel}``
    where ``rel = max|a - b| / max|a|`` over all samples and components (0 for
    a quantity that is zero in both).
    """
    out = {"steps_equal": bool(len(a.step) == len(b.step) and np.array_equal(a.step, b.step))}
    if not out["steps_equal"]:
        out["max"] = np.inf
        return out
    worst = 0.0
    for name in a.probe_names:
        pa, pb = a.probe(name), b.probe(name)
        for q in QUANTITIES:
            scale = float(np.abs(pa[q]).max())
            diff = float(np.abs(pa[q] - pb[q]).max())
            rel = diff / scale if scale > 0 else (0.0 if diff == 0 else np.inf)
            out[f"{name}.{q}"] = rel
            worst = max(worst, rel)
    out["max"] = worst
    return out
