"""A finished run as Python sees it: where it lives, its summary, its result file and its plots."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from demwf.errors import InputError
from demwf.results.result import Result, open_run


@dataclass
class Run:
    """One finished run (returned by :func:`demwf.run`, :func:`demwf.run_scene` and :func:`demwf.load`).

    Attributes
    ----------
    dir : Path
        The run's directory, ``<runs>/<experiment>/<hash>``: ``summary.json``, ``result.h5``, the inputs the
        engine read and the plots.
    summary : dict
        The run's summary: the experiment's properties in SI units (e.g. ``pull_off_force`` [N],
        ``bridge_modulus`` [Pa]), its parameters, and the engine's figures (``wall_time`` [s], ``steps``,
        ``particle_steps``, ``dt`` [s]).  ``demwf params EXPERIMENT`` and the experiment's reference page
        give each key's unit.
    reused : bool
        True when the run was found on disk (same hash) instead of run again.
    """

    dir: Path
    summary: dict
    reused: bool = False

    @cached_property
    def result(self) -> Result:
        """The run's :class:`~demwf.results.result.Result` (read lazily: arrays come off disk when asked for).
        Engine-free experiments (force-law) have none: InputError."""
        return open_run(self.dir, "run")

    @property
    def plots(self) -> list[Path]:
        """The run's figures (PNG files), sorted by name."""
        return sorted(self.dir.glob("*.png"))

    @property
    def experiment(self) -> str:
        return self.summary.get("experiment", "")

    @property
    def engine(self) -> str | None:
        return self.summary.get("engine")

    def __getitem__(self, key: str):
        """``run["pull_off_force"]``: a summary value (SI units)."""
        try:
            return self.summary[key]
        except KeyError:
            raise KeyError(f"{key!r} is not in the summary of {self.dir}; keys: {', '.join(sorted(self.summary))}")\
                from None

    @classmethod
    def load(cls, run_dir) -> Run:
        """The finished run in ``run_dir``; an InputError naming it when it is none."""
        from demwf.results import summaries

        d = Path(run_dir)
        if summaries.unfinished(d):
            raise InputError(f"run_dir = {str(d)!r}: an unfinished run (failed or interrupted)")
        try:
            (summary,) = summaries.load([d])
        except InputError as exc:
            raise InputError(str(exc).replace("RUN_DIR", "run_dir", 1)) from None
        return cls(d, summary, reused=True)
