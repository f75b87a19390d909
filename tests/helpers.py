"""Helpers of the test suite: run a scene on one engine or both into a directory."""

from pathlib import Path

from demwf.engines import RunOptions
from demwf.workflows import runs


def run_on(engine, scene, directory, **options):
    """Run ``scene`` on ``engine`` in ``directory`` (created) and return its Result."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    return runs.execute(scene, engine, directory, RunOptions(progress=False, **options))


def run_both(scene, tmp_path, liggghts=None, reference=None):
    """(LIGGGHTS result, reference result) of ``scene``; extra options per engine as dicts."""
    return (run_on("liggghts", scene, tmp_path / "liggghts", **(liggghts or {})),
            run_on("reference", scene, tmp_path / "reference", **(reference or {})))
