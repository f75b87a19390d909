"""demwf: virtual material tests with the Discrete Element Method.

One :class:`~demwf.scene.Scene` describes a simulation; engines (:mod:`demwf.engines`) run it and stream a
result file read by :class:`~demwf.results.result.Result`; analyses (:mod:`demwf.analysis`) are pure functions
of curves and results; experiments (:mod:`demwf.experiments`) are registered recipes; workflows
(:mod:`demwf.workflows`) run many.  The Python API (:mod:`demwf.api`) and the command line (:mod:`demwf.cli`)
are two faces of the same functions::

    import demwf
    run = demwf.run("pair-tensile", gamma=1e10, engine="reference")
    run.summary["pull_off_force"]          # N

The names below are imported on first use, so ``import demwf.scene`` stays light.
"""

from demwf.errors import DemwfError, EngineError, InputError
from demwf.version import __version__

#: public name -> module that defines it (imported on first use: PEP 562)
_LAZY = {
    "Scene": "demwf.scene.model",
    "ParticleTable": "demwf.scene.particles",
    "Result": "demwf.results.result",
    "Run": "demwf.results.run",
    "run": "demwf.api",
    "run_scene": "demwf.api",
    "sweep": "demwf.api",
    "calibrate_pair": "demwf.api",
    "calibrate_bulk": "demwf.api",
    "replicates": "demwf.api",
    "error_budget": "demwf.api",
    "choose_accuracy": "demwf.api",
    "load": "demwf.api",
    "load_scene": "demwf.api",
}

__all__ = ["__version__", "DemwfError", "EngineError", "InputError", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'demwf' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
