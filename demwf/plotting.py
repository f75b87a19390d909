"""Small matplotlib helpers (Agg backend: no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def figure(title: str, xlabel: str, ylabel: str):
    """A new (fig, ax) with a grid and labels."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return fig, ax


def subplots(n: int, title: str, height: float = 2.6):
    """A figure of ``n`` axes stacked vertically, with a title; returns (fig, axes)."""
    fig, axes = plt.subplots(n, 1, figsize=(7.0, height * n), dpi=120)
    fig.suptitle(title, fontsize=10)
    return fig, list(np.atleast_1d(axes))


def save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def circle(centre, radius, **kw):
    """A matplotlib circle patch (add it with ``ax.add_patch``)."""
    from matplotlib.patches import Circle

    return Circle(centre, radius, **kw)
